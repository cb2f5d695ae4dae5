"""gaitopt replay of flat-footed walks (robot.sole: heel and toe spheres in MuJoCo, the ankle
actuated) and double-support walks (both feet on the ground, then the rear foot's lift-off):
the MJCF's sole, a replay that runs every step and follows the plan's energy, negative controls
that fall and are judged a fall."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mujoco")

import mujoco  # noqa: E402

from gaitopt.replay.controller import Gains  # noqa: E402
from gaitopt.replay.mjcf import Contact, build_model  # noqa: E402
from gaitopt.replay.simulate import Plan, replay  # noqa: E402
from gaitopt.replay.verdict import verdict  # noqa: E402
from gaitopt.views.data import load_run  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
STEPS = 20
ENERGY_TOL = 0.02     # the settled positive-work and electrical energy per metre within 2 % of the plan's


def test_a_flat_foot_is_two_spheres_at_its_heel_and_toe_and_its_site_at_the_heel():
    """Each foot of examples/kelly_walker_feet.urdf with the sole heel (−0.03, 0), toe (0.09, 0):
    two colliding spheres at those points of the foot frame (and nothing else colliding), the
    foot's site at the heel, the point gaitopt pins at the foot's contact position."""
    urdf = (ROOT / "examples" / "kelly_walker_feet.urdf").read_text()
    feet = ("left_foot", "right_foot")
    r = Contact().foot_radius
    m = build_model(urdf, feet, Contact(), sole=((-0.03, 0.0), (0.09, 0.0)))
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    colliding = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) for g in range(m.ngeom)
                 if m.geom_contype[g] or m.geom_conaffinity[g]]
    assert sorted(colliding) == sorted(["floor"] + [f"{f}_{e}" for f in feet for e in ("heel", "toe")])
    for f in feet:
        b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f)
        R, o = d.xmat[b].reshape(3, 3), d.xpos[b]
        for end, x in (("heel", -0.03), ("toe", 0.09)):
            g = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"{f}_{end}")
            assert m.geom_size[g, 0] == r
            np.testing.assert_allclose(R.T @ (d.geom_xpos[g] - o), [x, 0.0, 0.0], atol=1e-12)
        s = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f)
        np.testing.assert_allclose(R.T @ (d.site_xpos[s] - o), [-0.03, 0.0, 0.0], atol=1e-12)
    # point feet: one sphere at the foot frame, as before
    p = build_model(urdf, feet, Contact())
    assert sum(1 for g in range(p.ngeom) if p.geom_contype[g]) == 3


def _solve(tmp_path_factory, name, args):
    from gaitopt.cli import main

    out = tmp_path_factory.mktemp(name) / "run"
    assert main(["solve", *args, "--out", str(out), "--quiet"]) == 0
    return out


@pytest.fixture(scope="module")
def kelly_feet(tmp_path_factory):
    """Kelly's walker with flat feet on actuated ankles (examples/kelly_walker_feet.toml, ~15 s)."""
    return _solve(tmp_path_factory, "kelly_feet", [str(ROOT / "examples" / "kelly_walker_feet.toml")])


@pytest.fixture(scope="module")
def double_walk(tmp_path_factory):
    """The default robot's walk with a double-support phase (~15 s)."""
    return _solve(tmp_path_factory, "double_walk", ["--gait", "walk", "--set", "gait.double_support=true"])


def _replayed(d, tmp_path):
    from gaitopt.cli import main

    run = tmp_path / "r"
    shutil.copytree(d, run)
    code = main(["replay", str(run), "--steps", str(STEPS)])
    return code, json.loads((run / "replay.json").read_text()), run


def _follows_the_plan(code, rep):
    m = rep["metrics"]
    assert code == 0 and rep["passed"], rep["reasons"]
    assert m["steps_completed"] == STEPS and not m["fell"] and not m["stalled"]
    for name in ("positive-work", "electrical"):
        e = m["energy_per_metre"][name]
        assert abs(e["ratio"] - 1) < ENERGY_TOL, (name, e)
    # no rigid step map for these plans: no stability claimed, the gains chosen by replays in MuJoCo
    assert rep["floquet"]["computed"] is False and rep["stabilised"] is None
    assert not any(c["name"].startswith("stability") for c in rep["checks"])
    choice = rep["floquet"]["mujoco_choice"]
    assert len(choice) == 3 and rep["gains"] in [c["gains"] for c in choice]


