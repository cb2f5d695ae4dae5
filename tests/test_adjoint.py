"""The paper's adjoint / conjugate-gradient solver (``--solver adjoint-cg``)."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import gaitopt
from gaitopt.errors import ConfigError
from gaitopt.problem.gait import GaitProblem
from gaitopt.transcription.adjoint import AdjointProblem, check_options
from gaitopt.transcription.adjoint_dynamics import (
    I_ALPHA,
    NJ,
    NU,
    NZ,
    S_XF,
    S_XFD,
    S_XS,
    S_XSD,
)
from gaitopt.transcription.guess import initial_guess


def _cfg(**solver):
    cfg = gaitopt.preset("paper")
    return replace(cfg, solver=replace(cfg.solver, name="adjoint-cg", **solver))


@pytest.fixture(scope="session")
def coarse():
    """Paper preset on a coarse grid (8 + 4 intervals, 2 RK4 sub-steps → 32 RK4 steps:
    the gradient checks cover the sub-stepped discrete adjoint)."""
    pb = GaitProblem(_cfg(intervals_stance=8, intervals_flight=4))
    return AdjointProblem(pb, substeps=2)


def test_rk4_substeps_default_from_the_grid():
    """RK4 sub-steps: >= 120 steps on [0, 1] and >= 8 per control interval; every
    Hermite–Simpson point stays a node."""
    ap = AdjointProblem(GaitProblem(_cfg(intervals_stance=8, intervals_flight=4)))
    assert ap.substeps == 8 and ap.M == 128
    # 24 + 6: >= 8 steps per stance control interval -> 192 (lcm 48 × 4)
    assert AdjointProblem(GaitProblem(_cfg(intervals_stance=24, intervals_flight=6))).M == 192
    # 60 + 12: 2 steps per interval let CG harvest RK4 error; the default refines to 480
    assert AdjointProblem(GaitProblem(_cfg(intervals_stance=60, intervals_flight=12))).M == 480
    assert AdjointProblem(GaitProblem(_cfg(intervals_stance=60, intervals_flight=12)), substeps=3).M == 3 * 120
    # the method's own default control grid is 8 + 4
    assert GaitProblem(_cfg()).phases[0].intervals == 8
    with pytest.raises(ValueError):
        AdjointProblem(GaitProblem(_cfg()), substeps=0)


@pytest.fixture(scope="session")
def collocation_paper():
    """The collocation optimum of the paper preset (the shared default grid)."""
    sol = gaitopt.solve(gaitopt.preset("paper"))
    assert sol.status == "optimal"
    return sol


# ------------------------------------------------------------------ (1) gradient check

@pytest.mark.parametrize("seed", [0, 1, 2])
def test_adjoint_gradient_matches_central_differences(coarse, seed):
    ap = coarse
    rng = np.random.default_rng(seed)
    x = ap.from_raw(initial_guess(ap.problem))
    x = ap.project(x + 0.02 * ap.scale * rng.standard_normal(x.size))   # random controls and z'_0
    x[11] = 0.4 + 0.2 * rng.random()                                    # α, inside its bounds
    W, shift = 10.0 ** rng.uniform(0, 3), 0.05 * rng.standard_normal(14)
    g = ap.evaluate(x, W, shift).grad
    # full gradient, every component, by central differences in scaled units
    eps = 1e-6
    fd = np.empty_like(x)
    for i in range(x.size):
        e = np.zeros_like(x)
        e[i] = eps * ap.scale[i]
        fd[i] = (ap.evaluate(x + e, W, shift, grad=False).J
                 - ap.evaluate(x - e, W, shift, grad=False).J) / (2 * e[i])
    gs, fds = g * ap.scale, fd * ap.scale
    assert np.linalg.norm(gs - fds) / np.linalg.norm(fds) < 1e-5
    # and along random directions
    for _ in range(3):
        d = ap.scale * rng.standard_normal(x.size)
        dd = (ap.evaluate(x + eps * d, W, shift, grad=False).J
              - ap.evaluate(x - eps * d, W, shift, grad=False).J) / (2 * eps)
        assert abs(dd - g @ d) / abs(dd) < 1e-5


def test_partials_agree_with_paper_eqs_36_to_38(coarse):
    """casadi AD of the model vs the paper's closed forms (eqs. 36–38, all /T)."""
    m, pb = coarse.model, coarse.problem
    rng = np.random.default_rng(3)
    z = 0.3 * rng.standard_normal(NZ)
    z[I_ALPHA] = 0.6
    v = 30 * rng.standard_normal(NU)
    a, T = z[I_ALPHA], pb.config.gait.step_period
    dfdv = np.array(m.dfdv(z, v))
    Hs = np.array(m.Hs(z))
    Ps = np.vstack([np.eye(NJ), np.zeros((1, NJ))])
    np.testing.assert_allclose(dfdv[S_XSD, :NJ], a * T * np.linalg.solve(Hs, Ps), rtol=1e-9, atol=1e-9)
    qf, _ = m.flight_full(z)
    Mf = np.array(pb.dyn.M(np.array(qf).ravel()))
    block = (a - 1) * T * np.linalg.solve(Mf, pb.dyn.B)             # in q order [p, φ, θ]
    block = np.vstack([block[3:], block[2:3], block[:2]])           # → x_f order [θ, φ, p]
    np.testing.assert_allclose(dfdv[S_XFD, NJ:], block, rtol=1e-9, atol=1e-9)
    for blk in (S_XS, S_XF):
        assert np.all(dfdv[blk] == 0)
    df0z, df0v = (np.array(t).ravel() for t in m.df0(z, v))
    ths, thf = z[S_XSD][:NJ], z[S_XFD][:NJ]
    ns, nf = v[:NJ], v[NJ:]
    np.testing.assert_allclose(df0v, np.concatenate([a * ths, (1 - a) * thf]), rtol=1e-12)   # eq. 38
    expect = np.zeros(NZ)                                                                  # eq. 37
    expect[S_XSD.start:S_XSD.start + NJ] = a * ns
    expect[S_XFD.start:S_XFD.start + NJ] = (1 - a) * nf
    expect[I_ALPHA] = ths @ ns - thf @ nf
    np.testing.assert_allclose(df0z, expect, rtol=1e-12, atol=1e-12)


