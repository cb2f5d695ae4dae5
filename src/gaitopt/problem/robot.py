"""The robot descriptor: everything the solvers, checks and files know of a robot.

A :class:`RobotDescriptor` holds the URDF (with locked joints already made
fixed), the base kind, the actuated joints in order, the contact frames (point
feet, ``contacts[0]`` the first step's stance foot), the mirror map (left↔right)
as a signed permutation of the generalised coordinates, and one actuator per
joint taken from an explicit table (type name → limits and motor constants).

It is built either from the built-in five-link biped (``models/biped.py``) or
from a user's URDF (``robot.urdf`` in the config, ``--urdf`` on the CLI).  Bad
input (a URDF that does not parse, a closed kinematic loop, a foot frame or a
joint to lock that does not exist, a leg without a mirror partner, a joint
without an actuator type) raises :class:`~gaitopt.errors.ConfigError`.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path

import numpy as np

from ..config import Actuator, Drive, Robot, effective_drive
from ..errors import ConfigError, show

# ----------------------------------------------------------------------------- bases


@dataclass(frozen=True)
class BaseKind:
    """The floating base's coordinates in q (before the joints).

    ``mirror_sign``: how each base coordinate changes under the left/right
    mirror (reflection y → −y); ``forward``: the coordinate the step shifts."""

    name: str
    coordinates: tuple[str, ...]
    mirror_sign: tuple[float, ...]
    forward: int
    lower: tuple[float, ...]
    upper: tuple[float, ...]

    @property
    def n(self) -> int:
        return len(self.coordinates)


# planar x–z–pitch (models/dynamics.py) and the 3-D floating base x, y, z and Z-Y-X Euler angles
# (models/floating.py), whose pitch bound keeps 0.27 rad from the angles' singularity at ±π/2;
# the mirror (y → −y) negates y, roll and yaw
PLANAR = BaseKind("planar", ("x", "z", "pitch"), (1.0, 1.0, 1.0), 0,
                  (-math.inf, 0.05, -math.pi / 2), (math.inf, 5.0, math.pi / 2))
FLOATING = BaseKind("floating", ("x", "y", "z", "roll", "pitch", "yaw"), (1.0, -1.0, 1.0, -1.0, 1.0, -1.0), 0,
                    (-math.inf, -math.inf, 0.05, -math.pi / 2, -1.3, -math.pi), (math.inf, math.inf, 5.0, math.pi / 2,
                                                                                 1.3, math.pi))
BASE_KINDS = {"planar": PLANAR, "floating": FLOATING}

# ----------------------------------------------------------------------------- mirror

# (left, right) name patterns, tried in order; each pattern is a regular expression whose
# group 1 is the side token to swap
SIDE_PATTERNS = (
    (r"^(left)(?=[_\-])", "left", "right"),
    (r"(?<=[_\-])(left)(?=[_\-]|$)", "left", "right"),
    (r"^(Left)", "Left", "Right"),
    (r"^(L)(?=_)", "L", "R"),
    (r"^(l)(?=_)", "l", "r"),
    (r"(?<=_)(l)$", "l", "r"),
    (r"(?<=_)(L)$", "L", "R"),
    (r"^(FL)(?=_)", "FL", "FR"),
    (r"^(HL)(?=_)", "HL", "HR"),
)


def _swaps(name: str) -> set[str]:
    """Every name obtained from ``name`` by swapping one side token (left↔right)."""
    out = set()
    for pat, left, right in SIDE_PATTERNS:
        for a, b in ((left, right), (right, left)):
            p = pat.replace(f"({left})", f"({a})")
            for m in re.finditer(p, name):
                out.add(name[:m.start(1)] + b + name[m.end(1):])
    return out


def mirror_pairs(names: list[str], explicit: dict[str, str] | None = None,
                 what: str = "joint") -> dict[str, str]:
    """name → mirror name over ``names``: given pairs first, then by side
    patterns (``left_``/``right_``, ``L_``/``R_``, ``_l``/``_r``, ``FL_``/``FR_``);
    a name with no side token is its own mirror (a central joint).  Refuses a
    name with a side token but no partner and a name with two candidates."""
    explicit = dict(explicit or {})
    out: dict[str, str] = {}
    for a, b in explicit.items():
        for n in (a, b):
            if n not in names:
                raise ConfigError("robot.mirror", f"{n!r} is not a {what} of this robot; "
                                  f"{what}s: {', '.join(names)}")
        out[a], out[b] = b, a
    for n in names:
        if n in out:
            continue
        cands = sorted(c for c in _swaps(n) if c in names)
        if len(cands) > 1:
            raise ConfigError("robot.mirror", f"{what} {n!r} has several mirror candidates "
                              f"({', '.join(cands)}); give the pairs in robot.mirror")
        if cands:
            out[n] = cands[0]
            continue
        if _swaps(n):
            raise ConfigError("robot.mirror", f"{what} {n!r} is on one side but has no mirror partner "
                              f"(expected one of {', '.join(sorted(_swaps(n)))}); "
                              "give the pairs in robot.mirror")
        out[n] = n
    for a, b in out.items():
        if out.get(b) != a:
            raise ConfigError("robot.mirror", f"mirror map is not symmetric: {a} -> {b} -> {out.get(b)}")
    return out


# ----------------------------------------------------------------------------- descriptor


@dataclass(frozen=True)
class RobotDescriptor:
    name: str
    urdf: str                          # as given to the dynamics (locked joints fixed)
    base: BaseKind
    base_link: str
    joints: tuple[str, ...]            # actuated, in q order
    contacts: tuple[str, str]          # point feet: (first stance foot, the other)
    joint_mirror: dict                 # joint → joint
    joint_mirror_sign: tuple[float, ...]
    contact_mirror: dict               # foot → foot
    actuator_types: tuple[str, ...]    # per joint: the type name
    actuator_table: dict               # type name → Actuator (limits filled in)
    locked: dict                       # joint → angle (rad), made fixed in ``urdf``
    gravity: float = 9.81
    source: str = "built-in"

    @property
    def nq(self) -> int:
        return self.base.n + len(self.joints)

    @property
    def coordinate_names(self) -> list[str]:
        return [f"base_{b}" for b in self.base.coordinates] + list(self.joints)

    drive_table: dict = field(default_factory=dict)   # type name → Drive (config.effective_drive)
    sole: tuple[float, float, float, float] | None = None   # flat feet: heel x, z, toe x, z (config.Sole)

    @property
    def sole_length(self) -> float:
        """The sole's heel-to-toe distance (m); 0 for point feet."""
        return math.hypot(self.sole[2] - self.sole[0], self.sole[3] - self.sole[1]) if self.sole else 0.0

    @property
    def soles(self) -> dict:
        """Foot → its sole (heel x, heel z, toe x, toe z in its frame); empty for point feet."""
        return {foot: self.sole for foot in self.contacts} if self.sole else {}

    @property
    def actuators(self) -> list[Actuator]:
        return [self.actuator_table[t] for t in self.actuator_types]

    @property
    def drives(self) -> list[Drive]:
        """One drive per joint (its type's: ``config.effective_drive``)."""
        return [self.drive_table[t] for t in self.actuator_types]

    @cached_property
    def mirror_matrix(self) -> np.ndarray:
        """Signed permutation K on q (and v): q_mirrored = K q (eq. 13)."""
        n0 = self.base.n
        K = np.zeros((self.nq, self.nq))
        for i, s in enumerate(self.base.mirror_sign):
            K[i, i] = s
        for i, j in enumerate(self.joints):
            K[n0 + i, n0 + self.joints.index(self.joint_mirror[j])] = self.joint_mirror_sign[i]
        return K

    @property
    def swing_contact(self) -> str:
        return self.contact_mirror[self.contacts[0]]

    def mirror_lines(self) -> list[str]:
        """The mirror map used, one pair a line (printed by the CLI)."""
        seen, lines = set(), []
        for a, b in list(self.joint_mirror.items()) + list(self.contact_mirror.items()):
            if a in seen:
                continue
            seen |= {a, b}
            i = self.joints.index(a) if a in self.joints else None
            sign = "" if i is None or self.joint_mirror_sign[i] > 0 else " (sign -1)"
            lines.append(f"{a} <-> {b}{sign}" if a != b else f"{a} (central)")
        return lines


