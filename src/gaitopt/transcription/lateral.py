"""The lateral placement of the feet in 3-D (``robot.base = "floating"``): the step width.

A 3-D step pins the stance foot at the origin and lands the other foot at
(S, σ w, 0), σ = ``GaitProblem.landing_side`` (−1 when the stance foot is the left one) and
w ≥ 0 the step width: ``gait.step_width`` when given, else the block ``lateral.step_width``
(one variable in [0, ``gait.step_width_max``]).  The period then closes with the shift to the
landing foot and the leg swap, q₀ = K (q_T − S e_x − σ w e_y) (eqs. 10–13 with a lateral
shift: K negates y, so the next step's stance foot is again at the origin and the lateral sway
is mirrored from step to step).  In the plane nothing here adds a variable and the rows are
the planar ones: (S, 0) and K q_T − S e_x.
"""
from __future__ import annotations

import casadi as cs
import numpy as np

WIDTH = "lateral.step_width"


def declare(problem, lay, guess: dict | None = None):
    """The step width: None in the plane, the configured float, or the variable (MX)."""
    if not problem.three_d:
        return None
    g = problem.config.gait
    if g.step_width is not None:
        return float(g.step_width)
    start = float((guess or {}).get("step_width", natural_width(problem)))
    return lay.add(WIDTH, 1, 1, 0.0, g.step_width_max, float(np.clip(start, 0.0, g.step_width_max)))[0, 0]


def natural_width(problem) -> float:
    """The feet's lateral distance at the zero posture (where a free width starts)."""
    q = np.zeros(problem.nq)
    y = [float(np.array(problem.dyn.point_pos[f](q)).ravel()[1]) for f in (problem.stance_foot, problem.swing_foot)]
    return abs(y[0] - y[1])


def landing_point(problem, S, width):
    """Where the landing foot touches down (casadi): (S, 0), in 3-D (S, σ w, 0)."""
    if not problem.three_d:
        return cs.vertcat(S, 0)
    return cs.vertcat(S, problem.landing_side * width, 0)


def mirrored_shift(problem, S, width):
    """K (S e_x + σ w e_y): what the periodicity row subtracts from K q_T."""
    K = np.asarray(problem.K, float)
    ex = np.zeros(problem.nq)
    ex[problem.base.forward] = 1.0
    out = S * cs.DM(K @ ex)
    if problem.three_d:
        ey = np.zeros(problem.nq)
        ey[problem.base.coordinates.index("y")] = 1.0
        out = out + problem.landing_side * width * cs.DM(K @ ey)
    return out


def solved_width(tr, x) -> float | None:
    """The solved step width at the (scaled) decision vector ``x``; None when it is not a variable."""
    if WIDTH not in tr.layout.blocks:
        return None
    return float(tr.layout.view(x, WIDTH)[0, 0])
