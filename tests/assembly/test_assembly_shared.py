"""Every shared real assembly loads with the right part count, units, axes and labels."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from planning_core.assembly import Assembly, FastenerType, PartKind, Tool, load_assembly

CR10 = {"units": "mm", "up_axis": "-y"}


@pytest.fixture(scope="module")
def as1(real_assemblies: Path) -> Assembly:
    return load_assembly(real_assemblies / "step_as1" / "as1-oc-214.stp")


@pytest.fixture(scope="module")
def controller_box(real_assemblies: Path) -> Assembly:
    return load_assembly(real_assemblies / "cr10" / "Controller_Box", CR10)


def test_as1_step_parts_and_fasteners(as1: Assembly) -> None:
    assert len(as1) == 18
    assert len(set(as1.names)) == 18
    kinds = [(p.label.kind, p.label.fastener_type) for p in as1.parts]
    assert kinds.count((PartKind.FASTENER, FastenerType.BOLT)) == 6
    assert kinds.count((PartKind.FASTENER, FastenerType.NUT)) == 8
    for p in as1.parts:
        if p.name.startswith(("bolt", "nut")):
            assert p.is_fastener and p.label.tool is Tool.DRIVER and p.label.source == "inferred"
            assert p.label.reason
        else:
            assert not p.is_fastener
    # The plate is the big flat part everything else stands on.
    assert as1.names[as1.base] == "plate_1"
    assert as1.parts[as1.base].label.kind is PartKind.BASE
    # cascadio gives metres: the AS1 plate is 180 x 150 mm.
    ext = as1.parts[as1.base].bounds[1] - as1.parts[as1.base].bounds[0]
    assert np.allclose(sorted(ext)[-2:], [0.15, 0.18], atol=1e-3)
    assert as1.unit_scale == 1.0 and as1.up_axis == "+z"


def test_as1_nested_placements_flattened(as1: Assembly) -> None:
    # Bolts of different sub-assemblies must land at different places (world transforms applied).
    centres = np.array([p.mesh.bounds.mean(axis=0) for p in as1.parts if p.name.startswith("bolt")])
    d = np.linalg.norm(centres[:, None] - centres[None], axis=-1)
    assert d[np.triu_indices(len(centres), 1)].min() > 1e-3
    assert all(np.isfinite(p.transform).all() for p in as1.parts)


def test_as1_manifest_units_do_not_rescale_step(real_assemblies: Path, as1: Assembly) -> None:
    asm = load_assembly(real_assemblies / "step_as1" / "as1-oc-214.stp", {"units": "mm", "base": "rod_1"})
    assert asm.unit_scale == 1.0 and np.allclose(asm.bounds, as1.bounds)
    assert any("ignored" in n for n in asm.notes)
    assert (
        asm.names[asm.base] == "rod_1" and asm.parts[asm.index_of("plate_1")].label.kind is PartKind.REGULAR
    )


@pytest.mark.parametrize(("folder", "count"), [("Y_limit_components", 6), ("Sprinkler_assembly", 17)])
def test_cr10_small_sets(real_assemblies: Path, folder: str, count: int) -> None:
    asm = load_assembly(real_assemblies / "cr10" / folder, CR10)
    assert len(asm) == count
    assert asm.names == sorted(asm.names)  # per-part folders are sorted by name
    _check_cr10_fasteners(asm)
    assert asm.scale < 1.0  # metres: these sub-assemblies are a few cm across


def _check_cr10_fasteners(asm: Assembly) -> None:
    for p in asm.parts:
        low = p.name.lower()
        if any(w in low for w in ("screw", "nut", "washer")) or low.startswith("m3x25-p"):
            assert p.is_fastener, p.name
            expected = (
                FastenerType.WASHER
                if "washer" in low
                else FastenerType.NUT
                if "nut" in low
                else FastenerType.SCREW
            )
            assert p.label.fastener_type is expected, p.name
        else:
            assert not p.is_fastener, p.name


def test_cr10_controller_box(controller_box: Assembly) -> None:
    asm = controller_box
    assert len(asm) == 49
    _check_cr10_fasteners(asm)
    n_screws = sum(p.label.fastener_type is FastenerType.SCREW for p in asm.parts)
    n_nuts = sum(p.label.fastener_type is FastenerType.NUT for p in asm.parts)
    assert (n_screws, n_nuts) == (33, 2)
    # Metres: the box is tens of centimetres across, not hundreds of metres.
    ext = asm.bounds[1] - asm.bounds[0]
    assert np.all(ext > 0.1) and np.all(ext < 0.5)
    assert asm.unit_scale == pytest.approx(1e-3)


def test_cr10_controller_box_base_and_up_axis(controller_box: Assembly) -> None:
    asm = controller_box
    # The Casing: the largest part among those touching the lowest plane after the
    # -y -> +z rotation (the Bottom_cover touches it too but is a thin, light sheet).
    assert asm.names[asm.base] == "Casing"
    casing = asm.parts[asm.base]
    assert casing.bounds[0, 2] == pytest.approx(asm.bounds[0, 2], abs=0.01 * asm.scale)
    # The cover closes the box from below (-y in the file is down, now -z).
    cover = asm.parts[asm.index_of("Bottom_cover")]
    assert cover.bounds[0, 2] <= casing.bounds[0, 2] + 0.01 * asm.scale
    assert cover.label.tool is Tool.SUCTION  # large exposed flat sheet, light


def test_asap_beam_with_placements(real_assemblies: Path) -> None:
    folder = real_assemblies / "asap_beam"
    cfg = json.loads((folder / "config.json").read_text())
    manifest = {"units": "cm", "placements": {k: v["final_state"] for k, v in cfg.items()}}
    asm = load_assembly(folder, manifest)
    assert asm.names == ["0", "1", "2", "3", "6"]
    # Parts are stored centred: placed, each part's centre sits at its final position.
    for p in asm.parts:
        centre = p.mesh.bounds.mean(axis=0)
        assert np.allclose(centre, np.array(cfg[p.name]["final_state"][:3]) * 0.01, atol=0.01)
    raw = load_assembly(folder, {"units": "cm"})
    assert all(np.allclose(p.mesh.bounds.mean(axis=0), 0, atol=0.01) for p in raw.parts)
    # Assembled: the posts (2, 3) stand on the ground plane with the base beam (6) and
    # their tops are jointed into the top beams (0, 1) (the z ranges interleave).
    z = {p.name: p.bounds[:, 2] for p in asm.parts}
    assert z["2"][0] == pytest.approx(z["6"][0], abs=0.002)
    assert z["0"][0] < z["2"][1] <= z["0"][1] + 0.002
    assert z["1"][0] < z["3"][1] <= z["1"][1] + 0.002
    assert asm.names[asm.base] == "6"


def test_ikea_sets(real_assemblies: Path) -> None:
    folders = sorted(p for p in (real_assemblies / "ikea").glob("*/*") if p.is_dir())
    assert len(folders) >= 6
    for folder in folders:
        asm = load_assembly(folder, {"units": "m", "up_axis": "+y"})
        assert len(asm) == len(list(folder.glob("*.obj"))), folder
        assert 10 <= len(asm) <= 19
        assert not any(p.is_fastener for p in asm.parts), folder  # README: no fasteners
        assert 0.3 < asm.scale < 5.0  # furniture, metres
        assert sum(p.label.kind is PartKind.BASE for p in asm.parts) == 1
