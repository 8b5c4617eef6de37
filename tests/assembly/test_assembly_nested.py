"""Folders and ZIPs of per-part files with sub-folders (one per sub-assembly), and STEP product trees.

Fixtures are built in the test from the shared real CAD (read-only): the CR-10 Controller
Box's 49 binary STLs (mm, -Y up), some of them moved into ``Fans/`` and ``Fans/Left/``.
"""

from __future__ import annotations

import json
import os
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest

from planning_core.assembly import Assembly, ImportLimits, PartKind, SubAssembly, Tool, load_assembly
from planning_core.errors import InputError

CR10 = {"units": "mm", "up_axis": "-y"}
# Where the Controller Box files go in the nested copy (everything else stays at the top).
NESTED = {
    "5010_Fan.stl": "Fans",
    "Fan_holder.stl": "Fans",
    "4025Fan.stl": "Fans/Left",
    "M3X25-P003.stl": "Fans/Left",
}
NESTED_NAMES = {"Fans/5010_Fan", "Fans/Fan_holder", "Fans/Left/4025Fan", "Fans/Left/M3X25-P003"}


def _controller_box(shared: Path) -> Path:
    return shared / "cr10" / "Controller_Box"


def build_box(shared: Path, dest: Path) -> Path:
    """Copy the Controller Box into ``dest`` with the files of NESTED in sub-folders."""
    for f in sorted(_controller_box(shared).glob("*.stl")):
        sub = dest / NESTED.get(f.name, "")
        sub.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(f, sub / f.name)
    return dest


def zip_tree(folder: Path, dest: Path, wrapper: str | None = None) -> Path:
    """ZIP every file below ``folder`` (paths relative to it, optionally under ``wrapper/``)."""
    with zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as zf:
        for f in sorted(folder.rglob("*")):
            if f.is_file():
                rel = f.relative_to(folder).as_posix()
                zf.write(f, f"{wrapper}/{rel}" if wrapper else rel)
    return dest


