"""URDFs from the wild: legal ones load (G1, Talos from example-robot-data), damaged or absurd ones
are refused in one line with exit code 2, before any model is built; the URDF written for the
dynamics keeps Pinocchio's dynamics of the original file."""
from __future__ import annotations

import re
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gaitopt.config import Robot
from gaitopt.errors import ConfigError
from gaitopt.models import biped
from gaitopt.problem import urdf_model
from gaitopt.problem.robot import from_urdf, resolve_urdf_path

GOOD = biped.biped_urdf(Robot())
TALOS_FEET = ["left_sole_link", "right_sole_link"]
G1_FEET = ["left_ankle_roll_link", "right_ankle_roll_link"]


def _erd_available() -> bool:
    try:
        resolve_urdf_path("example-robot-data:talos")
        return True
    except ConfigError:
        return False


needs_erd = pytest.mark.skipif(not _erd_available(), reason="example-robot-data not installed")


# ----------------------------------------------------------------------------- legal URDFs load

@needs_erd
def test_talos_legs_only_loads_with_its_pitch_joints_and_urdf_limits():
    d = from_urdf(Robot(urdf="example-robot-data:talos", feet=TALOS_FEET))
    legs = [f"leg_{s}_{i}_joint" for s in ("left", "right") for i in (3, 4, 5)]
    assert d.joints == tuple(legs)
    assert {"torso_1_joint", "torso_2_joint", "head_1_joint", "arm_left_4_joint", "leg_left_1_joint",
            "leg_left_2_joint", "leg_left_6_joint"} <= set(d.locked)
    knee = d.actuator_table[d.actuator_types[1]]      # <limit effort="300" velocity="7"> in the URDF
    assert (knee.torque_limit, knee.speed_limit, knee.lower) == (300.0, 7.0, 0.0)


@needs_erd
def test_g1_legs_only_loads_and_without_legs_only_actuates_arms_too():
    d = from_urdf(Robot(urdf="example-robot-data:g1", feet=G1_FEET))
    assert d.joints == tuple(f"{s}_{j}_joint" for s in ("left", "right")
                             for j in ("hip_pitch", "knee", "ankle_pitch"))
    every = from_urdf(Robot(urdf="example-robot-data:g1_29dof_rev_1_0", feet=G1_FEET, legs_only=False))
    assert {"waist_pitch_joint", "left_elbow_joint"} <= set(every.joints)


@needs_erd
def test_talos_normalised_urdf_keeps_pinocchios_dynamics():
    """The URDF written for ADAM (origins filled in, locked joints fixed, fixed links lumped) has
    the mass matrix and foot Jacobians of Pinocchio's reduced model of the original file."""
    import pinocchio as pin
    from pin_oracle import LWA, ROWS_XZ, planar_root

    d = from_urdf(Robot(urdf="example-robot-data:talos", feet=TALOS_FEET))
    from gaitopt.models.dynamics import PlanarDynamics

    dyn = PlanarDynamics(d.urdf, d.joints, d.contacts)
    full = pin.buildModelFromUrdf(str(resolve_urdf_path("example-robot-data:talos")), planar_root())
    lock = [full.getJointId(j) for j in d.locked]
    model = pin.buildReducedModel(full, lock, pin.neutral(full))
    data = model.createData()
    perm = [0, 1, 2] + [model.idx_qs[model.getJointId(j)] for j in d.joints]
    rng = np.random.default_rng(1)
    for _ in range(3):
        q = np.concatenate([[0.1, 1.0, 0.2], rng.uniform(-0.5, 0.5, len(d.joints))])
        qp = np.empty(model.nq)
        qp[perm] = q
        M = pin.crba(model, data, qp).copy()
        M = (np.triu(M) + np.triu(M, 1).T)[np.ix_(perm, perm)]
        assert np.allclose(np.array(dyn.M(q)), M, atol=1e-9)
        for foot in d.contacts:
            J = pin.computeFrameJacobian(model, data, qp, model.getFrameId(foot), LWA)[ROWS_XZ][:, perm]
            assert np.allclose(np.array(dyn.point_jac[foot](q)), J, atol=1e-10)


