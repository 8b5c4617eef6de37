"""Generated products: counts, labels, honest geometry, determinism, disassemblability."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from samples_checks import aabb_pairs, first_hits, overlap_volume

from planning_core.assembly.model import PartKind, Tool
from planning_core.errors import InputError
from planning_core.samples import SAMPLES, build_product, condenser_unit, generate_product, television
from planning_core.samples.verify import DIRECTION_ORDER

PENETRATION_TOL = 1e-9  # m^3 = 1 mm^3 of overlap between two non-fasteners


@pytest.fixture(scope="module")
def products():
    return {
        "condenser": build_product(74, 0, "condenser"),
        "television": build_product(133, 0, "television"),
        "enclosure-300": build_product(300, 3, "enclosure"),
    }


def test_paper_objects_have_exact_counts_and_targets():
    a, b = condenser_unit(), television()
    assert len(a) == 74 and a.parts[a.targets[0]].name == "motor"
    assert len(b) == 133 and b.parts[b.targets[0]].name == "controller_board"


@pytest.mark.parametrize("n", [40, 57, 151, 401])
def test_part_count_within_three(n):
    assert abs(len(generate_product(n, seed=n)) - n) <= 3


def test_catalog():
    assert set(SAMPLES) == {"fig3", "condenser", "television", "enclosure-300"}
    assert len(SAMPLES["fig3"]()) == 7


@pytest.mark.parametrize("key", ["condenser", "television", "enclosure-300"])
def test_labels_names_and_meshes(products, key):
    a = products[key].assembly
    names = a.names
    assert len(set(names)) == len(names)
    assert [p.index for p in a.parts] == list(range(len(a)))
    assert [p.label.kind for p in a.parts].count(PartKind.BASE) == 1
    assert a.parts[a.base].label.kind is PartKind.BASE and a.parts[a.base].name == "base_chassis"
    assert a.targets and all(a.parts[t].label.kind is PartKind.REGULAR for t in a.targets)
    share = np.mean([p.is_fastener for p in a.parts])
    assert 0.30 <= share <= 0.60, share
    for p in a.parts:
        assert p.label.source == "manifest" and p.label.reason == "generated"
        assert (p.label.tool is Tool.DRIVER) == p.is_fastener
        assert (p.label.fastener_type is not None) == p.is_fastener
        v = np.asarray(p.mesh.vertices)
        assert len(p.mesh.faces) > 0 and np.isfinite(v).all()
        assert p.mesh.is_watertight and p.mesh.volume > 0, p.name
    assert a.parts[a.index_of("top_cover")].label.tool is Tool.SUCTION
    ext = a.bounds[1] - a.bounds[0]
    assert 0.2 <= ext[:2].max() <= 0.62, ext


@pytest.mark.parametrize("key", ["condenser", "television", "enclosure-300"])
def test_fasteners_touch_or_overlap_a_regular_part(products, key):
    a = products[key].assembly
    b = np.array([p.bounds for p in a.parts])
    solid_parts = np.array([not p.is_fastener for p in a.parts])
    for f, p in enumerate(a.parts):
        if not p.is_fastener:
            continue
        touch = np.all((b[:, 0] <= b[f, 1] + 1e-9) & (b[f, 0] <= b[:, 1] + 1e-9), axis=1) & solid_parts
        assert touch.any(), p.name


@pytest.mark.parametrize("key", ["condenser", "television", "enclosure-300"])
def test_no_interpenetration_except_fasteners_in_their_hosts(products, key):
    product = products[key]
    a, recs = product.assembly, product.records
    overlapping_pairs = 0
    for i, j in aabb_pairs(a):
        v = overlap_volume(a.parts[i].mesh, a.parts[j].mesh)
        if j in recs[i].hosts or i in recs[j].hosts:
            continue
        assert v <= PENETRATION_TOL, (a.parts[i].name, a.parts[j].name, v)
        overlapping_pairs += 1
    assert overlapping_pairs > len(a) / 2  # touching neighbours were really examined


def test_touching_faces_cross_check_with_trimesh_proximity(products):
    """Independent of the boolean kernel: no vertex of a regular part lies deeper than
    0.05 mm inside a regular neighbour it touches (sampled pairs)."""
    a = products["condenser"].assembly
    rng = np.random.default_rng(0)
    regular = [i for i, p in enumerate(a.parts) if not p.is_fastener]
    pairs = [(i, j) for i, j in aabb_pairs(a) if i in regular and j in regular]
    for k in rng.choice(len(pairs), size=min(12, len(pairs)), replace=False):
        i, j = pairs[k]
        pts = np.asarray(a.parts[i].mesh.vertices)
        depth = trimesh.proximity.signed_distance(a.parts[j].mesh, pts)  # > 0 inside
        assert depth.max() < 5e-5, (a.parts[i].name, a.parts[j].name)


@pytest.mark.parametrize("key", ["condenser", "television", "enclosure-300"])
def test_every_fastener_overlaps_its_hosts(products, key):
    product = products[key]
    a, recs = product.assembly, product.records
    for f, r in enumerate(recs):
        if r.axis is None or r.label.fastener_type.value in ("nut", "washer"):
            continue
        for h in r.hosts:
            assert overlap_volume(a.parts[f].mesh, a.parts[h].mesh) > 1e-11, (r.name, a.parts[h].name)


@pytest.mark.parametrize("key", ["condenser", "television", "enclosure-300"])
def test_proxies_cover_meshes_and_plan_is_complete(products, key):
    product = products[key]
    a = product.assembly
    for p, r in zip(a.parts, product.records, strict=True):
        v = np.asarray(p.mesh.vertices)
        inside = np.zeros(len(v), dtype=bool)
        for box in r.proxies:
            inside |= np.all((v >= box.lo - 1e-9) & (v <= box.hi + 1e-9), axis=1)
        assert inside.all(), p.name
    plan = product.removal_plan
    assert sorted(i for i, _ in plan) == sorted(set(range(len(a))) - {a.base})
    assert {d for _, d in plan} <= set(DIRECTION_ORDER)
    pos = {i: k for k, (i, _) in enumerate(plan)}
    for i, r in enumerate(product.records):
        if i == a.base:
            continue
        for j in r.before:
            assert pos[j] < pos[i], (a.parts[j].name, r.name)


def test_fastener_directions_and_hidden_fasteners(products):
    product = products["enclosure-300"]
    a, recs = product.assembly, product.records
    axes = {r.axis for r in recs if r.axis}
    assert {"+z", "+x", "-x", "+y", "-y"} <= axes
    # Hidden: the bracket-foot screws of every motor run into the motor above them, and
    # the lower board's screws of every board stack into the mezzanine board.
    checked = 0
    for f, r in enumerate(recs):
        foot = r.module.startswith("motor") and r.name.startswith("M4X8_screw")
        lower = (
            r.module.startswith("board") and recs[r.hosts[2]].name == "base_chassis"
            if foot is False and (r.module.startswith("board") and len(r.hosts) == 3)
            else False
        )
        if not (foot or lower):
            continue
        mates = [
            i
            for i, q in enumerate(recs)
            if q.module == r.module and not a.parts[i].is_fastener and i not in r.hosts
        ]
        hit = {
            recs[mates[k]].name
            for k in first_hits(a.parts[f].mesh, [a.parts[i].mesh for i in mates], (0, 0, 1))
        }
        if foot:
            assert any(n.startswith("motor") and "bracket" not in n for n in hit), r.name
            checked += 1
        elif any(recs[i].name.startswith("mezzanine") for i in mates):
            assert any(n.startswith("mezzanine") for n in hit), r.name
            checked += 1
    assert checked >= 6


def test_internal_fasteners_are_hidden_under_the_cover(products):
    """Every upward-facing screw inside the enclosure is covered by a regular part (the
    top cover, a shelf, a board or a motor): none is reachable before something is removed."""
    a, recs = products["condenser"].assembly, products["condenser"].records
    regular = [i for i, p in enumerate(a.parts) if not p.is_fastener]
    inside = [f for f, r in enumerate(recs) if r.axis == "+z" and r.module != "shell"]
    assert len(inside) >= 10
    for f in inside:
        hosts = set(recs[f].hosts)
        obstacles = [i for i in regular if i not in hosts]
        hit = first_hits(a.parts[f].mesh, [a.parts[i].mesh for i in obstacles], (0, 0, 1))
        assert hit, recs[f].name


def test_motor_is_enclosed(products):
    a = products["condenser"].assembly
    m = a.index_of("motor")
    others = [i for i in range(len(a)) if i != m]
    for key in DIRECTION_ORDER:
        d = {
            "+x": (1, 0, 0),
            "-x": (-1, 0, 0),
            "+y": (0, 1, 0),
            "-y": (0, -1, 0),
            "+z": (0, 0, 1),
            "-z": (0, 0, -1),
        }
        hit = first_hits(a.parts[m].mesh, [a.parts[i].mesh for i in others], d[key])
        assert hit, key
        if key == "+z":
            assert "top_cover" in {a.parts[others[k]].name for k in hit}


@pytest.mark.parametrize(("key", "min_rounds"), [("condenser", 5), ("television", 4), ("enclosure-300", 6)])
def test_nested_levels(products, key, min_rounds):
    """Peeling everything that is free at once still takes several rounds: cover screws,
    cover, then the modules and what they hide (stacked boards, shelves, motors)."""
    product = products[key]
    assert max(product.removal_rounds) + 1 >= min_rounds
    assert len(product.removal_rounds) == len(product.removal_plan)
    assert product.removal_rounds == sorted(product.removal_rounds)


def test_determinism_and_seed_variation():
    a1, a2 = generate_product(120, seed=5), generate_product(120, seed=5)
    assert a1.names == a2.names
    for p, q in zip(a1.parts, a2.parts, strict=True):
        assert np.array_equal(p.mesh.vertices, q.mesh.vertices) and np.array_equal(p.mesh.faces, q.mesh.faces)
    b = generate_product(120, seed=6)
    assert b.names != a1.names or any(
        p.mesh.vertices.shape != q.mesh.vertices.shape or not np.allclose(p.mesh.vertices, q.mesh.vertices)
        for p, q in zip(a1.parts, b.parts, strict=True)
    )
    assert not np.allclose(a1.bounds, b.bounds)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"n_parts": 10}, "n_parts"),
        ({"n_parts": 5000}, "n_parts"),
        ({"n_parts": 80, "kind": "toaster"}, "kind"),
    ],
)
def test_bad_options_raise_input_error(kwargs, field):
    with pytest.raises(InputError) as err:
        generate_product(**kwargs)
    assert err.value.field == field and err.value.code == "invalid-option"
