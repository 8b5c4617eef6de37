"""A driver's bit / socket / extension library: which fittings a fastener head takes, and the
collision geometry and TCP of a driver fitted with one (see :class:`ToolLibrary`).

Geometry of a fitted driver, along the TCP z axis of the tool (orientation of ``ToolConfig.tcp``),
from the flange: the motor body (``geometry.radius_m``, ``geometry.length_m``), then the
extension bar (``ExtensionConfig.length_m``, ``radius_m``; none for length 0), then the bit or
socket (``length_m``, ``tip_radius_m`` / ``outer_radius_m``) ending at the TCP. So the TCP lies
at body + extension + bit / socket length from the flange: an extension moves the body away
from the head. A driver with an angle head (``geometry.angle_head``, an angle nut-runner) has
its body along the flange's z axis and the head after it; the extension and the bit or socket
then leave the head's housing across the body, along the TCP z axis, from the spindle halfway
along the head. Metres throughout.

Selection (:func:`fitting_candidates`): a fastener the name or the label shows to have an
external hex (bolt, nut, washer, "hex head") takes a socket; other fasteners (screws: pan,
countersunk, cap, combination heads) take a bit of the drive their name shows (cross, hex
socket, Torx; any drive when the name says nothing), falling back to a socket when no bit is
made for a head that large (a hex-head screw). Among the fittings whose head range holds the
head (:data:`HEAD_TOLERANCE` for the modelling of CAD heads; a bit made for the head comes
before one that takes it only within the tolerance, then the slimmest, then the drive order
of :data:`DRIVE_ORDER`), the best piece of each length is kept (a wider one of the same length
collides wherever the slimmer one does) and the candidates are ordered by extension length
(shortest first), then piece length. A screw head smaller than every bit's range takes the
smallest bits; a head no fitting takes gets a reason naming its size and the largest socket.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Literal

import fcl
import numpy as np

from planning_core.assembly.model import FastenerType
from planning_core.cell.config import (
    BitConfig,
    DriveType,
    ExtensionConfig,
    SocketConfig,
    ToolConfig,
    ToolLibrary,
)

HEAD_TOLERANCE = 0.1
"""Relative slack on a bit's head range: CAD heads are modelled with fillets and chamfers, and
the measured head radius is the largest in the head zone."""

EXTERNAL_HEX = frozenset({FastenerType.BOLT, FastenerType.NUT, FastenerType.WASHER})

DRIVE_ORDER: tuple[DriveType, ...] = ("phillips", "pozidriv", "hex", "torx", "slot")

_WORDS: list[tuple[str, tuple[str, ...]]] = [
    # (what, name fragments after lower-casing and replacing '_', '-' by ' ')
    (
        "socket",
        (
            "hex head",
            "hexhead",
            "hex bolt",
            "hex screw",
            "hex washer head",
            "flange bolt",
            "iso 4014",
            "iso 4017",
            "iso 4032",
            "iso 4035",
            "din 931",
            "din 933",
            "din 934",
            "din 985",
            "iso 7040",
            "nut",
        ),
    ),
    (
        "hex",
        (
            "socket head",
            "sockethead",
            "cap screw",
            "shcs",
            "bhcs",
            "fhcs",
            "button head",
            "buttonhead",
            "allen",
            "hex socket",
            "inbus",
            "grub",
            "set screw",
            "iso 4762",
            "iso 7380",
            "iso 10642",
            "iso 4026",
            "din 912",
            "din 7991",
            "din 916",
            "flush",
            "countersunk",
            "combination",
        ),
    ),
    ("torx", ("torx", "hexalobular", "iso 14579", "iso 14580", "iso 14583", "iso 14584")),
    ("pozidriv", ("pozidriv", "pozi", " pz")),
    (
        "phillips",
        (
            "phillips",
            "cross",
            "pan head",
            "panhead",
            "flush",
            "countersunk",
            "combination",
            "iso 7045",
            "iso 7046",
            "din 7985",
            "din 965",
        ),
    ),
    ("slot", ("slotted", "slot head", "iso 1207", "iso 1580", "din 84")),
]


def head_style(name: str) -> list[str]:
    """What the part's name says about its head: 'socket' (external hex) and / or bit drives,
    in the order of :data:`_WORDS`; empty when it says nothing."""
    n = " " + re.sub(r"[_\-./]+", " ", name.lower()) + " "
    n = re.sub(r"(\d)x(\d)", r"\1 x \2", n)
    return [what for what, words in _WORDS if any(w in n for w in words)]


@dataclass(frozen=True)
class Fitting:
    """A driver fitted with one bit or socket and (optionally) one extension."""

    tool: str
    kind: Literal["bit", "socket"]
    index: int  # into ToolLibrary.bits / .sockets
    extension: int | None  # into ToolLibrary.extensions; None: no extension
    piece: BitConfig | SocketConfig = field(compare=False, hash=False, repr=False)
    bar: ExtensionConfig | None = field(compare=False, hash=False, repr=False)
    # the head it is fitted to (diameter, m): a bit's drive profile is narrower than the head it
    # drives (a hex key in a grub screw's bore); None: unknown
    head_m: float | None = field(default=None, compare=False, hash=False, repr=False)

    @property
    def radius_m(self) -> float:
        p = self.piece
        return p.tip_radius_m if isinstance(p, BitConfig) else p.outer_radius_m

    @property
    def extension_m(self) -> float:
        return 0.0 if self.bar is None else self.bar.length_m

    @property
    def extra_time_s(self) -> float:
        """Added to the tool's operation time (see :class:`ExtensionConfig`)."""
        return 0.0 if self.bar is None else self.bar.extra_time_s

    @property
    def bore_m(self) -> float | None:
        """Inner radius of a deep socket's tube (hex bore: across flats / 2 of its largest head)."""
        p = self.piece
        if isinstance(p, SocketConfig) and p.deep:
            return float(np.cos(np.pi / 6)) * p.head_max_m / 2
        return None

    @property
    def label(self) -> str:
        """E.g. ``'PH2 bit + 75 mm extension'``."""
        s = f"{self.piece.name} {self.kind}"
        if self.bar is not None and self.bar.length_m > 0:
            s += f" + {self.bar.name}"
        return s

    def describe(self) -> str:
        """E.g. ``'a_driver + PH2 bit + 75 mm extension'``."""
        return f"{self.tool} + {self.label}"


