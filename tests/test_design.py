"""The design optimised with the gait ([design]: config.Design, transcription/design.py):

  * gear ratios: on a coarse mesh, with a drive that has rotor inertia (G² J_m in the dynamics,
    R/(k_t G)² in the battery cost), the optimised ratios cost no more than the best of ten fixed
    ratios swept over their bounds when the design solve starts there, and within 2 % of it from
    the configured ratio (the gait's local optima); the solution is verified against the problem with the
    optimised ratios written in (the re-integration uses their armature), and it saves against
    the fixed design;
  * parallel knee springs: cheaper than none, verified with the springs in the dynamics (and
    not verified without them), written into solution.json's config and summary;
  * the default NLP has no design variable; bad input is one line and exit code 2.
"""
from __future__ import annotations

import io

import numpy as np
import pytest

import gaitopt
from gaitopt import cli
from gaitopt.config import Config, drive_ratio_bounds, effective_drive, from_dict
from gaitopt.problem.gait import GaitProblem
from gaitopt.results.verify import failed_checks, verify
from gaitopt.transcription.collocation import build

J_M, G0 = 2e-5, 50.0
COARSE = {"solver": {"intervals_stance": 20, "intervals_flight": 4}}
# torque limits 150 / 250 N m (the built-in robot's until its drives came with 400 N m ones): with
# them the optimum is inside the ratio bounds (hip 159, knee 135 on this mesh); with 400 N m the
# hip's ratio runs to its bound 4 G and this coarse mesh misses the 2 % cost-gap check (2.6 %)
DRIVEN = {"robot": {"drives": {"d": {"rotor_inertia": J_M, "gear_ratio": G0}},
                    "hip": {"drive": "d", "torque_limit": 150.0}, "knee": {"drive": "d", "torque_limit": 250.0}},
          "cost": {"name": "battery"}, **COARSE}


def _with(base: dict, **over) -> dict:
    return {**base, **over}


def test_the_default_nlp_has_no_design_variables_and_the_gear_block_its_bounds():
    plain = build(GaitProblem(from_dict(DRIVEN)))
    assert not [b for b in plain.layout.blocks if b.startswith("design.")]
    assert plain.design is not None and not plain.design.blocks
    tr = build(GaitProblem(from_dict(_with(DRIVEN, design={"optimize": ["gear_ratio"]}))))
    b = tr.layout.blocks["design.gear_ratio"]
    assert b.shape == (2, 1) and b.offset == tr.layout.size - 2          # after every other block
    lo, hi = drive_ratio_bounds(from_dict(DRIVEN).robot.drives["d"])
    sl = slice(b.offset, b.offset + 2)
    assert np.allclose(tr.layout.lb[sl] * b.scale, lo) and np.allclose(tr.layout.ub[sl] * b.scale, hi)
    assert np.allclose(tr.layout.guess[sl] * b.scale, G0)
    # the same NLP otherwise: the variables before the design block are the plain NLP's
    assert [(n, x.shape) for n, x in tr.layout.blocks.items() if not n.startswith("design.")] == \
        [(n, x.shape) for n, x in plain.layout.blocks.items()]


@pytest.fixture(scope="module")
def geared():
    return gaitopt.solve(_with(DRIVEN, design={"optimize": ["gear_ratio"]}))


