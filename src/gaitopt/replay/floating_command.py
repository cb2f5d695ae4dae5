"""``gaitopt replay DIR`` for a 3-D solution (``robot.base = "floating"``): the replay of
:mod:`.floating_replay` and its verdict (:func:`.verdict.verdict_3d`), written to DIR/replay.json
as the planar replay's is.

What the planar replay adds and this one does not: the Floquet analysis of the rigid model (the
planar model's step map), the landing check against the rigid impact map, the energy, ground
force, friction, slip and pitch figures, and the options built on them (``--gains mujoco``,
``--mujoco-multipliers``, ``--margins``, pushes, noise, a controller rate or latency,
``--export-controller``): each is refused in one line.  ``--gains auto`` replays each gain set
of the planar replay (scaled by m ℓ²) and keeps the one that runs the most steps (then the
smallest joint tracking error).
"""
from __future__ import annotations

from pathlib import Path

from ..errors import ConfigError

UNSUPPORTED = {"push": "--push", "angle_noise": "--angle-noise", "control_rate": "--control-rate",
               "latency": "--latency", "margins": "--margins", "mujoco_multipliers": "--mujoco-multipliers",
               "export_controller": "--export-controller"}
NOT_ANALYSED = ("not analysed in 3-D: the Floquet analysis linearises the planar rigid model's step map; "
                "the 3-D replay is judged on the steps it runs")


def refuse_unsupported(options: dict) -> None:
    """ConfigError naming the first option the 3-D replay does not have."""
    for key, flag in UNSUPPORTED.items():
        v = options.get(key)
        if v not in (None, False, 0, 0.0):
            raise ConfigError(flag, "is not available for a 3-D solution (robot.base = \"floating\"); the 3-D "
                              "replay runs the plan with its feedback and counts the steps (docs/replay.md)")
    if options.get("gains") == "mujoco":
        raise ConfigError("--gains", "'mujoco' measures the planar step map; for a 3-D solution use 'auto' or "
                          "KP_HIP,KP_KNEE,KD_HIP,KD_KNEE")


def replay_3d_dir(run, steps: int, video, gains, contact, fps: float, export_mjcf, write: bool, force_note: bool,
                  log, placement=None) -> dict:
    """Replay the 3-D solution of ``run``; the report (written to DIR/replay.json with ``write``)."""
    from .command import REPLAY_FILE, write_json_atomic
    from .controller import GAIN_SET, Gains, gain_scale, scaled_gain_set
    from .floating_replay import PLACEMENT, replay_3d
    from .mjcf import Contact, build_model, mass_and_leg_length, mjcf
    from .simulate import Plan, other_foot
    from .verdict import verdict_3d

    plan = Plan.from_run(run, three_d=True)
    placement = PLACEMENT if placement is None else tuple(placement)
    contact = contact or Contact(mu=plan.mu)
    feet = (plan.stance_foot, plan.other or other_foot(plan.stance_foot))
    build_model(plan.urdf, feet, contact, plan.gravity, floating=True)     # fail fast (exit 2)
    mass, leg = mass_and_leg_length(plan.urdf, feet)
    scale = gain_scale(mass, leg)
    auto = isinstance(gains, str) and gains == "auto"
    if auto:
        tried = [(g, replay_3d(plan, steps, g, contact, placement=placement)) for g in scaled_gain_set(scale, GAIN_SET)]
        chosen, res = max(tried, key=lambda gr: (gr[1].metrics["steps_completed"],
                                                 -_finite(gr[1].metrics.get("joint_rms_error_rad"))))
        if video:                      # the chosen set again, filmed (the same run: MuJoCo is deterministic)
            res = replay_3d(plan, steps, chosen, contact, video=video, fps=fps, placement=placement)
    else:
        from .command import parse_gains

        chosen = gains if isinstance(gains, Gains) else parse_gains(gains)
        tried = []
        res = replay_3d(plan, steps, chosen, contact, video=video, fps=fps, placement=placement)
    m = res.metrics
    judged = verdict_3d(plan, m)
    out = {
        "format": "gaitopt-replay/1",
        "directory": str(run.directory),
        "forced": bool(force_note),
        "base": "floating",
        "plan": {"step_length_m": plan.S, "step_period_s": plan.T, "speed_m_s": plan.S / plan.T,
                 "alpha": plan.alpha, "mu": plan.mu, "step_width_m": run.solution.get("step_width_m"),
                 "joint_limits_rad": {j: list(lim) for j, lim in zip(plan.joints, plan.joint_limits)},
                 "torque_limits_N_m": {j: float(t) for j, t in zip(plan.joints, plan.tau_limit)}},
        "gains_mode": "auto" if auto else "given",
        "gain_scale": {"scale": scale, "total_mass_kg": mass, "leg_length_m": leg, "applied": auto},
        "gains": chosen.__dict__,
        "gains_tried": [{"gains": g.__dict__, "label": g.label(), "steps_completed": r.metrics["steps_completed"],
                         "fall_reason": r.metrics["fall_reason"]} for g, r in tried],
        "passed": judged["passed"],
        "verdict": judged["verdict"],
        "reasons": judged["reasons"],
        "checks": judged["checks"],
        "tolerances": judged["tolerances"],
        "stabilised": None,
        "ran_all_steps": (not m["fell"]) and (not m["stalled"]) and m["steps_completed"] >= steps,
        "metrics": m,
        "floquet": {"closed_loop": [], "section": NOT_ANALYSED},
        "trace": {},
    }
    if export_mjcf:
        from ..fileio import write_text

        write_text(Path(export_mjcf), mjcf(plan.urdf, feet, contact, plan.gravity,
                                           torque_limits=dict(zip(plan.joints, plan.tau_limit)),
                                           armature=plan.joint_armature(), springs=plan.joint_springs(),
                                           floating=True))
        out["exported_mjcf"] = str(export_mjcf)
    if write:
        write_json_atomic(run.directory / REPLAY_FILE, out)
    return out


