"""One point of a sweep: its solve, warm from a solved neighbour, and its row of the table.

The two steps of a point are tasks (``forward`` then ``repair``), so that a chain is a sequence of
dependent tasks wherever it runs (schedule.py):

- ``forward(job, left)``: from the chain's latest solved point (``left``) when there is one,
  cold otherwise (the config's starts, as ``gaitopt solve``).  What it returns carries the warm
  start for the next point of the chain.
- ``repair(job, first, right)``: a point that came out of ``forward`` not converged or not
  verified (only such a point has this task) is solved again from its other neighbour
  (``right``, when that one converged), and then cold (if it has not been yet); the best attempt
  is the point's result (the first that converged and verified; else the first converged; else
  the first).

A warm start is the neighbour's primal values (``Solver.solve(guess=raw)``): the same start
whichever process solves the point, so a point's result does not depend on where it ran.  It has
the Solver's iteration budget (``api.WARM_BUDGET``) and no fallback of its own: a warm start that
has not converged within it (an infeasible point, a neighbour too far) is left to ``repair``.  A
point's solve is stopped by a signal only in the process that took it (a serial sweep): that
raises KeyboardInterrupt instead of recording an interrupted point.

A cold attempt has a budget too (the job's ``cold_budget``, ``gaitopt sweep --cold-budget``,
default COLD_BUDGET): each of its NLP solves (a start's optimum, then the point's own) stops
after that many iterations, or the time they take at the pace of its first ones, and the point
is recorded ``over-budget``.  Without one, an infeasible point runs to ``solver.max_iter``: the
default robot walking at 1.2 m/s took 1740 iterations to find the torque-squared start
infeasible and 15 minutes in all.
"""
from __future__ import annotations

import csv
import io
import json
import threading
import time
from types import MappingProxyType

import numpy as np

COLD_BUDGET = 600                  # iterations of each solve of a cold attempt (default: 81; positive work: up to 620)
_SOLVERS = threading.local()       # per thread: config key → gaitopt.Solver (the latest 4)


def thaw(value):
    """A plain (picklable) copy of a Solution's frozen raw values: dicts, lists, writable arrays."""
    if isinstance(value, (dict, MappingProxyType)):
        return {k: thaw(v) for k, v in value.items()}
    if isinstance(value, tuple):
        return [thaw(v) for v in value]
    if isinstance(value, np.ndarray):
        return np.array(value)
    return value


def _solver(job: dict):
    """(Solver, seconds spent building it now) of the job's configuration (its step length and
    period aside), built once per thread: a chain's points reuse one NLP."""
    from .. import api
    from ..config import from_dict

    cfg = json.loads(job["config_json"])
    cache = _SOLVERS.__dict__.setdefault("cache", {})
    key = job["config_json"]
    t0 = time.perf_counter()
    if key not in cache:
        solver = api.Solver(from_dict(cfg))
        cache[key] = solver
        while len(cache) > 4:
            cache.pop(next(iter(cache)))
    else:
        cache[key] = cache.pop(key)
    return cache[key], time.perf_counter() - t0


def _leave():
    """A solve of this process stopped by a signal: the sweep stops, the point is not recorded
    (KeyboardInterrupt for Ctrl-C, SystemExit(143) for SIGTERM, as the next solve would raise:
    stop.py)."""
    import signal

    from .. import stop

    sig = stop.last_signal()
    stop.acknowledge()
    if sig == signal.SIGTERM:
        raise SystemExit(128 + signal.SIGTERM)
    raise KeyboardInterrupt


def _attempt(job: dict, start: str, guess) -> dict:
    """One solve of the point from ``guess`` (a neighbour's raw values, or "cold"), as a plain
    (picklable) record: its figures (the row), its files, its raw values when it converged.  A
    solve that raises (gaitopt's or casadi's error) is an attempt with status ``error`` and the
    message, so that one point's exception does not end the sweep."""
    from ..errors import one_line

    t0 = time.perf_counter()
    try:
        return _solved(job, start, guess)
    except Exception as exc:      # noqa: BLE001 - recorded as the point's failure, with its message
        wall = time.perf_counter() - t0
        msg = f"{type(exc).__name__}: {one_line(exc)}"
        cfg = json.loads(job["config_json"])
        row = {"point": job["id"], **job["inputs"], "gait": cfg["gait"]["kind"], "cost": cfg["cost"]["name"],
               "stride": cfg["gait"]["stride"], "step_length_m": float(job["step_length"]),
               "step_period_s": float(job["step_period"]), "speed_m_s": job["step_length"] / job["step_period"],
               "step_period_at_bound": "", "status": "error", "converged": False, "verified": False, "ok": False,
               "failed_checks": "",
               "start": start, "attempts": "", "iterations": 0, "solve_time_s": 0.0, "wall_time_s": wall,
               "build_time_s": 0.0, "message": msg, "folder": f"points/{job['id']}"}
        return {"start": start, "ok": False, "success": False, "iterations": 0, "solve_time_s": 0.0,
                "wall_time_s": wall, "build_time_s": 0.0, "summary": f"{start}: error ({msg})", "row": row,
                "files": {}, "raw": None}


