"""Resource limits applied while importing user-supplied CAD.

The REST service passes its own settings; library callers get the defaults below. Every
limit is checked as early as possible (file size before parsing, ZIP directory before
extracting, part and face counts while loading) so a hostile upload fails fast and
never fills the disk or the memory.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from planning_core.errors import InputError

MB = 1024 * 1024


@dataclass(frozen=True)
class ImportLimits:
    """Upper bounds for one import (counts, bytes, and a compression ratio).

    ``max_file_bytes`` applies to every single input file (the CAD file, each per-part
    file of a folder, and the ZIP archive itself). ``max_zip_ratio`` is the largest
    accepted uncompressed/compressed size ratio, per member and for the whole archive.
    """

    max_parts: int = 2000
    max_faces_total: int = 3_000_000
    max_file_bytes: int = 500 * MB
    max_zip_members: int = 5000
    max_zip_uncompressed_bytes: int = 1024 * MB
    max_zip_ratio: float = 200.0

    def check_file_size(self, path: Path) -> None:
        """Raise ``file-too-large`` when ``path`` is bigger than ``max_file_bytes``."""
        size = path.stat().st_size
        if size > self.max_file_bytes:
            raise InputError(
                f"{path.name} is {size} bytes, more than the limit of {self.max_file_bytes} bytes.",
                code="file-too-large",
                file=path.name,
                details={"bytes": size, "limit": self.max_file_bytes},
            )

    def check_part_count(self, count: int, file: str | None = None) -> None:
        """Raise ``too-many-parts`` when ``count`` exceeds ``max_parts``."""
        if count > self.max_parts:
            raise InputError(
                f"The assembly has {count} parts, more than the limit of {self.max_parts}.",
                code="too-many-parts",
                file=file,
                details={"parts": count, "limit": self.max_parts},
            )

    def check_face_count(self, total: int, file: str | None = None) -> None:
        """Raise ``too-many-faces`` when the running face total exceeds ``max_faces_total``."""
        if total > self.max_faces_total:
            raise InputError(
                f"The assembly has more than {self.max_faces_total} triangles ({total} so far).",
                code="too-many-faces",
                file=file,
                details={"faces": total, "limit": self.max_faces_total},
            )
