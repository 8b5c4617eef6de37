"""Shared pieces of the v1 routes: problem responses for the OpenAPI document, ETags, paging."""

from __future__ import annotations

from typing import Any

from fastapi import Request, Response

from app.problems import PROBLEM_JSON, Problem, ProblemError, ProblemItem

_PROBLEM = {"model": Problem, "content": {PROBLEM_JSON: {}}}


def problems(*codes: int) -> dict[int | str, dict[str, Any]]:
    """``responses=`` entry documenting problem+json answers (401 and 422 always apply)."""
    out: dict[int | str, dict[str, Any]] = {}
    for code in sorted({401, 422, *codes}):
        out[code] = dict(_PROBLEM)
    return out


def check_page_limit(limit: int, page_size_max: int) -> None:
    """422 ``page-too-large`` naming ``limit`` when a list asks for more than the server's
    ``DISASM_PAGE_SIZE_MAX`` (the query's own bound is the documented maximum)."""
    if limit > page_size_max:
        raise ProblemError(
            422,
            "page-too-large",
            f"limit may be at most {page_size_max}.",
            [ProblemItem(field="limit", code="page-too-large", message="too large")],
        )


def etag_for(sha256: str) -> str:
    return f'"{sha256}"'


def not_modified(request: Request, etag: str) -> bool:
    """True when ``If-None-Match`` names ``etag`` (weak comparison, ``*`` matches)."""
    header = request.headers.get("if-none-match")
    if not header:
        return False
    for candidate in header.split(","):
        c = candidate.strip()
        if c == "*" or c.removeprefix("W/") == etag:
            return True
    return False


def document_response(
    request: Request, content: str | bytes, sha256: str, media_type: str, filename: str | None = None
) -> Response:
    """A stored document with its ETag; 304 without a body when the client has it."""
    etag = etag_for(sha256)
    headers = {"ETag": etag, "Cache-Control": "private, no-cache"}
    if filename:
        headers["Content-Disposition"] = f'inline; filename="{filename}"'
    if not_modified(request, etag):
        return Response(status_code=304, headers=headers)
    return Response(content=content, media_type=media_type, headers=headers)
