"""Internal modules of a generated product: boards on standoffs, a motor on a bracket,
a clamped power supply, a DIN rail with terminal blocks, small lugs, speakers, fans.

Each module is sized from a seeded generator when it is created (so a layout can be
packed before any mesh exists) and builds its parts on a floor (the chassis or a
shelf) when placed. Dimensions are in **millimetres** inside this module (ISO parts
are specified in mm) and converted to metres once, in :func:`_box` / the fastener
builders. Local frame of a module: its footprint's min corner ``(x0, y0)`` on the top
face of its floor at height ``z0`` (all mm, assembly frame, +z up).

Every module can be taken apart from above (+z) once its own fasteners are out,
except the motor, whose bolts run horizontally (along +-x) so the cell has to turn the
product; at most one motor is placed per packing row so no two horizontal bolt
corridors cross (see :mod:`planning_core.samples.enclosure`).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from planning_core.assembly.model import PartKind, Tool
from planning_core.samples.builder import Box, ProductBuilder
from planning_core.samples.parts import (
    METRIC,
    MM,
    box_mesh,
    cap_screw,
    hex_bolt,
    hex_nut,
    plain_washer,
    revolve_placed,
    standard_length,
    union_boxes,
)

PCB_T = 1.6  # board thickness, mm
SCREW_INTO_FLOOR = 3.0  # thread engagement of a screw in a chassis / shelf floor, mm


def _box(lo: tuple[float, float, float], hi: tuple[float, float, float]) -> Box:
    """A box given in mm, returned in metres."""
    return np.asarray(lo, dtype=float) * MM, np.asarray(hi, dtype=float) * MM


def _round(x: float, step: float = 0.5) -> float:
    return float(np.round(x / step) * step)


@dataclass
class Floor:
    """Where a module stands: part index of the floor, its top height and thickness (mm)."""

    part: int
    z_top: float
    thickness: float


class Module(ABC):
    """A placeable group of parts with a known footprint ``w x d`` (mm, along x, y),
    height ``h`` (mm above its floor) and part count."""

    kind: str = "module"
    horizontal: bool = False  # has fasteners removed sideways (one such module per row)
    w: float
    d: float
    h: float

    @property
    @abstractmethod
    def count(self) -> int: ...

    @property
    @abstractmethod
    def fasteners(self) -> int:
        """How many of :attr:`count` are fasteners."""

    @abstractmethod
    def build(self, b: ProductBuilder, x0: float, y0: float, floor: Floor, tag: str) -> None: ...


class BoardModule(Module):
    """One or two stacked PCBs on standoffs, optionally a heatsink on the top board.

    The lower board's corner screws pass through board and standoff into the floor;
    the upper board stands on its own standoffs (further inboard) on the lower board,
    its screws thread into the lower board. The upper board lies over the lower
    board's screw heads: they are hidden until it is gone.
    """

    kind = "board"

    def __init__(self, rng: np.random.Generator, role: str | None, levels: int, heatsink: bool) -> None:
        self.role = role
        self.levels = levels
        self.w = _round(rng.uniform(55.0, 110.0))
        self.d = _round(rng.uniform(45.0, 90.0))
        self.L1 = int(rng.choice([10, 12]))  # lower screw length: board + standoff + engagement
        self.hs1 = self.L1 - PCB_T - SCREW_INTO_FLOOR
        self.L2 = int(rng.choice([12, 16]))
        self.hs2 = self.L2 - PCB_T - 1.0  # upper screws end 1 mm into the lower board
        side = min(self.w, self.d) - 36.0
        self.heatsink = heatsink and levels == 2 and side >= 16.0
        self.hk_side = _round(min(side, 40.0))
        self.hk_L = int(rng.choice([12, 16]))
        self.hk_h = self.hk_L - 1.0  # heatsink screws end 1 mm into the top board
        top = self.hs1 + PCB_T
        if levels == 2:
            top += self.hs2 + PCB_T
        top += self.hk_h + METRIC["M3"].cap_head_h if self.heatsink else METRIC["M3"].cap_head_h
        self.h = top

    @property
    def count(self) -> int:
        n = 9
        if self.levels == 2:
            n += 9
        if self.heatsink:
            n += 3
        return n

    @property
    def fasteners(self) -> int:
        return 4 * self.levels + (2 if self.heatsink else 0)

    def _board(
        self,
        b: ProductBuilder,
        x0: float,
        y0: float,
        z: float,
        inset: float,
        hs: float,
        L: int,
        below: int,
        name: str,
        tag: str,
    ) -> int:
        """Standoffs of height ``hs`` at ``inset`` from the corners, a board on them and
        four M3 screws through board and standoff into ``below``."""
        w, d = self.w, self.d
        board = b.add(name, box_mesh(*_box((x0, y0, z + hs), (x0 + w, y0 + d, z + hs + PCB_T))),
                      PartKind.REGULAR, Tool.GRIPPER, tag)  # fmt: skip
        r = 3.0  # round spacer, 6 mm across
        for cx, cy in ((x0 + inset, y0 + inset), (x0 + w - inset, y0 + inset),
                       (x0 + inset, y0 + d - inset), (x0 + w - inset, y0 + d - inset)):  # fmt: skip
            prof = [(0.0, z * MM), (r * MM, z * MM), (r * MM, (z + hs) * MM), (0.0, (z + hs) * MM)]
            mesh = revolve_placed(prof, 16, "+z", (cx * MM, cy * MM, 0.0))
            st = b.add(b.unique("standoff_M3"), mesh, PartKind.REGULAR, Tool.GRIPPER, tag,
                       proxies=[_box((cx - r, cy - r, z), (cx + r, cy + r, z + hs))])  # fmt: skip
            geom = cap_screw("M3", L, "+z", (cx * MM, cy * MM, (z + hs + PCB_T) * MM))
            b.add_fastener(geom, tag, hosts=[board, st, below])
        return board

    def build(self, b: ProductBuilder, x0: float, y0: float, floor: Floor, tag: str) -> None:
        z = floor.z_top
        name1 = self.role if self.role else b.unique("pcb")  # in a stack: the lower, hidden board
        lower = self._board(b, x0, y0, z, 4.0, self.hs1, self.L1, floor.part, name1, tag)
        if self.levels == 1:
            return
        z2 = z + self.hs1 + PCB_T
        upper = self._board(b, x0, y0, z2, 12.0, self.hs2, self.L2, lower, b.unique("mezzanine_pcb"), tag)
        if not self.heatsink:
            return
        zt = z2 + self.hs2 + PCB_T
        s = self.hk_side
        hx0, hy0 = x0 + (self.w - s) / 2, y0 + (self.d - s) / 2
        hk = b.add(b.unique("heatsink"), box_mesh(*_box((hx0, hy0, zt), (hx0 + s, hy0 + s, zt + self.hk_h))),
                   PartKind.REGULAR, Tool.GRIPPER, tag)  # fmt: skip
        for cx, cy in ((hx0 + 4.0, hy0 + 4.0), (hx0 + s - 4.0, hy0 + s - 4.0)):
            geom = cap_screw("M3", self.hk_L, "+z", (cx * MM, cy * MM, (zt + self.hk_h) * MM))
            b.add_fastener(geom, tag, hosts=[hk, upper])


class MotorModule(Module):
    """A flanged motor bolted to the upright of an L-bracket; the bracket's foot is
    screwed to the floor *under* the motor (hidden until the motor is out).

    Axis of the motor along ``sign * x``. Four hex bolts on the flange's bolt circle
    (at 0/90/180/270 degrees, so their heads clear the motor body when pulled out along
    ``sign * x``) pass through flange and upright; a washer and a hex nut on the other
    side of the upright come off along ``-sign * x``.
    """

    kind = "motor"
    horizontal = True

    def __init__(
        self, rng: np.random.Generator, role: str | None, washers: bool, large: bool = False
    ) -> None:
        self.role = role
        self.washers = washers
        self.sign = 1.0 if rng.random() < 0.5 else -1.0
        self.Rb = _round(rng.uniform(24.0, 32.0) if large else rng.uniform(18.0, 28.0))
        # body short enough that a nut-runner's motor body (from 80 mm in front of the
        # head, the default driver) passes behind the motor's end
        self.Lb = _round(rng.uniform(50.0, 72.0))
        self.size = "M5" if self.Rb >= 26.0 else "M4"
        s = METRIC[self.size]
        head_r = s.hex_af / 2 / np.cos(np.pi / 6)  # hex head circumradius (mm)
        # bolt circle: a socket (head + 2 mm wall) fits between the heads and the motor body
        self.rc = _round(self.Rb + head_r + 2.0 + 2.5)
        self.Rf = self.rc + head_r + 3.0  # flange radius
        self.tfl = 5.0  # flange thickness
        self.tb, self.tfo = 4.0, 4.0  # bracket upright / foot thickness
        # motor axis above the floor: the lowest bolt >= 32 mm up, so the nut-runner's
        # body (25 mm radius) clears the floor when the bolt is driven out sideways
        self.zc = max(self.tfo + self.Rf + 3.0, self.rc + 32.0)
        self.hu = self.zc + self.rc + 9.0  # upright height
        self.wu = 2.0 * (self.rc + 9.0)  # bracket width (y)
        # foot length under the motor; its screws (at the far end) stay >= 41 mm from the
        # upright so a nut-runner's 25 mm body passes the upright's top
        self.lf = max(self.tfl + 0.6 * self.Lb, 48.0)
        self.ls = 15.0  # rear shaft length
        stack = self.tfl + self.tb + (s.washer_h if washers else 0.0) + s.nut_h
        self.L = standard_length(stack + 1.5)  # at least 1.5 mm of thread beyond the nut
        self.nut_side = self.L - self.tfl - self.tb + 1.0  # footprint behind the upright
        self.front = self.tb + max(self.lf, self.tfl + self.Lb + self.ls)
        self.w = self.nut_side + self.front
        # 16 mm of free floor on each side: the nut-runner's body around the outer bolts
        # must clear whatever stands beside the module
        self.d = self.wu + 32.0
        self.h = max(self.hu, self.zc + self.Rf)

    @property
    def count(self) -> int:
        return 1 + 2 + 1 + 4 * (3 if self.washers else 2)

    @property
    def fasteners(self) -> int:
        return 2 + 4 * (3 if self.washers else 2)

    def build(self, b: ProductBuilder, x0: float, y0: float, floor: Floor, tag: str) -> None:
        # The bolts are driven out on the motor's side: point the motor at the product's
        # middle (x = 0), away from the chassis wall behind it. The footprint does not
        # depend on the sign; the random draw in __init__ stays for the seed stream.
        sg = 1.0 if x0 + self.w / 2 < 0 else -1.0
        self.sign = sg
        z = floor.z_top
        yc = y0 + self.d / 2
        # Local coordinate u runs along the motor axis from the upright's back face.
        ux = x0 + self.nut_side if sg > 0 else x0 + self.w - self.nut_side

        def span_x(u0: float, u1: float) -> tuple[float, float]:
            a, c = ux + sg * u0, ux + sg * u1
            return min(a, c), max(a, c)

        ax = "+x" if sg > 0 else "-x"
        back = "-x" if sg > 0 else "+x"
        hw = self.wu / 2
        up_x, foot_x = span_x(0.0, self.tb), span_x(0.0, self.tb + self.lf)
        upright = _box((up_x[0], yc - hw, z), (up_x[1], yc + hw, z + self.hu))
        foot = _box((foot_x[0], yc - hw, z), (foot_x[1], yc + hw, z + self.tfo))
        bracket = b.add(b.unique("motor_bracket"), union_boxes([upright, foot]), PartKind.REGULAR,
                        Tool.GRIPPER, tag, proxies=[upright, foot])  # fmt: skip
        # Motor: flange disc, body and rear shaft, one solid of revolution about its axis.
        u_fl = self.tb
        prof = [
            (0.0, u_fl), (self.Rf, u_fl), (self.Rf, u_fl + self.tfl), (self.Rb, u_fl + self.tfl),
            (self.Rb, u_fl + self.tfl + self.Lb), (4.0, u_fl + self.tfl + self.Lb),
            (4.0, u_fl + self.tfl + self.Lb + self.ls), (0.0, u_fl + self.tfl + self.Lb + self.ls),
        ]  # fmt: skip
        prof_m = [(r * MM, u * MM) for r, u in prof]
        origin = (ux * MM, yc * MM, (z + self.zc) * MM)
        mesh = revolve_placed(prof_m, 32, ax, origin)
        zc = z + self.zc
        fl_x = span_x(u_fl, u_fl + self.tfl)
        bd_x = span_x(u_fl + self.tfl, u_fl + self.tfl + self.Lb)
        sh_x = span_x(u_fl + self.tfl + self.Lb, u_fl + self.tfl + self.Lb + self.ls)
        proxies = [
            _box((fl_x[0], yc - self.Rf, zc - self.Rf), (fl_x[1], yc + self.Rf, zc + self.Rf)),
            _box((bd_x[0], yc - self.Rb, zc - self.Rb), (bd_x[1], yc + self.Rb, zc + self.Rb)),
            _box((sh_x[0], yc - 4.0, zc - 4.0), (sh_x[1], yc + 4.0, zc + 4.0)),
        ]
        name = self.role if self.role else b.unique("motor")
        motor = b.add(name, mesh, PartKind.REGULAR, Tool.GRIPPER, tag, proxies=proxies)
        s = METRIC[self.size]
        for dy, dz in ((0.0, self.rc), (0.0, -self.rc), (self.rc, 0.0), (-self.rc, 0.0)):
            y, zz = (yc + dy) * MM, (zc + dz) * MM
            seat = ((ux + sg * (u_fl + self.tfl)) * MM, y, zz)
            bolt = b.add_fastener(hex_bolt(self.size, self.L, ax, seat), tag, hosts=[motor, bracket])
            u_back = 0.0
            washer = None
            if self.washers:
                w_seat = ((ux - sg * u_back) * MM, y, zz)
                washer = b.add_fastener(plain_washer(self.size, back, w_seat), tag, hosts=[bolt, bracket])
                u_back += s.washer_h
            n_seat = ((ux - sg * u_back) * MM, y, zz)
            nut = b.add_fastener(hex_nut(self.size, back, n_seat), tag, hosts=[bolt])
            # A bolt is unscrewed only once its nut (and washer) are off.
            b.records[bolt].before.extend([nut] if washer is None else [nut, washer])
            if washer is not None:
                b.records[washer].before.append(nut)
            if not self.washers:
                b.link(nut, [bracket])
        # Foot screws, under the motor body: reachable only once the motor is out.
        ys = min(hw - 6.0, self.Rb - 5.0)
        fx = ux + sg * (self.tb + self.lf - 7.0)
        for y in (yc - ys, yc + ys):
            geom = cap_screw("M4", 8, "+z", (fx * MM, y * MM, (z + self.tfo) * MM))
            b.add_fastener(geom, tag, hosts=[bracket, floor.part])


class ClampedBoxModule(Module):
    """A box-shaped unit (power supply, transformer) held down by a hat-shaped strap
    across its top, whose two feet are screwed to the floor."""

    kind = "clamped"
    T = 2.0  # strap thickness
    FOOT = 14.0  # foot length

    def __init__(self, rng: np.random.Generator, role: str | None, stem: str = "power_supply") -> None:
        self.role = role
        self.stem = stem
        self.bw = _round(rng.uniform(60.0, 110.0))
        self.bd = _round(rng.uniform(40.0, 80.0))
        self.bh = _round(rng.uniform(30.0, 50.0))
        self.w = self.bw
        self.d = self.bd + 2 * (self.T + self.FOOT)
        self.h = self.bh + self.T

    @property
    def count(self) -> int:
        return 4

    @property
    def fasteners(self) -> int:
        return 2

    def build(self, b: ProductBuilder, x0: float, y0: float, floor: Floor, tag: str) -> None:
        z, T, F = floor.z_top, self.T, self.FOOT
        by0 = y0 + T + F
        name = self.role if self.role else b.unique(self.stem)
        b.add(name, box_mesh(*_box((x0, by0, z), (x0 + self.bw, by0 + self.bd, z + self.bh))),
              PartKind.REGULAR, Tool.GRIPPER, tag)  # fmt: skip
        xc, hw = x0 + self.bw / 2, 8.0
        y1 = by0 + self.bd
        boxes = [
            _box((xc - hw, by0 - T, z + self.bh), (xc + hw, y1 + T, z + self.bh + T)),  # bar
            _box((xc - hw, by0 - T, z), (xc + hw, by0, z + self.bh)),  # legs
            _box((xc - hw, y1, z), (xc + hw, y1 + T, z + self.bh)),
            _box((xc - hw, y0, z), (xc + hw, by0 - T, z + T)),  # feet
            _box((xc - hw, y1 + T, z), (xc + hw, y1 + T + F, z + T)),
        ]
        clamp = b.add(b.unique(f"{self.stem}_clamp"), union_boxes(boxes), PartKind.REGULAR, Tool.GRIPPER,
                      tag, proxies=boxes)  # fmt: skip
        for y in (y0 + F / 2, y1 + T + F / 2):
            geom = cap_screw("M4", 6, "+z", (xc * MM, y * MM, (z + T) * MM))
            b.add_fastener(geom, tag, hosts=[clamp, floor.part])


class TerminalRailModule(Module):
    """A DIN rail screwed to the floor with ``k`` snap-on terminal blocks side by side
    (snap fits are not fasteners: each block is held against gravity by the rail and
    lifts off upward)."""

    kind = "rail"
    PITCH, END = 6.2, 14.0
    RAIL_W, RAIL_H = 35.0, 7.5
    BLOCK_W, BLOCK_H = 45.0, 35.0

    def __init__(self, k: int) -> None:
        self.d = self.BLOCK_W
        self.h = self.RAIL_H + self.BLOCK_H
        self.resize(k)

    def resize(self, k: int) -> None:
        """Carry ``k`` terminal blocks (the rail grows with them)."""
        self.k = k
        self.w = self.k * self.PITCH + 2 * self.END

    @property
    def count(self) -> int:
        return 3 + self.k

    @property
    def fasteners(self) -> int:
        return 2

    def build(self, b: ProductBuilder, x0: float, y0: float, floor: Floor, tag: str) -> None:
        z = floor.z_top
        ry0 = y0 + (self.BLOCK_W - self.RAIL_W) / 2
        rail = b.add(b.unique("din_rail"),
                     box_mesh(*_box((x0, ry0, z), (x0 + self.w, ry0 + self.RAIL_W, z + self.RAIL_H))),
                     PartKind.REGULAR, Tool.GRIPPER, tag)  # fmt: skip
        yc = ry0 + self.RAIL_W / 2
        for x in (x0 + self.END / 2, x0 + self.w - self.END / 2):
            geom = cap_screw("M4", 10, "+z", (x * MM, yc * MM, (z + self.RAIL_H) * MM))
            b.add_fastener(geom, tag, hosts=[rail, floor.part])
        zt = z + self.RAIL_H
        for i in range(self.k):
            bx = x0 + self.END + i * self.PITCH
            mesh = box_mesh(*_box((bx, y0, zt), (bx + self.PITCH, y0 + self.BLOCK_W, zt + self.BLOCK_H)))
            b.add(b.unique("terminal_block"), mesh, PartKind.REGULAR, Tool.GRIPPER, tag)


class LugModule(Module):
    """A grounding lug (small plate) screwed to the floor."""

    kind = "lug"

    def __init__(self) -> None:
        self.w, self.d, self.h = 24.0, 12.0, 2.0 + METRIC["M4"].cap_head_h

    @property
    def count(self) -> int:
        return 2

    @property
    def fasteners(self) -> int:
        return 1

    def build(self, b: ProductBuilder, x0: float, y0: float, floor: Floor, tag: str) -> None:
        z = floor.z_top
        lug = b.add(b.unique("ground_lug"), box_mesh(*_box((x0, y0, z), (x0 + 24.0, y0 + 12.0, z + 2.0))),
                    PartKind.REGULAR, Tool.GRIPPER, tag)  # fmt: skip
        geom = cap_screw("M4", 6, "+z", ((x0 + 6.0) * MM, (y0 + 6.0) * MM, (z + 2.0) * MM))
        b.add_fastener(geom, tag, hosts=[lug, floor.part])


class FanModule(Module):
    """A small axial fan (a 10 mm thick block) lying on the floor, two diagonal screws."""

    kind = "fan"

    def __init__(self, rng: np.random.Generator) -> None:
        self.side = float(rng.choice([40.0, 50.0, 60.0]))
        self.w = self.d = self.side
        self.h = 10.0 + METRIC["M3"].cap_head_h

    @property
    def count(self) -> int:
        return 3

    @property
    def fasteners(self) -> int:
        return 2

    def build(self, b: ProductBuilder, x0: float, y0: float, floor: Floor, tag: str) -> None:
        z, s = floor.z_top, self.side
        fan = b.add(b.unique("fan"), box_mesh(*_box((x0, y0, z), (x0 + s, y0 + s, z + 10.0))),
                    PartKind.REGULAR, Tool.GRIPPER, tag)  # fmt: skip
        for cx, cy in ((x0 + 4.0, y0 + 4.0), (x0 + s - 4.0, y0 + s - 4.0)):
            geom = cap_screw("M3", 12, "+z", (cx * MM, cy * MM, (z + 10.0) * MM))
            b.add_fastener(geom, tag, hosts=[fan, floor.part])


class SpeakerModule(Module):
    """A round speaker: flange ring on the floor and a magnet body above it, two screws
    through the flange."""

    kind = "speaker"

    def __init__(self, rng: np.random.Generator, role: str | None) -> None:
        self.role = role
        self.R = _round(rng.uniform(25.0, 40.0))
        self.hb = _round(rng.uniform(15.0, 25.0))
        self.w = self.d = 2 * self.R
        self.h = 3.0 + self.hb

    @property
    def count(self) -> int:
        return 3

    @property
    def fasteners(self) -> int:
        return 2

    def build(self, b: ProductBuilder, x0: float, y0: float, floor: Floor, tag: str) -> None:
        z, R, rb = floor.z_top, self.R, 0.55 * self.R
        cx, cy = x0 + R, y0 + R
        prof = [(0.0, 0.0), (R, 0.0), (R, 3.0), (rb, 3.0), (rb, 3.0 + self.hb), (0.0, 3.0 + self.hb)]
        mesh = revolve_placed([(r * MM, h * MM) for r, h in prof], 32, "+z", (cx * MM, cy * MM, z * MM))
        proxies = [_box((cx - R, cy - R, z), (cx + R, cy + R, z + 3.0)),
                   _box((cx - rb, cy - rb, z + 3.0), (cx + rb, cy + rb, z + 3.0 + self.hb))]  # fmt: skip
        name = self.role if self.role else b.unique("speaker")
        spk = b.add(name, mesh, PartKind.REGULAR, Tool.GRIPPER, tag, proxies=proxies)
        for sx in (cx - R + 4.0, cx + R - 4.0):
            geom = cap_screw("M3", 6, "+z", (sx * MM, cy * MM, (z + 3.0) * MM))
            b.add_fastener(geom, tag, hosts=[spk, floor.part])
