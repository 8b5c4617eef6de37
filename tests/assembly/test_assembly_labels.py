"""Label inference (names, geometry, base, tools), manifest labels and relabel()."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh

from planning_core.assembly import (
    FastenerType,
    LabelOverride,
    PartKind,
    Tool,
    infer_labels,
    load_assembly,
    relabel,
)
from planning_core.assembly.labels import fastener_from_name, head_noun, name_is_uninformative
from planning_core.errors import InputError

T = trimesh.transformations


@pytest.mark.parametrize(
    ("name", "expected"),
    [
        ("M3X6Pan_Head_Screw004", FastenerType.SCREW),
        ("M3X25-P", FastenerType.SCREW),
        ("M3X25-P002", FastenerType.SCREW),
        ("M3__18_Flush_Head_Screw", FastenerType.SCREW),
        ("M3x8", FastenerType.SCREW),
        ("bolt_1_4", FastenerType.BOLT),
        ("nut_3_8", FastenerType.NUT),
        ("M30_Plastic_nut", FastenerType.NUT),
        ("M4_T-Slot_Nut", FastenerType.NUT),
        ("M3_Split_Washer005", FastenerType.WASHER),
        ("hex_nut_M4_002", FastenerType.NUT),
        ("SCREW M3x10 DIN912", FastenerType.SCREW),
        ("SocketHeadCapScrew", FastenerType.SCREW),
        ("pop_rivet_3", FastenerType.RIVET),
        ("Retaining_Clip", FastenerType.CLIP),
        ("circlip-12", FastenerType.CLIP),
        ("Nutrient_tank", None),
        ("Screwdriver_holder", None),
        ("Screw_cover", None),
        ("Nut_holder", None),
        ("Dowel_pin", None),
        ("lcd_Knob", None),
        ("Casing", None),
        ("M3X25_standoff", None),
        ("M4", None),
        ("Peanut", None),
    ],
)
def test_fastener_from_name(name: str, expected: FastenerType | None) -> None:
    hit = fastener_from_name(name)
    assert (hit[0] if hit else None) is expected
    if hit:
        assert name in hit[1]  # the reason quotes the name


def test_head_noun_and_uninformative_names() -> None:
    assert head_noun("M3X6Pan_Head_Screw004") == "screw"
    assert head_noun("Screw_cover_left") == "cover"
    for name in ("00", "Part12", "Body3", "Solid_7", "mesh-0004", "Component 2"):
        assert name_is_uninformative(name), name
    for name in ("Heater", "lcd_Knob", "Casing", "bolt_1_4"):
        assert not name_is_uninformative(name), name


def _plate_with_hole(hole_r: float) -> trimesh.Trimesh:
    plate = trimesh.creation.box(extents=[0.1, 0.1, 0.01])
    hole = trimesh.creation.cylinder(radius=hole_r, height=0.05)
    return plate.difference(hole)


def _screw(z0: float = -0.006) -> trimesh.Trimesh:
    shank = trimesh.creation.cylinder(
        radius=0.0015, height=0.012, transform=T.translation_matrix([0, 0, z0 + 0.006])
    )
    head = trimesh.creation.cylinder(
        radius=0.0028, height=0.002, transform=T.translation_matrix([0, 0, z0 + 0.013])
    )
    screw = trimesh.util.concatenate([shank, head])
    assert isinstance(screw, trimesh.Trimesh)
    return screw


def _labels(
    names: list[str], meshes: list[trimesh.Trimesh]
) -> dict[str, tuple[PartKind, FastenerType | None]]:
    res = infer_labels(names, meshes)
    return {n: (lab.kind, lab.fastener_type) for n, lab in zip(names, res.labels, strict=True)}


def test_geometry_screw_in_hole_with_meaningless_name() -> None:
    plate = _plate_with_hole(0.0016)
    lab = _labels(["Body1", "Body2"], [plate, _screw()])
    assert lab["Body2"] == (PartKind.FASTENER, FastenerType.SCREW)
    assert lab["Body1"][0] is PartKind.BASE
    reason = infer_labels(["Body1", "Body2"], [plate, _screw()]).labels[1].reason
    assert "geometry" in reason and "Body1" in reason


def test_geometry_screw_overlapping_its_host_without_hole() -> None:
    # Real CAD often models screws overlapping the host instead of sitting in a hole.
    block = trimesh.creation.box(extents=[0.1, 0.1, 0.01])
    assert _labels(["00", "01"], [block, _screw()])["01"][0] is PartKind.FASTENER


def test_geometry_is_conservative() -> None:
    plate = _plate_with_hole(0.0016)
    # The same cylinder lying on the plate, away from any hole: not a fastener.
    lying = (
        _screw().apply_transform(T.rotation_matrix(np.pi / 2, [1, 0, 0])).apply_translation([0.03, 0, 0.0065])
    )
    assert _labels(["Body1", "Body2"], [plate, lying])["Body2"][0] is not PartKind.FASTENER
    # In the hole but with a meaningful name: names win, geometry is not consulted.
    assert _labels(["Body1", "Heater"], [plate, _screw()])["Heater"][0] is not PartKind.FASTENER
    # A box (not round) through the hole region: not a fastener.
    peg = trimesh.creation.box(extents=[0.006, 0.002, 0.014])
    assert _labels(["Body1", "Body2"], [plate, peg])["Body2"][0] is not PartKind.FASTENER
    # A large round part is not a fastener even when embedded.
    drum = trimesh.creation.cylinder(radius=0.04, height=0.03)
    assert _labels(["Body1", "Body2"], [plate, drum])["Body2"][0] is not PartKind.FASTENER
    # A small cylinder standing free in the middle of a tray (walls all around, far away).
    tray = trimesh.creation.box(extents=[0.1, 0.1, 0.04]).difference(
        trimesh.creation.box(extents=[0.09, 0.09, 0.04], transform=T.translation_matrix([0, 0, 0.005]))
    )
    post = _screw(-0.015)
    assert _labels(["Body1", "Body2"], [tray, post])["Body2"][0] is not PartKind.FASTENER


def test_geometry_short_ring_is_a_nut() -> None:
    rod = trimesh.creation.cylinder(radius=0.003, height=0.1)
    ring = trimesh.creation.annulus(r_min=0.003, r_max=0.006, height=0.004)
    base = trimesh.creation.box(extents=[0.1, 0.1, 0.01], transform=T.translation_matrix([0, 0, -0.055]))
    lab = _labels(["Part1", "Part2", "Part3"], [base, rod, ring])
    assert lab["Part3"] == (PartKind.FASTENER, FastenerType.NUT)


def test_base_is_largest_on_lowest_plane() -> None:
    floor_small = trimesh.creation.box(
        extents=[0.05, 0.05, 0.01], transform=T.translation_matrix([0, 0, 0.005])
    )
    floor_big = trimesh.creation.box(extents=[0.2, 0.2, 0.02], transform=T.translation_matrix([0.3, 0, 0.01]))
    huge_top = trimesh.creation.box(extents=[0.5, 0.5, 0.2], transform=T.translation_matrix([0, 0, 0.2]))
    res = infer_labels(["small", "big", "top"], [floor_small, floor_big, huge_top])
    assert res.base == 1  # "top" is bigger but does not touch the lowest plane
    assert res.labels[1].kind is PartKind.BASE and "lowest plane" in res.labels[1].reason


def test_tools_suction_vs_gripper() -> None:
    base = trimesh.creation.box(extents=[0.3, 0.3, 0.1], transform=T.translation_matrix([0, 0, 0.05]))
    cover = trimesh.creation.box(extents=[0.25, 0.25, 0.002], transform=T.translation_matrix([0, 0, 0.101]))
    block = trimesh.creation.box(extents=[0.1, 0.1, 0.1], transform=T.translation_matrix([0.5, 0, 0.05]))
    # A sheet sandwiched between two slabs: its flat faces are not exposed.
    hidden = trimesh.creation.box(extents=[0.1, 0.1, 0.002], transform=T.translation_matrix([-0.5, 0, 0.051]))
    slab = trimesh.creation.box(extents=[0.2, 0.2, 0.05], transform=T.translation_matrix([-0.5, 0, 0.077]))
    under = trimesh.creation.box(extents=[0.2, 0.2, 0.05], transform=T.translation_matrix([-0.5, 0, 0.025]))
    names = ["base", "cover", "block", "hidden", "slab", "under"]
    res = infer_labels(names, [base, cover, block, hidden, slab, under])
    tools = {n: lab.tool for n, lab in zip(names, res.labels, strict=True)}
    assert tools["cover"] is Tool.SUCTION  # large, flat, exposed, ~0.34 kg
    assert tools["block"] is Tool.GRIPPER  # 1 litre x 2700 kg/m^3 = 2.7 kg: too heavy
    assert tools["hidden"] is Tool.GRIPPER  # flat but covered on both sides
    assert "mass" in res.labels[2].reason


def _product(tmp_path: Path) -> Path:
    folder = tmp_path / "prod"
    folder.mkdir()
    trimesh.creation.box(extents=[0.3, 0.3, 0.1], transform=T.translation_matrix([0, 0, 0.05])).export(
        folder / "housing.stl"
    )
    trimesh.creation.box(extents=[0.25, 0.25, 0.002], transform=T.translation_matrix([0, 0, 0.101])).export(
        folder / "cover.stl"
    )
    _screw(0.095).export(folder / "M3x8_screw.stl")
    trimesh.creation.box(extents=[0.05, 0.05, 0.03], transform=T.translation_matrix([0.1, 0.1, 0.09])).export(
        folder / "board.stl"
    )
    return folder


def test_manifest_labels_and_tools_override(tmp_path: Path) -> None:
    folder = _product(tmp_path)
    asm = load_assembly(
        folder,
        {
            "units": "m",
            "labels": {
                "board": {"kind": "fastener", "fastener_type": "clip"},
                "M3x8_screw": {"kind": "regular"},
            },
            "tools": {"cover": "gripper"},
        },
    )
    board = asm.parts[asm.index_of("board")].label
    assert (board.kind, board.fastener_type, board.tool, board.source) == (
        PartKind.FASTENER,
        FastenerType.CLIP,
        Tool.GRIPPER,
        "manifest",
    )
    screw = asm.parts[asm.index_of("M3x8_screw")].label
    assert screw.kind is PartKind.REGULAR and screw.tool is not Tool.DRIVER and screw.fastener_type is None
    cover = asm.parts[asm.index_of("cover")].label
    assert cover.tool is Tool.GRIPPER and cover.kind is PartKind.REGULAR and cover.source == "manifest"
    assert asm.names[asm.base] == "housing"
    assert asm.parts[asm.index_of("housing")].label.source == "inferred"


def test_manifest_base_moves_the_base(tmp_path: Path) -> None:
    asm = load_assembly(_product(tmp_path), {"units": "m", "base": "board"})
    assert asm.names[asm.base] == "board"
    kinds = [p.label.kind for p in asm.parts]
    assert kinds.count(PartKind.BASE) == 1
    assert asm.parts[asm.index_of("housing")].label.kind is PartKind.REGULAR


def test_relabel(tmp_path: Path) -> None:
    asm = load_assembly(_product(tmp_path), {"units": "m"})
    before = [p.label.to_dict() for p in asm.parts]
    new = relabel(
        asm, {"board": LabelOverride(kind=PartKind.BASE), "cover": LabelOverride(tool=Tool.GRIPPER)}
    )
    assert [p.label.to_dict() for p in asm.parts] == before  # input untouched
    assert new.names[new.base] == "board"
    assert new.parts[new.index_of("board")].label.source == "override"
    cover = new.parts[new.index_of("cover")].label
    assert cover.tool is Tool.GRIPPER and cover.source == "override" and "tool=gripper" in cover.reason
    assert sum(p.label.kind is PartKind.BASE for p in new.parts) == 1
    assert new.parts[0].mesh is asm.parts[0].mesh
    with pytest.raises(InputError) as err:
        relabel(asm, {"nope": LabelOverride(kind=PartKind.REGULAR)})
    assert err.value.code == "unknown-part" and err.value.part == "nope"


def test_relabel_demoting_base_reinfers_it(tmp_path: Path) -> None:
    asm = load_assembly(_product(tmp_path), {"units": "m"})
    new = relabel(asm, {"housing": LabelOverride(kind=PartKind.REGULAR)})
    assert new.names[new.base] != "housing"
    assert new.parts[new.index_of("housing")].label.kind is PartKind.REGULAR
    assert sum(p.label.kind is PartKind.BASE for p in new.parts) == 1


def test_fully_labelled_manifest_skips_inference(tmp_path: Path) -> None:
    folder = _product(tmp_path)
    labels = {
        "housing": {"kind": "base", "tool": "gripper"},
        "cover": {"kind": "regular", "tool": "gripper"},  # inference would say suction
        "M3x8_screw": {"kind": "fastener", "fastener_type": "bolt", "tool": "driver"},
        "board": {"kind": "regular", "tool": "suction"},
    }
    asm = load_assembly(folder, {"units": "m", "base": "housing", "labels": labels})
    for p in asm.parts:
        want = labels[p.name]
        assert p.label.source == "manifest", p.name
        assert p.label.kind.value == want["kind"] and p.label.tool.value == want["tool"], p.name
        assert "not inferred" not in p.label.reason
    assert asm.parts[asm.index_of("M3x8_screw")].label.fastener_type is FastenerType.BOLT
    assert asm.names[asm.base] == "housing"
    assert any("0 parts inferred" in n for n in asm.notes)
