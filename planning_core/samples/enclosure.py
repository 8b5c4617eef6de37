"""Procedural electro-mechanical product: a screwed enclosure with modules inside.

Layout (millimetres in this module, metres in the meshes; assembly frame +z up, the
origin at the centre of the chassis' underside)::

    top_cover (suction)    z = H - 2 .. H, whole footprint; 4 M4 screws into the corner pillars
    side panels (suction)  left/right (x faces, full depth), front/back (y faces, between them);
                           M3 screws through each panel into the pillars, heads outside
    shelf_k (suction)      tiers 2..3 only: a plate on 4 shelf posts, tie screws (M5, long)
                           through shelf and post into the floor below, hidden by what is above
    modules                boards on standoffs, motors on brackets, clamped units, DIN rails,
                           lugs, fans, speakers, packed in rows on each tier's floor
    base_chassis (base)    z = 0 .. 8 floor plate + 4 corner pillars (one solid), on the stage

Every part comes out along one of the six axis directions in the right order: the cover
and its screws from above, panels sideways, then each tier from the top down; motors
need the product turned (bolts along +-x) and hide their bracket screws under them.
The generator checks this with :func:`planning_core.samples.verify.plan_rounds` and
stores the plan in :attr:`GeneratedProduct.removal_plan`.

Sizing rules (ours): one tier up to 150 parts (a flat television: 200), one more per
further 250, and more while the footprint would exceed 600 mm; the floor area follows
the modules' footprints at ~70 % packing and is at least 200 mm wide.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from planning_core.assembly.model import Assembly, PartKind, Tool
from planning_core.errors import InputError
from planning_core.samples.builder import GeneratedProduct, ProductBuilder
from planning_core.samples.modules import (
    BoardModule,
    ClampedBoxModule,
    FanModule,
    Floor,
    LugModule,
    Module,
    MotorModule,
    SpeakerModule,
    TerminalRailModule,
    _box,
)
from planning_core.samples.parts import MM, box_mesh, cap_screw, standard_length, union_boxes
from planning_core.samples.verify import plan_rounds

log = logging.getLogger(__name__)

KINDS = ("enclosure", "condenser", "television")
MIN_PARTS, MAX_PARTS = 40, 1200

T_PANEL, PILLAR, POST = 2.0, 14.0, 12.0
T_FLOOR, T_SHELF, T_COVER = 8.0, 6.0, 2.0
GAP = 6.0  # free space between modules and around the packing area
CLEAR = 6.0  # free height above the tallest module of a tier
MIN_TIER_H = 45.0
TIE_ENGAGE = 4.0  # thread length of a shelf tie screw (M5) in the floor below
MAX_RAIL_BLOCKS = 16
MIN_FOOTPRINT, MAX_FOOTPRINT = 200.0, 600.0  # outer width target (mm); larger products get more tiers
MAX_TIERS = 8


@dataclass
class _Row:
    tier: int
    y0: float
    depth: float
    width: float
    items: list[Module] = field(default_factory=list)
    has_motor: bool = False

    def used(self) -> float:
        return sum(m.w for m in self.items) + GAP * max(len(self.items) - 1, 0)


def _tiers_for(n_parts: int, kind: str) -> int:
    """One tier up to 150 parts (a television: 200), then one more per 250 parts."""
    flat = 200 if kind == "television" else 150
    if n_parts <= flat:
        return 1
    return 1 + int(np.ceil((n_parts - flat) / 250))


def _panel_rows(tiers: int) -> int:
    return tiers


def _shell_count(tiers: int) -> int:
    """base + cover + 4 cover screws + 4 panels + panel screws + per shelf (shelf, 4 posts, 4 ties)."""
    return 1 + 1 + 4 + 4 + 8 * _panel_rows(tiers) + 9 * (tiers - 1)


def _shell_fasteners(tiers: int) -> int:
    return 4 + 8 * _panel_rows(tiers) + 4 * (tiers - 1)


def _choose_modules(
    n_parts: int, kind: str, tiers: int, rng: np.random.Generator
) -> tuple[list[Module], str]:
    """Modules whose part counts add up to ``n_parts`` minus the shell, and the target's name."""
    budget = n_parts - _shell_count(tiers)
    # Named modules in order, each with fallbacks from rich to lean so small budgets fit.
    options: list[list[Callable[[], Module]]]
    if kind == "enclosure":
        options = [
            [lambda: MotorModule(rng, "motor", washers=budget >= 45),
             lambda: MotorModule(rng, "motor", washers=False)],
            [lambda: BoardModule(rng, "controller_board", levels=2, heatsink=True),
             lambda: BoardModule(rng, "controller_board", levels=1, heatsink=False)],
        ]  # fmt: skip
        target = "motor"
        weights = {"board": 3.0, "clamped": 2.0, "motor": 1.0, "rail": 1.5, "lug": 1.0, "fan": 1.0}
    elif kind == "condenser":
        options = [
            [lambda: MotorModule(rng, "motor", washers=budget >= 45, large=True),
             lambda: MotorModule(rng, "motor", washers=False, large=True)],
            [lambda: BoardModule(rng, "control_board", levels=2, heatsink=False),
             lambda: BoardModule(rng, "control_board", levels=1, heatsink=False)],
            [lambda: ClampedBoxModule(rng, "compressor_drive", stem="drive_unit")] if budget >= 45 else [],
        ]  # fmt: skip
        target = "motor"
        weights = {"board": 2.0, "clamped": 2.0, "motor": 0.6, "rail": 1.5, "lug": 1.0, "fan": 1.5}
    else:
        options = [
            [lambda: BoardModule(rng, "controller_board", levels=1, heatsink=False)],
            [lambda: BoardModule(rng, "power_board", levels=1, heatsink=False)],
            [lambda: SpeakerModule(rng, "speaker_left")],
            [lambda: SpeakerModule(rng, "speaker_right")],
        ]
        target = "controller_board"
        weights = {"board": 3.0, "speaker": 0.5, "lug": 1.0, "fan": 0.8, "rail": 0.7}
    mods: list[Module] = []
    remaining = budget
    for k, alternatives in enumerate(options):
        for make in alternatives:
            named = make()
            if named.count <= remaining - (4 if k else 0):  # the target's module always goes in
                mods.append(named)
                remaining -= named.count
                break
    names = sorted(weights)
    p_all = np.array([weights[k] for k in names])
    # While fasteners exceed half of the parts, draw only modules rich in regular parts
    # (keeps the fastener share in a realistic 40-60 % band).
    lean = np.array([weights[k] if k in ("board", "rail", "clamped") else 0.0 for k in names])
    n_fast = _shell_fasteners(tiers) + sum(m.fasteners for m in mods)
    n_all = _shell_count(tiers) + sum(m.count for m in mods)
    while remaining > 15:
        p = lean if n_fast > 0.5 * n_all and lean.sum() > 0 else p_all
        choice = str(rng.choice(names, p=p / p.sum()))
        m: Module
        if choice == "board":
            levels = 2 if (kind != "television" and rng.random() < 0.4) else 1
            m = BoardModule(rng, None, levels=levels, heatsink=bool(rng.random() < 0.5))
        elif choice == "clamped":
            m = ClampedBoxModule(rng, None, stem=str(rng.choice(["power_supply", "transformer"])))
        elif choice == "motor":
            m = MotorModule(rng, None, washers=bool(rng.random() < 0.6))
        elif choice == "rail":
            m = TerminalRailModule(int(rng.integers(3, 10)))
        elif choice == "speaker":
            m = SpeakerModule(rng, None)
        elif choice == "fan":
            m = FanModule(rng)
        else:
            m = LugModule()
        if m.count <= remaining - 4:
            mods.append(m)
            remaining -= m.count
            n_fast += m.fasteners
            n_all += m.count
    # Close the count exactly: a DIN rail takes any remainder >= 4, smaller ones get a
    # lug (2) or a fan (3); a remainder of 1 becomes one more terminal block.
    while remaining >= 4:
        k = min(remaining - 3, MAX_RAIL_BLOCKS)
        mods.append(TerminalRailModule(k))
        remaining -= 3 + k
    if remaining == 3:
        mods.append(FanModule(rng))
    elif remaining == 2:
        mods.append(LugModule())
    elif remaining == 1:
        rails = [m for m in mods if isinstance(m, TerminalRailModule)]
        if rails:
            rails[-1].resize(rails[-1].k + 1)
        else:
            mods.append(LugModule())  # one part over: within the documented +-3
    return mods, target


