"""IPOPT through casadi: options, faithful status mapping, progress.

IPOPT's ``return_status`` maps onto gaitopt's statuses; only ``optimal`` is
success.  ``acceptable`` (converged to IPOPT's looser acceptable tolerances)
is reported as such and is *not* success.
"""
from __future__ import annotations

import dataclasses
import hashlib
import time
from dataclasses import dataclass
from typing import Callable

import casadi as cs
import numpy as np

from .. import stop
from ..timing import stage
from . import kkt_split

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
    lam_x: np.ndarray | None = None
    note: str = ""               # what was done besides one plain IPOPT run (a retry), if anything


def after(first: NlpResult, second: NlpResult, note: str) -> NlpResult:
    """``second``, a run begun after ``first`` was abandoned: the iterations and time of both,
    and ``note`` (why, what was done) ahead of ``second``'s own."""
    return dataclasses.replace(second, iterations=first.iterations + second.iterations,
                               solve_time=first.solve_time + second.solve_time, note=note + second.note)


# hessian_shift = "carry": each iteration's Hessian gets the previous iteration's total shift
# (ours plus the one IPOPT added, its ``regularization_size``) divided by CARRY_DIVISOR, so IPOPT's
# first, unshifted factorisation is refused less often.  Measured (bench/strategies.py): on ten
# electrical gaits no option was chosen on, 31 % less solve time and 31 % fewer factorisations at
# the same optima; on the positive-work cost at the same ten gaits 59 % fewer iterations, and
# cheaper optima at nine of them (dearer at one, +5.2 %); the default problem 8 %.  Four of the six
# positive-work gaits of the twelve-problem grid, on which IPOPT's options were chosen, land at
# dearer optima (up to 11 %).  Below CARRY_FLOOR the shift is dropped.
CARRY_DIVISOR, CARRY_FLOOR = 2.0, 1e-9


class _Shift(cs.Callback):
    """The Hessian shift carried between iterations: a scalar, read by the shifted Hessian
    (:func:`_shifted_hessian`) and set by the iteration callback."""

    def __init__(self):
        cs.Callback.__init__(self)
        self.value = 0.0
        self.construct("gaitopt_shift", {})

    def get_n_in(self):
        return 1

    def get_n_out(self):
        return 1

    def get_sparsity_in(self, i):
        return cs.Sparsity.scalar()

    def get_sparsity_out(self, i):
        return cs.Sparsity.scalar()

    def eval(self, arg):
        return [self.value]


def _shifted_hessian(hess: cs.Function, shift: _Shift) -> cs.Function:
    """``hess`` (nlpsol's ``hess_lag``: x, p, lam_f, lam_g → the Lagrangian's upper triangle)
    plus ``shift.value`` on the diagonal."""
    args = [cs.MX.sym(hess.name_in(i), hess.sparsity_in(i)) for i in range(hess.n_in())]
    nx = hess.sparsity_in(0).size1()
    out = hess(*args) + cs.diag(cs.repmat(shift(args[2]), nx, 1))   # (a Callback needs an input: lam_f)
    return cs.Function(hess.name() + "_shifted", args, [cs.triu(out)], hess.name_in(), hess.name_out())


