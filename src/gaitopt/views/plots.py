"""Time plots of a solved gait (the paper's Figs. 3–6, plus contact force and base motion).

Every plot: time on the x axis over ``steps`` steps (more than one by the
left/right symmetry), one line per joint with a legend, the stance phases
shaded, the landing impacts marked, units on every axis.  Lines are broken at
each landing so the velocity jump of the impact shows as a jump (Fig. 4).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from . import style
from .data import Run, steps as run_steps

# name → (column prefix, y label, title)
JOINT_PLOTS = {
    "joint_angles": ("q", "joint angle [rad]", "Joint angles"),
    "joint_velocities": ("v", "joint angular velocity [rad/s]", "Joint angular velocities"),
    "joint_torques": ("tau", "joint torque [N m]", "Joint torques"),
    "joint_powers": ("power", "joint power [W]", "Joint powers"),
}
PLOTS = (*JOINT_PLOTS, "ground_reaction_force", "base_motion")


def _broken(cols: dict) -> dict:
    """Insert a NaN row after the last row of every step but the last (lines break at landings)."""
    k = cols["step"]
    cut = np.flatnonzero(np.diff(k) != 0) + 1
    out = {}
    for name, c in cols.items():
        if c.dtype.kind in "fi":
            out[name] = np.insert(c.astype(float), cut, np.nan)
        else:
            out[name] = np.insert(c, cut, "")
    return out


def _phases(ax, run: Run, count: int) -> list:
    """Shade the phases with a pinned foot, mark the landing impacts (the step's and those within it);
    return legend handles."""
    T = run.step_period
    for k in range(count):
        for p in run.phases:
            if p["contacts"]:
                ax.axvspan(k * T + p["start_s"], k * T + p["start_s"] + p["duration_s"],
                           color=style.STANCE_SHADE, lw=0, zorder=0)
    # the touchdowns within a step (a skip's hop): a phase pinning a foot the phase before leaves free
    within = [b["start_s"] for a, b in zip(run.phases, run.phases[1:]) if set(b["contacts"]) - set(a["contacts"])]
    for k in range(count):
        for t in [k * T + t for t in within] + [(k + 1) * T]:
            ax.axvline(t, color=style.IMPACT_COLOUR, lw=1.0, ls=style.IMPACT_STYLE, zorder=1)
    ax.set_xlim(-0.01 * count * T, count * T * 1.015)
    ax.set_xlabel("time [s]")
    return [Patch(color=style.STANCE_SHADE, label="foot on the ground"),
            Line2D([], [], color=style.IMPACT_COLOUR, lw=1.0, ls=style.IMPACT_STYLE, label="landing impact")]


def _title(run: Run, what: str, count: int) -> str:
    g = run.solution["config"]["gait"]
    n = f"{count} steps" if count > 1 else "one step"
    return f"{what} over {n} (S = {g['step_length']:g} m, T = {g['step_period']:g} s, α = {run.alpha:.3f})"


def _legend(fig, handles, ncols=None):
    fig.legend(handles=handles, loc="outside lower center", ncols=ncols or min(len(handles), 6),
               frameon=False, handlelength=2.6, columnspacing=1.4)


@style.styled
def joint_plot(run: Run, name: str, count: int = 1):
    """One of the paper's Figs. 3–6: ``name`` in JOINT_PLOTS."""
    prefix, ylabel, what = JOINT_PLOTS[name]
    cols = _broken(run_steps(run, count))
    fig, (ax,) = style.figure(6.4, 3.8)
    styles = style.joint_styles(run.joints)
    handles = []
    for j in run.joints:
        (ln,) = ax.plot(cols["t"], cols[f"{prefix}_{j}"], zorder=3, **styles[j])
        handles.append(ln)
    handles += _phases(ax, run, count)
    ax.axhline(0, color="k", lw=0.6, zorder=2)
    ax.set_ylabel(ylabel)
    ax.set_title(_title(run, what, count), loc="left")
    _legend(fig, handles, ncols=3 if len(handles) > 4 else len(handles))
    return fig


@style.styled
def grf_plot(run: Run, count: int = 1):
    """Ground reaction force on the stance foot with the friction-cone bound ±μ F_z."""
    cols = _broken(run_steps(run, count))
    mu = run.mu
    t, fx, fz = cols["t"], cols["grf_x"], cols["grf_z"]
    fig, (ax,) = style.figure(6.4, 3.8)
    h = [ax.plot(t, fz, color="#1b7837", label="normal $F_z$", zorder=3)[0],
         ax.plot(t, fx, color="#762a83", label="tangential $F_x$", zorder=3)[0]]
    if "grf_y" in cols:          # 3-D: the lateral force (the cone bounds √(F_x² + F_y²))
        h.append(ax.plot(t, cols["grf_y"], color="#e08214", label="lateral $F_y$", zorder=3)[0])
    ax.fill_between(t, -mu * fz, mu * fz, color="#762a83", alpha=0.12, lw=0, zorder=1)
    h.append(ax.plot(t, mu * fz, color="#762a83", lw=1.0, ls=(0, (2, 2)), zorder=2,
                     label=f"friction cone $\\pm\\mu F_z$ (μ = {mu:g})")[0])
    ax.plot(t, -mu * fz, color="#762a83", lw=1.0, ls=(0, (2, 2)), zorder=2)
    h += _phases(ax, run, count)
    ax.axhline(0, color="k", lw=0.6, zorder=2)
    ax.set_ylabel("ground reaction force [N]")
    ax.set_title(_title(run, "Ground reaction force", count), loc="left")
    _legend(fig, h, ncols=3)
    return fig


@style.styled
def base_plot(run: Run, count: int = 1):
    """Base (hip) height and torso pitch; in 3-D also the lateral position and the roll and yaw."""
    cols = _broken(run_steps(run, count))
    three_d = run.three_d
    fig, axes = style.figure(6.4, 8.0 if three_d else 4.6, nrows=4 if three_d else 2)
    az, ap = axes[0], axes[1]
    az.plot(cols["t"], cols["base_z"], color=style.TORSO_COLOUR, zorder=3)
    ap.plot(cols["t"], cols["base_pitch"], color=style.TORSO_COLOUR, zorder=3)
    h = _phases(az, run, count)
    for a in axes[1:]:
        _phases(a, run, count)
    for a in axes[:-1]:
        a.set_xlabel("")
    if three_d:
        ay, ar = axes[2], axes[3]
        ay.plot(cols["t"], cols["base_y"], color=style.TORSO_COLOUR, zorder=3)
        ay.set_ylabel("lateral $y$ [m]")
        ar.plot(cols["t"], cols["base_roll"], color="#b2182b", zorder=3, label="roll")
        ar.plot(cols["t"], cols["base_yaw"], color="#2166ac", ls=(0, (4, 1.5)), zorder=3, label="yaw")
        ar.set_ylabel("roll, yaw [rad]")
        ar.legend(fontsize=7, loc="best", frameon=False)
    az.set_xlabel("")
    az.set_ylabel("hip height $z$ [m]")
    ap.set_ylabel("torso pitch [rad]")
    az.set_title(_title(run, "Base motion", count), loc="left")
    _legend(fig, h, ncols=2)
    return fig


def build(run: Run, name: str, count: int = 1):
    """The figure ``name`` (one of PLOTS)."""
    if name in JOINT_PLOTS:
        return joint_plot(run, name, count)
    if name == "ground_reaction_force":
        return grf_plot(run, count)
    if name == "base_motion":
        return base_plot(run, count)
    raise KeyError(name)


def write_plots(run: Run, out_dir: str | Path, count: int = 1, formats=("png", "svg"),
                dpi: int = 150, names=PLOTS) -> list[Path]:
    """Write every plot as OUT/<name>.<fmt>; returns the paths."""
    paths = []
    for name in names:
        paths += style.save(build(run, name, count), Path(out_dir) / name, formats, dpi)
    return paths
