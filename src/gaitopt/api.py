"""``gaitopt.solve(config) -> Solution``: the one entry point; the CLI is a thin layer."""
from __future__ import annotations

import copy
import dataclasses
import math
import os
import threading
import weakref
from pathlib import Path
from types import MappingProxyType

from . import apiargs, timing
from . import config as _config
from .config import Config
from .errors import ConfigError, show
from .methods import METHODS
from .problem.gait import GaitProblem
from .results.solution import Solution, build_solution
from .results.verify import prepare as prepare_verification
from .solvers.ipopt import NlpSolver, Progress, after
from .stop import Stopper
from .starts import solve_from_starts, start_problem
from .timing import stage
from .transcription import stride


def _message(res, s) -> str:
    msg = f"IPOPT: {res.ipopt_status}"
    if res.status == "interrupted":
        msg = "IPOPT stopped by a signal (Ctrl-C or SIGTERM)"
    elif res.status == "time-limit":
        msg = f"IPOPT stopped at the wall-clock limit solver.max_time = {s.max_time} s"
    return res.note + msg


def _collocation_solution(problem: GaitProblem, tr, res, p, starts: tuple = (), fixed: Solution | None = None
                          ) -> Solution:
    """The Solution of IPOPT's result ``res`` on ``tr``.  With design variables (config.Design)
    it is verified and reported against ``problem`` with the optimised design written in
    (:func:`_written_in`), and its ``design`` holds the values (and, given ``fixed``, the fixed
    design's solution, the saving against it)."""
    s = problem.config.solver
    worst = tr.cons.worst(res.g)
    msg = _message(res, s)
    if not res.success:
        msg += f"; worst violated constraint: {worst[0]} ({worst[1]:.3g})"
    reg = problem.config.cost.regularization * tr.regularization_value(res.x, p)
    raw = tr.unpack(res.x)
    if res.success and res.lam_x is not None:
        # what each limit costs, from IPOPT's multipliers (the Solution's binding_limits)
        from .transcription.sensitivity import limit_sensitivities

        raw["limits"] = limit_sensitivities(problem, tr, res.x, res.lam_x, res.lam_g, p)
    design = rec = None
    if "step_period" in raw and stride.optimal(problem):   # verified and reported at the solved S and T
        rec = stride.record(problem, raw)
        problem = stride.written_in(problem, raw)
    if "design" in raw:
        problem, design = _written_in(problem, raw, fixed)
    return build_solution(problem, raw, status=res.status, success=res.success,
                          solver="collocation", iterations=res.iterations, solve_time=res.solve_time,
                          objective=res.f, worst_constraint=worst, message=msg, regularization=reg,
                          starts=starts, design=design, stride=rec)


def _written_in(problem: GaitProblem, raw: dict, fixed: Solution | None) -> tuple[GaitProblem, dict]:
    """The problem with the optimised design of ``raw`` written in as fixed values
    (transcription/design.py: written_in), whose dynamics, costs and limits the verification and
    the reports use, and the Solution's ``design`` record: what was optimised, the optimised and
    the configured values, and with ``fixed`` (the fixed design's Solution) its cost and the saving."""
    from .costs import UNITS
    from .results.solution import mean_costs
    from .transcription.design import fixed_problem

    cfg = problem.config
    values = raw["design"]
    star = fixed_problem(problem, values)
    configured: dict = {}
    if "gear_ratio" in values:
        configured["gear_ratio"] = {t: problem.robot.drive_table[t].gear_ratio for t in values["gear_ratio"]}
    if "springs" in values:
        configured["springs"] = {t: {"stiffness": problem.robot.actuator_table[t].spring_stiffness,
                                     "rest_angle": problem.robot.actuator_table[t].spring_rest_angle}
                                 for t in values["springs"]}
    record = {"optimized": list(cfg.design.optimize), **values, "configured": configured}
    if fixed is not None:
        name = cfg.cost.name
        cost, theirs = mean_costs(star, raw)[name], float(fixed.costs[name])
        record["fixed_design"] = {
            "cost": theirs, "unit": UNITS[name], "status": fixed.status, "verified": fixed.verified,
            "iterations": fixed.iterations,
            "how": "solved from scratch (its own starts), the design then optimised from its own starts and "
                   "from this optimum"}
        record["saving"] = {"value": theirs - cost, "unit": UNITS[name],
                            "relative": (theirs - cost) / theirs if theirs else float("nan")}
    return star, record


