"""glTF exports against the real service: ``GET /v1/assemblies/{id}/model.glb`` and
``GET /v1/jobs/{id}/animation.glb`` loaded back with pygltflib and trimesh (node count = parts,
sub-assembly tree kept, animation length = makespan), ``GET /v1/assemblies`` (the UI's list)."""

from __future__ import annotations

import io
import json
import shutil
import subprocess
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pygltflib
import pytest
import trimesh
from service_support import API_KEY_A, AS1_OPTIONS, REPO, Service, poll_job

pytestmark = pytest.mark.integration
AS1_PATH = Path("examples/assemblies/step_as1/as1-oc-214.stp")


@pytest.fixture(scope="module")
def client(service: Service) -> Iterator[httpx.Client]:
    with httpx.Client(base_url=service.base_url, headers={"X-API-Key": API_KEY_A}, timeout=120) as c:
        yield c


@pytest.fixture(scope="module")
def as1(client: httpx.Client, real_assemblies: Path) -> dict[str, Any]:
    path = real_assemblies / "step_as1" / "as1-oc-214.stp"
    with path.open("rb") as fh:
        r = client.post("/v1/assemblies", files={"file": (path.name, fh)})
    assert r.status_code == 201, r.text
    return r.json()  # type: ignore[no-any-return]


def khronos_validate(data: bytes, tmp_path: Path) -> dict[str, Any]:
    """The Khronos glTF validator's report (ui/tools/validate-gltf.mjs; installed by npm ci)."""
    node = shutil.which("node")
    if node is None or not (REPO / "ui" / "node_modules" / "gltf-validator").is_dir():
        pytest.fail(
            "the glTF validator needs Node.js and ui/node_modules (scripts/build-ui.sh)", pytrace=False
        )
    path = tmp_path / "export.glb"
    path.write_bytes(data)
    run = subprocess.run(
        [node, str(REPO / "ui" / "tools" / "validate-gltf.mjs"), str(path)],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=REPO / "ui",
    )
    assert run.stdout.strip(), run.stderr
    return json.loads(run.stdout.strip().splitlines()[-1])  # type: ignore[no-any-return]


def part_nodes(g: pygltflib.GLTF2) -> list[Any]:
    return [n for n in g.nodes if n.mesh is not None and "part" in (n.extras or {})]


def tree_paths(tree: dict[str, Any]) -> set[str]:
    out = {tree["path"]} if tree["path"] else set()
    for c in tree["children"]:
        out |= tree_paths(c)
    return out


def test_model_glb_has_every_part_as_a_named_node_in_its_subassembly(
    client: httpx.Client, as1: dict[str, Any], tmp_path: Path
) -> None:
    r = client.get(f"/v1/assemblies/{as1['id']}/model.glb")
    assert r.status_code == 200, r.text
    assert r.headers["content-type"] == "model/gltf-binary" and r.content[:4] == b"glTF"
    g = pygltflib.GLTF2.load_from_bytes(r.content)
    nodes = part_nodes(g)
    assert len(nodes) == len(as1["parts"]) == 18
    assert sorted(n.name for n in nodes) == sorted(p["name"] for p in as1["parts"])
    groups = {(n.extras or {}).get("subassembly") for n in g.nodes if n.mesh is None} - {None}
    assert groups == tree_paths(as1["subassemblies"])
    kinds = {p["name"]: p["label"]["kind"] for p in as1["parts"]}
    assert all(n.extras["kind"] == kinds[n.name] for n in nodes)
    # relations for the part details: the rod's end nut fixes the rod and touches it
    nut = next(n for n in nodes if n.name == "nut_2")
    assert "rod_1" in nut.extras["fastens"] and "rod_1" in nut.extras["contacts"]
    rod = next(n for n in nodes if n.name == "rod_1")
    assert "nut_2" in rod.extras["fastened_by"]
    scene = trimesh.load(io.BytesIO(r.content), file_type="glb")
    assert len(scene.graph.nodes_geometry) == 18
    report = khronos_validate(r.content, tmp_path)
    assert (report["errors"], report["warnings"]) == (0, 0), report
    assert 0.05 < float(max(scene.extents)) < 1.0  # metres, not millimetres
    again = client.get(f"/v1/assemblies/{as1['id']}/model.glb", headers={"If-None-Match": r.headers["etag"]})
    assert again.status_code == 304 and again.content == b""
    missing = client.get("/v1/assemblies/asm_nope/model.glb")
    assert missing.status_code == 404 and missing.json()["detail"] == "No assembly with id 'asm_nope'."


