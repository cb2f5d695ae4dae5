"""Collocation benchmark: wall time of `gaitopt.solve` on several problems,
median of several runs, printed as a table (and written to bench/results.md).

    .venv/bin/python bench/run.py [--repeats 3]
"""
from __future__ import annotations

import argparse
import os
import dataclasses
import platform
import statistics
import time
from pathlib import Path

import gaitopt
from gaitopt import config as C


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def cases() -> dict[str, C.Config]:
    base = C.Config()
    return {
        "default (electrical, 1 m/s)": base,
        "positive-work, 1 m/s": dataclasses.replace(base, cost=dataclasses.replace(base.cost, name="positive-work")),
        "paper preset (net-work)": C.preset("paper"),
        "electrical, 2 m/s": dataclasses.replace(base, gait=dataclasses.replace(base.gait, step_length=0.8,
                                                                                step_period=0.4)),
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    rows = []
    for name, cfg in cases().items():
        times, sol = [], None
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            sol = gaitopt.solve(cfg)
            times.append(time.perf_counter() - t0)
        rows.append((name, sol.status, sol.verified, sol.iterations, statistics.median(times),
                     statistics.median([sol.solve_time_s]), sol.costs[sol.cost_name], sol.alpha))
    machine = f"{platform.machine()}, {_cpu_model()}, {os.cpu_count()} cores, Python {platform.python_version()}"
    lines = [f"Machine: {machine}; median of {args.repeats} runs (wall time includes model build, "
             "transcription, IPOPT, verification).", "",
             "| problem | status | verified | IPOPT iterations | wall time [s] | IPOPT time [s] | cost | alpha |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r[0]} | {r[1]} | {r[2]} | {r[3]} | {r[4]:.1f} | {r[5]:.1f} | {r[6]:.4g} | {r[7]:.3f} |")
    lines += ["", "Mesh study (default problem; one run each): the cost the transcription reaches and its own "
              "consistency figures as the mesh is refined.", "",
              "| stance + flight intervals | status | electrical [W] | energy balance residual [W] | "
              "per-interval defect [m] | wall time [s] |", "|---|---|---|---|---|---|"]
    base = C.Config()
    for ns, nf in ((30, 6), (45, 9), (60, 12), (90, 18)):
        cfg = dataclasses.replace(base, solver=dataclasses.replace(base.solver, intervals_stance=ns,
                                                                   intervals_flight=nf))
        t0 = time.perf_counter()
        sol = gaitopt.solve(cfg)
        wall = time.perf_counter() - t0
        v = sol.verification
        lines.append(f"| {ns} + {nf} | {sol.status} | {sol.costs['electrical']:.2f} | "
                     f"{v['energy_balance_residual_W']:+.3f} | {v['interval_position_defect']:.1e} | {wall:.1f} |")
    text = "\n".join(lines)
    print(text)
    Path(__file__).with_name("results.md").write_text(text + "\n")


if __name__ == "__main__":
    main()
