"""Verification figures of the actuator, take-off, posture and touchdown constraints
(:mod:`gaitopt.transcription.actuation`); their checks are rows of :mod:`.checks`.

- torque jumps at lift-off and at landing (the landing one through the leg swap K);
- the largest |dτ/dt| relative to its limit (on the dense samples: the control is
  linear on each interval, so finite differences are exact);
- the take-off ramp: how long before lift-off the normal force last stood at 1 m g
  (or half its stance peak, if lower), and how far it rises above the bounded-rate
  line r·m g·(t_liftoff − t);
- the base pitch range and its violation;
- the landing foot's velocity just before impact (forward, downward);
- the drives (config.Drive), on the dense samples: the largest |terminal voltage| / supply
  over the joints whose drive sets a ``voltage``, the largest |current| / peak current over
  those with a ``peak_current``, and per joint with a ``continuous_current`` its RMS current
  over a stride (this step and the next, legs swapped by K: the joint's current over a whole
  gait cycle) / the continuous current, reported only (the NLP does not bound it, and a
  winding heats over minutes, not a stride).

Read from the solution's own arrays (``raw``) and the dense samples verify() computes.
"""
from __future__ import annotations

import numpy as np

from ..transcription.actuation import drive_current, terminal_voltage, torque_rate_limits


def takeoff_ramp_duration(t: np.ndarray, fz: np.ndarray, mg: float) -> float:
    """Time from the last instant the normal force is at least min(m g, half its
    peak) to the end of the samples (lift-off)."""
    level = min(mg, 0.5 * float(np.max(fz)))
    above = np.flatnonzero(fz >= level)
    return float(t[-1] - t[above[-1]]) if above.size else 0.0


def drive_figures(problem, samples: list[dict]) -> dict[str, float]:
    """The drives' figures (module docstring) from the dense samples of every phase."""
    drives = problem.joint_drives
    nb = problem.nb
    tau = np.hstack([smp["tau"] for smp in samples])
    om = np.hstack([smp["v"][nb:] for smp in samples])
    out: dict[str, float] = {}
    volt = [abs(terminal_voltage(d, tau[i], om[i])).max() / d.voltage
            for i, d in enumerate(drives) if d.voltage is not None]
    if volt:
        out["max_voltage_ratio"] = float(max(volt))
    cur = [abs(drive_current(d, tau[i], om[i])).max() / d.peak_current
           for i, d in enumerate(drives) if d.peak_current is not None]
    if cur:
        out["max_current_ratio"] = float(max(cur))
    Kj = problem.K[nb:, nb:]
    T = problem.config.gait.step_period
    for i, d in enumerate(drives):
        if d.continuous_current is None:
            continue
        # ∫ i² over this step and the next (the next step's torques and speeds are Kj's of these)
        sq = sum(float(np.trapezoid(drive_current(d, (K @ smp["tau"])[i], (K @ smp["v"][nb:])[i]) ** 2, smp["t"]))
                 for smp in samples for K in (np.eye(len(drives)), Kj))
        out[f"rms_current_ratio_{problem.joints[i]}"] = float(np.sqrt(sq / (2 * T)) / d.continuous_current)
    return out


def figures(problem, raw: dict, samples: list[dict]) -> dict[str, float]:
    cfg = problem.config
    c = cfg.constraints
    dyn = problem.dyn
    nb = problem.nb
    phases = problem.phases
    mg = dyn.total_mass * dyn.gravity
    out: dict[str, float] = {}

    first, final = raw[phases[0].name], raw[phases[-1].name]
    jumps = [float(np.max(np.abs(raw[b.name]["tau"][:, 0] - raw[a.name]["tau"][:, -1])))
             for a, b in zip(phases, phases[1:])]
    if jumps:
        out["liftoff_torque_jump_Nm"] = max(jumps)
    Kj = problem.K[nb:, nb:]
    out["landing_torque_jump_Nm"] = float(np.max(np.abs(Kj @ final["tau"][:, -1] - first["tau"][:, 0])))

    rates = []
    for smp in samples:
        dt = np.diff(smp["t"])
        keep = dt > 0
        rates.append(np.abs(np.diff(smp["tau"], axis=1)[:, keep]) / dt[keep])
    rate = np.max(np.hstack(rates), axis=1)
    out["peak_torque_rate_Nm_s"] = float(np.max(rate))
    lim = torque_rate_limits(problem)
    if np.isfinite(lim).any():
        on = np.isfinite(lim)
        out["max_torque_rate_ratio"] = float(np.max(rate[on] / lim[on]))

    nd = problem.dyn.contact_dim                 # rows per contact: (x, z), in 3-D (x, y, z)
    gone = [(ip, j) for ip, ph in enumerate(phases) for j, foot in enumerate(ph.contacts)
            if foot in problem.schedule.released_after(ip)]
    for ip, j in gone:                             # the normal force of each contact released at lift-off
        smp = samples[ip]
        t, fz = smp["t"], sum(smp["f"][nd * j + r] for r in problem.dyn.layout.normal)   # the normal force
        out["takeoff_ramp_s"] = takeoff_ramp_duration(t, fz, mg)
        if c.takeoff_ramp and c.unilateral:
            line = c.max_normal_force_rate * (t[-1] - t)
            out["takeoff_ramp_excess_mg"] = float(np.max(fz / mg - line))

    if "pitch" in problem.base.coordinates:
        k = problem.base.coordinates.index("pitch")
        pitch = np.concatenate([smp["q"][k] for smp in samples])
        out["min_pitch_rad"] = float(pitch.min())
        out["max_pitch_rad"] = float(pitch.max())
        if c.pitch_limits:
            out["pitch_limit_violation_rad"] = float(max(c.pitch_min - pitch.min(), pitch.max() - c.pitch_max, 0.0))

    qT, vT = final["q"][:, -1], final["v"][:, -1]
    v_foot = np.asarray(dyn.point_jac[problem.schedule.landing](qT), float) @ vT
    out["touchdown_forward_velocity_m_s"] = float(v_foot[0])
    out["touchdown_down_speed_m_s"] = float(-v_foot[-1])
    out.update(drive_figures(problem, samples))
    return out
