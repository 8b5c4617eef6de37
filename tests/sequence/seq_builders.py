"""Hand-made ``StructureAnalysis`` objects for the sequence tests.

``from_relations`` builds one from explicit relations; ``fig3_structure`` is the paper's
Fig. 3 example written out by hand; ``voxel_structure`` derives every relation from a
small voxel model (parts = sets of unit cells), so blocking, contact and gravity are
consistent by construction; ``stacked_product`` generates random voxel products
(plates stacked up to three levels on a base slab, pinned by vertical screws whose heads
can be hidden under later plates) that are fully disassemblable along +z.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np

from planning_core.assembly.model import PartKind, Tool
from planning_core.structure.model import StructureAnalysis

AXIS6 = np.array(
    [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]],
    dtype=float,
)
DIR = {"+x": 0, "-x": 1, "+y": 2, "-y": 3, "+z": 4, "-z": 5}
OPP = {0: 1, 1: 0, 2: 3, 3: 2, 4: 5, 5: 4}


def from_relations(
    names: Sequence[str],
    kinds: Sequence[PartKind],
    base: int,
    *,
    blocks: Iterable[tuple[int, int, Iterable[str]]] = (),
    contacts: Iterable[tuple[int, int]] = (),
    connections: Iterable[tuple[int, int]] = (),
    constraints: Iterable[tuple[int, int]] = (),
    targets: Sequence[int] = (),
    tools: Sequence[Tool] | None = None,
    centroids: np.ndarray | None = None,
) -> StructureAnalysis:
    """``blocks``: (i, j, dirs) = moving i along each of dirs collides with j (the
    opposite relation for j is added). Gravity blocking is derived from -z."""
    n = len(names)
    blocking = np.zeros((6, n, n), dtype=bool)
    for i, j, dirs in blocks:
        for d in dirs:
            di = DIR[d]
            blocking[di, i, j] = True
            blocking[OPP[di], j, i] = True
    contact = np.zeros((n, n), dtype=bool)
    for i, j in contacts:
        contact[i, j] = contact[j, i] = True
    connection = np.zeros((n, n), dtype=bool)
    for f, p in connections:
        connection[f, p] = True
        contact[f, p] = contact[p, f] = True
    if centroids is None:
        centroids = np.array([[0.05 * i, 0.01 * (i % 3), 0.02 * (i % 2)] for i in range(n)], dtype=float)
    return _analysis(
        names, kinds, tools, base, targets, contact, blocking, connection, list(constraints), centroids
    )


def _analysis(
    names: Sequence[str],
    kinds: Sequence[PartKind],
    tools: Sequence[Tool] | None,
    base: int,
    targets: Sequence[int],
    contact: np.ndarray,
    blocking: np.ndarray,
    connection: np.ndarray,
    constraints: list[tuple[int, int]],
    centroids: np.ndarray,
) -> StructureAnalysis:
    """The StructureAnalysis of explicit relations: six axis directions, fasteners along -z."""
    if tools is None:
        tools = [Tool.DRIVER if k is PartKind.FASTENER else Tool.GRIPPER for k in kinds]
    axes = np.full((len(kinds), 3), np.nan)
    axes[[k is PartKind.FASTENER for k in kinds]] = [0.0, 0.0, -1.0]
    return StructureAnalysis(
        part_names=list(names),
        kinds=list(kinds),
        tools=list(tools),
        base=base,
        targets=list(targets),
        directions=AXIS6.copy(),
        contact=contact,
        blocking=blocking,
        gravity_blocking=blocking[DIR["-z"]].copy(),
        connection=connection,
        constraint_edges=constraints,
        centroids=np.asarray(centroids, dtype=float),
        fastener_axes=axes,
    )


def fig3_structure() -> StructureAnalysis:
    """Paper Fig. 3: P1-P4 screws; P7 fixed to base P6 by P1, P2; P5 fixed by P3, P4 and
    covering P7 and the heads of P1, P2 (constraints P5->P1, P5->P2, P5->P7)."""
    F, R, B = PartKind.FASTENER, PartKind.REGULAR, PartKind.BASE
    names = ["P1", "P2", "P3", "P4", "P5", "P6", "P7"]
    kinds = [F, F, F, F, R, B, R]
    P1, P2, P3, P4, P5, P6, P7 = range(7)
    side = ["+x", "-x", "+y", "-y"]
    blocks: list[tuple[int, int, Iterable[str]]] = []
    for s in (P1, P2):  # screws of P7: shank in P7 and P6, head under P5
        blocks += [(s, P7, side), (s, P6, [*side, "-z"]), (s, P5, ["+z"])]
        blocks += [(P7, s, ["+z"])]  # P7 going up hits the screw head
    for s in (P3, P4):  # screws of P5: shank in P5 and P6, head free above
        blocks += [(s, P5, side), (s, P6, [*side, "-z"])]
        blocks += [(P5, s, ["+z"])]
    blocks += [(P7, P6, ["-z", "+x", "-x", "+y", "-y"])]  # P7 in a pocket of P6
    blocks += [(P7, P5, ["+z"])]  # under the overhang of P5
    blocks += [(P5, P6, ["-z"])]
    cent = np.array(
        [
            [0.02, 0.0, 0.03],
            [0.06, 0.0, 0.03],
            [0.12, 0.0, 0.05],
            [0.16, 0.0, 0.05],
            [0.10, 0.0, 0.045],
            [0.08, 0.0, 0.01],
            [0.04, 0.0, 0.025],
        ]
    )
    return from_relations(
        names,
        kinds,
        P6,
        blocks=blocks,
        contacts=[(P6, P5), (P6, P7)],
        connections=[(P1, P7), (P1, P6), (P2, P7), (P2, P6), (P3, P5), (P3, P6), (P4, P5), (P4, P6)],
        constraints=[(P5, P1), (P5, P2), (P5, P7), (P1, P7), (P2, P7), (P3, P5), (P4, P5)],
        targets=[P7],
        tools=[Tool.DRIVER] * 4 + [Tool.SUCTION, Tool.GRIPPER, Tool.GRIPPER],
        centroids=cent,
    )


def voxel_structure(
    grid: np.ndarray,
    names: Sequence[str],
    kinds: Sequence[PartKind],
    base: int,
    connections: Iterable[tuple[int, int]],
    targets: Sequence[int] = (),
    tools: Sequence[Tool] | None = None,
) -> StructureAnalysis:
    """Relations of a voxel model: ``grid[x, y, z]`` = part id or -1.

    Blocking along an axis = some cell of i sees a cell of j further along that axis;
    contact = face-adjacent cells; gravity = blocking along -z; constraint edges by the
    PLANNING rule (stuck part: blockers of its direction with the fewest, ties +z first;
    fastener f of p: f -> p)."""
    n = len(names)
    blocking = np.zeros((6, n, n), dtype=bool)
    contact = np.zeros((n, n), dtype=bool)
    cells = [np.argwhere(grid == i) for i in range(n)]
    shape = np.array(grid.shape)
    for i in range(n):
        for d in range(6):
            step = AXIS6[d].astype(int)
            for c in cells[i]:
                q = c + step
                while (q >= 0).all() and (q < shape).all():
                    j = grid[tuple(q)]
                    if j >= 0 and j != i:
                        blocking[d, i, j] = True
                    q = q + step
                q = c + step
                if (q >= 0).all() and (q < shape).all():
                    j = grid[tuple(q)]
                    if j >= 0 and j != i:
                        contact[i, j] = contact[j, i] = True
    connection = np.zeros((n, n), dtype=bool)
    for f, p in connections:
        connection[f, p] = True
    constraints: set[tuple[int, int]] = set()
    order = [DIR["+z"], *[d for d in range(6) if d != DIR["+z"]]]
    for b in range(n):
        if b == base:
            continue
        counts = [int(blocking[d, b].sum()) for d in range(6)]
        if min(counts) > 0:
            best = min(order, key=lambda d: (counts[d], order.index(d)))
            for a in np.flatnonzero(blocking[best, b]):
                if int(a) != base:
                    constraints.add((int(a), b))
    for f, p in connections:
        if p != base:
            constraints.add((f, p))
    cent = np.array([c.mean(axis=0) * 0.01 if len(c) else np.zeros(3) for c in cells], dtype=float)
    return _analysis(
        names, kinds, tools, base, targets, contact, blocking, connection, sorted(constraints), cent
    )


def stacked_product(seed: int, n_plates: int = 8, size: int = 8, levels: int = 3) -> StructureAnalysis:
    """A random voxel product (see :func:`_stacked_once`) whose top-down order is valid.

    Voxel artefacts (a plate whose only support cell was later drilled for a pin) can
    leave a product that is not fully disassemblable; those draws are skipped, so the
    result is deterministic per seed and always fully disassemblable."""
    from planning_core.sequence.feasibility import check_order

    k = 0
    while True:
        s = _stacked_once(seed * 1000 + k, n_plates, size, levels)
        if check_order(s, list(range(s.n - 1, 0, -1))).ok:
            return s
        k += 1


def _stacked_once(seed: int, n_plates: int, size: int, levels: int) -> StructureAnalysis:
    """Random voxel product: base slab, plates stacked on it, vertical pins (screws).

    Every plate rests on cells below it; each plate gets 1-2 pins through it into the
    part below (head one cell above the plate). Later plates may cover earlier pins'
    heads (hidden fasteners). Built bottom-up, so removing top-down along +z always
    works: the product is fully disassemblable.
    """
    rng = np.random.default_rng(seed)
    H = 2 * levels + 3
    grid = -np.ones((size, size, H), dtype=int)
    names = ["base"]
    kinds = [PartKind.BASE]
    grid[:, :, 0] = 0
    connections: list[tuple[int, int]] = []
    heights = np.ones((size, size), dtype=int)  # first free z per column
    placed = 0
    attempts = 0
    while placed < n_plates and attempts < 400:
        attempts += 1
        w, d = int(rng.integers(2, 5)), int(rng.integers(2, 5))
        x0, y0 = int(rng.integers(0, size - w + 1)), int(rng.integers(0, size - d + 1))
        foot = heights[x0 : x0 + w, y0 : y0 + d]
        z = int(foot.max())
        if z + 2 >= H:
            continue
        # must rest on something below (some cell directly under is occupied)
        under = grid[x0 : x0 + w, y0 : y0 + d, z - 1]
        if not any(int(u) >= 0 and kinds[int(u)] is not PartKind.FASTENER for u in under.ravel()):
            continue
        pid = len(names)
        names.append(f"plate{placed}")
        kinds.append(PartKind.REGULAR)
        grid[x0 : x0 + w, y0 : y0 + d, z] = pid
        heights[x0 : x0 + w, y0 : y0 + d] = z + 1
        placed += 1
        # pins: through the plate into the part below, head above
        spots = [(x, y) for x in range(x0, x0 + w) for y in range(y0, y0 + d) if grid[x, y, z - 1] >= 0]
        spots = [(x, y) for x, y in spots if names[int(grid[x, y, z - 1])].startswith(("base", "plate"))]
        rng.shuffle(spots)
        # keep one supported spot free of pins so the plate still rests on its support
        for x, y in spots[1 : 1 + int(rng.integers(1, 3))]:
            below = int(grid[x, y, z - 1])
            if below >= 0 and kinds[below] is PartKind.FASTENER:
                continue
            fid = len(names)
            names.append(f"pin{fid}")
            kinds.append(PartKind.FASTENER)
            grid[x, y, z - 1] = fid
            grid[x, y, z] = fid
            grid[x, y, z + 1] = fid
            heights[x, y] = z + 2
            connections += [(fid, pid), (fid, below)]
    targets = [i for i, k in enumerate(kinds) if k is PartKind.REGULAR][:1]
    return voxel_structure(grid, names, kinds, 0, connections, targets=targets)
