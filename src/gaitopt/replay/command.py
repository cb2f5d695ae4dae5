"""``gaitopt replay DIR``: replay a solved gait in MuJoCo and say whether it runs the plan.

Library entry point: :func:`replay_dir` (returns the dict written to
DIR/replay.json).  Exit codes of the command: 0 the replay follows the plan (every check of
:mod:`.verdict` passes: every step run, the settled step time, speed, posture, energy per
metre, tracking, friction, slip, torque saturation and joint limits within their tolerances
of the plan, and the rigid model's multipliers inside the unit circle); 1 it left the plan
(the reasons name what left it); 2 bad input (no solution in DIR, an unconverged or
unverified one without ``--force``, a robot that cannot be exported to MuJoCo, options out of
range).
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..errors import ConfigError

REPLAY_FILE = "replay.json"


def write_json_atomic(path: Path, data: dict) -> Path:
    """Write JSON whole or not at all (gaitopt.fileio: a temporary file beside it, then os.replace)."""
    from ..fileio import write_text
    from ..results.io import json_text

    return write_text(path, json_text(data))


def _trace(plan, ref, result, steps_shown: int = 2, every: int = 20) -> dict:
    """Planned against simulated joint angles and ground force over the last
    ``steps_shown`` steps (downsampled), for the report."""
    log, td = result.log, result.touchdowns
    done = len(td) - 1
    if done < 1:
        return {}
    a = max(0, done - steps_shown)
    sl = slice(td[a][2], td[done][2], every)
    t = log["t"][sl]
    p = log["p"][sl]
    rows = ref.at_phases(p)
    flight = plan.in_flight(ref, p)
    fsum = log["f"][sl].sum(axis=1)
    return {"t": t - t[0], "joints": plan.joints, "q_sim": log["q"][sl, 3:], "q_plan": log["q_ref"][sl],
            "grf_sim": fsum, "grf_plan": np.where(flight[:, None], 0.0, rows[:, -2:]),
            "touchdowns": [td[k][0] - td[a][0] for k in range(a, done + 1)]}


def parse_gains(text: str):
    from .controller import Gains

    try:
        vals = [float(x) for x in text.split(",")]
    except ValueError:
        vals = []
    if len(vals) != 4 or not all(np.isfinite(v) and v >= 0 for v in vals):
        raise ConfigError("--gains", f"got {text!r}; expected 'auto', 'mujoco' or KP_HIP,KP_KNEE,KD_HIP,KD_KNEE (≥ 0)")
    return Gains(*vals)


def parse_placement(text: str | None):
    """``--foot-placement K_Y,K_V`` as (k_y, k_v s) (None: unset)."""
    if text is None:
        return None
    try:
        vals = [float(x) for x in text.split(",")]
    except ValueError:
        vals = []
    if len(vals) != 2 or not all(np.isfinite(v) and 0 <= v <= 100 for v in vals):
        raise ConfigError("--foot-placement", f"got {text!r}; expected K_Y,K_V (two numbers from 0 to 100: "
                          "1,0.3 by default, 0,0 off)")
    return tuple(vals)


def rigid_model_gap(plan) -> str:
    """Why the rigid model's step map (Floquet analysis, landing check) does not cover ``plan``
    ('' when it does): it pins one point foot in one stance a step, so neither a flat foot, nor a
    phase on both feet, nor a skip's second stance."""
    if plan.sole is not None:
        return "models point feet (this solution has flat feet, robot.sole)"
    if plan.double_support:
        return "models single support (this walk begins in double support)"
    if plan.hop_time is not None:
        return "models one stance a step (this skip lands its stance foot again within the step)"
    return ""


