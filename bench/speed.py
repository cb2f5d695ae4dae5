"""Solve speed: wall time of `gaitopt.solve` on the benchmark problems, a second speed
warm-started from the first on one built NLP, and the CLI from a cold process.

    .venv/bin/python bench/run.py --only speed [--repeats N] [--quick]
"""
from __future__ import annotations

import dataclasses
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from common import log, spread, table, timed

R = dataclasses.replace

TITLE = "Solve speed"
ABOUT = """
Wall time of a solve with the default settings: `gaitopt.solve` in a warm process (each problem
solved once untimed first, so the timed runs are IPOPT and the verification; the NLP is built once
per process), `gaitopt.Solver` solving a second speed from the first speed's solution (primal and
dual values), and `gaitopt solve` as a user runs it, in a new process (imports, model, NLP set-up,
IPOPT, verification, writing the result; solver.jit's compiled library cached by an untimed run).
Two rows show what the drive models cost in solve time: the default robot with ideal drives,
and the default with the drive limits' rows in the NLP throughout (not screened). One row solves
the default problem with `solver.kkt_split` switched from its default, for comparison (run last:
the split patches IPOPT's linear solver for the rest of the process).
""".strip()
QUICK = "the positive-work problem left out"


def _row(label, times, status, verified, iterations, ipopt_s, cost):
    return [label, status, "yes" if verified else "**no**", iterations, f"{statistics.median(times):.2f}",
            spread(times), f"{ipopt_s:.2f}", f"{1e3 * ipopt_s / max(iterations, 1):.1f}", f"{cost:.4g}"]


def _sol_row(label, sol, times):
    return _row(label, times, sol.status, sol.verified, sol.iterations, sol.timings.get("solver", sol.solve_time_s),
                sol.costs[sol.cost_name])


def run(repeats: int = 3, quick: bool = False) -> str:
    import gaitopt
    from gaitopt import config as C
    from gaitopt.solvers import kkt_split

    base = C.Config()
    cases = {"default (electrical cost, 1 m/s: S 0.5 m, T 0.5 s)": base,
             "positive-work cost, 1 m/s": R(base, cost=R(base.cost, name="positive-work")),
             "paper preset (net-work cost)": C.preset("paper"),
             "electrical cost, 2 m/s (S 0.8 m, T 0.4 s)": R(base, gait=R(base.gait, step_length=0.8,
                                                                          step_period=0.4))}
    cases["hop on one leg (`--gait hop`), 1 m/s"] = R(base, gait=R(base.gait, kind="hop"))
    cases["skip (`--gait skip`: a touchdown within the step), 1 m/s"] = R(base, gait=R(base.gait, kind="skip"))
    r = base.robot
    ideal = {name: C.Drive() for name in r.drives}
    cases["default with ideal drives (no rotor inertia, slew, voltage or current limit; no losses)"] = R(
        base, robot=R(r, drives=ideal))
    cases["default with `solver.screen_drive_limits = false` (the drive limits' rows throughout)"] = R(
        base, solver=R(base.solver, screen_drive_limits=False))
    if quick:
        cases.pop("positive-work cost, 1 m/s")
    rows = []
    for label, cfg in cases.items():
        gaitopt.solve(cfg)                                   # builds and compiles its NLP
        sol, _, times = timed(lambda cfg=cfg: gaitopt.solve(cfg), repeats)
        rows.append(_sol_row(label, sol, times))
        log(rows[-1])

    # one built NLP: the default speed, then S 0.55 m warm-started from it (its multipliers too)
    solver = gaitopt.Solver(base)
    first = solver.solve()
    solver.solve(step_length=0.55, guess=first)
    sol, _, times = timed(lambda: solver.solve(step_length=0.55, guess=first), repeats)
    rows.append(_sol_row("second speed: S 0.55 m warm-started from the default's solution (`gaitopt.Solver`)",
                         sol, times))
    log(rows[-1])

    # the CLI, a new process each run, as a user runs it
    exe = Path(sys.executable).with_name("gaitopt")
    with tempfile.TemporaryDirectory() as tmp:
        def cli(i=[0]):
            i[0] += 1
            out = Path(tmp) / f"run{i[0]}"
            subprocess.run([str(exe), "solve", "--quiet", "--out", str(out)], check=False,
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=dict(os.environ))
            return out
        cli()                                                # fills solver.jit's cache if it is empty
        out, _, times = timed(cli, repeats)
        js = json.loads((out / "solution.json").read_text())
    rows.append(_row("CLI, cold process: `gaitopt solve --quiet --out DIR` (default problem)", times,
                     js["status"], js["verified"], js["iterations"], js["timings_s"].get("solver", js["solve_time_s"]),
                     js["costs"][js["cost"]["name"]]["value"]))
    log(rows[-1])

    # the KKT split switched from its default: last, since it patches the process's MUMPS
    flip = not base.solver.kkt_split
    cfg = R(base, solver=R(base.solver, kkt_split=flip))
    gaitopt.solve(cfg)
    sol, _, times = timed(lambda: gaitopt.solve(cfg), repeats)
    rows.append(_sol_row(f"default with `solver.kkt_split = {str(flip).lower()}`", sol, times))
    log(rows[-1])
    how = kkt_split.describe(flip)

    head = ["problem", "status", "verified", "iterations", "wall [s] (median)", "range [s]", "IPOPT [s]",
            "ms / iteration", "cost"]
    return "\n".join(table(head, rows) + [
        "", f"Wall: the whole call (for the CLI, the process). IPOPT: its iterations, of the last timed run. "
        f"Cost: the minimised cost's mean over the step (W). The `solver.kkt_split = {str(flip).lower()}` "
        f"row's KKT systems: {how}."])
