"""Sweeps: points per second of a 20-point speed sweep of the default robot with 1 and 2 workers,
with and without continuation, against one default solve, in wall and CPU time (one BLAS/OpenMP
thread per process, so that CPU time measures the work on a shared machine).  The walk/run
crossover is bench/walk_run.py.

    .venv/bin/python bench/run.py --only sweep [--repeats N] [--quick]
"""
from __future__ import annotations

import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from common import ROOT, log, table

TIMED = True
TITLE = "Sweeps"
ABOUT = """
`gaitopt sweep` of the default robot (electrical cost, step length 0.5 m, T = S / v) as a user runs
it, in a new process each (imports, the local Dask cluster's start and close, every solve,
verification and writing), against one default `gaitopt.solve` in a warm process (a new process
that solves once untimed, building and compiling the NLP, then times the next solves: the cheapest
a solve gets). Every process runs with `OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1`; CPU time is
user + system time of the process and its children (the Dask workers), the figure that does not
depend on what else the machine runs; wall time is beside it with the machine's load average.
"1 worker" without `--workers` is the sweep in its own process; "2 workers" is `--workers 2` (a
local cluster of two processes). Without continuation every point is solved cold
(`--no-continuation`). The one solve and the 1-worker sweep with continuation (the target: at most
20 × one solve) are medians of the timed runs; the other rows are one run each. A speed sweep
with continuation is one chain: its points run one after another, and a second worker adds its
own start, NLP build and Dask's traffic (CPU time) without shortening the chain.
""".strip()
QUICK = "6-point speed sweeps"
GAITOPT = [sys.executable, "-c", "import sys; from gaitopt.cli import main; sys.exit(main())"]
THREADS = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
ONE_SOLVE = """
import json, sys, time, gaitopt
gaitopt.solve()
out = []
for _ in range(int(sys.argv[1])):
    w, c = time.perf_counter(), time.process_time()
    sol = gaitopt.solve()
    out.append({"wall": time.perf_counter() - w, "cpu": time.process_time() - c, "status": sol.status,
                "iterations": sol.iterations, "ok": sol.ok})
print(json.dumps(out))
"""


def env() -> dict:
    return dict(os.environ, **THREADS, PYTHONPATH=str(ROOT / "src") + os.pathsep + os.environ.get("PYTHONPATH", ""))


def children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def load() -> str:
    return "/".join(f"{x:.1f}" for x in os.getloadavg())


def sweep(out: Path, *args) -> tuple[float, float, list[dict], int]:
    """(wall s, CPU s, rows, exit code) of one `gaitopt sweep` in a new process."""
    c0, t0 = children_cpu(), time.perf_counter()
    rc = subprocess.run([*GAITOPT, "sweep", "--out", str(out), "-q", *args], cwd=ROOT, env=env()).returncode
    wall, cpu = time.perf_counter() - t0, children_cpu() - c0
    rows = [json.loads(p.read_text()) for p in sorted((out / "points").glob("p*/row.json"))]
    return wall, cpu, rows, rc


def one_solve(repeats: int) -> list[dict]:
    """The timed default solves of one warm process (one untimed solve first)."""
    res = subprocess.run([sys.executable, "-c", ONE_SOLVE, str(repeats)], cwd=ROOT, env=env(), check=True,
                         capture_output=True, text=True)
    return json.loads(res.stdout.strip().splitlines()[-1])


def run(repeats: int = 1, quick: bool = False) -> str:
    speeds = "0.5:1.0:0.1" if quick else "0.5:2.4:0.1"
    n = 6 if quick else 20
    load0 = load()
    solves = one_solve(max(repeats, 3))             # cheap: at least three for its median
    one_wall = statistics.median(r["wall"] for r in solves)
    one_cpu = statistics.median(r["cpu"] for r in solves)
    first = solves[0]
    log(f"one default solve: {one_wall:.2f} s wall, {one_cpu:.2f} s CPU ({first['status']}, "
        f"{first['iterations']} iterations; load {load0})")
    rows, loads = [], [load0]
    tmp = Path(tempfile.mkdtemp(prefix="gaitopt-bench-sweep-"))
    try:
        for workers in (1, 2):
            for cont in (True, False):
                extra = (["--workers", "2"] if workers == 2 else []) + ([] if cont else ["--no-continuation"])
                runs = []
                for k in range(repeats if (workers, cont) == (1, True) else 1):
                    out = tmp / f"w{workers}{'c' if cont else 'n'}{k}"
                    runs.append(sweep(out, "--speed", speeds, *extra))
                    loads.append(load())
                    shutil.rmtree(out, ignore_errors=True)
                wall = statistics.median(r[0] for r in runs)
                cpu = statistics.median(r[1] for r in runs)
                pts = runs[0][2]
                ok = sum(r["ok"] for r in pts)
                its = sum(r["iterations"] for r in pts)
                log(f"{workers} worker(s), continuation {cont}: {wall:.1f} s wall, {cpu:.1f} s CPU, "
                    f"{ok}/{len(pts)} ok, {its} iterations (load {loads[-1]})")
                rows.append([f"{workers}", "yes" if cont else "no", f"{len(runs)}", f"{len(pts)}", f"{ok}", f"{its}",
                             f"{wall:.1f}", f"{len(pts) / wall:.3f}", f"{wall / one_wall:.1f}", f"{cpu:.1f}",
                             f"{cpu / one_cpu:.1f}", "yes" if cpu <= n * one_cpu else "**no**"])
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    lines = [f"One default solve (`gaitopt.solve()`, warm process, median of {len(solves)}): {one_wall:.2f} s wall, "
             f"{one_cpu:.2f} s CPU ({first['status']}, {first['iterations']} iterations). A {n}-point speed sweep, "
             f"`--speed {speeds}`:", ""]
    lines += table(["workers", "continuation", "runs", "points", "converged and verified", "iterations", "wall [s]",
                    "points/s (wall)", "× one solve (wall)", "CPU [s]", "× one solve (CPU)",
                    f"≤ {n} × one solve (CPU)"], rows)
    lines += ["", f"Load average (1/5/15 min) of the 2-core machine, before and after each run: {', '.join(loads)}."]
    return "\n".join(lines)