@pytest.mark.slow      # a solve and four 20-step replays (about 25 s)
def test_a_flat_footed_walk_replays_every_step_on_the_plans_energy(kelly_feet, tmp_path):
    plan = Plan.from_run(load_run(kelly_feet))
    assert plan.sole == ((-0.03, 0.0), (0.09, 0.0)) and plan.walking and not plan.double_support
    assert "left_ankle" in plan.joints and "right_ankle" in plan.joints
    code, rep, run = _replayed(kelly_feet, tmp_path)
    _follows_the_plan(code, rep)
    assert "flat feet" in rep["floquet"]["why"]
    from gaitopt.cli import main

    assert main(["report", str(run)]) == 0        # the report says what was not analysed, and why
    assert "not analysed: the rigid model models point feet" in (run / "report.html").read_text()
    # the ankles are tracked like every joint, on the ankle's own (knee-class) gains
    err = rep["metrics"]["joint_rms_error_per_joint_rad"]
    assert err["left_ankle"] < 0.01 and err["right_ankle"] < 0.01


@pytest.mark.slow      # a solve and four 20-step replays (about 25 s)
def test_a_double_support_walk_replays_every_step_on_the_plans_energy(double_walk, tmp_path):
    plan = Plan.from_run(load_run(double_walk))
    assert plan.double_support and plan.walking and plan.alpha < 1
    code, rep, _ = _replayed(double_walk, tmp_path)
    _follows_the_plan(code, rep)
    assert "double support" in rep["floquet"]["why"]
    # the plan's ground force (both feet) is followed in the double support too: no phase of the
    # step is counted as flight (α is the single-support share here)
    assert rep["metrics"]["grf_rms_error_z_N"] < 0.1 * rep["metrics"]["grf_peak_z_N"]["plan"]
    # what needs the rigid model's fixed point is refused in one line
    from gaitopt.errors import ConfigError
    from gaitopt.replay.command import replay_dir

    for option in (dict(margins=True), dict(mujoco_multipliers=True), dict(gains="mujoco")):
        with pytest.raises(ConfigError, match="needs the rigid model's fixed point"):
            replay_dir(double_walk, steps=2, write=False, log=lambda *a: None, **option)


@pytest.mark.slow      # two solves (shared) and short replays
@pytest.mark.parametrize("which", ["kelly_feet", "double_walk"])
def test_without_feedback_the_walk_falls_and_is_judged_a_fall(which, request):
    """Negative control: the feedforward torques alone (all gains zero) do not keep either walk
    up; the replay counts the steps before the fall and the verdict fails on them."""
    plan = Plan.from_run(load_run(request.getfixturevalue(which)))
    m = replay(plan, STEPS, Gains(0.0, 0.0, 0.0, 0.0), Contact(mu=plan.mu)).metrics
    assert m["fell"] and m["steps_completed"] < STEPS
    v = verdict(plan, m, None)
    assert not v["passed"]
    assert any("fell" in r for r in v["reasons"]), v["reasons"]


@pytest.mark.slow
def test_a_push_that_tumbles_a_double_support_walk_fails(double_walk):
    """A 400 N shove on the torso for 0.2 s at t = 2 s (the chosen gains otherwise run every step)."""
    plan = Plan.from_run(load_run(double_walk))
    m = replay(plan, STEPS, Gains(600.0, 300.0, 24.0, 12.0), Contact(mu=plan.mu), push=(2.0, 0.2, 400.0)).metrics
    assert m["fell"] and m["steps_completed"] < STEPS
    assert not verdict(plan, m, None)["passed"]


def _example_robot_data() -> bool:
    from importlib import metadata

    try:
        metadata.distribution("example-robot-data")
    except metadata.PackageNotFoundError:
        return False
    return True


@pytest.mark.slow      # a solve (about 25 s) and four 20-step replays (about 40 s) each
@pytest.mark.skipif(not _example_robot_data(), reason="example-robot-data not installed")
@pytest.mark.parametrize("example", ["talos_legs", "g1_legs"])
def test_the_humanoid_legs_walk_flat_footed_in_mujoco(example, tmp_path_factory, tmp_path):
    """Talos and G1 legs from example-robot-data (URDF-limit actuators, flat feet) replay every step."""
    d = _solve(tmp_path_factory, example, [str(ROOT / "examples" / f"{example}.toml")])
    code, rep, _ = _replayed(d, tmp_path)
    _follows_the_plan(code, rep)
