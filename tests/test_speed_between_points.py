"""The joint speed between collocation points: on each interval it is the Hermite–Simpson cubic
(sampling._cubic, what the verification and trajectory.csv sample), and the ``speed_between``
rows hold that whole curve within ±speed_limit (rows on its inner Bézier control points,
collocation.speed_between_rows), not only the knots and the midpoint."""
from __future__ import annotations

from dataclasses import replace

import casadi as cs
import numpy as np
import pytest

import gaitopt
from gaitopt.config import Config
from gaitopt.problem.gait import GaitProblem
from gaitopt.transcription.collocation import build, speed_limited_joints
from gaitopt.transcription.sampling import _cubic

S = np.linspace(0.0, 1.0, 401)
KNEE = 1                           # the left knee: joint 1 of the built-in robot
INTERVAL = 2


@pytest.fixture(scope="module")
def small():
    cfg = Config()
    pb = GaitProblem(replace(cfg, solver=replace(cfg.solver, intervals_stance=6, intervals_flight=4, jit=False)))
    tr = build(pb)
    g = cs.Function("g", [tr.x, tr.p], [tr.g])
    groups = [np.arange(a, b) for name, a, b in tr.cons.groups if name == "stance.speed_between"]
    return pb, tr, g, groups


def _rows(small, v, a):
    """The stance speed_between rows of joint KNEE for stance speeds and accelerations ``v``, ``a``
    (nq × points), everything else the guess: (rows, lower bounds, upper bounds), 2 per interval."""
    pb, tr, g, groups = small
    x = tr.layout.guess.copy()
    for key, val in (("v", v), ("a", a)):
        b = tr.layout.blocks[f"stance.{key}"]
        x[b.offset:b.offset + val.size] = val.ravel(order="F") / b.scale
    idx = groups[list(speed_limited_joints(pb)).index(KNEE)]
    return np.array(g(x, tr.parameter_values())).ravel()[idx], tr.cons.lb[idx], tr.cons.ub[idx]


def _interval_length(small) -> float:
    pb, tr, _, _ = small
    alpha = float(tr.layout.view(tr.layout.guess, "alpha")[0, 0])
    return float(np.diff(tr.mesh["stance"])[INTERVAL]) * alpha * pb.config.gait.step_period


def _curve(w0, a0, w1, a1, h):
    """The cubic the sampler draws: a's midpoint value from the Hermite–Simpson step row."""
    am = (6 * (w1 - w0) / h - a0 - a1) / 4
    return _cubic(np.array([w0]), np.array([a0]), np.array([am]), np.array([a1]), S, np.array([h]))[0]


def _arrays(small, w0, a0, w1, a1, h):
    pb, tr, _, _ = small
    nq = pb.nq
    P = tr.layout.blocks["stance.v"].shape[1]
    v, a = np.zeros((nq, P)), np.zeros((nq, P))
    j, k = pb.nb + KNEE, INTERVAL
    am = (6 * (w1 - w0) / h - a0 - a1) / 4
    v[j, 2 * k], v[j, 2 * k + 2] = w0, w1
    v[j, 2 * k + 1] = (w0 + w1) / 2 + h / 8 * (a0 - a1)          # the hs_mid row
    a[j, 2 * k], a[j, 2 * k + 1], a[j, 2 * k + 2] = a0, am, a1
    return v, a


def test_the_midpoint_speed_is_left_to_the_rows(small):
    """Knots bounded as variables, midpoints not (the rows hold them): no two rows of a
    saturated interval say the same."""
    pb, tr, _, _ = small
    b = tr.layout.blocks["stance.v"]
    ub = tr.layout.ub[b.offset:b.offset + b.shape[0] * b.shape[1]].reshape(b.shape, order="F") * b.scale
    lim = pb.speed_limit[KNEE]
    assert np.allclose(ub[pb.nb + KNEE, 0::2], lim) and np.all(np.isinf(ub[pb.nb + KNEE, 1::2]))


def test_rows_reject_a_cubic_that_leaves_the_limit_between_points(small):
    pb, _, _, _ = small
    lim = pb.speed_limit[KNEE]
    h = _interval_length(small)
    # equal end speeds and slopes: the cubic w0 + hA(s − 3s² + 2s³) is w0 at both knots and at the
    # midpoint, and rises to w0 + 0.096 hA between them
    w0, A = 0.95 * lim, lim / h
    c = _curve(w0, A, w0, A, h)
    assert c[0] <= lim and c[200] == pytest.approx(w0) and c[-1] <= lim
    assert c.max() > 1.04 * lim
    rows, lo, hi = _rows(small, *_arrays(small, w0, A, w0, A, h))
    assert np.all(lo == -lim) and np.all(hi == lim)
    assert np.max(rows[2 * INTERVAL:2 * INTERVAL + 2]) > lim * 1.2


@pytest.mark.parametrize("seed", range(3))
def test_speeds_that_satisfy_the_rows_stay_within_the_limit_everywhere(small, seed):
    pb, _, _, _ = small
    lim = pb.speed_limit[KNEE]
    h = _interval_length(small)
    rng = np.random.default_rng(seed)
    kept = rejected = 0
    for _ in range(200):
        w0, w1 = rng.uniform(-lim, lim, 2)
        a0, a1 = rng.uniform(-1, 1, 2) * 6 * lim / h
        rows, lo, hi = _rows(small, *_arrays(small, w0, a0, w1, a1, h))
        ours = rows[2 * INTERVAL:2 * INTERVAL + 2]
        curve = _curve(w0, a0, w1, a1, h)
        if np.all(ours >= -lim - 1e-9) and np.all(ours <= lim + 1e-9):
            kept += 1
            assert np.max(np.abs(curve)) <= lim * (1 + 1e-9)
        elif np.max(np.abs(curve)) > lim:
            rejected += 1
    assert kept > 20 and rejected > 20


@pytest.fixture(scope="module")
def tight():
    """The default run on the coarse mesh with a 6 rad/s speed limit at every joint (it binds)."""
    return gaitopt.solve({"solver": {"intervals_stance": 30, "intervals_flight": 6},
                          "robot": {"hip": {"speed_limit": 6.0}, "knee": {"speed_limit": 6.0}}})


def test_an_active_speed_limit_holds_on_the_sampled_trajectory(tight):
    assert tight.success and tight.verified, tight.failed_checks
    assert "robot.knee.speed_limit" in {r["limit"] for r in tight.binding_limits}
    omega = np.asarray(tight.samples["v"])[3:]
    assert np.max(np.abs(omega)) <= 6.0 * (1 + 1e-6)
    assert tight.verification["max_speed_ratio"] <= 1 + 1e-6
