"""The replay's verdict: did MuJoCo run the plan?

A replay passes when every check below passes; each failed check gives a reason naming what left
the plan.  The settled figures are over the second half of the steps run (simulate.py).

========================  ==========================================================================
check                     passes when
========================  ==========================================================================
steps                     every requested step ran: no fall (torso or knee on the ground, base low,
                          torso pitched out of the plan's range), no stall
cycle                     the settled steps repeat step after step (a one-step cycle, as planned)
step time                 settled step time within ``STEP_TIME_TOL`` of the plan's
speed                     settled speed within ``SPEED_TOL`` of the plan's
posture                   torso pitch RMS error against the plan at the same phase ≤ ``PITCH_RMS_TOL``
energy                    positive work, electrical and battery (where the solution has it) energy per
                          metre within ``ENERGY_TOL`` of the plan's
joint tracking            joint RMS error against the reference ≤ ``JOINT_RMS_TOL``
friction                  largest friction ratio in contact ≤ μ of the replay's contact
slip                      largest stance-foot slip ≤ ``SLIP_TOL``
torque saturation         torque clipped at the drive's limit for at most ``CLIP_TOL`` of the settled time
joint limits (plan)       the plan's joint angles within the URDF's ranges (to ``PLAN_LIMIT_TOL``, the
                          solve's own verification tolerance)
joint limits (replay)     MuJoCo's joint angles within the URDF's ranges (to ``LIMIT_TOL``)
stability (rigid model)   the chosen gains' Floquet multipliers of the rigid model inside the unit circle
stability (MuJoCo)        where measured (``--mujoco-multipliers``, ``--gains mujoco``): MuJoCo's step map
                          has a fixed point and every fit's spectral radius is below 1
========================  ==========================================================================
"""
from __future__ import annotations

import math

STEP_TIME_TOL = 0.05     # relative
SPEED_TOL = 0.05         # relative
ENERGY_TOL = 0.05        # relative, each of positive work, electrical, battery
PITCH_RMS_TOL = 0.05     # rad
JOINT_RMS_TOL = 0.010    # rad
SLIP_TOL = 5e-3          # m
CLIP_TOL = 0.01          # fraction of the settled time
LIMIT_TOL = 0.01         # rad past a joint's range in MuJoCo (its limits are soft constraints)
PLAN_LIMIT_TOL = 0.01    # rad past a joint's range in the plan (the solve's own verification tolerance)
JUDGED_ENERGIES = ("positive-work", "electrical", "battery")

TOLERANCES = {"step_time_rel": STEP_TIME_TOL, "speed_rel": SPEED_TOL, "energy_rel": ENERGY_TOL,
              "pitch_rms_rad": PITCH_RMS_TOL, "joint_rms_rad": JOINT_RMS_TOL, "slip_m": SLIP_TOL,
              "torque_clipping_fraction": CLIP_TOL, "joint_limit_rad": LIMIT_TOL,
              "plan_joint_limit_rad": PLAN_LIMIT_TOL}


def _ok(x) -> bool:
    return isinstance(x, (int, float)) and math.isfinite(x)


