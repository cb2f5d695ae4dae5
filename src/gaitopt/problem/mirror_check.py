"""The leg swap K must map the robot onto itself (eqs. 10–13 assume a mirror-symmetric biped).

The periodic symmetric gait closes a step with q⁺ = K q⁻ (and the shift S): that is a gait of
the robot only when K maps its dynamics onto themselves, ``M(Kq) = K M(q) K``,
``h(Kq, Kv) = K h(q, v)`` and each foot onto its partner's mirror image.  A URDF whose left
leg is heavier or longer than its right, or a mirror map that pairs the wrong joints or signs,
breaks it.  :func:`check_mirror_symmetry` refuses such a robot before any transcription (one
line, ``robot.mirror``), from two measures:

- the bodies each mirrored pair of joints moves (Pinocchio's, fixed links merged): their
  masses within 1 %, the distances of their centres of mass from the joint within 1 mm, the
  principal moments within 1 % of the larger;
- the dynamics on a few fixed states: M's entries within 5 %, each against √(M_ii M_jj),
  h within 5 % of its largest entry, the feet within 1 mm.  This catches a wrong pair or sign;
  it is looser because a central body may be slightly off the sagittal plane (Talos's torso
  with its arms locked: 4 mm of lateral centre of mass, 1.1 % in one coupling of M in 3-D).
"""
from __future__ import annotations

import numpy as np

from ..errors import ConfigError

RELATIVE = 5e-2      # M's entries against √(M_ii M_jj); h against max |h|
FOOT = 1e-3          # m
BODY_MASS = 1e-2     # relative
BODY_LEVER = 1e-3    # m
BODY_INERTIA = 1e-2  # of the larger principal moment
STATES = 3


def body_defects(urdf: str, joint_mirror: dict) -> tuple[float, str] | None:
    """The first mirrored pair of joints whose moved bodies differ (a line saying how), or None."""
    import pinocchio as pin

    model = pin.buildModelFromXML(urdf)
    for a, b in joint_mirror.items():
        if a >= b:
            continue
        ia, ib = model.inertias[model.getJointId(a)], model.inertias[model.getJointId(b)]
        if abs(ia.mass - ib.mass) > BODY_MASS * max(ia.mass, ib.mass):
            return f"the body joint {a!r} moves weighs {ia.mass:.6g} kg, its mirror {b!r}'s {ib.mass:.6g} kg"
        la, lb = float(np.linalg.norm(ia.lever)), float(np.linalg.norm(ib.lever))
        if abs(la - lb) > BODY_LEVER:
            return (f"the centre of mass of the body joint {a!r} moves is {la:.6g} m from the joint, its "
                    f"mirror {b!r}'s {lb:.6g} m")
        ea, eb = np.linalg.eigvalsh(ia.inertia), np.linalg.eigvalsh(ib.inertia)
        if np.abs(ea - eb).max() > BODY_INERTIA * max(ea.max(), eb.max(), 1e-12):
            return (f"the principal moments of the body joint {a!r} moves are {np.round(ea, 6).tolist()} kg m^2, "
                    f"its mirror {b!r}'s {np.round(eb, 6).tolist()}")
    return None


def mirror_defects(dyn, K: np.ndarray, contact_mirror: dict) -> dict[str, float]:
    """The largest relative defect of M and h under K and the largest foot mismatch (m) over
    :data:`STATES` fixed states (base at 0.8 m, angles and rates within ±0.5)."""
    rng = np.random.default_rng(20240613)
    height = 2 if dyn.force_dim == 3 else 1
    Y = np.diag([1.0, -1.0, 1.0]) if dyn.force_dim == 3 else np.eye(2)
    worst = {"M": 0.0, "h": 0.0, "foot": 0.0}
    for _ in range(STATES):
        q = rng.uniform(-0.5, 0.5, dyn.nq)
        q[height] = 0.8
        v = rng.uniform(-1.0, 1.0, dyn.nq)
        M, Mk = np.array(dyn.M(q)), np.array(dyn.M(K @ q))
        h, hk = np.array(dyn.h(q, v)).ravel(), np.array(dyn.h(K @ q, K @ v)).ravel()
        d = np.sqrt(np.diag(M))                    # entry (i, j) against √(M_ii M_jj)
        worst["M"] = max(worst["M"], float(np.abs((Mk - K @ M @ K) / np.outer(d, d)).max()))
        worst["h"] = max(worst["h"], float(np.abs(hk - K @ h).max() / max(np.abs(h).max(), 1e-12)))
        for f, g in contact_mirror.items():
            p = np.array(dyn.point_pos[f](q)).ravel()
            pk = np.array(dyn.point_pos[g](K @ q)).ravel()
            worst["foot"] = max(worst["foot"], float(np.abs(pk - Y @ p).max()))
    return worst


def check_mirror_symmetry(dyn, robot) -> None:
    """ConfigError ``robot.mirror`` when the leg swap does not map ``robot`` onto itself (a model
    passed once is remembered on it: the shared models are immutable)."""
    passed = dyn.__dict__.setdefault("_mirror_passed", set())
    key = (robot.mirror_matrix.tobytes(), tuple(sorted(robot.contact_mirror.items())),
           tuple(sorted(robot.joint_mirror.items())))
    if key in passed:
        return
    body = body_defects(robot.urdf, robot.joint_mirror)
    if body:
        raise ConfigError("robot.mirror", f"the leg swap does not preserve the mass distribution: {body}; a "
                          "periodic symmetric gait needs mirror-symmetric legs (fix the URDF's <inertial>, or "
                          "give the pairs in robot.mirror)")
    d = mirror_defects(dyn, robot.mirror_matrix, robot.contact_mirror)
    if d["foot"] > FOOT:
        raise ConfigError("robot.mirror", f"the feet are not mirror images under the leg swap (a foot lands "
                          f"{d['foot'] * 1e3:.3g} mm from its partner's mirror image): the legs' lengths or "
                          "the mirror pairs differ; a periodic symmetric gait needs a mirror-symmetric robot "
                          "(fix the URDF, or give the pairs in robot.mirror)")
    if max(d["M"], d["h"]) > RELATIVE:
        raise ConfigError("robot.mirror", f"the leg swap does not preserve the mass distribution (M(Kq) differs "
                          f"from K M(q) K by {d['M']:.2%}, h by {d['h']:.2%}): the mirror pairs or their signs are "
                          "wrong, a central body is off the sagittal plane, or the drives of mirrored joints "
                          "differ; a periodic symmetric gait needs a mirror-symmetric robot")
    passed.add(key)
