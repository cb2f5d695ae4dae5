"""MJCF (MuJoCo's model format) written from the same URDF that gaitopt's
dynamics read, for a planar chain.

The URDF is parsed with :mod:`xml.etree` (links' mass, COM, full inertia,
joint origins and axes), nothing is hard-coded: any tree of revolute and
fixed joints that the URDF describes becomes a MuJoCo body tree.

Base: the root link gets three joints, in this order, ``base_x`` (slide along
world x), ``base_z`` (slide along world z) and ``base_pitch`` (hinge about y),
so that MuJoCo's ``qpos`` of the base is exactly gaitopt's ``[x, z, pitch]``
and its ``qvel`` is ``q̇`` (slides first, in the world frame, then the hinge
about the body origin: Pinocchio's ``PX ∘ PZ ∘ RY``).

Contact: a small sphere (``contact.foot_radius``) at each foot frame is the
only colliding geometry.  The floor plane sits one radius below z = 0, so a
foot sphere touches it exactly when gaitopt's point foot is at z = 0.  Other
links get visual capsules (no collision, no mass: ``inertiafromgeom=false``)
and sites at both ends of their segment, used to detect a fall.

Drives: a joint's ``armature`` (the reflected rotor inertia G² J_m, kg m²) is
MuJoCo's joint ``armature``, added to the joint's diagonal of the mass matrix
as in gaitopt's dynamics; a parallel spring (config.Actuator ``spring_stiffness`` k,
``spring_rest_angle`` θ_0) is the joint's ``stiffness`` and ``springref`` (MuJoCo's passive
torque −k (q − springref), beside the actuator's).

:func:`coordinate_map` gives the explicit map from gaitopt's q (and v) to
MuJoCo's qpos (qvel) addresses, by joint name.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

import numpy as np

from ..errors import ConfigError

BASE_JOINTS = ("base_x", "base_z", "base_pitch")


@dataclass(frozen=True)
class Contact:
    """Contact and integration recipe: stiff, overdamped contact so that a
    landing behaves like the rigid, perfectly inelastic impact.

    ``solref = (timeconst, dampratio)`` and ``solimp = (d0, dwidth, width)``
    are MuJoCo's soft-constraint parameters.  MuJoCo's defaults (2 ms step,
    solref 0.02) make the landing soft and springy; a damping ratio of 1
    makes the foot bounce."""

    timestep: float = 1e-4
    timeconst: float = 2e-4
    dampratio: float = 4.0
    solimp: tuple[float, float, float] = (0.99, 0.999, 1e-4)
    impratio: float = 10.0
    cone: str = "elliptic"
    foot_radius: float = 0.002
    mu: float = 0.8

    def validate(self) -> None:
        for name in ("timestep", "timeconst", "dampratio", "impratio", "foot_radius", "mu"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and np.isfinite(v) and v > 0):
                raise ConfigError(f"--{name.replace('_', '-')}", f"got {v!r}; must be a positive number")
        if self.cone not in ("elliptic", "pyramidal"):
            raise ConfigError("--cone", f"got {self.cone!r}; allowed: elliptic, pyramidal")
        if len(self.solimp) != 3 or not all(0 < s < 1 for s in self.solimp[:2]) or not self.solimp[2] > 0:
            raise ConfigError("--solimp", f"got {self.solimp!r}; must be d0 dwidth width with 0 < d0, dwidth < 1 "
                              "and width > 0")


@dataclass
class _Link:
    name: str
    mass: float = 0.0
    com: tuple = (0.0, 0.0, 0.0)
    com_rpy: tuple = (0.0, 0.0, 0.0)
    inertia: tuple = (0.0,) * 6          # ixx iyy izz ixy ixz iyz
    segments: list = field(default_factory=list)   # (a, b) endpoints of visual cylinders, link frame


@dataclass
class _Joint:
    name: str
    kind: str
    parent: str
    child: str
    xyz: tuple
    rpy: tuple
    axis: tuple
    effort: float
    lower: float = -np.inf      # rad, the URDF's <limit lower> (revolute joints; continuous: none)
    upper: float = np.inf


def _floats(text: str | None, n: int, default: float = 0.0) -> tuple:
    if text is None:
        return (default,) * n
    vals = tuple(float(s) for s in text.split())
    if len(vals) != n:
        raise ValueError(f"expected {n} numbers, got {text!r}")
    return vals


def _rot(rpy) -> np.ndarray:
    """URDF rpy (fixed axes x, y, z) → rotation matrix."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def _quat(rpy) -> str:
    """MuJoCo quaternion (w x y z) of a URDF rpy."""
    R = _rot(rpy)
    w = np.sqrt(max(0.0, 1 + R[0, 0] + R[1, 1] + R[2, 2])) / 2
    if w > 1e-8:
        x, y, z = (R[2, 1] - R[1, 2]) / (4 * w), (R[0, 2] - R[2, 0]) / (4 * w), (R[1, 0] - R[0, 1]) / (4 * w)
    else:  # 180° rotations: use scipy's robust conversion
        from scipy.spatial.transform import Rotation
        x, y, z, w = Rotation.from_matrix(R).as_quat()
    return " ".join(_n(c) for c in (w, x, y, z))


