"""Replay a 3-D solution (``robot.base = "floating"``) in MuJoCo, step after step.

The model is :func:`.mjcf.build_model` with a free joint on the root body; the initial state is
the solution's first row: the base origin's position, its orientation (the quaternion of
``trajectory.csv``), its linear velocity in world and its angular velocity in the base frame
(MuJoCo's free-joint velocity), ω = Rᵀ E(φ) φ̇ from the Euler rates (models/floating.py).

The controller is the planar replay's (:class:`.controller.Controller`): the solution's
feedforward torques of every joint (the abduction joints included) plus joint PD on the
reference indexed by the phase p = base x − stance-foot x, the legs swapped at the actual
touchdown.  On odd steps each joint follows its mirror joint's reference with the leg swap's
sign (−1 for a joint not about the pitch axis: abduction, rotation, ankle roll).

A point-footed robot has no actuator about its stance foot's contact point: its roll about the
foot is unstable and the joint PD alone does not hold it (Bolt's run falls over sideways in its
seventh step).  **Lateral foot placement** (Raibert's, sideways) balances it: the swing foot's
lateral target moves by

    Δy = k_y (y − y_ref(p)) + k_v (ẏ − ẏ_ref(p)),

y the base's lateral position from the stance foot and y_ref, ẏ_ref the plan's at the same phase
(mirrored on odd steps), through the swing leg's non-pitch joint that moves the foot most
sideways (Δq = Δy / ∂y_foot/∂q from MuJoCo's site Jacobian, at most ``MAX_SHIFT``), added to
its reference.  ``placement = (k_y, k_v)``: (1, 0.3 s) by default (``PLACEMENT``), (0, 0) off.

A fall ends the run: a non-foot segment end below ``FALL_HEIGHT``, the base below
``BASE_FRACTION`` of its planned lowest height, the base tilted (roll or pitch) more than
``TILT_TOL`` outside the plan's range, or no touchdown for ``STALL_STEPS`` step periods.
"""
from __future__ import annotations

import time as _time
from dataclasses import dataclass, field

import numpy as np

from ..errors import ConfigError
from .controller import GAIN_SET, Controller, Gains
from .mjcf import FREE_JOINT, Contact, build_model
from .simulate import BASE_FRACTION, FALL_HEIGHT, MIN_STEP_FRACTION, STALL_STEPS, Plan, _at_foot, _Video, other_foot

PLACEMENT = (1.0, 0.3)    # (k_y, k_v s): the lateral foot placement's gains (module docstring)
MAX_SHIFT = 0.3           # rad: the largest change of the swing leg's abduction reference (foot placement)
TILT_TOL = 0.5            # rad: roll or pitch this far outside the plan's range: fallen
FELL_BASE = f"base below {BASE_FRACTION:g} of its planned lowest height"
FELL_SEGMENT = "a link other than a foot on the ground"
FELL_ROLL = f"base rolled more than {TILT_TOL:g} rad outside the plan's range"
FELL_PITCH = f"base pitched more than {TILT_TOL:g} rad outside the plan's range"
EULER = ("roll", "pitch", "yaw")


def mirror_signs(urdf: str, joints) -> np.ndarray:
    """+1 for a joint about the pitch axis, −1 for the others (the leg swap's sign)."""
    from ..problem.robot import pitch_joints

    pitch = set(pitch_joints(urdf, joints))
    return np.array([1.0 if j in pitch else -1.0 for j in joints])


def euler_rate_map(pitch: float, yaw: float) -> np.ndarray:
    """E with ω (world) = E [roll˙, pitch˙, yaw˙] (models/floating.py's, in numbers)."""
    cp, sp, cy, sy = np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
    return np.array([[cy * cp, -sy, 0.0], [sy * cp, cy, 0.0], [-sp, 0.0, 1.0]])


def rotation(roll: float, pitch: float, yaw: float) -> np.ndarray:
    cr, sr, cp, sp, cy, sy = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def euler_of_quaternion(w: float, x: float, y: float, z: float) -> tuple[float, float, float]:
    """Z-Y-X Euler angles (roll, pitch, yaw) of a unit quaternion (R = R_z R_y R_x)."""
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return float(roll), float(pitch), float(yaw)


