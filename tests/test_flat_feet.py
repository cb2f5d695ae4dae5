"""Flat feet (robot.sole, docs/feet.md): the sole's kinematics against Pinocchio's, a flat-foot walk
verified, its trajectory.csv obeying the equations of motion with the heel and toe forces (Pinocchio,
tests/eom_check.py) and its centre of pressure on the sole, the verification's centre-of-pressure
figure failing where the force leaves the sole between the points, and bad soles refused in one line."""
from __future__ import annotations

import subprocess
import sys
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import gaitopt
from gaitopt import config as C
from gaitopt.errors import ConfigError
from gaitopt.problem.gait import GaitProblem, release_speed_least, swing_from_rest
from gaitopt.results.checks import failed_checks
from gaitopt.results.io import read_solution, read_trajectory
from gaitopt.results.verify import verify

from eom_check import worst_residual
from pin_oracle import Oracle

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "kelly_walker_feet.toml"
SOLE = C.load(EXAMPLE).robot.sole
HEEL, TOE = tuple(SOLE.heel), tuple(SOLE.toe)       # the example's sole (x, z) in the foot frame


@pytest.fixture(scope="module")
def walk(tmp_path_factory):
    sol = gaitopt.solve(str(EXAMPLE))
    out = tmp_path_factory.mktemp("flat") / "kelly-feet"
    gaitopt.write_outputs(sol, out)
    return sol, out


def test_the_contact_rows_are_the_heel_x_z_and_the_toe_z_per_pinocchio():
    problem = GaitProblem(C.load(EXAMPLE), EXAMPLE.parent)
    dyn = problem.dyn
    oracle = Oracle(problem.urdf, 9.81, joints=problem.joints, feet=problem.contacts)
    rng = np.random.default_rng(3)
    for _ in range(5):
        q, v = rng.uniform(-0.6, 0.6, dyn.nq), rng.uniform(-1.0, 1.0, dyn.nq)
        for foot in problem.contacts:
            heel, toe = (oracle.sole_point_jac(q, foot, p) for p in (HEEL, TOE))
            J = np.array(dyn.contact_jac[foot](q))
            assert J.shape == (3, dyn.nq)
            assert np.allclose(J, np.vstack([heel, toe[1:]]), atol=1e-10)
            # J̇v: the derivative of J v along v (central differences)
            eps = 1e-6
            fd = (np.array(dyn.contact_jac[foot](q + eps * v)) - np.array(dyn.contact_jac[foot](q - eps * v))) @ v
            assert np.allclose(np.array(dyn.contact_jdotv[foot](q, v)).ravel(), fd / (2 * eps), atol=1e-6)
            sole = np.array(dyn.sole_points[foot](q)).ravel()
            pos = np.array(dyn.contact_pos[foot](q)).ravel()
            assert np.allclose(pos, [sole[0], sole[1], sole[3]])
            assert np.hypot(sole[2] - sole[0], sole[3] - sole[1]) == pytest.approx(problem.robot.sole_length)


def test_a_flat_foot_walk_is_verified_with_its_ankles_actuated(walk):
    sol, _ = walk
    assert sol.success and sol.verified, (sol.status, sol.failed_checks)
    assert {"left_ankle", "right_ankle"} <= set(sol.joints)
    ankle = sol.actuators["left_ankle"]
    assert ankle["peak_torque_Nm"] > 1.0                       # the ankle does work
    assert sol.verification["min_cop_margin_m"] >= -1e-4


def test_its_trajectory_obeys_the_equations_of_motion_with_heel_and_toe_forces(walk):
    worst = worst_residual(walk[1])
    assert worst.relative <= 0.01, worst