def solve_collocation(problem: GaitProblem, progress: Progress | None = None,
                      guess: dict | None = None, mesh: dict | None = None) -> Solution:
    """Hermite–Simpson collocation + IPOPT (exact Hessian), from the config's starts
    (starts.py: the built-in guess, other costs' optima), or from ``guess`` (raw arrays on
    ``mesh``) alone.  Without a guess and mesh the built NLPs are reused from an earlier
    solve of the same problem in this thread (:func:`_built`)."""
    from .transcription.collocation import build

    prepare_verification(problem)            # a first run's verifier compile, beside IPOPT
    if guess is None and mesh is None and problem.config.design.optimize:
        return _solve_design(problem, progress)
    if guess is None and mesh is None:
        screened = _screened(problem)
        tr, res, p, starts = _from_scratch(screened or problem, progress)
        if screened is not None and res.status not in ("interrupted", "time-limit"):
            tr, res, p, starts = _drive_limits_checked(problem, tr, res, p, starts, progress)
        return _collocation_solution(problem, tr, res, p, starts)
    with stage("transcription"):
        tr = build(problem, guess, mesh)
    p = tr.parameter_values(problem)
    res = _runner(_nlp_solver(tr, problem.config.solver), tr, p, progress)(tr.layout.guess, 0)
    return _collocation_solution(problem, tr, res, p)


def _from_scratch(problem: GaitProblem, progress: Progress | None):
    """``problem`` solved from its config's starts on its cached NLP (:func:`_built`):
    (transcription, NlpResult, parameter values, start records)."""
    tr, nlp, _ = _built(problem)
    p = tr.parameter_values(problem)

    def built(cost):
        other = start_problem(problem, cost)
        other_tr, other_nlp, _ = _built(other)
        return other, other_tr, _runner(other_nlp, other_tr, other_tr.parameter_values(other), progress)
    res, starts = solve_from_starts(problem, tr, _runner(nlp, tr, p, progress), built)
    return tr, res, p, starts


# a screened solution keeps the drive limits where every ratio is within 1 + this (the rows'
# bounds relaxed as IPOPT's bound_relax_factor and constraint tolerance relax any other row)
SCREEN_TOL = 1e-6


def _screened(problem: GaitProblem) -> GaitProblem | None:
    """``problem`` without its drive limits' rows (``solver.screen_drive_limits``), or None where
    it has none to leave out.  Why: the rows (three per interval and joint for a voltage) are a
    third of the NLP's inequality rows and about 25 % of a default solve's time, and at most
    gaits no drive is near its voltage or current (the default: 40 % of the supply)."""
    from .transcription.actuation import drive_limit_list
    from .transcription.collocation import speed_limited_joints

    c = problem.config.constraints
    clear = c.clearance and c.clearance_between_points
    if not problem.config.solver.screen_drive_limits or not (drive_limit_list(problem)
                                                             or len(speed_limited_joints(problem)) or clear):
        return None
    import copy

    # the speed limits' rows between the points (collocation.speed_between_rows) are screened the
    # same way: with them in the NLP from the start, the default walk took 3212 iterations
    # instead of 172 (none of them active); the knots keep their bounds, the midpoints get theirs back.
    # And the feet's clearance rows between the points (transcription/clearance.py): in the NLP from
    # the start, the default run took 111 iterations instead of 81 to the same optimum, and the warm
    # re-solves of the coarse run with a torque-rate limit ±0.3 % (tests/test_sensitivity.py) landed
    # on neighbouring optima
    out = copy.copy(problem)
    out.config = dataclasses.replace(problem.config, constraints=dataclasses.replace(
        c, drive_limits=False, speed_between_points=False, clearance_between_points=False))
    return out


