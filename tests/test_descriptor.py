"""The problem descriptor: robot (mirror map, actuator table, URDF input) and
gait schedule; bad input; layering."""
from __future__ import annotations

import ast
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from gaitopt.config import Actuator, Config, Robot, from_dict
from gaitopt.errors import ConfigError
from gaitopt.models import biped
from gaitopt.problem.gait import GaitProblem
from gaitopt.problem.robot import mirror_pairs

SRC = Path(__file__).resolve().parents[1] / "src" / "gaitopt"
EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _bolt_available() -> bool:
    from importlib import metadata
    try:
        metadata.distribution("example-robot-data")
    except metadata.PackageNotFoundError:
        return False
    return True


needs_bolt = pytest.mark.skipif(not _bolt_available(), reason="example-robot-data not installed")


# ----------------------------------------------------------------------------- mirror map

@pytest.mark.parametrize("names, pairs", [
    (["left_hip", "left_knee", "right_hip", "right_knee"], {"left_hip": "right_hip"}),
    (["L_hip", "R_hip", "waist"], {"L_hip": "R_hip", "waist": "waist"}),
    (["hip_l", "hip_r", "knee_l", "knee_r"], {"knee_l": "knee_r"}),
    (["FL_HFE", "FR_HFE", "FL_KFE", "FR_KFE"], {"FR_KFE": "FL_KFE"}),
    (["leg_left_knee", "leg_right_knee"], {"leg_right_knee": "leg_left_knee"}),
])
def test_mirror_pairs_by_name_pattern(names, pairs):
    m = mirror_pairs(names)
    for a, b in pairs.items():
        assert m[a] == b and m[b] == a
    assert all(m[m[n]] == n for n in names)


def test_leg_without_partner_is_refused():
    with pytest.raises(ConfigError, match="left_knee.*no mirror partner"):
        mirror_pairs(["left_hip", "right_hip", "left_knee"])


def test_ambiguous_mirror_is_refused_and_explicit_pairs_win():
    names = ["left_hip_l", "right_hip_l", "left_hip_r"]
    with pytest.raises(ConfigError, match="several mirror candidates"):
        mirror_pairs(names)
    m = mirror_pairs(["a", "b"], {"a": "b"})
    assert m == {"a": "b", "b": "a"}


def _random_states(pb, n=5, seed=3):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        q = np.concatenate([[rng.uniform(-1, 1), rng.uniform(0.5, 1.0), rng.uniform(-0.4, 0.4)],
                            rng.uniform(-1.0, 1.0, pb.n_joints)])
        yield q, rng.normal(size=pb.nq)


def _symmetric_robots():
    """(name, problem, relative tolerance of the symmetry): Bolt's URDF is left/right symmetric
    only to its CAD data (link masses differ in the 6th digit, a COM sign in the 5th)."""
    yield "built-in", GaitProblem(Config()), 1e-9
    if _bolt_available():
        yield "bolt", GaitProblem(from_dict(_toml(EXAMPLES / "bolt.toml"))), 1e-4


def _toml(path):
    import tomllib
    return tomllib.loads(Path(path).read_text())


def test_mirror_twice_is_identity_and_keeps_energy():
    for name, pb, rel in _symmetric_robots():
        K = pb.K
        assert np.array_equal(K @ K, np.eye(pb.nq)), name
        assert sorted(np.abs(K).sum(axis=0)) == [1.0] * pb.nq  # a signed permutation
        for q, v in _random_states(pb):
            d = pb.dyn
            assert float(d.kinetic(K @ q, K @ v)) == pytest.approx(float(d.kinetic(q, v)), rel=rel), name
            assert float(d.potential(K @ q)) == pytest.approx(float(d.potential(q)), rel=rel, abs=rel), name


def test_mirror_energy_test_catches_an_asymmetric_robot(tmp_path):
    """The check above can fail: a heavier left shin breaks the symmetry, and the problem
    refuses such a robot before any transcription (problem/mirror_check.py)."""
    from pin_oracle import perturbed_urdf

    from gaitopt.errors import ConfigError
    from gaitopt.models.dynamics import PlanarDynamics
    from gaitopt.problem.robot import builtin

    lopsided = perturbed_urdf(biped.biped_urdf(Robot()), "left_shin", 1.5)
    d = builtin(Robot())
    dyn = PlanarDynamics(lopsided, d.joints, d.contacts)
    q = np.array([0.0, 1.0, 0.1, 0.4, 0.3, -0.2, 0.5])
    assert abs(float(dyn.potential(d.mirror_matrix @ q)) - float(dyn.potential(q))) > 1e-3
    f = tmp_path / "lopsided.urdf"
    f.write_text(lopsided)
    with pytest.raises(ConfigError, match="robot.mirror.*mass distribution.*left_knee"):
        GaitProblem(replace(Config(), robot=_urdf_robot(f)))