def test_its_centre_of_pressure_lies_on_the_stance_sole(walk):
    _, out = walk
    tr = read_trajectory(out / "trajectory.csv")
    js = read_solution(out / "solution.json")
    oracle = Oracle((out / "robot.urdf").read_text(), 9.81, joints=tuple(js["joints"]), feet=tuple(js["contacts"]))
    base, joints = js["base"], js["joints"]
    Q = np.array([tr[f"base_{b}"] for b in base] + [tr[f"q_{j}"] for j in joints]).T
    foot = js["contacts"][0]
    fh, ft = tr[f"grf_z_heel_{foot}"], tr[f"grf_z_toe_{foot}"]
    loaded = (fh + ft) >= 1.0
    assert loaded.sum() > 100
    for k in np.flatnonzero(loaded):
        pin.framesForwardKinematics(oracle.model, oracle.data, oracle.to_pin(Q[k]))
        frame = oracle.data.oMf[oracle.fid[foot]]
        heel_x, toe_x = ((frame.translation + frame.rotation @ np.array([p[0], 0.0, p[1]]))[0] for p in (HEEL, TOE))
        cop = tr[f"cop_x_{foot}"][k]
        assert cop == pytest.approx((fh[k] * heel_x + ft[k] * toe_x) / (fh[k] + ft[k]), abs=1e-7)
        assert heel_x - 1e-6 <= cop <= toe_x + 1e-6
    assert np.all(np.isnan(tr[f"cop_x_{foot}"][(fh + ft) < 1e-3]))


def _thawed(x):
    if isinstance(x, Mapping):
        return {k: _thawed(v) for k, v in x.items()}
    return np.array(x) if isinstance(x, np.ndarray) else x


def test_a_toe_force_below_zero_between_the_points_fails_the_centre_of_pressure_check(walk):
    """At the points every normal force is ≥ 0, but the quadratic through a loaded knot, a nearly
    unloaded centre and an unloaded knot dips below zero between them: the CoP leaves the sole."""
    sol, _ = walk
    problem = GaitProblem(sol.config, EXAMPLE.parent)
    raw = _thawed(sol.raw)
    f = np.array(raw["stance"]["f"], float)
    k = 40                                       # a knot (even index) in mid-stance
    f[2, k], f[2, k + 1], f[2, k + 2] = 50.0, 1.0, 0.0
    raw["stance"]["f"] = f
    fig = verify(problem, raw)
    assert fig["min_normal_force_N"] < 0 and fig["min_cop_margin_m"] < -1e-4
    assert "min_cop_margin_m" in failed_checks(problem.config, fig)
    ok = verify(problem, _thawed(sol.raw))
    assert "min_cop_margin_m" not in failed_checks(problem.config, ok)


@pytest.mark.parametrize("sole, field, words", [
    ({"heel": [0.1, 0.0], "toe": [0.1, 0.0]}, "robot.sole.toe", "not ahead of heel"),
    ({"heel": [0.02, 0.0], "toe": [0.2, 0.0]}, "robot.sole.heel", "does not contain the foot frame"),
    ({"heel": [-0.2, 0.0], "toe": [-0.05, 0.0]}, "robot.sole.toe", "does not contain the foot frame"),
    ({"heel": [0.1, 0.0], "toe": [-0.1, 0.0]}, "robot.sole.toe", "not ahead of heel"),
    ({"heel": [-0.1, 0.0]}, "robot.sole.toe", "missing"),
    ({"heel": [-0.1, 0.0, 0.0], "toe": [0.1, 0.0]}, "robot.sole.heel", "expected [x, z]"),
    ({"heel": [-0.0002, 0.0], "toe": [0.0003, 0.0]}, "robot.sole.toe", "long"),
])
def test_a_bad_sole_is_refused_naming_its_field(sole, field, words):
    with pytest.raises(ConfigError) as exc:
        C.with_settings(C.Config(), {"robot": {"sole": sole}})
    assert exc.value.field == field and words in exc.value.message


def test_flat_feet_are_collocation_only():
    sole = {"heel": [-0.1, 0.0], "toe": [0.1, 0.0]}
    for settings in ({"robot": {"sole": sole}, "solver": {"name": "adjoint-cg"}},):
        with pytest.raises(ConfigError) as exc:
            C.with_settings(C.Config(), settings)
        assert exc.value.field == "robot.sole"