class _IterationCallback(cs.Callback):
    """Called by IPOPT every iteration: forwards it to ``progress`` (if any) and
    asks IPOPT to stop (returns 1) when a stop was requested (stop.py), or when
    the solve has used up its ``budget``: that many iterations, or the time that many
    iterations take at the median pace of the ones so far (set per solve; see
    :meth:`NlpSolver.solve`); and, when ``watch`` is set, when one iteration took far longer
    than the median one (``stalled``: the linear solver's pathology, see STALL_FACTOR)."""

    def __init__(self, nx, ng, progress: Progress | None, lbg, ubg, n_p: int = 0):
        cs.Callback.__init__(self)
        self.nx, self.ng, self.n_p, self.progress = nx, ng, n_p, progress
        self.lbg, self.ubg = lbg, ubg
        self.it = 0
        self.first = 0                  # the number the progress reports for the first iteration
        self.budget: int | None = None
        self.over_budget = False
        self.watch, self.stalled = False, None     # stalled: (seconds of that iteration, median)
        self.stamps: list[float] = []
        self.shift: _Shift | None = None            # hessian_shift = "carry": the carried shift
        self.carried = 0                            # iterations of this solve that carried one
        self.solver: cs.Function | None = None      # the instance solving (its stats: IPOPT's shift)
        self.error: BaseException | None = None     # what ``progress`` raised (re-raised by the solve)
        self.construct("gaitopt_progress", {})

    def reset(self, progress, lbg, ubg, budget: int | None, first: int, watch: bool = False) -> None:
        self.progress, self.lbg, self.ubg = progress, np.asarray(lbg, float), np.asarray(ubg, float)
        self.it, self.first, self.budget, self.over_budget = 0, first, budget, False
        self.watch, self.stalled = watch, None
        self.error = None
        self.stamps = [time.perf_counter()]
        if self.shift is not None:
            self.shift.value, self.carried = 0.0, 0

    def _stall(self) -> tuple[float, float] | None:
        """(the last iteration's seconds, the median's) if it took longer than STALL_MIN_S and
        STALL_FACTOR times the median of the iterations so far (after STALL_AFTER of them)."""
        if not self.watch or len(self.stamps) <= STALL_AFTER + 1:
            return None
        steps = np.diff(self.stamps)
        last, median = float(steps[-1]), float(np.median(steps[:-1]))
        return (last, median) if last > max(STALL_MIN_S, STALL_FACTOR * median) else None

    def _spent(self) -> bool:
        if self.budget is None:
            return False
        if self.it > self.budget:           # called at the start point too: it - 1 iterations done
            return True
        steps = np.diff(self.stamps)
        return len(steps) >= 5 and self.stamps[-1] - self.stamps[0] > self.budget * float(np.median(steps))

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
        if n == "lam_p":
            return cs.Sparsity.dense(self.n_p)
        return cs.Sparsity(0, 0)

    def eval(self, arg):
        if self.progress is not None:
            names = cs.nlpsol_out()
            f = float(arg[names.index("f")])
            g = np.array(arg[names.index("g")]).ravel()
            viol = float(np.max(np.maximum(self.lbg - g, 0) + np.maximum(g - self.ubg, 0), initial=0.0))
            try:
                self.progress(self.first + self.it, f, viol)
            except BaseException as exc:      # the caller's own error: IPOPT stops, the solve re-raises it
                self.error = exc
                return [1]
        self.it += 1
        self.stamps.append(time.perf_counter())
        if self._spent():
            self.over_budget = True
        self.stalled = self.stalled or self._stall()
        if self.shift is not None and self.solver is not None:
            self._carry()
        return [1 if stop.reason() or self.over_budget or self.stalled else 0]

    def _carry(self) -> None:
        """The next iteration's own shift: this one's total (ours + IPOPT's) / CARRY_DIVISOR."""
        sizes = self.solver.stats().get("iterations", {}).get("regularization_size") or [0.0]
        total = (self.shift.value + float(sizes[-1])) / CARRY_DIVISOR
        self.shift.value = total if total > CARRY_FLOOR else 0.0
        self.carried += self.shift.value > 0.0


# An iteration that takes longer than STALL_MIN_S and STALL_FACTOR times the median one (after
# STALL_AFTER iterations) is MUMPS's pathology in IPOPT's restoration phase: thousands of delayed
# pivots, fronts of thousands of rows.  An infeasible gait (S 1.6 m, T 0.4 s) spent 55 of its
# 69 s in 20 iterations of 0.5-10 s each (the median: 24 ms); S 2.0 m, T 0.4 s on a 20 + 4 mesh
# took 65 s.  The solve is then begun again with MUMPS's pivot tolerance at 1e-8 (``robust``),
# which keeps the fronts small: 32 s and 10.5 s in all (the robust runs alone: 17 s and 3 s).
# Not the default: it moves feasible solves between local optima (positive work at S 0.8 m,
# T 0.4 s: 203.1 W against 181.7 W); the twelve grid problems never come near the threshold
# and keep their iterates with the watch on.
STALL_FACTOR, STALL_MIN_S, STALL_AFTER = 40.0, 1.0, 10