def _pack(
    mods: list[Module], tiers: int, width: float, depth: float
) -> list[tuple[Module, int, float, float]] | None:
    """Shelf packing in rows (x along a row, rows stacked along y), tier after tier.

    Returns ``(module, tier, x0, y0)`` in packing-area coordinates (origin at the area's
    min corner) or None if the modules do not fit. At most one motor per row, so the
    horizontal bolt corridors of two motors never cross.
    """
    order = sorted(range(len(mods)), key=lambda i: (-mods[i].d, i))
    rows: list[_Row] = []
    tier_y = [0.0] * tiers
    for i in order:
        m = mods[i]
        if m.w > width or m.d > depth:
            return None
        placed = False
        for row in rows:
            if (
                m.d <= row.depth
                and row.used() + GAP + m.w <= row.width
                and not (m.horizontal and row.has_motor)
            ):
                row.items.append(m)
                row.has_motor |= m.horizontal
                placed = True
                break
        if placed:
            continue
        for t in range(tiers):
            y = tier_y[t]
            if y + m.d <= depth:
                rows.append(_Row(t, y, m.d, width, [m], m.horizontal))
                tier_y[t] = y + m.d + GAP
                placed = True
                break
        if not placed:
            return None
    out: list[tuple[Module, int, float, float]] = []
    for row in rows:
        # Spread the row's spare width evenly between its modules.
        spare = row.width - sum(m.w for m in row.items)
        gap = spare / (len(row.items) + 1)
        x = gap
        for m in row.items:
            out.append((m, row.tier, x, row.y0 + (row.depth - m.d) / 2))
            x += m.w + gap
    return out


