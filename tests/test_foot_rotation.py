"""Foot rotation (``[gait.phases.NAME] pivot``, docs/feet.md "Foot rotation"): a flat foot on its
heel or toe alone.  The contact rows of a pivot against the sole's points and finite differences;
the schedule's rules, bad pivots refused in one line; a toe-off walk of Kelly's flat-footed walker
verified, its heel off the ground and unloaded on the toe, its trajectory.csv obeying Pinocchio's
equations of motion only with the tangential force at the toe; the replay's slip of a foot that
turns about its toe."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import gaitopt
from gaitopt import config as C
from gaitopt.errors import ConfigError
from gaitopt.problem.gait import GaitProblem
from gaitopt.problem.schedule import schedule_of
from gaitopt.replay.simulate import stance_slip
from gaitopt.results.io import read_solution, read_trajectory

import eom_check
from eom_check import worst_residual

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
TOE_OFF = EXAMPLES / "kelly_walker_toe_off.toml"
FEET = ("left_foot", "right_foot")


def phases(**tables) -> dict:
    return {name: C.PhaseSpec(**spec) for name, spec in tables.items()}


def gait(**tables) -> C.Gait:
    return C.Gait(kind="walk", phases=phases(**tables))


ROLL = dict(heel=dict(contacts=["left_foot"], pivot={"left_foot": "heel"}, duration=0.05),
            flat=dict(contacts=["left_foot"]),
            toe=dict(contacts=["left_foot"], pivot={"left_foot": "toe"}, duration_min=0.05, duration_max=0.5))


@pytest.fixture(scope="module")
def toe_off(tmp_path_factory):
    sol = gaitopt.solve(str(TOE_OFF))
    out = tmp_path_factory.mktemp("rotation") / "toe-off"
    gaitopt.write_outputs(sol, out)
    return sol, out


def test_a_pivots_rows_are_its_points_and_their_derivatives():
    problem = GaitProblem(C.load(TOE_OFF), TOE_OFF.parent)
    dyn = problem.dyn
    rng = np.random.default_rng(5)
    for _ in range(4):
        q, v = rng.uniform(-0.6, 0.6, dyn.nq), rng.uniform(-1.0, 1.0, dyn.nq)
        for foot in FEET:
            hx, hz, tx, tz = np.array(dyn.sole_points[foot](q)).ravel()
            for pivot, rows, first in (("heel", (0, 1), hx), ("toe", (0, 2), tx)):
                key = f"{foot}@{pivot}"
                assert dyn.active_rows(key) == rows
                assert np.allclose(np.array(dyn.contact_pos[key](q)).ravel(), [first, hz, tz])
                eps = 1e-6
                J = np.array(dyn.contact_jac[key](q))
                fd = np.column_stack([(np.array(dyn.contact_pos[key](q + eps * e)) -
                                       np.array(dyn.contact_pos[key](q - eps * e))).ravel() / (2 * eps)
                                      for e in np.eye(dyn.nq)])
                assert np.allclose(J, fd, atol=1e-7)
                jd = (np.array(dyn.contact_jac[key](q + eps * v)) - np.array(dyn.contact_jac[key](q - eps * v))) @ v
                assert np.allclose(np.array(dyn.contact_jdotv[key](q, v)).ravel(), jd / (2 * eps), atol=1e-6)
        assert dyn.lifted_row(f"{FEET[0]}@heel") == 2 and dyn.lifted_row(f"{FEET[0]}@toe") == 1
        assert dyn.lifted_row(FEET[0]) is None and dyn.active_rows(FEET[0]) == (0, 1, 2)


def test_a_roll_over_the_foot_is_a_schedule_of_keys_and_turns():
    s = schedule_of(gait(**ROLL), FEET, (10, 5))
    assert [ph.keys for ph in s.phases] == [("left_foot@heel",), ("left_foot",), ("left_foot@toe",)]
    # the other foot lands as the first phase pins the stance foot: on its heel
    assert s.landing_key == "right_foot@heel" and s.touchdown_keys() == ("right_foot@heel",)
    assert s.pivot_changes(0) == (("left_foot", "heel", ""),)
    assert s.pivot_changes(1) == (("left_foot", "", "toe"),)
    assert s.released_at_touchdown() == ("left_foot",)
    # a double support with the rear foot on its toe: kept through the touchdown, on its toe
    d = schedule_of(gait(double=dict(contacts=["left_foot", "right_foot"],
                                     pivot={"left_foot": "heel", "right_foot": "toe"}, duration=0.1),
                         heel=dict(contacts=["left_foot"], pivot={"left_foot": "heel"}, duration=0.05),
                         flat=dict(contacts=["left_foot"]),
                         toe=dict(contacts=["left_foot"], pivot={"left_foot": "toe"}, duration=0.2)),
                    FEET, (10, 5))
    assert d.touchdown_keys() == ("right_foot@heel", "left_foot@toe")


@pytest.mark.parametrize("tables, key, words", [
    (dict(stance=dict(contacts=["left_foot"], pivot={"right_foot": "toe"})), "gait.phases.stance.pivot",
     "does not pin"),
    (dict(stance=dict(contacts=["left_foot"], pivot={"left_foot": "ball"})), "gait.phases.stance.pivot.left_foot",
     "heel or its toe"),
    (dict(flat=dict(contacts=["left_foot"], duration=0.5), heel=dict(contacts=["left_foot"],
                                                                      pivot={"left_foot": "heel"})),
     "gait.phases.heel.pivot", "touches down only at the end"),
    (dict(toe=dict(contacts=["left_foot"], pivot={"left_foot": "toe"}, duration=0.5),
          flat=dict(contacts=["left_foot"])), "gait.phases.flat.pivot", "touches down only at the end"),
    (dict(heel=dict(contacts=["left_foot"], pivot={"left_foot": "heel"}, duration=0.5),
          toe=dict(contacts=["left_foot"], pivot={"left_foot": "toe"})), "gait.phases.toe.pivot", "lowers its toe"),
    (dict(double=dict(contacts=["left_foot", "right_foot"], duration=0.1),
          toe=dict(contacts=["left_foot"], pivot={"left_foot": "toe"})), "gait.phases.double.pivot", "must match"),
])
def test_a_pivot_that_cannot_be_is_refused_naming_its_key(tables, key, words):
    with pytest.raises(ConfigError) as e:
        schedule_of(gait(**tables), FEET, (10, 5))
    assert e.value.field == key and words in str(e.value), str(e.value)


def test_a_pivot_needs_flat_feet_on_the_planar_base():
    with pytest.raises(ConfigError) as e:
        GaitProblem(C.Config(gait=gait(stance=dict(contacts=["left_foot"], duration=0.7),
                                       toe=dict(contacts=["left_foot"], pivot={"left_foot": "toe"}))))
    assert e.value.field == "gait.phases.toe.pivot" and "[robot.sole]" in str(e.value)


def test_the_cli_names_a_bad_pivot_in_one_line_and_exits_2(tmp_path):
    r = subprocess.run([sys.executable, "-m", "gaitopt", "solve", str(TOE_OFF), "-q", "--set",
                        "gait.phases.toe.pivot.left_foot=ball", "--out", str(tmp_path / "o")],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    lines = [line for line in r.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "gait.phases.toe.pivot.left_foot" in lines[0], r.stderr


def test_a_toe_off_walk_is_verified_its_heel_up_and_unloaded(toe_off):
    sol, out = toe_off
    assert sol.success and sol.status == "optimal" and not sol.failed_checks, sol.failed_checks
    js = read_solution(out / "solution.json")
    assert [p.get("pivots") for p in js["phases"]] == [None, ["toe"]]
    tr = read_trajectory(out / "trajectory.csv")
    on_toe = np.asarray(tr["phase"]) == "toe"
    assert 0.05 * 0.7 - 1e-9 <= np.ptp(np.asarray(tr["t"], float)[on_toe]) + 1e-3
    # the heel's normal force is zero on the toe, the toe's carries the foot
    assert np.all(np.asarray(tr["grf_z_heel_left_foot"], float)[on_toe] == 0.0)
    assert np.min(np.asarray(tr["grf_z_toe_left_foot"], float)[on_toe][:-5]) > 1.0
    # and the heel rises: the foot's pitch turns toe-down (the sole's heel above the toe)
    problem = GaitProblem(C.load(TOE_OFF), TOE_OFF.parent)
    q = np.array([tr[f"base_{b}"] for b in ("x", "z", "pitch")] + [tr[f"q_{j}"] for j in problem.joints])
    heel_z = np.array(problem.dyn.sole_points["left_foot"].map(q.shape[1])(q))[1]
    assert heel_z[on_toe].max() > 0.01 and heel_z[on_toe].min() > -1e-3
    assert sol.verification["min_foot_clearance_m"] > -1e-3


def test_its_trajectory_obeys_the_equations_of_motion_with_the_tangential_force_at_the_toe(toe_off, monkeypatch):
    worst = worst_residual(toe_off[1])
    assert worst.relative < 0.01, worst
    # the same check with the tangential force at the heel throughout misses the couple
    # F_x (z_heel − z_toe) of the turned foot: the toe phase's rows fail
    arrays = eom_check.trajectory_arrays

    def at_heel(out_dir):
        d = arrays(out_dir)
        d["pivots"] = {}
        return d
    monkeypatch.setattr(eom_check, "trajectory_arrays", at_heel)
    wrong = worst_residual(toe_off[1])
    assert wrong.relative > 5 * max(worst.relative, 1e-3) and wrong.phase == "toe", (wrong, worst)


def test_the_toe_off_is_cheaper_than_the_flat_walk(toe_off):
    """Kelly's walker: the same robot, gait, drives' slew limit and number of stance intervals with
    the foot flat for the whole stance costs more (docs/feet.md)."""
    import dataclasses

    cfg = C.load(TOE_OFF)
    intervals = sum(ph.intervals for ph in cfg.gait.phases.values())
    flat = gaitopt.solve(dataclasses.replace(
        cfg, robot=dataclasses.replace(cfg.robot, urdf=str(TOE_OFF.parent / cfg.robot.urdf)),
        gait=dataclasses.replace(cfg.gait, phases={}),
        solver=dataclasses.replace(cfg.solver, intervals_stance=intervals)))
    assert flat.success and not flat.failed_checks
    assert toe_off[0].objective < 0.8 * flat.objective, (toe_off[0].objective, flat.objective)


def test_a_foot_turning_about_its_toe_does_not_slip_and_a_sliding_one_does():
    sole = ((-0.03, 0.0), (0.09, 0.0))
    th = np.linspace(0.0, 0.6, 200)               # the foot's pitch: the heel rises about the toe, put
    L = 0.12
    foot = np.column_stack([0.5 - L * np.cos(th), L * np.sin(th), th])
    assert stance_slip(foot, 0.0, sole) < 1e-9
    # the old measure, at the heel's site: the heel's swing
    assert stance_slip(foot, 0.0) > 0.01
    slid = foot.copy()
    slid[:, 0] += np.linspace(0.0, 0.02, 200)
    assert stance_slip(slid, 0.0, sole) == pytest.approx(0.02, abs=1e-9)


@pytest.mark.slow
def test_a_walk_from_heel_strike_to_toe_off_lowers_its_toe_at_rest(tmp_path):
    """Kelly's walker landing on its heel (examples/kelly_walker_heel_toe.toml): verified, the
    impact on the heel's two rows, the toe on the ground and at rest where the foot goes flat."""
    example = EXAMPLES / "kelly_walker_heel_toe.toml"
    sol = gaitopt.solve(str(example))
    assert sol.success and not sol.failed_checks, sol.failed_checks
    out = tmp_path / "heel-toe"
    gaitopt.write_outputs(sol, out)
    assert worst_residual(out).relative < 0.01
    problem = GaitProblem(C.load(example), example.parent)
    tr = read_trajectory(out / "trajectory.csv")
    phase = np.asarray(tr["phase"])
    q = np.array([tr[f"base_{b}"] for b in ("x", "z", "pitch")] + [tr[f"q_{j}"] for j in problem.joints])
    v = np.array([tr[f"v_base_{b}"] for b in ("x", "z", "pitch")] + [tr[f"v_{j}"] for j in problem.joints])
    k = int(np.flatnonzero(phase == "flat")[0])              # the toe strike
    dyn = problem.dyn
    toe_z = float(np.array(dyn.contact_pos["left_foot"](q[:, k])).ravel()[2])
    toe_vz = float((np.array(dyn.contact_jac["left_foot"](q[:, k])) @ v[:, k])[2])
    assert abs(toe_z) < 1e-6 and abs(toe_vz) < 1e-5, (toe_z, toe_vz)
    heel = phase == "heel"
    assert np.all(np.asarray(tr["grf_z_toe_left_foot"], float)[heel] == 0.0)
    assert np.array(dyn.contact_pos["left_foot"](q[:, 0])).ravel()[2] > 0.005    # landed toe-up
    assert sol.verification["landing_impulse_normal_Ns"] > 0


@pytest.mark.slow
def test_a_toe_off_walk_replays_every_step(toe_off, tmp_path):
    import json
    import shutil

    pytest.importorskip("mujoco")
    from gaitopt.cli import main

    run = tmp_path / "r"
    shutil.copytree(toe_off[1], run)
    assert main(["replay", str(run), "--steps", "20"]) == 0
    rep = json.loads((run / "replay.json").read_text())
    assert rep["passed"] and rep["metrics"]["steps_completed"] == 20, rep["reasons"]
    assert rep["metrics"]["max_foot_slip_m"] < 1e-3
