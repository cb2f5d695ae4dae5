"""Where a collocation solve from scratch starts (``solver.starts``; the cost's default:
costs.py, ``CostSpec.starts``), and which of its starts is kept.

A start is the built-in guess (``"guess"``: transcription/guess.py) or the optimum of another
cost at the same robot, gait and limits (a cost's name) on a coarser uniform mesh
(:data:`START_SHARE` of the intervals): that problem is solved first, from its own default
starts, and its primal values, interpolated onto this problem's mesh, start this one (the cost slacks restarted
above this cost's positive parts).  Every start is solved to the end; the kept one is the
lowest objective among those that converged (the first start if none did), and the Solution
lists them all (``Solution.starts``).  Its iterations and solve time count every solve made.

Why: the costs with positive parts, max(p, 0), have many local optima, and IPOPT's path to one
depends on where it starts (``bench/starts.py`` measures it).  Torque-squared is smooth, converges in
about 30 iterations, and its optimum is a start near the kinked costs' better optima.
"""
from __future__ import annotations

import dataclasses
from typing import Callable

from . import stop
from .costs import REGISTRY
from .results.solution import mean_costs
from .solvers.ipopt import NlpResult

GUESS = "guess"
# a start that is another cost's optimum is solved on a uniform mesh of this share of the
# problem's intervals per phase (rounded up), then interpolated onto the problem's mesh: the
# default problem's start takes 33 iterations on 40 + 8 intervals instead of 37 on 60 + 12, each
# about half the cost, to the same optimum (169.819 W; 2 m/s, positive work, the slow gait and a
# 30 kg torso too), where 30 + 6 intervals cost the main solve 66 iterations instead of 46
START_SHARE = 2 / 3


def start_problem(problem, cost: str, mesh: dict | None = None):
    """``problem`` with ``cost`` minimised on the coarser uniform mesh a start is solved on:
    START_SHARE of the intervals of ``mesh`` (phase name → knot positions; unset: the config's)
    in the stance and in the flight phase."""
    import math

    def coarser(n: int) -> int:      # at least 4 intervals, the least a phase may have (config.py)
        return min(n, max(4, math.ceil(START_SHARE * n)))

    s = problem.config.solver
    n = [s.intervals_stance, s.intervals_flight]
    for ph in reversed(problem.phases) if mesh else ():
        n[ph.count] = len(mesh[ph.name]) - 1
    return problem.with_cost(cost, (coarser(n[0]), coarser(n[1])))
# a start that ended so (a signal, the wall-clock limit) ends the solve: no further start is made
_FINAL = ("interrupted", "time-limit")


def starts_of(cfg) -> tuple[str, ...]:
    """The starts of a solve of ``cfg`` from scratch: ``solver.starts``, or the cost's default."""
    if cfg.solver.starts is not None:
        return tuple(cfg.solver.starts)
    return tuple(REGISTRY[cfg.cost.name].starts(cfg.cost.regeneration))


@dataclasses.dataclass
class _Attempt:
    start: str
    res: NlpResult
    before: int          # iterations spent on the start's own problems (another cost's optimum)
    before_s: float
    start_status: str    # how that problem's solve ended ("" for the guess)


def solve_from_starts(problem, tr, run: Callable, built: Callable, *, first_iteration: int = 0,
                      made: dict | None = None, _clock: list | None = None) -> tuple[NlpResult, tuple]:
    """Solve ``problem`` (transcribed as ``tr``) from each of its starts and keep the best.

    ``run(x0, first_iteration) -> NlpResult`` solves ``tr``'s NLP from ``x0``;
    ``built(cost) -> (problem, transcription, run)`` gives the same for ``problem`` with
    ``cost`` minimised (the optimum that starts it); ``made`` (cost → (raw, NlpResult)) keeps
    the optima solved so far, so one shared by two starts is solved once.  ``first_iteration``:
    the number the progress display gives the first solve's first iteration (each later solve
    goes on from the previous one's last).  Returns the kept result, its iterations and time
    those of every solve made, and one record per start."""
    from .transcription.guess import initial_guess
    from .transcription.warmstart import raw_on_mesh

    made = {} if made is None else made
    clock = [first_iteration] if _clock is None else _clock      # the next solve's first number
    spent, spent_s, tried = 0, 0.0, []
    for start in starts_of(problem.config):
        before, before_s, start_status = 0, 0.0, ""
        if start == GUESS:
            x0 = tr.pack(initial_guess(problem, mesh=tr.mesh), problem)
        else:
            fresh = start not in made
            if fresh:
                other, other_tr, other_run = built(start)
                res, _ = solve_from_starts(other, other_tr, other_run, built, made=made, _clock=clock)
                made[start] = (other_tr.unpack(res.x), res)
            raw, res = made[start]
            if fresh:
                before, before_s = res.iterations, res.solve_time
            start_status = res.status
            x0 = tr.pack(raw_on_mesh(problem, raw, tr.mesh), problem)
        # after a stop (a signal, the wall-clock limit) this ends at its start point, iteration 0
        res = run(x0, clock[0])
        clock[0] += res.iterations + 1
        tried.append(_Attempt(start, res, before, before_s, start_status))
        spent, spent_s = spent + before + res.iterations, spent_s + before_s + res.solve_time
        if res.status in _FINAL or stop.reason():
            break
    best = _kept(tried)
    name = problem.config.cost.name
    # the kept start's cost is the Solution's own (results/solution.py fills it in): not computed twice
    records = tuple(_record(a, a is best, None if a is best else mean_costs(problem, tr.unpack(a.res.x))[name])
                    for a in tried)
    res = best.res
    note = _note(tried, best)
    stopped = next((a.res.status for a in tried if a.res.status in _FINAL), None)
    if stopped and res.status != stopped:
        # stopped before every start was solved: the best so far, not the answer asked for
        note += f"stopped ({stopped}) before its {len(starts_of(problem.config))} starts were all solved; "
        res = dataclasses.replace(res, status=stopped, success=False)
    return dataclasses.replace(res, iterations=spent, solve_time=spent_s, note=note + res.note), records


def _kept(tried: list[_Attempt]) -> _Attempt:
    done = [a for a in tried if a.res.success]
    return min(done, key=lambda a: a.res.f) if done else tried[0]


def _record(a: _Attempt, kept: bool, cost: float | None) -> dict:
    return {"start": a.start, "status": a.res.status, "objective": float(a.res.f), "cost": cost,
            "iterations": int(a.res.iterations), "solve_time_s": float(a.res.solve_time),
            "start_iterations": int(a.before), "start_solve_time_s": float(a.before_s), "kept": kept}


def _name(start: str) -> str:
    return "the built-in guess" if start == GUESS else f"{start}'s optimum"


def _note(tried: list[_Attempt], best: _Attempt) -> str:
    """The Solution's message ahead of IPOPT's: where it started, and the other starts."""
    if len(tried) == 1:
        a = tried[0]
        return "" if a.start == GUESS else (f"started from {_name(a.start)} (its solve: {a.start_status}, "
                                            f"{a.before} iterations); ")
    done = sum(a.res.success for a in tried)
    head = (f"kept the start from {_name(best.start)}: the lowest objective of the {done} of {len(tried)} "
            "starts that converged" if done else f"none of {len(tried)} starts converged; kept the first")
    parts = [f"{_name(a.start)}"
             + (f" (its own solve {a.start_status})" if a.start_status not in ("", "optimal") else "")
             + f": {a.res.status}, objective {a.res.f:.6g}" for a in tried]
    return f"{head} ({'; '.join(parts)}); "
