"""Read a solve's output directory and extend one step to several by symmetry.

Views use only the files a solve writes (``trajectory.csv``, ``solution.json``,
``robot.urdf``), so they work for any solver and any robot.  One step is the
solution's ``phases`` in order (each with its pinned ``contacts``; rows carry
the pinned frame in ``stance_foot``); the next step is the same motion with the
legs swapped (``mirror``: joint → joint, ``contact_mirror``: foot → foot) and
the base shifted forward by the step length.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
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
    warnings: tuple = ()  # what the views should tell the user (e.g. non-finite samples left out)

    @cached_property
    def model(self):
        """The stick-figure model of robot.urdf (kinematics.StickModel); ConfigError if it cannot be built."""
        from .kinematics import StickModel

        try:
            sole = ((self.solution.get("config") or {}).get("robot") or {}).get("sole") or {}
            soles = tuple((f, (*sole["heel"], *sole["toe"])) for f in self.contacts) if sole.get("heel") else ()
            return StickModel(self.urdf, self.joints, self.contacts, self._gravity(), *self._joint_terms(),
                              three_d=self.three_d, soles=soles)
        except Exception as exc:  # noqa: BLE001 - any failure of a foreign URDF is bad input
            raise ConfigError("DIR", f"{str(self.directory / 'robot.urdf')!r} cannot be used as the robot "
                              f"of this solution ({type(exc).__name__}: {str(exc)[:120]})") from None

    @property
    def three_d(self) -> bool:
        """Whether the solve's base floats in 3-D (its base coordinates include roll)."""
        return "roll" in (self.solution.get("base") or ())

    def _gravity(self) -> float:
        """The solve's gravity (its cached model is then the one drawn from), else 9.81: the
        drawing does not depend on it."""
        cfg = self.solution.get("config")
        robot = cfg.get("robot") if isinstance(cfg, dict) else None
        g = robot.get("gravity") if isinstance(robot, dict) else None
        ok = isinstance(g, (int, float)) and not isinstance(g, bool) and math.isfinite(g) and g > 0
        return float(g) if ok else 9.81

    def _joint_terms(self) -> tuple[tuple, tuple]:
        """The solve's armature (its drives' G² J_m) and springs per joint, from its config, so
        that the model the solve built is the one drawn from (as :meth:`_gravity`); none where
        they cannot be read: the drawing depends on neither."""
        from ..config import effective_drive, from_dict

        try:
            r = from_dict(self.solution["config"]).robot
            table = {"hip": r.hip, "knee": r.knee, **r.actuators}
            types = dict(self.solution.get("joint_types") or {})
            acts = [table[types[j]] for j in self.joints]
            return (tuple(effective_drive(r, a).reflected_inertia for a in acts),
                    tuple((a.spring_stiffness, a.spring_rest_angle) for a in acts))
        except Exception:  # noqa: BLE001 - an older or foreign solution.json: draw without them
            return (), ()

    @property
    def joints(self) -> list[str]:
        return list(self.solution["joints"])

    @property
    def mirror(self) -> dict:
        return dict(self.solution["mirror"])

    @cached_property
    def mirror_signs(self) -> dict[str, float]:
        """Joint → the leg swap's sign: −1 for a 3-D robot's joints not about the pitch axis
        (abduction, rotation, ankle roll), else +1."""
        if not self.three_d:
            return {j: 1.0 for j in self.joints}
        from ..problem.robot import pitch_joints

        pitch = set(pitch_joints(self.urdf, self.joints))
        return {j: 1.0 if j in pitch else -1.0 for j in self.joints}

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

    @property
    def swaps(self) -> bool:
        """Whether the next step swaps the legs (every gait but a hop, which lands the foot it stood on)."""
        return self.solution.get("gait") != "hop"

    def other_foot(self, foot: str) -> str:
        return dict(self.solution.get("contact_mirror") or {}).get(foot, foot)

    def is_pinned(self, phase: str) -> bool:
        return any(p["name"] == phase and p["contacts"] for p in self.phases)


def _bad(path: Path, problem: str) -> ConfigError:
    return ConfigError("DIR", f"{str(path)!r} {problem}")


def _check_urdf(path: Path, text: str, joints) -> None:
    """robot.urdf parses and has the solution's joints (the model itself is built by ``Run.model``)."""
    import xml.etree.ElementTree as ET

    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise _bad(path, f"is not a URDF (XML error: {exc})") from None
    if root.tag != "robot":
        raise _bad(path, f"is not a URDF (root element <{root.tag[:40]}>, expected <robot>)")
    have = {j.get("name") for j in root.iter("joint")}
    missing = [j for j in joints if j not in have]
    if missing:
        raise _bad(path, f"has no joint {missing[0]!r} of solution.json's joints")


