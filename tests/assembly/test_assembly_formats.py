"""Scene formats (GLB, OBJ groups, STEP via the shared file), ZIPs and single files."""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np
import pytest
import trimesh

from planning_core.assembly import load_assembly
from planning_core.errors import InputError


def _scene() -> tuple[trimesh.Scene, dict[str, np.ndarray]]:
    scene = trimesh.Scene()
    placements = {
        "housing": trimesh.transformations.translation_matrix([0.0, 0.0, 0.05]),
        "lid": trimesh.transformations.rotation_matrix(np.pi / 2, [0, 0, 1], [0, 0, 0])
        @ trimesh.transformations.translation_matrix([0.0, 0.0, 0.12]),
        "M4x10_screw": trimesh.transformations.translation_matrix([0.02, 0.0, 0.13]),
    }
    geoms = {
        "housing": trimesh.creation.box(extents=[0.2, 0.1, 0.1]),
        "lid": trimesh.creation.box(extents=[0.1, 0.2, 0.02]),
        "M4x10_screw": trimesh.creation.cylinder(radius=0.002, height=0.01),
    }
    for name, mesh in geoms.items():
        scene.add_geometry(mesh, node_name=name, geom_name=name + "_geom", transform=placements[name])
    return scene, placements


def test_glb_roundtrip_keeps_names_and_transforms(tmp_path: Path) -> None:
    scene, placements = _scene()
    path = tmp_path / "product.glb"
    scene.export(path)
    asm = load_assembly(path, {"up_axis": "+z"})  # written z-up by us: say so
    assert sorted(asm.names) == sorted(placements)
    for name, T in placements.items():
        part = asm.parts[asm.index_of(name)]
        assert np.allclose(part.transform, T, atol=1e-6), name
    lid = asm.parts[asm.index_of("lid")]
    assert np.allclose(lid.bounds[1] - lid.bounds[0], [0.2, 0.1, 0.02], atol=1e-6)  # rotated 90 deg
    assert asm.parts[asm.index_of("M4x10_screw")].is_fastener
    assert asm.unit_scale == 1.0  # glTF is metres by specification


def test_glb_default_up_axis_is_plus_y(tmp_path: Path) -> None:
    scene, _ = _scene()
    path = tmp_path / "product.glb"
    scene.export(path)
    asm = load_assembly(path)
    assert asm.up_axis == "+y"
    assert any("specification" in n for n in asm.notes)
    housing = asm.parts[asm.index_of("housing")]
    # file z extent 0.1 (centre z 0.05) now along -y; file y extent 0.1 now along z.
    assert np.allclose(housing.mesh.bounds.mean(axis=0), [0.0, -0.05, 0.0], atol=1e-6)


def test_gltf_with_external_buffers(tmp_path: Path) -> None:
    scene, placements = _scene()
    for name, data in scene.export(file_type="gltf").items():
        (tmp_path / name).write_bytes(data)
    asm = load_assembly(tmp_path / "model.gltf", {"up_axis": "+z"})
    assert sorted(asm.names) == sorted(placements)
    housing = asm.parts[asm.index_of("housing")]
    assert np.allclose(housing.mesh.bounds.mean(axis=0), [0, 0, 0.05], atol=1e-6)


def test_obj_objects_become_parts(tmp_path: Path) -> None:
    path = tmp_path / "two.obj"
    a = trimesh.creation.box(extents=[1, 1, 1])
    b = trimesh.creation.box(
        extents=[1, 1, 1], transform=trimesh.transformations.translation_matrix([2, 0, 0])
    )
    lines: list[str] = []
    offset = 0
    for name, mesh in (("left_block", a), ("right_block", b)):
        lines.append(f"o {name}")
        lines += [f"v {x} {y} {z}" for x, y, z in mesh.vertices]
        lines += [f"f {i + 1 + offset} {j + 1 + offset} {k + 1 + offset}" for i, j, k in mesh.faces]
        offset += len(mesh.vertices)
    path.write_text("\n".join(lines) + "\n")
    asm = load_assembly(path, {"units": "m"})
    assert len(asm) == 2
    assert {"left_block", "right_block"} == set(asm.names)
    right = asm.parts[asm.index_of("right_block")]
    assert np.allclose(right.mesh.bounds.mean(axis=0), [2, 0, 0])


def _write_folder(folder: Path) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    trimesh.creation.box(extents=[0.3, 0.3, 0.02]).export(folder / "plate.stl")
    trimesh.creation.box(
        extents=[0.1, 0.1, 0.1], transform=trimesh.transformations.translation_matrix([0, 0, 0.06])
    ).export(folder / "block.ply")
    return folder


