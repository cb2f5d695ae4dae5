"""Collocation (Hermite–Simpson + IPOPT) vs the paper's adjoint/CG method on
the paper's case.

    .venv/bin/python bench/adjoint_vs_collocation.py --preset paper [--runs 3]
        [--adjoint-runs 1] [--max-iter 3000] [--json out.json] [--progress 50]

Prints one table: cost reached (the minimised objective, net work by
quadrature, impact loss), take-off continuity residual, verification figures,
wall time (median over runs), dynamics evaluations and the speed ratio.
Run it alone: the machine is shared.

Dynamics evaluations: collocation = IPOPT's constraint evaluations × points
(every g evaluation evaluates M a + h − Bτ − Jᵀf at all 2N+1 points of both
phases; Jacobian and Hessian evaluations are listed separately); adjoint = 4M
RK4 stages per forward sweep (both phases) plus 4M stages per costate sweep
(each a re-evaluation of f and a vector–Jacobian product).
"""
from __future__ import annotations

import argparse
import json
import re
import statistics
import time
from dataclasses import replace

import casadi as cs
import numpy as np

import gaitopt
from gaitopt.problem.gait import GaitProblem
from gaitopt.results.solution import build_solution
from gaitopt.solvers.ipopt import ipopt_options
from gaitopt.transcription.adjoint import solve_adjoint
from gaitopt.transcription.collocation import build


def run_collocation(cfg):
    """As gaitopt.api.solve_collocation, with IPOPT's call counters (same options
    as gaitopt.solvers.ipopt.NlpSolver)."""
    problem = GaitProblem(cfg)
    t0 = time.perf_counter()
    tr = build(problem)
    s = cfg.solver
    opts = ipopt_options(max_iter=s.max_iter, tol=s.tol, linear_solver=s.linear_solver)
    solver = cs.nlpsol("bench", "ipopt", tr.nlp(), opts)
    lay, cons = tr.layout, tr.cons
    res = solver(x0=lay.guess, lbx=lay.lb, ubx=lay.ub, lbg=cons.lb, ubg=cons.ub)
    wall = time.perf_counter() - t0
    st = solver.stats()
    x = np.array(res["x"]).ravel()
    status = "optimal" if st["return_status"] == "Solve_Succeeded" else st["return_status"]
    sol = build_solution(problem, tr.unpack(x), status=status, success=status == "optimal",
                         solver="collocation", iterations=st["iter_count"], solve_time=wall,
                         objective=float(res["f"]), worst_constraint=cons.worst(np.array(res["g"]).ravel()))
    points = sum(2 * ph.intervals + 1 for ph in problem.phases)
    evals = {"g": st.get("n_call_nlp_g", 0), "jac_g": st.get("n_call_nlp_jac_g", 0),
             "hess_l": st.get("n_call_nlp_hess_l", 0)}
    return sol, wall, evals, points


