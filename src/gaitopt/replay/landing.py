"""The contact recipe checked against the rigid impact map (eq. 50).

From the plan's pre-landing state (the last row of trajectory.csv), MuJoCo's
landing is compared with the rigid, perfectly inelastic impact, both followed
by the same ``window`` of pinned stance under the same torques (the next
step's first torques, legs swapped but in a hop).  Reports the velocity error relative to
the size of the jump, the landing impulse beyond the regular stance force
against the rigid impulse Λ, and whether the foot stays on the ground
(no rebound: it never rises 0.1 mm off the floor) for ``hold`` seconds.
"""
from __future__ import annotations

import numpy as np

from .mjcf import Contact, build_model, coordinate_map
from .simulate import Plan, other_foot


REBOUND_HEIGHT = 1e-4   # m: the foot sphere lifting this far off the floor after the landing is a rebound


def landing_check(plan: Plan, contact: Contact | None = None, window: float = 2e-3, hold: float = 0.01) -> dict:
    import mujoco

    from ..models.dynamics import planar_dynamics

    contact = contact or Contact(mu=plan.mu)
    tr, joints = plan.traj, plan.joints
    q = np.array([tr["base_x"][-1], tr["base_z"][-1], tr["base_pitch"][-1]] + [tr[f"q_{j}"][-1] for j in joints])
    v = np.array([tr["v_base_x"][-1], tr["v_base_z"][-1], tr["v_base_pitch"][-1]] + [tr[f"v_{j}"][-1] for j in joints])
    tau = np.array([tr[f"tau_{j}"][0] for j in joints])[plan.reference().perm_odd]
    stance, land = plan.stance_foot, plan.landing_foot
    feet = (stance, plan.other or other_foot(stance))
    dyn = planar_dynamics(plan.urdf, tuple(joints), feet, plan.gravity, plan.armature, plan.springs)   # shared
    nq = dyn.nq
    v_plus, impulse = dyn.impact(q, v, land)
    # rigid: impact, then the pinned stance for the window (RK4)
    y, fint, nsub = np.concatenate([q, v_plus]), np.zeros(2), 200
    h = window / nsub

    def f(yy):
        a, fc = dyn.forward(yy[:nq], yy[nq:], tau, land)
        return np.concatenate([yy[nq:], a]), fc
    for _ in range(nsub):
        k1, f1 = f(y)
        k2, _ = f(y + h / 2 * k1)
        k3, _ = f(y + h / 2 * k2)
        k4, f4 = f(y + h * k3)
        y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        fint += h / 2 * (f1 + f4)
    v_rigid = y[nq:]
    # MuJoCo
    model = build_model(plan.urdf, feet, contact, plan.gravity, armature=plan.joint_armature(),
                        springs=plan.joint_springs())
    cmap = coordinate_map(model, joints)
    data = mujoco.MjData(model)
    data.qpos[cmap.qpos], data.qvel[cmap.qvel] = q, v
    data.ctrl[cmap.actuator] = tau
    gid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, land)
    sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, land)
    dt = model.opt.timestep
    f6, J = np.zeros(6), 0.0
    n_win = max(1, int(round(window / dt)))
    zs, fz_min, v_mj = [], np.inf, None
    for i in range(n_win + int(round(hold / dt))):
        mujoco.mj_step(model, data)
        fz = 0.0
        for c in range(data.ncon):
            con = data.contact[c]
            if gid in (con.geom1, con.geom2):
                mujoco.mj_contactForce(model, data, c, f6)
                fz += (con.frame.reshape(3, 3).T @ f6[:3])[2]
        if i < n_win:
            J += fz * dt
        if i == n_win - 1:
            v_mj = data.qvel[cmap.qvel].copy()
        if i >= n_win:
            fz_min = min(fz_min, fz)
            zs.append(float(data.site_xpos[sid, 2]))
    jump = float(np.linalg.norm(v_plus - v))
    err = float(np.linalg.norm(v_mj - v_rigid))
    imp = J - float(fint[1])
    return {"velocity_jump": jump, "velocity_error": err, "velocity_error_rel": err / jump if jump else float("nan"),
            "impulse_Ns": imp, "impulse_rigid_Ns": float(impulse[1]),
            "impulse_rel_error": imp / float(impulse[1]) - 1 if impulse[1] else float("nan"),
            "min_normal_force_after_N": float(fz_min), "foot_height_range_after_m": float(max(zs) - min(zs)),
            "max_foot_height_after_m": float(max(zs)), "rebound": bool(max(zs) > REBOUND_HEIGHT),
            "window_s": window, "hold_s": hold}
