"""Adaptive mesh refinement (refine.py): where it refines, that refinement
lowers the error estimate, how the uncertainty is estimated, that a figure at
its bound is reported as such, and that a converged figure's band contains the
figure of a twice finer uniform mesh."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from gaitopt import config as C
from gaitopt.api import Solver
from gaitopt.problem.gait import GaitProblem
from gaitopt.refine import (_settled, at_bound, figures, format_figures, halve_mesh, interval_errors,
                            observed_order, refine_mesh, solve_adaptive, uncertainty)

R = dataclasses.replace


def test_refinement_cuts_the_intervals_whose_error_is_largest():
    mesh = {"stance": np.linspace(0, 1, 6), "flight": np.linspace(0, 1, 3)}
    err = {"stance": np.array([0.01, 0.02, 5.0, 0.03, 0.5]), "flight": np.array([0.02, 40.0])}
    new = refine_mesh(mesh, err, target=0.1)
    # the knots of the old mesh stay; new knots only inside the intervals above the target
    for k in mesh:
        assert set(np.round(mesh[k], 12)) <= set(np.round(new[k], 12))
        added = np.setdiff1d(np.round(new[k], 12), np.round(mesh[k], 12))
        inside = np.searchsorted(mesh[k], added) - 1
        assert set(inside) == set(np.flatnonzero(err[k] > 0.1))
    # more error, more cuts: (e/target)^(1/5) parts, 2 to 4
    assert len(new["flight"]) - len(mesh["flight"]) == 3      # 400^(1/5) = 3.3 → 4 parts
    assert len(new["stance"]) - len(mesh["stance"]) == 2 + 1  # 50^(1/5) = 2.2 → 3 parts; 5^(1/5) → 2


def test_when_every_interval_meets_the_target_the_worst_quarter_is_halved():
    mesh = {"stance": np.linspace(0, 1, 9)}
    err = {"stance": np.array([1, 2, 3, 8, 7, 4, 5, 6]) * 1e-3}
    new = refine_mesh(mesh, err, target=0.1)["stance"]
    added = np.setdiff1d(np.round(new, 12), np.round(mesh["stance"], 12))
    assert sorted(np.searchsorted(mesh["stance"], added) - 1) == [3, 4]     # the two largest


def _coarse(ns=16, nf=4):
    base = C.preset("paper")          # 20 iterations: the estimate, not the optimum, is under test
    return R(base, solver=R(base.solver, intervals_stance=ns, intervals_flight=nf))


def test_refining_by_the_estimate_lowers_the_largest_error():
    cfg = _coarse()
    problem = GaitProblem(cfg)
    first = Solver(cfg).solve()
    assert first.success
    err = interval_errors(problem, first.raw)
    mesh = {k: np.asarray(first.raw[k]["mesh"]) for k in err}
    finer = refine_mesh(mesh, err, target=0.1)
    second = Solver(cfg, mesh=finer).solve()
    assert second.success
    err2 = interval_errors(problem, second.raw)
    worst = lambda e: max(float(np.max(v)) for v in e.values())   # noqa: E731
    assert worst(err2) < worst(err)
    # the solution carries its own (non-uniform) mesh into the files
    assert [len(p["mesh"]) for p in second.phases] == [len(finer[k]) for k in finer]


def test_halving_cuts_every_interval_in_two_and_keeps_the_knots():
    mesh = {"stance": np.array([0.0, 0.1, 0.15, 0.6, 1.0]), "flight": np.linspace(0, 1, 3)}
    new = halve_mesh(mesh)
    for k, m in mesh.items():
        assert len(new[k]) - 1 == 2 * (len(m) - 1)
        assert np.allclose(new[k][::2], m) and np.allclose(new[k][1::2], 0.5 * (m[1:] + m[:-1]))


def test_observed_order_of_three_meshes_with_unequal_ratios():
    # phi = 3 + C h^p on meshes of 45, 57 and 114 intervals (h = 1/N): p comes back
    for p in (0.7, 1.5, 2.0, 4.0):
        n = [45, 57, 114]
        phi = [3 + 5 * (1 / k) ** p for k in n]
        e21, e32 = phi[1] - phi[2], phi[0] - phi[1]
        assert observed_order(e21, e32, n[2] / n[1], n[1] / n[0]) == pytest.approx(p, rel=1e-6)
    assert np.isnan(observed_order(1.0, -1.0, 2.0, 2.0))          # oscillating: no order
    assert np.isnan(observed_order(1.0, 0.5, 2.0, 2.0))           # growing changes: no order


def test_the_band_is_three_times_the_larger_of_the_last_two_changes_off_systematic_meshes():
    # the hip's peak torque of the rate-limited default gait (36 + 9, 45 + 12, halved): a
    # three-mesh order through the error-driven meshes would claim +-1.2 N m (uniform 240 + 48: 148.0)
    u = uncertainty([141.045, 142.205, 143.970], [45, 57, 114], 1.0)
    assert u["uncertainty"] == pytest.approx(3 * (143.970 - 142.205))
    assert u["order"] is None
    assert uncertainty([1.0, 1.0], [10, 20], 0.5)["uncertainty"] == 0.5                  # the floor
    assert uncertainty([1.0], [10], 0.5)["uncertainty"] == np.inf                        # one mesh


def test_without_an_observed_order_the_band_is_at_least_the_stop_tests_tolerance():
    # the default gait's knee peak torque (36, 45, 57, 114 intervals): 3 x the last changes is
    # +-1.14 N m, and a uniform 184 + 44 mesh gives 114.63; 3 % of the figure holds it
    vals, n = [117.40, 115.97, 115.59, 115.90], [36, 45, 57, 114]
    assert uncertainty(vals, n, 1.0)["uncertainty"] == pytest.approx(3 * 0.38)
    u = uncertainty(vals, n, 1.0, rtol=0.03)
    assert u["uncertainty"] == pytest.approx(0.03 * 115.90) and "tolerance (3%)" in u["method"]
    assert abs(114.63 - 115.90) <= u["uncertainty"]
    # a larger change still sets it; the floor still applies
    assert uncertainty([100.0, 110.0], [10, 20], 1.0, rtol=0.03)["uncertainty"] == pytest.approx(30.0)
    assert uncertainty([1.0, 1.0], [10, 20], 0.5, rtol=0.03)["uncertainty"] == 0.5
    # a demonstrated order (three halvings) is not floored: its GCI stands
    phi = [10 + 40 / k for k in (50, 100, 200)]
    gci = uncertainty(phi, [50, 100, 200], 0.0, systematic=True, rtol=0.03)
    assert gci["order"] == pytest.approx(1.0) and gci["uncertainty"] < 0.03 * phi[-1]


def test_three_halvings_give_roaches_gci_at_the_observed_order_at_most_second():
    n = [50, 100, 200]
    for p, credited in ((1.0, 1.0), (2.0, 2.0), (3.0, 2.0)):
        phi = [10 + 40 * (1 / k) ** p for k in n]
        u = uncertainty(phi, n, 0.0, systematic=True)
        assert u["order"] == pytest.approx(p)
        assert u["uncertainty"] == pytest.approx(1.25 * abs(phi[1] - phi[2]) / (2 ** credited - 1))
        assert u["uncertainty"] >= abs(phi[2] - 10)                    # it holds the limit
    # oscillating, or one of the three at its bound: Fs 3 on the larger change
    assert uncertainty([10.0, 12.0, 11.0], n, 0.0, systematic=True)["uncertainty"] == pytest.approx(6.0)
    assert uncertainty([9.0, 10.0, 10.5], n, 0.0, pinned=[False, False, True],
                       systematic=True)["uncertainty"] == pytest.approx(3.0)


def test_a_figure_at_its_bound_on_both_meshes_is_no_evidence_one_that_reached_it_is():
    def h(torque, speed, bound):
        return (60, "error-driven", {"knee peak torque": (torque, "N m", "torque"),
                                     "knee peak speed": (speed, "rad/s", "speed")}, bound)
    at = {"knee peak torque": "limit 250 N m"}
    # pinned on both: the torque's zero change is ignored, the speed decides
    assert _settled([h(250.0, 8.0, at), h(250.0, 8.1, at)], 0.5, 0.03)
    assert not _settled([h(250.0, 8.0, at), h(250.0, 9.0, at)], 0.5, 0.03)
    # 183.7 -> 250 (reached its bound): a real change, not settled
    assert not _settled([h(183.7, 8.0, {}), h(250.0, 8.0, at)], 0.5, 0.03)
    assert not _settled([h(250.0, 8.0, at), h(250.0, 8.0, at)], 1.5, 0.03)   # an interval too coarse


def _knee_at_its_limit():
    """The default problem with the knee's torque limit at 250 N m and drives without a torque
    slew limit (as the built-in robot was before its drives had one): the knee's peak torque then
    sits at 250 N m (with the default drives' 3000 N m/s slew it peaks at about 116 N m)."""
    base = C.preset("default")
    r = base.robot
    drives = {name: R(d, torque_rate_limit=None) for name, d in r.drives.items()}
    return R(base, robot=R(r, drives=drives, knee=R(r.knee, torque_limit=250.0)))


def test_a_peak_torque_at_its_limit_is_found_at_its_bound():
    base = _knee_at_its_limit()
    cfg = R(base, solver=R(base.solver, intervals_stance=60, intervals_flight=12))
    sol = Solver(cfg).solve()
    assert sol.success
    bound = at_bound(GaitProblem(cfg), sol)
    assert sol.actuator_types["knee"]["peak_torque_Nm"] == pytest.approx(250.0, abs=1e-6)   # IPOPT holds it
    assert bound["knee peak torque"] == "limit 250 N m"
    assert "knee peak speed" not in bound and not any("power" in k for k in bound)


def _rate_limited():
    """The issue's problem: the built-in robot as it was then (ideal drives, hip and knee torque
    limits 150 and 250 N m) with constraints.max_torque_rate 3000 N m/s."""
    base = C.preset("default")
    r = base.robot
    robot = R(r, drives={"hip": C.Drive(), "knee": C.Drive()}, hip=R(r.hip, torque_limit=150.0),
              knee=R(r.knee, torque_limit=250.0))
    return R(base, robot=robot, constraints=R(base.constraints, max_torque_rate=3000.0))


@pytest.mark.slow
@pytest.mark.parametrize("case", ["rate-limited", "default"])
def test_every_band_contains_the_figure_of_a_twice_finer_uniform_mesh(case):
    # rate-limited, the issue's: the error-driven meshes said hip peak torque 142.2 +- 3.5 N m, a
    # uniform 240 + 48 mesh says 148.0.  Measured now: converged on 36, 45, 57 and 114 (halved)
    # intervals, hip 144.0 +- 5.3 N m; uniform 180 + 48: 148.5 (240 + 48: 148.0).  default: the
    # knee's peak torque 115.90 N m on 114 intervals, 114.63 on 184 + 44 (refine.py)
    cfg = _rate_limited() if case == "rate-limited" else C.preset("default")
    a = solve_adaptive(cfg)
    assert a.converged, a.message
    assert a.rounds[-1]["refinement"] == "halved"
    last = a.rounds[-1]["intervals"]
    solver = Solver(R(cfg, solver=R(cfg.solver, intervals_stance=2 * last["stance"],
                                    intervals_flight=2 * last["flight"])))
    fine = solver.solve()
    if not fine.success:          # the reference must be converged: an IPOPT stop at its acceptable
        fine = solver.solve(guess=fine)   # level (rate-limited, 180 + 48) goes on from where it stopped
    assert fine.success
    for key, (value, _, _) in figures(fine).items():
        f = a.figures[key]
        assert f["at_bound"] is None, key
        assert abs(value - f["value"]) <= f["uncertainty"], (key, f["value"], f["uncertainty"], value)


@pytest.mark.slow
def test_a_knee_peak_torque_at_its_limit_is_reported_at_its_bound():
    a = solve_adaptive(_knee_at_its_limit())
    f = a.figures["knee peak torque"]
    assert f["value"] == pytest.approx(250.0, abs=0.25)
    assert f["at_bound"] == "limit 250 N m" and np.isnan(f["uncertainty"])
    line = next(ln for ln in format_figures(a).splitlines() if "knee peak torque" in ln)
    assert "at its bound (limit 250 N m)" in line and "±" not in line
    written = a.solution.mesh_convergence["figures"]["knee peak torque"]
    assert written["uncertainty"] is None and written["at_bound"] == "limit 250 N m"


def test_cli_refine_reports_every_figure_with_its_uncertainty(tmp_path, capsys):
    import json

    from gaitopt.cli import main

    rc = main(["solve", "--preset", "paper", "--refine", "--set", "solver.intervals_stance=24",
               "--set", "solver.intervals_flight=8", "--out", str(tmp_path / "r")])
    out = capsys.readouterr().out
    mc = json.loads((tmp_path / "r" / "solution.json").read_text())["mesh_convergence"]
    assert rc == (0 if mc["converged"] else 1)
    assert "mesh convergence" in out and "knee peak torque" in out and " ± " in out
    assert len(mc["rounds"]) >= 2 and mc["rounds"][-1]["verified"]
    assert all(f["uncertainty"] is not None for f in mc["figures"].values())
    # the written solution is on the last, non-uniform mesh
    phases = json.loads((tmp_path / "r" / "solution.json").read_text())["phases"]
    assert [len(p["mesh"]) - 1 for p in phases] == list(mc["rounds"][-1]["intervals"].values())
