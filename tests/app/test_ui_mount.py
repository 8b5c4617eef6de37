"""app.ui: the built UI served at /ui with its own CSP; without a build a 503 problem says how."""

from __future__ import annotations

from pathlib import Path

from fastapi import FastAPI
from fastapi.testclient import TestClient

from app import problems, ui
from app.headers import STRICT_CSP, UI_CSP, SecurityHeaders


def make(ui_dir: Path) -> TestClient:
    app = FastAPI()
    problems.install(app)
    ui.install(app, ui_dir)
    app.add_middleware(SecurityHeaders)

    @app.get("/v1/x")
    def x() -> dict[str, int]:
        return {"x": 1}

    return TestClient(app)


def test_built_ui_is_served_with_the_ui_policy(tmp_path: Path) -> None:
    (tmp_path / "assets").mkdir()
    (tmp_path / "index.html").write_text("<!doctype html><title>ui</title>")
    (tmp_path / "assets" / "a.js").write_text("console.log(1)")
    c = make(tmp_path)
    r = c.get("/ui", follow_redirects=False)
    assert r.status_code == 307 and r.headers["location"] == "/ui/"
    r = c.get("/ui/")
    assert r.status_code == 200 and "<title>ui</title>" in r.text
    assert r.headers["content-security-policy"] == UI_CSP.decode()
    assert "script-src 'self'" in r.headers["content-security-policy"]
    assert c.get("/ui/assets/a.js").headers["content-type"].startswith("text/javascript")
    assert c.get("/v1/x").headers["content-security-policy"] == STRICT_CSP.decode()  # the API keeps its own


def test_missing_build_is_a_503_problem_saying_how_to_build(tmp_path: Path) -> None:
    r = make(tmp_path / "nothing").get("/ui/")
    assert r.status_code == 503
    assert r.headers["content-type"].startswith("application/problem+json")
    assert "scripts/bootstrap.sh" in r.json()["detail"] and "npm" in r.json()["detail"]