def test_the_cli_names_the_sole_in_one_line_and_exits_2(tmp_path):
    r = subprocess.run([sys.executable, "-m", "gaitopt", "solve", str(EXAMPLE), "-q", "--set",
                        "robot.sole.heel=[0.05, 0.0]", "--out", str(tmp_path / "o")], capture_output=True, text=True)
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    lines = [line for line in r.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "robot.sole.heel" in lines[0], r.stderr


def test_the_replay_runs_a_flat_footed_walk(walk, tmp_path):
    """Four steps in MuJoCo (heel and toe spheres, the ankles actuated) on given gains follow the
    plan; twenty on the chosen gains: tests/test_replay_feet.py (slow)."""
    import json
    import shutil

    pytest.importorskip("mujoco")
    from gaitopt.cli import main

    run = tmp_path / "r"
    shutil.copytree(walk[1], run)
    assert main(["replay", str(run), "--steps", "4", "--gains", "1810,725,72.5,30.2"]) == 0
    rep = json.loads((run / "replay.json").read_text())
    assert rep["passed"] and rep["metrics"]["steps_completed"] == 4, rep["reasons"]
    assert abs(rep["metrics"]["energy_per_metre"]["positive-work"]["ratio"] - 1) < 0.02


@pytest.mark.slow
def test_a_double_support_on_two_flat_feet_obeys_the_equations_of_motion(tmp_path):
    """Both feet flat on the ground at once (friction off: with it the walker's double support is
    infeasible, docs/gaits.md): verified, each foot's heel and toe forces in trajectory.csv."""
    cfg = C.with_settings(C.load(EXAMPLE), {"robot": {"urdf": str(EXAMPLE.parent / "kelly_walker_feet.urdf")},
                                            "gait": {"double_support": True}, "constraints": {"friction": False}})
    sol = gaitopt.solve(cfg)
    assert sol.success and sol.verified, (sol.status, sol.failed_checks)
    assert any(len(p["contacts"]) == 2 for p in sol.phases)
    gaitopt.write_outputs(sol, tmp_path / "ds")
    assert worst_residual(tmp_path / "ds").relative <= 0.01


def test_a_flat_foot_released_at_touchdown_starts_its_swing_profile_at_rest(walk):
    """The released flat foot leaves with the speed the impact gives it (below the slope 4h/T of
    h·4s(1−s)), so its profile h·(27/4)s²(1−s) starts with zero slope; the verification reports
    the release speed over that slope, and the solve meets it."""
    sol, _ = walk
    problem = GaitProblem(sol.config, EXAMPLE.parent)
    assert swing_from_rest(problem)
    assert release_speed_least(problem, 0.05, 0.7) == 0
    T, h = problem.config.gait.step_period, problem.config.constraints.swing_height
    assert problem.swing_height_profile(np.array([1e-6]))[0] < 1e-9 * h
    assert problem.swing_height_profile(np.array([2 * T / 3]))[0] == pytest.approx(h)
    assert sol.verification["release_speed_over_profile_m_s"] >= -1e-6


def test_a_point_foot_released_at_touchdown_must_rise_at_the_profiles_slope():
    """Point feet keep h·4s(1−s): the released foot must leave at 4h/T at least (a continuous
    motion meets the profile from z(0) = 0 on only so)."""
    cfg = C.with_settings(C.load(EXAMPLE.parent / "kelly_walker_point_feet.toml"),
                          {"robot": {"urdf": str(EXAMPLE.parent / "kelly_walker_feet.urdf")}})
    problem = GaitProblem(cfg, EXAMPLE.parent)
    assert not swing_from_rest(problem)
    assert release_speed_least(problem, 0.05, 0.7) == pytest.approx(4 * 0.05 / 0.7)


@pytest.mark.slow
def test_the_flat_foot_walk_converges_under_mesh_refinement_ankle_peaks_included():
    """``--refine``: every figure, the ankle's peak torque and powers and the peak normal force
    among them, moves by less than the tolerance when every interval is halved."""
    from gaitopt.refine import solve_adaptive

    cfg = C.with_settings(C.load(EXAMPLE), {"robot": {"urdf": str(EXAMPLE.parent / "kelly_walker_feet.urdf")}})
    ad = solve_adaptive(cfg, rtol=0.03)
    assert ad.converged, ad.message
    assert ad.rounds[-1]["refinement"] == "halved"
    old, new = ad.rounds[-2]["figures"], ad.rounds[-1]["figures"]
    for key in ("left_ankle+right_ankle peak torque", "left_ankle+right_ankle peak positive power",
                "left_ankle+right_ankle peak negative power", "peak normal force"):
        assert abs(new[key] - old[key]) <= 0.03 * abs(new[key]), (key, old[key], new[key])


def test_a_release_slower_than_the_profile_fails_the_verification(walk):
    """The released foot's speed under its profile's slope is a failed check, not a note."""
    sol, _ = walk
    fig = dict(sol.verification)
    assert "release_speed_over_profile_m_s" not in failed_checks(sol.config, fig)
    fig["release_speed_over_profile_m_s"] = -0.01
    assert "release_speed_over_profile_m_s" in failed_checks(sol.config, fig)
