"""A name the project accepts is written by every writer and read back the same, and never refused
later by the project's own commands: the MJCF (MuJoCo's compiler), the report's HTML, the CSV
header, the TOML written back, the figures' file names.  Names the project does not accept are
refused at input (test_toml_roundtrip.py: test_hostile_names_are_refused_naming_the_field;
test_urdf_wild.py: the URDF's own names).

The robot: the five-link URDF example with every name holding the characters a name may hold that
need care somewhere: dots and dashes (TOML keys need quotes), slashes (a file name would make a
folder of them).
"""
from __future__ import annotations

import csv
import html
import json
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from gaitopt.cli import main

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
RENAME = {"left_hip": "ns-left_hip.j", "right_hip": "ns-right_hip.j", "left_knee": "ns-left_knee.j",
          "right_knee": "ns-right_knee.j", "left_foot": "ns-left_foot", "right_foot": "ns-right_foot",
          "left_thigh": "ns-left_thigh/link", "right_thigh": "ns-right_thigh/link", "torso": "base.link-0"}
HIP, KNEE, DRIVE = "hip/v2.1", "knee-2.b", "ns/knee.drive"


def _builtin_drive() -> str:
    """The built-in knee's drive as TOML lines: the same robot, its drive under another name."""
    import dataclasses

    import tomli_w

    from gaitopt import config as C
    return tomli_w.dumps({k: v for k, v in dataclasses.asdict(C.BUILTIN_DRIVE).items() if v is not None})


@pytest.fixture(scope="module")
def solved(tmp_path_factory):
    d = tmp_path_factory.mktemp("names")
    text = (EXAMPLES / "five_link.urdf").read_text()
    for old, new in RENAME.items():
        text = text.replace(f'"{old}"', f'"{new}"')
    (d / "robot_in.urdf").write_text(text)
    (d / "names.toml").write_text(config_text())
    out = d / "out"
    code = main(["solve", str(d / "names.toml"), "-q", "--report", "--keep-failed", "--out", str(out)])
    assert code == 0        # solved and verified: the names change nothing of the solve
    return out


def config_text() -> str:
    """The config of the renamed robot (its URDF: robot_in.urdf beside it)."""
    j = {k: RENAME[k] for k in ("left_hip", "right_hip", "left_knee", "right_knee")}
    return f"""
[robot]
urdf = "robot_in.urdf"
feet = ["{RENAME['left_foot']}", "{RENAME['right_foot']}"]
[robot.joint_types]
"{j['left_hip']}" = "{HIP}"
"{j['right_hip']}" = "{HIP}"
"{j['left_knee']}" = "{KNEE}"
"{j['right_knee']}" = "{KNEE}"
[robot.actuators."{HIP}"]
lower = -2.0
upper = 2.0
torque_limit = 400.0
speed_limit = 25.0
drive = "hip"
[robot.actuators."{KNEE}"]
lower = 0.0
upper = 2.6
torque_limit = 400.0
speed_limit = 25.0
drive = "{DRIVE}"
[robot.drives."{DRIVE}"]
{_builtin_drive()}
"""


def test_the_csv_header_holds_each_joint_name_once(solved):
    with open(solved / "trajectory.csv", newline="") as fh:
        header = next(csv.reader(fh))
    for joint in ("ns-left_hip.j", "ns-right_knee.j"):
        assert f"q_{joint}" in header and header.count(f"q_{joint}") == 1


def test_the_report_shows_every_name_escaped_and_rebuilds(solved):
    page = (solved / "report.html").read_text()
    for name in (HIP, KNEE, "ns-left_hip.j"):
        assert html.escape(name) in page
    assert main(["report", str(solved)]) == 0          # the project's own --report takes it again


def test_the_toml_written_back_reads_as_the_same_names(solved, tmp_path, capsys):
    sol = json.loads((solved / "solution.json").read_text())
    from gaitopt import config as C
    from gaitopt import tomlio

    cfg = C.from_dict(sol["config"])
    text = tomlio.dumps(cfg)
    back = tomllib.loads(text)["robot"]
    assert set(back["actuators"]) == {HIP, KNEE} and DRIVE in back["drives"]
    assert back["joint_types"]["ns-left_knee.j"] == KNEE
    (tmp_path / "again.toml").write_text(text)
    capsys.readouterr()
    assert main(["config", str(tmp_path / "again.toml")]) in (0, 2)
    err = capsys.readouterr().err
    assert "name" not in err            # not refused for a name (the URDF path is relative to its old folder)


def test_the_figures_of_a_slashed_type_land_in_the_folder_asked_for(solved, tmp_path):
    assert main(["plot", str(solved), "--out", str(tmp_path), "--formats", "png", "--dpi", "40"]) == 0
    made = {p.name for p in tmp_path.iterdir()}
    assert {"torque_speed_ns-left_hip.j.png", "torque_speed_ns-right_knee.j.png"} <= made, made
    assert all(p.is_file() for p in tmp_path.iterdir())


def test_the_mjcf_holds_the_names_and_mujoco_compiles_it(solved, tmp_path):
    mujoco = pytest.importorskip("mujoco")
    xml = tmp_path / "model.xml"
    r = subprocess.run([sys.executable, "-m", "gaitopt", "replay", str(solved), "--steps", "1", "--export-mjcf",
                        str(xml)], capture_output=True, text=True, timeout=600)
    assert r.returncode in (0, 1), r.stderr[-2000:]
    model = mujoco.MjModel.from_xml_path(str(xml))
    joints = {model.joint(i).name for i in range(model.njnt)}
    assert {"ns-left_hip.j", "ns-right_knee.j"} <= joints
    text = xml.read_text()
    assert not re.search(r"<include\b", text)