def _drive_limits_checked(problem: GaitProblem, tr, res, p, starts: tuple, progress: Progress | None,
                          full=None):
    """The screened solve's result ``res`` (on ``tr``; ``starts`` its start records) for
    ``problem``, whose drive limits are checked at the rows' points
    (transcription/actuation.py: drive_limit_excess): kept where every one holds; where one
    breaks, the NLP with the rows solved from that solution (its iterations and time added to
    the result and to the kept start's record).  A screened solve that did not converge is
    returned as it is, its message saying the rows were left out: with them the NLP is only
    tighter.  ``full``: () -> (transcription, NlpSolver) of ``problem`` with the rows (default: the
    thread's cached build, :func:`_built`).  Returns (transcription, result, p, starts)."""
    from .transcription.actuation import drive_limit_excess
    from .transcription.clearance import SLACK, between_margin
    from .transcription.collocation import speed_between_excess
    from .transcription.warmstart import raw_on_mesh

    raw = tr.unpack(res.x)
    period = stride.solved_period(problem, raw)
    worst = drive_limit_excess(problem, raw, period)
    speed = speed_between_excess(problem, raw, period)
    clear = between_margin(problem, raw)
    clear_ok = clear >= -SLACK * (1.0 + SCREEN_TOL)
    if not res.success or (max(worst, speed) <= 1.0 + SCREEN_TOL and clear_ok):
        note = (f"drive limits checked on the solution: inactive (largest ratio {worst:.3g}); " if res.success
                else f"solved without the drive limits' rows (solver.screen_drive_limits; largest ratio "
                     f"{worst:.3g}); ")
        if res.success and speed > 0:
            note += f"speed limits between the points checked: inactive (largest ratio {speed:.3g}); "
        if res.success and math.isfinite(clear):
            note += f"foot clearance between the points checked: held (least control point {clear:.3g} m); "
        return tr, dataclasses.replace(res, note=res.note + note), p, starts
    # only a drive limit broken: the re-solve without the rows between the points, which are added (a
    # third solve) only where its solution breaks one (the default walk at 120 stance intervals ended
    # at IPOPT's acceptable level, not optimal, with both sets of rows in its re-solve)
    c = problem.config.constraints
    between = c.speed_between_points or (c.clearance and c.clearance_between_points)
    drives_only = full is None and speed <= 1.0 + SCREEN_TOL and clear_ok and between
    if drives_only:
        first_problem = copy.copy(problem)
        first_problem.config = dataclasses.replace(problem.config, constraints=dataclasses.replace(
            c, speed_between_points=False, clearance_between_points=False))
        full_tr, nlp = _built(first_problem)[:2]
    else:
        full_tr, nlp = full() if full is not None else _built(problem)[:2]
    full_p = full_tr.parameter_values(problem)
    x0 = full_tr.pack(raw_on_mesh(problem, raw, full_tr.mesh), problem)
    first_iteration = res.iterations + len(starts) + sum(r["start_iterations"] > 0 for r in starts)
    again = _runner(nlp, full_tr, full_p, progress)(x0, first_iteration)
    broken = (f"a drive limit broken, largest ratio {worst:.4g}" if worst > 1.0 + SCREEN_TOL else
              f"a speed limit broken between the points, largest ratio {speed:.4g}"
              if speed > 1.0 + SCREEN_TOL else
              f"a foot's clearance broken between the points, least control point {clear:.4g} m")
    note = (f"solved without the drive limits' and between-point speed and clearance rows first "
            f"({res.iterations} iterations; {broken}), then with them from that solution: " if not drives_only else
            f"solved without the drive limits' rows first ({res.iterations} iterations; {broken}), then "
            f"with them from that solution: ")
    if drives_only and again.success:
        raw2 = full_tr.unpack(again.x)
        speed2 = speed_between_excess(problem, raw2, stride.solved_period(problem, raw2))
        clear2 = between_margin(problem, raw2)
        if speed2 > 1.0 + SCREEN_TOL or clear2 < -SLACK * (1.0 + SCREEN_TOL):
            full_tr, nlp = _built(problem)[:2]
            full_p = full_tr.parameter_values(problem)
            x0 = full_tr.pack(raw_on_mesh(problem, raw2, full_tr.mesh), problem)
            third = _runner(nlp, full_tr, full_p, progress)(x0, first_iteration + again.iterations)
            what = (f"a speed limit then broken between the points (largest ratio {speed2:.4g})"
                    if speed2 > 1.0 + SCREEN_TOL else
                    f"a foot's clearance then broken between the points (least control point {clear2:.4g} m)")
            again = after(again, third, f"{what}, solved with those rows too from that solution: ")
    # the kept start's record: its solve goes on with the rows (its objective the re-solve's)
    starts = tuple(dict(r, iterations=r["iterations"] + again.iterations, objective=float(again.f),
                        solve_time_s=r["solve_time_s"] + again.solve_time, status=again.status) if r["kept"] else r
                   for r in starts)
    return full_tr, after(res, again, res.note + note), full_p, starts


