"""RFC 9457 problem details (``application/problem+json``) for every error the API returns.

Body: ``type``, ``title``, ``status``, ``detail``, ``instance`` and ``errors`` — a list of
``{field, part, file, code, message}`` naming what is wrong. Unhandled exceptions become a
500 problem without internals (logged with a traceback), never a stack trace to the client.
"""

from __future__ import annotations

import logging
import re
from http import HTTPStatus
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from pydantic import BaseModel, Field, ValidationError
from starlette.exceptions import HTTPException as StarletteHTTPException

from planning_core.errors import InputError

log = logging.getLogger(__name__)

PROBLEM_JSON = "application/problem+json"
TYPE_BASE = "https://disasm.dev/problems/"


class ProblemItem(BaseModel):
    field: str | None = Field(None, description="dotted path of the offending request field")
    part: str | None = Field(None, description="part name the problem is about")
    file: str | None = Field(None, description="file (inside an upload) the problem is about")
    code: str = Field(description="stable machine-readable slug, e.g. unknown-part")
    message: str


class Problem(BaseModel):
    type: str
    title: str
    status: int
    detail: str
    instance: str | None = None
    errors: list[ProblemItem] = Field(default_factory=list)


class ProblemError(Exception):
    """Raise from a handler to answer with a problem document."""

    def __init__(
        self,
        status: int,
        code: str,
        detail: str,
        errors: list[ProblemItem] | None = None,
        headers: dict[str, str] | None = None,
    ) -> None:
        super().__init__(detail)
        self.status = status
        self.code = code
        self.detail = detail
        self.errors = errors or []
        self.headers = headers or {}


def not_found(kind: str, ident: str, field: str | None = None) -> ProblemError:
    return ProblemError(
        404,
        "not-found",
        f"No {kind} with id {ident!r}.",
        [ProblemItem(field=field, code="not-found", message=f"unknown {kind} id {ident!r}")],
    )


def from_input_error(err: InputError, status: int = 422, field_prefix: str | None = None) -> ProblemError:
    """Map a planning_core :class:`InputError` to a problem naming its field/part/file."""
    fld = err.field
    if field_prefix and fld:
        fld = f"{field_prefix}.{fld}"
    elif field_prefix:
        fld = field_prefix
    if err.code in {"file-too-large", "too-many-parts", "too-many-faces"} or err.code.startswith("zip-"):
        status = 413 if err.code == "file-too-large" else status
    item = ProblemItem(field=fld, part=err.part, file=err.file, code=err.code, message=err.message)
    return ProblemError(status, err.code, err.message, [item])


# pydantic names the member of a union that failed inside ``loc`` ("float", "literal['m','mm']",
# "function-after[...]"); those are not request fields, so they are dropped from the path.
_UNION_TAG = re.compile(r"^([a-z_-]+\[.*\]|str|int|float|bool|list|dict|none|is-instance\[.*\])$")


def clean_loc(loc: tuple[Any, ...] | list[Any]) -> str | None:
    parts = [str(x) for x in loc if not (isinstance(x, str) and _UNION_TAG.match(x))]
    return ".".join(parts) or None


def validation_items(
    errors: list[Any], field_prefix: str | None = None, skip_root: bool = False
) -> list[ProblemItem]:
    """Problem items from pydantic errors, one per (field, code), union branches merged."""
    items: list[ProblemItem] = []
    seen: set[tuple[str | None, str]] = set()
    for e in errors:
        loc = list(e.get("loc", ()))
        if skip_root and loc and loc[0] in {"body", "query", "path", "header"} and len(loc) > 1:
            loc = loc[1:]
        fld = clean_loc(loc)
        if field_prefix:
            fld = f"{field_prefix}.{fld}" if fld else field_prefix
        code = str(e.get("type", "invalid"))
        if (fld, code) in seen:
            continue
        seen.add((fld, code))
        items.append(ProblemItem(field=fld, code=code, message=str(e.get("msg", "invalid"))))
    return items


def from_validation_error(err: ValidationError, field_prefix: str | None = None) -> ProblemError:
    items = validation_items(list(err.errors()), field_prefix)
    return ProblemError(422, "validation-error", "The request is not valid.", items)


def internal_error() -> ProblemError:
    """The 500 problem of an unexpected exception (its details go to the log, not the client)."""
    return ProblemError(500, "internal-error", "An internal error occurred; it has been logged.")


def problem_response(request: Request | None, problem: ProblemError) -> JSONResponse:
    title = HTTPStatus(problem.status).phrase if problem.status in HTTPStatus._value2member_map_ else "Error"
    body = Problem(
        type=TYPE_BASE + problem.code,
        title=title,
        status=problem.status,
        detail=problem.detail,
        instance=str(request.url.path) if request is not None else None,
        errors=problem.errors,
    )
    return JSONResponse(
        body.model_dump(mode="json"),
        status_code=problem.status,
        media_type=PROBLEM_JSON,
        headers=problem.headers,
    )


def install(app: FastAPI) -> None:
    """Register the handlers that turn every error into a problem document."""

    @app.exception_handler(ProblemError)
    async def _problem(request: Request, exc: ProblemError) -> JSONResponse:
        return problem_response(request, exc)

    @app.exception_handler(InputError)
    async def _input(request: Request, exc: InputError) -> JSONResponse:
        return problem_response(request, from_input_error(exc))

    @app.exception_handler(RequestValidationError)
    async def _validation(request: Request, exc: RequestValidationError) -> JSONResponse:
        items = validation_items(list(exc.errors()), skip_root=True)
        return problem_response(
            request, ProblemError(422, "validation-error", "The request is not valid.", items)
        )

    @app.exception_handler(RecursionError)
    async def _too_deep(request: Request, exc: RecursionError) -> JSONResponse:
        # json.loads of a body nested thousands deep (FastAPI parses before any handler runs)
        return problem_response(
            request,
            ProblemError(
                422,
                "body-too-deep",
                "The request body is nested too deeply to read.",
                [ProblemItem(field="body", code="too-deep", message="nested too deeply")],
            ),
        )

    @app.exception_handler(StarletteHTTPException)
    async def _http(request: Request, exc: StarletteHTTPException) -> JSONResponse:
        if exc.status_code == 400 and exc.detail == "There was an error parsing the body":
            # FastAPI's own JSON decoding failed (bad JSON, or nested too deep for the parser)
            return problem_response(
                request,
                ProblemError(
                    422,
                    "invalid-body",
                    "The request body could not be read as JSON (malformed, or nested too deeply).",
                    [ProblemItem(field="body", code="invalid-body", message="not readable as JSON")],
                ),
            )
        if exc.status_code == 400 and str(exc.detail).startswith("Part exceeded maximum size"):
            # Starlette caps every non-file multipart field (1 MiB) before our own manifest check
            return problem_response(
                request,
                ProblemError(
                    413,
                    "manifest-too-large",
                    f"A form field (the manifest) is larger than the multipart limit: {exc.detail}",
                    [ProblemItem(field="manifest", code="manifest-too-large", message=str(exc.detail))],
                ),
            )
        code = {404: "not-found", 405: "method-not-allowed", 401: "unauthorized"}.get(
            exc.status_code, "http-error"
        )
        detail = exc.detail if isinstance(exc.detail, str) else HTTPStatus(exc.status_code).phrase
        return problem_response(
            request, ProblemError(exc.status_code, code, detail, headers=dict(exc.headers or {}))
        )

    @app.exception_handler(Exception)
    async def _unhandled(request: Request, exc: Exception) -> JSONResponse:
        log.exception("unhandled error on %s %s", request.method, request.url.path)
        return problem_response(request, internal_error())
