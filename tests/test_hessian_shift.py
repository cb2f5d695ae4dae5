"""solver.hessian_shift = "carry": the Hessian shift carried from one IPOPT iteration to the next."""
from __future__ import annotations

import dataclasses

import casadi as cs
import numpy as np
import pytest

import gaitopt
from gaitopt import config as C
from gaitopt.errors import ConfigError
from gaitopt.solvers import ipopt as I

R = dataclasses.replace


def _coarse(shift: str):
    cfg = C.Config()
    return R(cfg, solver=R(cfg.solver, intervals_stance=30, intervals_flight=6, hessian_shift=shift,
                           starts=["guess"]))      # the built-in guess alone: the shift is the subject


def test_the_shifted_hessian_is_the_hessian_plus_the_shift_on_its_diagonal():
    x, p, lf, lg = cs.MX.sym("x", 3), cs.MX.sym("p", 1), cs.MX.sym("lam_f"), cs.MX.sym("lam_g", 1)
    H = cs.vertcat(cs.horzcat(lf * x[0], lg, 0), cs.horzcat(lg, 0, p), cs.horzcat(0, p, x[2] ** 2))
    hess = cs.Function("h", [x, p, lf, lg], [cs.triu(H)], ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"])
    shift = I._Shift()
    shifted = I._shifted_hessian(hess, shift)
    args = ([1.5, -2.0, 3.0], [0.7], 2.0, [0.3])
    assert shifted.name_in() == hess.name_in() and shifted.name_out() == hess.name_out()
    np.testing.assert_allclose(np.array(shifted(*args)), np.array(hess(*args)), atol=0)
    shift.value = 0.25
    np.testing.assert_allclose(np.array(shifted(*args)), np.array(hess(*args)) + 0.25 * np.eye(3), atol=1e-15)
    assert np.all(np.tril(np.array(shifted(*args)), -1) == 0)      # still the upper triangle


def test_an_unknown_shift_strategy_is_a_config_error_naming_the_field():
    with pytest.raises(ConfigError, match=r"solver\.hessian_shift: got 'bogus'; allowed: ipopt, carry"):
        C.from_dict({"solver": {"hessian_shift": "bogus"}})
    with pytest.raises(ValueError, match="hessian_shift"):
        I.NlpSolver({"x": cs.MX.sym("x"), "f": cs.MX(0)}, hessian_shift="bogus")


def test_carrying_the_shift_reaches_the_same_gait_and_verifies():
    """The default problem on a coarse mesh: IPOPT's own strategy and the carried shift end at
    the same optimum (to 0.5 %), both verified; the carried shift was on in some iterations,
    and the default strategy's Hessian is the transcription's own."""
    plain = gaitopt.Solver(_coarse("ipopt"))
    carry = gaitopt.Solver(_coarse("carry"))
    a, b = plain.solve(), carry.solve()
    assert a.ok and b.ok, (a.status, a.failed_checks, b.status, b.failed_checks)
    assert b.costs[b.cost_name] == pytest.approx(a.costs[a.cost_name], rel=5e-3)
    assert plain._nlp.callback.shift is None and plain._nlp.callback.carried == 0
    assert plain._nlp.derivatives["hess_lag"] is plain.transcription.derivatives["hess_lag"]
    assert carry._nlp.callback.carried > 0
    # a warm start carries it too, from zero
    c = carry.solve(step_length=0.52)
    assert c.ok and carry._nlp.callback.carried > 0
