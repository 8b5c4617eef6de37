"""Built-in robot descriptions (offline, from the ``rtb-data`` package) and URDF resolution.

A cell's ``ArmConfig.urdf`` is either ``builtin:<name>`` or a path to a URDF file. This module
turns either into a :class:`UrdfSource`: the URDF XML text with every mesh reference rewritten
to an absolute file path (so yourdfpy and TRAC-IK need no ROS package lookup), plus the file it
came from (the cache key).

Built-ins:

``builtin:kuka_kr16``
    ``rtbdata/xacro/kuka_description/kuka_kr16/urdf/kr16_2.urdf`` as shipped (KUKA KR16-2,
    reach ~1.6 m to the wrist centre, flange link ``tool0``).
``builtin:abb_irb140``
    ``rtbdata/xacro/abb_irb140_description/urdf/irb140.urdf``. That file is drawn at about
    **4x the real robot's size** (shoulder 1.38 m high, upper arm 1.42 m; the real IRB140 has
    0.352 m and 0.36 m) and its meshes are in the same inflated unit. We load it scaled by
    ``IRB140_SCALE = 0.25`` (joint origins, collision/visual origins and mesh scale), which
    gives the real robot's dimensions within ~2 % (reach ~0.8 m). Its ``tool0`` is moved from
    the wrist centre to the flange face (65 mm out, where the link_6 mesh ends).
"""

from __future__ import annotations

import logging
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

from planning_core.errors import InputError

log = logging.getLogger(__name__)

IRB140_SCALE = 0.25


@dataclass(frozen=True)
class BuiltinRobot:
    """Where a built-in URDF lives and how to read it."""

    relative_path: str  # inside the rtbdata package
    package_root: str  # relative to rtbdata/xacro: what ``package://<pkg>/`` stands for
    scale: float = 1.0
    default_tip: str = "tool0"
    # joint name -> origin xyz (file units, before scaling) replacing the shipped one
    joint_origin_overrides: tuple[tuple[str, str], ...] = ()


BUILTIN_ROBOTS: dict[str, BuiltinRobot] = {
    "kuka_kr16": BuiltinRobot(
        relative_path="xacro/kuka_description/kuka_kr16/urdf/kr16_2.urdf",
        package_root="xacro/kuka_description/kuka_kr16",
    ),
    "abb_irb140": BuiltinRobot(
        relative_path="xacro/abb_irb140_description/urdf/irb140.urdf",
        package_root="xacro/abb_irb140_description",
        scale=IRB140_SCALE,
        # The shipped tool0 sits at the wrist centre, inside the link_6 mesh; the real flange
        # face is 65 mm further along link_6 x (where the mesh ends): 0.26 file units.
        joint_origin_overrides=(("joint_6-tool0", "0.26 0 0"),),
    ),
}


@dataclass(frozen=True)
class UrdfSource:
    """A resolved robot description.

    ``xml`` has absolute mesh paths and any built-in scale already applied; ``path`` is the
    original file (for messages and as the cache key together with ``scale``).
    """

    spec: str
    path: Path
    xml: str
    scale: float
    default_tip: str | None


def _rtbdata_root() -> Path:
    try:
        import rtbdata
    except ImportError as exc:  # pragma: no cover - dependency is pinned
        raise InputError(
            "built-in robots need the 'rtb-data' package, which is not installed",
            code="missing-dependency",
        ) from exc
    return Path(rtbdata.__file__).resolve().parent


def _resolve_mesh(filename: str, urdf_dir: Path, package_root: Path | None) -> Path:
    """Absolute path of a mesh reference (``package://pkg/rest``, ``file://``, or relative)."""
    if filename.startswith("package://"):
        rest = filename[len("package://") :]
        _pkg, _, sub = rest.partition("/")
        if package_root is not None:
            return package_root / sub
        # A user URDF with package:// URIs: look for the package folder beside / above the URDF.
        for parent in [urdf_dir, *urdf_dir.parents][:4]:
            if (parent / sub).exists():
                return parent / sub
            if (parent / _pkg / sub).exists():
                return parent / _pkg / sub
        return urdf_dir / sub
    if filename.startswith("file://"):
        return Path(filename[len("file://") :])
    p = Path(filename)
    return p if p.is_absolute() else (urdf_dir / p)


