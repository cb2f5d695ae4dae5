"""Diagnose a slow or pathological collocation solve from its constraint structure.

    .venv/bin/python bench/active_rank.py [CONFIG.toml] [--tol 1e-6]

Solves the problem, then at the solution takes the equality rows plus the inequality rows
within ``--tol`` of a bound, restricted to the variables off their bounds, and prints:

- the smallest singular values of that Jacobian, and for the smallest, the rows of its left
  singular vector with the largest entries (named by ``Constraints.groups``) and their
  multipliers: nearly dependent rows show up as a tiny singular value with huge multipliers;
- the lowest eigenvalues of the Lagrangian's Hessian on the null space of those rows, with the
  variables of the lowest (named by ``Layout.blocks``): a negative one means a saddle point.

This found the swing-clearance row of Kelly's walker that repeated the contact (744 → 18
iterations; docs/ARCHITECTURE.md, fourth session).  Dense linear algebra: meant for the
default meshes (a few thousand variables), a few seconds after the solve.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import casadi as cs
import numpy as np

from gaitopt import config as C
from gaitopt.problem.gait import GaitProblem
from gaitopt.solvers.ipopt import ipopt_options
from gaitopt.transcription.collocation import build


def _namer(pairs):
    """name(i) for an index into blocks given as (name, start, stop, rows)."""
    def name(i):
        for n, a, b, rows in pairs:
            if a <= i < b:
                k = i - a
                return f"{n}[{k % rows},{k // rows}]" if rows > 1 else f"{n}[{k}]"
        return str(i)
    return name


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("config", nargs="?", default=None)
    ap.add_argument("--tol", type=float, default=1e-6, help="how close to a bound counts as active")
    a = ap.parse_args()
    cfg = C.load(a.config)
    pb = GaitProblem(cfg, Path(a.config).parent if a.config else None)
    tr = build(pb)
    opts = ipopt_options(objective_scale=tr.objective_scale)
    opts.update(tr.derivatives)
    solver = cs.nlpsol("diagnose", "ipopt", tr.nlp(), opts)
    p = tr.parameter_values()
    lay, cons = tr.layout, tr.cons
    sol = solver(x0=lay.guess, lbx=lay.lb, ubx=lay.ub, lbg=cons.lb, ubg=cons.ub, p=p)
    st = solver.stats()
    print(f"{st['return_status']} in {st['iter_count']} iterations, objective {float(sol['f']):.6g}")

    x, g = np.array(sol["x"]).ravel(), np.array(sol["g"]).ravel()
    lam_g = np.array(sol["lam_g"]).ravel()
    J = np.array(solver.get_function("nlp_jac_g")(x, p)[1])
    lb, ub = cons.lb, cons.ub
    eq = np.abs(ub - lb) < 1e-12
    act = ~eq & ((np.abs(g - lb) < a.tol) | (np.abs(g - ub) < a.tol))
    rows = np.where(eq | act)[0]
    free = np.where(~((np.abs(x - lay.lb) < a.tol) | (np.abs(x - lay.ub) < a.tol)))[0]
    row_name = _namer([(n, s, e, 1) for n, s, e in cons.groups])
    var_name = _namer([(n, b.offset, b.offset + b.shape[0] * b.shape[1], b.shape[0])
                       for n, b in lay.blocks.items()])

    A = J[np.ix_(rows, free)]
    U, sv, Vt = np.linalg.svd(A)
    print(f"{eq.sum()} equality and {act.sum()} active inequality rows on {free.size} free variables")
    print("smallest singular values:", " ".join(f"{v:.2e}" for v in sv[-6:]), f"(largest {sv[0]:.2e})")
    u = U[:, len(sv) - 1]
    print("rows of the smallest singular value's left singular vector:")
    for t in np.argsort(-np.abs(u))[:10]:
        r = rows[t]
        print(f"  {row_name(r):40s} {u[t]:+.3f}   multiplier {lam_g[r]:+.3e}")

    H = solver.get_function("nlp_hess_l")(x, p, 1.0, lam_g)
    H = np.array(H[0] if isinstance(H, (list, tuple)) else H)
    H = np.triu(H) + np.triu(H, 1).T if np.allclose(np.tril(H, -1), 0) else np.tril(H) + np.tril(H, -1).T
    rank = int((sv > 1e-9 * sv[0]).sum())
    Z = Vt[rank:].T
    ev, vec = np.linalg.eigh(Z.T @ H[np.ix_(free, free)] @ Z)
    print(f"reduced Hessian on a {Z.shape[1]}-dimensional null space: lowest eigenvalues",
          " ".join(f"{v:+.2e}" for v in ev[:4]), f"(largest {ev[-1]:+.2e})")
    v = Z @ vec[:, 0]
    print("  its direction:", ", ".join(f"{var_name(free[t])} {v[t]:+.2f}" for t in np.argsort(-np.abs(v))[:6]))


if __name__ == "__main__":
    main()