def _tie_tier_height(h_min: float) -> float:
    """Tier height >= ``h_min`` for which a shelf tie screw has a standard length."""
    L = standard_length(h_min + T_SHELF + TIE_ENGAGE)
    return L - T_SHELF - TIE_ENGAGE


def _layout(
    mods: list[Module], kind: str, tiers: int, rng: np.random.Generator
) -> tuple[list[tuple[Module, int, float, float]], float, float, float, float]:
    """Packing area (width, depth, mm) for ``mods`` on ``tiers`` floors, the packed
    positions and the x / y margins between the packing area and the panels."""
    # Post columns at the x ends of the interior: tier t has the posts of shelf t+1 (column
    # t % 2) and the tie heads of shelf t (column (t-1) % 2); keep every tier clear of both.
    post_cols = min(tiers - 1, 2)
    margin_x = PILLAR + post_cols * (POST + 2.0) + GAP
    margin_y = PILLAR + GAP
    area = sum((m.w + GAP) * (m.d + GAP) for m in mods) / tiers / 0.7
    aspect = rng.uniform(1.4, 1.6) if kind == "television" else rng.uniform(1.0, 1.4)
    width = max(np.sqrt(area * aspect), max(m.w for m in mods), MIN_FOOTPRINT - 2 * (margin_x + T_PANEL))
    depth = max(area / width, max(m.d for m in mods), MIN_FOOTPRINT / aspect - 2 * (margin_y + T_PANEL))
    for _ in range(200):
        packed = _pack(mods, tiers, width, depth)
        if packed is not None:
            return packed, width, depth, margin_x, margin_y
        width *= 1.05
        depth *= 1.05
    raise RuntimeError("sample layout did not converge")  # pragma: no cover - area grows geometrically