def _solve_design(problem: GaitProblem, progress: Progress | None) -> Solution:
    """A solve with design variables (config.Design): the fixed design (``design.optimize``
    emptied) from scratch, as any solve; then the design's NLP from its own starts (starts.py:
    e.g. torque-squared's optimum with the design free) and from the fixed design's optimum
    (start ``fixed-design``: primal values, the design variables at their configured values, a
    feasible start), the lower converged objective kept.  Both are needed: from the fixed
    optimum IPOPT can stay near the configured design (gear ratios and springs on the default
    mesh: 103.5 W against 45.2 W from torque-squared's optimum), and from the starts it can end
    dearer.  Iterations and time count every solve."""
    import copy

    from .results.solution import mean_costs

    fixed_problem = copy.copy(problem)
    fixed_problem.config = dataclasses.replace(problem.config, design=dataclasses.replace(
        problem.config.design, optimize=[]))
    fixed = solve_collocation(fixed_problem, progress)
    if fixed.status in ("interrupted", "time-limit"):
        return dataclasses.replace(fixed, message=f"stopped ({fixed.status}) while solving the fixed design, "
                                   "before the design was optimised; " + fixed.message)
    tr, nlp, _ = _built(problem)
    p = tr.parameter_values(problem)
    run = _runner(nlp, tr, p, progress)

    def built(cost):
        other = start_problem(problem, cost)
        other_tr, other_nlp, _ = _built(other)
        return other, other_tr, _runner(other_nlp, other_tr, other_tr.parameter_values(other), progress)
    res, starts = solve_from_starts(problem, tr, run, built, first_iteration=fixed.iterations + 1)
    name = problem.config.cost.name
    warm = None
    if res.status not in ("interrupted", "time-limit"):
        warm = run(tr.pack(fixed.raw, problem), fixed.iterations + res.iterations + 2)
    rec = {"start": "fixed-design", "status": warm.status if warm else "not-run",
           "objective": float(warm.f) if warm else float("nan"), "cost": None,
           "iterations": warm.iterations if warm else 0, "solve_time_s": warm.solve_time if warm else 0.0,
           "start_iterations": fixed.iterations, "start_solve_time_s": fixed.solve_time_s, "kept": False}
    spent = fixed.iterations + res.iterations + rec["iterations"]
    spent_s = fixed.solve_time_s + res.solve_time + rec["solve_time_s"]
    if warm is not None and warm.success and (not res.success or warm.f < res.f):
        starts = tuple(dict(r, kept=False, cost=mean_costs(problem, tr.unpack(res.x))[name]) if r["kept"] else r
                       for r in starts) + (dict(rec, kept=True),)
        res, kept = warm, "the fixed design's optimum"
    else:
        if warm is not None:
            rec["cost"] = mean_costs(problem, tr.unpack(warm.x))[name]
        starts, kept = tuple(starts) + (rec,), "its own starts"
    note = (f"design optimised (kept the solve from {kept}; the fixed design solved from scratch first: "
            f"{fixed.status}, {fixed.iterations} iterations); ")
    res = dataclasses.replace(res, iterations=spent, solve_time=spent_s, note=note + res.note)
    return _collocation_solution(problem, tr, res, p, starts, fixed=fixed)


def solve_adjoint(problem: GaitProblem, progress: Progress | None = None, *, options=None,
                  x0=None) -> Solution:
    """The paper's adjoint gradients + conjugate gradients (transcription/adjoint.py:
    ``run_adjoint``, its ``Options`` and start ``x0``), its result as a Solution."""
    from .transcription.adjoint import run_adjoint

    raw, fields = run_adjoint(problem, progress, options=options, x0=x0)
    return build_solution(problem, raw, **fields)


def _runner(nlp, tr, p, progress, budget: int | None = None):
    """``(x0, first_iteration) -> NlpResult``: a cold solve of ``tr``'s NLP at parameters ``p``
    (``budget``: its iterations, or their time at the pace of the first ones; None: max_iter)."""
    lay, cons = tr.layout, tr.cons
    return lambda x0, first: nlp.solve(x0, lay.lb, lay.ub, cons.lb, cons.ub, p, progress=progress,
                                       first_iteration=first, budget=budget)


