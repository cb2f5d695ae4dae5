"""gaitopt.Solver: one built NLP (S, T as parameters), many solves, warm starts."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import gaitopt
from gaitopt import config as C
from gaitopt.problem.gait import GaitProblem

R = dataclasses.replace


def _paper(ns=60, nf=12):
    cfg = C.preset("paper")
    return R(cfg, solver=R(cfg.solver, intervals_stance=ns, intervals_flight=nf))


@pytest.fixture(scope="module")
def solver():
    return gaitopt.Solver(_paper())


@pytest.fixture(scope="module")
def first(solver):
    sol = solver.solve()
    assert sol.ok, (sol.status, sol.failed_checks)
    return sol


def _landing_x(sol):
    problem = GaitProblem(sol.config)
    qT = np.asarray(sol.raw[problem.phases[-1].name]["q"])[:, -1]
    return float(np.array(problem.dyn.point_pos[problem.schedule.landing](qT))[0, 0])


def test_another_step_length_on_the_same_nlp_is_solved_for_that_gait(solver, first):
    sol = solver.solve(step_length=0.55, guess=first)
    assert sol.ok
    assert sol.config.gait.step_length == 0.55 and sol.config.gait.step_period == first.config.gait.step_period
    assert _landing_x(sol) == pytest.approx(0.55, abs=1e-9)       # S reached the NLP as a parameter
    assert _landing_x(first) == pytest.approx(0.5, abs=1e-9)


def test_warm_start_takes_fewer_iterations_than_a_cold_one_and_finds_the_same_gait(solver, first):
    warm = solver.solve(step_length=0.52, guess=first)
    cold = solver.solve(step_length=0.52, guess="cold")
    assert warm.ok and cold.ok
    assert warm.iterations < cold.iterations
    assert warm.costs["net-work"] == pytest.approx(cold.costs["net-work"], rel=0.05, abs=0.02)


def test_a_warm_start_from_one_of_its_solutions_is_the_same_whatever_came_between(solver, first):
    """guess=first uses first's multipliers even after other solves (a sweep from one anchor)."""
    a = solver.solve(step_length=0.53, guess=first)
    solver.solve(step_length=0.47, guess="cold")
    b = solver.solve(step_length=0.53, guess=first)
    assert a.ok and b.ok
    assert a.iterations == b.iterations and a.objective == pytest.approx(b.objective, rel=1e-12)
    c = solver.solve(step_length=0.53, guess=dataclasses.replace(first))   # a copy: primal values only
    assert c.ok and c.iterations != a.iterations


def test_a_warm_start_over_its_budget_is_solved_again_from_scratch(solver, first, monkeypatch):
    """A warm start that has not converged within api.WARM_BUDGET iterations is abandoned for a
    solve from scratch: the same gait as asking for it, and the message and counts say so."""
    import gaitopt.api as api
    cold = solver.solve(step_length=0.56, guess="cold")
    monkeypatch.setattr(api, "WARM_BUDGET", 2)
    seen = []
    retried = solver.solve(step_length=0.56, guess=first, progress=lambda it, f, v: seen.append(it))
    assert retried.ok and cold.ok
    assert "warm start from the previous solution stopped after 2 iterations (over-budget)" in retried.message
    assert "solved again from scratch" in retried.message
    assert retried.iterations == 2 + cold.iterations
    assert retried.objective == pytest.approx(cold.objective, rel=1e-12)
    assert seen[0] == 0 and all(b > a for a, b in zip(seen, seen[1:]))   # one count across both
    monkeypatch.setattr(api, "WARM_BUDGET", 10_000)
    warm = solver.solve(step_length=0.56, guess=first)
    assert warm.ok and "solved again" not in warm.message and warm.iterations < cold.iterations