def test_missing_origins_are_legal(tmp_path, capsys):
    """``<origin>`` is optional in URDF (identity): a joint and an inertial without one load."""
    from gaitopt.cli import main

    text = re.sub(r'<origin xyz="0 0 0" rpy="0 0 0"/>', "", GOOD)
    text = text.replace('<joint name="left_hip" type="revolute">',
                        '<joint name="left_hip" type="revolute"><!-- no origin -->')
    f = tmp_path / "r.urdf"
    f.write_text(re.sub(r'(<joint name="left_hip"[^>]*>.*?)<origin [^>]*/>', r"\1", text, count=1, flags=re.S))
    assert main(["config", "--urdf", str(f)]) == 0
    out = capsys.readouterr().out
    assert "# actuated joints (4)" in out and "[robot.torso]" not in out and "[robot.hip]" not in out


@needs_erd
def test_config_prints_the_urdf_robots_joints(capsys):
    from gaitopt.cli import main

    assert main(["config", "--urdf", "example-robot-data:g1", "--feet", ",".join(G1_FEET)]) == 0
    out = capsys.readouterr().out
    assert "[robot.actuators.left_knee_joint]" in out and "torque_limit = 139.0" in out
    assert "[robot.knee]" not in out and "left_elbow_joint = 0" in out