def _solved(job: dict, start: str, guess) -> dict:
    from ..results.io import csv_header, flat_feet, json_text, split_feet, trajectory_rows
    from ..results.solution import solution_dict

    solver, built = _solver(job)
    t0 = time.perf_counter()
    # a warm start over its budget (api.WARM_BUDGET) ends here: repair chooses the next start
    sol = solver.solve(job["step_length"], job["step_period"], guess=guess, fallback=False,
                       cold_budget=job.get("cold_budget", COLD_BUDGET))
    if sol.status == "interrupted":
        _leave()
    wall = time.perf_counter() - t0
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(csv_header(sol.joints, sol.base, split_feet(sol), flat_feet(sol)))
    w.writerows(trajectory_rows(sol))
    files = {"robot.urdf": sol.urdf, "trajectory.csv": buf.getvalue(), "solution.json": json_text(solution_dict(sol))}
    dyn = solver.problem.dyn
    return {"start": start, "ok": bool(sol.ok), "success": bool(sol.success),
            "iterations": int(sol.iterations), "solve_time_s": float(sol.solve_time_s), "wall_time_s": wall,
            "build_time_s": built,
            "summary": (f"{start}: {sol.status}{'' if sol.verified else ' (not verified)'}, {sol.iterations} "
                        f"iterations, {wall:.2f} s"),
            "row": row_of(job, sol, start, dyn.total_mass, dyn.gravity), "files": files,
            "raw": thaw({k: v for k, v in sol.raw.items() if k != "limits"}) if sol.success else None}


def _result(job: dict, attempts: list[dict], final: bool, warm) -> dict:
    """What a task returns: the point's row and files (of its best attempt: the first that
    converged and verified; else the first converged; else the first), its raw values when it
    converged (a warm start for its neighbours), the warm start for the chain's next point."""
    best = min(attempts, key=lambda a: (not a["ok"], not a["success"]))     # min is stable: the first of the best
    row = dict(best["row"])
    row["attempts"] = "; ".join(a["summary"] for a in attempts)
    row["iterations"] = sum(a["iterations"] for a in attempts)
    row["solve_time_s"] = sum(a["solve_time_s"] for a in attempts)
    row["wall_time_s"] = sum(a["wall_time_s"] for a in attempts)
    row["build_time_s"] = sum(a.get("build_time_s", 0.0) for a in attempts)
    raw = best["raw"]
    return {"id": job["id"], "final": final, "row": row, "files": best["files"], "raw": raw,
            "warm": raw if raw is not None else warm, "ok": best["ok"],
            "attempts": None if final else attempts}


def forward(job: dict, left: dict | None) -> dict:
    """The point solved from the chain's latest solved point (``left["warm"]``), cold without one;
    final when it converged and verified, else pending (``repair``)."""
    warm = left.get("warm") if left else None
    if warm is not None:
        attempts = [_attempt(job, "warm-left", warm)]
    else:
        attempts = [_attempt(job, "cold", "cold")]
    return _result(job, attempts, attempts[0]["ok"], warm)


def repair(job: dict, first: dict, right: dict | None) -> dict:
    """The final result of a point that ``forward`` left pending (``first``): solved again from
    the right neighbour's solution, then cold, the best attempt kept."""
    attempts = list(first["attempts"])
    tried = {a["start"] for a in attempts}
    if right is not None and right.get("raw") is not None and "warm-right" not in tried:
        attempts.append(_attempt(job, "warm-right", right["raw"]))
    if not attempts[-1]["ok"] and "cold" not in tried:
        attempts.append(_attempt(job, "cold", "cold"))
    return _strip(_result(job, attempts, True, first["warm"]))


def _strip(res: dict) -> dict:
    return {k: v for k, v in res.items() if k not in ("attempts", "warm")}


def row_of(job: dict, sol, start: str, mass: float, gravity: float) -> dict:
    """The point's row from one attempt: its inputs, how it was solved, every cost, cost of
    transport, per joint the actuator figures, the binding limits and the verification figures
    (``mass``, kg, and ``gravity``, m/s²: the robot's, for the costs of transport)."""
    from ..costs import UNITS

    g = sol.config.gait           # the solved S and T (an optimal stride's; else the job's)
    s, t = g.step_length, g.step_period
    v = job["step_length"] / job["step_period"]     # the point's speed, as every gait of it has it (S/T
    #                                                 of an optimal stride is v to a rounding error)
    mgv = mass * gravity * v
    row: dict = {"point": job["id"]}
    for key, value in job["inputs"].items():
        row[key] = value
    row.update({
        "gait": sol.gait, "cost": sol.cost_name, "stride": "optimal" if sol.stride else "fixed",
        "step_length_m": float(s), "step_period_s": float(t), "speed_m_s": float(v),
        "step_period_at_bound": (sol.stride or {}).get("at_bound") or "",
        "status": sol.status, "converged": bool(sol.success), "verified": bool(sol.verified),
        "ok": bool(sol.ok), "failed_checks": ",".join(sol.failed_checks),
        "start": start, "attempts": "", "iterations": int(sol.iterations),
        "solve_time_s": float(sol.solve_time_s), "wall_time_s": 0.0, "build_time_s": 0.0,
        "alpha": float(sol.alpha), "objective": float(sol.objective),
        "total_mass_kg": float(mass),
    })
    for name, value in sol.costs.items():
        row[f"cost.{name}"] = float(value)
        if UNITS[name] == "W":
            row[f"cot.{name}"] = float(value) / mgv
    row["cost_of_transport"] = float(sol.cost_of_transport)
    row["battery_cost_of_transport"] = float(sol.battery_cost_of_transport)
    for joint, fig in sol.actuators.items():
        for k in ("peak_speed_rad_s", "peak_torque_Nm", "rms_torque_Nm", "peak_positive_power_W",
                  "peak_negative_power_W", "mean_power_W"):
            row[f"{joint}.{k}"] = float(fig[k])
    bl = sol.binding_limits
    row["binding_limits"] = "unknown (no multipliers)" if bl is None else "; ".join(r["text"] for r in bl)
    for name, value in sol.verification.items():
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            row[f"verify.{name}"] = float(value)
    row["message"] = sol.message
    row["folder"] = f"points/{job['id']}"
    return row