def _nlp_solver(tr, s: _config.Solver):
    """The IPOPT instance of transcription ``tr`` with the config's solver settings ``s`` (the
    one place they are passed on)."""
    return NlpSolver(tr.nlp(), max_iter=s.max_iter, tol=s.tol, linear_solver=s.linear_solver,
                     derivatives=tr.derivatives, objective_scale=tr.objective_scale,
                     hessian_shift=s.hessian_shift,
                     kkt_partition=_kkt_partition(tr) if s.kkt_split and s.linear_solver == "mumps" else None)


def _kkt_partition(tr):
    """``(lbx, ubx, lbg, ubg) -> partition`` of the KKT systems of ``tr`` (solvers/kkt_split.py)."""
    from .solvers import kkt_split

    points, (rows, cols) = tr.ring_points(), tr.jacobian_structure()
    return lambda lbx, ubx, lbg, ubg: kkt_split.partition(points, rows, cols, lbx, ubx, lbg, ubg)


_BUILT = threading.local()      # per thread: key → (Transcription, NlpSolver), the latest 8 (problems and their starts)


def _built(problem: GaitProblem):
    """The transcription and IPOPT instance of ``problem``, built once per thread for
    everything but the step length and period (NLP parameters, as in :class:`Solver`):
    a process that solves one robot at many speeds builds it once.  The key is the
    whole resolved config without those two, and the URDF text.  Returns
    (transcription, NlpSolver, built now)."""
    import hashlib
    import json

    from .transcription.collocation import build

    d = _config.to_dict(problem.config)
    d["gait"] = {k: v for k, v in d["gait"].items() if k not in ("step_length", "step_period")}
    key = hashlib.sha256((json.dumps(d, sort_keys=True, default=repr) + problem.urdf).encode()).hexdigest()
    cache = _BUILT.__dict__.setdefault("cache", {})
    if key in cache and _upgraded(cache[key][0]):
        del cache[key]        # built on tcc's code, whose optimised build is now in the cache: once more
    if key in cache:
        cache[key] = cache.pop(key)                     # most recently used last
        return (*cache[key], False)
    with stage("transcription"):
        tr = build(problem)
    nlp = _nlp_solver(tr, problem.config.solver)
    cache[key] = (tr, nlp)
    while len(cache) > 8:
        cache.pop(next(iter(cache)))
    return tr, nlp, True


def _upgraded(tr) -> bool:
    """Whether ``tr``'s compiled derivatives (tcc's) now have an optimised build in the cache
    (transcription/jit.py: OPT_FLAGS), which a build would load: about 0.2 s of a default solve."""
    return tr.compiled is not None and tr.compiled.upgrade_landed()


# A warm start (primal and dual values of a previous solution) that has not converged within
# this many iterations, or within the time that many take at its first iterations' pace, is
# abandoned for a cold solve from the built-in guess.  Measured from the default problem's
# solution (electrical and positive work, eight other (S, T) each): converging warm starts took
# 36-395 iterations, those beyond ~150 no faster than cold (66-142 electrical, 104-620 positive
# work) and sometimes to a dearer optimum (S 0.8 m, T 0.4 s: 497.5 W warm, 495.1 W cold); one
# took 259 iterations and 94 s (IPOPT's restoration phase made MUMPS iterations 0.5-3 s each),
# and an infeasible speed (S 1.6 m, T 0.4 s) ran 3000 iterations and 13.5 min; with the budget
# it ends "infeasible" after 41 s (the cold solve's stalled linear algebra: solvers/ipopt.py).
WARM_BUDGET = 200


