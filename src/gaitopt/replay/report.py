"""The replay's section of ``gaitopt report`` (only when DIR/replay.json exists)."""
from __future__ import annotations

import html
import json
from pathlib import Path

import numpy as np

from .command import REPLAY_FILE


def _f(v, fmt="{:.4g}") -> str:
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        return html.escape(fmt.format(v))
    return html.escape(str(v))


def figure(rep: dict):
    """Planned against simulated joint angles and ground force (last two steps)."""
    from ..views import style

    tr = rep.get("trace") or {}
    fig, axes = style.figure(7.2, 5.2, nrows=2)
    if not tr:
        return fig
    t = np.asarray(tr["t"])
    qs, qp = np.asarray(tr["q_sim"]), np.asarray(tr["q_plan"])
    sty = style.joint_styles(tr["joints"])
    for i, j in enumerate(tr["joints"]):
        c = sty[j]["color"]
        axes[0].plot(t, qs[:, i], color=c, lw=1.6, label=f"{j} (MuJoCo)")
        axes[0].plot(t, qp[:, i], color=c, lw=1.0, ls=":", label=f"{j} (plan at the same phase)")
    axes[0].set_ylabel("joint angle [rad]")
    axes[0].legend(fontsize=6.5, ncol=2, loc="best")
    gs, gp = np.asarray(tr["grf_sim"]), np.asarray(tr["grf_plan"])
    axes[1].plot(t, gs[:, 1], color="#333333", lw=1.4, label="F_z (MuJoCo)")
    axes[1].plot(t, gp[:, 1], color="#333333", lw=1.0, ls=":", label="grf_z (plan)")
    axes[1].plot(t, gs[:, 0], color="#b2182b", lw=1.4, label="F_x (MuJoCo)")
    axes[1].plot(t, gp[:, 0], color="#b2182b", lw=1.0, ls=":", label="grf_x (plan)")
    for td in tr.get("touchdowns", []):
        for ax in axes:
            ax.axvline(td, color="#000000", lw=0.6, ls=(0, (6, 2, 1.5, 2)))
    axes[1].set_ylabel("ground force [N]")
    axes[1].set_xlabel("time since the first touchdown shown [s]")
    axes[1].set_ylim(min(-100.0, float(np.min(gp[:, 0])) * 1.3), 1.3 * max(float(np.max(gp[:, 1])), 1.0))
    axes[1].legend(fontsize=7, ncol=2, loc="upper right")
    return fig


