"""gaitopt sweep: the grid and its chains, continuation and retries, the store under kills
(SIGKILL of a local sweep, a lost Dask worker), resumption, bad input."""
from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from hypothesis import given, strategies as st

import gaitopt
from gaitopt.cli import main
from gaitopt.sweep import axes as A
from gaitopt.sweep import point as P
from gaitopt.sweep.store import Store, read_rows

SRC = str(Path(gaitopt.__file__).resolve().parents[1])
# a coarse mesh: a point solves in about a second; running (walking does not verify this coarse)
COARSE = ["--set", "solver.intervals_stance=16", "--set", "solver.intervals_flight=4"]
GRID = ["--speed", "0.8:1.4:0.2", "--vary", "robot.torso.mass=20,24", *COARSE]     # 8 points, 2 chains
FIGURES = ("status", "verified", "iterations", "start", "alpha", "cost.electrical", "cost.positive-work",
           "left_knee.peak_torque_Nm", "right_hip.rms_torque_Nm", "cot.electrical")


def _env() -> dict:
    return dict(os.environ, PYTHONPATH=SRC + os.pathsep + os.environ.get("PYTHONPATH", ""))


def _sweep_cmd(out, *extra) -> list[str]:
    return [sys.executable, "-c", "import sys; from gaitopt.cli import main; sys.exit(main())", "sweep",
            "--out", str(out), *GRID, *extra]


def _by_point(out) -> dict:
    rows = read_rows(out)
    ids = [r["point"] for r in rows]
    assert len(ids) == len(set(ids))
    return {r["point"]: r for r in rows}


