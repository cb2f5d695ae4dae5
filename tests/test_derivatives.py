"""The NLP's exact derivatives (casadi AD) against central finite differences,
Crocoddyl-style: tolerance ≈ ε^(1/3) relative."""
from __future__ import annotations

import dataclasses

import casadi as cs
import numpy as np
import pytest

from gaitopt import config as C
from gaitopt.problem.gait import GaitProblem
from gaitopt.transcription.collocation import build


@pytest.fixture(scope="module")
def nlp():
    base = C.Config()
    cfg = dataclasses.replace(base, solver=dataclasses.replace(base.solver, intervals_stance=6,
                                                               intervals_flight=4))
    tr = build(GaitProblem(cfg))
    x = tr.x
    f = cs.Function("f", [x], [tr.objective])
    g = cs.Function("g", [x], [tr.g])
    jac = cs.Function("J", [x], [cs.jacobian(tr.g, x)])
    grad = cs.Function("grad", [x], [cs.gradient(tr.objective, x)])
    lam = cs.SX.sym("lam", tr.g.shape[0])
    lag = tr.objective + cs.dot(lam, tr.g)
    hess = cs.Function("H", [x, lam], [cs.hessian(lag, x)[0]])
    lag_grad = cs.Function("dL", [x, lam], [cs.gradient(lag, x)])
    rng = np.random.default_rng(3)
    x0 = tr.layout.guess * (1 + 0.05 * rng.standard_normal(tr.layout.size))
    return dict(f=f, g=g, jac=jac, grad=grad, hess=hess, lag_grad=lag_grad, x0=x0, rng=rng,
                ng=tr.g.shape[0])


def _fd(fun, x, i, h):
    e = np.zeros_like(x)
    e[i] = h
    return (np.array(fun(x + e)).ravel() - np.array(fun(x - e)).ravel()) / (2 * h)


def test_constraint_jacobian_matches_finite_differences(nlp):
    x0 = nlp["x0"]
    J = np.array(nlp["jac"](x0).full())
    cols = nlp["rng"].choice(x0.size, 40, replace=False)
    for i in cols:
        h = 1e-6 * max(1.0, abs(x0[i]))
        fd = _fd(nlp["g"], x0, i, h)
        assert np.allclose(J[:, i], fd, rtol=1e-5, atol=1e-6 * max(1.0, np.abs(fd).max())), i


def test_objective_gradient_matches_finite_differences(nlp):
    x0 = nlp["x0"]
    grad = np.array(nlp["grad"](x0)).ravel()
    for i in nlp["rng"].choice(x0.size, 40, replace=False):
        h = 1e-6 * max(1.0, abs(x0[i]))
        assert grad[i] == pytest.approx(_fd(nlp["f"], x0, i, h)[0], rel=1e-5, abs=1e-6)


def test_lagrangian_hessian_matches_finite_differences_of_its_gradient(nlp):
    x0 = nlp["x0"]
    lam = nlp["rng"].standard_normal(nlp["ng"])
    H = np.array(nlp["hess"](x0, lam).full())
    assert np.allclose(H, H.T, atol=1e-9)
    for i in nlp["rng"].choice(x0.size, 15, replace=False):
        h = 1e-5 * max(1.0, abs(x0[i]))
        fd = _fd(lambda x: nlp["lag_grad"](x, lam), x0, i, h)
        assert np.allclose(H[:, i], fd, rtol=1e-4, atol=1e-5 * max(1.0, np.abs(fd).max())), i