def build_product(n_parts: int, seed: int = 0, kind: str = "enclosure") -> GeneratedProduct:
    """Generate the product of :func:`generate_product` with the generator's ground truth."""
    if kind not in KINDS:
        raise InputError(f"Unknown product kind {kind!r}; choose one of {', '.join(KINDS)}.",
                         code="invalid-option", field="kind")  # fmt: skip
    if not isinstance(n_parts, int | np.integer) or not MIN_PARTS <= int(n_parts) <= MAX_PARTS:
        raise InputError(f"n_parts must be an integer between {MIN_PARTS} and {MAX_PARTS}, got {n_parts!r}.",
                         code="invalid-option", field="n_parts")  # fmt: skip
    n_parts = int(n_parts)
    # Add tiers (and redo the layout from the same seed) while the footprint is too big.
    tiers = _tiers_for(n_parts, kind)
    while True:
        rng = np.random.default_rng(seed)
        mods, target_name = _choose_modules(n_parts, kind, tiers, rng)
        packed, width, depth, margin_x, margin_y = _layout(mods, kind, tiers, rng)
        W = width + 2 * (margin_x + T_PANEL)
        if max(W, depth + 2 * (margin_y + T_PANEL)) <= MAX_FOOTPRINT or tiers >= MAX_TIERS:
            break
        tiers += 1
    Wi = width + 2 * margin_x  # interior between the panels
    Di = depth + 2 * margin_y
    W, D = Wi + 2 * T_PANEL, Di + 2 * T_PANEL

    tier_h: list[float] = []
    for t in range(tiers):
        h = max([m.h for m, tt, _, _ in packed if tt == t] + [MIN_TIER_H - CLEAR]) + CLEAR
        tier_h.append(_tie_tier_height(h) if t < tiers - 1 else float(np.ceil(h)))
    tier_z = [T_FLOOR]
    for t in range(1, tiers):
        tier_z.append(tier_z[-1] + tier_h[t - 1] + T_SHELF)
    H = tier_z[-1] + tier_h[-1] + T_COVER
    top = H - T_COVER

    b = ProductBuilder()
    # Chassis: floor plate and four corner pillars, one solid.
    hx, hy = Wi / 2, Di / 2
    chassis = [_box((-W / 2, -D / 2, 0.0), (W / 2, D / 2, T_FLOOR))]
    corners = [(sx, sy) for sx in (-1.0, 1.0) for sy in (-1.0, 1.0)]
    for sx, sy in corners:
        x0, x1 = sorted((sx * hx, sx * (hx - PILLAR)))
        y0, y1 = sorted((sy * hy, sy * (hy - PILLAR)))
        chassis.append(_box((x0, y0, T_FLOOR), (x1, y1, top)))
    base = b.add("base_chassis", union_boxes(chassis), PartKind.BASE, Tool.GRIPPER, "shell", proxies=chassis)

    cover = b.add("top_cover", box_mesh(*_box((-W / 2, -D / 2, top), (W / 2, D / 2, H))),
                  PartKind.REGULAR, Tool.SUCTION, "shell")  # fmt: skip
    for sx, sy in corners:
        c = (sx * (hx - PILLAR / 2) * MM, sy * (hy - PILLAR / 2) * MM, H * MM)
        b.add_fastener(cap_screw("M4", 10, "+z", c), "shell", hosts=[cover, base])

    panels = {
        "left_panel": _box((-W / 2, -D / 2, T_FLOOR), (-hx, D / 2, top)),
        "right_panel": _box((hx, -D / 2, T_FLOOR), (W / 2, D / 2, top)),
        "front_panel": _box((-hx, -D / 2, T_FLOOR), (hx, -hy, top)),
        "back_panel": _box((-hx, hy, T_FLOOR), (hx, D / 2, top)),
    }
    rows = _panel_rows(tiers)
    span = top - T_FLOOR
    for pname, (lo, hi) in panels.items():
        panel = b.add(pname, box_mesh(lo, hi), PartKind.REGULAR, Tool.SUCTION, "shell")
        on_x = pname in ("left_panel", "right_panel")
        sgn = -1.0 if pname in ("left_panel", "front_panel") else 1.0
        axis = ("+x" if sgn > 0 else "-x") if on_x else ("+y" if sgn > 0 else "-y")
        # x-panel and y-panel screws share pillars: keep them at different heights.
        fracs = [(k + (0.3 if on_x else 0.7)) / rows for k in range(rows)]
        for f in fracs:
            z = T_FLOOR + f * span
            for s2 in (-1.0, 1.0):
                if on_x:
                    seat = (sgn * W / 2, s2 * (hy - PILLAR / 2), z)
                else:
                    seat = (s2 * (hx - PILLAR / 2), sgn * D / 2, z)
                geom = cap_screw("M3", 8, axis, np.asarray(seat) * MM)
                b.add_fastener(geom, "shell", hosts=[panel, base])

    floors = [Floor(base, T_FLOOR, T_FLOOR)]
    for t in range(1, tiers):
        z0 = tier_z[t] - T_SHELF
        shelf = b.add(f"shelf_{t}", box_mesh(*_box((-hx + PILLAR, -hy, z0), (hx - PILLAR, hy, tier_z[t]))),
                      PartKind.REGULAR, Tool.SUCTION, "shell")  # fmt: skip
        below = floors[t - 1]
        # Posts alternate between two columns so a shelf's posts never stand on the tie
        # screw heads of the shelf below.
        col = (t - 1) % 2
        for sx, sy in corners:
            cx = sx * (hx - PILLAR - POST / 2 - col * (POST + 2.0))
            cy = sy * (hy - POST / 2)
            post = b.add(b.unique("shelf_post"),
                         box_mesh(*_box((cx - POST / 2, cy - POST / 2, below.z_top),
                                        (cx + POST / 2, cy + POST / 2, z0))),
                         PartKind.REGULAR, Tool.GRIPPER, "shell")  # fmt: skip
            L = round(T_SHELF + (z0 - below.z_top) + TIE_ENGAGE)
            geom = cap_screw("M5", L, "+z", (cx * MM, cy * MM, tier_z[t] * MM))
            b.add_fastener(geom, "shell", hosts=[shelf, post, below.part])
        floors.append(Floor(shelf, tier_z[t], T_SHELF))

    for k, (m, t, x, y) in enumerate(packed):
        m.build(b, -width / 2 + x, -depth / 2 + y, floors[t], f"{m.kind}_{k:03d}")

    names = [r.name for r in b.records]
    targets = [names.index(target_name)]
    notes = [
        f"generated {kind}: {len(names)} parts, seed {seed}, {tiers} tier(s), {W:.0f} x {D:.0f} x {H:.0f} mm",
    ]
    product = b.build(f"{kind}_{n_parts}_s{seed}", base=base, targets=targets, notes=notes)
    product.set_plan(plan_rounds(product))
    if len(product.removal_plan) != len(names) - 1:
        log.warning("generated %s: only %d of %d parts have a removal step",
                    product.assembly.name, len(product.removal_plan), len(names) - 1)  # fmt: skip
    return product


def generate_product(n_parts: int, seed: int = 0, kind: str = "enclosure") -> Assembly:
    """An electro-mechanical product of about ``n_parts`` parts (exact for the supported
    range unless noted in ``Assembly.notes``), deterministic per ``seed``.

    ``kind``: ``"enclosure"`` (default: motor target, stacked controller board),
    ``"condenser"`` (large fan motor, target the motor), ``"television"`` (flat: one
    tier up to 200 parts, no motor, target the controller board). Metres, +z up,
    base = ``base_chassis``.
    Raises :class:`~planning_core.errors.InputError` for an unknown kind or an
    ``n_parts`` outside [40, 1200].
    """
    return build_product(n_parts, seed, kind).assembly


def condenser_unit(seed: int = 0) -> Assembly:
    """Stand-in for the paper's Object A: a 74-part condenser unit, target the motor."""
    return generate_product(74, seed, kind="condenser")


def television(seed: int = 0) -> Assembly:
    """Stand-in for the paper's Object B: a 133-part television, target the controller board."""
    return generate_product(133, seed, kind="television")
