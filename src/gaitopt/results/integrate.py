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

import threading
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


def stepper(rhs) -> Callable:
    """One whole Dormand–Prince step as one call, for a casadi Function ``rhs(y, t, *fixed)
    -> y'`` (``y`` a column): ``step(t, y, k0, h, *fixed) -> (y_new, e, k_last)``, ``y_new``
    the 5th-order solution, ``e = h·(E·k)`` the error estimate's vector and ``k_last =
    rhs(y_new, t + h)`` the next step's first stage.  The verifier's steps are microseconds of
    arithmetic, so their cost was the six Python-to-casadi calls of each: the default
    problem's whole-phase re-integration alone took 0.13 of the verification's 0.23 s."""
    import casadi as cs

    n = rhs.size1_in(0)
    t, h, y, k0 = cs.MX.sym("t"), cs.MX.sym("h"), cs.MX.sym("y", n), cs.MX.sym("k0", n)
    fixed = [cs.MX.sym(f"fixed{i}", rhs.sparsity_in(i)) for i in range(2, rhs.n_in())]

    def combo(coef, k):
        terms = [float(c) * k[j] for j, c in enumerate(coef) if c != 0.0]
        return sum(terms[1:], terms[0])

    k = [k0]
    for i in range(1, 7):
        k.append(rhs(y + h * combo(A[i], k), t + float(C[i]) * h, *fixed))
    y_new = y + h * combo(B5, k)             # = the argument of the 7th stage (FSAL)
    fn = cs.Function("dopri5_step", [t, y, k0, h, *fixed], [y_new, h * combo(E, k), k[6]])
    # casadi's buffered call: the arrays are bound once (per thread: a step may be shared by
    # threads that verify the same model), each call copies into them (a plain call converts
    # every argument to a DM and back, as much time again as the step itself)
    local = threading.local()

    def bound():
        ins = [np.zeros(fn.nnz_in(i)) for i in range(fn.n_in())]
        outs = [np.zeros(fn.nnz_out(i)) for i in range(fn.n_out())]
        buf, run = fn.buffer()
        for i, a in enumerate(ins):
            buf.set_arg(i, memoryview(a))
        for i, a in enumerate(outs):
            buf.set_res(i, memoryview(a))
        local.bound = (ins, outs, run, buf)         # the buffer must outlive every call
        return local.bound

    def step(t, y, k0, h, *args):
        """``args``: the fixed inputs as arrays (a matrix in column-major order)."""
        ins, outs, run, _ = getattr(local, "bound", None) or bound()
        ins[0][0], ins[1][:], ins[2][:], ins[3][0] = t, y, k0, h
        for a, v in zip(ins[4:], args):
            a[:] = np.ravel(v, order="F")
        run()
        return tuple(o.copy() for o in outs)
    return step


def dopri5(rhs: Callable[[float, np.ndarray], np.ndarray], t0: float, t1: float, y0: np.ndarray, *,
           rtol: float, atol: float, first_step: float | None = None,
           max_steps: int = 100_000, step: Callable | None = None) -> tuple[np.ndarray, bool, int]:
    """y(t1) of y' = rhs(t, y), y(t0) = y0.  Returns (y(t1), success, number of rhs calls).
    The last stage of an accepted step is the next step's first (first same as last).
    ``step``: the same step as one call (:func:`stepper`); ``rhs`` then gives the first stage only."""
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
            if step is None:
                for i in range(1, 7):
                    k[i] = rhs(t + C[i] * hs, y + hs * (A[i] @ k[:i]))
                y_new = y + hs * (B5 @ k)         # = the argument of the 7th stage (FSAL)
                e = hs * (E @ k)
            else:
                y_new, e, k[6] = step(t, y, k[0], hs)
            calls += 6
            scale = atol + rtol * np.maximum(np.abs(y), np.abs(y_new))
            err = float(np.sqrt(np.mean((e / scale) ** 2))) if y.size else 0.0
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
