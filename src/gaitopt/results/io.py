"""Output files: robot.urdf, trajectory.csv, solution.json (and reading them back).

trajectory.csv columns: ``t, phase, stance_foot`` (the pinned frame, empty in
flight), ``base_*`` for each base coordinate (planar: x, z, pitch),
``v_base_*, a_base_*``, then per actuated joint NAME (URDF order) ``q_NAME,
v_NAME, a_NAME, tau_NAME, power_NAME``, then ``grf_x, grf_z`` (ground force on
the stance foot, world frame, zero in flight).  Both ends of each phase are
rows; the last row is the state just before landing.
"""
from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from .solution import Solution, solution_dict

def csv_header(joints, base=("x", "z", "pitch")) -> list[str]:
    cols = ["t", "phase", "stance_foot"]
    cols += [f"base_{b}" for b in base] + [f"v_base_{b}" for b in base] + [f"a_base_{b}" for b in base]
    for j in joints:
        cols += [f"q_{j}", f"v_{j}", f"a_{j}", f"tau_{j}", f"power_{j}"]
    return cols + ["grf_x", "grf_z"]


def trajectory_rows(sol: Solution):
    s = sol.samples
    n = len(s["t"])
    nb = len(sol.base)
    pinned = {p["name"]: ",".join(p["contacts"]) for p in sol.phases}
    for k in range(n):
        phase = str(s["phase"][k])
        row = [f"{s['t'][k]:.10g}", phase, pinned.get(phase, "")]
        row += [f"{s[key][i, k]:.10g}" for key in ("q", "v", "a") for i in range(nb)]
        for i in range(len(sol.joints)):
            q, v, a, u = (s["q"][nb + i, k], s["v"][nb + i, k], s["a"][nb + i, k], s["tau"][i, k])
            row += [f"{q:.10g}", f"{v:.10g}", f"{a:.10g}", f"{u:.10g}", f"{u * v:.10g}"]
        f = s["f"][:, k] if pinned.get(phase) else np.zeros(2)
        row += [f"{f[0]:.10g}", f"{f[1]:.10g}"]
        yield row


def _json_default(o):
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, tuple):
        return list(o)
    raise TypeError(type(o))


def _finite(o):
    """JSON has no NaN/inf: write them as strings so the file stays valid JSON."""
    if isinstance(o, float) and not np.isfinite(o):
        return str(o)
    if isinstance(o, dict):
        return {k: _finite(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_finite(v) for v in o]
    return o


def write_outputs(sol: Solution, out_dir: str | Path) -> dict[str, Path]:
    d = Path(out_dir)
    d.mkdir(parents=True, exist_ok=True)
    paths = {"urdf": d / "robot.urdf", "trajectory": d / "trajectory.csv", "solution": d / "solution.json"}
    paths["urdf"].write_text(sol.urdf)
    with open(paths["trajectory"], "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(csv_header(sol.joints, sol.base))
        w.writerows(trajectory_rows(sol))
    paths["solution"].write_text(json.dumps(_finite(solution_dict(sol)), indent=2, default=_json_default))
    return paths


def read_trajectory(path: str | Path) -> dict[str, np.ndarray]:
    """trajectory.csv as a dict of columns (numbers as float arrays)."""
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    header, body = rows[0], rows[1:]
    out = {}
    for i, name in enumerate(header):
        col = [r[i] for r in body]
        out[name] = np.array(col) if name in ("phase", "stance_foot") else np.array(col, dtype=float)
    return out


def read_solution(path: str | Path) -> dict:
    return json.loads(Path(path).read_text())
