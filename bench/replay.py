"""Replay benchmark: the default gait, the 2 m/s gait and the paper preset in
MuJoCo, with the Floquet multipliers of every gain set, and the time a
20-step replay takes (median of --runs runs).

    .venv/bin/python bench/replay.py [--runs 3] [--steps 20] [--out bench/replay.md]

Solves each case first (into a temporary directory, or reuse --dirs
DEFAULT FAST PAPER from `gaitopt solve`).  Writes a Markdown table.
"""
from __future__ import annotations

import argparse
import dataclasses
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def machine() -> str:
    try:
        model = [ln.split(":", 1)[1].strip() for ln in subprocess.run(["lscpu"], capture_output=True, text=True)
                 .stdout.splitlines() if ln.startswith("Model name")][0]
    except (OSError, IndexError):
        model = platform.processor() or "unknown CPU"
    import os

    import mujoco
    return (f"{platform.machine()}, {model}, {os.cpu_count()} cores, Python {platform.python_version()}, "
            f"MuJoCo {mujoco.__version__}")


def cases():
    from gaitopt import config as C

    base = C.Config()
    return {
        "default (1 m/s)": base,
        "2 m/s (S 0.8 m, T 0.4 s)": dataclasses.replace(base, gait=dataclasses.replace(base.gait, step_length=0.8,
                                                                                      step_period=0.4)),
        "paper preset": C.preset("paper"),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--dirs", nargs=3, metavar=("DEFAULT", "FAST", "PAPER"))
    ap.add_argument("--out", default=str(Path(__file__).with_name("replay.md")))
    args = ap.parse_args()

    import gaitopt
    from gaitopt.replay.controller import GAIN_SET, Gains
    from gaitopt.replay.floquet import floquet
    from gaitopt.replay.simulate import Plan, replay
    from gaitopt.views.data import load_run

    tmp = tempfile.mkdtemp(prefix="gaitopt-bench-replay-")
    rows, per_gain, times = [], [], []
    for n, (name, cfg) in enumerate(cases().items()):
        if args.dirs:
            d = Path(args.dirs[n])
        else:
            d = Path(tmp) / f"case{n}"
            gaitopt.write_outputs(gaitopt.solve(cfg), d)
        plan = Plan.from_run(load_run(d))
        t0 = time.perf_counter()
        fl = floquet(plan)
        t_fl = time.perf_counter() - t0
        chosen = Gains(**fl["chosen_gains"])
        mj = {}
        for g, r in zip(GAIN_SET, fl["closed_loop"]):
            m = replay(plan, args.steps, g).metrics
            mj[g] = m
            cyc = {1: "one-step cycle", 2: "two-step cycle (limp)"}.get(m.get("cycle_steps"), "no regular cycle")
            per_gain.append((name, g.label(), r["spectral_radius"], m["steps_completed"],
                             "fell" if m["fell"] else "stalled" if m["stalled"] else f"ran, {cyc}",
                             f"{1e3 * m['joint_rms_error_rad']:.3g}" if m.get("settled_steps") else "–"))
        m = mj[chosen]
        walls = [m["wall_time_s"]]
        for _ in range(args.runs - 1):
            walls.append(replay(plan, args.steps, chosen).metrics["wall_time_s"])
        times.append((name, m["physics_steps"], statistics.median(walls), walls, t_fl))
        e = m.get("energy_per_metre", {})

        def ratio(k):
            return f"{e[k]['sim_J_per_m']:.1f} / {e[k]['plan_J_per_m']:.1f} ({100 * (e[k]['ratio'] - 1):+.1f} %)" \
                if k in e else "–"
        rows.append(f"| {name} | {chosen.label()} | {fl['closed_loop'][fl['chosen']]['spectral_radius']:.3g} | "
                    f"{fl['open_loop']['spectral_radius']:.3g} | {m['steps_completed']} of {args.steps}"
                    f"{' (fell)' if m['fell'] else ' (stalled)' if m['stalled'] else ''} | "
                    f"{m.get('settled_speed_m_s', float('nan')):.3g} | "
                    f"{m.get('settled_step_time_s', float('nan')):.3g} | "
                    f"{ratio('positive-work')} | {ratio('electrical')} | {ratio('net-work')} | "
                    f"{1e3 * m.get('joint_rms_error_rad', float('nan')):.3g} | "
                    f"{m.get('max_friction_ratio', float('nan')):.3g} | "
                    f"{1e3 * m.get('max_foot_slip_m', float('nan')):.2g} |")
        print(rows[-1], flush=True)
    lines = [
        f"Machine: {machine()}; {args.steps} steps per replay.", "",
        "| case | gains chosen (hip/knee) | spectral radius, closed loop | open loop | steps run | settled speed "
        "[m/s] | step time [s] | positive work [J/m] sim / plan | electrical [J/m] | net work [J/m] | "
        "joint RMS [mrad] | friction ratio | slip [mm] |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|", *rows, "",
        "Every gain set: Floquet spectral radius (rigid model) against what MuJoCo did.", "",
        "| case | gains | spectral radius | MuJoCo steps run | outcome | joint RMS [mrad] |",
        "|---|---|---|---|---|---|",
        *[f"| {c} | {g} | {r:.3g} | {s} | {o} | {e} |" for c, g, r, s, o, e in per_gain], "",
        f"Time of a {args.steps}-step replay with the chosen gains (MuJoCo physics + controller + logging, "
        f"median of {args.runs} runs), and of the Floquet analysis (3 gain sets + open loop):", "",
        "| case | physics steps | replay wall time [s] (median) | runs [s] | µs per physics step | Floquet [s] |",
        "|---|---|---|---|---|---|",
        *[f"| {c} | {n} | {w:.2f} | {', '.join(f'{x:.2f}' for x in ws)} | {1e6 * w / n:.0f} | {tf:.1f} |"
          for c, n, w, ws, tf in times], ""]
    Path(args.out).write_text("\n".join(lines))
    print("\n".join(lines))
    print(f"wrote {args.out}", file=sys.stderr)


if __name__ == "__main__":
    main()