def _urdf_robot(path, **kw) -> Robot:
    r = Robot()
    return replace(r, urdf=str(path), actuators={"hip": r.hip, "knee": r.knee},
                   joint_types=dict(biped.ACTUATOR_TYPES), **kw)


# ----------------------------------------------------------------------------- actuator table

def test_actuator_comes_from_the_table_not_the_name(tmp_path):
    # torque limits of their own, so that each figure below says where it came from: the URDF's
    # <limit> 150 (hips) and 250 N m (knees), the table's "hip" 120 N m (the built-in robot's are
    # 400 N m at hips and knees alike)
    d = Robot()
    f = tmp_path / "b.urdf"
    f.write_text(biped.biped_urdf(replace(d, hip=replace(d.hip, torque_limit=150.0),
                                          knee=replace(d.knee, torque_limit=250.0))))
    slow = Actuator(lower=-1.0, upper=1.0, torque_limit=7.0, speed_limit=3.0)
    r = replace(_urdf_robot(f), actuators={"hip": replace(d.hip, torque_limit=120.0), "slow": slow},
                joint_types={"left_hip": "slow", "right_hip": "slow", "left_knee": "hip", "right_knee": "hip"})
    pb = GaitProblem(replace(Config(), robot=r))
    assert list(pb.tau_limit) == [7.0, 120.0, 7.0, 120.0]
    with pytest.raises(ConfigError, match="no actuator type"):
        GaitProblem(replace(Config(), robot=replace(r, joint_types={"left_hip": "slow"})))
    # no table at all: each joint's URDF <limit> (effort, velocity, range), typed by its own name
    bare = GaitProblem(replace(Config(), robot=replace(r, joint_types={}, actuators={})))
    assert bare.robot.actuator_types == bare.joints
    assert list(bare.tau_limit) == [150.0, 250.0, 150.0, 250.0]
    assert [a.lower for a in bare.joint_actuators] == [-2.0, 0.0, -2.0, 0.0]


# ----------------------------------------------------------------------------- URDF input

def test_builtin_as_urdf_file_has_the_same_model(tmp_path):
    f = tmp_path / "b.urdf"
    f.write_text(biped.biped_urdf(Robot()))
    a, b = GaitProblem(Config()), GaitProblem(replace(Config(), robot=_urdf_robot(f)))
    assert a.joints == b.joints and a.contacts == b.contacts
    assert np.array_equal(a.K, b.K)
    for q, v in _random_states(a):
        assert np.allclose(np.array(a.dyn.M(q)), np.array(b.dyn.M(q)), atol=1e-12)
        assert np.allclose(np.array(a.dyn.h(q, v)), np.array(b.dyn.h(q, v)), atol=1e-12)


def test_numeric_ik_matches_the_closed_form():
    from gaitopt.transcription.guess import FeetIK, TwoLinkIK, two_link_legs

    pb = GaitProblem(Config())
    base = np.array([[0.1, 0.2], [0.55, 0.5], [0.0, 0.0]])
    targets = {"left_foot": np.array([[0.05, -0.1], [-0.5, -0.45]]),
               "right_foot": np.array([[-0.2, 0.15], [-0.48, -0.4]])}
    closed = TwoLinkIK(pb, two_link_legs(pb))(base, targets)
    numeric = FeetIK(pb)(base, targets)
    assert np.allclose(closed, numeric, atol=1e-9)


