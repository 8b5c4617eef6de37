"""The browser UI at ``/ui``: static files built from ``ui/`` (vite) into ``app/ui_dist``.

``scripts/bootstrap.sh`` builds it with npm from ``ui/package-lock.json``; nothing is loaded
from elsewhere at run time (the page's Content-Security-Policy allows only this origin, see
``app.headers``). Without a build, ``/ui`` answers a 503 problem saying how to build it.
"""

from __future__ import annotations

from pathlib import Path

from fastapi import FastAPI
from fastapi.responses import RedirectResponse
from fastapi.staticfiles import StaticFiles

from app.problems import ProblemError

UI_DIR = Path(__file__).resolve().parent / "ui_dist"
UI_PREFIX = "/ui"


def install(app: FastAPI, ui_dir: Path = UI_DIR) -> None:
    @app.get(UI_PREFIX, include_in_schema=False)
    def ui_root() -> RedirectResponse:
        return RedirectResponse(UI_PREFIX + "/", status_code=307)

    if (ui_dir / "index.html").is_file():
        app.mount(UI_PREFIX + "/", StaticFiles(directory=ui_dir, html=True), name="ui")
        return

    @app.get(UI_PREFIX + "/{path:path}", include_in_schema=False)
    def ui_missing(path: str) -> None:
        raise ProblemError(
            503,
            "ui-not-built",
            f"The browser UI is not built ({ui_dir} has no index.html): run scripts/bootstrap.sh, "
            "which builds it from ui/ with npm (Node.js 20+).",
        )
