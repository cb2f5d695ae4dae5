"""Stick-figure snapshots of the running motion (the paper's Fig. 7).

Snapshots are drawn at their true x positions (or spread further apart by
``spread`` metres per snapshot), with the ground line, the stance foot
marked, and the centre-of-mass path over the whole interval.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.lines import Line2D

from . import style
from .data import Run, stance_foot_of_step, state_at
from .kinematics import StickModel

FEET_MARKER = dict(marker="^", markersize=8, markeredgecolor="k", markeredgewidth=0.8, linestyle="none")


def figure_lines(model: StickModel, q, *, stance: str | None, dx: float = 0.0, alpha: float = 1.0,
                 lw: float = 2.2, zorder: int = 3, view: str = "side") -> list[tuple[list, list, dict]]:
    """The lines of one stick figure for ``q`` in ``view`` shifted by ``dx`` along its
    horizontal axis: (xs, ys, matplotlib keywords) for each link, the base point and the
    stance foot's marker."""
    lines = []
    for child, a, b in model.segments(q, view):
        if np.allclose(a, b):
            continue
        colour = style.TORSO_COLOUR if child == model.base else style.leg_colour(child)
        lines.append(([a[0] + dx, b[0] + dx], [a[1], b[1]],
                      dict(color=colour, lw=lw, alpha=alpha, solid_capstyle="round", zorder=zorder)))
    p = model.points(q, view)
    lines.append(([p[model.base][0] + dx], [p[model.base][1]],
                  dict(marker="o", linestyle="none", color=style.TORSO_COLOUR, markersize=3.5, alpha=alpha,
                       zorder=zorder + 1)))
    if stance and stance in p:
        lines.append(([p[stance][0] + dx], [p[stance][1]],
                      dict(color=style.leg_colour(stance), alpha=alpha, zorder=zorder + 2, **FEET_MARKER)))
    return lines


def draw_figure(ax, model: StickModel, q, *, stance: str | None, dx: float = 0.0, alpha: float = 1.0,
                lw: float = 2.2, zorder: int = 3, view: str = "side") -> list:
    """Draw one stick figure for ``q`` in ``view`` shifted by ``dx``; returns the artists."""
    artists = []
    for xs, ys, kw in figure_lines(model, q, stance=stance, dx=dx, alpha=alpha, lw=lw, zorder=zorder, view=view):
        artists += ax.plot(xs, ys, **kw)
    return artists


def draw_ground(ax, x0: float, x1: float) -> None:
    """Ground line z = 0 with hatch ticks below it."""
    ax.axhline(0.0, color=style.GROUND_COLOUR, lw=1.2, zorder=1)
    ticks = np.arange(np.floor(x0 * 20) / 20, x1, 0.05)
    segs_x = np.ravel([[t, t - 0.025, np.nan] for t in ticks])
    segs_z = np.ravel([[0.0, -0.025, np.nan] for _ in ticks])
    ax.plot(segs_x, segs_z, color=style.GROUND_COLOUR, lw=0.6, zorder=1)


