"""Error types shared by every planning level.

Every error that can be caused by user input derives from :class:`InputError` and
names what is wrong (``file``, ``part``, ``field``) so the CLI and the REST service can
report it without a stack trace.
"""

from __future__ import annotations

from dataclasses import dataclass
from dataclasses import field as dc_field
from typing import Any


class DisasmError(Exception):
    """Base class of all errors raised on purpose by planning_core."""


@dataclass
class InputError(DisasmError):
    """Bad user input: a file, a manifest, a cell configuration or an option.

    ``message`` is a full sentence for a human; ``file``, ``part`` and ``field`` locate
    the problem (any may be None); ``code`` is a stable machine-readable slug such as
    ``unsupported-format`` or ``unknown-part``.
    """

    message: str
    code: str = "invalid-input"
    file: str | None = None
    part: str | None = None
    field: str | None = None
    details: dict[str, Any] = dc_field(default_factory=dict)

    def __post_init__(self) -> None:
        super().__init__(self.message)

    def __str__(self) -> str:
        where = ", ".join(
            f"{k}={v!r}" for k, v in (("file", self.file), ("part", self.part), ("field", self.field)) if v
        )
        return f"{self.message} ({where})" if where else self.message

    def without_prefix(self, prefix: str) -> InputError:
        """The same error with ``prefix`` (a server's temporary folder) cut out of its texts:
        a user is told the file name, never where the server unpacked it."""
        from dataclasses import replace

        def cut(text: str | None) -> str | None:
            return None if text is None else text.replace(prefix, "")

        return replace(self, message=cut(self.message) or "", file=cut(self.file))

    def to_dict(self) -> dict[str, Any]:
        return {
            "code": self.code,
            "message": self.message,
            "file": self.file,
            "part": self.part,
            "field": self.field,
            "details": self.details,
        }


class PlanningCancelled(DisasmError):
    """Raised inside a level when the caller's cancellation check returned True."""


@dataclass
class LevelFailure(DisasmError):
    """A planning level could not produce its result (not a user-input problem)."""

    level: str
    reason: str
    details: dict[str, Any] = dc_field(default_factory=dict)

    def __post_init__(self) -> None:
        super().__init__(f"{self.level}: {self.reason}")