def _check_columns(path: Path, traj: dict, needed: list[str]) -> list[str]:
    """Refuse what cannot be drawn; return warnings for what is drawn with gaps."""
    missing = [c for c in needed if c not in traj]
    if missing:
        raise _bad(path, f"has no column {missing[0]!r}")
    if len(traj["t"]) < 2:
        raise _bad(path, "has fewer than two rows")
    t = traj["t"]
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) < 0):
        raise _bad(path, "has a time column t that is not finite and non-decreasing")
    warnings, gaps = [], []
    for c in needed:
        if c in ("t", "phase"):
            continue
        ok = np.isfinite(traj[c])
        if not ok.any():
            raise _bad(path, f"column {c!r} has no finite value (a failed solve?)")
        if not ok.all():
            gaps.append(f"{c} ({int((~ok).sum())})")
    if gaps:
        warnings.append(f"{path} has non-finite values, left out of the figures: " + ", ".join(gaps[:6])
                        + (" ..." if len(gaps) > 6 else ""))
    return warnings


def load_run(directory: str | Path) -> Run:
    """Read DIR/{trajectory.csv, solution.json, robot.urdf} and check them.

    Raises ConfigError naming the first missing, incomplete or malformed file
    or field (the CLI turns it into one line and exit code 2): the manifest
    (sizes and hashes) written with the result, the solution.json schema, the
    CSV's table of numbers, the URDF's joints."""
    from ..results.outdir import check_manifest

    d = Path(directory)
    if not d.is_dir():
        raise ConfigError("DIR", f"{str(d)!r} is not a directory (expected the --out directory of "
                          "`gaitopt solve`)")
    for name in FILES:
        if not (d / name).is_file():
            raise ConfigError("DIR", f"{str(d / name)!r} is missing (run `gaitopt solve --out {d}` first)")
    check_manifest(d)
    try:
        traj = read_trajectory(d / "trajectory.csv")
    except (ValueError, OSError) as exc:
        raise _bad(d / "trajectory.csv", f"is not a gaitopt trajectory ({exc})") from None
    try:
        sol = read_solution(d / "solution.json")
    except (ValueError, OSError, RecursionError) as exc:
        if isinstance(exc, ConfigError):
            raise
        raise _bad(d / "solution.json", f"is not valid JSON ({exc})") from None
    base = [f"base_{b}" for b in sol["base"]]
    needed = ["t", "phase", *base, "grf_x", "grf_z"] + [f"{p}_{j}" for j in sol["joints"]
                                              for p in ("q", "v", "tau", "power")]
    warnings = _check_columns(d / "trajectory.csv", traj, needed)
    try:
        urdf = (d / "robot.urdf").read_bytes().decode("utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise _bad(d / "robot.urdf", f"cannot be read as UTF-8 text ({exc})") from None
    _check_urdf(d / "robot.urdf", urdf, sol["joints"])
    if sol.get("status") != "optimal" or not sol.get("verified", False):
        failed = ", ".join(sol.get("failed_checks") or ()) or "none listed"
        warnings.append(f"{d} holds a result that "
                        + ("did not converge (status " + str(sol.get("status")) + ")" if sol.get("status") != "optimal"
                           else "converged but is not verified (failed checks: " + failed + ")")
                        + ": what is drawn is not an answer")
    return Run(directory=d, traj=traj, solution=sol, urdf=urdf, warnings=tuple(warnings))


# 3-D: the columns the leg swap negates (y → −y: the base's lateral motion, roll and yaw, the
# lateral force; the quaternion's x and z), besides the joints not about the pitch axis
MIRRORED_3D = tuple(f"{p}base_{c}" for p in ("", "v_", "a_") for c in ("y", "roll", "yaw")) + (
    "grf_y", "base_qx", "base_qz")


def step(run: Run, k: int) -> dict:
    """Columns of step ``k`` (k = 0 is the solved step): time shifted by kT,
    base_x by kS, and for odd k (but in a hop) every joint column taken from its mirror joint
    and the stance foot swapped.  In 3-D an odd step is the leg swap's mirror image: the
    columns of ``MIRRORED_3D`` and of the joints not about the pitch axis negated, and base_y
    shifted by the step's lateral offset, base_y(T) + base_y(0) (from the periodicity
    q₀ = K (q_T − S e_x − σ w e_y)).  Adds ``step`` (k per row)."""
    tr, S, T = run.traj, run.step_length, run.step_period
    out = {name: np.array(col, copy=True) for name, col in tr.items()}
    out["t"] = tr["t"] + k * T
    out["base_x"] = tr["base_x"] + k * S
    if k % 2 and run.swaps:
        sign = run.mirror_signs
        for j, m in run.mirror.items():
            for p in ("q", "v", "a", "tau", "power"):
                if f"{p}_{m}" in tr:
                    out[f"{p}_{j}"] = np.array(tr[f"{p}_{m}"], copy=True) * (1.0 if p == "power" else sign[j])
        if run.three_d:
            for c in MIRRORED_3D:
                if c in tr:
                    out[c] = -np.asarray(tr[c], float)
            out["base_y"] = out["base_y"] + float(tr["base_y"][-1] + tr["base_y"][0])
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
    return run.stance_foot if k % 2 == 0 or not run.swaps else run.other_foot(run.stance_foot)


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