def _scale_xyz(text: str | None, scale: float) -> str:
    vals = [float(v) * scale for v in (text or "0 0 0").split()]
    return " ".join(repr(v) for v in vals)


def _rewrite(
    xml: str,
    urdf_dir: Path,
    package_root: Path | None,
    scale: float,
    file: str,
    joint_origin_overrides: tuple[tuple[str, str], ...] = (),
) -> str:
    try:
        root = ET.fromstring(xml)
    except ET.ParseError as exc:
        raise InputError(f"URDF is not valid XML: {exc}", code="bad-urdf", file=file) from exc
    if root.tag != "robot":
        raise InputError("URDF root element must be <robot>", code="bad-urdf", file=file)
    for mesh in root.iter("mesh"):
        fname = mesh.get("filename")
        if fname is None:
            continue
        resolved = _resolve_mesh(fname, urdf_dir, package_root)
        mesh.set("filename", str(resolved))
        if scale != 1.0:
            old = [float(v) for v in (mesh.get("scale") or "1 1 1").split()]
            mesh.set("scale", " ".join(repr(v * scale) for v in old))
    overrides = dict(joint_origin_overrides)
    for joint in root.iter("joint"):
        if joint.get("name") in overrides:
            origin = joint.find("origin")
            if origin is None:
                origin = ET.SubElement(joint, "origin")
            origin.set("xyz", overrides[joint.get("name") or ""])
    if scale != 1.0:
        # Every <origin> (joints, visuals, collisions, inertials) carries a length.
        for origin in root.iter("origin"):
            origin.set("xyz", _scale_xyz(origin.get("xyz"), scale))
        for geom in root.iter("geometry"):
            for prim in geom:
                for attr in ("radius", "length"):
                    if prim.get(attr) is not None:
                        prim.set(attr, repr(float(prim.get(attr) or 0.0) * scale))
                if prim.get("size") is not None:
                    prim.set("size", _scale_xyz(prim.get("size"), scale))
    return ET.tostring(root, encoding="unicode")


def resolve_urdf(spec: str, field: str | None = None) -> UrdfSource:
    """Resolve ``builtin:<name>`` or a URDF file path into a :class:`UrdfSource`.

    Raises :class:`InputError` (code ``unknown-robot``, ``missing-urdf`` or ``bad-urdf``)
    naming ``field`` when given.
    """
    if spec.startswith("builtin:"):
        name = spec[len("builtin:") :]
        if name not in BUILTIN_ROBOTS:
            raise InputError(
                f"unknown built-in robot {spec!r} (known: {sorted('builtin:' + k for k in BUILTIN_ROBOTS)})",
                code="unknown-robot",
                field=field,
            )
        b = BUILTIN_ROBOTS[name]
        root = _rtbdata_root()
        path = root / b.relative_path
        package_root: Path | None = root / b.package_root
        scale = b.scale
        default_tip: str | None = b.default_tip
        overrides = b.joint_origin_overrides
    else:
        path = Path(spec).expanduser()
        package_root = None
        scale = 1.0
        default_tip = None
        overrides = ()
    if not path.is_file():
        raise InputError(
            f"URDF file {str(path)!r} does not exist", code="missing-urdf", file=str(path), field=field
        )
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(
            f"cannot read URDF {str(path)!r}: {exc}", code="bad-urdf", file=str(path), field=field
        ) from exc
    try:
        xml = _rewrite(text, path.resolve().parent, package_root, scale, str(path), overrides)
    except InputError as exc:
        exc.field = field
        raise
    return UrdfSource(spec=spec, path=path.resolve(), xml=xml, scale=scale, default_tip=default_tip)