class Solver:
    """One built collocation NLP for a robot, gait schedule, limits and mesh,
    solved for many step lengths and periods (the NLP's parameters)::

        solver = gaitopt.Solver("robot.toml")
        a = solver.solve()                                  # from scratch: the config's starts
        b = solver.solve(step_length=0.55, step_period=0.5) # warm: from a's primal and dual values
        c = solver.solve(step_length=0.6, guess=a)          # warm from a (its multipliers too)
        d = solver.solve(step_length=0.6, guess="cold")     # from scratch at the new gait

    The transcription and IPOPT's set-up are paid once; a warm start reuses the
    previous solution's multipliers (IPOPT's warm-start mode), and so does a
    guess that is any solution this Solver returned (while it is alive).  Any other guess
    ``Solution`` (another mesh: resampled onto this one) gives the primal values only.
    A solve from scratch starts as ``solver.starts`` says (starts.py: the built-in guess,
    other costs' optima, solved with Solvers of their own on a coarser mesh, START_SHARE of
    the intervals, built on first use).
    A warm start (the previous solution, or any guess but "cold": primal and dual values or
    primal only) that fails, or has not converged within ``WARM_BUDGET`` iterations (or their
    time), is solved again from scratch (unless ``fallback=False``); the Solution's message
    says so, and its iterations and solve time count both attempts."""

    def __init__(self, config: Config | dict | str | Path | None = None, *, mesh: dict | None = None):
        base_dir = Path(config).parent if isinstance(config, (str, os.PathLike)) else None
        self._base_dir = base_dir
        self._variants: dict[str, tuple] = {}       # settings (JSON) → (GaitProblem, Transcription)
        cfg = _config_of(config)
        _config.validate(cfg)
        if cfg.solver.name != "collocation":
            raise ConfigError("solver.name", f"Solver builds the collocation NLP; got {cfg.solver.name!r} "
                              "(use gaitopt.solve for the adjoint method)")
        with timing.collect() as times:
            with stage("model"):
                problem = GaitProblem(cfg, base_dir)
            self._setup(problem, apiargs.mesh(mesh, problem.phases))
        self.build_timings = MappingProxyType(dict(times))

    def _setup(self, problem: GaitProblem, mesh: dict | None) -> None:
        from .transcription.collocation import build

        self.problem = problem
        # the NLP without the drive limits' rows (solver.screen_drive_limits), checked after each solve
        screened = _screened(problem)
        self._screening = screened is not None
        self._full: dict[str, tuple] = {}       # settings (JSON) → (Transcription, NlpSolver) with the rows
        with stage("transcription"):
            self.transcription = build(screened or problem, mesh=mesh)
        self._nlp = _nlp_solver(self.transcription, problem.config.solver)
        self._last = None       # (Solution, NlpResult) of the previous solve
        # id → (weak reference to a Solution of ours, its NlpResult), while the Solution lives
        self._made: dict[int, tuple] = {}
        self._others: dict[str, Solver] = {}    # cost → the Solver of the optimum that starts a solve

    def _other(self, cost: str) -> "Solver":
        """The Solver of this one's problem with ``cost`` minimised, on the coarser uniform mesh
        of a start from this one's mesh (built on first use; a start of a solve from scratch:
        starts.py)."""
        if cost not in self._others:
            other = Solver.__new__(Solver)
            other._base_dir, other._variants = self._base_dir, {}
            other._setup(start_problem(self.problem, cost, self.mesh), None)
            self._others[cost] = other
        return self._others[cost]

    def _from_starts(self, problem: GaitProblem, tr, p, settings, progress, first_iteration=0, budget=None):
        """A solve of ``problem`` (on ``tr``, parameters ``p``) from its config's starts, each of
        its NLP solves within ``budget`` (None: solver.max_iter)."""
        gait = problem.config.gait

        def built(cost):
            other = self._other(cost)
            base, other_tr = other._variant(settings)
            other_problem = base.with_gait(gait.step_length, gait.step_period)
            return other_problem, other_tr, _runner(other._nlp, other_tr, other_tr.parameter_values(other_problem),
                                                    progress, budget)
        return solve_from_starts(problem, tr, _runner(self._nlp, tr, p, progress, budget), built,
                                 first_iteration=first_iteration)

    def _with_rows(self, problem: GaitProblem, settings: dict | None) -> tuple:
        """(Transcription, NlpSolver) of ``problem`` with the drive limits' rows, on this Solver's
        mesh: built the first time a screened solution breaks one (per settings)."""
        import json

        from .transcription.collocation import build

        key = json.dumps(settings or {}, sort_keys=True, default=repr)
        if key not in self._full:
            with stage("transcription"):
                tr = build(problem, mesh=self.transcription.mesh)
            self._full[key] = (tr, _nlp_solver(tr, problem.config.solver))
        return self._full[key]

    @property
    def mesh(self) -> dict:
        return self.transcription.mesh

    def _variant(self, settings: dict | None):
        """The problem and transcription for ``settings`` laid over the Solver's config: the
        same NLP functions (checked), other bounds or parameter values.  A change of the NLP
        itself is a ConfigError that names what it changes."""
        import json

        from .transcription.collocation import build

        if not settings:
            return self.problem, self.transcription
        base = self.problem.config
        cfg = _config.with_settings(base, settings)
        _config.validate(cfg)
        if cfg.solver != base.solver:
            raise ConfigError("settings.solver", "the solver's options are fixed when a Solver is built; "
                              "make a new gaitopt.Solver for other ones")
        key = json.dumps(_config.to_dict(cfg), sort_keys=True, default=repr)
        if key not in self._variants:
            problem = GaitProblem(cfg, self._base_dir)
            # built uncompiled: only its bounds, parameters and layout are used, and a change that
            # is refused below must not compile a library first
            plain = GaitProblem(dataclasses.replace(cfg, solver=dataclasses.replace(cfg.solver, jit=False)),
                                self._base_dir)
            if self._screening:
                plain = _screened(plain) or plain
            with stage("transcription"):
                tr = build(plain, mesh=self.transcription.mesh)
            what = self.transcription.differs_from(tr, tr.parameter_values(problem))
            if what is not None:
                raise ConfigError("settings", f"{show(settings)} changes {what} of the NLP, "
                                  "which a built Solver keeps; only bounds and parameters can change "
                                  "(torque, speed and joint limits, friction coefficient, swing height, Joule "
                                  "coefficients, regularisation, step length and period): make a new "
                                  "gaitopt.Solver for this one")
            self._variants[key] = (problem, tr)
            while len(self._variants) > 8:
                self._variants.pop(next(iter(self._variants)))
        return self._variants[key]

    def _start(self, problem: GaitProblem, guess, tr, full=None):
        """x0 (and multipliers for a warm start) for ``problem`` on ``tr`` from ``guess``
        (None: the previous solve's solution), and whether they are of ``full()``'s NLP (the
        screened rows in: a solution that needed them; ``full``: () -> (Transcription, NlpSolver))."""
        from .transcription.warmstart import raw_on_mesh

        def ours(res):       # its multipliers too, on the NLP that has its rows
            if res.lam_g is None:
                return res.x, None, None, False
            if len(res.lam_g) == tr.cons.size:
                return res.x, res.lam_x, res.lam_g, False
            if full is not None and len(res.lam_g) == full()[0].cons.size:
                return res.x, res.lam_x, res.lam_g, True
            return res.x, None, None, False
        if guess is None:
            return ours(self._last[1])
        made = self._made.get(id(guess))
        if made is not None and made[0]() is guess:    # one of ours: its primal and dual values
            return ours(made[1])
        raw = guess.raw if isinstance(guess, Solution) else guess
        return tr.pack(raw_on_mesh(problem, raw, tr.mesh), problem), None, None, False

    def solve(self, step_length: float | None = None, step_period: float | None = None, *,
              guess=None, progress: Progress | None = None, settings: dict | None = None,
              fallback: bool = True, cold_budget: int | None = None) -> Solution:
        """The optimal gait at ``step_length`` (m) and ``step_period`` (s) (unset: the
        config's).  ``guess``: None (the previous solve's solution with its multipliers,
        or from scratch on the first solve), a Solution or raw dict, or "cold" (from scratch:
        the config's ``solver.starts``).
        ``settings``: a table laid over the Solver's config for this solve, as in the TOML
        file (``{"robot": {"knee": {"torque_limit": 200}}}``); it may change bounds and NLP
        parameters only (limits, friction, swing height, Joule coefficients, regularisation),
        which is checked: anything else is a ConfigError.
        ``fallback``: a warm start (from any guess but "cold") that fails or has not converged
        within ``WARM_BUDGET`` iterations is solved again from scratch (True), or returned as it
        ended (False: the caller chooses the next start, as a sweep does).
        ``cold_budget``: the iterations each NLP solve from scratch may take, or the time that many
        take at the pace of its first ones (status ``over-budget`` beyond; a sweep's cold attempts
        have ``sweep.point.COLD_BUDGET``); None: ``solver.max_iter``."""
        if not isinstance(fallback, bool):
            raise ConfigError("fallback", f"expected True or False, got {show(fallback)}")
        if cold_budget is not None and (isinstance(cold_budget, bool) or not isinstance(cold_budget, int)
                                        or cold_budget < 1):
            raise ConfigError("cold_budget", f"expected a positive whole number of iterations or None, got "
                              f"{show(cold_budget)}")
        step_length = apiargs.length("step_length", step_length, "m")
        step_period = apiargs.length("step_period", step_period, "s")
        apiargs.progress(progress)
        apiargs.guess(guess, self.problem.phases)
        base, tr = self._variant(apiargs.settings(settings))
        problem = base.with_gait(step_length, step_period)
        with Stopper(problem.config.solver.max_time), timing.collect() as times:
            p = tr.parameter_values(problem)
            prepare_verification(problem)
            starts, with_rows = (), False
            if (isinstance(guess, str) and guess == "cold") or (guess is None and self._last is None):
                res, starts = self._from_starts(problem, tr, p, settings, progress, budget=cold_budget)
            else:
                # a guess of ours solved with the screened rows (it needed them): warm on the NLP with them
                full = (lambda: self._with_rows(problem, settings)) if self._screening else None
                x0, lam_x, lam_g, with_rows = self._start(problem, guess, tr, full)
                screened_tr, screened_p, nlp = tr, p, self._nlp
                if with_rows:
                    tr, nlp = full()
                    p = tr.parameter_values(problem)
                lay, cons = tr.layout, tr.cons
                res = nlp.solve(x0, lay.lb, lay.ub, cons.lb, cons.ub, p, lam_x0=lam_x, lam_g0=lam_g,
                                progress=progress, budget=WARM_BUDGET)
                if with_rows:
                    res = dataclasses.replace(res, note="warm on the NLP with the screened rows, which its "
                                                        "start's solution needed: " + res.note)
                if fallback and not res.success and res.status not in ("interrupted", "time-limit"):
                    tr, p, with_rows = screened_tr, screened_p, False    # from scratch: screened again
                    cold, starts = self._from_starts(problem, tr, p, settings, progress,  # after the warm ones
                                                     first_iteration=res.iterations + 1, budget=cold_budget)
                    whence = "the previous solution" if lam_g is not None else "the guess (primal values)"
                    res = after(res, cold, f"the warm start from {whence} stopped after "
                                           f"{res.iterations} iterations ({res.status}); solved again from "
                                           "scratch: ")
            if self._screening and res.status not in ("interrupted", "time-limit") and not with_rows:
                tr, res, p, starts = _drive_limits_checked(problem, tr, res, p, tuple(starts), progress,
                                                           full=lambda: self._with_rows(problem, settings))
            sol = _collocation_solution(problem, tr, res, p, starts)
        sol = dataclasses.replace(sol, timings=MappingProxyType(dict(times)))
        self._last = (sol, res)
        key = id(sol)
        self._made[key] = (weakref.ref(sol, lambda _, key=key, made=self._made: made.pop(key, None)), res)
        return sol


