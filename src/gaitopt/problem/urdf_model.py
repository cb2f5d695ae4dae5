"""A URDF read once, by Pinocchio's parser, checked like a TOML robot, and written back normalised.

Pinocchio (urdfdom underneath) is the one reader of a user's URDF: what it accepts is accepted,
what it refuses is refused in one line with urdfdom's own reason.  The model it builds (with a
free-flyer root joint, so that the root link's inertia is that joint's body) is checked before any
dynamics is built, with the bounds of :data:`gaitopt.config.LIMITS`:

- size: at most :data:`MAX_LINKS` links and :data:`MAX_JOINTS` joints, :data:`MAX_BYTES` bytes;
- names: at most :data:`MAX_NAME` characters of ``A-Z a-z 0-9 _ . - /``, each link and joint once;
- every joint's ``<origin>`` finite and within ``LIMITS["length"]`` of its parent, its axis a finite,
  non-zero vector, its kind revolute, continuous or prismatic;
- every body (a link with the links fixed to it, as Pinocchio lumps them): its mass finite,
  0 ≤ m ≤ ``LIMITS["mass"]``, its COM within ``LIMITS["length"]`` of its frame, its inertia about
  the COM finite, symmetric, positive definite (zero for a massless body), its principal moments
  obeying the triangle inequality (I₁ ≤ I₂ + I₃) and below ``LIMITS["inertia"]``.

:func:`normalised_urdf` writes the model back as URDF text with every element explicit (origins,
axes, inertials): the dynamics (ADAM) and the output file ``robot.urdf`` read that text, so they
see exactly the robot Pinocchio parsed.  Locked joints are written as fixed joints at their angle.
"""
from __future__ import annotations

import math
import os
import re
from collections import Counter
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..config import LIMITS, MAX_NAME, NAME_PATTERN, NAME_RULE
from ..errors import ConfigError, show

MAX_BYTES = 20_000_000
MAX_LINKS = 500
MAX_JOINTS = 500

