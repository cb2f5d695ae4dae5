"""Sweeps: points per second of a 20-point speed sweep of the default robot with 1 and 2 workers,
with and without continuation, against one default solve; the walk/run cost of transport of the
default robot from 0.3 to 3 m/s and its crossover speed against the Froude number at which humans
switch (about 0.5).

    .venv/bin/python bench/run.py --only sweep [--quick]
"""
from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from common import ROOT, log, table

TIMED = False
TITLE = "Sweeps"
ABOUT = """
`gaitopt sweep` of the default robot (electrical cost, step length 0.5 m, T = S / v) as a user runs
it, in a new process each (imports, the local Dask cluster's start and close, every solve,
verification and writing), against one default `gaitopt.solve` in a warm process (the NLP built and
compiled by an untimed solve first: the cheapest a solve gets). "1 worker" without `--workers` is the
sweep in its own process; "2 workers" is `--workers 2` (a local cluster of two processes). Without
continuation every point is solved cold (`--no-continuation`). Then the walk/run sweep of the
default robot from 0.3 to 3 m/s (`--gait walk,run`, two workers), its figure written by
`gaitopt sweep-plot`, and the speed above which running costs less than walking beside the speed
of Froude number v²/(g l) = 0.5 (l = 0.6 m, the leg).
""".strip()
QUICK = "6-point speed sweeps, the walk/run sweep at 0.5, 1.5 and 2.5 m/s"
GAITOPT = [sys.executable, "-c", "import sys; from gaitopt.cli import main; sys.exit(main())"]


def _sweep(out: Path, *args) -> tuple[float, list[dict], int]:
    t0 = time.perf_counter()
    rc = subprocess.run([*GAITOPT, "sweep", "--out", str(out), "-q", *args], cwd=ROOT).returncode
    wall = time.perf_counter() - t0
    rows = [json.loads(p.read_text()) for p in sorted((out / "points").glob("p*/row.json"))]
    return wall, rows, rc


def _one_solve() -> tuple[float, object]:
    import gaitopt

    gaitopt.solve()                     # builds and compiles: untimed
    t0 = time.perf_counter()
    sol = gaitopt.solve()
    return time.perf_counter() - t0, sol


def run(repeats: int = 1, quick: bool = False) -> str:
    speeds = "0.5:1.0:0.1" if quick else "0.5:2.4:0.1"
    n = 6 if quick else 20
    one, sol = _one_solve()
    log(f"one default solve: {one:.2f} s ({sol.status}, {sol.iterations} iterations)")
    rows = []
    tmp = Path(tempfile.mkdtemp(prefix="gaitopt-bench-sweep-"))
    try:
        for workers in (1, 2):
            for cont in (True, False):
                extra = (["--workers", "2"] if workers == 2 else []) + ([] if cont else ["--no-continuation"])
                out = tmp / f"w{workers}{'c' if cont else 'n'}"
                wall, pts, rc = _sweep(out, "--speed", speeds, *extra)
                ok = sum(r["ok"] for r in pts)
                its = sum(r["iterations"] for r in pts)
                log(f"{workers} worker(s), continuation {cont}: {wall:.1f} s, {ok}/{len(pts)} ok, {its} iterations")
                rows.append([f"{workers}", "yes" if cont else "no", f"{len(pts)}", f"{ok}", f"{its}", f"{wall:.1f}",
                             f"{len(pts) / wall:.3f}", f"{wall / one:.1f}",
                             "yes" if wall <= n * one else "**no**"])
        cot_speeds = "0.5,1.5,2.5" if quick else "0.3:3.0:0.3"
        out = tmp / "walkrun"
        wall, pts, rc = _sweep(out, "--speed", cot_speeds, "--gait", "walk,run", "--workers", "2")
        fig_dir = ROOT / "docs" / "figures"
        subprocess.run([*GAITOPT, "sweep-plot", str(out), "--out", str(tmp / "plots"), "--dpi", "90"], cwd=ROOT,
                       check=True, stdout=subprocess.DEVNULL)
        if not quick:
            shutil.copy(tmp / "plots" / "sweep_cost_electrical.png", fig_dir / "sweep_walk_run_cot.png")
        sys.path.insert(0, str(ROOT / "src"))
        from gaitopt.views.sweep_plots import crossover
        walk = [(r["speed_m_s"], r["cot.electrical"]) for r in pts if r["gait"] == "walk" and r["ok"]]
        run_ = [(r["speed_m_s"], r["cot.electrical"]) for r in pts if r["gait"] == "run" and r["ok"]]
        v = crossover(walk, run_)
        froude_v = math.sqrt(0.5 * 9.81 * 0.6)
        cot_rows = []
        by = {(r["gait"], round(r["speed_m_s"], 6)): r for r in pts}
        for s in sorted({round(r["speed_m_s"], 6) for r in pts}):
            cells = [f"{s:g}"]
            for g in ("walk", "run"):
                r = by.get((g, s))
                cells.append("—" if r is None else f"{r['cot.electrical']:.3g}{'' if r['ok'] else ' *'}")
            cells.append(f"{s * s / (9.81 * 0.6):.2f}")
            cot_rows.append(cells)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    lines = [f"One default solve (`gaitopt.solve()`, warm process): {one:.2f} s ({sol.status}, {sol.iterations} "
             f"iterations). A {n}-point speed sweep, `--speed {speeds}`:", ""]
    lines += table(["workers", "continuation", "points", "converged and verified", "iterations", "wall [s]",
                    "points/s", "× one solve", f"≤ {n} × one solve"], rows)
    lines += ["", f"Walk and run, `--speed {cot_speeds} --gait walk,run --workers 2` ({wall:.0f} s): electrical cost "
              "of transport P/(m g v) (* not converged or not verified: left out of the crossover):", ""]
    lines += table(["v [m/s]", "walk", "run", "Froude v²/(g l)"], cot_rows)
    lines += ["", (f"Running is cheaper than walking above **{v:.3g} m/s** (Froude number {v * v / (9.81 * 0.6):.2f}); "
                   if v is not None else "Walk and run do not cross among the verified points; ")
              + f"humans switch at a Froude number of about 0.5, {froude_v:.2f} m/s for this leg."]
    if not quick:
        lines += ["", "![walk and run: cost of transport and mean power](figures/sweep_walk_run_cot.png)"]
    return "\n".join(lines)