def _config_of(config) -> Config:
    if isinstance(config, Config):
        return config
    if isinstance(config, dict):
        return _config.from_dict(config)
    if config is None or isinstance(config, (str, os.PathLike)):
        return _config.load(config)
    raise ConfigError("config", f"expected a Config, a dict of settings, a TOML file path or None; got "
                      f"{type(config).__name__}")


def solve(config: Config | dict | str | Path | None = None, *, progress: Progress | None = None) -> Solution:
    """Solve the minimum-energy periodic gait described by ``config`` (a
    Config, a dict as in the TOML file, a path to a TOML file, or None for
    the defaults).

    Ctrl-C / SIGTERM during IPOPT's iterations stop it cleanly: the Solution comes back
    with status ``interrupted`` (``time-limit`` after ``solver.max_time``), and the next solve of
    the process raises the signal's exception.  At any other stage (model build, transcription,
    NLP set-up, results, verification) the signal raises at once: :class:`gaitopt.Interrupted`
    (a KeyboardInterrupt) for SIGINT, :class:`gaitopt.Terminated` (a SystemExit, code 143) for
    SIGTERM (stop.py)."""
    apiargs.progress(progress)
    base_dir = Path(config).parent if isinstance(config, (str, os.PathLike)) else None
    cfg = _config_of(config)
    _config.validate(cfg)
    name = cfg.solver.name
    if name not in METHODS:
        raise ConfigError("solver.name", f"{name!r} is not available; choose one of: {', '.join(METHODS)}")
    with Stopper(cfg.solver.max_time), timing.collect() as times:
        with stage("model"):
            problem = GaitProblem(cfg, base_dir)
        sol = METHODS[name].load()(problem, progress=progress)
    return dataclasses.replace(sol, timings=MappingProxyType(dict(times)))
