"""Output files: robot.urdf, trajectory.csv, solution.json (and reading them back).

trajectory.csv columns: ``t, phase, stance_foot`` (the pinned frames, comma-separated, empty in
flight), ``base_*`` for each base coordinate (planar: x, z, pitch),
``v_base_*, a_base_*``, then per actuated joint NAME (URDF order) ``q_NAME,
v_NAME, a_NAME, tau_NAME, power_NAME``, then ``grf_x, grf_z`` (ground force on
the robot, world frame, summed over the pinned feet, zero in flight) and, for a gait with a
phase of several contacts (double support), per contact FOOT ``grf_x_FOOT, grf_z_FOOT`` (that
foot's, zero where it is free).  With flat feet (``robot.sole``) per contact FOOT
``grf_x_FOOT, grf_z_heel_FOOT, grf_z_toe_FOOT`` (its tangential force at the heel and its normal
forces at the heel and the toe) and ``cop_x_FOOT``, its centre of pressure's world x (empty, NaN,
where it bears less than 1 mN), for every gait.  Both ends of each phase are rows; the last row is the state
just before landing.

A 3-D result (base x, y, z, roll, pitch, yaw: models/floating.py) has the same columns with
``base_y, base_roll, base_yaw`` (and their rates and accelerations) among the base's, the
ground force ``grf_x, grf_y, grf_z`` (and per contact ``grf_x_FOOT, grf_y_FOOT, grf_z_FOOT``),
and last the base orientation as a unit quaternion ``base_qw, base_qx, base_qy, base_qz`` (of
R = R_z(yaw) R_y(pitch) R_x(roll), qw ≥ 0).  With 3-D flat feet (``robot.sole`` with the floating
base) per contact FOOT its wrench at its sole point (models/floating.py), world axes:
``grf_x_FOOT, grf_y_FOOT, grf_z_FOOT`` (N) and ``grm_x_FOOT, grm_y_FOOT, grm_z_FOOT`` (N m, the
moment about the sole point), then ``cop_x_FOOT, cop_y_FOOT``, its centre of pressure's world x
and y (NaN where it bears less than 1 mN).
"""
from __future__ import annotations

import csv
import json
import os
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from .schema import check_solution
from .outdir import RESULT_FILES, check_out_dir, replace_dir, target_dir
from .solution import Solution, solution_dict

QUATERNION = ("base_qw", "base_qx", "base_qy", "base_qz")


def _three_d(base) -> bool:
    return "roll" in tuple(base)


def csv_header(joints, base=("x", "z", "pitch"), feet=(), flat: bool = False) -> list[str]:
    """The columns of trajectory.csv; ``feet``: the contacts with columns of their own
    (:func:`split_feet`); ``flat``: they are flat feet (heel and toe rows, the centre of pressure)."""
    cols = ["t", "phase", "stance_foot"]
    cols += [f"base_{b}" for b in base] + [f"v_base_{b}" for b in base] + [f"a_base_{b}" for b in base]
    for j in joints:
        cols += [f"q_{j}", f"v_{j}", f"a_{j}", f"tau_{j}", f"power_{j}"]
    three_d = _three_d(base)
    axes = ("x", "y", "z") if three_d else ("x", "z")
    rows = [f"grf_{k}" for k in axes]
    if flat:                                        # a flat foot's rows: in 3-D a wrench
        rows = rows + ["grm_x", "grm_y", "grm_z"] if three_d else ["grf_x", "grf_z_heel", "grf_z_toe"]
    cops = ("x", "y") if three_d else ("x",)
    cols += [f"grf_{k}" for k in axes] + [f"{r}_{foot}" for foot in feet for r in rows]
    cols += [f"cop_{a}_{foot}" for foot in feet for a in cops] if flat else []
    return cols + list(QUATERNION) if _three_d(base) else cols


def split_feet(sol: Solution) -> tuple[str, ...]:
    """The contacts whose forces trajectory.csv holds apart: all of them where a phase pins
    several or the feet are flat, none otherwise (the total is the one foot's)."""
    several = any(len(p["contacts"]) > 1 for p in sol.phases)
    return tuple(sol.contacts) if several or flat_feet(sol) else ()


def flat_feet(sol: Solution) -> bool:
    """Whether the solution's robot has flat feet (``robot.sole``)."""
    return sol.config.robot.sole.flat