# ----------------------------------------------------------------------------- built-in

def _base_kind(robot: Robot) -> BaseKind:
    """``robot.base``'s coordinates; a guided 3-D base (``robot.lateral``) has the planar ones
    (and, from a URDF, the planar base's joints)."""
    return PLANAR if robot.lateral == "guided" else BASE_KINDS[robot.base]


def builtin(robot: Robot) -> RobotDescriptor:
    """Descriptor of the built-in five-link biped of ``config.robot``."""
    from ..models import biped

    table = {"hip": robot.hip, "knee": robot.knee}
    joints = biped.JOINTS
    mirror = mirror_pairs(list(joints))
    feet = (biped.FEET["left"], biped.FEET["right"])
    return RobotDescriptor(
        name="gaitopt_biped", urdf=biped.biped_urdf(robot), base=_base_kind(robot), base_link=biped.BASE_LINK,
        joints=joints, contacts=feet, joint_mirror=mirror,
        joint_mirror_sign=tuple(1.0 for _ in joints), contact_mirror=mirror_pairs(list(feet), what="foot"),
        actuator_types=tuple(biped.ACTUATOR_TYPES[j] for j in joints), actuator_table=table,
        locked={}, gravity=robot.gravity, drive_table=_drives(robot, table), sole=sole_of(robot))


