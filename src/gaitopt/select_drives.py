"""``gaitopt select-drives DIR --catalogue FILE``: re-solve the gait with each candidate drive
and rank the candidates per actuator type.

For each actuator type (``--joints``: some of them) and each drive of the catalogue
(results/drives.load_catalogue; ``--drives``: some of them), the solved config of DIR with
``robot.drives.<NAME>`` added and the type's ``drive`` set to it (the actuator's own
resistance, torque_constant and gear_ratio overrides cleared: the candidate's are meant) is
solved again (gaitopt.Solver, started from DIR's solution: its samples on the collocation
points; from scratch when that fails).  Each candidate gets the energy drawn over a step
(the ``battery`` cost where it is registered, else ``electrical``) and its margins over a
stride at the type's joints (results/drives.drive_check).  Candidates that converge, verify
and keep every margin are ranked by energy, then the others; DIR/select_drives.json holds
everything printed.

It solves, so it sits above gaitopt.api (pyproject.toml: the layers), beside the CLI.

Exit codes: 0 every type has a candidate that can do the gait, 1 some type has none, 2 bad
input (one line), 130/143 interrupted.
"""
from __future__ import annotations

import dataclasses
import math
import sys
from pathlib import Path

import numpy as np

from .errors import ConfigError

EPILOG = ("Exit codes: 0 every actuator type has a candidate that can do the gait, 1 some type has none, "
          "2 bad input, 130/143 interrupted.")
OUTPUT = "select_drives.json"
CLEARED = ("resistance", "torque_constant", "gear_ratio")   # actuator overrides a candidate replaces


def energy_cost() -> str:
    """The cost the candidates are ranked by: ``battery`` where registered, else ``electrical``."""
    from .costs import COST_NAMES

    return "battery" if "battery" in COST_NAMES else "electrical"


def guess_from_run(run) -> dict | None:
    """A raw hand-over (transcription/warmstart.py) from DIR's files: per phase the csv's
    samples interpolated at the collocation points of the solution's mesh (solution.json:
    phases[].mesh), the landing impulse's normal part from the verification (its tangential
    part 0).  None when the files do not have what it needs."""
    tr, sol = run.traj, run.solution
    base = list(sol.get("base") or ("x", "z", "pitch"))
    joints = run.joints
    out: dict = {"alpha": float(sol["alpha"])}
    normal = (sol.get("verification") or {}).get("landing_impulse_normal_Ns")
    out["impulse"] = np.array([0.0, float(normal) if isinstance(normal, (int, float)) else 0.0])
    t_all, phase_col = np.asarray(tr["t"], float), np.asarray(tr["phase"]).astype(str)
    for p in sol["phases"]:
        mesh = np.asarray(p.get("mesh") or [], float)
        rows = np.flatnonzero(phase_col == p["name"])
        if len(mesh) < 2 or len(rows) < 2:
            return None
        t0, dur = float(p["start_s"]), float(p["duration_s"])
        knots = t0 + mesh * dur
        points = np.empty(2 * len(knots) - 1)
        points[0::2], points[1::2] = knots, (knots[:-1] + knots[1:]) / 2
        tt = t_all[rows]
        keep = np.concatenate([[True], np.diff(tt) > 0])
        tt = tt[keep]

        def at(col, rows=rows, keep=keep, tt=tt, points=points):
            return np.interp(points, tt, np.asarray(tr[col], float)[rows][keep])

        ph = {"q": np.array([at(f"base_{b}") for b in base] + [at(f"q_{j}") for j in joints]),
              "v": np.array([at(f"v_base_{b}") for b in base] + [at(f"v_{j}") for j in joints]),
              "a": np.array([at(f"a_base_{b}") for b in base] + [at(f"a_{j}") for j in joints]),
              "tau": np.array([at(f"tau_{j}") for j in joints]),
              "mesh": mesh}
        feet = p.get("contacts") or []
        if len(feet) > 1:          # each pinned foot's own columns (double support)
            ph["f"] = np.array([at(f"grf_{k}_{foot}") for foot in feet for k in ("x", "z")]) \
                if all(f"grf_x_{foot}" in tr for foot in feet) else np.full((2 * len(feet), len(points)), np.nan)
        else:
            ph["f"] = (np.array([at("grf_x"), at("grf_z")]) if feet else np.zeros((2, len(points))))
        if not all(np.isfinite(v).all() for v in ph.values()):
            return None
        out[p["name"]] = ph
    return out


def _candidate_config(cfg, type_name: str, name: str, drive, max_time: float | None = None):
    """``cfg`` with ``robot.drives.<name> = drive`` and the actuator type's drive set to it (and
    ``solver.max_time`` at most ``max_time``)."""
    from .config import with_settings

    r = cfg.robot
    act = {"drive": name, **{k: None for k in CLEARED}}
    where = {"actuators": {type_name: act}} if type_name in r.actuators else {type_name: act}
    table = {k: v for k, v in dataclasses.asdict(drive).items()}
    settings: dict = {"robot": {"drives": {name: table}, **where}}
    if max_time is not None and (cfg.solver.max_time is None or max_time < cfg.solver.max_time):
        settings["solver"] = {"max_time": float(max_time)}
    return with_settings(cfg, settings)