def _body_inertia(L) -> tuple:
    """The link's inertia about its COM in the link frame (MuJoCo's
    ``fullinertia`` order ixx iyy izz ixy ixz iyz): URDF gives it in the
    inertial frame, rotated by the inertial origin's rpy."""
    ixx, iyy, izz, ixy, ixz, iyz = L.inertia
    I = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    R = _rot(L.com_rpy)
    I = R @ I @ R.T
    return (I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2])


def _n(x) -> str:
    """Shortest text that reads back as the same double."""
    return repr(float(x))


def _vec(v) -> str:
    return " ".join(_n(c) for c in v)


def _colour(link: str) -> str:
    """Left leg blue, right leg red, the rest dark grey (the views' colours)."""
    if "left" in link:
        return ".12 .31 .61 1"
    if "right" in link:
        return ".7 .09 .17 1"
    return ".2 .2 .2 1"


def parse_urdf(urdf: str):
    """(links by name, joints, root link name) of a URDF text."""
    try:
        root = ET.fromstring(urdf)
    except ET.ParseError as exc:
        raise ConfigError("robot.urdf", f"is not valid XML ({exc})") from None
    links: dict[str, _Link] = {}
    for el in root.findall("link"):
        L = _Link(el.get("name"))
        inert = el.find("inertial")
        if inert is not None:
            o = inert.find("origin")
            L.com = _floats(o.get("xyz") if o is not None else None, 3)
            L.com_rpy = _floats(o.get("rpy") if o is not None else None, 3)
            L.mass = float(inert.find("mass").get("value"))
            i = inert.find("inertia")
            L.inertia = tuple(float(i.get(k, 0.0)) for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz"))
        for vis in el.findall("visual"):
            cyl = vis.find("geometry/cylinder")
            if cyl is None:
                continue
            o = vis.find("origin")
            c = np.array(_floats(o.get("xyz") if o is not None else None, 3))
            R = _rot(_floats(o.get("rpy") if o is not None else None, 3))
            half = float(cyl.get("length")) / 2 * R[:, 2]
            L.segments.append((c - half, c + half))
        links[L.name] = L
    joints = []
    for el in root.findall("joint"):
        kind = el.get("type")
        o = el.find("origin")
        ax = el.find("axis")
        lim = el.find("limit")
        joints.append(_Joint(
            el.get("name"), kind, el.find("parent").get("link"), el.find("child").get("link"),
            _floats(o.get("xyz") if o is not None else None, 3), _floats(o.get("rpy") if o is not None else None, 3),
            _floats(ax.get("xyz") if ax is not None else None, 3, 0.0) if ax is not None else (1.0, 0.0, 0.0),
            float(lim.get("effort", "inf")) if lim is not None else float("inf"),
            *((float(lim.get("lower", "-inf")), float(lim.get("upper", "inf")))
              if lim is not None and kind == "revolute" else (-np.inf, np.inf))))
        if kind not in ("revolute", "continuous", "fixed"):
            raise ConfigError("robot.urdf", f"joint {el.get('name')!r} is {kind!r}; the replay supports "
                              "revolute, continuous and fixed joints")
    children = {j.child for j in joints}
    roots = [n for n in links if n not in children]
    if len(roots) != 1:
        raise ConfigError("robot.urdf", f"expected one root link, found {roots}")
    return links, joints, roots[0]


def joint_limits(urdf: str) -> dict:
    """Joint → (lower, upper) rad of each revolute joint's URDF ``<limit>`` (the MJCF's ranges)."""
    _, joints, _ = parse_urdf(urdf)
    return {j.name: (j.lower, j.upper) for j in joints if j.kind in ("revolute", "continuous")}


def mjcf(urdf: str, feet, contact: Contact = Contact(), gravity: float = 9.81, name: str = "gaitopt_replay",
         torque_limits: dict | None = None, armature: dict | None = None, springs: dict | None = None) -> str:
    """MJCF text of the planar robot in ``urdf`` with contact spheres at ``feet``.

    ``torque_limits`` (joint → N m) overrides the URDF's ``effort`` as the
    actuators' control range (the controller clips anyway); ``armature`` (joint →
    kg m², the drive's reflected rotor inertia) is the joint's armature (unset or 0: none);
    ``springs`` (joint → (stiffness N m/rad, rest angle rad)) its stiffness and springref."""
    contact.validate()
    links, joints, root = parse_urdf(urdf)
    feet = tuple(feet)
    for f in feet:
        if f not in links:
            raise ConfigError("robot.urdf", f"has no foot link {f!r}")
    by_parent: dict[str, list[_Joint]] = {}
    for j in joints:
        by_parent.setdefault(j.parent, []).append(j)
    r = contact.foot_radius
    sol = f'solref="{_n(contact.timeconst)} {_n(contact.dampratio)}" solimp="{_vec(contact.solimp)}"'
    fric = f'friction="{_n(contact.mu)} 0.005 0.0001"'
    out = [f'<mujoco model="{name}">',
           '<compiler angle="radian" inertiafromgeom="false" autolimits="true"/>',
           f'<option timestep="{_n(contact.timestep)}" gravity="0 0 {_n(-gravity)}" cone="{contact.cone}" '
           f'impratio="{_n(contact.impratio)}"/>',
           '<visual><global offwidth="1280" offheight="720"/></visual>',
           '<asset><texture type="skybox" builtin="gradient" rgb1=".95 .96 1" rgb2=".7 .76 .85" width="256" '
           'height="256"/><texture name="grid" type="2d" builtin="checker" rgb1=".85 .85 .85" rgb2=".7 .7 .7" '
           'width="512" height="512"/><material name="grid" texture="grid" texrepeat="40 40"/></asset>',
           '<worldbody>',
           '<light name="sun" pos="0 -3 4" dir="0 1 -1" directional="true"/>',
           f'<geom name="floor" type="plane" size="200 2 0.1" pos="0 0 {_n(-r)}" material="grid" '
           f'condim="3" {fric} {sol}/>']

    def body(link: str, depth: int, joint: _Joint | None) -> None:
        L = links[link]
        pad = "  " * depth
        if joint is None:
            out.append(f'{pad}<body name="{link}" pos="0 0 0">')
            out.append(f'{pad}  <joint name="base_x" type="slide" axis="1 0 0" limited="false"/>')
            out.append(f'{pad}  <joint name="base_z" type="slide" axis="0 0 1" limited="false"/>')
            out.append(f'{pad}  <joint name="base_pitch" type="hinge" axis="0 1 0" limited="false"/>')
        else:
            out.append(f'{pad}<body name="{link}" pos="{_vec(joint.xyz)}" quat="{_quat(joint.rpy)}">')
            if joint.kind in ("revolute", "continuous"):
                arm = float((armature or {}).get(joint.name, 0.0))
                arm_attr = f' armature="{_n(arm)}"' if arm else ""
                k, rest = (springs or {}).get(joint.name, (0.0, 0.0))
                if k:
                    arm_attr += f' stiffness="{_n(float(k))}" springref="{_n(float(rest))}"'
                if np.isfinite(joint.lower) and np.isfinite(joint.upper):
                    # the URDF's range, as stiff as the contact
                    arm_attr += (f' limited="true" range="{_n(joint.lower)} {_n(joint.upper)}" '
                                 f'solreflimit="{_n(contact.timeconst)} {_n(contact.dampratio)}" '
                                 f'solimplimit="{_vec(contact.solimp)}"')
                else:
                    arm_attr += ' limited="false"'
                out.append(f'{pad}  <joint name="{joint.name}" type="hinge" axis="{_vec(joint.axis)}"{arm_attr}/>')
        if L.mass > 0 or any(L.inertia):   # a massless link with rotational inertia counts too (as in Pinocchio)
            out.append(f'{pad}  <inertial pos="{_vec(L.com)}" mass="{_n(L.mass)}" '
                       f'fullinertia="{_vec(_body_inertia(L))}"/>')
        for k, (a, b) in enumerate(L.segments):
            out.append(f'{pad}  <geom name="{link}_seg{k}" type="capsule" fromto="{_vec(a)} {_vec(b)}" size="0.02" '
                       f'contype="0" conaffinity="0" group="1" rgba="{_colour(link)}"/>')
            out.append(f'{pad}  <site name="{link}_seg{k}_a" pos="{_vec(a)}" size="0.005"/>')
            out.append(f'{pad}  <site name="{link}_seg{k}_b" pos="{_vec(b)}" size="0.005"/>')
        if link in feet:
            out.append(f'{pad}  <geom name="{link}" type="sphere" size="{_n(r)}" condim="3" {fric} {sol} '
                       'rgba=".8 .2 .2 1"/>')
            out.append(f'{pad}  <geom name="{link}_marker" type="sphere" size="0.025" contype="0" conaffinity="0" '
                       'group="1" rgba=".8 .2 .2 .6"/>')
            out.append(f'{pad}  <site name="{link}" pos="0 0 0" size="0.004"/>')
        for j in by_parent.get(link, []):
            body(j.child, depth + 1, j)
        out.append(f"{pad}</body>")

    body(root, 1, None)
    out.append("</worldbody>")
    act = [j for j in joints if j.kind in ("revolute", "continuous")]
    out.append("<actuator>")
    for j in act:
        lim = (torque_limits or {}).get(j.name, j.effort)
        rng = f' ctrlrange="{_n(-lim)} {_n(lim)}"' if np.isfinite(lim) else ""
        out.append(f'  <motor name="{j.name}" joint="{j.name}" gear="1"{rng}/>')
    out.append("</actuator>")
    out.append("</mujoco>")
    return "\n".join(out) + "\n"


def build_model(urdf: str, feet, contact: Contact = Contact(), gravity: float = 9.81, torque_limits=None,
                armature=None, springs=None):
    """Compiled ``mujoco.MjModel`` of :func:`mjcf` (ConfigError if MuJoCo rejects it)."""
    import mujoco

    text = mjcf(urdf, feet, contact, gravity, torque_limits=torque_limits, armature=armature, springs=springs)
    try:
        return mujoco.MjModel.from_xml_string(text)
    except ValueError as exc:
        raise ConfigError("robot.urdf", f"cannot be exported to MuJoCo ({str(exc).splitlines()[0]})") from None


@dataclass(frozen=True)
class CoordinateMap:
    """gaitopt q / v index → MuJoCo qpos / qvel address (and actuator index per joint)."""

    qpos: np.ndarray
    qvel: np.ndarray
    actuator: np.ndarray     # actuator id of gaitopt joint i


def coordinate_map(model, joints) -> CoordinateMap:
    import mujoco

    names = list(BASE_JOINTS) + list(joints)
    qpos, qvel = [], []
    for n in names:
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n)
        if jid < 0:
            raise ConfigError("robot.urdf", f"joint {n!r} is not in the MuJoCo model")
        qpos.append(model.jnt_qposadr[jid])
        qvel.append(model.jnt_dofadr[jid])
    act = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, j) for j in joints]
    if model.nq != len(names) or model.nv != len(names):
        raise ConfigError("robot.urdf", f"MuJoCo model has nq = {model.nq}, expected {len(names)} (planar base "
                          "+ the solution's joints)")
    return CoordinateMap(np.array(qpos), np.array(qvel), np.array(act))


def mass_and_leg_length(urdf: str, feet) -> tuple[float, float]:
    """Total mass and leg length (base origin to the first foot in the x-z plane, every joint at 0)."""
    import mujoco

    model = build_model(urdf, feet)
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, tuple(feet)[0])
    d = data.site_xpos[sid] - data.xpos[1]
    return float(np.sum(model.body_mass)), float(np.hypot(d[0], d[2]))   # in the sagittal plane


def scale_link_mass(urdf: str, link: str, factor: float) -> str:
    """The URDF with the mass and inertia of ``link`` scaled by ``factor`` (a
    model error, for negative controls)."""
    root = ET.fromstring(urdf)
    for el in root.findall("link"):
        if el.get("name") == link:
            inert = el.find("inertial")
            m = inert.find("mass")
            m.set("value", repr(float(m.get("value")) * factor))
            i = inert.find("inertia")
            for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz"):
                if i.get(k) is not None:
                    i.set(k, repr(float(i.get(k)) * factor))
            return ET.tostring(root, encoding="unicode")
    raise ConfigError("link", f"no link {link!r} in the URDF")
