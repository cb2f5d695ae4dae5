"""The optimal stride: the step period T as a decision variable of the collocation NLP
(``gait.stride = "optimal"``).

At a given speed v = S/T the stride is free: the block ``stride.step_period`` (one variable,
bounded by ``gait.step_period_min`` and ``gait.step_period_max``, started at the configured
``gait.step_period`` or a guess's solved period) is T, and the step length is S = v T with v the
NLP parameters' ratio ``step_length / step_period`` (so one built NLP serves every speed, as with
a fixed stride).  Every place the NLP reads T or S then reads the variable: the phase durations
(the Hermite–Simpson intervals, the torque-rate, take-off ramp and drive rows), the landing
foot's position and the periodicity shift S, and the net-work cost's impact loss per step
divided by T.  The cost is a mean over the step (W, or (N m)² for torque-squared): at a fixed
speed its minimum over T is the minimum energy per distance, so strides compare on it.

The solution is verified and reported with the solved S and T written in (:func:`written_in`):
a fixed-stride problem at (v T*, T*), whose config the solution carries; its ``stride`` record
says that the stride was optimised and within which bounds.  With ``gait.stride = "fixed"``
nothing here adds a variable and the NLP is unchanged.
"""
from __future__ import annotations

import dataclasses

import numpy as np

PERIOD = "stride.step_period"


def optimal(problem) -> bool:
    """Whether ``problem``'s step period is a decision variable."""
    return problem.config.gait.stride == "optimal"


def bounds(problem) -> tuple[float, float]:
    g = problem.config.gait
    return float(g.step_period_min), float(g.step_period_max)


def declare(problem, lay, guess: dict | None = None):
    """T as the block ``stride.step_period`` of ``lay`` (its MX expression), started at
    ``guess["step_period"]`` where given, else the configured step period, within the bounds;
    None for a fixed stride."""
    if not optimal(problem):
        return None
    lo, hi = bounds(problem)
    start = float((guess or {}).get("step_period", problem.config.gait.step_period))
    return lay.add(PERIOD, 1, 1, lo, hi, float(np.clip(start, lo, hi)))[0, 0]


def period(tr, x) -> float | None:
    """The solved step period at the decision vector ``x`` (scaled) of transcription ``tr``,
    within its bounds exactly (IPOPT may end a hair outside one); None for a fixed stride."""
    if PERIOD not in tr.layout.blocks:
        return None
    return float(np.clip(tr.layout.view(x, PERIOD)[0, 0], *bounds(tr.problem)))


def solved_period(problem, raw: dict) -> float:
    """The step period of the solution ``raw``: its solved one (optimal stride), else the config's."""
    return float(raw.get("step_period", problem.config.gait.step_period))


def written_in(problem, raw: dict):
    """``problem`` with ``raw``'s solved stride written in as a fixed one: S = v T*, T* and
    ``gait.stride = "fixed"`` (the problem the solution is verified and reported against); the
    problem itself where ``raw`` has no solved period or its stride is fixed."""
    if "step_period" not in raw or not optimal(problem):
        return problem
    import copy

    g = problem.config.gait
    t = float(raw["step_period"])
    out = copy.copy(problem)
    out.config = dataclasses.replace(problem.config, gait=dataclasses.replace(
        g, step_length=g.speed * t, step_period=t, stride="fixed"))
    return out


def record(problem, raw: dict) -> dict:
    """The Solution's ``stride`` record of an optimal stride: the solved step length and period,
    the speed, the bounds and which one the period is at (None: inside them), the configured
    (starting) period."""
    g = problem.config.gait
    lo, hi = bounds(problem)
    t = float(raw["step_period"])
    tol = 1e-6 * hi
    at = "step_period_min" if t <= lo + tol else "step_period_max" if t >= hi - tol else None
    return {"mode": "optimal", "step_length_m": g.speed * t, "step_period_s": t, "speed_m_s": g.speed,
            "step_period_min_s": lo, "step_period_max_s": hi, "at_bound": at,
            "start_step_period_s": float(g.step_period)}