def test_unknown_example_robot_lists_the_package(capsys):
    from gaitopt.cli import main

    if not _erd_available():
        pytest.skip("example-robot-data not installed")
    assert main(["config", "--urdf", "example-robot-data:nosuch"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "talos, g1" in err
    assert main(["config", "--urdf", "example-robot-data:cassie"]) == 2     # ships SDF only
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "no URDF (only .sdf" in err


@needs_erd
@pytest.mark.parametrize("name", ["bolt", "talos", "g1", "romeo", "alexander", "human",
                                  "talos_full_v2", "g1_29dof_with_hand_rev_1_0"])
def test_the_bipeds_the_refusal_lists_load_without_feet_given(name):
    """Every short name the refusal lists, and the package's other Talos and G1 files, load with
    their feet known."""
    from gaitopt.problem.robot import BIPEDS

    d = from_urdf(Robot(urdf=f"example-robot-data:{name}"))
    assert len(d.joints) >= 2 and len(set(d.contacts)) == 2
    if name in BIPEDS:
        assert list(d.contacts) == list(BIPEDS[name][1:])


# ----------------------------------------------------------------------------- hostile URDFs

def _sub(pattern: str, repl: str, count: int = 1, text: str = GOOD) -> str:
    out, n = re.subn(pattern, repl, text, count=count)
    assert n, pattern
    return out


def _chain(n: int) -> str:
    links = "".join(f'<link name="l{i}"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" '
                    f'iyz="0" izz="1"/></inertial></link>' for i in range(n))
    joints = "".join(f'<joint name="j{i}" type="continuous"><parent link="l{i - 1}"/><child link="l{i}"/>'
                     '<axis xyz="0 1 0"/></joint>' for i in range(1, n))
    return f'<robot name="chain">{links}{joints}</robot>'


THIGH = r'(<link name="left_thigh"><inertial>.*?)'
HOSTILE = {
    "negative thigh inertia": (_sub(THIGH + r'iyy="[^"]*"', r'\1iyy="-0.075"'), [], "positive definite"),
    "zero inertia": (_sub(THIGH + r'<inertia [^>]*/>', r'\1<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" '
                          r'izz="0"/>'), [], "positive definite"),
    "triangle inequality": (_sub(THIGH + r'<inertia [^>]*/>', r'\1<inertia ixx="0.01" ixy="0" ixz="0" '
                                 r'iyy="0.01" iyz="0" izz="0.5"/>'), [], "triangle inequality"),
    "NaN mass": (_sub(THIGH + r'<mass value="[^"]*"/>', r'\1<mass value="nan"/>'), [], "mass"),
    "text mass": (_sub(THIGH + r'<mass value="[^"]*"/>', r'\1<mass value="heavy"/>'), [], "mass"),
    "negative mass": (_sub(THIGH + r'<mass value="[^"]*"/>', r'\1<mass value="-10"/>'), [], "mass"),
    "huge mass": (_sub(THIGH + r'<mass value="[^"]*"/>', r'\1<mass value="1e30"/>'), [], "at most 10000 kg"),
    "no inertials": (re.sub(r"<inertial>.*?</inertial>", "", GOOD), [], "positive definite"),
    "NaN origin": (_sub(r'(<joint name="left_knee".*?)<origin xyz="[^"]*"', r'\1<origin xyz="0 nan 0"'), [],
                   "origin"),
    "absurd offset": (_sub(r'(<joint name="left_knee".*?)<origin xyz="[^"]*"', r'\1<origin xyz="0 0 -1e6"'),
                      [], "at most 10 m"),
    "zero axis": (_sub(r'(<joint name="left_knee".*?)<axis xyz="[^"]*"', r'\1<axis xyz="0 0 0"'), [],
                  "axis"),
    "NaN axis": (_sub(r'(<joint name="left_knee".*?)<axis xyz="[^"]*"', r'\1<axis xyz="0 nan 0"'), [],
                 "axis"),
    "tilted pitch axis": (re.sub(r'<axis xyz="0 1 0"', '<axis xyz="0 1 0.01"', GOOD), [], "not the pitch axis"),
    "no pitch axis": (re.sub(r'<axis xyz="0 1 0"', '<axis xyz="1 0 0"', GOOD), [], "pitch axis"),
    "HTML in a link name": (GOOD.replace('"left_thigh"', '"&lt;b&gt;thigh"'), ["--feet", "left_foot,right_foot"],
                            "link name"),
    "newline in a link name": (GOOD.replace('"left_thigh"', '"left&#10;thigh"'), [], "link name"),
    "100 000-character name": (GOOD.replace('"left_thigh"', '"' + "t" * 100_000 + '"'), [], "at most 100"),
    "duplicate link names": (_sub(r'<link name="right_shin"', '<link name="left_shin"'), [], "left_shin"),
    "too many links": (_chain(600), ["--feet", "l1,l2"], "at most 500"),
    "not XML": ("<robot name='x'><link", [], "not valid URDF"),
    "floating joint": (_sub(r'(<joint name="left_hip") type="revolute"', r'\1 type="floating"'), [],
                       "floating"),
    "duplicate feet": (GOOD, ["--feet", "left_foot,left_foot"], "twice"),
    "lock at 1e308": (GOOD, ["--lock", "left_hip=1e308"], "robot.lock"),
    "lock NaN": (GOOD, ["--lock", "left_hip=nan"], "robot.lock"),
}


@pytest.mark.parametrize("case", list(HOSTILE))
def test_hostile_urdf_is_one_line_exit_2_nothing_written(case, tmp_path, capsys):
    from gaitopt.cli import main

    text, extra, match = HOSTILE[case]
    f = tmp_path / "robot.urdf"
    f.write_text(text)
    out = tmp_path / "out"
    code = main(["solve", "--urdf", str(f), *extra, "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2, err
    assert len(err.strip().splitlines()) == 1 and err.startswith("gaitopt: error:"), err
    assert match in err, err
    assert len(err) < 800
    assert not out.exists()


@pytest.mark.parametrize("case", ["NaN mass", "negative thigh inertia", "too many links"])
def test_hostile_urdf_in_a_fresh_process_has_no_traceback(case, tmp_path):
    text, extra, _ = HOSTILE[case]
    f = tmp_path / "robot.urdf"
    f.write_text(text)
    r = subprocess.run([sys.executable, "-c", "import sys; from gaitopt.cli import main; sys.exit(main())",
                        "config", "--urdf", str(f), *extra], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, r.stderr
    assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr


def test_urdfdoms_reason_reaches_the_message():
    with pytest.raises(ConfigError, match=r"mass \[nan\] is not a float"):
        urdf_model.parse(HOSTILE["NaN mass"][0], "r.urdf")


# ----------------------------------------------------------------------------- damaged at random

_NUMBER = re.compile(r'(?<=")-?[0-9][0-9.e+-]*(?=")')
_VALUES = st.sampled_from(["nan", "inf", "-inf", "-1", "0", "1e300", "-1e-300", "abc", "", "1 2", "1e6", "0.0"])


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_damaged_urdf_never_gives_a_traceback(data, tmp_path, capsys):
    """Any numeric attribute of the biped's URDF replaced, or the text cut: it loads or is refused
    in one line (exit 2), nothing else."""
    from gaitopt.cli import main

    spots = [m.span() for m in _NUMBER.finditer(GOOD)]
    text = GOOD
    for _ in range(data.draw(st.integers(1, 3))):
        a, b = data.draw(st.sampled_from(spots))
        text = text[:a] + data.draw(_VALUES) + text[b:]
        spots = [m.span() for m in _NUMBER.finditer(text)]
    if data.draw(st.booleans()):
        text = text[:data.draw(st.integers(0, len(text)))]
    f = tmp_path / "damaged.urdf"
    f.write_text(text)
    code = main(["config", "--urdf", str(f)])
    err = capsys.readouterr().err
    assert code in (0, 2), err
    if code == 2:
        assert len(err.strip().splitlines()) == 1 and err.startswith("gaitopt: error:"), err


# ----------------------------------------------------------------------------- the examples solve

POINT_FEET_LOCKS = {"talos_legs.toml": ("leg_left_5_joint", "leg_right_5_joint"),
                    "g1_legs.toml": ("left_ankle_pitch_joint", "right_ankle_pitch_joint")}


def _point_feet(example: str, folder) -> str:
    """The example with point feet: its [robot.sole] table left out, its ankle pitch joints locked."""
    import re
    from pathlib import Path

    text = (Path(__file__).parents[1] / "examples" / example).read_text()
    text = re.sub(r"\[robot\.sole\]\nheel = .*\ntoe = .*\n", "", text)
    locks = ", ".join(f"{j} = 0.0" for j in POINT_FEET_LOCKS[example])
    text = text.replace('[robot]\n', f'[robot]\nlock = {{{locks}}}\n', 1)
    assert "[robot.sole]" not in text and "heel =" not in text
    out = Path(folder) / example
    out.write_text(text)
    return str(out)


@needs_erd
@pytest.mark.slow
@pytest.mark.parametrize("example", ["talos_legs.toml", "g1_legs.toml"])
def test_legs_only_examples_walk_verified(example, tmp_path, capsys):
    """The examples walk with flat feet, verified (their MuJoCo replay with flat feet:
    tests/test_replay_feet.py); the same robots with point feet replay 20 of 20 steps."""
    import json
    from pathlib import Path

    from gaitopt.cli import main

    f = Path(__file__).parents[1] / "examples" / example
    assert main(["solve", str(f), "--out", str(tmp_path / "out"), "--quiet"]) == 0   # 0: solved, verified
    sol = json.loads((tmp_path / "out" / "solution.json").read_text())
    assert sol["status"] == "optimal" and sol["verified"] is True
    assert sol["verification"]["min_cop_margin_m"] >= -1e-4
    assert main(["check-drives", str(tmp_path / "out")]) == 0
    # with point feet: the actuators take their limits from the URDF's <limit>, and the replay and
    # the drive check read them from the same URDF (no [robot.actuators] table names them)
    point = _point_feet(example, tmp_path)
    assert main(["solve", point, "--out", str(tmp_path / "point"), "--quiet"]) == 0
    assert main(["replay", str(tmp_path / "point")]) == 0
    rep = json.loads((tmp_path / "point" / "replay.json").read_text())
    assert rep["passed"] and rep["metrics"]["steps_completed"] == rep["metrics"]["steps_requested"] == 20
    assert main(["check-drives", str(tmp_path / "point")]) == 0


def test_a_closed_loop_is_named_in_one_line(tmp_path, capsys):
    from gaitopt.cli import main

    loop = GOOD.replace("</robot>", '<joint name="loop" type="revolute"><parent link="left_shin"/>'
                        '<child link="right_shin"/><axis xyz="0 1 0"/>'
                        '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>')
    (tmp_path / "loop.urdf").write_text(loop)
    assert main(["solve", "--urdf", str(tmp_path / "loop.urdf"), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "closed kinematic loop" in err[0] and "right_shin" in err[0], err
