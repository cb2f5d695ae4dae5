"""A real SIGINT or SIGTERM at each stage of a solve (model build, transcription, NLP set-up,
verification, writing) stops it there: the process ends with 128 + n, one line names the stage,
nothing half-made is written; a script looping over ``gaitopt.solve`` ends at the signal.

Each run logs its stages (``GAITOPT_LOG_STAGES=1``: ``gaitopt: stage NAME`` on stderr as each
begins); the signal is sent when the stage's line is read.  A short stage may end before the
signal lands: the stop is then at a later stage, which the message names.  How soon each stop
comes is measured in bench/reliability.py, not asserted here.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from gaitopt.config import Robot
from gaitopt.models import biped

ORDER = ["model", "transcription", "nlp setup", "solver", "results", "verification", "writing"]
WORDS = {"model": "model build", "nlp setup": "NLP set-up", "results": "results"}


def arm_urdf(links: int = 40) -> str:
    """The built-in biped with a chain of ``links`` small links on its torso (locked: legs_only),
    whose model build takes tens of seconds (ADAM walks every link)."""
    text = biped.biped_urdf(Robot())
    chain = "".join(f'<link name="arm{i}"><inertial><mass value="0.01"/><inertia ixx="1e-5" ixy="0" ixz="0" '
                    f'iyy="1e-5" iyz="0" izz="1e-5"/></inertial></link>' for i in range(links))
    parents = [biped.BASE_LINK] + [f"arm{i}" for i in range(links - 1)]
    chain += "".join(f'<joint name="arm_j{i}" type="revolute"><parent link="{parents[i]}"/>'
                     f'<child link="arm{i}"/><origin xyz="0 0 0.001"/><axis xyz="0 1 0"/>'
                     '<limit lower="-1" upper="1" effort="10" velocity="10"/></joint>' for i in range(links))
    return text.replace("</robot>", chain + "</robot>")


def _env(tmp_path: Path) -> dict:
    src = str(Path(__file__).resolve().parents[1] / "src")
    return dict(os.environ, GAITOPT_LOG_STAGES="1", GAITOPT_CACHE=str(tmp_path / "cache"),
                PYTHONPATH=os.pathsep.join([src, os.environ.get("PYTHONPATH", "")]), PYTHONUNBUFFERED="1")


def signal_at(cmd: list[str], stage: str, sig: int, env: dict, nth: int = 1, cwd=None):
    """Runs ``cmd``, sends ``sig`` when its ``nth`` "gaitopt: stage STAGE" line is read; returns
    (exit code, stderr lines, whether the signal was sent)."""
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=cwd)
    lines, seen, sent = [], 0, False
    for line in p.stderr:
        lines.append(line.rstrip("\n"))
        if not sent and line.strip() == f"gaitopt: stage {stage}":
            seen += 1
            if seen == nth:
                p.send_signal(sig)
                sent = True
    p.stdout.read()
    p.wait(timeout=300)             # a guard against a hang, not a claim about speed
    return p.returncode, lines, sent


CASES = [("model", signal.SIGTERM, True), ("model", signal.SIGINT, True), ("transcription", signal.SIGINT, False),
         ("nlp setup", signal.SIGTERM, False), ("verification", signal.SIGINT, False),
         ("writing", signal.SIGTERM, False)]


@pytest.mark.parametrize("stage, sig, big", CASES, ids=[f"{s}-{signal.Signals(g).name}" for s, g, _ in CASES])
def test_a_signal_at_each_stage_stops_the_solve_there(tmp_path, stage, sig, big):
    env = _env(tmp_path)
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "gaitopt", "solve", "-q", "--out", str(out)]
    if big:                           # a model build of tens of seconds
        (tmp_path / "arm.urdf").write_text(arm_urdf())
        cmd += ["--urdf", str(tmp_path / "arm.urdf")]
    code, lines, sent = signal_at(cmd, stage, sig, env)
    err = "\n".join(lines)
    assert sent, err
    assert code == 128 + sig, err
    assert "Traceback" not in err and "internal error" not in err, err
    last = lines[-1]
    assert last.startswith("gaitopt: interrupted by " + ("SIGTERM" if sig == signal.SIGTERM else "SIGINT")), err
    stopped_at = next(s for s in ORDER if f"during the {WORDS.get(s, s)}" in last)
    assert ORDER.index(stopped_at) >= ORDER.index(stage), err
    logged = [ln.removeprefix("gaitopt: stage ") for ln in lines if ln.startswith("gaitopt: stage ")]
    assert logged[-1] == stopped_at, err          # no stage begun after the signal
    if stopped_at != "solver":                    # nothing half-made: no result, no staging folder
        assert "no result of this run was written" in last, err
        assert not out.exists() and not [p for p in tmp_path.iterdir() if p.name.startswith("out")], err


def test_a_stop_in_ipopts_iterations_still_writes_the_interrupted_result(tmp_path):
    env = _env(tmp_path)
    out = tmp_path / "out"
    code, lines, sent = signal_at([sys.executable, "-m", "gaitopt", "solve", "-q", "--out", str(out),
                                   "--set", "solver.intervals_stance=120", "--set", "solver.intervals_flight=24"],
                                  "solver", signal.SIGTERM, env)
    err = "\n".join(lines)
    assert sent and code == 143, err
    import json
    sol = json.loads((out / "solution.json").read_text())
    assert sol["status"] == "interrupted" and sol["success"] is False and not sol["verified"]


SCRIPT = """
import sys, gaitopt
for config in ({}, {"robot": {"urdf": sys.argv[1]}}, {}):
    sol = gaitopt.solve(config)
    print("solved", sol.status, flush=True)
