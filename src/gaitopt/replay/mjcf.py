"""The MuJoCo model of the replay: MuJoCo's own URDF compiler (``mujoco.MjSpec``) reads the
same URDF that gaitopt's dynamics read, and :func:`model_spec` edits it for a planar replay.

The URDF compiler reads the links' masses, centres of mass and full inertias (rotated
inertial frames included), the joints' origins, axes and ranges; nothing is hard-coded.  Its
visual and collision geometry is left out (meshes would need their files) and every link stays
a body (``fusestatic="false"``).  Tests compare the model's mass matrix, bias forces and foot
positions with Pinocchio's on random states for the built-in robots, a URDF five-link biped and
Bolt.

Base: the root link gets three joints, in this order, ``base_x`` (slide along
world x), ``base_z`` (slide along world z) and ``base_pitch`` (hinge about y),
so that MuJoCo's ``qpos`` of the base is exactly gaitopt's ``[x, z, pitch]``
and its ``qvel`` is ``q̇`` (slides first, in the world frame, then the hinge
about the body origin: Pinocchio's ``PX ∘ PZ ∘ RY``).

Joints: each revolute joint keeps the URDF's range as a limit (``limited="true"``), as stiff as
the contact; the URDF's damping, dry friction and effort are not applied (gaitopt's dynamics
have none of the first two; the torque saturates at the drive's limit, the actuator's control
range).

Contact: a small sphere (``contact.foot_radius``) at each foot frame is the
only colliding geometry.  The floor plane sits one radius below z = 0, so a
foot sphere touches it exactly when gaitopt's point foot is at z = 0.  A flat foot
(``robot.sole``) has two such spheres, at its heel and at its toe: the two points where
gaitopt's sole bears its normal forces, so MuJoCo's contact has the plan's centre of pressure
(anywhere between them) and its friction on their sum; a sphere on a plane is MuJoCo's
simplest, exact contact (a box would add corners across the foot that a planar plan has no
forces for, a capsule the same two end points with a body between them).  Other
links get visual capsules (no collision, no mass: ``inertiafromgeom=false``)
and sites at both ends of their segment, used to detect a fall.

Drives: a joint's ``armature`` (the reflected rotor inertia G² J_m, kg m²) is
MuJoCo's joint ``armature``, added to the joint's diagonal of the mass matrix
as in gaitopt's dynamics; a parallel spring (config.Actuator ``spring_stiffness`` k,
``spring_rest_angle`` θ_0) is the joint's ``stiffness`` and ``springref`` (MuJoCo's passive
torque −k (q − springref), beside the actuator's).

:func:`mjcf` is the model as MJCF text (``gaitopt replay --export-mjcf``);
:func:`coordinate_map` gives the explicit map from gaitopt's q (and v) to
MuJoCo's qpos (qvel) addresses, by joint name.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

import numpy as np

from ..errors import ConfigError

BASE_JOINTS = ("base_x", "base_z", "base_pitch")
FREE_JOINT = "base_free"       # the 3-D replay's base (model_spec's ``floating``)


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


def _colour(link: str) -> list:
    """Left leg blue, right leg red, the rest dark grey (the views' colours)."""
    if "left" in link:
        return [.12, .31, .61, 1.0]
    if "right" in link:
        return [.7, .09, .17, 1.0]
    return [.2, .2, .2, 1.0]


def parse_urdf(urdf: str):
    """(links by name, joints, root link name) of a URDF text: what the edits of
    :func:`model_spec` need beside MuJoCo's own reading (the joints' kinds, limits and efforts,
    the links' visual cylinders), and the checks that give a one-line error."""
    try:
        root = ET.fromstring(urdf)
    except ET.ParseError as exc:
        raise ConfigError("robot.urdf", f"is not valid XML ({exc})") from None
    links: dict[str, _Link] = {}
    for el in root.findall("link"):
        L = _Link(el.get("name"))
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


def _compilable_urdf(urdf: str) -> str:
    """The URDF text for MuJoCo's URDF compiler: its links' inertials and joints only (visual
    and collision geometry removed: meshes would need their files, and the replay's only
    colliding geometry is the foot spheres), with a ``<mujoco><compiler>`` that keeps every
    link a body (``fusestatic="false"``: the feet are massless links on fixed joints) and the
    inertias as given."""
    root = ET.fromstring(urdf)
    for link in root.findall("link"):
        for el in link.findall("visual") + link.findall("collision"):
            link.remove(el)
    for el in root.findall("mujoco"):
        root.remove(el)
    ext = ET.SubElement(root, "mujoco")
    ET.SubElement(ext, "compiler", fusestatic="false", discardvisual="true", balanceinertia="false",
                  strippath="false", autolimits="true")
    root.remove(ext)
    root.insert(0, ext)
    return ET.tostring(root, encoding="unicode")


def model_spec(urdf: str, feet, contact: Contact = Contact(), gravity: float = 9.81, name: str = "gaitopt_replay",
               torque_limits: dict | None = None, armature: dict | None = None, springs: dict | None = None,
               floating: bool = False, sole=None):
    """``mujoco.MjSpec`` of the planar robot in ``urdf``: MuJoCo's own URDF compiler reads the
    links and joints, then these edits make the replay's model:

    - the base joints ``base_x``, ``base_z``, ``base_pitch`` on the root body (``floating``: a
      free joint ``base_free`` instead, for a 3-D solution: qpos the base origin's position and
      its orientation's quaternion, qvel its linear velocity in world and angular velocity in the
      base frame);
    - each hinge's armature (``armature``: joint → kg m², the drive's reflected rotor inertia),
      parallel spring (``springs``: joint → (stiffness N m/rad, rest angle rad)) and its URDF
      range as a limit as stiff as the contact;
    - a contact sphere of ``contact.foot_radius`` and a site at each of ``feet``, a floor one
      radius below z = 0, the contact's solver settings and friction; with ``sole = ((heel x, z),
      (toe x, z))`` (a flat foot, in the foot frame) two such spheres, at the heel and at the toe,
      and the site at the heel: the point gaitopt pins at the foot's contact position (the phase
      variable's origin, the touchdown test, the foot's logged position);
    - visual capsules and end sites of the URDF's cylinders (the fall test's points); a link
      without cylinders (its geometry meshes) a visual capsule to each child's origin, no sites;
    - a motor per hinge, its control range ``torque_limits`` (joint → N m; unset: the URDF's
      ``effort``)."""
    import mujoco

    contact.validate()
    links, joints, root = parse_urdf(urdf)
    feet = tuple(feet)
    for f in feet:
        if f not in links:
            raise ConfigError("robot.urdf", f"has no foot link {f!r}")
    try:
        spec = mujoco.MjSpec.from_string(_compilable_urdf(urdf))
    except ValueError as exc:
        raise ConfigError("robot.urdf", f"cannot be read by MuJoCo's URDF compiler ({str(exc).splitlines()[0]})") \
            from None
    spec.modelname = name
    spec.compiler.discardvisual = False          # (the capsules and markers below are visual geoms)
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    o = spec.option
    o.timestep, o.gravity, o.impratio = contact.timestep, [0.0, 0.0, -gravity], contact.impratio
    o.cone = mujoco.mjtCone.mjCONE_ELLIPTIC if contact.cone == "elliptic" else mujoco.mjtCone.mjCONE_PYRAMIDAL
    spec.visual.global_.offwidth, spec.visual.global_.offheight = 1280, 720
    spec.add_texture(name="sky", type=mujoco.mjtTexture.mjTEXTURE_SKYBOX, builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
                     rgb1=[.95, .96, 1], rgb2=[.7, .76, .85], width=256, height=256)
    spec.add_texture(name="grid", type=mujoco.mjtTexture.mjTEXTURE_2D, builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
                     rgb1=[.85, .85, .85], rgb2=[.7, .7, .7], width=512, height=512)
    mat = spec.add_material(name="grid", texrepeat=[40, 40])
    mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "grid"
    r = contact.foot_radius
    sol = dict(solref=[contact.timeconst, contact.dampratio], solimp=[*contact.solimp, 0.5, 2.0])
    fric = [contact.mu, 0.005, 0.0001]
    spec.worldbody.add_light(name="sun", pos=[0, -3, 4], dir=[0, 1, -1], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)
    spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[200, 2, 0.1], pos=[0, 0, -r],
                            material="grid", condim=3, friction=fric, **sol)
    base = spec.body(root)
    if floating:
        base.add_freejoint(name=FREE_JOINT)
    else:
        base.add_joint(name="base_x", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1, 0, 0])
        base.add_joint(name="base_z", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0, 0, 1])
        base.add_joint(name="base_pitch", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 1, 0])
    by_name = {j.name: j for j in joints}
    for jt in spec.joints:
        if jt.name == FREE_JOINT:
            continue
        if jt.name in BASE_JOINTS:
            jt.limited = mujoco.mjtLimited.mjLIMITED_FALSE
            continue
        j = by_name[jt.name]
        # gaitopt's dynamics have no joint damping or dry friction and saturate the torque at the drive
        # (the actuator's control range), so the URDF's <dynamics> and effort are not applied here
        jt.damping[0], jt.frictionloss = 0.0, 0.0
        jt.actfrclimited = mujoco.mjtLimited.mjLIMITED_FALSE
        jt.armature = float((armature or {}).get(j.name, 0.0))
        k, rest = (springs or {}).get(j.name, (0.0, 0.0))
        jt.stiffness[0], jt.springref = float(k), float(rest)
        if np.isfinite(j.lower) and np.isfinite(j.upper):
            jt.limited = mujoco.mjtLimited.mjLIMITED_TRUE
            jt.range = [j.lower, j.upper]
            jt.solref_limit, jt.solimp_limit = sol["solref"], sol["solimp"]
        else:
            jt.limited = mujoco.mjtLimited.mjLIMITED_FALSE
    for link, L in links.items():
        body = spec.body(link)
        for k, (a, b) in enumerate(L.segments):
            body.add_geom(name=f"{link}_seg{k}", type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                          fromto=[float(c) for c in (*a, *b)], size=[0.02, 0, 0], contype=0, conaffinity=0,
                          group=1, rgba=_colour(link), mass=0.0)
            body.add_site(name=f"{link}_seg{k}_a", pos=[float(c) for c in a], size=[0.005, 0, 0])
            body.add_site(name=f"{link}_seg{k}_b", pos=[float(c) for c in b], size=[0.005, 0, 0])
        if link in feet and sole is not None:
            (hx, hz), (tx, tz) = sole
            for end, (x, z) in (("heel", (hx, hz)), ("toe", (tx, tz))):
                body.add_geom(name=f"{link}_{end}", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[r, 0, 0], pos=[x, 0, z],
                              condim=3, friction=fric, rgba=[.8, .2, .2, 1], mass=0.0, **sol)
            body.add_geom(name=f"{link}_sole", type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=[hx, 0, hz, tx, 0, tz],
                          size=[0.01, 0, 0], contype=0, conaffinity=0, group=1, rgba=[.8, .2, .2, .6], mass=0.0)
            body.add_site(name=link, pos=[hx, 0.0, hz], size=[0.004, 0, 0])
        elif link in feet:
            body.add_geom(name=link, type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[r, 0, 0], condim=3, friction=fric,
                          rgba=[.8, .2, .2, 1], mass=0.0, **sol)
            body.add_geom(name=f"{link}_marker", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.025, 0, 0], contype=0,
                          conaffinity=0, group=1, rgba=[.8, .2, .2, .6], mass=0.0)
            body.add_site(name=link, pos=[0, 0, 0], size=[0.004, 0, 0])
    for j in joints:     # a link without cylinders (meshes in its URDF) drawn as capsules to its children
        if not links[j.parent].segments and np.linalg.norm(j.xyz) > 1e-3:
            spec.body(j.parent).add_geom(name=f"{j.parent}_to_{j.child}", type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                                         fromto=[0.0, 0.0, 0.0, *(float(c) for c in j.xyz)], size=[0.012, 0, 0],
                                         contype=0, conaffinity=0, group=1, rgba=_colour(j.parent), mass=0.0)
    for j in joints:
        if j.kind not in ("revolute", "continuous"):
            continue
        lim = float((torque_limits or {}).get(j.name, j.effort))
        act = spec.add_actuator(name=j.name, target=j.name, trntype=mujoco.mjtTrn.mjTRN_JOINT, gear=[1, 0, 0, 0, 0, 0])
        if np.isfinite(lim):
            act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
            act.ctrlrange = [-lim, lim]
    return spec


def mjcf(urdf: str, feet, contact: Contact = Contact(), gravity: float = 9.81, name: str = "gaitopt_replay",
         torque_limits: dict | None = None, armature: dict | None = None, springs: dict | None = None,
         floating: bool = False, sole=None) -> str:
    """MJCF text of :func:`model_spec`'s model (what ``--export-mjcf`` writes)."""
    spec = model_spec(urdf, feet, contact, gravity, name, torque_limits, armature, springs, floating, sole)
    _compile(spec)
    return spec.to_xml()


def _compile(spec):
    try:
        return spec.compile()
    except ValueError as exc:
        raise ConfigError("robot.urdf", f"cannot be exported to MuJoCo ({str(exc).splitlines()[0]})") from None


def build_model(urdf: str, feet, contact: Contact = Contact(), gravity: float = 9.81, torque_limits=None,
                armature=None, springs=None, floating: bool = False, sole=None):
    """Compiled ``mujoco.MjModel`` of :func:`model_spec` (ConfigError if MuJoCo rejects it)."""
    return _compile(model_spec(urdf, feet, contact, gravity, torque_limits=torque_limits, armature=armature,
                               springs=springs, floating=floating, sole=sole))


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
