"""The browser UI at /ui in a real headless browser (Debian's chromium, driven by playwright),
against the real service (PostgreSQL, Redis, the API and a Celery worker as subprocesses):
sign in, upload step_as1, plan a small job, watch it finish, one Gantt bar per schedule task,
a bar selects its part in 3D, the playback reaches the makespan, a part left in place shows its
reason, API errors shown from their RFC 9457 detail, labels on every control, keyboard use, no
console errors. Screenshots are kept in out/ui-shots/ (1280x800 and 1920x1080).

A missing browser or UI build is a failure with a message, never a skip (scripts/test.sh
installs chromium and builds the UI).
"""

from __future__ import annotations

import json
import re
import shutil
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
from service_support import API_KEY_A, AS1_OPTIONS, REPO, Service

pytestmark = pytest.mark.integration

SHOTS = REPO / "out" / "ui-shots"
CHROMIUM = "/usr/bin/chromium"
# Headless flags that keep Chromium off the network (it has none here) and render WebGL in
# software (SwiftShader): the 3D view is drawn as on a machine without a GPU.
CHROMIUM_ARGS = [
    "--headless=new",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
]
JOB_TIMEOUT_MS = 180_000


def browser_or_fail() -> str:
    path = shutil.which("chromium") or (CHROMIUM if Path(CHROMIUM).exists() else None)
    if path is None:
        pytest.fail(
            "Debian's chromium is required for the UI test and is not installed "
            "(apt-get install chromium chromium-driver; scripts/test.sh installs it).",
            pytrace=False,
        )
    if not (REPO / "app" / "ui_dist" / "index.html").is_file():
        pytest.fail("the UI is not built (app/ui_dist): run scripts/build-ui.sh (needs npm)", pytrace=False)
    return path


@pytest.fixture(scope="module")
def client(service: Service) -> Iterator[httpx.Client]:
    with httpx.Client(base_url=service.base_url, headers={"X-API-Key": API_KEY_A}, timeout=120) as c:
        yield c


@pytest.fixture
def start_worker(service: Service) -> Iterator[Callable[[], None]]:
    """Starts a worker when called; it is stopped after the test (other modules need none)."""
    started: list[Any] = []
    yield lambda: started.append(service.start_worker())
    for proc in started:
        service.stop_worker(proc)


@pytest.fixture
def page(tmp_path: Path) -> Iterator[Any]:
    exe = browser_or_fail()
    from playwright.sync_api import expect, sync_playwright

    expect.set_options(timeout=30_000)  # a shared 2-core machine: imports take seconds
    SHOTS.mkdir(parents=True, exist_ok=True)
    with sync_playwright() as p:
        ctx = p.chromium.launch_persistent_context(
            str(tmp_path / "chromium-profile"),  # a fresh --user-data-dir
            executable_path=exe,
            args=CHROMIUM_ARGS,
            headless=True,
            viewport={"width": 1280, "height": 800},
        )
        try:
            pg = ctx.pages[0] if ctx.pages else ctx.new_page()
            pg.set_default_timeout(30_000)
            yield pg
        finally:
            ctx.close()


def unlabelled_controls(page: Any) -> list[str]:
    """Inputs, selects, textareas and buttons without an accessible name."""
    out = []
    for el in page.locator("input, select, textarea, button").all():
        if not el.is_visible():
            continue
        ident = el.get_attribute("id")
        named = (
            el.get_attribute("aria-label")
            or (el.evaluate("e => e.tagName") == "BUTTON" and el.inner_text().strip())
            or (ident and page.locator(f'label[for="{ident}"]').count())
            or el.evaluate("e => !!e.closest('label')")
        )
        if not named:
            out.append(el.evaluate("e => e.outerHTML.slice(0, 120)"))
    return out