def replay_dir(directory, steps: int = 20, video: str | None = None, force: bool = False, gains="auto",
               contact=None, floquet_h: float = 5e-4, write: bool = True, log=print, fps: float = 30.0,
               push=None, angle_noise: float = 0.0, control_rate: float | None = None,
               latency: float = 0.0, export_mjcf=None, export_controller=None, margins: bool = False,
               mujoco_multipliers: bool = False, foot_placement: tuple | None = None) -> dict:
    """Replay DIR's solution; returns (and writes to DIR/replay.json) the report."""
    from ..views.data import load_run
    from .controller import GAIN_SET, Gains
    from .floquet import floquet
    from .mjcf import Contact, build_model
    from .simulate import Plan, other_foot, replay

    run = load_run(directory)
    for name, col in run.traj.items():          # a plan with gaps is no reference to track (--force or not)
        if name.startswith("cop_x_"):           # a flat foot's centre of pressure: NaN where it bears nothing
            continue
        if col.dtype.kind == "f" and not np.all(np.isfinite(col)):
            row = int(np.flatnonzero(~np.isfinite(col))[0]) + 2
            raise ConfigError("DIR", f"{str(run.directory / 'trajectory.csv')!r} has a non-finite value in column "
                              f"{name!r}, row {row}: the replay needs the whole plan")
    sol = run.solution
    good = bool(sol.get("success")) and bool(sol.get("verified"))
    if not good and not force:
        why = "did not converge" if not sol.get("success") else \
            f"is not verified (failed: {', '.join(sol.get('failed_checks', [])) or '?'})"
        raise ConfigError("DIR", f"the solution in {str(run.directory)!r} {why}; replay it anyway with --force")
    if not good:
        log(f"warning: replaying a solution that {'did not converge' if not sol.get('success') else 'is not verified'}"
            " (--force)")
    if run.three_d:     # the floating base: floating_command.py (no Floquet analysis, fewer options)
        from .floating_command import refuse_unsupported, replay_3d_dir

        refuse_unsupported(dict(push=push, angle_noise=angle_noise, control_rate=control_rate, latency=latency,
                                margins=margins, mujoco_multipliers=mujoco_multipliers,
                                export_controller=export_controller, gains=gains))
        return replay_3d_dir(run, steps, video, gains, contact, fps, export_mjcf, write, force and not good, log,
                             foot_placement)
    if foot_placement is not None:
        raise ConfigError("--foot-placement", "is for 3-D solutions (robot.base = \"floating\"); a planar robot "
                          "has no lateral motion to balance")
    plan = Plan.from_run(run)
    contact = contact or Contact(mu=plan.mu)
    # fail fast (exit 2) if the robot cannot be exported
    build_model(plan.urdf, (plan.stance_foot, plan.other or other_foot(plan.stance_foot)), contact, plan.gravity,
                sole=plan.sole)
    from .controller import gain_scale, scaled_gain_set
    from .mjcf import mass_and_leg_length

    mass, leg = mass_and_leg_length(plan.urdf, (plan.stance_foot, plan.other or other_foot(plan.stance_foot)))
    scale = gain_scale(mass, leg)
    auto = isinstance(gains, str) and gains in ("auto", "mujoco")
    gain_set = scaled_gain_set(scale, GAIN_SET) if auto else \
        (gains if isinstance(gains, Gains) else parse_gains(gains),)
    from .landing import landing_check

    uncovered = rigid_model_gap(plan)
    if uncovered:       # no rigid step map: the middle gain set (the study's recipe), no stability claim
        if gains == "mujoco" or mujoco_multipliers or margins:
            raise ConfigError("--gains mujoco" if gains == "mujoco" else
                              "--mujoco-multipliers" if mujoco_multipliers else "--margins",
                              f"needs the rigid model's fixed point, which {uncovered}; replay without it")
        land = None
        fl = {"computed": False, "why": uncovered, "closed_loop": [], "chosen": 0, "stabilised": None}
        if len(gain_set) > 1:       # each set replayed in MuJoCo: the one the verdict judges best
            from .verdict import verdict as judge

            tried = []
            for g in gain_set:
                mt = replay(plan, steps, g, contact).metrics
                jt = judge(plan, mt, None)
                tried.append({"label": g.label(), "gains": g.__dict__, "passed": jt["passed"],
                              "failed_checks": [c["name"] for c in jt["checks"] if not c["passed"]],
                              "steps_completed": mt["steps_completed"], "fell": mt["fell"],
                              "joint_rms_error_rad": mt["joint_rms_error_rad"]})
            fl["chosen"] = min(range(len(tried)), key=lambda i: (not tried[i]["passed"], tried[i]["fell"],
                                                                len(tried[i]["failed_checks"]),
                                                                np.nan_to_num(tried[i]["joint_rms_error_rad"],
                                                                              nan=np.inf)))
            fl["mujoco_choice"] = tried
    else:
        land = landing_check(plan, contact)
        fl = floquet(plan, gain_set, h=floquet_h)
    k = fl["chosen"]
    mj_all = None
    if gains == "mujoco":       # the gain set's step maps measured in MuJoCo; the smallest spectral radius
        from .poincare import mujoco_multipliers as measure

        log(f"choosing the gains on MuJoCo's step map ({len(gain_set)} sets, about 30 s each) ...")
        mj_all = [measure(plan, g, contact, replay(plan, steps, g, contact)) for g in gain_set]
        at = [i for i, r in enumerate(mj_all) if r.get("at_fixed_point")]
        if at:
            k = min(at, key=lambda i: mj_all[i]["spectral_radius"])
    chosen = gain_set[k]
    res = replay(plan, steps, chosen, contact, video=video, fps=fps, push=push, angle_noise=angle_noise,
                 control_rate=control_rate, latency=latency)
    m = res.metrics
    mj = None
    if mj_all is not None:
        mj = mj_all[k]
    elif mujoco_multipliers:
        from .poincare import mujoco_multipliers as measure

        log("measuring the step-to-step map in MuJoCo (about 300 one-step runs) ...")
        mj = measure(plan, chosen, contact, res)
    from .verdict import verdict

    judged = verdict(plan, m, fl["closed_loop"][k]["spectral_radius"] if fl["closed_loop"] else None, mujoco=mj)
    out = {
        "format": "gaitopt-replay/1",
        "directory": str(run.directory),
        "forced": bool(force and not good),
        "plan": {"step_length_m": plan.S, "step_period_s": plan.T, "speed_m_s": plan.S / plan.T,
                 "alpha": plan.alpha, "mu": plan.mu, "energy_per_metre_J_m": plan.energy_per_metre_plan(),
                 "max_friction_ratio": plan.friction_use_plan(),
                 "joint_limits_rad": {j: list(lim) for j, lim in zip(plan.joints, plan.joint_limits)},
                 "torque_limits_N_m": {j: float(t) for j, t in zip(plan.joints, plan.tau_limit)}},
        "gains_mode": gains if auto else "given",
        "gain_scale": {"scale": scale, "total_mass_kg": mass, "leg_length_m": leg,
                       "applied": auto and abs(scale - 1) > 1e-9},
        "gains": chosen.__dict__,
        "passed": judged["passed"],
        "verdict": judged["verdict"],
        "reasons": judged["reasons"],
        "checks": judged["checks"],
        "tolerances": judged["tolerances"],
        "stabilised": fl["stabilised"],
        "ran_all_steps": (not m["fell"]) and (not m["stalled"]) and m["steps_completed"] >= steps,
        "metrics": m,
        "floquet": fl,
        "landing_check": land,
        "trace": _trace(plan, plan.reference(), res),
    }
    if mj is not None:
        out["floquet_mujoco"] = mj
    if mj_all is not None:
        out["floquet_mujoco_all"] = mj_all
    if margins:
        from .margins import margins as find_margins

        log("finding the robustness margins by bisection (one replay per try) ...")
        out["margins"] = find_margins(plan, steps, chosen, contact, res, log=log)
    feet = (plan.stance_foot, plan.other or other_foot(plan.stance_foot))
    if export_mjcf:
        from ..fileio import write_text
        from .mjcf import mjcf

        write_text(Path(export_mjcf), mjcf(plan.urdf, feet, contact, plan.gravity,
                                           torque_limits=dict(zip(plan.joints, plan.tau_limit)),
                                           armature=plan.joint_armature(), springs=plan.joint_springs(),
                                           sole=plan.sole))
        out["exported_mjcf"] = str(export_mjcf)
    if export_controller:
        from .export import write_controller

        write_controller(export_controller, plan, chosen)
        out["exported_controller"] = str(export_controller)
    if write:
        write_json_atomic(run.directory / REPLAY_FILE, out)
    return out