def test_optimised_gear_ratios_beat_a_sweep_of_fixed_ones(geared):
    sol = geared
    assert sol.ok, (sol.status, sol.failed_checks)
    lo, hi = drive_ratio_bounds(from_dict(DRIVEN).robot.drives["d"])
    ratios = sol.design["gear_ratio"]
    assert set(ratios) == {"hip", "knee"} and all(lo <= g <= hi for g in ratios.values())
    sweep = {}
    for g in np.geomspace(lo, hi, 10):
        cfg = from_dict(_with(DRIVEN, robot={**DRIVEN["robot"], "drives": {"d": {"rotor_inertia": J_M,
                                                                                  "gear_ratio": float(g)}}}))
        s = gaitopt.solve(cfg)
        assert s.ok, (g, s.status)
        sweep[float(g)] = s.costs["battery"]
    # the gait's local optima differ between starts (docs/method.md: Local optima): the design
    # solved from the configured ratio lands within 2 % of the sweep's best, and the design solved
    # from the best swept ratio (its fixed design solved first, then optimised from there, as any
    # design solve) costs no more than that ratio's fixed optimum
    g_best, best = min(sweep.items(), key=lambda kv: kv[1])
    assert sol.costs["battery"] <= best * 1.02, (sol.costs["battery"], sweep)
    there = gaitopt.solve(_with(DRIVEN, robot={**DRIVEN["robot"], "drives": {"d": {"rotor_inertia": J_M,
                                                                                  "gear_ratio": g_best}}},
                                design={"optimize": ["gear_ratio"]}))
    assert there.ok, (there.status, there.failed_checks)
    assert there.design["fixed_design"]["cost"] == pytest.approx(best, rel=1e-6)
    assert there.costs["battery"] <= best * (1 + 1e-6), (there.costs["battery"], sweep)
    # the fixed design (G = 50) was solved too, and the optimised one saves against it
    fixed = sol.design["fixed_design"]
    assert fixed["status"] == "optimal" and fixed["cost"] > sol.costs["battery"]
    assert sol.design["saving"]["value"] == pytest.approx(fixed["cost"] - sol.costs["battery"], rel=1e-9)


def test_the_optimised_ratios_are_written_into_the_config_it_is_verified_with(geared):
    sol = geared
    cfg = sol.config
    assert cfg.design.optimize == [] and tuple(sol.design["optimized"]) == ("gear_ratio",)
    for t in ("hip", "knee"):
        a = getattr(cfg.robot, t)
        assert a.gear_ratio == pytest.approx(sol.design["gear_ratio"][t], rel=1e-12)
        assert effective_drive(cfg.robot, a).reflected_inertia == pytest.approx(a.gear_ratio ** 2 * J_M)
    problem = GaitProblem(cfg)
    assert problem.dyn.armature == pytest.approx([sol.design["gear_ratio"][t] ** 2 * J_M
                                                  for t in problem.robot.actuator_types])
    # against the configured ratio (armature 50² J_m, Joule coefficient at 50) the same motion fails
    assert failed_checks(GaitProblem(from_dict(DRIVEN)), verify(GaitProblem(from_dict(DRIVEN)), sol.raw))


SPRUNG = {"solver": {"intervals_stance": 30, "intervals_flight": 12}}


@pytest.fixture(scope="module")
def sprung():
    """Knee springs optimised on a coarse mesh (12 flight intervals: on 6, the optimum with a long
    flight and a stiff spring did not verify)."""
    return gaitopt.solve(_with(SPRUNG, design={"optimize": ["springs"], "spring_types": ["knee"]}))


def test_knee_springs_save_energy_and_the_verification_needs_them(sprung):
    sol = sprung
    assert sol.ok, (sol.status, sol.failed_checks)
    k, rest = sol.design["springs"]["knee"]["stiffness"], sol.design["springs"]["knee"]["rest_angle"]
    knee = Config().robot.knee
    assert 0 < k <= Config().design.spring_stiffness_max and knee.lower <= rest <= knee.upper
    assert sol.design["saving"]["relative"] > 0.1, dict(sol.design)          # 45 % on this mesh
    assert sol.costs["electrical"] < sol.design["fixed_design"]["cost"]
    problem = GaitProblem(sol.config)
    assert [s[0] > 0 for s in problem.dyn.springs] == [t == "knee" for t in problem.robot.actuator_types]
    assert sol.config.robot.knee.spring_stiffness == k and sol.config.robot.hip.spring_stiffness == 0.0
    # the verification sees the springs: the same arrays without them do not verify
    bare = GaitProblem(from_dict(SPRUNG))
    assert failed_checks(bare, verify(bare, sol.raw))