def takeoff_residual(sol):
    st, fl = (sol.raw[p["name"]] for p in sol.phases)
    return float(max(np.max(np.abs(st["q"][:, -1] - fl["q"][:, 0])),
                     np.max(np.abs(st["v"][:, -1] - fl["v"][:, 0]))))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="paper", choices=["paper"])
    ap.add_argument("--runs", type=int, default=3, help="collocation runs (median time)")
    ap.add_argument("--adjoint-runs", type=int, default=1, help="adjoint runs (median time)")
    ap.add_argument("--max-iter", type=int, default=3000, help="adjoint CG iteration limit")
    ap.add_argument("--json", help="write the figures here")
    ap.add_argument("--progress", type=int, default=0, metavar="K",
                    help="print the adjoint's E and max|c| every K iterations (0: never)")
    args = ap.parse_args(argv)
    cfg = gaitopt.preset(args.preset)

    col = [run_collocation(cfg) for _ in range(args.runs)]
    csol, _, cevals, points = col[0]
    ctime = statistics.median(c[1] for c in col)

    acfg = replace(cfg, solver=replace(cfg.solver, name="adjoint-cg", max_iter=args.max_iter))
    adj = []
    for _ in range(args.adjoint_runs):
        problem = GaitProblem(acfg)
        t0 = time.perf_counter()
        t_run = time.perf_counter()

        def progress(i, E, res, t_run=t_run):
            if args.progress and i % args.progress == 0:
                print(f"  adjoint it {i:5d}  {time.perf_counter() - t_run:7.1f} s  E = {E:.6g} W  "
                      f"max|c| = {res:.1e}", flush=True)
        sol = solve_adjoint(problem, progress)
        adj.append((sol, time.perf_counter() - t0))
        print(f"adjoint run: {sol.status}, {sol.iterations} it, E = {sol.objective:.5g} W, "
              f"{adj[-1][1]:.1f} s; {sol.message}", flush=True)
    asol = adj[0][0]
    atime = statistics.median(a[1] for a in adj)
    m = re.search(r"(\d+) forward and (\d+) adjoint sweeps of (\d+) RK4 stages", asol.message)
    nf, nb, stages = (int(m.group(1)), int(m.group(2)), int(m.group(3))) if m else (0, 0, 0)
    M = stages // 4                     # RK4 steps (incl. sub-steps)

    rows = [
        ("status", csol.status, asol.status),
        ("iterations", csol.iterations, asol.iterations),
        ("objective minimised [W]", f"{csol.objective:.4g}", f"{asol.objective:.4g}"),
        ("net work by quadrature [W]", f"{csol.costs['net-work']:.4g}", f"{asol.costs['net-work']:.4g}"),
        ("impact loss [W]", f"{csol.verification['impact_loss_W']:.4g}",
         f"{asol.verification['impact_loss_W']:.4g}"),
        ("torque-squared [(N m)^2]", f"{csol.costs['torque-squared']:.4g}", f"{asol.costs['torque-squared']:.4g}"),
        ("support ratio alpha", f"{csol.alpha:.4f}", f"{asol.alpha:.4f}"),
        ("take-off continuity residual", f"{takeoff_residual(csol):.2e}", f"{takeoff_residual(asol):.2e}"),
        ("energy balance residual [W]", f"{csol.verification['energy_balance_residual_W']:+.3e}",
         f"{asol.verification['energy_balance_residual_W']:+.3e}"),
        ("interval defect q / v", f"{csol.verification['interval_position_defect']:.1e} / "
         f"{csol.verification['interval_velocity_defect']:.1e}",
         f"{asol.verification['interval_position_defect']:.1e} / {asol.verification['interval_velocity_defect']:.1e}"),
        ("open-loop defect q / v", f"{csol.verification['reintegration_position_defect']:.1e} / "
         f"{csol.verification['reintegration_velocity_defect']:.1e}",
         f"{asol.verification['reintegration_position_defect']:.1e} / "
         f"{asol.verification['reintegration_velocity_defect']:.1e}"),
        ("periodicity q / v", f"{csol.verification['periodicity_q']:.1e} / {csol.verification['periodicity_v']:.1e}",
         f"{asol.verification['periodicity_q']:.1e} / {asol.verification['periodicity_v']:.1e}"),
        ("failed checks", ",".join(csol.failed_checks) or "-", ",".join(asol.failed_checks) or "-"),
        (f"wall time [s] (median of {args.runs} / {args.adjoint_runs})", f"{ctime:.2f}", f"{atime:.1f}"),
        ("dynamics evaluations", f"{cevals['g'] * points} (+{cevals['jac_g']} jac, {cevals['hess_l']} hess"
         f" x {points} pts)", f"{4 * M * (nf + nb)} f + {4 * M * nb} VJP ({nf} fwd, {nb} adj sweeps)"),
    ]
    w0 = max(len(r[0]) for r in rows)
    w1 = max(len(str(r[1])) for r in rows)
    print(f"{'':{w0}s}  {'collocation':>{w1}s}  adjoint-cg")
    for r in rows:
        print(f"{r[0]:{w0}s}  {str(r[1]):>{w1}s}  {r[2]}")
    ratio = atime / ctime
    print(f"\nspeed ratio (adjoint wall time / collocation wall time): {ratio:.0f}x")
    if args.json:
        out = {"collocation": {"status": csol.status, "objective": csol.objective, "costs": csol.costs,
                               "verification": csol.verification, "wall_s": ctime, "evals": cevals,
                               "points": points, "actuators": csol.actuator_types,
                               "total_mean_power_W": csol.total_mean_power_W, "alpha": csol.alpha},
               "adjoint": {"status": asol.status, "message": asol.message, "objective": asol.objective,
                           "costs": asol.costs, "verification": asol.verification, "wall_s": atime,
                           "sweeps": [nf, nb], "M": M, "iterations": asol.iterations,
                           "actuators": asol.actuator_types, "total_mean_power_W": asol.total_mean_power_W,
                           "alpha": asol.alpha, "takeoff_residual": takeoff_residual(asol),
                           "wall_all_s": [a[1] for a in adj], "status_all": [a[0].status for a in adj]},
               "collocation_wall_all_s": [c[1] for c in col],
               "speed_ratio": ratio}
        with open(args.json, "w") as f:
            json.dump(out, f, indent=1, default=float)


if __name__ == "__main__":
    main()
