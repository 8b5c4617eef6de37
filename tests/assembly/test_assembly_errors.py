"""Every bad input gets an InputError with its stable code (files built in tmp_path)."""

from __future__ import annotations

import json
import stat
import zipfile
from pathlib import Path

import numpy as np
import pytest
import trimesh

from planning_core.assembly import ImportLimits, load_assembly, load_manifest
from planning_core.errors import InputError


def _code(call: object, *args: object, **kwargs: object) -> InputError:
    with pytest.raises(InputError) as err:
        call(*args, **kwargs)  # type: ignore[operator]
    assert err.value.message  # a sentence for a human, never empty
    return err.value


def _folder(tmp_path: Path, n: int = 2) -> Path:
    folder = tmp_path / "parts"
    folder.mkdir(exist_ok=True)
    for i in range(n):
        trimesh.creation.box(transform=trimesh.transformations.translation_matrix([2.0 * i, 0, 0])).export(
            folder / f"part_{i:02d}.stl"
        )
    return folder


def test_unsupported_format(tmp_path: Path) -> None:
    path = tmp_path / "points.xyz"
    path.write_text("0 0 0\n1 1 1\n")
    err = _code(load_assembly, path)
    assert err.code == "unsupported-format" and err.file == "points.xyz"


def test_corrupt_stl_names_the_file(tmp_path: Path) -> None:
    folder = _folder(tmp_path)
    (folder / "broken.stl").write_bytes(b"\x00garbage that is no STL" * 7)
    err = _code(load_assembly, folder)
    assert err.code == "corrupt-file" and err.file == "broken.stl"
    assert "broken.stl" in str(err)


def test_corrupt_ascii_stl(tmp_path: Path) -> None:
    folder = _folder(tmp_path)
    (folder / "bad.stl").write_text(
        "solid x\nfacet normal 0 0 1\nouter loop\nvertex 1 2\nendloop\nendfacet\nendsolid x\n"
    )
    assert _code(load_assembly, folder).code == "corrupt-file"


def test_corrupt_step(tmp_path: Path) -> None:
    path = tmp_path / "broken.step"
    path.write_text("ISO-10303-21;\nHEADER;\nthis is not step\n")
    err = _code(load_assembly, path)
    assert err.code == "corrupt-file" and err.file == "broken.step"


def test_corrupt_zip(tmp_path: Path) -> None:
    path = tmp_path / "x.zip"
    path.write_bytes(b"PK\x03\x04 not really a zip")
    assert _code(load_assembly, path).code == "corrupt-file"


def test_nan_vertices_name_the_part(tmp_path: Path) -> None:
    folder = _folder(tmp_path)
    box = trimesh.creation.box()
    v = box.vertices.copy()
    v[3, 1] = np.nan
    trimesh.Trimesh(v, box.faces, process=False).export(folder / "nan_part.stl")
    err = _code(load_assembly, folder, {"units": "m"})
    assert err.code == "nan-geometry" and err.part == "nan_part"


def test_part_without_faces(tmp_path: Path) -> None:
    folder = _folder(tmp_path)
    (folder / "empty.stl").write_bytes(b"\x00" * 80 + np.uint32(0).tobytes())  # valid binary STL, 0 faces
    err = _code(load_assembly, folder)
    assert err.code == "empty-geometry" and err.part == "empty"


def test_only_degenerate_faces(tmp_path: Path) -> None:
    folder = _folder(tmp_path)
    flat = trimesh.Trimesh([[0, 0, 0], [1, 0, 0], [2, 0, 0]], [[0, 1, 2]], process=False)
    flat.export(folder / "line.stl")
    assert _code(load_assembly, folder, {"units": "m"}).code == "empty-geometry"


def test_fewer_than_two_parts(tmp_path: Path) -> None:
    assert _code(load_assembly, _folder(tmp_path, n=1)).code == "empty-geometry"
    assert _code(load_assembly, tmp_path / "nothing_here").code == "file-not-found"
    assert _code(load_assembly, tmp_path / "missing.stl").code == "file-not-found"
    empty = tmp_path / "empty_dir"
    empty.mkdir()
    assert _code(load_assembly, empty).code == "empty-geometry"


def _zip(path: Path, members: dict[str, bytes], symlink: str | None = None) -> Path:
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        for name, data in members.items():
            zf.writestr(name, data)
        if symlink:
            info = zipfile.ZipInfo(symlink)
            info.external_attr = (stat.S_IFLNK | 0o777) << 16
            zf.writestr(info, "/etc/passwd")
    return path


def _stl_bytes() -> bytes:
    return trimesh.creation.box().export(file_type="stl")  # type: ignore[no-any-return]


@pytest.mark.parametrize(
    ("member", "symlink"),
    [("../evil.stl", None), ("/abs/evil.stl", None), ("a/../../evil.stl", None), (None, "link.stl")],
)
def test_zip_unsafe_paths(tmp_path: Path, member: str | None, symlink: str | None) -> None:
    members = {"ok_a.stl": _stl_bytes(), "ok_b.stl": _stl_bytes()}
    if member:
        members[member] = _stl_bytes()
    path = _zip(tmp_path / "unsafe.zip", members, symlink)
    err = _code(load_assembly, path)
    assert err.code == "zip-unsafe-path"
    assert not (tmp_path / "evil.stl").exists()


def test_zip_bomb_ratio(tmp_path: Path) -> None:
    path = _zip(tmp_path / "bomb.zip", {"a.stl": _stl_bytes(), "zeros.stl": b"\x00" * 5_000_000})
    err = _code(load_assembly, path)
    assert err.code == "zip-too-large" and "zeros.stl" in err.message