def test_a_primal_warm_start_has_the_budget_too_and_fallback_false_returns_it(solver, first, monkeypatch):
    """A guess of primal values only (a copy of a Solution, a raw dict) is budgeted as a warm start
    with multipliers: over it, solved from scratch; with ``fallback=False`` returned as it ended."""
    import gaitopt.api as api
    monkeypatch.setattr(api, "WARM_BUDGET", 2)
    copy = dataclasses.replace(first)                  # not one of the Solver's: primal values only
    retried = solver.solve(step_length=0.54, guess=copy)
    assert retried.ok
    assert "warm start from the guess (primal values) stopped after 2 iterations (over-budget)" in retried.message
    left = solver.solve(step_length=0.54, guess=copy, fallback=False)
    assert not left.success and left.status == "over-budget" and left.iterations == 2
    assert "solved again" not in left.message
    with pytest.raises(gaitopt.ConfigError, match="fallback"):
        solver.solve(guess=copy, fallback="no")


def test_the_budget_counts_iterations_and_their_pace():
    from gaitopt.solvers.ipopt import _IterationCallback
    cb = _IterationCallback(1, 1, None, np.zeros(1), np.zeros(1))
    cb.reset(None, np.zeros(1), np.zeros(1), budget=10, first=0)
    cb.stamps = [0.0, 0.01, 0.02, 0.03, 0.04, 0.05]
    cb.it = 5
    assert not cb._spent()
    cb.stamps.append(0.2)               # 0.2 s: more than 10 iterations at the median pace of 0.01 s
    assert cb._spent()
    cb.stamps, cb.it = [0.0, 0.01], 10  # called at the start and after nine iterations
    assert not cb._spent()
    cb.it = 11                          # ten iterations done
    assert cb._spent()
    cb.reset(None, np.zeros(1), np.zeros(1), budget=None, first=0)
    cb.it = 10 ** 6
    assert not cb._spent()


def test_a_stalled_cold_solve_is_begun_again_on_the_robust_instance(monkeypatch):
    """An iteration far slower than the median (MUMPS's delayed-pivot pathology) stops the cold
    solve; it is begun again from the same start with MUMPS's pivot tolerance at 1e-8."""
    from gaitopt.solvers import ipopt as I
    cfg = _paper(12, 4)
    ref = gaitopt.solve(cfg)
    monkeypatch.setattr(I, "STALL_MIN_S", 0.0)
    monkeypatch.setattr(I, "STALL_FACTOR", 0.0)      # every iteration after STALL_AFTER "stalls"
    monkeypatch.setattr(I, "STALL_AFTER", 3)
    import gaitopt.api as api
    api._BUILT.__dict__.pop("cache", None)
    seen = []
    sol = gaitopt.solve(cfg, progress=lambda it, f, v: seen.append(it))
    assert "linear solves stalled (iteration 3 took" in sol.message
    assert "begun again with MUMPS's pivot tolerance at 1e-8" in sol.message
    assert sol.status == ref.status == "optimal" and sol.iterations > 3   # (too coarse a mesh to verify)
    assert sol.costs["net-work"] == pytest.approx(ref.costs["net-work"], rel=0.02, abs=0.005)
    assert seen[0] == 0 and all(b > a for a, b in zip(seen, seen[1:]))
    api._BUILT.__dict__.pop("cache", None)


def test_a_stall_is_one_iteration_far_slower_than_the_median():
    from gaitopt.solvers import ipopt as I
    cb = I._IterationCallback(1, 1, None, np.zeros(1), np.zeros(1))
    cb.reset(None, np.zeros(1), np.zeros(1), budget=None, first=0, watch=True)
    cb.stamps = list(np.arange(I.STALL_AFTER + 2) * 0.03)        # steady: 30 ms each
    assert cb._stall() is None
    cb.stamps.append(cb.stamps[-1] + 0.5)                          # 0.5 s: slow, but under STALL_MIN_S
    assert cb._stall() is None
    cb.stamps.append(cb.stamps[-1] + 2.0)                          # 2 s: over 1 s and 40 × 30 ms
    last, median = cb._stall()
    assert last == pytest.approx(2.0) and median == pytest.approx(0.03)
    cb.watch = False
    assert cb._stall() is None
    cb.reset(None, np.zeros(1), np.zeros(1), budget=None, first=0, watch=True)
    cb.stamps = [0.0, 0.03, 5.0]                                   # too few iterations to judge
    assert cb._stall() is None


def test_the_same_gait_as_gaitopt_solve(first):
    ref = gaitopt.solve(_paper())
    assert first.iterations == ref.iterations
    assert first.objective == pytest.approx(ref.objective, rel=1e-9)