def checks(plan, m: dict, spectral_radius: float | None, mujoco: dict | None = None) -> list[dict]:
    """Every check: name, passed, the measured value, the plan's, the tolerance and, when it fails,
    the reason."""
    out = []

    def add(name, passed, value, planned, tol, reason):
        out.append({"name": name, "passed": bool(passed), "value": value, "plan": planned, "tolerance": tol,
                    "reason": "" if passed else reason})

    done, want = m["steps_completed"], m["steps_requested"]
    ran = not m["fell"] and not m["stalled"] and done >= want
    why = (f"fell in step {done + 1} of {want} ({m['fall_reason']})" if m["fell"] else
           f"stalled in step {done + 1} of {want} (no touchdown for 3 step periods)" if m["stalled"] else
           f"ran {done} of {want} steps")
    add("steps", ran, done, want, None, why)
    settled = m.get("settled_steps", 0) >= 2
    na = "the settled figures are not measured (fewer than 3 steps ran)"
    cyc = m.get("cycle_steps")
    add("cycle", settled and cyc == 1, cyc, 1, None,
        na if not settled else {2: "the settled steps alternate (a two-step limp), the plan repeats every step"}
        .get(cyc, "the settled steps do not repeat (no regular cycle)"))

    def rel(name, key, planned, tol, what, unit):
        v = m.get(key, float("nan"))
        good = settled and _ok(v) and abs(v / planned - 1) <= tol
        add(name, good, v, planned, tol, na if not settled else
            f"{what} {v:.4g} {unit}, {100 * (v / planned - 1):+.1f} % of the plan's {planned:.4g} "
            f"(tolerance ±{100 * tol:g} %)")
    rel("step time", "settled_step_time_s", plan.T, STEP_TIME_TOL, "settled step time", "s")
    rel("speed", "settled_speed_m_s", plan.S / plan.T, SPEED_TOL, "settled speed", "m/s")
    v = m.get("pitch_rms_error_rad", float("nan"))
    add("posture", settled and _ok(v) and v <= PITCH_RMS_TOL, v, 0.0, PITCH_RMS_TOL,
        na if not settled else f"torso pitch off the plan by {1e3 * v:.3g} mrad RMS (tolerance "
        f"{1e3 * PITCH_RMS_TOL:g} mrad)")
    for k in JUDGED_ENERGIES:
        e = m.get("energy_per_metre", {}).get(k)
        if e is None and k == "battery":
            continue
        r = e["ratio"] if e else float("nan")
        add(f"energy: {k}", settled and _ok(r) and abs(r - 1) <= ENERGY_TOL, e["sim_J_per_m"] if e else None,
            e["plan_J_per_m"] if e else None, ENERGY_TOL,
            na if not settled or e is None else
            f"{k} energy {e['sim_J_per_m']:.4g} J/m, {100 * (r - 1):+.1f} % of the plan's {e['plan_J_per_m']:.4g} "
            f"(tolerance ±{100 * ENERGY_TOL:g} %)")
    v = m.get("joint_rms_error_rad", float("nan"))
    add("joint tracking", settled and _ok(v) and v <= JOINT_RMS_TOL, v, 0.0, JOINT_RMS_TOL,
        na if not settled else f"joint RMS tracking error {1e3 * v:.3g} mrad (tolerance {1e3 * JOINT_RMS_TOL:g} mrad)")
    v, mu = m.get("max_friction_ratio", float("nan")), float(m.get("contact", {}).get("mu", plan.mu))
    add("friction", settled and _ok(v) and v <= mu + 1e-6, v, m.get("max_friction_ratio_plan"), mu,
        na if not settled else f"friction ratio {v:.3g} above μ = {mu:g}")
    v = m.get("max_foot_slip_m", float("nan"))
    add("slip", settled and _ok(v) and v <= SLIP_TOL, v, 0.0, SLIP_TOL,
        na if not settled else f"stance foot slipped {1e3 * v:.3g} mm (tolerance {1e3 * SLIP_TOL:g} mm)")
    v = m.get("torque_clipping_fraction_settled", float("nan"))
    add("torque saturation", settled and _ok(v) and v <= CLIP_TOL, v, 0.0, CLIP_TOL,
        na if not settled else f"torque at the drive's limit {100 * v:.3g} % of the settled time (tolerance "
        f"{100 * CLIP_TOL:g} %)")
    past, where = plan.joint_range_violation()
    add("joint limits (plan)", past <= PLAN_LIMIT_TOL, past, 0.0, PLAN_LIMIT_TOL, f"the plan's {where}")
    v = m.get("joint_limit_excess_rad", 0.0)
    add("joint limits (replay)", v <= LIMIT_TOL, v, 0.0, LIMIT_TOL,
        f"a joint pressed {1e3 * v:.3g} mrad past its limit in MuJoCo")
    if spectral_radius is not None:
        add("stability (rigid model)", _ok(spectral_radius) and spectral_radius < 1, spectral_radius, None, 1.0,
            f"the rigid model's spectral radius {spectral_radius:.4g} ≥ 1 with the chosen gains: not stabilised "
            "by phase-based PD")
    if mujoco is not None:
        rng = mujoco.get("spectral_radius_range")
        add("stability (MuJoCo)", bool(mujoco.get("stable")), mujoco.get("spectral_radius"), None, 1.0,
            f"MuJoCo's step map: {mujoco['error']}" if mujoco.get("error") else
            f"MuJoCo's step map has no fixed point near the replay's landings (residual "
            f"{mujoco['fixed_point_residual']:.3g})" if not mujoco.get("at_fixed_point") else
            f"MuJoCo's step map: spectral radius {mujoco['spectral_radius']:.3g} ({rng[0]:.3g}–{rng[1]:.3g} over "
            f"its fits), not every fit inside the unit circle")
    return out


def verdict(plan, m: dict, spectral_radius: float | None, mujoco: dict | None = None) -> dict:
    """``{"passed", "verdict" (one line), "reasons", "checks", "tolerances"}``; ``mujoco``, the
    step map measured in MuJoCo (poincare.py) where it was, adds its stability as a check."""
    cs = checks(plan, m, spectral_radius, mujoco)
    reasons = list(dict.fromkeys(c["reason"] for c in cs if not c["passed"]))     # each once, in order
    line = ("follows the plan" if not reasons else "left the plan: " + reasons[0]
            + (f" (and {len(reasons) - 1} more)" if len(reasons) > 1 else ""))
    return {"passed": not reasons, "verdict": line, "reasons": reasons, "checks": cs, "tolerances": TOLERANCES}