REVOLUTE = {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"}
CONTINUOUS = {"JointModelRUBX", "JointModelRUBY", "JointModelRUBZ", "JointModelRevoluteUnboundedUnaligned"}
PRISMATIC = {"JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"}


@dataclass(frozen=True)
class Joint:
    """One movable joint of the parsed model (Pinocchio's index ``index``)."""

    name: str
    index: int
    kind: str                  # "revolute", "continuous" or "prismatic"
    parent_link: str
    child_link: str
    axis: tuple[float, float, float]   # unit vector in the joint's own frame
    lower: float
    upper: float
    effort: float
    velocity: float


@dataclass
class ParsedURDF:
    """Pinocchio's model of a URDF (free-flyer root) and what gaitopt reads of it."""

    model: object              # pinocchio.Model
    name: str
    source: str                # the file, for messages
    root_link: str
    links: list[str]           # every link, in Pinocchio's frame order
    joints: list[Joint]        # the movable joints, in Pinocchio's order (parents first)

    def joint(self, name: str) -> Joint:
        return next(j for j in self.joints if j.name == name)


def _refused(where: str, text: str) -> ConfigError:
    return ConfigError("robot.urdf", f"{where}: {text}")


def _pinocchio_reason(captured: str, exc: Exception) -> str:
    """urdfdom's own reason (it writes ``Error: ...`` lines to stderr), else the exception's."""
    lines = [ln.strip() for ln in captured.splitlines()]
    reasons = [ln.removeprefix("Error:").strip() for ln in lines if ln.startswith("Error:")]
    reasons = [r for r in reasons if r and "not initialized correctly" not in r]
    if reasons:
        return "; ".join(reasons[:2])
    return str(exc).strip() or type(exc).__name__


def _parse_with_pinocchio(text: str, where: str):
    """Pinocchio's model of ``text`` (free-flyer root); urdfdom's stderr captured for the message."""
    import pinocchio as pin

    fd = 2
    try:
        saved = os.dup(fd)
    except OSError:           # no stderr to capture (closed): the exception alone names the problem
        try:
            return pin.buildModelFromXML(text, pin.JointModelFreeFlyer())
        except Exception as exc:  # noqa: BLE001
            raise _refused(where, f"is not valid URDF for Pinocchio's URDF parser: {exc}") from None
    with tempfile.TemporaryFile(mode="w+b") as err:
        try:
            os.dup2(err.fileno(), fd)
            try:
                model = pin.buildModelFromXML(text, pin.JointModelFreeFlyer())
                exc = None
            except Exception as e:  # noqa: BLE001 - Pinocchio's refusals are ValueError/RuntimeError
                model, exc = None, e
        finally:
            os.dup2(saved, fd)
            os.close(saved)
        err.seek(0)
        captured = err.read().decode("utf-8", "replace")
    # urdfdom drops an element it cannot read (an <inertial> with mass "nan") with an ``Error:``
    # line and goes on: any such line is a refusal, as the exception is
    if exc is not None or "Error:" in captured:
        reason = _pinocchio_reason(captured, exc or ValueError("refused"))
        if "root link" in reason.lower():
            reason = f"closed kinematic loop or disconnected links ({reason})"
        raise _refused(where, f"is not valid URDF for Pinocchio's URDF parser: {reason}")
    return model


def read_text(path: Path) -> str:
    """The URDF file's text, bounded in size (ConfigError otherwise)."""
    try:
        size = path.stat().st_size
        if size > MAX_BYTES:
            raise _refused(str(path), f"{size} bytes; at most {MAX_BYTES} are accepted")
        return path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise _refused(str(path), f"is not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    except OSError as exc:
        raise _refused(str(path), f"cannot be read ({exc.strerror or exc})") from None


def parse(text: str, where: str) -> ParsedURDF:
    """Pinocchio's model of the URDF ``text`` checked (module docstring); ConfigError on the first
    problem, naming the link or joint and the element."""
    import pinocchio as pin

    # a bound before parsing: urdfdom recurses along the tree (a chain of a few thousand links
    # overflows its stack) and the dynamics' build time grows with the links
    for tag, most in (("link", MAX_LINKS), ("joint", MAX_JOINTS)):
        n = len(re.findall(rf"<{tag}[\s/>]", text))
        if n > most:
            raise _refused(where, f"has {n} <{tag}> elements; at most {most} are accepted")
    if "\x00" in text:
        raise _refused(where, "contains a NUL character")
    children = Counter(re.findall(r"<child\s+link\s*=\s*[\"']([^\"']*)[\"']", text))
    twice = sorted(c for c, k in children.items() if k > 1)
    if twice:
        raise _refused(where, f"closed kinematic loop: link {show(twice[0])} is the child of "
                       f"{children[twice[0]]} joints (URDF needs a tree: each link one parent joint)")
    model = _parse_with_pinocchio(text, where)
    frames = list(model.frames)
    seen: set = set()
    for i, n in enumerate(list(model.names)[2:], start=2):
        if n in seen:   # urdfdom keeps a link's last parent; Pinocchio then walks the loop twice
            raise _refused(where, f"closed kinematic loop: joint {show(n)} is reached twice from the root "
                           "(a link with two parent joints; URDF needs a tree)")
        seen.add(n)
    body = [f for f in frames if f.type == pin.FrameType.BODY]
    fixed = [f for f in frames if f.type == pin.FrameType.FIXED_JOINT and f.name != "universe"]
    links = [f.name for f in body]
    _check_names("link", links, where)
    joint_names = list(model.names)[2:] + [f.name for f in fixed]
    _check_names("joint", joint_names, where)
    # the link each Pinocchio joint moves: the BODY frame right after the joint's own frame
    child_link = {}
    for f in body:
        prev = frames[f.parentFrame]
        if prev.type == pin.FrameType.JOINT and f.parentJoint not in child_link:
            child_link[f.parentJoint] = f.name
    root = child_link.get(1, links[0] if links else "")
    joints = []
    for i in range(2, model.njoints):
        joints.append(_joint(model, i, child_link, where))
    for f in fixed:
        _check_placement(f"joint {show(f.name)} <origin>", f.placement, where)
    for i in range(1, model.njoints):
        _check_body(model.inertias[i], child_link.get(i, model.names[i]), where)
    return ParsedURDF(model=model, name=_robot_name(text), source=where, root_link=root, links=links,
                      joints=joints)


def _robot_name(text: str) -> str:
    m = re.search(r"<robot\b[^>]*\bname\s*=\s*[\"']([^\"']*)[\"']", text)
    name = m.group(1) if m else ""
    return name if NAME_PATTERN.fullmatch(name or "-") and len(name) <= MAX_NAME else "robot"


def _check_names(what: str, names: list[str], where: str) -> None:
    seen = set()
    for n in names:
        if len(n) > MAX_NAME or not NAME_PATTERN.fullmatch(n):
            raise _refused(where, f"{what} name {show(n)}: a name has {NAME_RULE}")
        if n in seen:
            raise _refused(where, f"{what} name {n!r} appears twice; each {what} needs its own name")
        seen.add(n)


def _check_placement(what: str, M, where: str) -> None:
    p, R = np.asarray(M.translation), np.asarray(M.rotation)
    top = LIMITS["length"][1]
    if not (np.all(np.isfinite(p)) and np.all(np.isfinite(R))):
        raise _refused(where, f"{what}: not a number in xyz or rpy")
    if np.linalg.norm(p) > top:
        raise _refused(where, f"{what}: xyz is {np.linalg.norm(p):.4g} m from its parent; at most {top:g} m "
                       "is accepted")


def _joint(model, i: int, child_link: dict, where: str) -> Joint:
    jm = model.joints[i]
    name, short = model.names[i], jm.shortname()
    if short in REVOLUTE:
        kind = "revolute"
    elif short in CONTINUOUS:
        kind = "continuous"
    elif short in PRISMATIC:
        kind = "prismatic"
    elif short == "JointModelFreeFlyer":
        raise _refused(where, f"joint {show(name)} is floating: gaitopt adds the floating base itself; remove "
                       "that joint (and the world link it hangs from)")
    else:
        raise _refused(where, f"joint {show(name)} is {short.removeprefix('JointModel')}: gaitopt takes "
                       "revolute, continuous, prismatic and fixed joints")
    _check_placement(f"joint {show(name)} <origin>", model.jointPlacements[i], where)
    jd = jm.createData()
    import pinocchio as pin

    q = pin.neutral(model)[jm.idx_q: jm.idx_q + jm.nq]
    jm.calc(jd, q)
    S = np.asarray(jd.S.matrix() if hasattr(jd.S, "matrix") else jd.S).reshape(6, -1)[:, 0]
    axis = S[3:] if kind != "prismatic" else S[:3]
    if not (np.all(np.isfinite(axis)) and abs(np.linalg.norm(axis) - 1.0) < 1e-9):
        raise _refused(where, f"joint {show(name)} <axis xyz>: zero or not a number; give a unit vector "
                       "(a planar robot's pitch joints turn about y: xyz=\"0 1 0\")")
    iv = jm.idx_v
    lo = float(model.lowerPositionLimit[jm.idx_q]) if kind != "continuous" else -math.inf
    hi = float(model.upperPositionLimit[jm.idx_q]) if kind != "continuous" else math.inf
    parent = child_link.get(int(model.parents[i]), model.names[int(model.parents[i])])
    return Joint(name=name, index=i, kind=kind, parent_link=parent, child_link=child_link.get(i, name),
                 axis=tuple(float(a) for a in axis), lower=lo, upper=hi,
                 effort=float(model.effortLimit[iv]), velocity=float(model.velocityLimit[iv]))


def _check_body(inertia, link: str, where: str) -> None:
    """One body's inertial values (a link with the links fixed to it, lumped by Pinocchio)."""
    what = f"link {show(link)} <inertial>"
    m = float(inertia.mass)
    c = np.asarray(inertia.lever, float)
    Ic = np.asarray(inertia.inertia, float)
    m_top, L_top, I_top = LIMITS["mass"][1], LIMITS["length"][1], LIMITS["inertia"][1]
    if not math.isfinite(m) or m < 0:
        raise _refused(where, f"{what} <mass>: got {show(m)}; must be >= 0 kg")
    if m > m_top:
        raise _refused(where, f"{what} <mass>: got {m:g} kg; at most {m_top:g} kg is accepted")
    if not np.all(np.isfinite(c)) or not np.all(np.isfinite(Ic)):
        raise _refused(where, f"{what}: <origin> or <inertia> is not a number")
    if np.linalg.norm(c) > L_top:
        raise _refused(where, f"{what} <origin>: the COM is {np.linalg.norm(c):.4g} m from the link's frame; at "
                       f"most {L_top:g} m is accepted")
    if m == 0:
        if np.any(Ic != 0):
            raise _refused(where, f"{what} <inertia>: a massless link has an inertia; give its <mass>")
        return
    lam = np.linalg.eigvalsh(0.5 * (Ic + Ic.T))
    if lam[0] < -1e-12 * max(1.0, lam[2]):    # zero allowed here (a point mass): not where it moves
        raise _refused(where, f"{what} <inertia>: not positive definite (principal moments "
                       f"{', '.join(f'{v:.4g}' for v in lam)} kg m^2 about the COM); each must be > 0")
    if lam[2] > lam[0] + lam[1] + 1e-9 * lam[2]:
        raise _refused(where, f"{what} <inertia>: principal moments {', '.join(f'{v:.4g}' for v in lam)} kg m^2 "
                       "break the triangle inequality (the largest exceeds the sum of the other two: no rigid "
                       "body has them)")
    if lam[2] > I_top:
        raise _refused(where, f"{what} <inertia>: {lam[2]:g} kg m^2; at most {I_top:g} kg m^2 is accepted")


def check_moving_bodies(parsed: ParsedURDF, locked: dict[str, float]) -> None:
    """Every body that moves once ``locked`` are fixed (the links it carries lumped in) has a mass
    and a positive definite inertia: a massless or point-mass body makes the mass matrix singular."""
    import pinocchio as pin

    model = parsed.model
    ids = [parsed.joint(n).index for n in locked]
    reduced = pin.buildReducedModel(model, ids, reference_q(parsed, locked)) if ids else model
    child = {j.name: j.child_link for j in parsed.joints} | {"root_joint": parsed.root_link}
    for i in range(1, reduced.njoints):
        I = reduced.inertias[i]
        lam = np.linalg.eigvalsh(np.asarray(I.inertia, float))
        if not (float(I.mass) > 0 and lam[0] > 0):
            name = reduced.names[i]
            how = "the root link" if i == 1 else f"joint {show(name)}"
            raise _refused(parsed.source, f"link {show(child.get(name, name))} <inertial>: moved by {how}, it "
                           f"has mass {float(I.mass):.4g} kg and principal moments "
                           f"{', '.join(f'{v:.4g}' for v in lam)} kg m^2 (with the links fixed to it): a moving "
                           "body needs a mass and an inertia positive definite (each moment > 0)")


# ----------------------------------------------------------------------------- reference posture

def reference_q(parsed: ParsedURDF, values: dict[str, float]):
    """Pinocchio's configuration with each named joint at its value (rad or m), the others at 0."""
    import pinocchio as pin

    model = parsed.model
    q = pin.neutral(model)
    for j in parsed.joints:
        if j.name not in values:
            continue
        jm = model.joints[j.index]
        v = float(values[j.name])
        if j.kind == "continuous":
            q[jm.idx_q: jm.idx_q + 2] = (math.cos(v), math.sin(v))
        else:
            q[jm.idx_q] = v
    return q


# ----------------------------------------------------------------------------- writing

def _num(v) -> str:
    return " ".join(repr(float(x)) for x in np.ravel(v))


def _origin(M) -> str:
    import pinocchio as pin

    return f'<origin xyz="{_num(M.translation)}" rpy="{_num(pin.rpy.matrixToRpy(M.rotation))}"/>'


def _inertial(inertia) -> str:
    if float(inertia.mass) == 0.0:
        return ""
    Ic = np.asarray(inertia.inertia, float)
    return (f'<inertial><origin xyz="{_num(inertia.lever)}" rpy="0.0 0.0 0.0"/>'
            f'<mass value="{float(inertia.mass)!r}"/>'
            f'<inertia ixx="{float(Ic[0, 0])!r}" ixy="{float(Ic[0, 1])!r}" ixz="{float(Ic[0, 2])!r}" '
            f'iyy="{float(Ic[1, 1])!r}" iyz="{float(Ic[1, 2])!r}" izz="{float(Ic[2, 2])!r}"/></inertial>')


def normalised_urdf(parsed: ParsedURDF, locked: dict[str, float]) -> str:
    """The parsed model as URDF text, every element explicit: one link per body (its inertia the
    body's, lumped as Pinocchio lumps fixed links), a massless link fixed to it for every other
    link (a foot frame, a sensor), the movable joints with their origin, axis and limits, and each
    joint of ``locked`` fixed at its angle (rad; m for a prismatic joint)."""
    import pinocchio as pin

    model = parsed.model
    data = model.createData()
    pin.forwardKinematics(model, data, reference_q(parsed, locked))
    by_index = {j.index: j for j in parsed.joints}
    body_link = {1: parsed.root_link} | {j.index: j.child_link for j in parsed.joints}
    out = [f'<robot name="{parsed.name}">']
    for i in range(1, model.njoints):
        out.append(f'<link name="{body_link[i]}">{_inertial(model.inertias[i])}</link>')
    frames = list(model.frames)
    for f in frames:
        if f.type == pin.FrameType.BODY and f.name not in body_link.values():
            prev = frames[f.parentFrame]
            jname = prev.name if prev.type == pin.FrameType.FIXED_JOINT else f"{f.name}_fixed"
            out.append(f'<link name="{f.name}"/>')
            out.append(f'<joint name="{jname}" type="fixed"><parent link="{body_link[f.parentJoint]}"/>'
                       f'<child link="{f.name}"/>{_origin(f.placement)}</joint>')
    for i in range(2, model.njoints):
        j = by_index[i]
        parent = f'<parent link="{body_link[int(model.parents[i])]}"/><child link="{j.child_link}"/>'
        if j.name in locked:
            out.append(f'<joint name="{j.name}" type="fixed">{parent}{_origin(data.liMi[i])}</joint>')
            continue
        lim = (f'<limit effort="{j.effort!r}" velocity="{j.velocity!r}"/>' if j.kind == "continuous" else
               f'<limit lower="{j.lower!r}" upper="{j.upper!r}" effort="{j.effort!r}" velocity="{j.velocity!r}"/>')
        out.append(f'<joint name="{j.name}" type="{j.kind}">{parent}{_origin(model.jointPlacements[i])}'
                   f'<axis xyz="{_num(j.axis)}"/>{lim}</joint>')
    out.append("</robot>")
    return "\n".join(out) + "\n"
