"""The MuJoCo replay of 3-D solutions (replay/floating_replay.py): the free joint's state is
the solution's (positions and velocities of the feet against gaitopt's 3-D model on random
states), the leg swap's signs, and Bolt's 3-D run replayed with an honest verdict: 20 steps with
the lateral foot placement, a fall without it.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from gaitopt import config as C
from gaitopt.cli import main

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


@pytest.fixture(scope="module")
def bolt_problem():
    from gaitopt.problem.gait import GaitProblem

    return GaitProblem(C.load(EXAMPLES / "bolt_3d.toml"), EXAMPLES)


def test_free_joint_state_puts_the_feet_where_the_3d_model_does(bolt_problem):
    """A random state of gaitopt's floating model, written as a trajectory row and set on the
    MuJoCo model's free joint: every foot's position and velocity agree with the model's."""
    import mujoco

    from gaitopt.replay.floating_replay import initial_free_state
    from gaitopt.replay.mjcf import build_model
    from gaitopt.results.io import quaternion

    prob = bolt_problem
    dyn = prob.dyn
    model = build_model(prob.urdf, prob.contacts, floating=True)
    data = mujoco.MjData(model)
    jq = [model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, j)] for j in prob.joints]
    jv = [model.jnt_dofadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, j)] for j in prob.joints]
    rng = np.random.default_rng(7)
    names = ["x", "y", "z", "roll", "pitch", "yaw"]
    for _ in range(5):
        q, v = rng.normal(scale=0.4, size=prob.nq), rng.normal(size=prob.nq)
        row = {f"base_{c}": np.array([q[i]]) for i, c in enumerate(names)}
        row.update({f"v_base_{c}": np.array([v[i]]) for i, c in enumerate(names)})
        row.update(dict(zip(("base_qw", "base_qx", "base_qy", "base_qz"), ([x] for x in quaternion(*q[3:6])))))
        data.qpos[:7], data.qvel[:6] = initial_free_state(row)
        data.qpos[jq], data.qvel[jv] = q[6:], v[6:]
        mujoco.mj_forward(model, data)
        for foot in prob.contacts:
            sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, foot)
            np.testing.assert_allclose(data.site_xpos[sid], np.array(dyn.point_pos[foot](q)).ravel(), atol=1e-9)
            vel = np.zeros(6)
            mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_SITE, sid, vel, 0)   # [ω, v] in world
            np.testing.assert_allclose(vel[3:], np.array(dyn.point_jac[foot](q)).dot(v).ravel(), atol=1e-8)


def test_leg_swap_signs_flip_the_abduction_joints(bolt_problem):
    from gaitopt.replay.floating_replay import mirror_signs

    signs = dict(zip(bolt_problem.joints, mirror_signs(bolt_problem.urdf, bolt_problem.joints)))
    assert signs == {"FL_HAA": -1.0, "FL_HFE": 1.0, "FL_KFE": 1.0, "FR_HAA": -1.0, "FR_HFE": 1.0, "FR_KFE": 1.0}


def test_euler_angles_of_the_quaternion_round_trip():
    from gaitopt.replay.floating_replay import euler_of_quaternion
    from gaitopt.results.io import quaternion

    rng = np.random.default_rng(1)
    for _ in range(20):
        rpy = rng.uniform([-1.5, -1.2, -3.0], [1.5, 1.2, 3.0])
        np.testing.assert_allclose(euler_of_quaternion(*quaternion(*rpy)), rpy, atol=1e-12)


@pytest.fixture(scope="module")
def bolt_3d_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("bolt3d_replay") / "out"
    assert main(["solve", str(EXAMPLES / "bolt_3d.toml"), "--out", str(out), "--quiet"]) == 0
    return out


def _replayed(directory, args, capsys):
    code = main(["replay", str(directory), "--gains", "16.8,6.7,0.67,0.279", *args])
    out = capsys.readouterr().out
    return code, out, json.loads((directory / "replay.json").read_text())


def _honest(code, out, rep):
    """The verdict is every check's, and a fall or a stall is never a pass."""
    m = rep["metrics"]
    steps_check = next(c for c in rep["checks"] if c["name"] == "steps")
    assert steps_check["passed"] == (m["steps_completed"] >= m["steps_requested"] and not m["fell"]
                                     and not m["stalled"])
    assert rep["passed"] == all(c["passed"] for c in rep["checks"]) and code == (0 if rep["passed"] else 1)
    if m["fell"] or m["stalled"]:
        assert not rep["passed"] and "LEFT THE PLAN" in out
    assert "not analysed in 3-D" in out


@pytest.mark.slow
def test_bolt_3d_replay_runs_20_steps_with_lateral_foot_placement(bolt_3d_dir, capsys):
    code, out, rep = _replayed(bolt_3d_dir, ["--steps", "20"], capsys)
    _honest(code, out, rep)
    m = rep["metrics"]
    assert rep["base"] == "floating" and m["foot_placement"] == {"k_y": 1.0, "k_v_s": 0.3}
    T = rep["plan"]["step_period_s"]
    assert np.allclose(m["step_times_s"][:3], T, rtol=0.02), m["step_times_s"]   # the plan's state and torques
    assert m["steps_completed"] == 20 and not m["fell"], (m["fall_reason"], m["steps_completed"])
    assert m["max_abs_roll_rad"] < m["max_abs_roll_plan_rad"] + 0.05
    assert m["energy_per_metre"]["electrical"]["ratio"] == pytest.approx(1.0, abs=0.05)
    assert rep["passed"] and code == 0, rep["reasons"]


@pytest.mark.slow
def test_bolt_3d_replay_without_foot_placement_falls_sideways_and_says_so(bolt_3d_dir, capsys):
    """The negative control: joint PD alone does not hold a point-footed robot's roll."""
    code, out, rep = _replayed(bolt_3d_dir, ["--steps", "20", "--foot-placement", "0,0"], capsys)
    _honest(code, out, rep)
    m = rep["metrics"]
    assert m["fell"] and 3 <= m["steps_completed"] < 20 and code == 1
    assert "roll" in m["fall_reason"] or "base below" in m["fall_reason"]
    assert "lateral foot placement off" in out


@pytest.mark.slow
@pytest.mark.parametrize("args, flag", [(["--push", "1,0.1,1"], "--push"), (["--margins"], "--margins"),
                                        (["--gains", "mujoco"], "--gains"),
                                        (["--angle-noise", "0.01"], "--angle-noise"),
                                        (["--foot-placement", "1"], "--foot-placement")])
def test_planar_only_replay_options_are_refused_in_one_line(bolt_3d_dir, args, flag, capsys):
    assert main(["replay", str(bolt_3d_dir), *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and flag in err[0], err


def test_foot_placement_is_refused_for_a_planar_result(solved_dir, capsys):
    assert main(["replay", str(solved_dir), "--foot-placement", "1,0.3"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--foot-placement" in err[0] and "3-D" in err[0], err
