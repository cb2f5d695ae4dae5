"""Each joint's operating points against its drive: the torque–speed figures of ``gaitopt
plot`` (``torque_speed_<joint>.png``) and the margins of ``gaitopt check-drives``.

From a written result only (views/data.py).  A joint's motion over one stride is its own
samples in the solved step followed by its mirror joint's (the next step, legs swapped:
data.steps), so the peaks and the RMS (thermal) figures cover everything the joint does.
The envelope and the margins are results/drives.py's.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..config import Drive, effective_drive
from ..errors import ConfigError
from ..results.drives import CHECKS, TOLERANCE, Check, drive_check, envelope, worst
from .data import Run, steps as run_steps

STRIDE_STEPS = 2
FLIGHT_COLOUR = "#1b7837"
SHORT_NAMES = {"peak_torque": "peak torque", "rms_torque": "RMS torque", "peak_speed": "speed",
               "peak_voltage": "voltage"}


@dataclass(frozen=True)
class JointDrive:
    """One joint's drive as the figures and the check use it."""

    joint: str
    type: str                 # the actuator type (robot.<type> / robot.actuators.<type>)
    name: str | None          # the [robot.drives] table it names (None: the placeholder Drive())
    drive: Drive
    solved_drive: Drive       # the drive the gait was solved with (its reflected inertia is in τ)


def _config(run: Run):
    from ..config import from_dict

    try:
        return from_dict(run.solution["config"])
    except ConfigError as exc:
        raise ConfigError("DIR", f"{str(run.directory / 'solution.json')!r} holds a config this gaitopt does not "
                          f"accept ({exc})") from None


def actuator_table(run: Run, cfg, types: set[str]) -> dict:
    """Actuator type → Actuator as solved: the config's tables, and for a URDF robot whose
    types take their limits from the URDF's ``<limit>`` (no table in the config) the robot's
    descriptor, its URDF read where the config names it or else the run's own robot.urdf."""
    from ..problem.robot import describe

    r = cfg.robot
    table = {"hip": r.hip, "knee": r.knee, **dict(r.actuators)}
    if not r.urdf or types <= set(table):
        return table
    try:
        described = describe(r, run.directory)
    except ConfigError:
        try:
            described = describe(replace(r, urdf=str(run.directory / "robot.urdf")))
        except ConfigError as exc:
            raise ConfigError("DIR", f"the actuator limits of {str(run.directory / 'solution.json')!r} come from "
                              f"its URDF, which cannot be read ({exc})") from None
    return {**table, **described.actuator_table}


def joint_drives(run: Run, substitutes: dict[str, tuple[str, Drive]] | None = None) -> dict[str, JointDrive]:
    """Joint → its drive (config.effective_drive of its actuator type); ``substitutes``: type →
    (name, Drive) checked instead of the one solved with."""
    cfg = _config(run)
    r = cfg.robot
    given = dict(run.solution.get("joint_types") or {})
    table = actuator_table(run, cfg, set(given.get(j, "knee" if "knee" in j else "hip") for j in run.joints))
    out = {}
    substitutes = substitutes or {}
    for j in run.joints:
        t = given.get(j, "knee" if "knee" in j else "hip")
        if t not in table:
            raise ConfigError("DIR", f"solution.json names actuator type {t!r} for joint {j!r}, which its config "
                              "does not define")
        solved = effective_drive(r, table[t])
        name, drive = table[t].drive, solved
        if t in substitutes:
            name, drive = substitutes[t]
        out[j] = JointDrive(j, t, name, drive, solved)
    return out


def actuator_types(run: Run) -> list[str]:
    given = dict(run.solution.get("joint_types") or {})
    return list(dict.fromkeys(given.get(j, "knee" if "knee" in j else "hip") for j in run.joints))


@dataclass(frozen=True)
class Stride:
    """One joint over a stride: times, speeds, torques (adjusted for a substitute's rotor) and labels."""

    t: np.ndarray
    omega: np.ndarray
    tau: np.ndarray
    phase: np.ndarray          # "stance" / "flight" ... (the csv's phase column)
    foot: np.ndarray           # the stance foot of the row ("" in flight)


def stride(run: Run, jd: JointDrive) -> Stride:
    """``jd.joint`` over one stride.  With a drive other than the one solved with, the torque
    is what the same motion asks of it: τ + (G'² J_m' − G² J_m)·q̈ (its rotor's reflected
    inertia for the solved one's; the landing impact is not re-solved)."""
    cols = run_steps(run, STRIDE_STEPS)
    j = jd.joint
    tau = np.asarray(cols[f"tau_{j}"], float)
    d_inertia = jd.drive.reflected_inertia - jd.solved_drive.reflected_inertia
    if d_inertia and f"a_{j}" in cols:
        tau = tau + d_inertia * np.asarray(cols[f"a_{j}"], float)
    foot = cols["stance_foot"] if "stance_foot" in cols else np.full(len(tau), "")
    return Stride(np.asarray(cols["t"], float), np.asarray(cols[f"v_{j}"], float), tau,
                  np.asarray(cols["phase"]).astype(str), np.asarray(foot).astype(str))


