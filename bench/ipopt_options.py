"""IPOPT options measured over the benchmark problems: iterations and the cost reached.

    .venv/bin/python bench/ipopt_options.py [VARIANT,...] [CASE,...|grid|holdout]

Each variant adds IPOPT options to gaitopt's own (solvers/ipopt.py:ipopt_options);
one solve per variant and problem, printed as JSON lines, then a total per variant.
``grid``: the electrical and positive-work costs at six (S, T) each, default mesh.
``holdout``: the electrical cost at ten other (S, T).  Nine sessions chose gaitopt's options on
the grid, so on the grid today's options look best by construction (docs/ARCHITECTURE.md, tenth
session); check a candidate on the holdout too, and do not choose on it.
Iterations and costs do not depend on the machine's load; times do (compare them
only within a run).  The path of these solves is sensitive (±50 % in iterations for a
small change of the start), so decide on many problems, never on one.
"""
from __future__ import annotations

import dataclasses
import json
import sys
import time

import gaitopt
from gaitopt import config as C
from gaitopt.solvers import ipopt as I

VARIANTS = {
    "current": {},
    "mumps-scaled": {"mumps_scaling": 77},          # MUMPS's automatic scaling (gaitopt's until the fourth session)
    "mumps-amf": {"mumps_pivot_order": 2},
    # MUMPS's pivot threshold 1e-8 instead of IPOPT's 1e-6: fewer delayed pivots, which is what
    # makes IPOPT's restoration phase slow (an infeasible gait, S 1.6 m, T 0.4 s: 515 iterations
    # and 63 s -> 730 and 17 s).  Not adopted: on the grid 1915 iterations against 1960, but
    # positive-work S 0.8 m, T 0.4 s lands at 203.1 W against 181.7 W (sixth session)
    "pivtol-1e-8": {"mumps_pivtol": 1e-8},
    # the adaptive barrier's largest centring factor (IPOPT's 100): 84 iterations instead of 97 on
    # the default problem, and the six electrical grid problems at the same optima, but positive
    # work moves between optima (+3.4 % and +11 % at 10; +3.7 % and +2.4 % at 30).  Not adopted
    "sigma-max-10": {"sigma_max": 10},
    "sigma-max-30": {"sigma_max": 30},
    # the barrier parameter's ceiling (gaitopt's 10): 30 takes the default problem in 82 iterations
    # instead of 97 and keeps the six electrical grid optima, but three positive-work problems land
    # 3.4-12 % dearer; 20 is worse everywhere (tenth session).  Not adopted
    "mu-max-30": {"mu_max": 30},
    # the nearest miss: the default in 59 iterations (1.88 s solved and verified), but on the
    # holdout 1060 iterations against 1029 and positive work dearer (tenth session).  Not adopted
    "qf3+mu-max-30": {"quality_function_max_section_steps": 3, "mu_max": 30},
    "mumps-noscale": {"mumps_scaling": 0, "mumps_permuting_scaling": 0},
    "nlpscale-none": {"nlp_scaling_method": "none"},
    # no residual check or iterative refinement after each KKT solve: on the default problem the
    # torque-squared start takes its 28 iterations either way (back-solves 0.20 -> 0.125 s), but the
    # electrical solve 52 instead of 43, and no faster per iteration (fifteenth session).  Not adopted
    "fast-step": {"fast_step_computation": "yes"},
    "noscale+monotone": {"mumps_scaling": 0, "mumps_permuting_scaling": 0, "mu_strategy": "monotone",
                         "mu_init": 1e-2},
}


def cases() -> dict[str, C.Config]:
    base = C.Config()
    gait = base.gait
    return {
        "default": base,
        "positive-work": dataclasses.replace(base, cost=dataclasses.replace(base.cost, name="positive-work")),
        "paper": C.preset("paper"),
        "2 m/s": dataclasses.replace(base, gait=dataclasses.replace(gait, step_length=0.8, step_period=0.4)),
        "0.5 m/s": dataclasses.replace(base, gait=dataclasses.replace(gait, step_length=0.3, step_period=0.6)),
    }


def grid() -> dict[str, C.Config]:
    base = C.Config()
    out = {}
    for cost in ("electrical", "positive-work"):
        for S, T in ((0.3, 0.6), (0.5, 0.5), (0.8, 0.4), (0.4, 0.4), (0.6, 0.6), (0.7, 0.5)):
            out[f"{cost} S {S} T {T}"] = dataclasses.replace(
                base, cost=dataclasses.replace(base.cost, name=cost),
                gait=dataclasses.replace(base.gait, step_length=S, step_period=T))
    return out


def holdout(cost: str = "electrical") -> dict[str, C.Config]:
    base = C.Config()
    base = dataclasses.replace(base, cost=dataclasses.replace(base.cost, name=cost))
    return {f"{cost} S {S} T {T}": dataclasses.replace(
                base, gait=dataclasses.replace(base.gait, step_length=S, step_period=T))
            for S, T in ((0.35, 0.45), (0.45, 0.55), (0.55, 0.45), (0.65, 0.55), (0.75, 0.45),
                         (0.45, 0.4), (0.6, 0.5), (0.5, 0.6), (0.9, 0.45), (0.4, 0.5))}


def main(argv: list[str]) -> None:
    from gaitopt import api

    original = I.ipopt_options
    sets = {"grid": grid(), "holdout": holdout()}
    all_cases = {**cases(), **grid(), **holdout()}
    variants = argv[0].split(",") if argv else list(VARIANTS)
    names = (list(sets[argv[1]]) if argv[1] in sets else argv[1].split(",")) if len(argv) > 1 else list(cases())
    for v in variants:
        def options(**kw):
            o = original(**kw)
            o["ipopt"].update(VARIANTS[v])
            return o
        I.ipopt_options = options
        api._BUILT.__dict__.pop("cache", None)     # built NLPs carry their options: build anew
        total_it, total_s = 0, 0.0
        for name in names:
            t = time.perf_counter()
            sol = gaitopt.solve(all_cases[name])
            print(json.dumps({"variant": v, "case": name, "status": sol.status, "verified": sol.verified,
                              "iterations": sol.iterations, "ipopt_s": round(sol.solve_time_s, 2),
                              "wall_s": round(time.perf_counter() - t, 1),
                              "cost": round(sol.costs[sol.cost_name], 4), "alpha": round(sol.alpha, 4)}),
                  flush=True)
            total_it, total_s = total_it + sol.iterations, total_s + sol.solve_time_s
        print(json.dumps({"variant": v, "total_iterations": total_it, "total_ipopt_s": round(total_s, 1)}),
              flush=True)
    I.ipopt_options = original


if __name__ == "__main__":
    main(sys.argv[1:])