def test_ui_plans_step_as1_end_to_end(
    service: Service,
    client: httpx.Client,
    page: Any,
    real_assemblies: Path,
    start_worker: Callable[[], None],
) -> None:
    from playwright.sync_api import expect

    errors: list[str] = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(f"page error: {e}"))

    # ---- sign in: a wrong key shows the API's detail, the right one (typed, Enter) signs in
    page.goto(service.base_url + "/ui")
    expect(page.locator("#signin")).to_be_visible()
    page.fill("#api-key", "not-a-key")
    page.click("#signin-button")
    expect(page.locator(".message.error")).to_contain_text("The API key is not valid.")
    assert page.evaluate("() => sessionStorage.getItem('disasm.apiKey')") is None
    assert errors and all("401" in e for e in errors), errors  # the refused request, nothing else
    errors.clear()
    expect(page.locator("#api-key")).to_be_focused()  # the refused key is selected: typing replaces it
    page.keyboard.type(API_KEY_A)
    page.keyboard.press("Enter")
    expect(page.locator("#upload-form")).to_be_visible()
    expect(page.locator(".message")).to_have_count(0)  # messages belong to the view they came with
    assert page.evaluate("() => sessionStorage.getItem('disasm.apiKey')") == API_KEY_A
    page.screenshot(path=str(SHOTS / "01-signed-in.png"))

    # ---- upload step_as1: the assembly in 3D, parts listed, details of a part
    page.set_input_files("#upload-file", str(real_assemblies / "step_as1" / "as1-oc-214.stp"))
    page.click("#upload-button")
    expect(page.locator("#assembly-meta")).to_contain_text("18 parts")
    expect(page.locator("#viewer canvas")).to_be_visible()
    expect(page.locator("#viewer .loading")).to_be_hidden(timeout=60_000)
    asm_id = page.url.rsplit("/", 1)[-1]
    expect(page.locator(f'#assembly-list a[data-id="{asm_id}"]')).to_have_count(1)
    page.select_option("#part-select", "nut_2")
    expect(page.locator("#part-name")).to_have_text("nut_2")
    expect(page.locator("#part-kind")).to_contain_text("fastener")
    expect(page.locator("#viewer")).to_have_attribute("data-selected-part", "nut_2")
    expect(page.locator("#part-fastens")).to_contain_text("rod_1")  # what it fixes, from model.glb
    page.screenshot(path=str(SHOTS / "02-assembly.png"))
    assert unlabelled_controls(page) == []

    # ---- an option above the server's cap: the 422 problem's detail is shown
    page.fill("#plan-options", json.dumps({"sequence": {"population": 100000}}))
    page.click("#plan-submit")
    expect(page.locator(".message.error")).to_contain_text("population")
    assert errors and all("422" in e for e in errors), errors
    errors.clear()
    page.locator(".message .close").first.click()

    # ---- a small job, without re-fixturing so that parts stay in place with their reasons
    page.uncheck("#plan-refixture")
    page.fill("#plan-options", json.dumps(AS1_OPTIONS))
    page.focus("#plan-submit")
    page.keyboard.press("Enter")
    expect(page.locator("#job-status")).to_be_visible()
    job_id = page.url.rsplit("/", 1)[-1]
    assert job_id.startswith("job_")
    expect(page.locator(f'#job-list li[data-id="{job_id}"]')).to_be_visible()
    # cancel from the job list: a second job, still queued (no worker yet), is cancelled at once
    spare = client.post("/v1/jobs", json={"assembly_id": asm_id, "options": AS1_OPTIONS}).json()["id"]
    page.locator(f'#job-list li[data-id="{spare}"] button', has_text="Cancel").click()
    expect(page.locator(f'#job-list li[data-id="{spare}"] .badge')).to_have_text("cancelled")
    start_worker()
    expect(page.locator(f'#job-list li[data-id="{job_id}"] .badge')).to_have_text(
        "succeeded", timeout=JOB_TIMEOUT_MS
    )
    expect(page.locator("#viewer")).to_have_attribute("data-duration", re.compile(r"\d"), timeout=60_000)
    plan = client.get(f"/v1/jobs/{job_id}/plan").json()
    tasks = plan["schedule"]["tasks"]
    makespan = plan["schedule"]["makespan_s"]
    expect(page.locator("#viewer .loading")).to_have_count(0)
    assert int(page.get_attribute("#viewer", "data-parts") or 0) == 18
    page.screenshot(path=str(SHOTS / "03-plan.png"))

    # ---- the Gantt: one bar per schedule task; a bar selects its step and its part in 3D
    expect(page.locator("#gantt .gantt-bar")).to_have_count(len(tasks))
    # the sequence level's front: one line per member over its four objectives, the chosen one
    expect(page.locator("#pareto polyline")).to_have_count(len(plan["pareto_front"]) + 1)
    objectives = ["difficulty", "efficiency", "priority", "allocation"]
    expect(page.locator("#pareto .pareto-label")).to_have_text(objectives)
    dis = [t for t in tasks if t["kind"] == "disassembly"]
    assert dis
    bar = page.locator(f'.gantt-bar[data-task="{dis[-1]["id"]}"]')
    bar.hover()
    expect(page.locator("#gantt-tooltip")).to_contain_text(dis[-1]["name"])
    bar.click()
    expect(page.locator("#viewer")).to_have_attribute("data-selected-part", dis[-1]["name"])
    expect(page.locator(".gantt-bar.selected")).to_have_attribute("data-task", dis[-1]["id"])
    expect(page.locator("#selected-part")).to_have_text(dis[-1]["name"])
    shown = float(page.get_attribute("#time", "data-time") or -1)
    assert shown == pytest.approx(dis[-1]["start_s"], abs=1e-6)  # the 3D shows the task's start
    page.screenshot(path=str(SHOTS / "04-bar-selected.png"))
    # keyboard: the first bar in time order, then the next one with the arrow key, Enter selects
    ordered = sorted(tasks, key=lambda t: (t["start_s"], t["id"]))
    page.locator(f'.gantt-bar[data-task="{ordered[0]["id"]}"]').focus()
    page.keyboard.press("ArrowRight")
    page.keyboard.press("Enter")
    expect(page.locator(".gantt-bar.selected")).to_have_attribute("data-task", ordered[1]["id"])

    # ---- playback reaches the makespan
    page.locator("#scrub").fill("0")
    expect(page.locator("#time")).to_contain_text("0.0 s /")
    page.select_option("#speed", "1")
    page.click("#play")
    expect(page.locator("#play")).to_have_attribute("aria-pressed", "true")
    expect(page.locator("#play")).to_have_text("Pause")
    page.select_option("#speed", "128")  # read every frame: the rest plays in well under a second
    expect(page.locator("#play")).to_have_attribute("aria-pressed", "false", timeout=60_000)
    assert float(page.get_attribute("#time", "data-time") or -1) == pytest.approx(makespan, abs=1e-6)
    expect(page.locator("#time")).to_contain_text(f"{makespan:.1f} s / {makespan:.1f} s")
    page.screenshot(path=str(SHOTS / "05-playback-end.png"))
    page.click("#frame-toggle")
    expect(page.locator("#frame-toggle")).to_have_text("Show the product")
    page.screenshot(path=str(SHOTS / "05b-whole-cell.png"))

    # ---- parts left in place: highlighted in 3D, listed with their reason
    not_planned = plan["coverage"]["not_planned"]
    assert not_planned, "the job was meant to leave parts in place"
    expect(page.locator("#not-planned li")).to_have_count(len(not_planned))
    assert page.get_attribute("#viewer", "data-not-planned") == str(len(not_planned))
    first = not_planned[0]
    page.locator(f'#not-planned button[data-part="{first["name"]}"]').click()
    expect(page.locator("#selected-reason")).to_contain_text(first["reason"])
    expect(page.locator("#viewer")).to_have_attribute("data-selected-part", first["name"])
    page.screenshot(path=str(SHOTS / "06-left-in-place.png"))
    assert unlabelled_controls(page) == []

    # ---- with vs without the rotary stage: the UI submits the other variant, then both side by
    # side (without the stage no nut of step_as1 faces a camera: that job fails at the motion level)
    page.click("#compare-run")
    expect(page.locator(".message.info")).to_contain_text("Submitted job")
    other = client.get("/v1/jobs", params={"limit": 1}).json()["items"][0]
    assert other["id"] != job_id and other["options"]["rotary_stage"] is False
    expect(page.locator(f'#job-list li[data-id="{other["id"]}"] .badge')).to_have_text(
        re.compile("succeeded|failed"), timeout=JOB_TIMEOUT_MS
    )
    page.click("#compare-open")  # the compare box filled in when that job ended
    expect(page.locator("#compare-grid section")).to_have_count(2)
    other_plan = client.get(f"/v1/jobs/{other['id']}/plan").json()
    other_sched = other_plan["schedule"]
    expect(page.locator("#compare-grid .cmp-makespan")).to_have_text(
        [f"{makespan:.1f} s", f"{other_sched['makespan_s']:.1f} s" if other_sched else "no schedule"]
    )
    expect(page.locator("#compare-grid .gantt")).to_have_count(2 if other_sched else 1)
    if other_plan["failure"]:
        expect(page.locator("#compare-grid .reason")).to_contain_text(other_plan["failure"]["reason"][:40])
    page.screenshot(path=str(SHOTS / "07-compare.png"))

    # ---- a large screen
    page.locator(f'#job-list li[data-id="{job_id}"] a').click()
    expect(page.locator("#viewer")).to_have_attribute("data-duration", re.compile(r"\d"), timeout=60_000)
    page.set_viewport_size({"width": 1920, "height": 1080})
    page.wait_for_timeout(300)
    page.screenshot(path=str(SHOTS / "08-plan-1920.png"))
    page.set_viewport_size({"width": 1280, "height": 800})

    # ---- back to the assembly: make the rod a target from its details (PATCH), shown at once
    assert client.get(f"/v1/jobs/{job_id}").json()["assembly_id"] == asm_id
    page.locator(f'#assembly-list a[data-id="{asm_id}"]').click()
    expect(page.locator("#viewer .loading")).to_be_hidden(timeout=60_000)
    page.select_option("#part-select", "rod_1")
    page.check("#edit-target")
    page.click("#edit-save")
    expect(page.locator(".message.info")).to_contain_text("Saved rod_1")
    expect(page.locator("#assembly-meta")).to_contain_text("targets rod_1")
    assert client.get(f"/v1/assemblies/{asm_id}").json()["targets"] == ["rod_1"]
    assert errors == [], errors
