"""Replay: the default gait, the 2 m/s gait and the paper preset in MuJoCo, with the Floquet
multipliers of every gain set, what the simulation did with each, and the time a replay takes.

    .venv/bin/python bench/run.py --only replay [--repeats N] [--quick]
"""
from __future__ import annotations

import dataclasses
import statistics
import tempfile
import time
from pathlib import Path

from common import log, spread, table

STEPS = 20

TITLE = "Replay in MuJoCo"
ABOUT = f"""
Each gait is solved with the default settings, then replayed for {STEPS} steps in MuJoCo under
phase-based PD control (`gaitopt.replay`): the verdict against the plan (`replay/verdict.py`), the
gains chosen by the Floquet analysis of the rigid model (the spectral radius of the closed loop's
step-to-step map; below 1 is stable) and what MuJoCo did with them, the energy per metre in the
simulation against the plan, and the same for every gain set. The time of a replay with the chosen
gains (physics, controller and logging) is a median; the Floquet analysis (three gain sets and the
open loop) runs once.
""".strip()
QUICK = "the default gait only"


def cases(quick: bool) -> dict:
    from gaitopt import config as C

    base = C.Config()
    out = {"default (1 m/s)": base,
           "2 m/s (S 0.8 m, T 0.4 s)": dataclasses.replace(base, gait=dataclasses.replace(base.gait, step_length=0.8,
                                                                                         step_period=0.4)),
           "paper preset": C.preset("paper")}
    return dict(list(out.items())[:1]) if quick else out


def run(repeats: int = 3, quick: bool = False) -> str:
    import mujoco

    import gaitopt
    from gaitopt.replay.controller import GAIN_SET, Gains
    from gaitopt.replay.floquet import floquet
    from gaitopt.replay.simulate import Plan, replay
    from gaitopt.replay.verdict import verdict
    from gaitopt.views.data import load_run

    rows, per_gain, times = [], [], []
    with tempfile.TemporaryDirectory(prefix="gaitopt-bench-replay-") as tmp:
        for n, (name, cfg) in enumerate(cases(quick).items()):
            d = Path(tmp) / f"case{n}"
            gaitopt.write_outputs(gaitopt.solve(cfg), d)
            plan = Plan.from_run(load_run(d))
            t0 = time.perf_counter()
            fl = floquet(plan)
            t_fl = time.perf_counter() - t0
            chosen = Gains(**fl["chosen_gains"])
            mj = {}
            for g, r in zip(GAIN_SET, fl["closed_loop"]):
                m = replay(plan, STEPS, g).metrics
                mj[g] = m
                cyc = {1: "one-step cycle", 2: "two-step cycle (limp)"}.get(m.get("cycle_steps"), "no regular cycle")
                per_gain.append([name, g.label(), f"{r['spectral_radius']:.3g}", m["steps_completed"],
                                 "fell" if m["fell"] else "stalled" if m["stalled"] else f"ran, {cyc}",
                                 f"{1e3 * m['joint_rms_error_rad']:.3g}" if m.get("settled_steps") else "–"])
            m = mj[chosen]
            # the gain sets' replays above were the untimed first run
            walls = [replay(plan, STEPS, chosen).metrics["wall_time_s"] for _ in range(repeats)]
            times.append([name, m["physics_steps"], f"{statistics.median(walls):.2f}", spread(walls),
                          f"{1e6 * statistics.median(walls) / m['physics_steps']:.0f}", f"{t_fl:.1f}"])
            e = m.get("energy_per_metre", {})

            def ratio(k, e=e):
                return (f"{e[k]['sim_J_per_m']:.1f} / {e[k]['plan_J_per_m']:.1f} ({100 * (e[k]['ratio'] - 1):+.1f} %)"
                        if k in e else "–")
            judged = verdict(plan, m, fl["closed_loop"][fl["chosen"]]["spectral_radius"])
            rows.append([name, "follows the plan" if judged["passed"] else f"left the plan: {judged['reasons'][0]}",
                         chosen.label(), f"{fl['closed_loop'][fl['chosen']]['spectral_radius']:.3g}",
                         f"{fl['open_loop']['spectral_radius']:.3g}",
                         f"{m['steps_completed']} of {STEPS}"
                         f"{' (fell)' if m['fell'] else ' (stalled)' if m['stalled'] else ''}",
                         f"{m.get('settled_speed_m_s', float('nan')):.3g}",
                         f"{m.get('settled_step_time_s', float('nan')):.3g}",
                         ratio("positive-work"), ratio("electrical"), ratio("net-work"),
                         f"{1e3 * m.get('joint_rms_error_rad', float('nan')):.3g}",
                         f"{m.get('max_friction_ratio', float('nan')):.3g}",
                         f"{1e3 * m.get('max_foot_slip_m', float('nan')):.2g}"])
            log(rows[-1])
    return "\n".join(
        [f"MuJoCo {mujoco.__version__}.", "",
         "The chosen gains (hip / knee):", ""]
        + table(["case", "verdict", "gains", "spectral radius, closed loop", "open loop", "steps run",
                 "settled speed [m/s]",
                 "step time [s]", "positive work [J/m] sim / plan", "electrical [J/m]", "net work [J/m]",
                 "joint RMS [mrad]", "friction ratio", "slip [mm]"], rows)
        + ["", "Every gain set: the Floquet spectral radius (rigid model) against what MuJoCo did:", ""]
        + table(["case", "gains", "spectral radius", "MuJoCo steps run", "outcome", "joint RMS [mrad]"], per_gain)
        + ["", f"Time of a {STEPS}-step replay with the chosen gains, and of the Floquet analysis:", ""]
        + table(["case", "physics steps", "replay [s] (median)", "range [s]", "µs per physics step", "Floquet [s]"],
                times))