def ipopt_options(*, max_iter=3000, tol=1e-8, linear_solver="mumps", print_level: int = 0,
                  warm: bool = False, objective_scale: float = 1.0, robust: bool = False) -> dict:
    """casadi nlpsol options for IPOPT (the one place they are written).  ``warm``: for a
    start from a previous solution's primal and dual values (small initial barrier
    parameter, iterate kept close to the given point).  ``objective_scale``: IPOPT's
    ``obj_scaling_factor`` (the transcription's, from the robot's size).  ``robust``: a cold
    solve with MUMPS's pivot tolerance at 1e-8 (see STALL_FACTOR)."""
    opts = {
        "expand": False,        # the MX graph of mapped per-point Functions stays as it is
        "print_time": False,
        # no multipliers of the parameters, hence no 'nlp_grad': casadi would build it by MX AD
        # through f and g, which are calls of compiled functions without derivatives of their
        # own (the NLP brings grad_f, jac_g and hess_lag; nothing reads lam_p)
        "calc_lam_p": False,
        "no_nlp_grad": True,
        "ipopt": {
            "max_iter": max_iter,
            "tol": tol,
            "linear_solver": linear_solver,
            "print_level": print_level,
            "sb": "yes",
            "mu_strategy": "adaptive",
            "nlp_scaling_method": "gradient-based",
            "bound_relax_factor": 1e-10,
            # a ceiling on the adaptive barrier parameter: at the default (~1e4 here) the slow gait
            # (S 0.3 m, T 0.6 s) sat at it with dual infeasibility 1e11 and never converged
            "mu_max": 10.0,
            "obj_scaling_factor": float(objective_scale),
            # MUMPS's own row/column scaling, recomputed at every factorisation, is redundant after
            # the NLP's scaling: off, twelve default-mesh problems (electrical and positive-work at
            # six speeds) took 1288 iterations and 57 s instead of 1883 and 99 s, with the same
            # electrical optima (bench/holdout.py's grid)
            "mumps_scaling": 0,
            # MUMPS's workspace: 50 % above its estimate, not IPOPT's 1000 %: the default problem's
            # 72 MB allocation (16 MB used) was made and paged in at every factorisation; 4.4 ->
            # 4.05 s, the same iterates (IPOPT enlarges it and factorises again if ever short)
            "mumps_mem_percent": 50,
        },
    }
    if robust:
        opts["ipopt"]["mumps_pivtol"] = 1e-8
    if not warm:
        # IPOPT's heuristics for an infeasible problem (restoration entered sooner, left only after
        # more reduction of the violation): the slow test's infeasible case (2 N m torque limits)
        # is declared infeasible after 154 iterations and 3.6 s instead of 432 and 4.7 min, in which
        # MUMPS delayed up to 19 000 pivots; fifteen feasible problems (the twelve-problem grid,
        # paper, Kelly, Bolt) take the same iterates to the bit.  Not for warm starts: S 0.50 ->
        # 0.55 m took 66 iterations instead of 36
        opts["ipopt"]["expect_infeasible_problem"] = "yes"
    else:
        # barrier 1e-3 and pushes 1e-3, not 1e-6 / 1e-9: with the iterate kept at its bounds the
        # default problem's slacks could not move off them, and a second speed (S 0.50 -> 0.55 m)
        # took 225 iterations against 77 cold; now 35 (S 0.60: 81 against 121 cold; the paper
        # preset 6 against 7 before), measured.  (mu_init itself is read by the monotone strategy
        # only: with the adaptive one, 1e-2 and 1e-4 gave the same iterates to the bit; the pushes
        # are what matter)
        opts["ipopt"].update({
            "warm_start_init_point": "yes",
            "mu_init": 1e-3,
            "warm_start_bound_push": 1e-3,
            "warm_start_bound_frac": 1e-3,
            "warm_start_slack_bound_push": 1e-3,
            "warm_start_slack_bound_frac": 1e-3,
            "warm_start_mult_bound_push": 1e-3,
        })
    return opts