def _fitting_start(tool: ToolConfig) -> tuple[np.ndarray, float]:
    """Where a fitting starts, in the flange frame: an origin and a distance along the TCP z
    axis from it. Inline: the flange origin and the body's length (the body's end on the TCP
    axis); an angle head: the spindle's axis halfway along the head, and the housing's radius
    (the spindle's exit on the housing)."""
    ah = tool.geometry.angle_head
    if ah is None:
        return np.zeros(3), tool.geometry.length_m
    return np.array([0.0, 0.0, tool.geometry.length_m + ah.length_m / 2]), ah.radius_m


def fitting_tcp(tool: ToolConfig, f: Fitting) -> np.ndarray:
    """4x4 flange -> TCP of the driver with fitting ``f`` (see the module docstring)."""
    T = tool.tcp.matrix()
    origin, first = _fitting_start(tool)
    T[:3, 3] = origin + T[:3, 2] * (first + f.extension_m + f.piece.length_m)
    return T


def fitting_geometries(tool: ToolConfig, f: Fitting) -> list[tuple[fcl.CollisionGeometry, np.ndarray]]:
    """Body, bit / socket, then the extension (when longer than 0), the bit's point and an
    angle head (when the tool has one): cylinders with their 4x4 poses in the flange frame
    (the order matters: the second piece is the one that may be a deep socket's tube, see
    ``ToolSpec.of``)."""
    R = tool.tcp.matrix()[:3, :3]
    ah = tool.geometry.angle_head
    body = tool.geometry.length_m
    origin, first = _fitting_start(tool)

    def cyl(
        radius: float, start: float, length: float, axis: np.ndarray = R, at: np.ndarray = origin
    ) -> tuple[fcl.CollisionGeometry, np.ndarray]:
        """A cylinder along ``axis[:, 2]`` from ``start`` to ``start + length`` past ``at``."""
        P = np.eye(4)
        P[:3, :3] = axis
        P[:3, 3] = at + axis[:, 2] * (start + length / 2)
        return fcl.Cylinder(radius, length), P

    # the body: along the TCP axis (inline) or the flange's z axis (an angle head)
    out = [cyl(tool.geometry.radius_m, 0.0, body, axis=R if ah is None else np.eye(3), at=np.zeros(3))]
    p = f.piece
    point = p.point_length_m if isinstance(p, BitConfig) else 0.0
    out.append(cyl(f.radius_m, first + f.extension_m, p.length_m - point))
    if f.bar is not None and f.bar.length_m > 0:
        out.append(cyl(f.bar.radius_m, first, f.bar.length_m))
    if isinstance(p, BitConfig) and point > 0:
        # the bit's drive profile: slimmer than its shank, it stands in the head's counterbore
        # the drive profile sits in the head's recess: about 60 % of the head across (a PH1 in a
        # 5.5 mm pan head, a 1.5 mm hex key in an M3 grub screw)
        r = p.point_radius if f.head_m is None else min(p.point_radius, 0.3 * f.head_m)
        out.append(cyl(r, first + f.extension_m + p.length_m - point, point))
    if ah is not None:  # the head's housing, after the body
        out.append(cyl(ah.radius_m, body, ah.length_m, axis=np.eye(3), at=np.zeros(3)))
    return out