def test_a_guess_on_another_mesh_is_resampled():
    coarse = gaitopt.Solver(_paper(20, 4)).solve()
    fine = gaitopt.Solver(_paper(30, 6))
    sol = fine.solve(guess=coarse)
    assert sol.success
    assert [len(p["mesh"]) - 1 for p in sol.phases] == [30, 6]


def test_bad_guess_is_a_config_error(solver):
    with pytest.raises(gaitopt.ConfigError) as e:
        solver.solve(guess="warmish")
    assert e.value.field == "guess"


def test_gaitopt_solve_reuses_the_built_nlp_for_another_speed_only():
    """gaitopt.solve builds the NLP once per problem in a thread; a new step length or
    period reuses it (same result as a fresh build), anything else builds anew."""
    import gaitopt.api as api

    cfg = _paper(20, 5)
    api._BUILT.__dict__.get("cache", {}).clear()
    a = gaitopt.solve(cfg)
    assert "transcription" in a.timings
    b = gaitopt.solve(R(cfg, gait=R(cfg.gait, step_length=0.55)))
    assert "transcription" not in b.timings and _landing_x(b) == pytest.approx(0.55, abs=1e-9)
    api._BUILT.cache.clear()
    fresh = gaitopt.solve(R(cfg, gait=R(cfg.gait, step_length=0.55)))
    assert fresh.iterations == b.iterations and fresh.objective == b.objective
    other = gaitopt.solve(R(cfg, constraints=R(cfg.constraints, mu=0.5)))
    assert "transcription" in other.timings           # not a parameter of the cache: built again


def test_a_reused_nlp_starts_where_a_fresh_build_would():
    """The cost slacks' start depends on the gait (∝ m g S/T): a reused NLP's start is the
    fresh build's, so the electrical problem gets the same solve either way."""
    import gaitopt.api as api
    from gaitopt.transcription.collocation import build
    from gaitopt.transcription.guess import initial_guess

    cfg = C.Config(solver=R(C.Config().solver, intervals_stance=12, intervals_flight=4))
    other = GaitProblem(R(cfg, gait=R(cfg.gait, step_length=0.55)))
    tr = build(GaitProblem(cfg))
    fresh = build(other)
    assert np.array_equal(tr.pack(initial_guess(other, mesh=tr.mesh), other), fresh.layout.guess)
    api._BUILT.__dict__.get("cache", {}).clear()
    gaitopt.solve(cfg)
    reused = gaitopt.solve(R(cfg, gait=R(cfg.gait, step_length=0.55)))
    api._BUILT.cache.clear()
    new = gaitopt.solve(R(cfg, gait=R(cfg.gait, step_length=0.55)))
    assert "transcription" not in reused.timings and "transcription" in new.timings
    assert reused.iterations == new.iterations and reused.objective == new.objective


@pytest.mark.slow
def test_a_warm_start_at_an_infeasible_speed_ends_infeasible_not_at_the_iteration_limit():
    """4 m/s is beyond the built-in robot's torque limits.  Warm-started from the 1 m/s gait,
    IPOPT (without its infeasibility heuristics) ran 3000 iterations on the default mesh; the
    budget hands it to a cold solve, which says "infeasible"."""
    base = C.Config()
    s = gaitopt.Solver(R(base, solver=R(base.solver, intervals_stance=20, intervals_flight=4)))
    a = s.solve()
    assert a.ok
    b = s.solve(step_length=1.6, step_period=0.4, guess=a)
    assert b.status == "infeasible" and not b.ok
    assert "solved again from scratch" in b.message


def _coarse(**constraints):
    base = C.Config()
    return R(base, solver=R(base.solver, intervals_stance=20, intervals_flight=4),
             constraints=R(base.constraints, **constraints))