class NlpSolver:
    """One IPOPT solver for a parametric NLP ``{x, p, f, g}``: built once (the
    casadi set-up, mostly derivative generation), solved many times with other
    parameters, bounds and starting points.  A start with multipliers
    (``lam_x0``/``lam_g0``) uses a second, warm-start instance, and a cold solve whose linear
    algebra stalls is begun again on a third, robust one; both are built on first use.
    ``hessian_shift = "carry"``: every instance's Hessian carries the previous iteration's shift
    (CARRY_DIVISOR), reset to zero at the start of each solve.  ``kkt_partition``: ``(lbx, ubx,
    lbg, ubg) -> partition`` of the KKT system for solvers/kkt_split.py (None: factorised whole)."""

    def __init__(self, nlp: dict, *, max_iter=3000, tol=1e-8, linear_solver="mumps", print_level: int = 0,
                 derivatives: dict | None = None, objective_scale: float = 1.0, hessian_shift: str = "carry",
                 kkt_partition: Callable | None = None):
        if hessian_shift not in ("ipopt", "carry"):
            raise ValueError(f"hessian_shift: {hessian_shift!r} is neither 'ipopt' nor 'carry'")
        self.nlp = nlp
        self.derivatives = dict(derivatives or {})     # nlpsol's jac_g / hess_lag, if the NLP brings them
        self.kw = dict(max_iter=max_iter, tol=tol, linear_solver=linear_solver, print_level=print_level,
                       objective_scale=objective_scale)
        self.nx, self.ng = nlp["x"].shape[0], nlp["g"].shape[0]
        n_p = nlp["p"].shape[0] if "p" in nlp else 0
        self.callback = _IterationCallback(self.nx, self.ng, None, np.zeros(self.ng), np.zeros(self.ng), n_p)
        if hessian_shift == "carry" and "hess_lag" in self.derivatives:
            self.callback.shift = _Shift()
            self.derivatives["hess_lag"] = _shifted_hessian(self.derivatives["hess_lag"], self.callback.shift)
        self._solvers: dict[str, cs.Function] = {}
        self._instance("cold")
        # kkt_split: (lbx, ubx, lbg, ubg) -> the KKT partition (None: factorised whole)
        self.kkt_partition = kkt_partition
        self._partitions: dict[bytes, np.ndarray] = {}

    def _split(self, lbx, ubx, lbg, ubg) -> None:
        """Registers this solve's KKT partition with solvers/kkt_split.py (the whole system when
        there is none, or when the split is off for this solver but on in the process)."""
        if self.kkt_partition is None:
            if kkt_split.installed():
                kkt_split.register(kkt_split.whole(kkt_split.kkt_rows(lbx, ubx, lbg, ubg)))
            return
        if not kkt_split.enable():
            return
        key = hashlib.sha1(np.packbits(np.concatenate([np.asarray(lbx) == np.asarray(ubx),
                                                        np.asarray(lbg) == np.asarray(ubg)])).tobytes()).digest()
        if key not in self._partitions:
            part = self.kkt_partition(lbx, ubx, lbg, ubg)
            self._partitions[key] = part if part is not None else kkt_split.whole(
                kkt_split.kkt_rows(lbx, ubx, lbg, ubg))
        kkt_split.register(self._partitions[key])

    def _instance(self, kind: str) -> cs.Function:
        """``cold``, ``warm`` or ``robust`` (cold, MUMPS's pivot tolerance 1e-8)."""
        if kind not in self._solvers:
            opts = ipopt_options(warm=kind == "warm", robust=kind == "robust", **self.kw)
            opts["iteration_callback"] = self.callback
            opts.update(self.derivatives)
            with stage("nlp setup"):
                self._solvers[kind] = cs.nlpsol(f"gaitopt_{kind}", "ipopt", self.nlp, opts)
        return self._solvers[kind]

    def solve(self, x0, lbx, ubx, lbg, ubg, p=None, *, lam_x0=None, lam_g0=None,
              progress: Progress | None = None, budget: int | None = None,
              first_iteration: int = 0, robust: bool = False) -> NlpResult:
        """One solve.  ``budget``: stop after that many iterations, or after the time that
        many take at the pace of the first ones (status ``over-budget``); ``first_iteration``:
        the number ``progress`` gives the first iteration (a retry continues the count).
        A cold solve whose iteration stalls (STALL_FACTOR) is begun again from ``x0`` on the
        robust instance, within what is left of ``budget``; the result's ``note`` says so, and its
        counts include both runs."""
        warm = lam_g0 is not None
        solver = self._instance("robust" if robust else "warm" if warm else "cold")
        cb = self.callback
        cb.reset(progress, lbg, ubg, budget, first_iteration, watch=not warm and not robust)
        cb.solver = solver
        args = dict(x0=x0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        if p is not None:
            args["p"] = p
        if warm:
            args["lam_g0"] = lam_g0
            args["lam_x0"] = lam_x0 if lam_x0 is not None else np.zeros(self.nx)
        stopper = stop.current()
        t0 = time.perf_counter()
        with stage("solver"):
            self._split(lbx, ubx, lbg, ubg)
            sol = solver(**args)
        elapsed = time.perf_counter() - t0
        if stopper is not None and stopper.hard:
            stopper.leave()       # the second signal's exception was swallowed inside IPOPT
        if cb.error is not None:  # ``progress`` raised: its exception, not a status
            error, cb.error = cb.error, None
            raise error
        st = solver.stats()
        raw = st.get("return_status", "unknown")
        status = STATUS.get(raw, "error")
        if status != "optimal" and stop.reason():
            status = stop.reason()      # stopped on request: say so, not "error" or "user stop"
        elif status != "optimal" and cb.over_budget:
            status = "over-budget"
        res = NlpResult(
            x=np.array(sol["x"]).ravel(), g=np.array(sol["g"]).ravel(), f=float(sol["f"]),
            status=status, success=(status == "optimal") and bool(st.get("success", False)),
            iterations=int(st.get("iter_count", -1)), solve_time=elapsed, ipopt_status=raw,
            lam_g=np.array(sol["lam_g"]).ravel(), lam_x=np.array(sol["lam_x"]).ravel())
        stalled = cb.stalled
        if stalled and not res.success and not stop.reason():
            again = self.solve(x0, lbx, ubx, lbg, ubg, p, progress=progress, robust=True,
                               first_iteration=first_iteration + res.iterations + 1,
                               budget=None if budget is None else max(budget - res.iterations, 1))
            res = after(res, again, f"IPOPT's linear solves stalled (iteration {res.iterations} took "
                                    f"{stalled[0]:.1f} s, the median {1e3 * stalled[1]:.0f} ms); begun again "
                                    "with MUMPS's pivot tolerance at 1e-8: ")
        return res