def check_joint(run: Run, jd: JointDrive) -> tuple[dict[str, Check], Stride]:
    s = stride(run, jd)
    return drive_check(jd.drive, s.t, s.omega, s.tau), s


def where(s: Stride, i: int) -> str:
    """'stance (left_foot down), t = 0.123 s of the stride' for sample ``i``."""
    ph = s.phase[i]
    foot = f" ({s.foot[i]} down)" if s.foot[i] else ""
    return f"{ph}{foot} at t = {s.t[i]:.3f} s of the stride"


# ------------------------------------------------------------------ the table

def check_rows(run: Run, substitutes=None) -> list[dict]:
    """Per joint: its drive, each check (demand, rating, margin) and where the worst point is."""
    rows = []
    for j, jd in joint_drives(run, substitutes).items():
        checks, s = check_joint(run, jd)
        w = worst(checks)
        rows.append({"joint": j, "type": jd.type, "drive": jd.name or "(placeholder)", "checks": checks,
                     "worst": w, "ok": all(c.ok for c in checks.values()),
                     "where": {k: where(s, c.index) for k, c in checks.items()}})
    return rows


def _pct(c: Check) -> str:
    m = c.margin
    return "not rated" if m is None else f"{100 * m:+.1f} %"


def format_check_table(rows: list[dict]) -> str:
    """Plain text: per joint a line of margins, then a line per shortfall saying where."""
    head = f"{'joint':14s} {'drive':22s}" + "".join(f" {CHECKS[k][0]:>24s}" for k in CHECKS) + "  verdict"
    lines = [head]
    for r in rows:
        cells = []
        for k in CHECKS:
            c = r["checks"][k]
            rating = "-" if c.rating is None else f"{c.rating:.4g}"
            cells.append(f" {f'{c.demand:.4g}/{rating} {_pct(c)}':>24s}")
        lines.append(f"{r['joint']:14s} {r['drive'][:22]:22s}" + "".join(cells)
                     + ("  ok" if r["ok"] else "  SHORT"))
    lines.append("each cell: demand/rating and margin (rating - demand)/rating; units: N m, N m, rad/s, V "
                 f"(at the joint, friction included; over one stride); down to -{100 * TOLERANCE:g} % counts as "
                 "at the rating")
    for r in rows:
        for k, c in r["checks"].items():
            if not c.ok:
                lines.append(f"{r['joint']}: {c.label} {c.demand:.4g} {c.unit} exceeds {c.rating:.4g} {c.unit} "
                             f"({_pct(c)}); worst at {r['where'][k]}"
                             + (" (the largest |τ+τ_f| of the stride)" if k == "rms_torque" else ""))
    return "\n".join(lines)


# ------------------------------------------------------------------ the figures

def _phase_labels(s: Stride) -> list[tuple[str, np.ndarray, str]]:
    """(label, mask, colour) per phase and stance foot, in order of appearance."""
    from . import style

    out, seen = [], []
    for ph, foot in zip(s.phase, s.foot):
        if (ph, foot) not in seen:
            seen.append((ph, foot))
    for ph, foot in seen:
        mask = (s.phase == ph) & (s.foot == foot)
        label = f"{ph}, {foot} on the ground" if foot else ph
        colour = style.leg_colour(foot) if foot else FLIGHT_COLOUR
        if foot and colour == style.TORSO_COLOUR:
            colour = "#e08214"
        out.append((label, mask, colour))
    return out


def _limits(values: np.ndarray, rating: float | None, floor: float) -> float:
    """Half-width of an axis: the data's extent, and the rating when it is not far beyond it."""
    v = values[np.isfinite(values)]
    m = max(float(np.max(np.abs(v))) if v.size else 0.0, floor)
    lim = 1.2 * m
    if rating is not None and math.isfinite(rating) and rating < 3 * m:
        lim = max(lim, 1.1 * rating)
    return lim