def test_zip_uncompressed_total_and_member_count(tmp_path: Path) -> None:
    path = _zip(tmp_path / "big.zip", {f"p{i}.stl": _stl_bytes() for i in range(5)})
    total = 5 * len(_stl_bytes())
    assert _code(load_assembly, path, limits=ImportLimits(max_zip_uncompressed_bytes=total - 1)).code == (
        "zip-too-large"
    )
    assert _code(load_assembly, path, limits=ImportLimits(max_zip_members=4)).code == "zip-too-large"
    assert len(load_assembly(path, {"units": "m"})) == 5


def test_zip_lying_directory_is_caught_while_streaming(tmp_path: Path) -> None:
    """A member whose directory entry under-states its size is stopped during extraction."""
    path = _zip(tmp_path / "liar.zip", {"a.stl": _stl_bytes(), "b.stl": _stl_bytes()})
    data = bytearray(path.read_bytes())
    with zipfile.ZipFile(path) as zf:
        info = zf.getinfo("b.stl")
    # Patch the central-directory "uncompressed size" field of b.stl (offset 24) to 10 bytes.
    header = data.find(b"b.stl", data.find(b"PK\x01\x02")) - 46
    assert data[header : header + 4] == b"PK\x01\x02"
    data[header + 24 : header + 28] = (10).to_bytes(4, "little")
    path.write_bytes(bytes(data))
    with zipfile.ZipFile(path) as zf:
        assert zf.getinfo("b.stl").file_size == 10 != info.file_size
    err = _code(load_assembly, path, limits=ImportLimits(max_zip_ratio=1e9))
    assert err.code in ("zip-too-large", "corrupt-file")


def test_too_many_parts(tmp_path: Path) -> None:
    folder = _folder(tmp_path, n=4)
    err = _code(load_assembly, folder, limits=ImportLimits(max_parts=3))
    assert err.code == "too-many-parts" and err.details["parts"] == 4


def test_too_many_faces(tmp_path: Path) -> None:
    folder = _folder(tmp_path, n=3)  # 12 faces each
    assert _code(load_assembly, folder, limits=ImportLimits(max_faces_total=30)).code == "too-many-faces"
    assert len(load_assembly(folder, limits=ImportLimits(max_faces_total=36))) == 3


def test_file_too_large(tmp_path: Path) -> None:
    folder = _folder(tmp_path)
    size = (folder / "part_00.stl").stat().st_size
    err = _code(load_assembly, folder, limits=ImportLimits(max_file_bytes=size - 1))
    assert err.code == "file-too-large"
    glb = tmp_path / "x.glb"
    trimesh.Scene([trimesh.creation.box(), trimesh.creation.icosphere()]).export(glb)
    assert _code(load_assembly, glb, limits=ImportLimits(max_file_bytes=100)).code == "file-too-large"


@pytest.mark.parametrize("key", ["base", "targets", "labels", "tools", "placements"])
def test_manifest_unknown_part(tmp_path: Path, key: str) -> None:
    value: object = {
        "base": "ghost",
        "targets": ["ghost"],
        "labels": {"ghost": {"kind": "fastener"}},
        "tools": {"ghost": "suction"},
        "placements": {"ghost": [0, 0, 0, 0, 0, 0]},
    }[key]
    err = _code(load_assembly, _folder(tmp_path), {key: value})
    assert err.code == "unknown-part" and err.part == "ghost"
    assert "ghost" in err.message


def test_invalid_manifest(tmp_path: Path) -> None:
    bad_json = tmp_path / "m.json"
    bad_json.write_text('{"units": "mm",,}')
    err = _code(load_manifest, bad_json)
    assert err.code == "invalid-manifest" and err.file == "m.json" and "line 1" in err.message
    err = _code(load_manifest, {"units": "furlong"})
    assert err.code == "invalid-manifest" and err.field == "units"
    err = _code(load_manifest, {"labels": {"a": {"kind": "sprocket"}}})
    assert err.code == "invalid-manifest" and err.field == "labels.a.kind"
    err = _code(load_manifest, {"up_axis": "up"})
    assert err.field == "up_axis"
    err = _code(load_manifest, {"colour": "red"})
    assert err.field == "colour"
    assert _code(load_manifest, "[1, 2]").code == "invalid-manifest"
    assert _code(load_manifest, tmp_path / "missing.json").code == "invalid-manifest"
    # A bad manifest.json inside the folder is reported too.
    folder = _folder(tmp_path)
    (folder / "manifest.json").write_text(json.dumps({"units": -1, "bogus": 1}))
    assert _code(load_assembly, folder).code == "invalid-manifest"


def test_invalid_manifest_values(tmp_path: Path) -> None:
    folder = _folder(tmp_path)
    err = _code(load_assembly, folder, {"placements": {"part_00": [1, 2, 3]}})
    assert err.code == "invalid-manifest" and err.part == "part_00"
    err = _code(load_assembly, folder, {"units": 0})
    assert err.code == "invalid-manifest" and err.field == "units"
    err = _code(load_assembly, folder, {"base": "part_00", "labels": {"part_01": {"kind": "base"}}})
    assert err.code == "invalid-manifest" and err.field == "base"


def test_error_is_serialisable(tmp_path: Path) -> None:
    err = _code(load_assembly, tmp_path / "a.xyz")
    d = err.to_dict()
    assert d["code"] == "unsupported-format" and json.dumps(d)