@needs_bolt
@pytest.mark.parametrize("haa", [0.0, 0.3])
def test_bolt_planar_dynamics_against_pinocchio(haa):
    """M, h, foot Jacobians and J̇v of Bolt (HAA locked at 0, or at ±0.3 rad:
    legs out of the plane) on random states, against Pinocchio on the same
    locked model built independently from the original URDF (Pinocchio's own
    joint locking)."""
    import pinocchio as pin
    from pin_oracle import LWA, ROWS_XZ, planar_root

    from gaitopt.problem.robot import resolve_urdf_path

    data = _toml(EXAMPLES / "bolt.toml")
    data["robot"]["lock"] = {"FL_HAA": -haa, "FR_HAA": haa}
    pb = GaitProblem(from_dict(data))
    full = pin.buildModelFromUrdf(str(resolve_urdf_path("example-robot-data:bolt")), planar_root())
    lock = [full.getJointId(j) for j in ("FL_HAA", "FR_HAA")]
    q_ref = pin.neutral(full)
    q_ref[full.idx_qs[lock[0]]], q_ref[full.idx_qs[lock[1]]] = -haa, haa
    model = pin.buildReducedModel(full, lock, q_ref)
    model.gravity = pin.Motion(np.array([0.0, 0.0, -9.81]), np.zeros(3))
    data = model.createData()
    perm = [0, 1, 2] + [model.idx_qs[model.getJointId(j)] for j in pb.joints]
    assert sorted(perm) == list(range(model.nq))
    for q, v in _random_states(pb, n=6):
        qp, vp = np.empty(model.nq), np.empty(model.nv)
        qp[perm], vp[perm] = q, v
        M = pin.crba(model, data, qp).copy()
        M = (np.triu(M) + np.triu(M, 1).T)[np.ix_(perm, perm)]
        assert np.allclose(np.array(pb.dyn.M(q)), M, atol=1e-10)
        h = pin.nonLinearEffects(model, data, qp, vp)[perm]
        assert np.allclose(np.array(pb.dyn.h(q, v)).ravel(), h, atol=1e-9)
        for foot in pb.contacts:
            fid = model.getFrameId(foot)
            J = pin.computeFrameJacobian(model, data, qp, fid, LWA)[ROWS_XZ][:, perm]
            assert np.allclose(np.array(pb.dyn.point_jac[foot](q)), J, atol=1e-10)
            pin.forwardKinematics(model, data, qp, vp, np.zeros(model.nv))
            pin.updateFramePlacements(model, data)
            acc = pin.getFrameClassicalAcceleration(model, data, fid, LWA).linear[ROWS_XZ]
            assert np.allclose(np.array(pb.dyn.point_jdotv[foot](q, v)).ravel(), acc, atol=1e-9)
            assert np.allclose(np.array(pb.dyn.point_pos[foot](q)).ravel(),
                               data.oMf[fid].translation[ROWS_XZ], atol=1e-12)


@needs_bolt
def test_bolt_locks_the_abduction_and_lists_it():
    data = _toml(EXAMPLES / "bolt.toml")
    del data["robot"]["lock"]
    pb = GaitProblem(from_dict(data))   # not in the sagittal plane: locked at 0 anyway
    assert pb.robot.locked == {"FL_HAA": 0.0, "FR_HAA": 0.0}
    assert pb.joints == ("FL_HFE", "FL_KFE", "FR_HFE", "FR_KFE")


# ----------------------------------------------------------------------------- bad input

CLOSED_LOOP = """<robot name="loop"><link name="a"/><link name="b"/><link name="c"/>
<joint name="j1" type="continuous"><parent link="a"/><child link="b"/><axis xyz="0 1 0"/></joint>
<joint name="j2" type="continuous"><parent link="b"/><child link="c"/><axis xyz="0 1 0"/></joint>
<joint name="j3" type="continuous"><parent link="a"/><child link="c"/><axis xyz="0 1 0"/></joint></robot>"""

ONE_SIDED = biped.biped_urdf(Robot()).replace('name="right_knee"', 'name="knee_2"')


@pytest.mark.parametrize("content, extra, match", [
    ("<robot><link", [], "not valid URDF"),
    (CLOSED_LOOP, ["--feet", "b,c"], "closed kinematic loop"),
    (None, ["--feet", "left_foot,nose"], "no link 'nose'"),
    (None, ["--lock", "elbow=0"], "no joint 'elbow'"),
    (ONE_SIDED, [], "no mirror partner"),
    (None, ["--gait", "gallop"], "gait.kind"),
])
def test_bad_robot_input_one_line_exit_2_nothing_written(tmp_path, capsys, content, extra, match):
    from gaitopt.cli import main

    f = tmp_path / "robot.urdf.in"
    f.write_text(content if content is not None else biped.biped_urdf(Robot()))
    out = tmp_path / "out"
    out.mkdir()
    (out / "solution.json").write_text("earlier")
    code = main(["solve", "--urdf", str(f), *extra, "--out", str(out), "--quiet",
                 "--set", "robot.joint_types={left_hip='hip', left_knee='knee', right_hip='hip', right_knee='knee'}",
                 "--set", "robot.actuators={hip={lower=-2.0, upper=2.0, torque_limit=150.0, speed_limit=25.0}, "
                 "knee={lower=0.0, upper=2.6, torque_limit=250.0, speed_limit=25.0}}"])
    err = capsys.readouterr().err
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and err.startswith("gaitopt: error:")
    assert match in err
    assert sorted(p.name for p in out.iterdir()) == ["solution.json"]
    assert (out / "solution.json").read_text() == "earlier"


