"""The views on file and disk faults and on results that are not answers: one clean line, never
"internal error"; a warning where what is drawn did not converge or verify."""
from __future__ import annotations

import json
import os
import resource
import shutil
import subprocess
import sys

import pytest

import gaitopt
from gaitopt.cli import main
from gaitopt.results.outdir import manifest


def _copy(solved_dir, tmp_path, name="run"):
    d = tmp_path / name
    shutil.copytree(solved_dir, d)
    return d


def _reseal(d):
    """manifest.json rewritten for the files as they are now (a change the manifest would catch
    first: what follows it is checked here)."""
    names = [n for n in json.loads((d / "manifest.json").read_text())["files"]]
    (d / "manifest.json").write_text(json.dumps(manifest(d, names)))


def test_a_nan_in_the_trajectory_is_drawn_with_a_warning_and_refused_by_the_replay(solved_dir, tmp_path, capsys):
    """A failed solve can write NaN (the views draw it with gaps and say so); the replay, which
    tracks the whole plan, refuses it in one line naming the column and row (exit 2)."""
    d = _copy(solved_dir, tmp_path)
    lines = (d / "trajectory.csv").read_text().splitlines()
    header = lines[0].split(",")
    row = lines[5].split(",")
    row[header.index("q_left_knee")] = "nan"
    lines[5] = ",".join(row)
    (d / "trajectory.csv").write_text("\n".join(lines) + "\n")
    _reseal(d)
    assert main(["plot", str(d), "--formats", "png"]) == 0
    assert "non-finite values" in capsys.readouterr().err
    assert main(["replay", str(d), "--steps", "2"]) == 2
    err = capsys.readouterr().err.strip()
    assert "column 'q_left_knee', row 6" in err and "non-finite" in err and len(err.splitlines()) == 1


def test_a_result_that_did_not_converge_is_drawn_with_a_warning(tmp_path, capsys):
    cfg = {"solver": {"intervals_stance": 10, "intervals_flight": 4, "max_iter": 3, "jit": False}}
    sol = gaitopt.solve(cfg)
    assert sol.status == "max-iterations"
    d = tmp_path / "failed"
    gaitopt.write_outputs(sol, d, keep_failed=True)
    for cmd in (["plot", str(d), "--formats", "png"], ["snapshots", str(d), "--formats", "png"]):
        assert main(cmd) == 0
        err = capsys.readouterr().err
        assert "did not converge (status max-iterations)" in err and "not an answer" in err, cmd


def test_the_default_result_is_drawn_without_that_warning(solved_dir, tmp_path, capsys):
    d = _copy(solved_dir, tmp_path)
    assert main(["plot", str(d), "--formats", "png"]) == 0
    assert "not an answer" not in capsys.readouterr().err


def _limited(nbytes):
    def limit():
        resource.setrlimit(resource.RLIMIT_FSIZE, (nbytes, nbytes))
    return limit


def test_a_file_size_limit_is_one_clean_line(solved_dir, tmp_path):
    """`ulimit -f`: the figures cannot be written; one line naming the file, exit 1."""
    d = _copy(solved_dir, tmp_path)
    out = tmp_path / "figures"
    out.mkdir()
    run = subprocess.run([sys.executable, "-m", "gaitopt", "plot", str(d), "--out", str(out), "--formats", "png"],
                         preexec_fn=_limited(20_000), capture_output=True, text=True, timeout=300,
                         env=dict(os.environ, MPLBACKEND="Agg"))
    assert run.returncode == 1, run.stderr[-2000:]
    err = run.stderr.strip().splitlines()
    assert err and err[-1].startswith("gaitopt: error: ") and "File too large" in err[-1], run.stderr[-2000:]
    assert "internal error" not in run.stderr and "Traceback" not in run.stderr


def test_a_folder_where_a_file_is_written_is_one_clean_line(solved_dir, tmp_path, capsys):
    d = _copy(solved_dir, tmp_path)
    (d / "report.html").mkdir()
    assert main(["report", str(d)]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("gaitopt: error: ") and "report.html" in err and "internal error" not in err
    assert len(err.splitlines()) == 1


@pytest.mark.parametrize("cmd", [["plot"], ["report"]])
def test_a_missing_result_is_refused_with_exit_2(tmp_path, capsys, cmd):
    assert main([*cmd, str(tmp_path / "nothing")]) == 2
    assert "is not a directory" in capsys.readouterr().err