def max_reach_m(tool: ToolConfig) -> float:
    """Longest reach (m) of the driver from the flange over its library's fittings (for an
    angle head: to the farthest of the head's end and the longest fitting's tip)."""
    lib = tool.library
    if lib is None:
        return tool.geometry.length_m
    pieces = [p.length_m for p in lib.bits] + [s.length_m for s in lib.sockets]
    ext = max((e.length_m for e in lib.extensions), default=0.0)
    ah = tool.geometry.angle_head
    if ah is None:
        return tool.geometry.length_m + ext + max(pieces, default=0.0)
    across = ah.radius_m + ext + max(pieces, default=0.0)
    along = tool.geometry.length_m + ah.length_m / 2
    return max(tool.geometry.length_m + ah.length_m, float(np.hypot(along, across)))


def _fits_bit(b: BitConfig, d: float) -> bool:
    return b.head_min_m * (1 - HEAD_TOLERANCE) <= d <= b.head_max_m * (1 + HEAD_TOLERANCE)


def _fits_socket(s: SocketConfig, d: float) -> bool:
    return s.head_min_m <= d <= s.head_max_m


@dataclass
class Choice:
    """The fittings to try on one head, best first, or why none fits."""

    fittings: list[Fitting]
    reason: str = ""


def fitting_candidates(
    tool: ToolConfig, name: str, fastener_type: FastenerType | None, head_diameter_m: float
) -> Choice:
    """Fittings of ``tool``'s library to try on a head of ``head_diameter_m`` (across corners),
    in the order of the module docstring."""
    lib: ToolLibrary | None = tool.library
    assert lib is not None
    style = head_style(name)
    wants_socket = fastener_type in EXTERNAL_HEX or (style[:1] == ["socket"])
    drives = [s for s in style if s != "socket"] or list(DRIVE_ORDER)
    d = head_diameter_m
    pieces: list[tuple[Literal["bit", "socket"], int, BitConfig | SocketConfig]] = []
    if not wants_socket:
        bits = [(i, b) for i, b in enumerate(lib.bits) if b.drive in drives and _fits_bit(b, d)]
        # a bit made for the head before one that takes it within the tolerance, then slimmest
        bits.sort(
            key=lambda ib: (
                not ib[1].head_min_m <= d <= ib[1].head_max_m,
                ib[1].tip_radius_m,
                DRIVE_ORDER.index(ib[1].drive),
            )
        )
        pieces += [("bit", i, b) for i, b in bits]
        drive_bits = [(i, b) for i, b in enumerate(lib.bits) if b.drive in drives]
        if not pieces and drive_bits and d < min(b.head_min_m for _, b in drive_bits):
            # a head smaller than every bit's range: the smallest bits (no socket for a screw)
            lo = min(b.head_min_m for _, b in drive_bits)
            pieces += [("bit", i, b) for i, b in drive_bits if b.head_min_m == lo]
    if not pieces:  # a nut / hex head, or a screw head larger than every bit: a socket
        socks = [(i, s) for i, s in enumerate(lib.sockets) if _fits_socket(s, d)]
        socks.sort(key=lambda ib: ib[1].outer_radius_m)
        pieces += [("socket", i, s) for i, s in socks]
    if not pieces:
        return Choice([], _no_fit(lib, d, wants_socket, drives))
    # per piece length, the first (best) piece only: a wider one of that length collides
    # wherever the slimmer one does
    best: dict[float, tuple[Literal["bit", "socket"], int, BitConfig | SocketConfig]] = {}
    for kind, i, p in pieces:
        best.setdefault(p.length_m, (kind, i, p))
    chosen = [best[k] for k in sorted(best)]
    exts: list[tuple[int | None, ExtensionConfig | None]] = [
        (i, e) for i, e in sorted(enumerate(lib.extensions), key=lambda ie: ie[1].length_m)
    ] or [(None, None)]
    out = [
        Fitting(tool.name, kind, i, e, p, bar, head_m=float(head_diameter_m))
        for e, bar in exts
        for kind, i, p in sorted(chosen, key=lambda c: (c[2].length_m, _radius(c[2])))
    ]
    return Choice(out)


def _radius(p: BitConfig | SocketConfig) -> float:
    return p.tip_radius_m if isinstance(p, BitConfig) else p.outer_radius_m


def _no_fit(lib: ToolLibrary, d: float, wants_socket: bool, drives: list[str]) -> str:
    mm = f"{d * 1000:.1f} mm"
    largest = max(lib.sockets, key=lambda s: s.head_max_m, default=None)
    sock = (
        f"the largest socket ({largest.name}) takes {largest.head_max_m * 1000:.1f} mm across corners"
        if largest is not None
        else "the library has no sockets"
    )
    if wants_socket:
        return f"head {mm} across corners: no socket fits ({sock})"
    return f"head {mm} across: no {'/'.join(drives)} bit is made for it and no socket fits ({sock})"