def test_the_springs_reach_solution_json_the_summary_and_the_replay(sprung, tmp_path):
    from gaitopt.cliargs import load_config
    from gaitopt.results.io import read_solution, write_outputs

    args = cli.build_parser().parse_args(["solve", "--optimize", "springs,gear_ratio"])
    assert load_config(args).design.optimize == ["springs", "gear_ratio"]
    out = tmp_path / "springs"
    write_outputs(sprung, out)
    buf = io.StringIO()
    cli.print_summary(sprung, buf)
    text = buf.getvalue()
    assert "design: parallel spring knee k = " in text and "against the fixed design" in text
    sol = read_solution(out / "solution.json")                         # the schema reads it
    design = sol["design"]
    k, rest = design["springs"]["knee"]["stiffness"], design["springs"]["knee"]["rest_angle"]
    assert sol["config"]["robot"]["knee"]["spring_stiffness"] == pytest.approx(k)
    assert sol["config"]["robot"]["knee"]["spring_rest_angle"] == pytest.approx(rest)
    assert sol["config"]["design"]["optimize"] == [] and sol["verified"]
    assert design["fixed_design"]["cost"] - sol["costs"]["electrical"]["value"] == pytest.approx(
        design["saving"]["value"], rel=1e-9)
    # the replay's plan and MuJoCo model carry the springs: passive torque −k (θ − θ_0) at the knees
    mujoco = pytest.importorskip("mujoco")
    from gaitopt.replay.mjcf import build_model, coordinate_map
    from gaitopt.replay.simulate import Plan
    from gaitopt.views.data import load_run

    plan = Plan.from_run(load_run(out))
    assert plan.springs == tuple((k, rest) if "knee" in j else (0.0, 0.0) for j in plan.joints)
    model = build_model(plan.urdf, (plan.stance_foot, plan.other), springs=plan.joint_springs())
    cmap = coordinate_map(model, plan.joints)
    data = mujoco.MjData(model)
    q = np.array([0.0, 1.0, 0.0, 0.1, 0.4, -0.2, 0.7])
    data.qpos[cmap.qpos] = q
    mujoco.mj_forward(model, data)
    expected = [-k * (q[3 + i] - rest) if "knee" in j else 0.0 for i, j in enumerate(plan.joints)]
    assert np.allclose(data.qfrc_passive[cmap.qvel][3:], expected, rtol=1e-9, atol=1e-9)


def _cli_error(capsys, *argv) -> str:
    rc = cli.main(["solve", "--quiet", "--out", "/nonexistent/never-written", *argv])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert err.count("\n") == 1, err
    return err


def test_a_gear_bound_that_excludes_the_fixed_ratio_is_one_line(capsys):
    err = _cli_error(capsys, "--optimize", "gear_ratio", "--set", "robot.drives.d.gear_ratio_min=60",
                     "--set", "robot.hip.drive=d")
    assert "robot.drives.d.gear_ratio_min" in err and "exclude the fixed ratio" in err
    err = _cli_error(capsys, "--optimize", "gear_ratio", "--set", "robot.drives.d.gear_ratio_max=40",
                     "--set", "robot.knee.drive=d")
    assert "robot.drives.d.gear_ratio_max" in err


def test_unknown_design_input_is_one_line(capsys):
    err = _cli_error(capsys, "--optimize", "gear_ratio,stiffness")
    assert "design.optimize[1]" in err and "gear_ratio, springs" in err
    err = _cli_error(capsys, "--optimize", "springs", "--set", 'design.spring_types=["ankle"]')
    assert "design.spring_types[0]" in err and "ankle" in err
    err = _cli_error(capsys, "--optimize", "springs,springs")
    assert "design.optimize" in err
    err = _cli_error(capsys, "--optimize", "gear_ratio", "--solver", "adjoint-cg")
    assert "design.optimize" in err and "collocation" in err