# ----------------------------------------------------------------------------- from URDF

ROBOTS_DIR = "cmeel.prefix/share/example-robot-data/robots"
# the package's bipeds that gaitopt loads: short name → (file name without .urdf, left foot, right foot)
BIPEDS = {
    "bolt": ("bolt", "FL_FOOT", "FR_FOOT"),
    "talos": ("talos_reduced", "left_sole_link", "right_sole_link"),
    "g1": ("g1_29dof_rev_1_0", "left_ankle_roll_link", "right_ankle_roll_link"),
    "romeo": ("romeo", "l_sole", "r_sole"),
    "alexander": ("alexander_v1.lowerBodyOnly", "LEFT_FOOT", "RIGHT_FOOT"),
    "human": ("human", "left_foot", "right_foot"),
}
# their feet when robot.feet is not given, by file name (the g1 with hands has the g1's feet)
KNOWN_FEET = {stem: [left, right] for stem, left, right in BIPEDS.values()} | {
    "g1_29dof_with_hand_rev_1_0": ["left_ankle_roll_link", "right_ankle_roll_link"]}


def example_robot_data_dir() -> Path:
    from importlib import metadata

    try:
        dist = metadata.distribution("example-robot-data")
    except metadata.PackageNotFoundError:
        raise ConfigError("robot.urdf", "the example-robot-data package is not installed "
                          "(pip install example-robot-data)") from None
    return Path(str(dist.locate_file(ROBOTS_DIR)))


def example_robot_data_urdfs() -> dict[str, Path]:
    """Every URDF the example-robot-data package ships: its file name without .urdf → path."""
    robots = example_robot_data_dir()
    return {f.stem: f for f in sorted(robots.glob("*/*/*.urdf"))}


def resolve_urdf_path(spec: str) -> Path:
    """A path, or ``example-robot-data:NAME`` for a URDF of that package: NAME is the file's name
    without ``.urdf`` (``talos_reduced``, ``g1_29dof_rev_1_0``, ``bolt``), or a short name of
    :data:`BIPEDS` (``talos``, ``g1``)."""
    prefix = "example-robot-data:"
    if spec.startswith(prefix):
        name = spec[len(prefix):]
        urdfs = example_robot_data_urdfs()
        f = urdfs.get(BIPEDS[name][0] if name in BIPEDS else name)
        package = example_robot_data_dir() / f"{name}_description"
        if f is None and package.is_dir():
            kinds = sorted({p.suffix for p in package.rglob("*.*") if p.suffix in (".sdf", ".xml", ".srdf")})
            raise ConfigError("robot.urdf", f"example-robot-data's {name}_description has no URDF (only "
                              f"{', '.join(kinds) or 'other files'}); gaitopt reads URDF; its bipeds that "
                              f"gaitopt loads: {', '.join(BIPEDS)}")
        if f is None:
            raise ConfigError("robot.urdf", f"example-robot-data has no URDF {show(name)}; its bipeds that "
                              f"gaitopt loads: {', '.join(BIPEDS)} (any other of its {len(urdfs)} URDFs by its "
                              "file name without .urdf, e.g. talos_full_v2, g1_29dof_with_hand_rev_1_0)")
        return f
    return Path(spec)


def _urdf_limits(j) -> dict:
    """A parsed joint's URDF ``<limit>`` as actuator limits (a range beyond one turn, as
    ``lower="-10" upper="10"`` for "unlimited", taken as ±one turn: config.JOINT_RANGE)."""
    from ..config import JOINT_RANGE

    return {"lower": max(j.lower, -JOINT_RANGE), "upper": min(j.upper, JOINT_RANGE), "torque_limit": j.effort,
            "speed_limit": j.velocity}