def torque_speed_figure(run: Run, jd: JointDrive):
    """The joint's operating points (ω, τ) over a stride, coloured by phase, on its drive's
    envelope through the gear (results/drives.envelope), with the RMS torque against the
    continuous rating."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    from . import style

    checks, s = check_joint(run, jd)
    d = jd.drive
    with style.plt.rc_context(style.RC):
        fig, (ax,) = style.figure(6.4, 4.6, sharex=False)
        wl = _limits(s.omega, d.no_load_speed, 1e-3)
        tl = _limits(s.tau, d.peak_torque, 1e-3)
        w = np.linspace(-wl, wl, 401)
        env = envelope(d, w)
        handles = []
        lo, hi = np.clip(env["lower"], -10 * tl, 10 * tl), np.clip(env["upper"], -10 * tl, 10 * tl)
        if np.isfinite(env["upper"]).any():
            ax.fill_between(w, lo, hi, where=hi >= lo, color="#d9f0d3", lw=0, zorder=0)
            handles.append(Patch(color="#d9f0d3", label="deliverable (peak current, voltage)"))
        lines = (("voltage", "#222222", "-", f"voltage ±{d.voltage:g} V" if d.voltage else ""),
                 ("peak", "#b2182b", (0, (6, 2)), f"peak ±k_t G i_peak = ±{d.peak_torque:.3g} N m"),
                 ("continuous", "#7b3294", (0, (2, 2)), f"continuous ±{d.continuous_torque:.3g} N m"))
        for key, colour, ls, label in lines:
            if f"{key}_upper" in env:
                if not (np.abs(env[f"{key}_upper"]) < tl).any() and not (np.abs(env[f"{key}_lower"]) < tl).any():
                    label += " (beyond the axes)"
                ax.plot(w, env[f"{key}_upper"], color=colour, ls=ls, lw=1.3, zorder=2)
                h, = ax.plot(w, env[f"{key}_lower"], color=colour, ls=ls, lw=1.3, zorder=2, label=label)
                handles.append(h)
        rms = checks["rms_torque"]
        ax.axhline(rms.demand, color="#555555", lw=1.0, ls=(0, (5, 1.5, 1.5, 1.5)), zorder=2)
        ax.axhline(-rms.demand, color="#555555", lw=1.0, ls=(0, (5, 1.5, 1.5, 1.5)), zorder=2)
        used = "" if rms.rating is None else f" = {100 * rms.demand / rms.rating:.0f} % of continuous"
        handles.append(Line2D([], [], color="#555555", lw=1.0, ls=(0, (5, 1.5, 1.5, 1.5)),
                              label=f"±RMS |τ+τ_f| {rms.demand:.3g} N m{used}"))
        ax.plot(s.omega, s.tau, color="#bbbbbb", lw=0.7, zorder=3)
        for label, mask, colour in _phase_labels(s):
            ax.scatter(s.omega[mask], s.tau[mask], s=9, color=colour, zorder=4, lw=0)
            handles.append(Line2D([], [], ls="", marker="o", ms=4, color=colour, label=label))
        bad = [c for c in checks.values() if not c.ok and c.name != "rms_torque"]
        if bad:
            c = min(bad, key=lambda c: c.margin)
            ax.scatter([s.omega[c.index]], [s.tau[c.index]], s=90, facecolor="none", edgecolor="k", lw=1.4,
                       zorder=5)
            handles.append(Line2D([], [], ls="", marker="o", ms=8, mfc="none", mec="k",
                                  label=f"worst: {c.label} {100 * c.margin:+.0f} %"))
        ax.axhline(0, color="k", lw=0.5, zorder=1)
        ax.axvline(0, color="k", lw=0.5, zorder=1)
        ax.set_xlim(-wl, wl)
        ax.set_ylim(-tl, tl)
        ax.set_xlabel("joint speed ω [rad/s]")
        ax.set_ylabel("joint torque τ [N m]")
        name = jd.name or "unnamed (the placeholder Drive(): no ratings)"
        w_ = worst(checks)
        verdict = ("no ratings to check" if w_ is None else
                   ("within every rating" if all(c.ok for c in checks.values()) else "SHORT: " + ", ".join(
                       f"{SHORT_NAMES[c.name]} {100 * c.margin:+.0f} %" for c in checks.values() if not c.ok)))
        ax.set_title(f"{jd.joint}, drive {name} (G = {d.gear_ratio:g}), one stride\n{verdict}", loc="left")
        fig.legend(handles=handles, loc="outside lower center", ncols=2, frameon=False, fontsize=8)
    return fig


def write_torque_speed(run: Run, out_dir: str | Path, formats=("png", "svg"), dpi: int = 150) -> list[Path]:
    """OUT/torque_speed_<joint>.<fmt> for every joint; returns the paths."""
    from . import style

    paths = []
    for j, jd in joint_drives(run).items():
        stem = Path(out_dir) / f"torque_speed_{style.file_stem(j)}"
        paths += style.save(torque_speed_figure(run, jd), stem, formats, dpi)
    return paths


def substitute(drives: dict[str, Drive], spec: str, types: list[str]) -> tuple[str, tuple[str, Drive]]:
    """``TYPE=NAME`` → (type, (name, drive)) from ``drives``; ConfigError naming --drive."""
    t, sep, name = spec.partition("=")
    t, name = t.strip(), name.strip()
    if not sep or not t or not name:
        raise ConfigError("--drive", f"{spec!r} is not TYPE=NAME (e.g. knee=ak80_9)")
    if t not in types:
        raise ConfigError("--drive", f"{t!r} is not an actuator type of this result; types: {', '.join(types)}")
    if name not in drives:
        raise ConfigError("--drive", f"no drive {name!r}; known: {', '.join(drives) or 'none'}")
    return t, (name, replace(drives[name]))
