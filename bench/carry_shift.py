"""IPOPT's inertia correction against the carried Hessian shift (`solver.hessian_shift`).

    .venv/bin/python bench/carry_shift.py [--sets holdout,holdout-pw,grid,examples] [--out bench/carry_shift.md]

One cold solve per problem and strategy (`gaitopt.Solver`, built before the clock starts, so the
wall time is the solve and its verification); per problem the iterations, the cost, the wall time and
whether it verified, then totals per set.  ``holdout``: ten electrical gaits no option was chosen
on (bench/ipopt_options.py); ``holdout-pw``: the positive-work cost at the same ten gaits;
``grid``: the twelve-problem grid (electrical and positive work); ``examples``: the light runner
and Bolt.  The totals count the problems where "carry" lands more than 0.1 % cheaper or dearer.
"""
from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import gaitopt
from gaitopt import config as C
from ipopt_options import grid, holdout
from speed import machine

R = dataclasses.replace
EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
MODES = ("ipopt", "carry")


def sets() -> dict[str, dict[str, C.Config]]:
    return {"holdout": holdout(), "holdout-pw": holdout("positive-work"), "grid": grid(),
            "examples": {p.stem: C.load(p) for p in (EXAMPLES / "light_runner_2ms.toml", EXAMPLES / "bolt.toml")}}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sets", default="holdout,holdout-pw,grid,examples")
    ap.add_argument("--out", default=None, help="also write the tables (markdown) here")
    a = ap.parse_args()
    lines = [f"Machine: {machine()}. One cold solve per problem and strategy (`solver.hessian_shift`); "
             "wall time: solve and verification (`gaitopt.Solver`, built before).", ""]
    every = sets()
    for name in a.sets.split(","):
        problems = every[name]
        lines += [f"**{name}**", "",
                  "| problem | ipopt: iterations | cost | wall [s] "
                  "| carry: iterations | cost | wall [s] | cost change |",
                  "|---|---|---|---|---|---|---|---|"]
        totals = {m: [0, 0.0] for m in MODES}
        cheaper = dearer = 0
        for label, cfg in problems.items():
            row = []
            costs = {}
            for mode in MODES:
                c = R(cfg, solver=R(cfg.solver, hessian_shift=mode))
                solver = gaitopt.Solver(c)                 # built outside the timing
                t0 = time.perf_counter()
                sol = solver.solve()
                wall = time.perf_counter() - t0
                costs[mode] = sol.costs[sol.cost_name]
                totals[mode][0] += sol.iterations
                totals[mode][1] += wall
                flag = "" if sol.ok else f" ({sol.status}{'' if sol.verified else ', not verified'})"
                row += [f"{sol.iterations}{flag}", f"{costs[mode]:.6g}", f"{wall:.2f}"]
            change = 100 * (costs["carry"] - costs["ipopt"]) / abs(costs["ipopt"])
            cheaper += change < -0.1
            dearer += change > 0.1
            lines.append(f"| {label} | " + " | ".join(row) + f" | {change:+.2f} % |")
            print(lines[-1], flush=True)
        lines.append(f"| **total** | {totals['ipopt'][0]} | | {totals['ipopt'][1]:.1f} | "
                     f"{totals['carry'][0]} | | {totals['carry'][1]:.1f} | "
                     f"{cheaper} cheaper, {dearer} dearer |")
        lines.append("")
        print(lines[-2], flush=True)
    if a.out:
        Path(a.out).write_text("\n".join(lines))


if __name__ == "__main__":
    main()