def initial_free_state(traj: dict, row: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(qpos[0:7], qvel[0:6]) of the free joint at ``row`` of a 3-D trajectory."""
    r, p, y = (float(traj[f"base_{a}"][row]) for a in EULER)
    rates = np.array([float(traj[f"v_base_{a}"][row]) for a in EULER])
    pos = [float(traj[f"base_{a}"][row]) for a in ("x", "y", "z")]
    quat = [float(traj[c][row]) for c in ("base_qw", "base_qx", "base_qy", "base_qz")]
    lin = [float(traj[f"v_base_{a}"][row]) for a in ("x", "y", "z")]
    omega_body = rotation(r, p, y).T @ euler_rate_map(p, y) @ rates
    return np.array(pos + quat), np.concatenate([lin, omega_body])


@dataclass
class FloatingReplay:
    metrics: dict
    log: dict = field(repr=False)
    touchdowns: list = field(repr=False)


def replay_3d(plan: Plan, steps: int = 20, gains: Gains = GAIN_SET[1], contact: Contact | None = None,
              video: str | None = None, fps: float = 30.0, placement=None) -> FloatingReplay:
    """Run ``steps`` steps of the 3-D ``plan`` (or until a fall) and measure them."""
    import mujoco

    contact = contact or Contact(mu=plan.mu)
    feet = (plan.stance_foot, plan.other or other_foot(plan.stance_foot))
    model = build_model(plan.urdf, feet, contact, plan.gravity, torque_limits=dict(zip(plan.joints, plan.tau_limit)),
                        armature=plan.joint_armature(), springs=plan.joint_springs(), floating=True)
    n = len(plan.joints)
    jid = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in plan.joints]
    if min(jid) < 0 or model.nq != 7 + n or model.nv != 6 + n:
        raise ConfigError("robot.urdf", f"the MuJoCo model has nq = {model.nq}, nv = {model.nv}; expected "
                          f"{7 + n} and {6 + n} (a free base and the solution's joints)")
    if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, FREE_JOINT) != 0:
        raise ConfigError("robot.urdf", "the MuJoCo model's first joint is not the free base")
    qa = np.array([model.jnt_qposadr[j] for j in jid])
    va = np.array([model.jnt_dofadr[j] for j in jid])
    aa = np.array([mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, j) for j in plan.joints])
    data = mujoco.MjData(model)
    tr = plan.traj
    data.qpos[:7], data.qvel[:6] = initial_free_state(tr)
    data.qpos[qa] = [float(tr[f"q_{j}"][0]) for j in plan.joints]
    data.qvel[va] = [float(tr[f"v_{j}"][0]) for j in plan.joints]
    mujoco.mj_forward(model, data)

    ref = plan.reference()
    ctrl = Controller(ref, gains, plan.tau_limit, "phase", envelope=plan.drive_envelope)
    sign = mirror_signs(plan.urdf, plan.joints)
    odd_tab = ctrl._tabs[1].copy()            # the odd steps' columns with the leg swap's signs
    for blk in range(3):                      # q_ref, v_ref, τ_ff
        odd_tab[:, blk * n:(blk + 1) * n] *= sign
    ctrl._tabs = (ctrl._tabs[0], odd_tab)

    site = {f: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f) for f in feet}
    foot_body = [model.site_bodyid[site[f]] for f in feet]
    seg_sites = np.array([s for s in range(model.nsite)
                          if mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_SITE, s) not in feet
                          and not _at_foot(model, s, foot_body)], dtype=int)
    base_low = BASE_FRACTION * float(np.min(tr["base_z"]))
    roll_plan = np.abs(np.asarray(tr["base_roll"], float)).max()     # the mirrored steps roll the other way
    pitch_lo, pitch_hi = float(np.min(tr["base_pitch"])) - TILT_TOL, float(np.max(tr["base_pitch"])) + TILT_TOL
    min_step, T = MIN_STEP_FRACTION * plan.T, plan.T
    dt = model.opt.timestep
    nmax = int((steps * plan.T * 2.0 + 1.0) / dt) + 2
    keys = ("t", "base", "q", "w", "w_next", "q_ref", "tau", "raw", "p")
    L = {"t": np.empty(nmax), "base": np.empty((nmax, 6)), "q": np.empty((nmax, n)), "q_ref": np.empty((nmax, n)),
         "w": np.empty((nmax, n)), "w_next": np.empty((nmax, n)),
         "tau": np.empty((nmax, n)), "raw": np.empty((nmax, n)), "p": np.empty(nmax)}
    qc, vc = np.zeros(3 + n), np.zeros(3 + n)     # the controller's layout: [x, ·, ·, joints]
    odd, k, i = False, 0, 0
    stance_x = float(data.site_xpos[site[feet[0]], 0])
    swing_site = site[feet[1]]
    t_step0 = 0.0
    touchdowns = [(0.0, float(data.qpos[0]), 0)]
    fell, why, stalled = False, "", False
    zmin_plan = float(np.min(tr["base_z"]))
    vid = _Video(model, video, fps, azimuth=135.0, elevation=-15.0, distance=5.0 * zmin_plan,
                 look_z=0.5 * zmin_plan) if video else None
    # lateral foot placement: the plan's lateral position and speed by phase (the reference's rows)
    rows = np.concatenate([[True], np.diff(np.asarray(tr["t"], float)) > 0])
    xp = ref.x_plan
    yp, vyp = (np.asarray(tr[c], float)[rows] for c in ("base_y", "v_base_y"))
    kp_arr = ctrl._kp_s
    k_y, k_v = PLACEMENT if placement is None else placement
    jac = np.zeros((3, model.nv))
    stance_y = float(data.site_xpos[site[feet[0]], 1])
    lateral = np.flatnonzero(sign < 0)
    wall0 = _time.perf_counter()
    while i < nmax - 1:
        t = data.time
        qc[0], vc[0] = data.qpos[0], data.qvel[0]
        qc[3:], vc[3:] = data.qpos[qa], data.qvel[va]
        p = qc[0] - stance_x
        tau, raw, q_ref = ctrl.torque(qc, vc, p, t - t_step0, odd)
        data.ctrl[aa] = tau
        if (k_y or k_v) and len(lateral):
            side = -1.0 if odd else 1.0        # the mirrored steps' lateral motion is the plan's negated
            e = (k_y * (data.qpos[1] - stance_y - side * np.interp(p, xp, yp))
                 + k_v * (data.qvel[1] - side * np.interp(p, xp, vyp)))
            mujoco.mj_jacSite(model, data, jac, None, swing_site)
            jy = jac[1, va[lateral]]
            c = int(np.argmax(np.abs(jy)))
            dq = float(np.clip(e / jy[c], -MAX_SHIFT, MAX_SHIFT))
            raw = raw.copy()
            raw[lateral[c]] += kp_arr[lateral[c]] * dq
            q_ref = q_ref.copy()
            q_ref[lateral[c]] += dq
            lo, hi = ctrl.limits(vc[3:])
            tau = np.minimum(np.maximum(raw, lo), hi)
            data.ctrl[aa] = tau
        w, x, y, z = data.qpos[3:7]
        L["t"][i], L["p"][i], L["q"][i], L["q_ref"][i], L["tau"][i], L["raw"][i] = t, p, qc[3:], q_ref, tau, raw
        L["base"][i, :3] = data.qpos[:3]
        L["base"][i, 3:] = euler_of_quaternion(w, x, y, z)
        if vid:
            vid.maybe(data, t)
        L["w"][i] = vc[3:]
        mujoco.mj_step(model, data)
        L["w_next"][i] = data.qvel[va]
        i += 1
        if data.site_xpos[swing_site, 2] <= 0.0 and (data.qpos[0] - stance_x) > ref.p_mid \
                and L["t"][i - 1] - t_step0 >= min_step:
            k += 1
            odd = not odd
            stance_x = float(data.site_xpos[swing_site, 0])
            stance_y = float(data.site_xpos[swing_site, 1])
            swing_site = site[feet[0]] if swing_site == site[feet[1]] else site[feet[1]]
            t_step0 = float(L["t"][i - 1])
            touchdowns.append((t_step0, float(L["base"][i - 1, 0]), i - 1))
            if k >= steps:
                break
        if i % 10 == 0:
            if data.time - t_step0 > STALL_STEPS * T:
                stalled = True
                break
            zb = data.qpos[2]
            roll, pitch, _ = L["base"][i - 1, 3:]
            zmin = data.site_xpos[seg_sites, 2].min() if len(seg_sites) else np.inf
            if zmin < FALL_HEIGHT or zb < base_low or not np.isfinite(zb):
                fell, why = True, FELL_BASE if zb < base_low else FELL_SEGMENT
                break
            if abs(roll) > roll_plan + TILT_TOL:
                fell, why = True, FELL_ROLL
                break
            if not pitch_lo <= pitch <= pitch_hi:
                fell, why = True, FELL_PITCH
                break
    wall = _time.perf_counter() - wall0
    if vid:
        vid.write()
    log = {key: L[key][:i] for key in keys}
    log["clip"] = np.any(log["raw"] != log["tau"], axis=1)
    m = metrics(plan, log, touchdowns, dt)
    m.update(steps_requested=steps, steps_completed=len(touchdowns) - 1, fell=fell, fall_reason=why,
             stalled=stalled, physics_steps=i, wall_time_s=wall, physics_loop="python",
             simulated_time_s=float(data.time), controller="phase", gains=gains.__dict__,
             foot_placement={"k_y": float(k_y), "k_v_s": float(k_v)},
             contact=dict(contact.__dict__, solimp=list(contact.solimp)), video=str(video) if video else None,
             base="floating")
    return FloatingReplay(m, log, touchdowns)


def metrics(plan: Plan, log: dict, touchdowns: list, dt: float) -> dict:
    """The run's figures: over the whole run the base's roll, yaw and lateral excursion against
    the plan's and the torque clipping; over the settled steps (the second half of those run,
    at least two) the speed, step time, joint tracking and energy per metre (as the planar
    replay's: the held torque times the mean joint speed over each physics step)."""
    from ..costs import all_costs
    from .simulate import ENERGIES

    tr = plan.traj
    nan = float("nan")
    done = len(touchdowns) - 1
    base = log["base"]
    out = {"settled_steps": 0,
           "max_abs_roll_rad": float(np.max(np.abs(base[:, 3]))) if len(base) else nan,
           "max_abs_roll_plan_rad": float(np.max(np.abs(np.asarray(tr["base_roll"], float)))),
           "max_abs_yaw_rad": float(np.max(np.abs(base[:, 5]))) if len(base) else nan,
           "max_abs_yaw_plan_rad": float(np.max(np.abs(np.asarray(tr["base_yaw"], float)))),
           "max_abs_base_y_m": float(np.max(np.abs(base[:, 1]))) if len(base) else nan,
           "max_abs_base_y_plan_m": float(np.max(np.abs(np.asarray(tr["base_y"], float)))),
           "torque_clipping_fraction": float(np.mean(log["clip"])) if len(log["clip"]) else nan,
           "step_times_s": [float(s) for s in np.diff([td[0] for td in touchdowns])]}
    past = 0.0
    if plan.joint_limits and len(log["q"]):
        lo, hi = np.array(plan.joint_limits, float).T
        past = float(max(0.0, np.max(lo - log["q"]), np.max(log["q"] - hi)))
    out["joint_limit_excess_rad"] = past
    if done < 2:
        out.update(settled_speed_m_s=nan, settled_step_time_s=nan, joint_rms_error_rad=nan,
                   torque_clipping_fraction_settled=nan, energy_per_metre={})
        return out
    a = done // 2
    (ta, xa, ia), (tb, xb, ib) = touchdowns[a], touchdowns[done]
    sl = slice(ia, ib)
    out.update(settled_steps=done - a, settled_from_step=a, settled_speed_m_s=(xb - xa) / (tb - ta),
               settled_step_time_s=(tb - ta) / (done - a),
               joint_rms_error_rad=float(np.sqrt(np.mean((log["q"][sl] - log["q_ref"][sl]) ** 2))),
               torque_clipping_fraction_settled=float(np.mean(log["clip"][sl])))
    tau, om = log["tau"][sl].T, 0.5 * (log["w"][sl] + log["w_next"][sl]).T
    costs = all_costs(plan.joule, plan.regeneration, plan.losses)
    e = {}
    for name, planned in plan.energy_per_metre_plan().items():
        if name not in ENERGIES or (name == "battery" and len(plan.losses) != len(plan.joints)):
            continue
        sim = float(np.sum(costs[name].integrand(tau, om)) * dt / (xb - xa))
        e[name] = {"sim_J_per_m": sim, "plan_J_per_m": planned, "ratio": sim / planned if planned else nan}
    out["energy_per_metre"] = e
    return out