def test_unknown_gait_kind_in_toml():
    with pytest.raises(ConfigError, match="gait.kind"):
        from_dict({"gait": {"kind": "gallop"}})


# ----------------------------------------------------------------------------- schedules

def test_walk_schedule_has_no_flight_and_alpha_one():
    pb = GaitProblem(replace(Config(), gait=replace(Config().gait, kind="walk")))
    assert len(pb.phases) == 1 and pb.phases[0].contacts == (pb.stance_foot,)
    assert pb.schedule.alpha_fixed == 1.0 and pb.schedule.released_at_touchdown() == (pb.stance_foot,)
    # after the leg swap the released foot is the next step's swing foot, on the ground at its start
    assert pb.schedule.on_ground_at_start() == (pb.swing_foot,)
    run = GaitProblem(Config())
    assert [len(p.contacts) for p in run.phases] == [1, 0] and run.schedule.alpha_fixed is None
    assert run.schedule.on_ground_at_start() == ()


def test_walk_has_no_clearance_row_where_the_swing_foot_was_the_support():
    """At a walking step's first point the swing foot is the previous support (zero height by
    its contact): a clearance row there is nearly dependent on the contact's own rows."""
    from gaitopt.transcription.collocation import build

    for kind, first_row in (("walk", False), ("run", True)):
        pb = GaitProblem(replace(Config(), gait=replace(Config().gait, kind=kind),
                                 solver=replace(Config().solver, intervals_stance=6, intervals_flight=4)))
        rows = {name: stop - start for name, start, stop in build(pb).cons.groups}
        points = 2 * 6 + 1
        # every stance point but the landing one (last phase) or all (run: flight follows)
        expected = (points - 1 if kind == "walk" else points) - (0 if first_row else 1)
        assert rows["stance.swing_clearance"] == expected, kind


def test_robot_scales_are_one_for_the_builtin_robot_and_follow_size():
    from gaitopt.transcription.collocation import objective_scale, robot_scales

    rs = robot_scales(GaitProblem(Config()))
    assert rs == {"torque": 1.0, "power": 1.0}
    heavy = Config().robot
    heavy = replace(heavy, torso=replace(heavy.torso, mass=heavy.torso.mass + 60.0))
    pb = GaitProblem(replace(Config(), robot=heavy))
    big = robot_scales(pb)
    assert big["torque"] == pytest.approx(2.0) and big["power"] == pytest.approx(2.0)
    assert objective_scale(pb, big) == pytest.approx(0.5)
    sq = GaitProblem(replace(Config(), robot=heavy, cost=replace(Config().cost, name="torque-squared")))
    assert objective_scale(sq, big) == pytest.approx(0.25)        # (N m)^2: torque scale squared


# ----------------------------------------------------------------------------- layering

def _robot_and_phase_names() -> set[str]:
    from gaitopt.problem.schedule import schedule

    names = set(biped.JOINTS) | set(biped.FEET.values()) | {biped.BASE_LINK}
    for kind in ("run", "walk"):
        names |= {p.name for p in schedule(kind, ("a", "b"), (4, 4)).phases}
    return names


def layering_violations(root: Path = SRC) -> list[str]:
    """Imports of a robot module or string literals naming a built-in joint,
    foot or phase in transcription/, results/ and views/."""
    names = _robot_and_phase_names()
    bad = []
    for pkg in ("transcription", "results", "views"):
        for f in sorted((root / pkg).glob("*.py")):
            tree = ast.parse(f.read_text())
            for node in ast.walk(tree):
                if isinstance(node, (ast.Import, ast.ImportFrom)):
                    mods = [a.name for a in node.names] if isinstance(node, ast.Import) else [node.module or ""]
                    if any("models.biped" in m or m.endswith("biped") or m == "models" for m in mods):
                        bad.append(f"{f.name}:{node.lineno} imports a robot module")
                if isinstance(node, ast.Constant) and isinstance(node.value, str) and node.value in names:
                    bad.append(f"{f.name}:{node.lineno} names {node.value!r}")
    return bad


def test_layering_no_robot_or_phase_names_below_problem():
    assert layering_violations() == []


def test_layering_check_catches_a_planted_name(tmp_path):
    import shutil

    root = tmp_path / "gaitopt"
    shutil.copytree(SRC, root)
    f = root / "results" / "verify.py"
    f.write_text(f.read_text() + '\n_PLANTED = "flight"\nfrom ..models.biped import JOINTS\n')
    bad = layering_violations(root)
    assert any("'flight'" in b for b in bad) and any("robot module" in b for b in bad)