def test_initial_map_is_the_periodic_landing(coarse):
    """Eqs. 24–27 agree with the core's impact (eq. 50), leg swap and shift."""
    ap, pb = coarse, coarse.problem
    rng = np.random.default_rng(4)
    x = ap.project(ap.from_raw(initial_guess(pb)) + 0.05 * ap.scale * rng.standard_normal(ap.n_x))
    ev = ap.evaluate(x, 1.0, np.zeros(14), grad=False)
    raw = ap.to_raw(ev)
    qT, vT = raw["flight"]["q"][:, -1], raw["flight"]["v"][:, -1]
    np.testing.assert_allclose(np.array(pb.dyn.point_pos[pb.swing_foot](qT)).ravel(), pb.landing_point,
                               atol=1e-12)
    v_plus, _ = pb.dyn.impact(qT, vT, pb.swing_foot)
    q_next, v_next = pb.next_step_start(qT, v_plus)
    np.testing.assert_allclose(q_next, raw["stance"]["q"][:, 0], atol=1e-12)
    np.testing.assert_allclose(v_next, raw["stance"]["v"][:, 0], atol=1e-10)
    # the stance foot stays pinned along the integrated stance
    foot = [np.array(pb.dyn.point_pos[pb.stance_foot](q)).ravel() for q in raw["stance"]["q"].T]
    assert np.max(np.abs(foot)) < 1e-12


# ------------------------------------------------------------------ (2) agreement with collocation

