"""The optimal stride (gait.stride = "optimal"): the step period a decision variable at a fixed
speed, S = v T.  Its optimum is verified and no dearer than the fixed stride's at the same speed;
fixed-stride re-solves on either side of the solved period cost more and the cost's central
difference in T vanishes (the new variable's finite-difference check); every output reads the
solved S and T; bad bounds are one line and exit 2."""
from __future__ import annotations

import csv
import json

import pytest

import gaitopt
from gaitopt import cli
from gaitopt.sweep.store import read_rows

OPTIMAL = {"gait": {"stride": "optimal"}}
EPS = 0.01          # the fixed-stride re-solves at T*(1 ± EPS): near enough for J(T) to be a parabola,
                    # far enough for its rise (1e-4 of J) to stand above IPOPT's tolerance


@pytest.fixture(scope="module")
def optimum():
    return gaitopt.solve(OPTIMAL)


def test_the_optimal_stride_is_verified_at_the_speed_and_no_dearer_than_the_fixed_one(optimum, default_solution):
    fixed = default_solution
    assert optimum.ok, optimum.message
    g, st = optimum.config.gait, optimum.stride
    assert st["mode"] == "optimal" and g.stride == "fixed"        # verified as the fixed stride it found
    assert g.step_length / g.step_period == pytest.approx(fixed.config.gait.speed, rel=1e-12)
    assert st["step_period_s"] == g.step_period and st["step_length_m"] == g.step_length
    assert 0.2 < g.step_period < 1.5 and st["at_bound"] is None
    assert optimum.objective <= fixed.objective + 1e-6 * fixed.objective
    assert optimum.costs["electrical"] <= fixed.costs["electrical"] * (1 + 1e-4)
    # the phases last α T* and (1 − α) T*
    assert sum(p["duration_s"] for p in optimum.phases) == pytest.approx(g.step_period, rel=1e-12)


def test_fixed_strides_beside_the_optimum_cost_more_and_the_slope_in_t_vanishes(optimum):
    g = optimum.config.gait
    t, v = g.step_period, g.speed
    solver = gaitopt.Solver()                      # fixed stride, started from the optimum's values
    costs = {}
    for sign in (-1, 1):
        tt = t * (1 + sign * EPS)
        sol = solver.solve(v * tt, tt, guess=optimum)
        assert sol.ok, sol.message
        assert sol.config.gait.stride == "fixed" and sol.stride is None
        costs[sign] = sol.objective
    j = optimum.objective
    assert costs[-1] >= j - 1e-7 * j and costs[1] >= j - 1e-7 * j
    dt = EPS * t
    central = (costs[1] - costs[-1]) / (2 * dt)               # dJ/dT at T*: zero at an interior optimum
    one_sided = max(costs[1] - j, costs[-1] - j) / dt         # the curvature's slope a step away
    assert one_sided > 0
    assert abs(central) * t / j < 1e-3                        # relative to the cost scale J/T
    assert abs(central) < 0.25 * one_sided


def test_the_written_solution_reads_the_solved_stride(optimum, tmp_path):
    gaitopt.write_outputs(optimum, tmp_path)
    d = json.loads((tmp_path / "solution.json").read_text())
    g = d["config"]["gait"]
    assert d["stride"]["step_period_s"] == g["step_period"] == optimum.config.gait.step_period
    with open(tmp_path / "trajectory.csv") as f:
        rows = list(csv.DictReader(f))
    assert float(rows[-1]["t"]) == pytest.approx(g["step_period"], rel=1e-9)
    from gaitopt.views.data import load_run

    run = load_run(tmp_path)
    assert run.step_period == g["step_period"] and run.step_length == g["step_length"]


def test_a_period_bound_that_binds_is_reported_with_its_price():
    sol = gaitopt.solve({"gait": {"stride": "optimal", "step_period_max": 0.4}})
    assert sol.ok, sol.message
    assert sol.config.gait.step_period == pytest.approx(0.4, rel=1e-6)
    assert sol.stride["at_bound"] == "step_period_max"
    lim = {r["limit"]: r for r in sol.binding_limits}
    assert "gait.step_period_max" in lim and lim["gait.step_period_max"]["sensitivity"] < 0


def test_a_warm_started_optimal_stride_follows_the_speed():
    solver = gaitopt.Solver(OPTIMAL)
    a = solver.solve(0.5, 0.5)
    b = solver.solve(0.55, 0.5)                    # 1.1 m/s, from a (primal and dual values)
    assert a.ok and b.ok, (a.message, b.message)
    assert b.config.gait.speed == pytest.approx(1.1, rel=1e-12)
    assert b.stride["step_period_s"] != a.stride["step_period_s"]


def _cli_error(capsys, *argv) -> str:
    rc = cli.main([*argv])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert err.count("\n") == 1, err
    return err


@pytest.mark.parametrize("sets, field", [
    (["gait.step_period_min=0.8", "gait.step_period_max=0.5"], "gait.step_period_min"),
    (["gait.step_period_min=0"], "gait.step_period_min"),
    (["gait.step_period_max=-1"], "gait.step_period_max"),
    (["gait.stride=best"], "gait.stride"),
    (["gait.stride=optimal", "solver.name=adjoint-cg"], "gait.stride"),
])
def test_bad_stride_input_is_one_line(capsys, sets, field):
    argv = ["solve", "--quiet", "--out", "/nonexistent/never-written"]
    for s in sets:
        argv += ["--set", s]
    assert field in _cli_error(capsys, *argv)


def test_a_swept_step_with_the_optimal_stride_is_one_line(capsys, tmp_path):
    err = _cli_error(capsys, "sweep", "--out", str(tmp_path / "s"), "--speed", "1", "--step-length", "0.4,0.5",
                     "--stride", "optimal")
    assert "--step-length" in err
    err = _cli_error(capsys, "sweep", "--out", str(tmp_path / "s"), "--speed", "1", "--stride", "free")
    assert "--stride" in err


def test_a_sweep_over_strides_finds_the_optimal_one_no_dearer(tmp_path):
    out = tmp_path / "s"
    rc = cli.main(["sweep", "--out", str(out), "-q", "--speed", "0.9,1.1", "--stride", "fixed,optimal",
                   "--set", "solver.intervals_stance=16", "--set", "solver.intervals_flight=4"])
    rows = read_rows(out)
    assert rc == 0, [r["message"] for r in rows]
    by = {(r["speed"], r["gait.stride"]): r for r in rows}
    assert len(by) == 4
    for v in (0.9, 1.1):
        fix, opt = by[(v, "fixed")], by[(v, "optimal")]
        assert fix["stride"] == "fixed" and opt["stride"] == "optimal"
        assert opt["speed_m_s"] == pytest.approx(v, rel=1e-12) == fix["speed_m_s"]
        assert fix["step_length_m"] == 0.5 and opt["step_period_s"] != fix["step_period_s"]
        assert opt["objective"] <= fix["objective"] * (1 + 1e-6)
        sol = json.loads((out / opt["folder"] / "solution.json").read_text())
        assert sol["config"]["gait"]["step_period"] == opt["step_period_s"]