@style.styled
def snapshots_figure(run: Run, count: int = 1, frames: int = 9, spread: float = 0.2,
                     model: StickModel | None = None):
    """``frames`` snapshots evenly spaced in time over ``count`` steps (both ends included)."""
    model = model or run.model
    T = run.step_period
    times = np.linspace(0.0, count * T, frames)
    times[-1] -= 1e-9  # the last snapshot: just before landing
    states = [state_at(run, float(t)) for t in times]
    pts = [model.points(q) for q, _, _ in states]
    xs = [p[model.base][0] + i * spread for i, p in enumerate(pts)]
    tops = [p["torso_top"] + np.array([i * spread, 0.0]) for i, p in enumerate(pts)]
    lo, hi = min(xs) - 0.45, max(xs) + 0.45
    ztop = max(t[1] for t in tops) + 0.12
    width = 7.0
    height = min(6.0, 1.3 + (width - 0.9) * (ztop + 0.06) / (hi - lo))
    if model.three_d:           # the front view beside the side view
        fig = style.plt.figure(figsize=(width + 2.2, max(height, 2.6)), layout="constrained")
        ax, front = fig.subplots(1, 2, width_ratios=[width, 2.0])
        _front_view(front, run, model, states, ztop)
    else:
        fig, (ax,) = style.figure(width, height)
    gap = np.min(np.diff([t[0] for t in tops])) if frames > 1 else 1.0
    for i, (t, (q, k, phase)) in enumerate(zip(times, states)):
        stance = stance_foot_of_step(run, k) if run.is_pinned(phase) else None
        shade = 0.35 + 0.65 * (i + 1) / frames
        draw_figure(ax, model, q, stance=stance, dx=i * spread, alpha=shade, lw=2.0)
        if gap > 0.14 or i in (0, frames - 1):
            ax.text(tops[i][0], tops[i][1] + 0.03, f"{t:.2f} s", ha="center", va="bottom",
                    fontsize=7.5, color="#444444")
    # centre-of-mass path (dense, true positions plus the same spread interpolated in time)
    tt = np.linspace(0.0, count * T - 1e-9, 60 * count)
    com = np.array([model.com(state_at(run, float(t))[0]) for t in tt])
    shift = np.interp(tt, times, np.arange(frames) * spread)
    ax.plot(com[:, 0] + shift, com[:, 1], color="#1b7837", lw=1.2, ls=(0, (3, 1.5)), zorder=5)
    snap_com = np.array([model.com(state_at(run, float(t))[0]) for t in times])
    ax.plot(snap_com[:, 0] + np.arange(frames) * spread, snap_com[:, 1], "o", color="#1b7837",
            markersize=3.5, zorder=6)
    draw_ground(ax, lo, hi)
    ax.set_xlim(lo, hi)
    ax.set_ylim(-0.06, ztop)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x [m]" + (f"  (snapshots spread by {spread:g} m each)" if spread else ""))
    ax.set_ylabel("z [m]")
    g = run.solution["config"]["gait"]
    gait = {"walk": "Walking", "run": "Running"}.get(run.solution.get("gait", "run"), "Gait")
    ax.set_title(f"{gait} snapshots every {times[1] - times[0] if frames > 1 else 0:.4g} s "
                 f"(S = {g['step_length']:g} m, T = {g['step_period']:g} s)", loc="left")
    handles = [Line2D([], [], color=style.TORSO_COLOUR, lw=2.2, label="body (base link)"),
               Line2D([], [], color=style.LEG_COLOURS["left"][0], lw=2.2, label="left leg"),
               Line2D([], [], color=style.LEG_COLOURS["right"][0], lw=2.2, label="right leg"),
               Line2D([], [], color="#888888", label="stance foot", **FEET_MARKER),
               Line2D([], [], color="#1b7837", lw=1.2, ls=(0, (3, 1.5)), marker="o", markersize=3.5,
                      label="centre of mass")]
    fig.legend(handles=handles, loc="outside lower center", ncols=5, frameon=False)
    ax.grid(False)
    return fig


def _front_view(ax, run: Run, model: StickModel, states, ztop: float) -> None:
    """Every snapshot seen from the front (y left, z up; the viewer looks along −x), overlaid:
    the lateral sway and the legs' abduction."""
    frames = len(states)
    for i, (q, k, phase) in enumerate(states):
        stance = stance_foot_of_step(run, k) if run.is_pinned(phase) else None
        draw_figure(ax, model, q, stance=stance, alpha=0.25 + 0.75 * (i + 1) / frames, lw=1.6, view="front")
    ys = [v[0] for q, _, _ in states for v in model.points(q, "front").values()]
    half = max(0.15, max(abs(min(ys)), abs(max(ys))) + 0.05)
    draw_ground(ax, -half, half)
    ax.set_xlim(half, -half)              # y left on the viewer's right: seen from the front
    ax.set_ylim(-0.06, ztop)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("y [m]  (front view)")
    ax.grid(False)


def write_snapshots(run: Run, out_dir: str | Path, count: int = 1, frames: int = 9, spread: float = 0.2,
                    formats=("png", "svg"), dpi: int = 150) -> list[Path]:
    fig = snapshots_figure(run, count, frames, spread)
    return style.save(fig, Path(out_dir) / "snapshots", formats, dpi)