def test_collocation_optimum_is_stationary_for_the_adjoint(collocation_paper):
    """Mapped onto z'_0 and v(τ), the collocation optimum has a small reduced
    adjoint gradient ∇Ẽ − J_cᵀμ (μ: least-squares multipliers of the take-off
    continuity, i.e. the gradient of Ẽ with the penalty shift fitted), compared
    with the built-in initial guess (on the collocation's own 60 + 12 grid)."""
    ap = AdjointProblem(GaitProblem(_cfg(intervals_stance=60, intervals_flight=12)))

    def reduced(x):
        ev = ap.evaluate(x, 0.0, np.zeros(14))            # W = 0: ∇ of the energy term alone
        gE = ev.grad * ap.scale
        Jc = ap.residual_jacobian(ev) * ap.scale
        mu = np.linalg.lstsq(Jc.T, gE, rcond=None)[0]
        return np.linalg.norm(gE - Jc.T @ mu)

    r_opt = reduced(ap.from_raw(collocation_paper.raw))
    r_guess = reduced(ap.from_raw(initial_guess(ap.problem)))
    assert r_opt < 0.05 * r_guess, (r_opt, r_guess)


# ------------------------------------------------------------------ (3) refused options

def test_default_config_is_refused_with_alternatives():
    cfg = replace(gaitopt.Config(), solver=replace(gaitopt.Config().solver, name="adjoint-cg"))
    with pytest.raises(ConfigError) as e:
        gaitopt.solve(cfg)
    assert e.value.field == "cost.name"
    assert "--preset paper" in e.value.message and "collocation" in e.value.message


@pytest.mark.parametrize("field", ["unilateral", "friction", "clearance", "joint_limits"])
def test_inequality_constraints_are_refused(field):
    cfg = _cfg()
    cfg = replace(cfg, constraints=replace(cfg.constraints, **{field: True}))
    with pytest.raises(ConfigError) as e:
        check_options(GaitProblem(cfg))
    assert e.value.field == f"constraints.{field}"
    assert "--preset paper" in e.value.message


@pytest.mark.parametrize("cost, regen", [("positive-work", False), ("electrical", False)])
def test_non_smooth_costs_are_refused(cost, regen):
    cfg = _cfg()
    cfg = replace(cfg, cost=replace(cfg.cost, name=cost, regeneration=regen))
    with pytest.raises(ConfigError) as e:
        gaitopt.solve(cfg)
    assert e.value.field == "cost.name" and "net-work" in e.value.message


def test_walking_is_refused_with_a_clear_error():
    """The adjoint is written for the paper's case (stance then flight, four joints)."""
    cfg = _cfg()
    walk = replace(cfg, gait=replace(cfg.gait, kind="walk"))
    with pytest.raises(ConfigError) as e:
        check_options(GaitProblem(walk))
    assert e.value.field == "solver.name" and "stance" in e.value.message and "collocation" in e.value.message


def test_swing_height_is_inert_without_clearance():
    """constraints.swing_height only acts through constraints.clearance (collocation and
    verification alike); clearance is refused, so any swing height is accepted with it off."""
    cfg = _cfg()
    assert cfg.constraints.clearance is False
    check_options(GaitProblem(replace(cfg, constraints=replace(cfg.constraints, swing_height=0.2))))
    on = replace(cfg, constraints=replace(cfg.constraints, clearance=True, swing_height=0.2))
    with pytest.raises(ConfigError) as e:
        check_options(GaitProblem(on))
    assert e.value.field == "constraints.clearance"


def test_raw_on_the_rk4_grid_round_trips(coarse):
    """to_raw hands over every RK4 node (M + 1 per phase, the integrated states, the
    piecewise-linear torques there); from_raw recovers the unknowns from it."""
    ap = coarse
    x = ap.from_raw(initial_guess(ap.problem))
    ev = ap.evaluate(x, 0.0, np.zeros(14), grad=False)
    raw = ap.to_raw(ev)
    assert raw["stance"]["q"].shape == (7, ap.M + 1) and raw["flight"]["v"].shape == (7, ap.M + 1)
    np.testing.assert_allclose(ap.from_raw(raw), x, atol=1e-12)
    # the flight column j is the RK4 node M − j (reflected time), ending at landing
    qq, _ = ap.model.flight_full(ev.Z[:, 0])
    np.testing.assert_allclose(raw["flight"]["q"][:, -1], np.array(qq).ravel(), atol=1e-12)