def _urdf_actuator(j, where: str) -> Actuator:
    """An actuator from the joint's URDF ``<limit lower upper effort velocity>`` (default motor constants)."""
    vals = _urdf_limits(j)
    if not all(math.isfinite(v) for v in vals.values()) or not (
            vals["lower"] < vals["upper"] and vals["torque_limit"] > 0 and vals["speed_limit"] > 0):
        raise ConfigError("robot.actuators", f"joint {j.name!r} of {where} has no usable <limit lower upper "
                          f"effort velocity> ({', '.join(f'{k} {v:g}' for k, v in vals.items())}); give "
                          "[robot.joint_types] and [robot.actuators.TYPE]")
    return Actuator(**vals)


def _legs(parsed, feet: list[str]) -> set[str]:
    """The movable joints on the paths from the root link to the feet."""
    model = parsed.model
    link_body = {f.name: f.parentJoint for f in model.frames if f.name in feet}
    out = set()
    for foot in feet:
        i = link_body.get(foot, 1)
        while i > 1:
            out.add(model.names[i])
            i = int(model.parents[i])
    return out


def default_feet(links: list[str]) -> list[str]:
    """The two links named ``*foot*``, else the two named ``*sole*``."""
    for word in ("foot", "sole"):
        feet = [lk for lk in links if word in lk.lower()]
        if len(feet) == 2:
            return feet
    return [lk for lk in links if "foot" in lk.lower()]


def read_urdf(robot: Robot, base_dir: Path | None = None):
    """The file ``robot.urdf`` names, parsed and checked (``problem/urdf_model.py``): (path, parsed)."""
    from . import urdf_model

    path = resolve_urdf_path(robot.urdf)
    if not path.is_absolute() and base_dir is not None and not path.is_file():
        path = base_dir / path
    if not path.is_file():
        raise ConfigError("robot.urdf", f"file {str(path)!r} not found")
    return path, urdf_model.parse(urdf_model.read_text(path), str(path))