def _finite(x) -> float:
    return float(x) if isinstance(x, (int, float)) and x == x else float("inf")


def summary_lines_3d(rep: dict) -> list[str]:
    m = rep["metrics"]
    lines = [f"replay (3-D): {m['steps_completed']} of {m['steps_requested']} steps"
             + (f", FELL ({m['fall_reason']})" if m["fell"] else "")
             + (", STALLED (no touchdown for 3 step periods)" if m.get("stalled") else "")
             + f"; {m['physics_steps']} physics steps in {m['wall_time_s']:.1f} s",
             f"gains: {rep['gains_mode']} -> Kp {rep['gains']['kp_hip']:g}/{rep['gains']['kp_knee']:g}, "
             f"Kd {rep['gains']['kd_hip']:g}/{rep['gains']['kd_knee']:g} (hip/knee); lateral foot placement "
             + (f"k_y {fp['k_y']:g}, k_v {fp['k_v_s']:g} s" if (fp := m.get("foot_placement")) and any(fp.values())
                else "off")]
    for t in rep.get("gains_tried", []):
        lines.append(f"  {t['label']}: {t['steps_completed']} steps"
                     + (f" ({t['fall_reason']})" if t["fall_reason"] else ""))
    lines.append(f"base roll up to {m['max_abs_roll_rad']:.3g} rad (plan {m['max_abs_roll_plan_rad']:.3g}), yaw "
                 f"{m['max_abs_yaw_rad']:.3g} rad (plan {m['max_abs_yaw_plan_rad']:.3g}), lateral position "
                 f"{m['max_abs_base_y_m']:.3g} m (plan {m['max_abs_base_y_plan_m']:.3g})")
    if m.get("settled_steps", 0):
        lines.append(f"settled (steps {m['settled_from_step']}-{m['steps_completed']}): speed "
                     f"{m['settled_speed_m_s']:.4g} m/s (plan {rep['plan']['speed_m_s']:.4g}), step time "
                     f"{m['settled_step_time_s']:.4g} s (plan {rep['plan']['step_period_s']:.4g}); joint RMS "
                     f"tracking error {m['joint_rms_error_rad'] * 1e3:.3g} mrad")
    for k, v in m.get("energy_per_metre", {}).items():
        lines.append(f"  {k:14s} {v['sim_J_per_m']:8.4g} J/m  (plan {v['plan_J_per_m']:.4g}, "
                     f"{100 * (v['ratio'] - 1):+.2f} %)")
    lines.append(f"Floquet multipliers: {NOT_ANALYSED}")
    if rep.get("passed"):
        lines.append(f"verdict: {rep['verdict']} (every check within its tolerance: docs/replay.md)")
    else:
        lines.append(f"verdict: LEFT THE PLAN ({len(rep['reasons'])} of {len(rep['checks'])} checks failed)")
        lines += [f"  - {r}" for r in rep["reasons"]]
    return lines
