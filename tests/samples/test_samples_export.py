"""Export to per-part STL + manifest.json, and the round trip through the real loader."""

from __future__ import annotations

import json
import zipfile

import numpy as np
import pytest

from planning_core.assembly import load_assembly
from planning_core.assembly.manifest import Manifest
from planning_core.samples import export_assembly, export_zip, fig3_example, generate_product


@pytest.fixture(scope="module")
def product():
    return generate_product(60, seed=11)


def _same_geometry(a, b) -> None:
    assert sorted(a.names) == sorted(b.names)
    by_name = {p.name: p for p in b.parts}
    for p in a.parts:
        q = by_name[p.name]
        assert q.label.kind == p.label.kind, p.name
        assert q.label.tool == p.label.tool, p.name
        assert q.label.fastener_type == p.label.fastener_type, p.name
        # STL stores float32: compare the distinct vertices to ~0.1 micrometre.
        va = np.unique(np.round(np.asarray(p.mesh.vertices), 7), axis=0)
        vb = np.unique(np.round(np.asarray(q.mesh.vertices), 7), axis=0)
        assert va.shape == vb.shape, p.name
        assert np.abs(va - vb).max() < 1e-6, p.name
        assert abs(q.mesh.volume - p.mesh.volume) < 1e-3 * abs(p.mesh.volume), p.name
    assert b.parts[b.base].name == a.parts[a.base].name
    assert [b.parts[i].name for i in b.targets] == [a.parts[i].name for i in a.targets]


def test_folder_files_and_manifest(product, tmp_path):
    out = export_assembly(product, tmp_path / "prod")
    stls = sorted(p.name for p in out.glob("*.stl"))
    assert stls == sorted(f"{n}.stl" for n in product.names)
    for p in product.parts[:5]:
        data = (out / f"{p.name}.stl").read_bytes()
        assert len(data) == 84 + 50 * len(p.mesh.faces)  # binary STL
        assert int.from_bytes(data[80:84], "little") == len(p.mesh.faces)
    manifest = Manifest.model_validate(json.loads((out / "manifest.json").read_text()))
    assert manifest.units == "m" and manifest.up_axis == "+z"
    assert manifest.base == "base_chassis" and manifest.targets == ["motor"]
    assert set(manifest.labels) == set(product.names) == set(manifest.tools)


def test_round_trip_through_loader(product, tmp_path):
    out = export_assembly(product, tmp_path / "prod")
    _same_geometry(product, load_assembly(out))


def test_zip_round_trip_fig3(tmp_path):
    a = fig3_example()
    z = export_zip(a, tmp_path / "fig3.zip")
    with zipfile.ZipFile(z) as zf:
        assert sorted(zf.namelist()) == sorted([*(f"{n}.stl" for n in a.names), "manifest.json"])
    b = load_assembly(z)
    _same_geometry(a, b)
    assert all(p.label.source == "manifest" for p in b.parts)