def from_urdf(robot: Robot, base_dir: Path | None = None, base: BaseKind = PLANAR) -> RobotDescriptor:
    """Descriptor of a user's URDF (``robot.urdf``) in planar mode, read once by Pinocchio's parser
    and checked like a TOML robot (``problem/urdf_model.py``).

    Revolute/continuous joints whose axis is the pitch (y) axis of the root link are actuated;
    every other movable joint is locked at 0 (or at its ``robot.lock`` angle) and listed in
    ``locked``; with ``robot.legs_only`` so is every joint off the paths from the root to the feet
    (torso, arms, head).  Feet: ``robot.feet`` or the two links named ``*foot*`` (else ``*sole*``).
    Actuators: ``robot.joint_types`` into the table ``robot.actuators``; with neither given, each
    joint's URDF ``<limit>`` (its own type, named after it).

    With ``base`` the floating base (``FLOATING``) every revolute joint left unlocked is
    actuated, whatever its axis."""
    from . import urdf_model

    path, parsed = read_urdf(robot, base_dir)
    links = parsed.links
    if parsed.root_link.lower() == "world":
        raise ConfigError("robot.urdf", f"{path.name}'s root link is {parsed.root_link!r}: the robot is fixed to "
                          "the world, and a biped needs a free-floating base; remove the world link and the "
                          "joint that fixes the robot to it")
    names = [j.name for j in parsed.joints]
    fixed = [f.name for f in parsed.model.frames if str(f.type).endswith("FIXED_JOINT") and f.name != "universe"]
    for jn in robot.lock:
        if jn not in names:
            what = f"{show(jn)} is a fixed joint (nothing to lock)" if jn in fixed else f"no joint {show(jn)}"
            raise ConfigError("robot.lock", f"{what} in {path.name}; movable joints: {', '.join(names) or 'none'}")

    feet = (list(robot.feet) if robot.feet is not None else
            KNOWN_FEET.get(path.stem) if path.parent.parent.parent == example_robot_data_dir() else None)
    feet = feet or default_feet(links)
    if robot.feet is None and len(feet) != 2:
        raise ConfigError("robot.feet", f"cannot tell the feet of {path.name} (links named *foot*: "
                          f"{', '.join(feet) or 'none'}); give them with --feet LEFT,RIGHT")
    for f in feet:
        if f not in links:
            raise ConfigError("robot.feet", f"no link {show(f)} in {path.name}; links: {', '.join(links)}")
    legs = _legs(parsed, feet) if robot.legs_only else set(names)

    locked: dict[str, float] = {}
    for j in parsed.joints:
        if j.name in robot.lock:
            locked[j.name] = float(robot.lock[j.name])
        elif j.kind == "prismatic":
            raise ConfigError("robot.urdf", f"joint {j.name!r} is prismatic: only revolute joints are "
                              f"actuated (lock it with --lock {j.name}=0)")
        elif j.name not in legs:
            locked[j.name] = 0.0
    # a pitch joint turns about the y axis of its parent link's frame (its <origin> rpy applied)
    model = parsed.model
    axes = {j.name: np.asarray(j.axis) for j in parsed.joints}
    in_parent = {j.name: np.asarray(model.jointPlacements[j.index].rotation) @ axes[j.name] for j in parsed.joints}
    actuated: list[str] = []
    for j in parsed.joints:
        if j.name in locked:
            continue
        if base is not PLANAR:
            actuated.append(j.name)
            continue
        a_y = abs(in_parent[j.name][1])
        if abs(a_y - 1.0) < 1e-6:
            actuated.append(j.name)
        elif a_y > 0.99:      # meant as a pitch joint, but tilted: neither planar nor to be locked unasked
            raise ConfigError("robot.urdf", f"joint {j.name!r} turns about {np.round(in_parent[j.name], 6).tolist()} "
                              "in its parent link's frame, close to but not the pitch axis: a planar robot's "
                              f"actuated joints turn about y (0 1 0); fix its <axis> or lock it (--lock {j.name}=0)")
        else:
            locked[j.name] = 0.0
    if actuated:
        urdf_model.check_moving_bodies(parsed, locked)
    if not actuated:
        raise ConfigError("robot.urdf", f"{path.name} has no revolute joint about the pitch axis: a planar "
                          "robot needs joints whose <axis> is y (0 1 0) in their parent link's frame; axes: "
                          + ", ".join(f"{j.name} {np.round(in_parent[j.name], 3).tolist()}" for j in parsed.joints[:8]))
    for a, b in ((k, v) for k, v in robot.joint_types.items() if k in locked):
        why = ("its axis is not the pitch axis (y): a planar robot's actuated joints turn about y"
               if a not in robot.lock and a in legs else "it is locked")
        raise ConfigError("robot.joint_types", f"joint {a!r} (type {b!r}) is not actuated: {why}")

    jm = mirror_pairs(actuated, robot.mirror)
    if feet[0] == feet[1]:
        raise ConfigError("robot.feet", f"names {feet[0]!r} twice; give two different links LEFT,RIGHT")
    cm = {feet[0]: feet[1], feet[1]: feet[0]}
    # sign of each mirrored coordinate: reflection y → −y maps an angle about axis a to one about
    # the partner's axis b with sign −(R a)·b (pseudo-vector), R = diag(1, −1, 1)
    sign = []
    for jn in actuated:
        a = axes[jn] * np.array([1.0, -1.0, 1.0])
        b = axes[jm[jn]]
        s = -float(a @ b) / (np.linalg.norm(a) * np.linalg.norm(b))
        sign.append(1.0 if s > 0 else -1.0)

    joint_types, table = dict(robot.joint_types), dict(robot.actuators)
    if not joint_types:
        # no types given: each joint is its own type (named after it), its URDF <limit> its limits,
        # and an [robot.actuators.JOINT] table given changes some of them
        for jn in actuated:
            given = table.get(jn)
            if given is None or any(getattr(given, k) is None
                                    for k in ("lower", "upper", "torque_limit", "speed_limit")):
                urdf = _urdf_actuator(parsed.joint(jn), path.name)
                table[jn] = urdf if given is None else replace(
                    given, **{k: getattr(urdf, k) for k in ("lower", "upper", "torque_limit", "speed_limit")
                              if getattr(given, k) is None})
            joint_types[jn] = jn
    urdf_limits = {j.name: _urdf_limits(j) for j in parsed.joints
                   if all(math.isfinite(v) for v in _urdf_limits(j).values())}
    table = _fill_limits({t: a for t, a in table.items() if t in set(joint_types.values())} | {
        t: a for t, a in table.items() if t not in set(joint_types.values()) and None not in (
            a.lower, a.upper, a.torque_limit, a.speed_limit)}, joint_types, urdf_limits, path.name)
    missing = [jn for jn in actuated if jn not in joint_types]
    if missing:
        raise ConfigError("robot.joint_types", f"no actuator type for joint(s) {', '.join(missing)}; "
                          "give [robot.joint_types] JOINT = \"TYPE\" and [robot.actuators.TYPE]")
    for jn, t in joint_types.items():
        if jn not in actuated:
            raise ConfigError("robot.joint_types", f"{show(jn)} is not an actuated joint; actuated: "
                              f"{', '.join(actuated)}")
        if t not in table:
            raise ConfigError("robot.joint_types", f"joint {jn!r} has type {t!r}, which is not in "
                              f"[robot.actuators] ({', '.join(table) or 'empty'})")
    _check_table(table, joint_types, robot.drives)
    return RobotDescriptor(
        name=parsed.name or path.stem, urdf=urdf_model.normalised_urdf(parsed, locked), base=base,
        base_link=parsed.root_link, joints=tuple(actuated), contacts=(feet[0], feet[1]), joint_mirror=jm,
        joint_mirror_sign=tuple(sign), contact_mirror=cm,
        actuator_types=tuple(joint_types[jn] for jn in actuated),
        actuator_table=table, locked=locked, gravity=robot.gravity, source=str(path),
        drive_table=_drives(robot, table), sole=sole_of(robot))