def test_zip_of_folder_with_wrapper_directory(tmp_path: Path) -> None:
    folder = _write_folder(tmp_path / "src")
    (folder / "manifest.json").write_text('{"units": "m", "base": "plate", "targets": ["block"]}')
    zpath = tmp_path / "product.zip"
    with zipfile.ZipFile(zpath, "w", zipfile.ZIP_DEFLATED) as zf:
        for f in sorted(folder.iterdir()):
            zf.write(f, f"product/{f.name}")
    asm = load_assembly(zpath)
    assert asm.names == ["block", "plate"]
    assert asm.names[asm.base] == "plate" and asm.targets == [asm.index_of("block")]
    assert asm.parts[asm.base].label.source == "manifest"
    assert asm.name == "product"


def test_zip_with_one_step_file_and_manifest(tmp_path: Path, real_assemblies: Path) -> None:
    zpath = tmp_path / "as1.zip"
    with zipfile.ZipFile(zpath, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.write(real_assemblies / "step_as1" / "as1-oc-214.stp", "as1/as1-oc-214.stp")
        zf.writestr("as1/manifest.json", '{"targets": ["rod_1"], "tools": {"rod_1": "suction"}}')
    asm = load_assembly(zpath)
    assert len(asm) == 18
    assert asm.targets == [asm.index_of("rod_1")]
    assert asm.parts[asm.index_of("rod_1")].label.tool.value == "suction"


def test_zip_temp_dir_is_cleaned(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import tempfile

    folder = _write_folder(tmp_path / "src")
    zpath = tmp_path / "p.zip"
    with zipfile.ZipFile(zpath, "w") as zf:
        for f in folder.iterdir():
            zf.write(f, f.name)
    scratch = tmp_path / "scratch"
    scratch.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(scratch))
    load_assembly(zpath, {"units": "m"})
    assert list(scratch.iterdir()) == []


def test_single_stl_is_one_part_and_rejected(tmp_path: Path) -> None:
    path = tmp_path / "one.stl"
    trimesh.creation.box().export(path)
    with pytest.raises(InputError) as err:
        load_assembly(path)
    assert err.value.code == "empty-geometry"
    assert "at least 2" in err.value.message
    ply = tmp_path / "one.ply"
    trimesh.creation.box().export(ply)
    with pytest.raises(InputError) as err:
        load_assembly(ply)
    assert err.value.code == "empty-geometry"


def test_duplicate_stems_are_deduplicated(tmp_path: Path) -> None:
    folder = tmp_path / "dup"
    folder.mkdir()
    trimesh.creation.box().export(folder / "part.stl")
    trimesh.creation.box(transform=trimesh.transformations.translation_matrix([3, 0, 0])).export(
        folder / "part.ply"
    )
    asm = load_assembly(folder, {"units": "m"})
    # Sorted by (stem, suffix): part.ply keeps the name, part.stl becomes part_2.
    assert asm.names == ["part", "part_2"]
    assert np.allclose(asm.parts[0].mesh.bounds.mean(axis=0), [3, 0, 0])


def test_loading_is_deterministic(tmp_path: Path) -> None:
    folder = _write_folder(tmp_path / "d")
    a = load_assembly(folder)
    b = load_assembly(folder)
    assert a.names == b.names
    assert all(
        np.array_equal(p.mesh.vertices, q.mesh.vertices) for p, q in zip(a.parts, b.parts, strict=True)
    )
    assert [p.label.to_dict() for p in a.parts] == [p.label.to_dict() for p in b.parts]


def test_zip_member_with_a_nul_in_its_name_is_skipped_with_a_note(tmp_path: Path) -> None:
    """zipfile cuts such a name at the NUL; the member is not read and the notes say so."""
    import io

    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        for i in range(2):
            box = trimesh.creation.box([0.01, 0.01, 0.01])
            box.apply_translation([0.0, 0.0, 0.01 * i])
            z.writestr(f"cube{i}.stl", box.export(file_type="stl"))
        z.writestr("evilXname.stl", box.export(file_type="stl"))
    path = tmp_path / "nul.zip"
    path.write_bytes(buf.getvalue().replace(b"evilXname", b"evil\x00name"))  # same length: offsets hold
    a = load_assembly(path)
    assert sorted(p.name for p in a.parts) == ["cube0", "cube1"]
    assert any("evil\\0name.stl" in n and "NUL" in n for n in a.notes), a.notes