print("loop finished", flush=True)
"""


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
def test_a_scripts_loop_over_solves_ends_at_a_signal_in_a_model_build(tmp_path, sig):
    """The second solve's model build is stopped: the loop does not go on, and the script's exit
    status is the signal's (143 from gaitopt.Terminated; an uncaught gaitopt.Interrupted, a
    KeyboardInterrupt, ends Python by SIGINT)."""
    (tmp_path / "arm.urdf").write_text(arm_urdf())
    (tmp_path / "loop.py").write_text(SCRIPT)
    p = subprocess.Popen([sys.executable, str(tmp_path / "loop.py"), str(tmp_path / "arm.urdf")],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=_env(tmp_path))
    for line in p.stderr:
        if line.strip() == "gaitopt: stage model" and p.stdout.readable():
            break
    # the first model line is the first solve's; wait for the second
    for line in p.stderr:
        if line.strip() == "gaitopt: stage model":
            p.send_signal(sig)
            break
    rest_err = p.stderr.read()
    out = p.stdout.read()
    p.wait(timeout=300)
    assert out.splitlines() == ["solved optimal"], (out, rest_err[-2000:])
    if sig == signal.SIGTERM:
        assert p.returncode == 143, rest_err[-2000:]
    else:
        assert p.returncode in (-signal.SIGINT, 128 + signal.SIGINT), rest_err[-2000:]
        assert "gaitopt.stop.Interrupted: interrupted by SIGINT during the model build" in rest_err, rest_err[-2000:]


def test_a_command_of_several_solves_ends_at_a_signal_in_the_first(monkeypatch, capsys):
    """compare-gaits solves walking and running in turn: a Ctrl-C in the first solve's IPOPT
    iterations ends the command (the next solve raises at its start), exit 130."""
    import gaitopt.api
    from gaitopt.cli import main

    real, made = gaitopt.api.solve, []

    def cb(it, obj, viol):
        if it == 2 and len(made) == 1:
            os.kill(os.getpid(), signal.SIGINT)

    def counted(cfg, progress=None):
        made.append(cfg)
        return real(cfg, progress=cb)
    monkeypatch.setattr(gaitopt.api, "solve", counted)
    code = main(["compare-gaits", "--costs", "positive-work", "--set", "solver.intervals_stance=20",
                 "--set", "solver.intervals_flight=5"])
    err = capsys.readouterr().err
    assert code == 130, err
    assert len(made) == 2 and "interrupted by SIGINT (Ctrl-C) during the start of the next solve" in err, err
