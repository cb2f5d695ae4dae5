"""The contact force between collocation points: on each stance interval it is the
quadratic through f_k, f_m, f_{k+1}, and the friction rows hold that whole curve in the
cone (rows on its middle Bézier control point, transcription/collocation.py), not only
the three points."""
from __future__ import annotations

from dataclasses import replace

import casadi as cs
import numpy as np
import pytest

import gaitopt
from gaitopt.config import Config
from gaitopt.problem.gait import GaitProblem
from gaitopt.transcription.collocation import build

S = np.linspace(0.0, 1.0, 401)
BASIS = np.vstack([(1 - S) * (1 - 2 * S), 4 * S * (1 - S), S * (2 * S - 1)])   # Lagrange, 3 points


def _curve(f0, fm, f1):
    return np.column_stack([f0, fm, f1]) @ BASIS


@pytest.fixture(scope="module")
def small():
    cfg = Config()
    pb = GaitProblem(replace(cfg, solver=replace(cfg.solver, intervals_stance=6, intervals_flight=4)))
    tr = build(pb)
    g = cs.Function("g", [tr.x, tr.p], [tr.g])
    rows = np.concatenate([np.arange(a, b) for name, a, b in tr.cons.groups if name == "stance.friction"])
    return pb, tr, g, rows


def _friction_rows(small, f):
    """The stance friction rows for stance forces ``f`` (2 × points), everything else the guess."""
    pb, tr, g, rows = small
    b = tr.layout.blocks["stance.f"]
    x = tr.layout.guess.copy()
    x[b.offset:b.offset + f.size] = f.ravel(order="F") / b.scale
    return np.array(g(x, tr.parameter_values())).ravel()[rows]


def test_friction_rows_reject_a_curve_that_leaves_the_cone_between_points(small):
    pb, tr, _, _ = small
    mu = pb.config.constraints.mu
    # the three points inside the cone, the quadratic through them not (found by random search)
    f0, fm, f1 = np.array([-0.493, 0.637]), np.array([0.135, 0.27]), np.array([0.027, 0.041])
    for v in (f0, fm, f1):
        assert abs(v[0]) <= mu * v[1]
    c = _curve(f0, fm, f1)
    assert np.max(np.abs(c[0]) - mu * c[1]) > 0.05
    P = tr.layout.blocks["stance.f"].shape[1]
    mg = pb.dyn.total_mass * pb.dyn.gravity
    f = np.tile(np.array([[0.0], [mg]]), (1, P))
    f[:, 4], f[:, 5], f[:, 6] = f0 * mg, fm * mg, f1 * mg      # interval 2
    f[:, -1] = 0.0                                             # lift-off
    assert np.max(_friction_rows(small, f)) > 1e-3


@pytest.mark.parametrize("seed", range(3))
def test_forces_that_satisfy_the_rows_stay_in_the_cone_everywhere(small, seed):
    pb, tr, _, _ = small
    mu = pb.config.constraints.mu
    P = tr.layout.blocks["stance.f"].shape[1]
    rng = np.random.default_rng(seed)
    kept = 0
    def in_cone(n, spread=1.0):
        fz = rng.uniform(0.0, 1.0, n)
        return np.vstack([rng.uniform(-spread, spread, n) * mu * fz, fz])
    for _ in range(100):
        f = np.zeros((2, P))
        f[:, 0::2] = in_cone((P + 1) // 2)
        f[:, -1] = 0.0
        # each interval's middle Bézier control point inside the cone, or (a third of the
        # time) up to 40 % outside; the midpoint follows: f_m = (f_k + 2 c + f_{k+1}) / 4
        ctrl = in_cone((P - 1) // 2, spread=np.where(rng.uniform(size=(P - 1) // 2) < 1 / 3, 1.4, 1.0))
        f[:, 1::2] = (f[:, 0:-1:2] + 2 * ctrl + f[:, 2::2]) / 4
        f *= 600.0
        if np.max(_friction_rows(small, f)) > 0.0:
            continue
        kept += 1
        for k in range((P - 1) // 2):
            c = _curve(f[:, 2 * k], f[:, 2 * k + 1], f[:, 2 * k + 2])
            assert np.all(np.abs(c[0]) <= mu * c[1] + 1e-9), k
    assert 5 <= kept < 100          # the property was exercised, and the rows did reject some


def test_a_gait_that_left_the_cone_near_liftoff_now_verifies():
    """Electrical, S 0.3 m, T 0.4 s: with rows at the points only the force's curve reached
    |F_x|/F_z = 0.84 (μ 0.8) on the lift-off interval and the solution failed verification
    (from the built-in guess alone, as then)."""
    sol = gaitopt.solve({"gait": {"step_length": 0.3, "step_period": 0.4}, "solver": {"starts": ["guess"]}})
    assert sol.status == "optimal" and sol.verified, sol.failed_checks
    assert sol.verification["max_friction_ratio"] <= sol.config.constraints.mu + 1e-6


def test_without_friction_the_normal_force_curve_is_kept_nonnegative():
    cfg = Config()
    cfg = replace(cfg, constraints=replace(cfg.constraints, friction=False),
                  solver=replace(cfg.solver, intervals_stance=6, intervals_flight=4))
    tr = build(GaitProblem(cfg))
    rows = {name: (a, b) for name, a, b in tr.cons.groups}
    assert "stance.friction" not in rows
    a, b = rows["stance.unilateral"]
    assert b - a == 6 and np.all(tr.cons.lb[a:b] == 0.0)
    g = cs.Function("g", [tr.x, tr.p], [tr.g])
    blk = tr.layout.blocks["stance.f"]
    x = tr.layout.guess.copy()
    f = np.zeros((2, blk.shape[1]))
    f[1, 3] = -1.0                      # a midpoint below the ground: the curve dips below zero
    x[blk.offset:blk.offset + f.size] = f.ravel(order="F")
    vals = np.array(g(x, tr.parameter_values())).ravel()[a:b]
    assert vals[1] < 0 and np.all(np.delete(vals, 1) == 0)
