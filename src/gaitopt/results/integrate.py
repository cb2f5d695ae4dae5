"""An explicit adaptive Runge–Kutta integrator for the verifier's re-integrations.

Dormand and Prince's embedded 5(4) pair (J. R. Dormand, P. J. Prince, "A family of
embedded Runge-Kutta formulae", J. Comp. Appl. Math. 6, 1980), advancing with the 5th-order
solution, the error estimated by the 4th-order one in the root-mean-square norm scaled by
``atol + rtol·max(|y|, |y_new|)`` (the norm scipy's ``solve_ivp`` uses, so a tolerance means
the same thing), the step chosen by the usual safety factor 0.9 and limits ×0.2 … ×5.

Why not ``scipy.integrate.solve_ivp``: importing ``scipy.integrate`` takes 0.53 s
(it imports ``scipy.special`` and scipy's array-API layer). That was an eighth of a
command-line solve, for about 25 integrator calls of a few steps each.
"""
from __future__ import annotations

from typing import Callable

import numpy as np

C = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0, 1.0])
A = [np.array(row) for row in (
    [],
    [1 / 5],
    [3 / 40, 9 / 40],
    [44 / 45, -56 / 15, 32 / 9],
    [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729],
    [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656],
    [35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84],
)]
B5 = np.array([35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84, 0.0])
B4 = np.array([5179 / 57600, 0.0, 7571 / 16695, 393 / 640, -92097 / 339200, 187 / 2100, 1 / 40])
E = B5 - B4


def dopri5(rhs: Callable[[float, np.ndarray], np.ndarray], t0: float, t1: float, y0: np.ndarray, *,
           rtol: float, atol: float, first_step: float | None = None,
           max_steps: int = 100_000) -> tuple[np.ndarray, bool, int]:
    """y(t1) of y' = rhs(t, y), y(t0) = y0.  Returns (y(t1), success, number of rhs calls).
    The last stage of an accepted step is the next step's first (first same as last)."""
    t, y = float(t0), np.array(y0, float)
    span = float(t1) - t
    h = abs(span) if first_step is None else min(float(first_step), abs(span))
    direction = 1.0 if span >= 0 else -1.0
    k = np.empty((7, y.size))
    k[0] = rhs(t, y)
    calls = 1
    for _ in range(max_steps):
        if direction * (float(t1) - t) <= 0:
            return y, True, calls
        h = min(h, abs(float(t1) - t))
        hs = direction * h
        with np.errstate(all="ignore"):          # a blow-up is a rejected step, not a warning
            for i in range(1, 7):
                k[i] = rhs(t + C[i] * hs, y + hs * (A[i] @ k[:i]))
            calls += 6
            y_new = y + hs * (B5 @ k)         # = the argument of the 7th stage (FSAL)
            scale = atol + rtol * np.maximum(np.abs(y), np.abs(y_new))
            err = float(np.sqrt(np.mean((hs * (E @ k) / scale) ** 2))) if y.size else 0.0
        if not np.isfinite(err):
            err = np.inf
        if err <= 1.0:
            t, y = t + hs, y_new
            k[0] = k[6]
            h *= 5.0 if err == 0.0 else min(5.0, max(0.2, 0.9 * err ** -0.2))
        else:
            h *= max(0.2, 0.9 * err ** -0.2)          # 0.2 for a non-finite error
            if h < 1e-14 * max(1.0, abs(t)):
                return y, False, calls
    return y, False, calls
