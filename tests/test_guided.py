"""The 3-D model held in its sagittal plane by an ideal lateral guide (robot.base = "floating",
robot.lateral = "guided", models/guided.py): the five-link biped solved with the 3-D model's
rows gives the planar solution; the guide's reaction is the 3-D equations' lateral rows; bad
input is one line.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import gaitopt
from gaitopt import config as C
from gaitopt.cli import main
from gaitopt.models.dynamics import PlanarDynamics
from gaitopt.models.guided import GuidedDynamics
from gaitopt.problem.gait import GaitProblem

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
GUIDED = {"robot": {"base": "floating", "lateral": "guided"}}


def test_guided_model_is_built_from_the_3d_model_and_matches_the_plane():
    planar = GaitProblem(C.from_dict({}))
    guided = GaitProblem(C.from_dict(GUIDED))
    assert type(planar.dyn) is PlanarDynamics and type(guided.dyn) is GuidedDynamics
    assert guided.base.coordinates == ("x", "z", "pitch") and not guided.three_d
    rng = np.random.default_rng(3)
    for _ in range(5):
        q, v = rng.normal(size=planar.nq), rng.normal(size=planar.nq)
        np.testing.assert_allclose(np.array(guided.dyn.M(q)), np.array(planar.dyn.M(q)), atol=1e-9)
        np.testing.assert_allclose(np.array(guided.dyn.h(q, v)), np.array(planar.dyn.h(q, v)), atol=1e-9)
        for c in planar.contacts:
            for fn in ("point_pos", "point_jac"):
                np.testing.assert_allclose(np.array(getattr(guided.dyn, fn)[c](q)),
                                           np.array(getattr(planar.dyn, fn)[c](q)), atol=1e-9)
            np.testing.assert_allclose(np.array(guided.dyn.point_jdotv[c](q, v)),
                                       np.array(planar.dyn.point_jdotv[c](q, v)), atol=1e-9)


def test_guide_reaction_is_the_offset_stance_force_moment_at_rest():
    """Upright at rest on the left foot (hips ±w/2 in y) carrying the whole weight: the guide
    holds the roll moment m g w/2 of the off-centre support, and no lateral force or yaw moment."""
    w = 0.3
    prob = GaitProblem(C.from_dict({"robot": {**GUIDED["robot"], "hip_width": w}}))
    dyn = prob.dyn
    q = np.zeros(prob.nq)
    q[1] = 1.0
    mg = dyn.total_mass * dyn.gravity
    lam = dyn.guide_wrench(q, np.zeros(prob.nq), np.zeros(prob.nq), np.zeros(prob.n_joints),
                           np.array([0.0, mg]), (prob.stance_foot,))
    q3 = np.r_[0, 0, 1.0, 0, 0, 0, np.zeros(4)]
    y_foot = float(np.array(dyn.floating.point_pos[prob.stance_foot](q3)).ravel()[1])
    assert abs(y_foot) == pytest.approx(w / 2)
    np.testing.assert_allclose(lam, [0.0, -y_foot * mg, 0.0], atol=1e-9)


def test_five_link_guided_in_3d_gives_the_planar_solution(default_solution):
    guided = gaitopt.solve(C.from_dict(GUIDED))
    assert guided.ok and default_solution.ok, (guided.status, guided.failed_checks)
    assert guided.objective == pytest.approx(default_solution.objective, rel=1e-6)
    assert guided.alpha == pytest.approx(default_solution.alpha, rel=1e-6)
    for name, c in default_solution.costs.items():
        assert guided.costs[name] == pytest.approx(c, rel=1e-6), name
    v = guided.verification
    # the built-in hips are 0.2 m apart: holding the off-centre support upright takes a roll
    # moment of at least m g · 0.1 m while one foot carries the weight at rest; y is never pushed
    mg = 9.81 * C.from_dict({}).robot.total_mass
    assert v["lateral_guide_roll_moment_Nm"] > 0.1 * mg * 0.5
    assert v["lateral_guide_force_N"] < 1e-6
    assert "lateral_guide_force_N" not in default_solution.verification


def test_five_link_urdf_guided_gives_the_planar_solution(default_solution, tmp_path):
    """examples/five_link_urdf.toml (the built-in robot as a URDF file) guided in 3-D."""
    toml = (EXAMPLES / "five_link_urdf.toml").read_text()
    path = tmp_path / "five_link_guided.toml"
    path.write_text(toml.replace('urdf = "five_link.urdf"', f'urdf = "{EXAMPLES / "five_link.urdf"}"')
                    .replace('feet = ["left_foot", "right_foot"]',
                             'feet = ["left_foot", "right_foot"]\nbase = "floating"\nlateral = "guided"'))
    cfg = C.load(path)
    assert cfg.robot.lateral == "guided"
    sol = gaitopt.solve(cfg)
    assert sol.ok, (sol.status, sol.failed_checks)
    assert type(GaitProblem(cfg).dyn) is GuidedDynamics
    assert sol.objective == pytest.approx(default_solution.objective, rel=1e-6)


@pytest.mark.parametrize("args, field", [
    (["--set", "robot.lateral=guided"], "robot.lateral"),
    (["--base", "floating", "--set", "robot.lateral=guided", "--set", "gait.step_width=0"], "gait.step_width"),
    (["--base", "floating", "--set", "robot.lateral=sideways"], "robot.lateral"),
])
def test_bad_guide_settings_are_one_line(args, field, tmp_path, capsys):
    assert main(["solve", *args, "--out", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and field in err[0], err
    assert not (tmp_path / "o" / "solution.json").exists()
    json.dumps(err)