# a start from DIR's solution that ends so is not solved again from scratch: the candidate's limits
# are what it cannot meet (or the time is up), and a solve from scratch costs minutes to say so again
FINAL = ("infeasible", "interrupted", "time-limit")


def _solve(cfg, guess):
    """The Solution of ``cfg``, started from ``guess`` where gaitopt.Solver allows (from scratch
    when that fails, unless it ended as FINAL says); (solution, how it started)."""
    import gaitopt

    if cfg.solver.name != "collocation":
        return gaitopt.solve(cfg), "from scratch"
    solver = gaitopt.Solver(cfg)
    if guess is not None:
        try:
            sol = solver.solve(guess=guess)
        except (ValueError, KeyError, IndexError, TypeError) as exc:    # a hand-over that does not fit
            sol, why = None, f"{type(exc).__name__}"
        else:
            why = sol.status
            if sol.success or sol.status in FINAL:
                return sol, "from DIR's solution"
        cold = solver.solve(guess="cold")
        return cold, f"from scratch (the start from DIR's solution: {why})"
    return solver.solve(), "from scratch"


def stride_of(sol, joint: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t, ω, τ) of ``joint`` over one stride: its samples, then its mirror joint's one step later."""
    s = sol.samples
    nb = len(sol.base)
    joints = list(sol.joints)
    i, m = joints.index(joint), joints.index(sol.mirror.get(joint, joint))
    T = sol.config.gait.step_period
    t = np.asarray(s["t"], float)
    v, tau = np.asarray(s["v"], float), np.asarray(s["tau"], float)
    return (np.concatenate([t, t + T]), np.concatenate([v[nb + i], v[nb + m]]),
            np.concatenate([tau[i], tau[m]]))


def evaluate(sol, cfg, type_name: str, cost: str) -> dict:
    """One candidate's figures: status, energy, margins at the type's joints (the worst of them)."""
    from .config import effective_drive
    from .results.drives import drive_check, worst

    r = cfg.robot
    act = r.actuators[type_name] if type_name in r.actuators else getattr(r, type_name)
    drive = effective_drive(r, act)
    joints = [j for j, t in sol.joint_types.items() if t == type_name] or [
        j for j in sol.joints if (type_name in j)]
    margins: dict = {}
    worst_joint = {}
    if sol.success:
        for j in joints:
            for k, c in drive_check(drive, *stride_of(sol, j)).items():
                if k not in margins or (c.margin is not None and (margins[k].margin is None
                                                                   or c.margin < margins[k].margin)):
                    margins[k], worst_joint[k] = c, j
    w = worst(margins) if margins else None
    power = float(sol.costs.get(cost, math.nan))
    T, S = cfg.gait.step_period, cfg.gait.step_length
    return {
        "status": sol.status, "converged": bool(sol.success), "verified": bool(sol.ok),
        "energy_cost": cost, "mean_power_W": power, "energy_per_step_J": power * T,
        "energy_per_metre_J": power * T / S,
        "margins": {k: {**c.as_dict(), "joint": worst_joint[k]} for k, c in margins.items()},
        "worst_margin": None if w is None else w.margin, "limiting": None if w is None else w.name,
        "can_do": bool(sol.ok) and bool(margins) and all(c.ok for c in margins.values()),
    }


def rank(entries: list[dict]) -> list[dict]:
    """By energy those that can do the gait, then the others (by their worst margin)."""
    def key(e):
        if e["can_do"]:
            return (0, e["mean_power_W"])
        m = e["worst_margin"]
        return (1, -(m if m is not None else -math.inf))
    out = sorted(entries, key=key)
    by_margin = sorted(entries, key=lambda e: -(e["worst_margin"] if e["worst_margin"] is not None else math.inf))
    for i, e in enumerate(out, 1):
        e["rank"] = i
    for i, e in enumerate(by_margin, 1):
        e["margin_rank"] = i
    return out


def _pct(m) -> str:
    return "not rated" if m is None else f"{100 * m:+.1f} %"


def format_ranking(result: dict) -> str:
    lines = [f"candidates ranked by {result['energy_cost']} power (mean over the step) among those that can do "
             "the gait, then the others; margins over a stride, worst joint of the type"]
    for t, entries in result["types"].items():
        lines.append(f"\n{t}:")
        lines.append(f"  {'rank':>4s} {'drive':24s} {'status':18s} {'power W':>10s} {'J/m':>9s} {'worst margin':>13s} "
                     f"{'limiting':14s} {'by margin':>9s}  can do")
        for e in entries:
            lines.append(f"  {e['rank']:4d} {e['drive'][:24]:24s} {e['status'][:18]:18s} {e['mean_power_W']:10.4g} "
                         f"{e['energy_per_metre_J']:9.4g} {_pct(e['worst_margin']):>13s} "
                         f"{(e['limiting'] or '-'):14s} {e['margin_rank']:9d}  {'yes' if e['can_do'] else 'NO'}")
        best = next((e for e in entries if e["can_do"]), None)
        lines.append(f"  best: {best['drive']}" if best else "  no candidate can do this gait")
    return "\n".join(lines)