@pytest.fixture(scope="module")
def box(real_assemblies: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return build_box(real_assemblies, tmp_path_factory.mktemp("nested") / "box")


@pytest.fixture(scope="module")
def nested(box: Path) -> Assembly:
    return load_assembly(box, CR10)


@pytest.fixture(scope="module")
def flat_original(real_assemblies: Path) -> Assembly:
    return load_assembly(_controller_box(real_assemblies), CR10)


def test_nested_folder_imports_every_part_named_by_relative_path(
    nested: Assembly, flat_original: Assembly
) -> None:
    assert len(nested) == 49
    stems = {n.split("/")[-1] for n in nested.names}
    assert stems == set(flat_original.names)
    assert {n for n in nested.names if "/" in n} == NESTED_NAMES
    # Top-level parts keep their plain stem; sub-folder parts carry their folders as group.
    for p in nested.parts:
        assert p.subassembly == "/".join(p.group)
        assert p.name == "/".join((*p.group, p.name.split("/")[-1]))
    assert nested.parts[nested.index_of("Fans/Left/4025Fan")].group == ("Fans", "Left")
    assert nested.parts[nested.index_of("Casing")].group == ()
    # Deterministic order: by path, folder by folder.
    assert nested.names == sorted(nested.names, key=lambda n: tuple(n.split("/")))
    # Same geometry and labels as the flat original (label inference reads the part's own name).
    for p in nested.parts:
        q = flat_original.parts[flat_original.index_of(p.name.split("/")[-1])]
        assert np.allclose(p.bounds, q.bounds)
        assert (p.label.kind, p.label.fastener_type, p.label.tool) == (
            q.label.kind,
            q.label.fastener_type,
            q.label.tool,
        ), p.name
    screw = nested.parts[nested.index_of("Fans/Left/M3X25-P003")]
    assert screw.is_fastener and screw.label.tool is Tool.DRIVER
    assert nested.names[nested.base] == flat_original.names[flat_original.base]


def test_nested_folder_keeps_the_sub_assembly_tree(nested: Assembly) -> None:
    idx = nested.index_of
    subs = nested.subassemblies()
    assert list(subs) == ["", "Fans", "Fans/Left"]
    assert subs["Fans"] == [idx("Fans/5010_Fan"), idx("Fans/Fan_holder")]
    assert subs["Fans/Left"] == [idx("Fans/Left/4025Fan"), idx("Fans/Left/M3X25-P003")]
    assert len(subs[""]) == 45
    tree = nested.subassembly_tree()
    assert isinstance(tree, SubAssembly) and tree.name == "" and tree.path == ""
    (fans,) = tree.children
    (left,) = fans.children
    assert (fans.name, fans.path, left.name, left.path) == ("Fans", "Fans", "Left", "Fans/Left")
    assert tree.all_parts() == list(range(49))
    assert fans.all_parts() == sorted(subs["Fans"] + subs["Fans/Left"])
    assert tree.to_dict()["children"][0]["children"][0]["parts"] == subs["Fans/Left"]


def test_only_an_intermediate_level_without_parts_is_still_a_node(
    real_assemblies: Path, tmp_path: Path
) -> None:
    src = real_assemblies / "cr10" / "Y_limit_components"
    (tmp_path / "y" / "Switch" / "Parts").mkdir(parents=True)
    for f in sorted(src.glob("*.stl")):
        dest = tmp_path / "y" / ("Switch/Parts" if f.name.startswith("limit") else "")
        shutil.copyfile(f, dest / f.name)
    asm = load_assembly(tmp_path / "y", CR10)
    switch = asm.index_of("Switch/Parts/limit_switch")
    others = [i for i in range(6) if i != switch]
    assert asm.subassemblies() == {"": others, "Switch": [], "Switch/Parts": [switch]}


def test_flat_mode_reads_only_top_level_files_and_notes_each_sub_folder(
    box: Path, flat_original: Assembly
) -> None:
    asm = load_assembly(box, CR10, recursive=False)
    expected = [n for n in flat_original.names if n + ".stl" not in NESTED]
    assert asm.names == expected and len(asm) == 45
    assert all(p.group == () for p in asm.parts)
    assert asm.subassemblies() == {"": list(range(45))}
    assert "skipped sub-folder 'Fans': flat import reads only top-level files" in asm.notes
    # The sub-folder is not entered, so nothing below it is listed separately.
    assert not any("Left" in n for n in asm.notes)


def test_existing_flat_folder_gives_the_same_names(flat_original: Assembly, real_assemblies: Path) -> None:
    assert flat_original.names == sorted(p.stem for p in _controller_box(real_assemblies).glob("*.stl"))
    assert all(p.group == () for p in flat_original.parts)
    assert not any(n.startswith("skipped") for n in flat_original.notes)


def test_nested_zip_gives_the_same_parts_as_the_folder(box: Path, nested: Assembly, tmp_path: Path) -> None:
    for wrapper in (None, "box"):
        z = zip_tree(box, tmp_path / f"box-{wrapper}.zip", wrapper=wrapper)
        asm = load_assembly(z, CR10)
        assert asm.names == nested.names
        assert [p.group for p in asm.parts] == [p.group for p in nested.parts]
        assert asm.subassemblies() == nested.subassemblies()
        assert asm.names[asm.base] == nested.names[nested.base]
        flat = load_assembly(z, CR10, recursive=False)
        assert len(flat) == 45
        assert "skipped sub-folder 'Fans': flat import reads only top-level files" in flat.notes


def test_zip_members_left_out_are_noted(box: Path, tmp_path: Path) -> None:
    z = zip_tree(box, tmp_path / "junk.zip", wrapper="box")
    with zipfile.ZipFile(z, "a") as zf:
        zf.writestr("box/.DS_Store", b"junk")
        zf.writestr("__MACOSX/box/._Casing.stl", b"junk")
        zf.writestr("__MACOSX/box/Fans/._Fan_holder.stl", b"junk")
        zf.writestr("README.txt", b"not a part")
        zf.writestr("box/Fans/notes.md", b"not a part")
    asm = load_assembly(z, CR10)
    assert len(asm) == 49
    assert "skipped hidden file 'box/.DS_Store'" in asm.notes
    assert "skipped 2 macOS metadata members (__MACOSX/)" in asm.notes
    assert "skipped 'README.txt': outside the folder the parts are read from ('box')" in asm.notes
    assert "skipped 'Fans/notes.md': unsupported suffix '.md' (part files are .stl, .obj, .ply)" in asm.notes


def test_hidden_and_unsupported_files_are_noted(real_assemblies: Path, tmp_path: Path) -> None:
    folder = build_box(real_assemblies, tmp_path / "box")
    (folder / ".DS_Store").write_bytes(b"junk")
    (folder / ".git").mkdir()
    (folder / ".git" / "Casing.stl").write_bytes(b"never read")
    (folder / "__MACOSX").mkdir()
    (folder / "Fans" / "datasheet.pdf").write_bytes(b"%PDF")
    (folder / "Fans" / "Left" / "Fan.step").write_bytes(b"ISO-10303-21;")
    (folder / "README").write_text("no suffix")
    (folder / "Fans" / "Left" / "._4025Fan.stl").write_bytes(b"junk")
    asm = load_assembly(folder, CR10)
    assert len(asm) == 49
    skipped = [n for n in asm.notes if n.startswith("skipped")]
    assert skipped == [
        "skipped hidden file '.DS_Store'",
        "skipped hidden folder '.git'",
        "skipped 'README': unsupported suffix '(none)' (part files are .stl, .obj, .ply)",
        "skipped hidden folder '__MACOSX'",
        "skipped 'Fans/datasheet.pdf': unsupported suffix '.pdf' (part files are .stl, .obj, .ply)",
        "skipped hidden file 'Fans/Left/._4025Fan.stl'",
        "skipped 'Fans/Left/Fan.step': unsupported suffix '.step' (part files are .stl, .obj, .ply)",
    ]


def test_non_utf8_names_and_folder_links_are_noted(real_assemblies: Path, tmp_path: Path) -> None:
    folder = build_box(real_assemblies, tmp_path / "box")
    bad = os.path.join(os.fsencode(folder / "Fans"), b"caf\xe9.stl")
    try:
        with open(bad, "wb") as fh:
            fh.write(b"junk")
    except OSError:  # pragma: no cover - file systems that insist on UTF-8 names
        pytest.skip("this file system refuses non-UTF-8 names")
    (folder / "Fans" / "again").symlink_to(folder / "Fans", target_is_directory=True)
    asm = load_assembly(folder, CR10)
    assert len(asm) == 49
    assert "skipped 'Fans/caf\\xe9.stl': the name is not valid UTF-8 (bytes shown as \\xNN)" in asm.notes
    assert "skipped 'Fans/again': symbolic links to folders are not followed" in asm.notes
    json.dumps(asm.notes)  # notes stay JSON-safe (no lone surrogates)


def test_sub_folder_manifest_names_parts_relative_to_its_folder(
    real_assemblies: Path, tmp_path: Path
) -> None:
    folder = build_box(real_assemblies, tmp_path / "box")
    (folder / "Fans" / "manifest.json").write_text(
        json.dumps(
            {
                "labels": {"Left/4025Fan": {"kind": "fastener", "fastener_type": "clip", "tool": "gripper"}},
                "tools": {"Fan_holder": "suction"},
                "targets": ["5010_Fan"],
            }
        )
    )
    (folder / "Fans" / "Left" / "manifest.json").write_text(
        json.dumps({"units": "mm", "labels": {"4025Fan": {"tool": "suction"}}})
    )
    asm = load_assembly(folder, CR10)
    fan = asm.parts[asm.index_of("Fans/Left/4025Fan")]
    assert fan.label.kind is PartKind.FASTENER and fan.label.tool is Tool.GRIPPER
    assert fan.label.source == "manifest"
    assert asm.parts[asm.index_of("Fans/Fan_holder")].label.tool is Tool.SUCTION
    assert [asm.names[t] for t in asm.targets] == ["Fans/5010_Fan"]
    assert (
        "manifests: 2 sub-folder manifest(s) merged (Fans/manifest.json, Fans/Left/manifest.json)"
        in asm.notes
    )
    # The outer manifest won for the part both name, and that is said.
    assert (
        "manifest Fans/Left/manifest.json: labels of 'Fans/Left/4025Fan' ignored, an outer manifest sets them"
        in asm.notes
    )
    # Units agree with the root ("mm" both): no conflict. A sub-manifest alone can set them.
    alone = load_assembly(folder, {"up_axis": "-y"})
    assert alone.unit_scale == pytest.approx(1e-3)
    # Flat mode does not read sub-folder manifests (their folders are skipped).
    flat = load_assembly(folder, CR10, recursive=False)
    assert flat.targets == [] and not any(n.startswith("manifests:") for n in flat.notes)


def test_root_manifest_file_and_sub_manifest_merge_in_a_zip(box: Path, tmp_path: Path) -> None:
    tree = tmp_path / "tree"
    shutil.copytree(box, tree)
    (tree / "manifest.json").write_text(json.dumps({**CR10, "base": "Casing"}))
    (tree / "Fans" / "manifest.json").write_text(json.dumps({"targets": ["Left/4025Fan"]}))
    asm = load_assembly(zip_tree(tree, tmp_path / "tree.zip", wrapper="tree"))
    assert asm.unit_scale == pytest.approx(1e-3) and asm.up_axis == "-y"
    assert asm.names[asm.base] == "Casing"
    assert [asm.names[t] for t in asm.targets] == ["Fans/Left/4025Fan"]


def test_conflicting_sub_manifest_units_name_both_files(box: Path, tmp_path: Path) -> None:
    tree = tmp_path / "tree"
    shutil.copytree(box, tree)
    (tree / "manifest.json").write_text(json.dumps(CR10))
    (tree / "Fans" / "Left" / "manifest.json").write_text(json.dumps({"units": "m"}))
    with pytest.raises(InputError) as err:
        load_assembly(tree)
    e = err.value
    assert e.code == "invalid-manifest" and e.field == "units" and e.file == "Fans/Left/manifest.json"
    assert "Fans/Left/manifest.json" in e.message and "manifest.json sets 'mm'" in e.message
    assert e.details["files"] == ["manifest.json", "Fans/Left/manifest.json"]
    # An explicit manifest takes the root's place in the message.
    with pytest.raises(InputError, match="the given manifest"):
        load_assembly(tree, CR10)
    # up_axis conflicts between two sub-manifests name both sub-manifests.
    (tree / "manifest.json").unlink()
    (tree / "Fans" / "Left" / "manifest.json").write_text(json.dumps({"up_axis": "+z"}))
    (tree / "Fans" / "manifest.json").write_text(json.dumps({"up_axis": "-y"}))
    with pytest.raises(InputError) as err:
        load_assembly(tree)
    assert err.value.field == "up_axis"
    assert err.value.details["files"] == ["Fans/manifest.json", "Fans/Left/manifest.json"]


def test_sub_manifest_errors_name_the_sub_manifest(box: Path, tmp_path: Path) -> None:
    tree = tmp_path / "tree"
    shutil.copytree(box, tree)
    (tree / "Fans" / "manifest.json").write_text(json.dumps({"tools": {"Casing": "suction"}}))
    with pytest.raises(InputError) as err:
        load_assembly(tree, CR10)
    e = err.value
    assert e.code == "unknown-part" and e.file == "Fans/manifest.json" and e.part == "Fans/Casing"
    assert e.field == "tools.Casing"
    (tree / "Fans" / "manifest.json").write_text("{not json")
    with pytest.raises(InputError) as err:
        load_assembly(tree, CR10)
    assert err.value.code == "invalid-manifest" and err.value.file == "Fans/manifest.json"


def test_limits_apply_to_the_whole_tree(box: Path) -> None:
    # 45 top-level parts fit, the 49 of the whole tree do not.
    assert len(load_assembly(box, CR10, limits=ImportLimits(max_parts=45), recursive=False)) == 45
    with pytest.raises(InputError) as err:
        load_assembly(box, CR10, limits=ImportLimits(max_parts=45))
    assert err.value.code == "too-many-parts" and err.value.details["parts"] == 49
    total = sum(len(p.mesh.faces) for p in load_assembly(box, CR10, recursive=False).parts)
    with pytest.raises(InputError) as err:
        load_assembly(box, CR10, limits=ImportLimits(max_faces_total=total + 10))
    assert err.value.code == "too-many-faces"


def test_folder_with_parts_only_in_sub_folders(real_assemblies: Path, tmp_path: Path) -> None:
    src = real_assemblies / "cr10" / "Sprinkler_assembly"
    root = tmp_path / "hotend"
    for f in sorted(src.glob("*.stl")):
        sub = root / ("Screws" if "Screw" in f.name or "Washer" in f.name else "Block")
        sub.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(f, sub / f.name)
    asm = load_assembly(root, CR10)
    assert len(asm) == 17 and all(p.group for p in asm.parts)
    assert set(asm.subassemblies()) == {"", "Block", "Screws"} and asm.subassemblies()[""] == []
    assert all(asm.parts[i].is_fastener for i in asm.subassemblies()["Screws"])
    with pytest.raises(InputError) as err:
        load_assembly(root, CR10, recursive=False)
    assert err.value.code == "empty-geometry" and "at its top level" in err.value.message


def test_step_parts_keep_their_product_tree(real_assemblies: Path) -> None:
    asm = load_assembly(real_assemblies / "step_as1" / "as1-oc-214.stp")
    part = {p.name: p for p in asm.parts}
    # Names are unchanged; only the tree is added (the product root 'as1' is the tree's root).
    assert {"nut_3", "bolt_1_4", "l-bracket_1", "plate_1", "rod_1"} <= set(part)
    assert part["plate_1"].group == ()
    assert part["l-bracket_1"].group == ("l-bracket-assembly_1",)
    assert part["nut_3"].group == ("l-bracket-assembly_1", "nut-bolt-assembly_1")
    assert part["bolt_1_4"].subassembly == "l-bracket-assembly_2/nut-bolt-assembly_4"
    assert part["nut_1"].group == ("rod-assembly_1",)
    tree = asm.subassembly_tree()
    assert [c.name for c in tree.children] == [
        "l-bracket-assembly_2",
        "l-bracket-assembly_1",
        "rod-assembly_1",
    ]
    assert all(len(c.children) == 3 for c in tree.children[:2])
    for bracket in tree.children[:2]:
        for nb in bracket.children:
            assert sorted(asm.names[i].split("_")[0] for i in nb.parts) == ["bolt", "nut"]
    assert len(asm.subassemblies()) == 1 + 3 + 6