def test_assembly_list(client: httpx.Client, as1: dict[str, Any]) -> None:
    r = client.get("/v1/assemblies", params={"limit": 10})
    assert r.status_code == 200, r.text
    mine = [a for a in r.json()["items"] if a["id"] == as1["id"]]
    assert mine and len(mine[0]["parts"]) == 18 and mine[0]["base"] == as1["base"]
    assert client.get("/v1/assemblies", params={"limit": 100000}).status_code == 422
    assert httpx.get(str(client.base_url) + "/v1/assemblies").status_code == 401


def test_animation_glb_length_is_the_makespan(
    service: Service, client: httpx.Client, as1: dict[str, Any], tmp_path: Path
) -> None:
    r = client.post("/v1/jobs", json={"assembly_id": as1["id"], "options": AS1_OPTIONS})
    assert r.status_code == 202, r.text
    job = r.json()["id"]
    early = client.get(f"/v1/jobs/{job}/animation.glb")
    assert early.status_code == 409 and "not ready" in early.json()["detail"]
    worker = service.start_worker()
    try:
        body = poll_job(client, job, {"succeeded", "failed"}, 150, service)
    finally:
        service.stop_worker(worker)
    assert body["status"] == "succeeded", body["error"]
    plan = client.get(f"/v1/jobs/{job}/plan").json()
    makespan = plan["schedule"]["makespan_s"]
    r = client.get(f"/v1/jobs/{job}/animation.glb")
    assert r.status_code == 200, r.text
    g = pygltflib.GLTF2.load_from_bytes(r.content)
    assert len(part_nodes(g)) == len(as1["parts"])
    (anim,) = g.animations
    inputs = [g.accessors[s.input] for s in anim.samplers]
    assert max(a.max[0] for a in inputs) == pytest.approx(makespan, abs=1e-3)
    removed = {st["name"] for st in plan["sequence"]}
    for ph in plan["fixture_phases"]:
        removed |= {st["name"] for st in ph["sequence"]}
    animated = {g.nodes[c.target.node].name for c in anim.channels if c.target.path == "scale"}
    assert removed and animated == removed  # every removed part leaves, nothing else does
    # every pose of the product (the imported one, each re-fixture's) stands centred on the fixture
    from app.scene_sources import _load, product_poses
    from planning_core.cell import default_cell

    st = default_cell().stage
    asm = _load(str(REPO / AS1_PATH), AS1_PATH.name, None, {}, (2000, 3_000_000, 200 * 2**20))
    poses = product_poses(plan, asm, default_cell())
    assert len(poses) == 1 + len(plan["fixture_phases"])
    for ph, pose in zip([None, *plan["fixture_phases"]], poses, strict=True):
        present = ph["parts"] if ph else range(len(asm.parts))
        pts = np.vstack([asm.parts[i].mesh.vertices for i in present])
        world = pts @ pose.matrix[:3, :3].T + pose.matrix[:3, 3]
        assert world[:, 2].min() == pytest.approx(st.fixture_height_m, abs=1e-6)
        assert np.allclose((world.min(axis=0) + world.max(axis=0))[:2] / 2, 0, atol=1e-6)
    tcp = [n.name for n in g.nodes if n.name.startswith("tcp:")]
    assert tcp, "no tool path"
    scene = trimesh.load(io.BytesIO(r.content), file_type="glb")
    stage = next(n for n in g.nodes if n.name == "stage")
    assert {g.nodes[c].name for c in stage.children} >= {"stage body", "fixture", "product"}
    mesh_nodes = [n for n in scene.graph.nodes_geometry if n in {p["name"] for p in as1["parts"]}]
    assert len(mesh_nodes) == len(as1["parts"])
    report = khronos_validate(r.content, tmp_path)  # what any glTF viewer reads
    assert (report["errors"], report["warnings"], report["animations"]) == (0, 0, 1), report
    links = [n for n in g.nodes if (n.extras or {}).get("link")]
    assert {n.extras["arm"] for n in links} == {"kr16_a", "kr16_b"}  # the arms move too