def cmd_select_drives(args) -> int:
    from .config import from_dict
    from .fileio import check_writable_dir, write_text
    from .results.drives import load_catalogue
    from .results.io import json_text
    from .views.data import load_run
    from .views.drives import actuator_types

    run = load_run(args.dir)
    check_writable_dir(args.dir, "DIR")
    catalogue, warns = load_catalogue(args.catalogue)
    names = list(catalogue)
    if args.drives:
        names = [n.strip() for n in args.drives.split(",") if n.strip()]
        for n in names:
            if n not in catalogue:
                raise ConfigError("--drives", f"no drive {n!r} in {args.catalogue}; it has: {', '.join(catalogue)}")
    types = actuator_types(run)
    chosen = types
    if args.joints:
        chosen = [t.strip() for t in args.joints.split(",") if t.strip()]
        for t in chosen:
            if t not in types:
                raise ConfigError("--joints", f"{t!r} is not an actuator type of this result; types: "
                                  f"{', '.join(types)}")
    try:
        cfg = from_dict(run.solution["config"])
    except ConfigError as exc:
        raise ConfigError("DIR", f"solution.json's config is not accepted ({exc})") from None
    if args.cost:
        from dataclasses import replace
        cfg = replace(cfg, cost=replace(cfg.cost, name=args.cost))
    for w in warns:
        print(f"gaitopt: warning: {w}", file=sys.stderr)
    cost = energy_cost()
    guess = guess_from_run(run)
    log = (lambda line: None) if args.quiet else (lambda line: print(f"gaitopt: {line}", file=sys.stderr,
                                                                       flush=True))
    result = {"dir": str(run.directory), "catalogue": str(args.catalogue), "energy_cost": cost,
              "cost_minimised": cfg.cost.name, "types": {}}
    ok = True
    for t in chosen:
        entries = []
        for n in names:
            name = n if n not in cfg.robot.drives or cfg.robot.drives[n] == catalogue[n] else f"catalogue_{n}"
            cand = _candidate_config(cfg, t, name, catalogue[n], args.max_time)
            sol, how = _solve(cand, guess)
            if sol.status == "interrupted":
                raise KeyboardInterrupt
            e = {"drive": n, "source": catalogue[n].source, "start": how, "iterations": sol.iterations,
                 "solve_time_s": sol.solve_time_s, **evaluate(sol, cand, t, cost)}
            log(f"{t} with {n}: {sol.status}, {cost} {e['mean_power_W']:.4g} W, worst margin "
                f"{_pct(e['worst_margin'])} ({how}, {sol.iterations} iterations, {sol.solve_time_s:.1f} s)")
            entries.append(e)
        result["types"][t] = rank(entries)
        ok &= any(e["can_do"] for e in entries)
    print(format_ranking(result))
    path = write_text(Path(args.dir) / OUTPUT, json_text(result))
    print(f"\nwrote {path}")
    return 0 if ok else 1


def register(sub) -> None:
    """Add ``select-drives`` to the ``gaitopt`` subparsers ``sub``."""
    from .cliargs import positive_float
    from .costs import COST_NAMES

    p = sub.add_parser(
        "select-drives", help="re-solve the gait with each drive of a catalogue and rank them per actuator type",
        epilog=EPILOG,
        description="For each actuator type and each drive of the catalogue, solve DIR's gait again with that "
        "drive at the type's joints, and rank the drives by the energy drawn (the battery cost, else "
        "electrical) among those that can do the gait (converged, verified, every margin kept), and by margin. "
        f"Writes DIR/{OUTPUT}.")
    p.add_argument("dir", metavar="DIR", help="output directory of `gaitopt solve`")
    p.add_argument("--catalogue", required=True, metavar="FILE",
                   help="drive catalogue: [drives.NAME] tables in the Drive schema, each with its source "
                   "(e.g. examples/drives.toml)")
    p.add_argument("--joints", metavar="TYPE,...", help="the actuator types to choose for (default: all)")
    p.add_argument("--drives", metavar="NAME,...", help="the catalogue's drives to try (default: all)")
    p.add_argument("--cost", choices=list(COST_NAMES), help="the cost each re-solve minimises (default: DIR's)")
    p.add_argument("--max-time", type=positive_float("--max-time", 1.0, 7 * 24 * 3600.0), default=60.0,
                   metavar="SECONDS", help="wall-clock limit of each candidate's solve (default 60; a drive too "
                   "weak for the gait can keep IPOPT busy for minutes before it says infeasible)")
    p.add_argument("--quiet", "-q", action="store_true", help="no line per solve on stderr")
    p.set_defaults(func=cmd_select_drives)
