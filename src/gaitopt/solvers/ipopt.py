"""IPOPT through casadi: options, faithful status mapping, progress.

IPOPT's ``return_status`` maps onto gaitopt's statuses; only ``optimal`` is
success.  ``acceptable`` (converged to IPOPT's looser acceptable tolerances)
is reported as such and is *not* success.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable

import casadi as cs
import numpy as np

from . import stop

STATUS = {
    "Solve_Succeeded": "optimal",
    "Solved_To_Acceptable_Level": "acceptable",
    "Infeasible_Problem_Detected": "infeasible",
    "Maximum_Iterations_Exceeded": "max-iterations",
    "Maximum_CpuTime_Exceeded": "time-limit",
    "Maximum_WallTime_Exceeded": "time-limit",
    "Restoration_Failed": "restoration-failed",
    "Search_Direction_Becomes_Too_Small": "search-direction-too-small",
    "Diverging_Iterates": "diverging",
    "User_Requested_Stop": "interrupted",
    "Invalid_Number_Detected": "invalid-number",
    "Error_In_Step_Computation": "step-error",
    "Not_Enough_Degrees_Of_Freedom": "too-few-degrees-of-freedom",
    "Infeasible_Problem_Detected ": "infeasible",
}

Progress = Callable[[int, float, float], None]   # (iteration, objective, constraint violation)


@dataclass(frozen=True)
class NlpResult:
    x: np.ndarray
    g: np.ndarray
    f: float
    status: str
    success: bool
    iterations: int
    solve_time: float
    ipopt_status: str
    lam_g: np.ndarray


class _IterationCallback(cs.Callback):
    """Called by IPOPT every iteration: forwards it to ``progress`` (if any) and
    asks IPOPT to stop (returns 1) when a stop was requested (solvers/stop.py)."""

    def __init__(self, nx, ng, progress: Progress | None, lbg, ubg):
        cs.Callback.__init__(self)
        self.nx, self.ng, self.progress = nx, ng, progress
        self.lbg, self.ubg = lbg, ubg
        self.it = 0
        self.construct("gaitopt_progress", {})

    def get_n_in(self):
        return cs.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return cs.nlpsol_out(i)

    def get_name_out(self, i):
        return "ret"

    def get_sparsity_in(self, i):
        n = cs.nlpsol_out(i)
        if n in ("f",):
            return cs.Sparsity.scalar()
        if n in ("x", "lam_x"):
            return cs.Sparsity.dense(self.nx)
        if n in ("g", "lam_g"):
            return cs.Sparsity.dense(self.ng)
        return cs.Sparsity(0, 0)

    def eval(self, arg):
        if self.progress is not None:
            names = cs.nlpsol_out()
            f = float(arg[names.index("f")])
            g = np.array(arg[names.index("g")]).ravel()
            viol = float(np.max(np.maximum(self.lbg - g, 0) + np.maximum(g - self.ubg, 0), initial=0.0))
            self.progress(self.it, f, viol)
        self.it += 1
        return [1 if stop.reason() else 0]


def ipopt_options(*, max_iter=3000, tol=1e-8, linear_solver="mumps", print_level: int = 0) -> dict:
    """casadi nlpsol options for IPOPT (the one place they are written)."""
    return {
        "expand": True,
        "print_time": False,
        "ipopt": {
            "max_iter": max_iter,
            "tol": tol,
            "linear_solver": linear_solver,
            "print_level": print_level,
            "sb": "yes",
            "mu_strategy": "adaptive",
            "nlp_scaling_method": "gradient-based",
            "bound_relax_factor": 1e-10,
        },
    }


def solve_nlp(nlp: dict, x0, lbx, ubx, lbg, ubg, *, max_iter=3000, tol=1e-8,
              linear_solver="mumps", progress: Progress | None = None,
              print_level: int = 0) -> NlpResult:
    opts = ipopt_options(max_iter=max_iter, tol=tol, linear_solver=linear_solver, print_level=print_level)
    cb = _IterationCallback(nlp["x"].shape[0], nlp["g"].shape[0], progress, lbg, ubg)
    opts["iteration_callback"] = cb
    stopper = stop.current()
    remaining = stopper.remaining() if stopper is not None else None
    if remaining is not None:   # the callback also checks the deadline every iteration
        opts["ipopt"]["max_wall_time"] = max(remaining, 1e-3)
    solver = cs.nlpsol("gaitopt", "ipopt", nlp, opts)
    t0 = time.perf_counter()
    sol = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
    elapsed = time.perf_counter() - t0
    if stopper is not None and stopper.hard:
        stopper.leave()       # the second signal's exception was swallowed inside IPOPT
    st = solver.stats()
    raw = st.get("return_status", "unknown")
    status = STATUS.get(raw, "error")
    if status != "optimal" and stop.reason():
        status = stop.reason()      # stopped on request: say so, not "error" or "user stop"
    return NlpResult(
        x=np.array(sol["x"]).ravel(), g=np.array(sol["g"]).ravel(), f=float(sol["f"]),
        status=status, success=(status == "optimal") and bool(st.get("success", False)),
        iterations=int(st.get("iter_count", -1)), solve_time=elapsed, ipopt_status=raw,
        lam_g=np.array(sol["lam_g"]).ravel())