def section(directory) -> str:
    """HTML of the replay section, or '' when DIR has no replay.json."""
    path = Path(directory) / REPLAY_FILE
    if not path.is_file():
        return ""
    try:
        rep = json.loads(path.read_text())
        m, fl = rep["metrics"], rep["floquet"]
    except (ValueError, KeyError) as exc:
        return (f"<h2>Replay in MuJoCo</h2><p class='bad'>{html.escape(REPLAY_FILE)} is unreadable "
                f"({html.escape(str(exc))})</p>")
    from ..views import style
    from ..views.report import _img

    ok = bool(rep.get("passed"))
    rows = [("verdict", f"<span class='{'ok' if ok else 'bad'}'>{html.escape(str(rep.get('verdict')))}</span>"),
            ("steps completed", f"{_f(m['steps_completed'])} of {_f(m['steps_requested'])}"
             + (f" (fell: {html.escape(str(m.get('fall_reason')))})" if m.get("fell") else "")
             + (" (stalled: no touchdown for 3 step periods)" if m.get("stalled") else "")),
            ("gains (hip/knee)", html.escape(f"Kp {rep['gains']['kp_hip']:g}/{rep['gains']['kp_knee']:g} N m/rad, "
                                             f"Kd {rep['gains']['kd_hip']:g}/{rep['gains']['kd_knee']:g} N m s/rad "
                                             f"({rep.get('gains_mode')})"))]
    planar = rep.get("base") != "floating"
    if not planar:          # a 3-D replay (floating_command.py): its own figures
        rows.append(("base roll, yaw, lateral position (largest)",
                     f"{_f(m.get('max_abs_roll_rad'))} rad, {_f(m.get('max_abs_yaw_rad'))} rad, "
                     f"{_f(m.get('max_abs_base_y_m'))} m (plan {_f(m.get('max_abs_roll_plan_rad'))} rad, "
                     f"{_f(m.get('max_abs_yaw_plan_rad'))} rad, {_f(m.get('max_abs_base_y_plan_m'))} m)"))
    if m.get("settled_steps") and not planar:
        rows += [("settled speed / step time", f"{_f(m['settled_speed_m_s'])} m/s / {_f(m['settled_step_time_s'])} s "
                  f"(plan {_f(rep['plan']['speed_m_s'])} m/s / {_f(rep['plan']['step_period_s'])} s)"),
                 ("joint RMS tracking error", f"{_f(1e3 * m['joint_rms_error_rad'])} mrad")]
    if m.get("settled_steps") and planar:
        rows += [("settled speed / step time", f"{_f(m['settled_speed_m_s'])} m/s / {_f(m['settled_step_time_s'])} s "
                  f"(plan {_f(rep['plan']['speed_m_s'])} m/s / {_f(rep['plan']['step_period_s'])} s)"),
                 ("settled cycle", html.escape({1: "one step", 2: "two steps (limping)"}.get(m.get("cycle_steps"),
                                                                                           "none (irregular)"))),
                 ("joint RMS tracking error", f"{_f(1e3 * m['joint_rms_error_rad'])} mrad"),
                 ("torque clipping", f"{_f(m['torque_clipping_time_s'])} s"),
                 ("ground force RMS error (x, z)", f"{_f(m['grf_rms_error_x_N'])} N, {_f(m['grf_rms_error_z_N'])} N"),
                 ("landing impulse",
                  f"{_f(m['landing_impulse_excess_Ns'])} N s (plan {_f(m['landing_impulse_plan_Ns'])})"),
                 ("largest friction ratio", f"{_f(m['max_friction_ratio'])} (μ = {_f(m['mu'])})"),
                 ("largest foot slip", f"{_f(1e3 * m['max_foot_slip_m'])} mm")]
        for k, v in m.get("energy_per_metre", {}).items():
            rows.append((f"{html.escape(k)} per metre", f"{_f(v['sim_J_per_m'])} J/m (plan {_f(v['plan_J_per_m'])}, "
                         f"{_f(100 * (v['ratio'] - 1), '{:+.2f}')} %)"))
    if fl.get("computed") is False:
        rows.append(("stability", f"not analysed: the rigid model {html.escape(str(fl.get('why')))}; the gains "
                     "chosen by replays in MuJoCo (" + html.escape("; ".join(
                         f"{r['label']}: {r['steps_completed']} steps, "
                         + ("fell" if r["fell"] else "follows" if r["passed"] else "left the plan")
                         for r in fl.get("mujoco_choice", []))) + ")"))
    lc = rep.get("landing_check")
    if lc:
        rows.append(("landing vs rigid impact map", f"velocity error {_f(100 * lc['velocity_error_rel'], '{:.2g}')} % "
                     f"of the jump, impulse {_f(lc['impulse_Ns'])} N s (rigid {_f(lc['impulse_rigid_Ns'])}), "
                     f"{'rebound' if lc['rebound'] else 'no rebound'}"))
    if m.get("settled_steps") and planar:
        rows.insert(5, ("torso pitch against the plan", f"{_f(1e3 * m['pitch_rms_error_rad'])} mrad RMS, "
                        f"{_f(1e3 * m['pitch_max_error_rad'])} mrad at most"))
    crows = ["<tr><th>check</th><th>passed</th><th>what left the plan</th></tr>"]
    for c in rep.get("checks", []):
        crows.append(f"<tr><td>{html.escape(str(c.get('name')))}</td>"
                     f"<td class='{'ok' if c.get('passed') else 'bad'}'>{'yes' if c.get('passed') else 'no'}</td>"
                     f"<td style='text-align:left'>{html.escape(str(c.get('reason', '')))}</td></tr>")
    checks = "<table id='replay-checks'>" + "".join(crows) + "</table>" if rep.get("checks") else ""
    table = "<table id='replay'>" + "".join(f"<tr><th>{html.escape(k)}</th><td style='text-align:left'>{v}</td></tr>"
                                           for k, v in rows) + "</table>"
    frows = ["<tr><th>controller</th><th>spectral radius</th><th>largest multipliers |λ|</th><th>stable</th></tr>"]
    for r in fl.get("closed_loop", []) + ([fl["open_loop"]] if "open_loop" in fl else []):
        mags = ", ".join(f"{x:.3g}" for x in r.get("multiplier_magnitudes", [])[:4])
        frows.append(f"<tr><td>{html.escape(str(r.get('label')))}</td><td>{_f(r.get('spectral_radius'))}</td>"
                     f"<td>{html.escape(mags)}</td><td>{'yes' if r.get('stable') else 'no'}</td></tr>")
    mj = rep.get("floquet_mujoco")
    if mj:
        mags = ", ".join(f"{x:.3g}" for x in mj.get("multiplier_magnitudes", [])[:4])
        spread = mj.get("spectral_radius_range")
        frows.append(f"<tr><td>{html.escape(str(mj.get('label')))} (measured in MuJoCo)</td>"
                     f"<td>{_f(mj.get('spectral_radius'))}"
                     + (f" ({_f(spread[0], '{:.3g}')}–{_f(spread[1], '{:.3g}')} over {_f(mj.get('fits'))} fits)"
                        if spread else f" ({html.escape(str(mj.get('error', '')))})")
                     + f"</td><td>{html.escape(mags)}</td><td>{'yes' if mj.get('stable') else 'no'}</td></tr>")
    ftable = "<table id='floquet'>" + "".join(frows) + "</table>"
    mg = rep.get("margins") or {}
    mrows = []
    for r in mg.get("push", []):
        mrows.append(f"<tr><td>{html.escape(r['direction'])}</td><td>{_f(r['phase'])}</td>"
                     f"<td>{_f(r['largest_survived_N'], '{:.0f}')}</td>"
                     f"<td>{'–' if r['smallest_failed_N'] is None else _f(r['smallest_failed_N'], '{:.0f}')}</td>"
                     f"<td style='text-align:left'>{html.escape(r.get('failed_because', ''))}</td></tr>")
    mtable = f"<h3>Robustness margins</h3><p>{html.escape(mg['error'])}</p>" if mg.get("error") else ""
    if mrows:
        low = mg.get("lowest_mu")
        mtable = (f"<h3>Robustness margins</h3><p>Pushes of {_f(mg['push_duration_s'])} s on the torso from a phase "
                  f"of step {_f(mg['push_step'] + 1)}, by bisection; lowest friction coefficient that passes: "
                  f"{'none' if low is None else _f(low, '{:.3g}')}.</p><table id='margins'><tr><th>push</th>"
                  "<th>phase</th><th>survived [N]</th><th>failed [N]</th><th>failed because</th></tr>"
                  + "".join(mrows) + "</table>")
    img = _img(style.png_bytes(figure(rep)), "image/png", "replay tracking",
               "MuJoCo against the plan at the same phase: joint angles and ground force, last two steps")
    return "\n".join([
        "<h2>Replay in MuJoCo</h2>",
        f"<p>{html.escape(REPLAY_FILE)}: feedforward plus phase-indexed joint PD in MuJoCo (stiff, overdamped "
        "point-foot contact); settled figures over the second half of the steps.</p>",
        table, "<h3>The verdict's checks</h3>" if checks else "", checks,
        "<h3>Floquet multipliers (step-to-step map: rigid model, and MuJoCo where measured)</h3>",
        f"<p>{html.escape(str(fl.get('section', '')))}</p>", ftable, mtable, img])