def summary_lines(rep: dict) -> list[str]:
    if rep.get("base") == "floating":
        from .floating_command import summary_lines_3d

        return summary_lines_3d(rep)
    m, fl = rep["metrics"], rep["floquet"]
    e = m.get("energy_per_metre", {})
    lines = [f"replay: {m['steps_completed']} of {m['steps_requested']} steps"
             + (f", FELL ({m['fall_reason']})" if m["fell"] else "")
             + (", STALLED (no touchdown for 3 step periods)" if m.get("stalled") else "")
             + f"; {m['physics_steps']} physics steps in {m['wall_time_s']:.1f} s"
             + (f" (the Python loop: {m.get('physics_loop_why') or '?'})" if m.get("physics_loop") == "python"
                else ""),
             f"gains: {rep['gains_mode']} -> Kp {rep['gains']['kp_hip']:g}/{rep['gains']['kp_knee']:g}, "
             f"Kd {rep['gains']['kd_hip']:g}/{rep['gains']['kd_knee']:g} (hip/knee)"
             + (f"; the set scaled by {rep['gain_scale']['scale']:.3g} for this robot's m l^2"
                if rep.get("gain_scale", {}).get("applied") else "")]
    if "within_step_touchdowns" in m:
        lines.append(f"  a skip: {m['within_step_touchdowns']} landings of the stance foot within the steps (one a "
                     "step, each moving the phase's origin to where the foot landed)")
    for r in fl["closed_loop"]:
        lines.append(f"  Floquet spectral radius {r['spectral_radius']:.4g}  {r['label']}"
                     + ("  <- chosen" if r["gains"] == rep["gains"] else ""))
    if "open_loop" in fl:
        lines.append(f"  Floquet spectral radius {fl['open_loop']['spectral_radius']:.4g}  open loop")
    if fl.get("computed") is False:
        lines.append(f"  no Floquet analysis: the rigid model {fl['why']}; stability unjudged")
        for r in fl.get("mujoco_choice", []):
            lines.append(f"  MuJoCo, {r['label']}: {r['steps_completed']} steps, "
                         + ("fell" if r["fell"] else "follows the plan" if r["passed"] else
                            f"{len(r['failed_checks'])} checks failed")
                         + ("  <- chosen" if r["gains"] == rep["gains"] else ""))
    if m.get("settled_steps", 0):
        lines.append(f"settled (steps {m['settled_from_step']}-{m['steps_completed']}): speed "
                     f"{m['settled_speed_m_s']:.4g} m/s (plan {rep['plan']['speed_m_s']:.4g}), step time "
                     f"{m['settled_step_time_s']:.4g} s (plan {rep['plan']['step_period_s']:.4g})")
        cyc = {1: "a one-step cycle", 2: "a two-step cycle (limping)"}.get(m.get("cycle_steps"), "no regular cycle")
        lines.append(f"  settled on {cyc}; settled step times within {1e3 * m['settled_step_time_range_s']:.3g} ms")
        lines.append(f"joint RMS tracking error {m['joint_rms_error_rad'] * 1e3:.3g} mrad; torque clipped "
                     f"{m['torque_clipping_time_s']:.3g} s ({100 * m['torque_clipping_fraction']:.2g} % of the time)")
        for k, v in e.items():
            lines.append(f"  {k:14s} {v['sim_J_per_m']:8.4g} J/m  (plan {v['plan_J_per_m']:.4g}, "
                         f"{100 * (v['ratio'] - 1):+.2f} %)")
        lines.append(f"ground force RMS error vs plan {m['grf_rms_error_x_N']:.3g} N (x), "
                     f"{m['grf_rms_error_z_N']:.3g} N"
                     f" (z); landing impulse {m['landing_impulse_excess_Ns']:.4g} N s (plan "
                     f"{m['landing_impulse_plan_Ns']:.4g})")
        lines.append(f"largest friction ratio {m['max_friction_ratio']:.3g} (mu {m['mu']:g}); largest foot slip "
                     f"{m['max_foot_slip_m'] * 1e3:.3g} mm")
    lc = rep.get("landing_check")
    if lc:
        lines.append(f"landing vs the rigid impact map: velocity error {100 * lc['velocity_error_rel']:.2g} % of the "
                     f"jump, impulse {lc['impulse_Ns']:.4g} N s (rigid {lc['impulse_rigid_Ns']:.4g}, "
                     f"{100 * lc['impulse_rel_error']:+.2g} %), {'REBOUND' if lc['rebound'] else 'no rebound'}")
    if m.get("settled_steps", 0):
        lines.append(f"torso pitch RMS error vs plan {1e3 * m['pitch_rms_error_rad']:.3g} mrad (largest "
                     f"{1e3 * m['pitch_max_error_rad']:.3g}); torque at the drive's limit "
                     f"{100 * m['torque_clipping_fraction_settled']:.2g} % of the settled time")
    lines.append(f"joints past their URDF range in MuJoCo: {1e3 * m.get('joint_limit_excess_rad', 0.0):.3g} mrad "
                 "at most")
    mj = rep.get("floquet_mujoco")
    if mj:
        chosen = next((r for r in fl["closed_loop"] if r["gains"] == rep["gains"]), {})
        lines.append(f"step-to-step map measured in MuJoCo: spectral radius {mj['spectral_radius']:.3g} "
                     + (f"({mj['spectral_radius_range'][0]:.3g}-{mj['spectral_radius_range'][1]:.3g} over "
                        f"{mj['fits']} fits; rigid model {chosen.get('spectral_radius', float('nan')):.3g})"
                        if "spectral_radius_range" in mj else f"({mj.get('error', '')})")
                     + ("" if mj.get("at_fixed_point", True) else
                        f"; NOT at a fixed point (residual {mj['fixed_point_residual']:.3g}): no period-one orbit "
                        "found near the replay's landings"))
    for r in rep.get("floquet_mujoco_all") or []:
        lines.append(f"  MuJoCo's step map, {r['label']}: "
                     + (f"spectral radius {r['spectral_radius']:.3g} ({r['spectral_radius_range'][0]:.3g}-"
                        f"{r['spectral_radius_range'][1]:.3g})" if "spectral_radius_range" in r else r.get("error", ""))
                     + ("" if r.get("at_fixed_point", False) else ", no fixed point found")
                     + ("  <- chosen" if r["gains"] == rep["gains"] else ""))
    mg = rep.get("margins")
    if mg and mg.get("error"):
        lines.append(f"margins: {mg['error']}")
    if mg and "push" in mg and mg["push"]:
        lines.append(f"margins: largest push survived over the phases of step {mg['push_step'] + 1} for "
                     f"{mg['push_duration_s']:g} s: {mg['push_forward_N']:.0f} N forward, "
                     f"{mg['push_backward_N']:.0f} N backward; lowest friction coefficient "
                     + (f"{mg['lowest_mu']:.3g}" if mg.get("lowest_mu") is not None else "none (fails at its own μ)"))
    if rep.get("passed"):
        lines.append(f"verdict: {rep['verdict']} (every check within its tolerance: docs/replay.md)")
    else:
        lines.append(f"verdict: LEFT THE PLAN ({len(rep['reasons'])} of {len(rep['checks'])} checks failed)")
        lines += [f"  - {r}" for r in rep["reasons"]]
    return lines


