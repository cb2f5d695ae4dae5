"""Walk or run: the electrical cost of transport of the default robot walking and running from 0.3
to 3 m/s, each at its optimal stride (S and T solved at each speed), the speed above which running
costs less than walking, and its Froude number against the about 0.5 at which humans switch.

    .venv/bin/python bench/run.py --only walkrun [--quick]
"""
from __future__ import annotations

import math
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from common import ROOT, log, table
from sweep import GAITOPT, env, load, sweep

TIMED = False
TITLE = "Walk or run"
ABOUT = """
`gaitopt sweep --gait walk,run --stride optimal` of the default robot (electrical cost): at each
speed v both gaits choose their step period T within `gait.step_period_min`–`step_period_max`
(0.2–1.5 s) and S = v T, so that neither is held to a stride that suits the other (with a fixed
S = 0.5 m and T = S / v, walking at 0.3 m/s takes 1.7 s steps and at 2 m/s 0.25 s ones). Its
figure is written by `gaitopt sweep-plot`; the crossover is where running's cost of transport
falls below walking's (linear between neighbouring speeds, verified points only), beside the speed
of Froude number v²/(g l) = 0.5 (l = 0.6 m, the leg).
""".strip()
QUICK = "0.5, 1.5 and 2.5 m/s"


def run(repeats: int = 1, quick: bool = False) -> str:
    speeds = "0.5,1.5,2.5" if quick else "0.3:3.0:0.3"
    tmp = Path(tempfile.mkdtemp(prefix="gaitopt-bench-walkrun-"))
    load0 = load()
    try:
        out = tmp / "walkrun"
        wall, cpu, pts, rc = sweep(out, "--speed", speeds, "--gait", "walk,run", "--stride", "optimal",
                                   "--workers", "2")
        log(f"walk/run sweep: {wall:.0f} s wall, {cpu:.0f} s CPU, {sum(r['ok'] for r in pts)}/{len(pts)} ok")
        subprocess.run([*GAITOPT, "sweep-plot", str(out), "--out", str(tmp / "plots"), "--dpi", "90"], cwd=ROOT,
                       check=True, stdout=subprocess.DEVNULL, env=env())
        if not quick:
            shutil.copy(tmp / "plots" / "sweep_cost_electrical.png",
                        ROOT / "docs" / "figures" / "sweep_walk_run_cot.png")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return report(pts, f"`--speed {speeds} --gait walk,run --stride optimal --workers 2`: {wall:.0f} s wall, "
                       f"{cpu:.0f} s CPU (load average {load0} before, {load()} after).", figure=not quick)


def failures(pts: list[dict]) -> list[str]:
    """Lines naming the points that did not converge and verify (their status and attempts), and the
    limits that bind at the fastest verified point of each gait that has such points."""
    out = []
    for g in ("walk", "run"):
        bad = sorted((r for r in pts if r["gait"] == g and not r["ok"]), key=lambda r: r["speed_m_s"])
        if not bad:
            continue
        good = [r for r in pts if r["gait"] == g and r["ok"] and r["speed_m_s"] < bad[0]["speed_m_s"]]
        each = [f"{r['speed_m_s']:g} m/s ({r['status']}, {r['iterations']} iterations: {r['attempts']})"
                for r in bad]
        out += ["", f"{g.capitalize()} not solved at " + ", ".join(each) + "."]
        if good:
            last = max(good, key=lambda r: r["speed_m_s"])
            out.append(f"At {last['speed_m_s']:g} m/s, the fastest verified {g}, the limits that bind: "
                       f"{last.get('binding_limits') or 'none'}.")
    return out


def report(pts: list[dict], head: str, figure: bool = True) -> str:
    """The section's table, crossover and figure link from the sweep's rows ``pts``."""
    sys.path.insert(0, str(ROOT / "src"))
    from gaitopt.views.sweep_plots import crossover

    walk = [(r["speed_m_s"], r["cot.electrical"]) for r in pts if r["gait"] == "walk" and r["ok"]]
    run_ = [(r["speed_m_s"], r["cot.electrical"]) for r in pts if r["gait"] == "run" and r["ok"]]
    v = crossover(walk, run_)
    froude_v = math.sqrt(0.5 * 9.81 * 0.6)
    by = {(r["gait"], round(r["speed_m_s"], 6)): r for r in pts}
    rows = []
    for s in sorted({round(r["speed_m_s"], 6) for r in pts}):
        cells = [f"{s:g}"]
        for g in ("walk", "run"):
            r = by.get((g, s))
            cells += (["—", "—"] if r is None else
                      [f"{r['cot.electrical']:.3g}{'' if r['ok'] else ' *'}",
                       f"{r['step_period_s']:.3g}{' (bound)' if r.get('step_period_at_bound') else ''}"])
        cells.append(f"{s * s / (9.81 * 0.6):.2f}")
        rows.append(cells)
    lines = [f"{head} Electrical cost of transport P/(m g v) and the "
             "solved step period (* not converged or not verified: left out of the crossover; (bound): T at "
             "gait.step_period_min or max):", ""]
    lines += table(["v [m/s]", "walk CoT", "walk T [s]", "run CoT", "run T [s]", "Froude v²/(g l)"], rows)
    lines += failures(pts)
    lines += ["", (f"Running is cheaper than walking above **{v:.3g} m/s** (Froude number {v * v / (9.81 * 0.6):.2f}); "
                   if v is not None else "Walk and run do not cross among the verified points; ")
              + f"humans switch at a Froude number of about 0.5, {froude_v:.2f} m/s for this leg."]
    if figure:
        lines += ["", "![walk and run at their optimal strides: cost of transport and mean power]"
                      "(figures/sweep_walk_run_cot.png)"]
    return "\n".join(lines)