def test_paper_preset_and_smooth_costs_are_accepted():
    for cost, regen in (("net-work", True), ("torque-squared", False), ("electrical", True)):
        cfg = _cfg()
        check_options(GaitProblem(replace(cfg, cost=replace(cfg.cost, name=cost, regeneration=regen))))


# ------------------------------------------------------------------ (4) iteration limit

def test_short_run_reports_max_iterations_not_success():
    calls = []
    cfg = _cfg(intervals_stance=8, intervals_flight=4, max_iter=4)
    sol = gaitopt.solve(cfg, progress=lambda i, obj, res: calls.append((i, obj, res)))
    assert sol.solver == "adjoint-cg"
    assert sol.status == "max-iterations" and sol.success is False and not sol.ok
    assert sol.iterations == 4
    assert [c[0] for c in calls] == [1, 2, 3, 4]
    assert all(np.isfinite(c[1]) and c[2] >= 0 for c in calls)
    assert sol.worst_constraint[0].startswith("liftoff.continuity")
    assert sol.worst_constraint[1] == pytest.approx(calls[-1][2])
    # the raw arrays are on the RK4 grid itself (M = 128 steps → 2·64 + 1 points per phase),
    # so the shared sampling and verification see every integrated state
    assert sol.raw["stance"]["q"].shape == (7, 129) and sol.raw["flight"]["tau"].shape == (4, 129)
    assert sol.raw["stance"]["f"].shape == (2, 129) and not np.any(sol.raw["flight"]["f"])
    assert np.isfinite(sol.verification["energy_balance_residual_W"])
    # the periodic landing holds by construction (eqs. 24–27)
    assert sol.verification["periodicity_q"] < 1e-9 and sol.verification["periodicity_v"] < 1e-9


# ------------------------------------------------------------------ (5) restoration + reduced CG

@pytest.mark.slow
def test_feasibility_phase_closes_take_off_from_the_built_in_guess():
    """From the built-in guess (max|c| ≈ 19) the Gauss–Newton restoration phase
    reaches a continuous take-off (max|c| < 1e-9) on a coarse grid; the run is
    then stopped by the iteration limit and honestly reports max-iterations."""
    calls = []
    cfg = _cfg(intervals_stance=8, intervals_flight=4, max_iter=25)
    sol = gaitopt.solve(cfg, progress=lambda i, obj, res: calls.append((i, obj, res)))
    assert calls[0][2] > 1.0
    assert sol.worst_constraint[1] < 1e-4
    assert sol.status == "max-iterations" and sol.success is False
    assert sol.iterations == 25 and [c[0] for c in calls] == list(range(1, 26))
    assert "Gauss–Newton" in sol.message


@pytest.mark.slow
def test_reduced_cg_decreases_the_cost_on_the_feasible_set():
    """After restoration, every CG iterate stays feasible (max|c| < 1e-4) and
    the cost does not increase (Armijo on the restored arc)."""
    calls = []
    cfg = _cfg(intervals_stance=8, intervals_flight=4, max_iter=40)
    gaitopt.solve(cfg, progress=lambda i, obj, res: calls.append((i, obj, res)))
    feas = [c for c in calls if c[2] < 1e-8]          # restoration tolerance 1e-9
    first = next(k for k, c in enumerate(calls) if c[2] < 1e-8)
    assert len(feas) == len(calls) - first and len(feas) >= 10
    E = [c[1] for c in feas]
    assert all(b <= a + 1e-9 for a, b in zip(E, E[1:]))
    assert E[-1] < E[0] - 1.0