def cmd_replay(args) -> int:
    from .mjcf import Contact

    if args.video:
        if not str(args.video).lower().endswith((".mp4", ".gif")):
            raise ConfigError("--video", f"got {args.video!r}; must end in .mp4 or .gif")
        os.environ.setdefault("MUJOCO_GL", "egl")
        if not args.fps > 0:
            raise ConfigError("--fps", f"got {args.fps}; must be positive")
        from ..fileio import check_writable_dir

        check_writable_dir(Path(args.video).resolve().parent, "--video")
        Path(args.video).resolve().parent.mkdir(parents=True, exist_ok=True)
    gains = args.gains if args.gains in ("auto", "mujoco") else parse_gains(args.gains)
    from ..views.data import load_run
    mu = args.mu
    if mu is None:
        try:
            mu = float(load_run(args.dir).solution["config"]["constraints"]["mu"])
        except (KeyError, TypeError, ValueError):
            mu = 0.8
    contact = Contact(timestep=args.timestep, timeconst=args.solref[0], dampratio=args.solref[1],
                      solimp=tuple(args.solimp), impratio=args.impratio, cone=args.cone,
                      foot_radius=args.foot_radius, mu=mu)
    contact.validate()
    push = None
    if args.push:
        try:
            push = tuple(float(x) for x in args.push.split(","))
        except ValueError:
            push = ()
        if len(push) != 3 or not (push[0] >= 0 and push[1] > 0 and np.isfinite(push[2])):
            raise ConfigError("--push", f"got {args.push!r}; expected T0,DURATION,FORCE (s, s, N)")
        period = _step_period(args.dir)
        if period is not None and not push[0] < args.steps * period:
            raise ConfigError("--push", f"starts at {push[0]:g} s, after the {args.steps} steps of the replay end "
                              f"({args.steps} × {period:g} s = {args.steps * period:g} s); push within the run")
    if not (np.isfinite(args.angle_noise) and args.angle_noise >= 0):
        raise ConfigError("--angle-noise", f"got {args.angle_noise}; must be >= 0 rad")
    from .simulate import control_steps

    control_steps(args.control_rate, args.latency, args.timestep)     # bad rates: exit 2 before any work
    from .export import check_export_path

    if args.export_mjcf:
        check_export_path(args.export_mjcf, "--export-mjcf", (".xml",))
    if args.export_controller:
        check_export_path(args.export_controller, "--export-controller", (".json", ".csv"))
    rep = replay_dir(args.dir, steps=args.steps, video=args.video, force=args.force, gains=gains, contact=contact,
                     fps=args.fps, push=push, angle_noise=args.angle_noise, control_rate=args.control_rate,
                     latency=args.latency, export_mjcf=args.export_mjcf, export_controller=args.export_controller,
                     margins=args.margins, mujoco_multipliers=args.mujoco_multipliers,
                     foot_placement=parse_placement(args.foot_placement))
    for line in summary_lines(rep):
        print(line)
    print(f"wrote {Path(args.dir) / REPLAY_FILE}"
          + "".join(f", {f}" for f in (args.video, args.export_mjcf, args.export_controller) if f))
    return 0 if rep["passed"] else 1