ROLL_TOL = 0.05          # rad: the base's largest |roll| in MuJoCo beyond the plan's (3-D)


def checks_3d(plan, m: dict) -> list[dict]:
    """The checks of a 3-D replay (floating_replay.py): steps, step time, speed, energy per metre,
    joint tracking, roll, torque saturation and joint limits, as in the plane.  No rigid-model
    stability, posture (pitch), friction or slip check is made in 3-D (floating_command.py)."""
    out = []

    def add(name, passed, value, planned, tol, reason):
        out.append({"name": name, "passed": bool(passed), "value": value, "plan": planned, "tolerance": tol,
                    "reason": "" if passed else reason})

    done, want = m["steps_completed"], m["steps_requested"]
    ran = not m["fell"] and not m["stalled"] and done >= want
    add("steps", ran, done, want, None,
        f"fell in step {done + 1} of {want} ({m['fall_reason']})" if m["fell"] else
        f"stalled in step {done + 1} of {want} (no touchdown for 3 step periods)" if m["stalled"] else
        f"ran {done} of {want} steps")
    settled = m.get("settled_steps", 0) >= 2
    na = "the settled figures are not measured (fewer than 3 steps ran)"
    for name, key, planned, tol, unit in (("step time", "settled_step_time_s", plan.T, STEP_TIME_TOL, "s"),
                                          ("speed", "settled_speed_m_s", plan.S / plan.T, SPEED_TOL, "m/s")):
        v = m.get(key, float("nan"))
        add(name, settled and _ok(v) and abs(v / planned - 1) <= tol, v, planned, tol, na if not settled else
            f"settled {name} {v:.4g} {unit}, {100 * (v / planned - 1):+.1f} % of the plan's {planned:.4g} "
            f"(tolerance ±{100 * tol:g} %)")
    for k in JUDGED_ENERGIES:
        e = m.get("energy_per_metre", {}).get(k)
        if e is None and k == "battery":
            continue
        r = e["ratio"] if e else float("nan")
        add(f"energy: {k}", settled and _ok(r) and abs(r - 1) <= ENERGY_TOL, e["sim_J_per_m"] if e else None,
            e["plan_J_per_m"] if e else None, ENERGY_TOL, na if not settled or e is None else
            f"{k} energy {e['sim_J_per_m']:.4g} J/m, {100 * (r - 1):+.1f} % of the plan's {e['plan_J_per_m']:.4g} "
            f"(tolerance ±{100 * ENERGY_TOL:g} %)")
    v = m.get("joint_rms_error_rad", float("nan"))
    add("joint tracking", settled and _ok(v) and v <= JOINT_RMS_TOL, v, 0.0, JOINT_RMS_TOL,
        na if not settled else f"joint RMS tracking error {1e3 * v:.3g} mrad (tolerance {1e3 * JOINT_RMS_TOL:g} mrad)")
    v, planned = m.get("max_abs_roll_rad", float("nan")), m.get("max_abs_roll_plan_rad", 0.0)
    add("roll", _ok(v) and v <= planned + ROLL_TOL, v, planned, ROLL_TOL,
        f"base roll reached {v:.3g} rad against the plan's {planned:.3g} rad (tolerance +{ROLL_TOL:g} rad)")
    v = m.get("torque_clipping_fraction_settled", float("nan"))
    add("torque saturation", settled and _ok(v) and v <= CLIP_TOL, v, 0.0, CLIP_TOL,
        na if not settled else f"torque at the drive's limit {100 * v:.3g} % of the settled time (tolerance "
        f"{100 * CLIP_TOL:g} %)")
    past, where = plan.joint_range_violation()
    add("joint limits (plan)", past <= PLAN_LIMIT_TOL, past, 0.0, PLAN_LIMIT_TOL, f"the plan's {where}")
    v = m.get("joint_limit_excess_rad", 0.0)
    add("joint limits (replay)", v <= LIMIT_TOL, v, 0.0, LIMIT_TOL,
        f"a joint pressed {1e3 * v:.3g} mrad past its limit in MuJoCo")
    return out


def verdict_3d(plan, m: dict) -> dict:
    """:func:`verdict` of a 3-D replay (:func:`checks_3d`)."""
    cs = checks_3d(plan, m)
    reasons = list(dict.fromkeys(c["reason"] for c in cs if not c["passed"]))
    line = ("follows the plan" if not reasons else "left the plan: " + reasons[0]
            + (f" (and {len(reasons) - 1} more)" if len(reasons) > 1 else ""))
    return {"passed": not reasons, "verdict": line, "reasons": reasons, "checks": cs,
            "tolerances": dict(TOLERANCES, roll_rad=ROLL_TOL)}
