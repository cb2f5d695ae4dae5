"""The verifier's integrator (results/integrate.py): Dormand–Prince 5(4) against exact
solutions and scipy, its order, and failure."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from gaitopt.results.integrate import dopri5


def _oscillator(t, y):
    return np.array([y[1], -y[0]])


@pytest.mark.parametrize("tol", [1e-6, 1e-10])
def test_matches_the_exact_solution_within_its_tolerance(tol):
    y, ok, _ = dopri5(_oscillator, 0.0, 10.0, np.array([1.0, 0.0]), rtol=tol, atol=tol)
    assert ok
    assert np.allclose(y, [np.cos(10.0), -np.sin(10.0)], rtol=0, atol=200 * tol)


def test_agrees_with_scipy_on_a_nonlinear_stacked_system():
    rng = np.random.default_rng(3)
    a = rng.uniform(0.5, 2.0, 6)

    def pendula(t, y):           # six pendula with a time-varying forcing, stacked
        q, v = y[:6], y[6:]
        return np.concatenate([v, -a * np.sin(q) + 0.3 * np.cos(3 * t)])
    y0 = np.concatenate([rng.uniform(-1, 1, 6), rng.uniform(-1, 1, 6)])
    ours, ok, _ = dopri5(pendula, 0.0, 3.0, y0, rtol=1e-11, atol=1e-11, first_step=1.0)
    ref = solve_ivp(pendula, (0.0, 3.0), y0, method="DOP853", rtol=1e-12, atol=1e-12).y[:, -1]
    assert ok and np.allclose(ours, ref, rtol=0, atol=1e-9)


def test_fifth_order_steps():
    """One fixed step (tolerance loose enough to accept it) of y' = y: error ∝ h⁶ locally."""
    errs = []
    for h in (0.2, 0.1, 0.05):
        y, ok, _ = dopri5(lambda t, y: y, 0.0, h, np.array([1.0]), rtol=1.0, atol=1.0, first_step=h)
        errs.append(abs(y[0] - np.exp(h)))
    rates = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(rates > 5.7), rates


def test_first_same_as_last_and_backward_time():
    calls = []

    def rhs(t, y):
        calls.append(t)
        return -y
    y, ok, n = dopri5(rhs, 1.0, 0.0, np.array([np.exp(-1.0)]), rtol=1e-10, atol=1e-12)
    assert ok and y[0] == pytest.approx(1.0, rel=1e-8)
    assert n == len(calls) and (n - 1) % 6 == 0          # 1 + 6 per step (the 7th stage is reused)


def test_reports_failure_instead_of_looping():
    y, ok, _ = dopri5(lambda t, y: y ** 2, 0.0, 2.0, np.array([1.0]), rtol=1e-8, atol=1e-8)   # blows up at t = 1
    assert not ok


def test_one_call_step_takes_the_same_steps_as_the_stages():
    """integrate.stepper (a whole step as one casadi call, with a fixed input) against the
    stage-by-stage path on stacked forced pendula: the same number of steps, the same end
    state to rounding, and both within tolerance of scipy."""
    import casadi as cs

    from gaitopt.results.integrate import stepper

    rng = np.random.default_rng(5)
    n = 4
    gain = rng.uniform(0.5, 2.0, n)
    y, t, w = cs.MX.sym("y", 2 * n), cs.MX.sym("t"), cs.MX.sym("w", n)
    f = cs.Function("f", [y, t, w], [cs.vertcat(y[n:], -w * cs.sin(y[:n]) + 0.3 * cs.cos(3 * t))])

    def rhs(t, y):
        return np.concatenate([y[n:], -gain * np.sin(y[:n]) + 0.3 * np.cos(3 * t)])
    step = stepper(f)
    y0 = np.concatenate([rng.uniform(-1, 1, n), rng.uniform(-1, 1, n)])
    k0 = np.asarray(f(y0, 0.0, gain)).ravel()
    assert np.allclose(k0, rhs(0.0, y0), rtol=0, atol=1e-15)
    ref, ok_ref, calls_ref = dopri5(rhs, 0.0, 3.0, y0, rtol=1e-11, atol=1e-11, first_step=1.0)
    ours, ok, calls = dopri5(rhs, 0.0, 3.0, y0, rtol=1e-11, atol=1e-11, first_step=1.0,
                             step=lambda t, y, k, h: step(t, y, k, h, gain))
    assert ok and ok_ref and calls == calls_ref
    assert np.allclose(ours, ref, rtol=0, atol=1e-12)
    exact = solve_ivp(rhs, (0.0, 3.0), y0, method="DOP853", rtol=1e-12, atol=1e-12).y[:, -1]
    assert np.allclose(ours, exact, rtol=0, atol=1e-9)