def sole_of(robot: Robot) -> tuple[float, float, float, float] | None:
    """``robot.sole`` (validated by config.py) as (heel x, heel z, toe x, toe z), with the floating
    base (heel x, heel z, toe x, toe z, width); None for point feet."""
    s = robot.sole
    if not s.flat:
        return None
    width = (float(s.width),) if robot.base == "floating" else ()
    return (*map(float, s.heel), *map(float, s.toe), *width)


def _check_table(table: dict, joint_types: dict, drives: dict) -> None:
    """The actuator table, URDF limits filled in, through the TOML's bounds (config.validate_actuator)."""
    from ..config import validate_actuator

    for t, a in table.items():
        joints = [jn for jn, tt in joint_types.items() if tt == t]
        try:
            validate_actuator(a, f"robot.actuators.{t}", drives)
        except ConfigError as exc:
            src = f" (limits not given are the URDF <limit> of joint {joints[0]})" if joints else ""
            raise ConfigError(exc.field, exc.message + src) from None


def _drives(robot: Robot, table: dict) -> dict:
    return {t: effective_drive(robot, a) for t, a in table.items()}


def _fill_limits(table: dict, joint_types: dict, urdf_limits: dict, where: str) -> dict:
    """Each actuator type's unset limits from the URDF ``<limit>`` of its first joint."""
    out = {}
    for t, a in table.items():
        unset = [k for k in ("lower", "upper", "torque_limit", "speed_limit") if getattr(a, k) is None]
        if not unset:
            out[t] = a
            continue
        joints = [jn for jn, tt in joint_types.items() if tt == t]
        lim = next((urdf_limits[jn] for jn in joints if jn in urdf_limits), None)
        if lim is None:
            raise ConfigError(f"robot.actuators.{t}.{unset[0]}", "missing, and none of its joints "
                              f"({', '.join(joints) or 'none'}) has a complete <limit> in {where}")
        out[t] = replace(a, **{k: lim[k] for k in unset})
        if not out[t].lower < out[t].upper:
            raise ConfigError(f"robot.actuators.{t}.lower", f"lower ({out[t].lower}) must be below upper "
                              f"({out[t].upper})")
    return out


def pitch_joints(urdf: str, joints) -> list[str]:
    """Those of ``joints`` that turn about the pitch (y) axis of their parent link's frame in the
    URDF text ``urdf`` (its ``<origin rpy>`` applied): the joints a planar model actuates."""
    import xml.etree.ElementTree as ET

    def rpy(r, p, y):
        cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
        return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                         [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                         [-sp, cp * sr, cp * cr]])
    out = []
    wanted = set(joints)
    for j in ET.fromstring(urdf).iter("joint"):
        if j.get("name") not in wanted:
            continue
        o, ax = j.find("origin"), j.find("axis")
        R = rpy(*(float(x) for x in (o.get("rpy") or "0 0 0").split())) if o is not None else np.eye(3)
        a = R @ np.array([float(x) for x in (ax.get("xyz") if ax is not None else "1 0 0").split()])
        if abs(abs(a[1]) / np.linalg.norm(a) - 1.0) < 1e-6:
            out.append(j.get("name"))
    return [jn for jn in joints if jn in out]


def describe(robot: Robot, base_dir: Path | None = None) -> RobotDescriptor:
    """The descriptor of ``config.robot``: its URDF if given, else the built-in biped."""
    if robot.urdf:
        return from_urdf(robot, base_dir, _base_kind(robot))
    return builtin(robot)