def quaternion(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """(w, x, y, z) of R = R_z(yaw) R_y(pitch) R_x(roll), w ≥ 0."""
    cr, sr = np.cos(roll / 2), np.sin(roll / 2)
    cp, sp = np.cos(pitch / 2), np.sin(pitch / 2)
    cy, sy = np.cos(yaw / 2), np.sin(yaw / 2)
    q = np.array([cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
                  cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy])
    return q if q[0] >= 0 else -q


def trajectory_rows(sol: Solution):
    s = sol.samples
    n = len(s["t"])
    nb = len(sol.base)
    pinned = {p["name"]: ",".join(p["contacts"]) for p in sol.phases}
    feet = split_feet(sol)
    for k in range(n):
        phase = str(s["phase"][k])
        row = [f"{s['t'][k]:.10g}", phase, pinned.get(phase, "")]
        row += [f"{s[key][i, k]:.10g}" for key in ("q", "v", "a") for i in range(nb)]
        for i in range(len(sol.joints)):
            q, v, a, u = (s["q"][nb + i, k], s["v"][nb + i, k], s["a"][nb + i, k], s["tau"][i, k])
            row += [f"{q:.10g}", f"{v:.10g}", f"{a:.10g}", f"{u:.10g}", f"{u * v:.10g}"]
        f = s["f"][:, k] if pinned.get(phase) else np.zeros(s["f"].shape[0])
        row += [f"{x:.10g}" for x in f]
        if feet:
            row += [f"{x:.10g}" for x in s["f_contacts"][:, k]]
        if feet and "cop_x" in s:
            row += [f"{x:.10g}" for x in s["cop_x"][:, k]]
        if _three_d(sol.base):
            i = {b: j for j, b in enumerate(sol.base)}
            row += [f"{x:.10g}" for x in quaternion(*(s["q"][i[b], k] for b in ("roll", "pitch", "yaw")))]
        yield row


def _json_default(o):
    if isinstance(o, Mapping):
        return dict(o)
    if isinstance(o, (np.floating, np.integer, np.bool_)):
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
    if isinstance(o, Mapping):
        return {k: _finite(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_finite(v) for v in o]
    return o


def json_text(obj) -> str:
    """``obj`` as JSON text: numpy scalars and arrays as numbers and lists, NaN/inf as strings."""
    return json.dumps(_finite(obj), indent=2, default=_json_default)


def _write_files(sol: Solution, d: Path) -> list[str]:
    (d / "robot.urdf").write_text(sol.urdf, encoding="utf-8")
    with open(d / "trajectory.csv", "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(csv_header(sol.joints, sol.base, split_feet(sol), flat_feet(sol)))
        w.writerows(trajectory_rows(sol))
    (d / "solution.json").write_text(json_text(solution_dict(sol)), encoding="utf-8")
    return list(RESULT_FILES)


def write_outputs(sol: Solution, out_dir: str | Path, *, keep_failed: bool = False) -> dict[str, Path]:
    """Write robot.urdf, trajectory.csv, solution.json (and manifest.json) as one unit.

    The directory is replaced whole (see results/outdir.py): a reader sees the
    old result or the new one, never a mixture.  A solution that is not ``ok``
    goes to ``OUT.failed`` when ``OUT`` holds a verified result (unless
    ``keep_failed``).  Returns the paths written; their directory says where."""
    if not isinstance(sol, Solution):
        raise TypeError(f"sol: expected a gaitopt.Solution; got {type(sol).__name__}")
    if not isinstance(out_dir, (str, os.PathLike)) or out_dir == "":
        raise TypeError(f"out_dir: expected a folder path (str or os.PathLike); got {type(out_dir).__name__} "
                        f"{out_dir!r:.80}")
    d = check_out_dir(out_dir)
    d = replace_dir(target_dir(d, sol.ok, keep_failed), lambda stage: _write_files(sol, stage))
    return {"urdf": d / "robot.urdf", "trajectory": d / "trajectory.csv", "solution": d / "solution.json"}


MAX_READ_BYTES = 200_000_000   # a trajectory.csv of the finest mesh is a few MB
TEXT_COLUMNS = ("phase", "stance_foot")


def _read_text(path: Path) -> str:
    try:
        size = path.stat().st_size
        if size > MAX_READ_BYTES:
            raise ValueError(f"larger than {MAX_READ_BYTES // 1_000_000} MB")
        return path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ValueError(f"not UTF-8 text (offset {exc.start})") from None


def read_trajectory(path: str | Path) -> dict[str, np.ndarray]:
    """trajectory.csv as a dict of columns (numbers as float arrays).

    Raises ValueError naming the row or column for a file that is not a
    complete table of numbers (a truncated last row, a stray word)."""
    rows = list(csv.reader(_read_text(Path(path)).splitlines()))
    if not rows or not rows[0]:
        raise ValueError("empty file")
    header, body = rows[0], rows[1:]
    if len(set(header)) != len(header) or any(not h for h in header):
        raise ValueError("the header repeats a column or has an empty name")
    for i, r in enumerate(body):
        if len(r) != len(header):
            raise ValueError(f"row {i + 2} has {len(r)} fields, the header {len(header)} (file cut short?)")
    out = {}
    for i, name in enumerate(header):
        col = [r[i] for r in body]
        if name in TEXT_COLUMNS:
            out[name] = np.array(col, dtype=str)
            continue
        try:
            out[name] = np.array(col, dtype=float)
        except ValueError:
            bad = next(k for k, x in enumerate(col) if not _is_float(x))
            raise ValueError(f"column {name!r}, row {bad + 2}: {col[bad][:40]!r} is not a number") from None
    return out


def _is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def read_solution(path: str | Path) -> dict:
    """solution.json, checked against the schema (results/schema.py); ValueError / ConfigError if not."""
    return check_solution(json.loads(_read_text(Path(path))), str(path))