def _same(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for pid in a:
        for k in FIGURES:
            if isinstance(b[pid][k], float):
                assert a[pid][k] == pytest.approx(b[pid][k], rel=1e-9, abs=1e-12), (pid, k)
            else:
                assert a[pid][k] == b[pid][k], (pid, k)


def _table_rows(out) -> list[dict]:
    import pyarrow.parquet as pq

    return pq.read_table(Path(out) / "points.parquet").to_pylist()


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    """The 8-point sweep solved in this process, uninterrupted: the reference."""
    out = tmp_path_factory.mktemp("serial") / "s"
    assert main(["sweep", "--out", str(out), "-q", *GRID]) == 0
    return out


# --------------------------------------------------------------------------- the grid

@given(lo=st.floats(0.1, 3), n=st.integers(1, 40), step=st.floats(0.01, 1))
def test_a_range_holds_its_start_its_steps_and_its_end_when_the_steps_reach_it(lo, n, step):
    hi = lo + (n - 1) * step
    values = A.parse_values("--speed", f"{lo!r}:{hi!r}:{step!r}")
    assert len(values) == n
    assert values[0] == pytest.approx(lo) and values[-1] == pytest.approx(hi)


def test_chains_run_along_the_first_numeric_axis_in_increasing_order():
    axes = [A.Axis("gait.kind", ("walk", "run"), "--gait"), A.Axis("speed", (2.0, 1.0, 1.5), "--speed")]
    chains = A.chains(axes, A.grid(axes))
    assert [[p.values for p in c] for c in chains] == [
        [("walk", 1.0), ("walk", 1.5), ("walk", 2.0)], [("run", 1.0), ("run", 1.5), ("run", 2.0)]]
    assert len(A.chains(axes, A.grid(axes), continuation=False)) == 6
    one_speed = [A.Axis("speed", (1.5,), "--speed"), A.Axis("gait.step_length", (0.4, 0.6, 0.5), "--step-length")]
    assert [[p.values for p in c] for c in A.chains(one_speed, A.grid(one_speed))] == [
        [(1.5, 0.4), (1.5, 0.5), (1.5, 0.6)]]                 # along the axis of several values
    assert A.gait_of({"gait": {"step_length": 0.5, "step_period": 0.5}}, axes, A.Point(0, ("run", 2.0))) == (0.5, 0.25)


@pytest.mark.parametrize("argv, field", [
    (["--speed", "3:1:0.5"], "--speed: the range '3:1:0.5' has no points"),
    (["--speed", "1:2:0"], "give a positive step"),
    (["--speed", "0,1"], "--speed: must be positive"),
    (["--step-length", "-0.5"], "--step-length: must be positive"),
    (["--vary", "robot.torso.weight=1,2"], "robot.torso.weight is not a configuration key"),
    (["--vary", "cost.name=1,2"], "cost.name is not a numeric setting"),
    (["--vary", "robot.torso.mass=-5"], "robot.torso.mass"),
    (["--gait", "gallop"], "--gait: unknown value 'gallop'"),
    ([], "nothing to sweep"),
])
def test_bad_input_is_one_line_and_exit_code_2(tmp_path, capsys, argv, field):
    assert main(["sweep", "--out", str(tmp_path / "o"), *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and field in err and "Traceback" not in err
    assert not (tmp_path / "o").exists()


def test_an_unreachable_scheduler_is_one_line_within_seconds(tmp_path, capsys):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]           # closed again: nothing listens there
    t0 = time.monotonic()
    assert main(["sweep", "--out", str(tmp_path / "o"), "--speed", "1", "--scheduler",
                 f"tcp://127.0.0.1:{port}"]) == 2
    assert time.monotonic() - t0 < 15
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no Dask scheduler answered" in err
    assert not (tmp_path / "o").exists()


# --------------------------------------------------------------------------- continuation and retries

def _fake_attempt(fails: set):
    """P._attempt with the solver replaced: (point, start) in ``fails`` does not verify."""
    log = []

    def attempt(job, start, guess):
        log.append((job["id"], start))
        ok = (job["id"], start) not in fails
        return {"start": start, "ok": ok, "success": True, "iterations": 1, "solve_time_s": 0.0,
                "wall_time_s": 0.0, "summary": start, "row": {"point": job["id"], "ok": ok, "start": start},
                "files": {}, "raw": {"from": job["id"]}}
    return attempt, log


def test_a_failing_point_is_solved_again_from_its_other_neighbour_then_cold(monkeypatch):
    from gaitopt.sweep import schedule

    attempt, log = _fake_attempt({("p1", "warm-left"), ("p1", "warm-right"), ("p0", "cold")})
    monkeypatch.setattr(P, "_attempt", attempt)
    jobs = [{"id": f"p{i}"} for i in range(3)]

    class NoStore:
        rows: dict = {}

        def write(self, res):
            return True

        def write_tables(self):
            pass
    got = {}
    schedule.run(schedule.SerialClient(), [jobs], NoStore(), lambda res, w: got.setdefault(res["id"], res))
    assert [s for p, s in log if p == "p0"] == ["cold", "warm-right"]           # the chain's first: no left
    assert [s for p, s in log if p == "p1"] == ["warm-left", "warm-right", "cold"]
    assert [s for p, s in log if p == "p2"] == ["warm-left"]
    assert got["p0"]["row"]["start"] == "warm-right" and got["p1"]["row"]["start"] == "cold"
    assert got["p1"]["row"]["attempts"] == "warm-left; warm-right; cold"


# --------------------------------------------------------------------------- the store

def test_a_serial_sweep_writes_one_row_and_one_folder_per_point_and_resumes_without_solving(serial, capsys):
    rows = _by_point(serial)
    assert len(rows) == 8 and all(r["ok"] for r in rows.values())
    assert [r["point"] for r in _table_rows(serial)] == sorted(rows)
    import csv
    with open(serial / "points.csv", newline="") as fh:
        assert [r["point"] for r in csv.DictReader(fh)] == sorted(rows)
    for pid, r in rows.items():
        sol = json.loads((serial / r["folder"] / "solution.json").read_text())
        assert sol["status"] == r["status"]
        assert sol["costs"]["electrical"]["value"] == pytest.approx(r["cost.electrical"])
        assert r["step_period_s"] == pytest.approx(r["step_length_m"] / r["speed"])
        assert r["cot.electrical"] == pytest.approx(r["cost.electrical"] / (r["total_mass_kg"] * 9.81 * r["speed"]))
    # continuation: every point but a chain's first started from its solved left neighbour
    assert sorted(r["start"] for r in rows.values()) == ["cold"] * 2 + ["warm-left"] * 6
    before = {p: (serial / "points" / p / "row.json").stat().st_mtime_ns for p in rows}
    capsys.readouterr()
    assert main(["sweep", "--out", str(serial), *GRID]) == 0
    assert "8 done already, 0 to solve" in capsys.readouterr().err
    assert before == {p: (serial / "points" / p / "row.json").stat().st_mtime_ns for p in rows}


def test_another_configuration_is_refused_unless_restart(tmp_path, capsys):
    out = tmp_path / "o"
    spec = {"config": {"a": 1}, "axes": []}
    Store(out, spec)
    with pytest.raises(gaitopt.ConfigError, match="--restart.*config.a differs"):
        Store(out, {"config": {"a": 2}, "axes": []})
    Store(out, {"config": {"a": 2}, "axes": []}, restart=True)
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "notes.txt").write_text("mine")
    assert main(["sweep", "--out", str(tmp_path / "other"), "--speed", "1"]) == 2
    assert "holds no sweep" in capsys.readouterr().err
    assert (tmp_path / "other" / "notes.txt").read_text() == "mine"


def test_a_point_whose_writing_is_cut_short_is_not_finished(tmp_path, monkeypatch):
    out = tmp_path / "o"
    store = Store(out, {"config": {}, "axes": []})
    res = {"id": "p0000", "files": {"solution.json": "{}"}, "raw": None, "row": {"point": "p0000", "ok": True}}

    def cut(*a):
        raise OSError("disk full")
    monkeypatch.setattr(os, "rename", cut)
    with pytest.raises(OSError):
        store.write(res)
    monkeypatch.undo()
    again = Store(out, {"config": {}, "axes": []})
    assert again.rows == {} and not list((out / "points").iterdir())
    assert again.write(res) and not again.write(res)
    assert list(Store(out, {"config": {}, "axes": []}).rows) == ["p0000"]


def test_a_local_sweep_killed_mid_way_resumes_with_nothing_lost_duplicated_or_corrupt(tmp_path, serial):
    out = tmp_path / "k"
    proc = subprocess.Popen(_sweep_cmd(out, "-q"), env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and len(list((out / "points").glob("p*"))) < 3:
            assert proc.poll() is None, proc.stderr.read().decode()
            time.sleep(0.05)
        time.sleep(0.3)                     # somewhere inside the next point
        proc.send_signal(signal.SIGKILL)
        proc.wait(30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    done = _by_point(out)
    assert 3 <= len(done) < 8
    for r in _table_rows(out):              # the table: whole, and only finished points
        assert r["point"] in done
    assert subprocess.run(_sweep_cmd(out, "-q"), env=_env(), capture_output=True).returncode == 0
    after = _by_point(out)
    assert not list((out / "points").glob(".*"))
    _same(after, _by_point(serial))
    for pid in done:                        # the finished points were not solved again
        assert after[pid]["wall_time_s"] == done[pid]["wall_time_s"]
    assert len(_table_rows(out)) == 8


# --------------------------------------------------------------------------- Dask

def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_a_sweep_on_a_dask_cluster_survives_a_lost_worker_and_equals_the_serial_sweep(tmp_path, serial):
    dask = str(Path(sys.executable).parent / "dask")
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    procs = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--dashboard-address", ":0", "--no-show"], env=_env(), cwd=tmp_path,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        for i in range(2):
            procs.append(subprocess.Popen([dask, "worker", address, "--nthreads", "1", "--no-nanny",
                                           "--name", f"w{i}", "--no-dashboard"], env=_env(), cwd=tmp_path,
                                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        out = tmp_path / "d"
        sweep = subprocess.Popen(_sweep_cmd(out, "--scheduler", address), env=_env(), stdout=subprocess.PIPE,
                                 stderr=subprocess.STDOUT)
        deadline = time.monotonic() + 180
        while time.monotonic() < deadline and len(list((out / "points").glob("p*"))) < 2:
            assert sweep.poll() is None, sweep.stdout.read().decode()
            time.sleep(0.05)
        procs[1].send_signal(signal.SIGKILL)        # a worker lost mid-way, its task and results with it
        text = sweep.communicate(timeout=300)[0].decode()
        assert sweep.returncode == 0, text
        assert procs[1].wait(10) == -signal.SIGKILL
        _same(_by_point(out), _by_point(serial))
        assert [r["point"] for r in _table_rows(out)] == sorted(_by_point(serial))
    finally:
        for p in procs:
            if p.poll() is None:
                p.terminate()
        for p in procs:
            try:
                p.wait(20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


def test_a_local_dask_cluster_gives_the_serial_result_and_leaves_no_process(tmp_path, serial):
    import psutil

    def children() -> set:
        """This process's children but multiprocessing's resource tracker (it lives as long as the
        interpreter that started it and holds no work)."""
        return {p.pid for p in psutil.Process().children(recursive=True)
                if "resource_tracker" not in " ".join(p.cmdline())}
    before = children()
    out = tmp_path / "w"
    assert main(["sweep", "--out", str(out), "-q", "--workers", "2", *GRID]) == 0
    _same(_by_point(out), _by_point(serial))
    assert not children() - before          # the cluster's worker processes ended with the sweep


# --------------------------------------------------------------------------- sweep-plot

def test_the_crossover_is_where_run_falls_to_walk_between_common_speeds():
    from gaitopt.views.sweep_plots import crossover

    walk = [(1.0, 1.0), (2.0, 2.0), (3.0, 3.0)]
    assert crossover(walk, [(1.0, 2.0), (2.0, 2.5), (3.0, 2.0)]) == pytest.approx(2 + 0.5 / 1.5)
    assert crossover(walk, [(1.0, 2.0), (3.0, 4.0)]) is None          # run dearer everywhere
    assert crossover(walk, [(1.5, 0.1)]) is None                      # no speed in common
    # a speed computed as S/T (an optimal stride's) is the same speed to a rounding error
    off = [(x * (1 + 2e-16), y) for x, y in [(1.0, 2.0), (2.0, 2.5), (3.0, 2.0)]]
    assert crossover(walk, off) == pytest.approx(2 + 0.5 / 1.5)


def test_sweep_plot_draws_each_cost_and_each_joints_envelope(serial, tmp_path, capsys):
    assert main(["sweep-plot", str(serial), "--out", str(tmp_path)]) == 0
    names = {p.name for p in tmp_path.iterdir()}
    joints = {k.split(".")[0] for k in _by_point(serial)["p0000"] if k.endswith(".peak_torque_Nm")}
    assert names == {"sweep_cost_electrical.png"} | {f"sweep_envelope_{j}.png" for j in joints}
    assert main(["sweep-plot", str(tmp_path)]) == 2
    assert "holds no sweep" in capsys.readouterr().err


# --------------------------------------------------------------------------- signals

def _wait_for_points(proc, out, n, timeout=120):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and len(list((out / "points").glob("p*"))) < n:
        assert proc.poll() is None, proc.stderr.read().decode() if proc.stderr else proc.returncode
        time.sleep(0.05)


@pytest.mark.parametrize("workers", [(), ("--workers", "2")], ids=["serial", "local-cluster"])
def test_sigterm_stops_a_sweep_with_exit_code_143_its_points_kept_and_no_process_left(tmp_path, workers):
    import psutil

    out = tmp_path / "t"
    proc = subprocess.Popen(_sweep_cmd(out, "-q", *workers), env=_env(), stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE)
    try:
        _wait_for_points(proc, out, 2)
        kids = psutil.Process(proc.pid).children(recursive=True)
        time.sleep(0.2)
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(60) == 143
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    gone, alive = psutil.wait_procs(kids, timeout=15)
    assert not alive                          # the local cluster's processes ended with the sweep
    done = _by_point(out)
    assert 2 <= len(done) < 8 and all(r["ok"] for r in done.values())
    assert {r["point"] for r in _table_rows(out)} == set(done)


def test_a_point_whose_solve_raises_is_recorded_as_an_error_and_the_sweep_goes_on(tmp_path, monkeypatch, capsys):
    real = gaitopt.Solver.solve

    def solve(self, step_length=None, step_period=None, **kw):
        if abs(step_length / step_period - 1.0) < 1e-9:
            raise RuntimeError("casadi said no")
        return real(self, step_length, step_period, **kw)
    monkeypatch.setattr(gaitopt.Solver, "solve", solve)
    out = tmp_path / "e"
    assert main(["sweep", "--out", str(out), "-q", "--speed", "0.8,1.0,1.2", *COARSE]) == 1
    rows = _by_point(out)
    bad = rows["p0001"]
    assert bad["status"] == "error" and not bad["ok"] and "casadi said no" in bad["message"]
    assert bad["attempts"].count("error") == 3            # warm from the left, from the right, cold
    assert rows["p0000"]["ok"] and rows["p0002"]["ok"] and rows["p0002"]["start"] == "warm-left"
    assert "p0001 error" in capsys.readouterr().err
    assert main(["sweep-plot", str(out), "--out", str(tmp_path / "fig")]) == 0


def test_a_cold_attempt_over_its_budget_is_recorded_over_budget_not_solved_on(tmp_path, capsys):
    out = tmp_path / "b"
    assert main(["sweep", "--out", str(out), "-q", "--speed", "1.0", "--cold-budget", "5", *COARSE]) == 1
    row = _by_point(out)["p0000"]
    assert row["status"] == "over-budget" and not row["converged"] and not row["ok"]
    assert row["start"] == "cold" and row["iterations"] <= 3 * 6      # each start's solve stopped at 5
    assert "p0000 over-budget" in capsys.readouterr().err
    assert (out / "points" / "p0000" / "solution.json").is_file()     # what it had, written
    with pytest.raises(SystemExit) as stop:
        main(["sweep", "--out", str(tmp_path / "c"), "--speed", "1.0", "--cold-budget", "0"])
    assert stop.value.code == 2 and "--cold-budget must be between 1 and" in capsys.readouterr().err
