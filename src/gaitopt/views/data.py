"""Read a solve's output directory and extend one step to several by symmetry.

Views use only the files a solve writes (``trajectory.csv``, ``solution.json``,
``robot.urdf``), so they work for any solver and any robot.  One step is the
solution's ``phases`` in order (each with its pinned ``contacts``; rows carry
the pinned frame in ``stance_foot``); the next step is the same motion with the
legs swapped (``mirror``: joint → joint, ``contact_mirror``: foot → foot) and
the base shifted forward by the step length.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import ConfigError
from ..results.io import read_solution, read_trajectory

FILES = ("trajectory.csv", "solution.json", "robot.urdf")


@dataclass(frozen=True)
class Run:
    """One solved gait as read from its output directory."""

    directory: Path
    traj: dict            # column name → array over one step (see results/io.py)
    solution: dict        # solution.json
    urdf: str             # robot.urdf text

    @property
    def joints(self) -> list[str]:
        return list(self.solution["joints"])

    @property
    def mirror(self) -> dict:
        return dict(self.solution["mirror"])

    @property
    def step_length(self) -> float:
        return float(self.solution["config"]["gait"]["step_length"])

    @property
    def step_period(self) -> float:
        return float(self.solution["config"]["gait"]["step_period"])

    @property
    def alpha(self) -> float:
        return float(self.solution["alpha"])

    @property
    def mu(self) -> float:
        return float(self.solution["config"]["constraints"]["mu"])

    @property
    def stance_foot(self) -> str:
        return str(self.solution["stance_foot"])

    @property
    def contacts(self) -> tuple[str, ...]:
        return tuple(self.solution.get("contacts") or (self.stance_foot, self.other_foot(self.stance_foot)))

    @property
    def phases(self) -> list[dict]:
        """Per phase: name, contacts, start_s, duration_s."""
        return list(self.solution["phases"])

    def other_foot(self, foot: str) -> str:
        return dict(self.solution.get("contact_mirror") or {}).get(foot, foot)

    def is_pinned(self, phase: str) -> bool:
        return any(p["name"] == phase and p["contacts"] for p in self.phases)


def load_run(directory: str | Path) -> Run:
    """Read DIR/{trajectory.csv, solution.json, robot.urdf}.

    Raises ConfigError naming the first missing or unreadable file (the CLI
    turns it into one line and exit code 2)."""
    d = Path(directory)
    if not d.is_dir():
        raise ConfigError("DIR", f"{str(d)!r} is not a directory (expected the --out directory of "
                          "`gaitopt solve`)")
    for name in FILES:
        if not (d / name).is_file():
            raise ConfigError("DIR", f"{str(d / name)!r} is missing (run `gaitopt solve --out {d}` first)")
    try:
        traj = read_trajectory(d / "trajectory.csv")
    except (ValueError, IndexError) as exc:
        raise ConfigError("DIR", f"{str(d / 'trajectory.csv')!r} is not a gaitopt trajectory ({exc})") from None
    try:
        sol = read_solution(d / "solution.json")
    except ValueError as exc:
        raise ConfigError("DIR", f"{str(d / 'solution.json')!r} is not valid JSON ({exc})") from None
    for key in ("config", "joints", "mirror", "alpha", "stance_foot", "phases"):
        if key not in sol:
            raise ConfigError("DIR", f"{str(d / 'solution.json')!r} has no {key!r} field")
    base = [f"base_{b}" for b in sol.get("base", ("x", "z", "pitch"))]
    needed = ["t", "phase", *base, "grf_x", "grf_z"] + [f"{p}_{j}" for j in sol["joints"]
                                              for p in ("q", "v", "tau", "power")]
    missing = [c for c in needed if c not in traj]
    if missing:
        raise ConfigError("DIR", f"{str(d / 'trajectory.csv')!r} has no column {missing[0]!r}")
    if len(traj["t"]) < 2:
        raise ConfigError("DIR", f"{str(d / 'trajectory.csv')!r} has fewer than two rows")
    return Run(directory=d, traj=traj, solution=sol, urdf=(d / "robot.urdf").read_text())


def step(run: Run, k: int) -> dict:
    """Columns of step ``k`` (k = 0 is the solved step): time shifted by kT,
    base_x by kS, and for odd k every joint column taken from its mirror joint
    and the stance foot swapped.  Adds ``step`` (k per row)."""
    tr, S, T = run.traj, run.step_length, run.step_period
    out = {name: np.array(col, copy=True) for name, col in tr.items()}
    out["t"] = tr["t"] + k * T
    out["base_x"] = tr["base_x"] + k * S
    if k % 2:
        for j, m in run.mirror.items():
            for p in ("q", "v", "a", "tau", "power"):
                if f"{p}_{m}" in tr:
                    out[f"{p}_{j}"] = np.array(tr[f"{p}_{m}"], copy=True)
        if "stance_foot" in tr:
            out["stance_foot"] = np.array([run.other_foot(f) if f else f for f in tr["stance_foot"]])
    out["step"] = np.full(len(tr["t"]), k)
    return out


def steps(run: Run, count: int = 1) -> dict:
    """``count`` consecutive steps, rows concatenated in time (both sides of
    each landing are rows: equal t, pre- then post-impact)."""
    if count < 1:
        raise ConfigError("--steps", f"must be at least 1 (got {count})")
    parts = [step(run, k) for k in range(count)]
    return {name: np.concatenate([p[name] for p in parts]) for name in parts[0]}


def stance_foot_of_step(run: Run, k: int) -> str:
    return run.stance_foot if k % 2 == 0 else run.other_foot(run.stance_foot)


def state_at(run: Run, t: float) -> tuple[np.ndarray, int, str]:
    """Planar q = [base_x, base_z, base_pitch, joints...] at time ``t`` (≥ 0)
    by linear interpolation of the samples, the step index and the phase.
    At a landing instant the post-impact (next step's) state is returned."""
    T = run.step_period
    k = int(np.floor(t / T + 1e-12))
    tau = t - k * T
    s = step(run, k)
    tt = run.traj["t"]
    cols = [f"base_{b}" for b in run.solution.get("base", ("x", "z", "pitch"))] + [f"q_{j}" for j in run.joints]
    # drop the duplicated phase boundary row so np.interp sees increasing times
    keep = np.concatenate([[True], np.diff(tt) > 0])
    q = np.array([np.interp(tau, tt[keep], s[c][keep]) for c in cols])
    phase = run.phases[-1]["name"]
    for p in run.phases:
        if tau <= p["start_s"] + p["duration_s"] + 1e-12:
            phase = p["name"]
            break
    return q, k, phase