def test_settings_change_bounds_and_parameters_on_the_built_nlp():
    """A torque limit (a bound) and the friction coefficient (an NLP parameter) changed per
    solve give exactly what a Solver built with them gives."""
    s = gaitopt.Solver(_coarse())
    s.solve()
    changed = s.solve(settings={"robot": {"knee": {"torque_limit": 200.0}}, "constraints": {"mu": 0.6}},
                      guess="cold")
    base = _coarse(mu=0.6)
    fresh = gaitopt.Solver(R(base, robot=R(base.robot, knee=R(base.robot.knee, torque_limit=200.0)))).solve()
    assert changed.status == fresh.status == "optimal"
    assert changed.config.robot.knee.torque_limit == 200.0 and changed.config.constraints.mu == 0.6
    assert changed.iterations == fresh.iterations
    assert changed.objective == pytest.approx(fresh.objective, rel=1e-12)
    assert max(abs(np.asarray(changed.raw["stance"]["tau"])[1])) <= 200.0 + 1e-6   # the knee's bound


def test_settings_that_change_the_nlp_itself_are_refused_with_what_they_change():
    from gaitopt.errors import ConfigError
    # drives without a torque slew limit of their own: the default drives' 3000 N m/s takes
    # precedence over constraints.max_torque_rate (their rate rows exist and keep their bound)
    base = _coarse()
    free = {name: R(d, torque_rate_limit=None) for name, d in base.robot.drives.items()}
    s = gaitopt.Solver(R(base, robot=R(base.robot, drives=free)))
    for settings, what in (({"cost": {"name": "positive-work"}}, "objective and constraints"),
                           ({"constraints": {"max_torque_rate": 2000.0}}, "constraint rows"),
                           ({"robot": {"thigh": {"mass": 8.0}}}, "decision variables")):
        with pytest.raises(ConfigError, match=what):
            s.solve(settings=settings)
    with pytest.raises(ConfigError, match="settings.solver"):
        s.solve(settings={"solver": {"max_iter": 10}})
    with pytest.raises(ConfigError, match="torque_limit"):
        s.solve(settings={"robot": {"knee": {"torque_limit": -1.0}}})
    with pytest.raises(TypeError, match="^settings: "):
        s.solve(settings=3)


def test_the_guess_torques_fitted_at_all_points_at_once_are_those_point_by_point():
    """transcription/guess.py fits the guess's torques with M, h and J evaluated at every point
    in one mapped call: the same numbers as one call per point (the start decides IPOPT's path)."""
    from gaitopt.transcription.guess import _fit_torques

    problem = GaitProblem(C.Config())
    dyn, rng = problem.dyn, np.random.default_rng(3)
    N = 9
    q, v, a = (rng.normal(0.0, 0.5, (dyn.nq, N)) for _ in range(3))
    contact = problem.contacts[0]
    tau, f = _fit_torques(problem, q, v, a, contact)
    for j in range(N):
        lhs = np.array(dyn.M(q[:, j])) @ a[:, j] + np.array(dyn.h(q[:, j], v[:, j])).ravel()
        A = np.hstack([dyn.B, np.array(dyn.point_jac[contact](q[:, j])).T])
        sol = np.linalg.lstsq(A, lhs, rcond=None)[0]
        lim = problem.tau_limit
        np.testing.assert_array_equal(tau[:, j], np.clip(sol[:dyn.n_joints], -0.9 * lim, 0.9 * lim))
        assert f[0, j] == sol[dyn.n_joints] and f[1, j] == max(sol[dyn.n_joints + 1], 1.0)


def test_a_cold_budget_holds_over_a_stalled_solves_robust_rerun(monkeypatch):
    """Solver.solve(cold_budget=N): each solve from scratch stops within N iterations, the rerun
    on the robust instance after a stall (here: every iteration counts as one) included."""
    from gaitopt.solvers import ipopt

    monkeypatch.setattr(ipopt, "STALL_FACTOR", 0.0)
    monkeypatch.setattr(ipopt, "STALL_MIN_S", 0.0)
    monkeypatch.setattr(ipopt, "STALL_AFTER", 3)
    cfg = C.Config(solver=R(C.Config().solver, intervals_stance=12, intervals_flight=4, starts=("guess",)))
    sol = gaitopt.Solver(cfg).solve(guess="cold", cold_budget=15)
    assert "stalled" in sol.message and sol.status == "over-budget" and not sol.success
    assert sol.iterations <= 15 + 1
    with pytest.raises(gaitopt.ConfigError, match="cold_budget"):
        gaitopt.Solver(cfg).solve(cold_budget=0)
