"""Units, up axis, placements and welding, checked numerically on hand-made folders."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import trimesh

from planning_core.assembly import load_assembly
from planning_core.assembly.normalise import placement_matrix, up_axis_rotation


def _box(extents: tuple[float, float, float], centre: tuple[float, float, float]) -> trimesh.Trimesh:
    return trimesh.creation.box(extents=extents, transform=trimesh.transformations.translation_matrix(centre))


def _two_boxes(folder: Path, scale: float = 1.0) -> Path:
    """``low`` at file y in [-30, -10] (lowest along y), ``high`` at y in [0, 40]; units x ``scale``."""
    folder.mkdir(parents=True, exist_ok=True)
    _box((20 * scale, 20 * scale, 20 * scale), (0, -20 * scale, 5 * scale)).export(folder / "low.stl")
    _box((60 * scale, 40 * scale, 10 * scale), (0, 20 * scale, 0)).export(folder / "high.stl")
    return folder


@pytest.mark.parametrize("axis", ["+x", "-x", "+y", "-y", "+z", "-z"])
def test_up_axis_rotation_is_proper_and_maps_up_to_z(axis: str) -> None:
    R = up_axis_rotation(axis)[:3, :3]
    up = np.zeros(3)
    up["xyz".index(axis[1])] = 1.0 if axis[0] == "+" else -1.0
    assert np.allclose(R @ up, [0, 0, 1])
    assert np.linalg.det(R) == pytest.approx(1.0)
    assert np.allclose(R.T @ R, np.eye(3))


def test_minus_y_up_makes_the_lowest_along_minus_y_lowest_in_z(tmp_path: Path) -> None:
    folder = _two_boxes(tmp_path / "boxes")
    asm = load_assembly(folder, {"units": "mm", "up_axis": "-y"})
    low, high = asm.parts[asm.index_of("low")], asm.parts[asm.index_of("high")]
    # File up is -y: going "down" means going towards +y, so "high" (y in [0, 40], the
    # lowest part along -y) ends lowest in z and "low" (y in [-30, -10]) on top.
    assert high.bounds[0, 2] == pytest.approx(-0.040)
    assert asm.names[asm.base] == "high"
    assert low.bounds[1, 2] == pytest.approx(0.030)
    assert low.bounds[0, 2] == pytest.approx(0.010)
    # Metres, and the file's y extent (40 mm) is now along z, its z extent (10 mm) along y.
    assert np.allclose(high.bounds[1] - high.bounds[0], [0.060, 0.010, 0.040])
    assert asm.unit_scale == pytest.approx(1e-3) and asm.up_axis == "-y"
    assert np.allclose(high.transform[:3, :3], up_axis_rotation("-y")[:3, :3])


def test_plus_y_up(tmp_path: Path) -> None:
    folder = _two_boxes(tmp_path / "boxes", scale=0.001)  # already metres
    asm = load_assembly(folder, {"units": "m", "up_axis": "+y"})
    low, high = asm.parts[asm.index_of("low")], asm.parts[asm.index_of("high")]
    # +y up: the box lowest along y is lowest in z.
    assert low.bounds[0, 2] == pytest.approx(-0.030)
    assert high.bounds[1, 2] == pytest.approx(0.040)
    assert asm.names[asm.base] == "low"  # the only part touching the lowest plane


def test_unit_guess_is_recorded(tmp_path: Path) -> None:
    mm = load_assembly(_two_boxes(tmp_path / "mm"))  # ~80 units across -> mm
    assert mm.unit_scale == pytest.approx(1e-3)
    assert any("millimetres" in n for n in mm.notes)
    m = load_assembly(_two_boxes(tmp_path / "m", scale=0.001))
    assert m.unit_scale == 1.0
    assert any("metres" in n for n in m.notes)
    assert np.allclose(mm.bounds, m.bounds)


def test_numeric_units_and_inches(tmp_path: Path) -> None:
    folder = _two_boxes(tmp_path / "b")
    inch = load_assembly(folder, {"units": "in"})
    num = load_assembly(folder, {"units": 0.0254})
    assert np.allclose(inch.bounds, num.bounds)
    assert inch.bounds[1, 1] == pytest.approx(40 * 0.0254)


def test_no_recentring(tmp_path: Path) -> None:
    folder = tmp_path / "far"
    folder.mkdir()
    _box((1, 1, 1), (1000, 2000, 3000)).export(folder / "a.stl")
    _box((1, 1, 1), (1001, 2000, 3000)).export(folder / "b.stl")
    asm = load_assembly(folder, {"units": "mm"})
    assert np.allclose(asm.parts[0].mesh.bounds.mean(axis=0), [1.0, 2.0, 3.0])


def test_placements_applied_in_file_units_before_scaling(tmp_path: Path) -> None:
    folder = tmp_path / "p"
    folder.mkdir()
    _box((10, 20, 30), (0, 0, 0)).export(folder / "a.stl")
    _box((10, 10, 10), (0, 0, 0)).export(folder / "b.stl")
    asm = load_assembly(folder, {"units": "mm", "placements": {"a": [100, 0, 0, 0, 0, np.pi / 2]}})
    a = asm.parts[asm.index_of("a")]
    assert np.allclose(a.mesh.bounds.mean(axis=0), [0.1, 0, 0], atol=1e-9)
    # rz = 90 deg swaps the x and y extents.
    assert np.allclose(a.bounds[1] - a.bounds[0], [0.020, 0.010, 0.030])
    assert np.allclose(a.transform[:3, 3], [0.1, 0, 0])


def test_placement_euler_convention() -> None:
    T = placement_matrix([0, 0, 0, np.pi / 2, 0, np.pi / 2])
    # extrinsic xyz: first about x (y -> z), then about z (x -> y): y ends up on +z.
    assert np.allclose(T[:3, :3] @ [0, 1, 0], [0, 0, 1])
    assert np.allclose(T[:3, :3] @ [1, 0, 0], [0, 1, 0])


def test_welding_and_degenerate_faces(tmp_path: Path) -> None:
    folder = tmp_path / "w"
    folder.mkdir()
    box = _box((1, 1, 1), (0, 0, 0))
    soup = trimesh.Trimesh(box.triangles.reshape(-1, 3), np.arange(36).reshape(-1, 3), process=False)
    # Append a zero-area face.
    v = np.vstack([soup.vertices, [[0, 0, 0], [0, 0, 0], [0, 0, 0]]])
    f = np.vstack([soup.faces, [[36, 37, 38]]])
    trimesh.Trimesh(v, f, process=False).export(folder / "soup.stl")
    box.export(folder / "other.stl")
    asm = load_assembly(folder, {"units": "m"})
    soup_part = asm.parts[asm.index_of("soup")]
    assert len(soup_part.mesh.faces) == 12
    assert len(soup_part.mesh.vertices) == 8
    assert soup_part.mesh.is_watertight


def test_folder_manifest_json_is_used(tmp_path: Path) -> None:
    folder = _two_boxes(tmp_path / "with_manifest")
    (folder / "manifest.json").write_text(json.dumps({"units": "cm", "up_axis": "-y", "base": "high"}))
    asm = load_assembly(folder)
    assert asm.unit_scale == pytest.approx(0.01) and asm.up_axis == "-y"
    assert asm.names[asm.base] == "high"
    # An explicit manifest argument wins over the folder's file.
    asm2 = load_assembly(folder, {"units": "mm"})
    assert asm2.unit_scale == pytest.approx(1e-3) and asm2.up_axis == "+z"