def _step_period(directory) -> float | None:
    """The solution's step period (s), or None when DIR has none (replay_dir says why)."""
    from ..views.data import load_run

    try:
        return float(load_run(directory).step_period)
    except (ConfigError, KeyError, TypeError, ValueError, OSError):
        return None


def register(sub) -> None:
    """Add ``replay`` to the ``gaitopt`` subparsers (options bounded like the views')."""
    from ..cliargs import positive_float, positive_int

    p = sub.add_parser(
        "replay", help="replay a solved gait in MuJoCo with a phase-based tracking controller; Floquet stability",
        description="Build a MuJoCo model from DIR/robot.urdf (stiff, overdamped point-foot contact), start "
        "from the solution's initial state and drive it with feedforward torques plus joint PD on a reference "
        "indexed by the phase (base x minus stance-foot x; legs swap at the actual touchdown, but in a hop; a "
        "skip's hop within the step moves the phase's origin). Before that, "
        "linearise the closed-loop step-to-step map of gaitopt's rigid model and report its Floquet "
        "multipliers; with --gains auto the gains with the smallest spectral radius are used. Writes "
        "DIR/replay.json (gaitopt report includes it).",
        epilog="Exit codes: 0 the replay follows the plan (every step run; settled step time, speed, posture, "
        "energy per metre, tracking, friction, slip, torque saturation and joint limits within their tolerances; "
        "the rigid model's multipliers inside the unit circle), 1 it left the plan (the reasons say what left it), "
        "2 bad input.")
    p.add_argument("dir", metavar="DIR", help="output directory of `gaitopt solve`")
    p.add_argument("--steps", type=positive_int("--steps", 1000), default=20, help="steps to run (default: 20)")
    p.add_argument("--video", metavar="FILE", help="also render FILE.mp4 or FILE.gif offscreen (MUJOCO_GL=egl "
                   "unless set), camera following the robot")
    p.add_argument("--fps", type=positive_float("--fps", 1, 120),
                   default=30.0, help="video frames per second of simulated time (default: 30)")
    p.add_argument("--force", action="store_true", help="replay an unconverged or unverified solution")
    p.add_argument("--gains", default="auto", help="'auto' (default: the smallest Floquet spectral radius among "
                   "Kp 600/300, 1500/600, 3000/1500 N m/rad with Kd 24/12, 60/25, 120/60 N m s/rad, hip/knee, for "
                   "the Table I robot; scaled by m l^2 / (60 kg 0.36 m^2) for another robot), 'mujoco' (the same "
                   "sets, chosen on the step map measured in MuJoCo: about 30 s a set) or "
                   "KP_HIP,KP_KNEE,KD_HIP,KD_KNEE")
    p.add_argument("--timestep", type=positive_float("--timestep", 1e-6, 1e-2),
                   default=1e-4, help="physics time step in s (default: 1e-4)")
    p.add_argument("--solref", type=positive_float("--solref", 1e-6, 100),
                   nargs=2, default=(2e-4, 4.0), metavar=("TIMECONST", "DAMPRATIO"),
                   help="contact stiffness as a time constant in s and damping ratio (default: 2e-4 4; a "
                   "damping ratio of 1 makes the foot bounce)")
    p.add_argument("--solimp", type=positive_float("--solimp", 1e-9, 1),
                   nargs=3, default=(0.99, 0.999, 1e-4), metavar=("D0", "DWIDTH", "WIDTH"),
                   help="contact impedance (default: 0.99 0.999 1e-4)")
    p.add_argument("--impratio", type=positive_float("--impratio", 1, 1000),
                   default=10.0, help="frictional to normal impedance ratio (default: 10)")
    p.add_argument("--cone", choices=["elliptic", "pyramidal"], default="elliptic", help="friction cone (default: "
                   "elliptic)")
    p.add_argument("--foot-radius", type=positive_float("--foot-radius", 1e-5, 0.1),
                   default=0.002, help="radius of the foot spheres in m (default: 0.002)")
    p.add_argument("--mu", type=positive_float("--mu", 1e-3, 10),
                   default=None, help="friction coefficient (default: the solution's mu)")
    p.add_argument("--push", metavar="T0,DURATION,FORCE", help="push the torso horizontally with FORCE N from T0 s "
                   "for DURATION s (e.g. 3,0.1,100; negative pushes backward)")
    p.add_argument("--control-rate", type=positive_float("--control-rate", 1e-3, 1e9), default=None, metavar="HZ",
                   help="compute the torque at HZ and hold it between updates (zero-order hold; default: every "
                   "physics step; at most the physics rate 1/--timestep)")
    p.add_argument("--latency", type=positive_float("--latency", 0, 1), default=0.0, metavar="S",
                   help="apply each torque command S seconds after the state it was computed from (default: 0)")
    p.add_argument("--mujoco-multipliers", action="store_true", help="also measure the closed-loop step-to-step "
                   "map in MuJoCo itself (least-squares fits over perturbed one-step runs; about 20 s) and report "
                   "its multipliers beside the rigid model's")
    p.add_argument("--margins", action="store_true", help="also find the largest survivable push forward and "
                   "backward over the phases of a step, and the lowest friction coefficient, by bisection (a "
                   "replay per try: about a minute)")
    p.add_argument("--export-mjcf", metavar="FILE.xml", help="also write the MuJoCo model the replay runs (MJCF)")
    p.add_argument("--export-controller", metavar="FILE", help="also write the controller the replay runs: the "
                   "phase-indexed reference table and the chosen gains, as FILE.json or FILE.csv")
    p.add_argument("--foot-placement", metavar="K_Y,K_V", default=None,
                   help="3-D solutions: the lateral foot placement's gains, the swing foot moved sideways by "
                   "K_Y times the base's lateral offset from the plan plus K_V s times its lateral speed's "
                   "(default: 1,0.3; 0,0 off)")
    p.add_argument("--angle-noise", type=positive_float("--angle-noise", 0, 1), default=0.0, metavar="RAD",
                   help="standard deviation of the noise on the joint angles the controller measures (default: 0)")
    p.set_defaults(func=cmd_replay)
