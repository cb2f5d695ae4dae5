"""The figures of a sweep (``gaitopt sweep-plot``), from its rows (sweep/store.py: one per point).

- ``sweep_cost_<cost>``: per cost minimised, its cost of transport (P / (m g v)) and mean power
  against the swept variable, one line per gait (and per value of the other swept axes); points
  that converged and verified filled, the others hollow; lines and the walk–run crossover only
  through verified points.  The crossover is where run's cost of transport falls below walk's
  (linear interpolation between the neighbouring common values), one per walk–run pair that agree
  on the other swept axes (a ``--stride fixed,optimal`` sweep: one per stride).
- ``sweep_envelope_<joint>``: per joint, the peak |torque| against the peak |speed| of every point
  (the demands a drive's torque–speed curve must cover) and the RMS torque against the swept variable.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from . import style
from .style import plt

GAIT_COLOURS = {"walk": "#1f4e9c", "run": "#b2182b"}
OTHER_COLOURS = ("#2a9d8f", "#e9c46a", "#8e44ad", "#555555", "#f4a261")
EXCLUDED = ("gait.kind", "cost.name")   # drawn as series, not as the swept variable
NOT_X = EXCLUDED + ("gait.stride",)     # names: never along x (a stride is a series of its own)


def x_key(axes: list[str], rows: list[dict]) -> str:
    """The column drawn along x: the first numeric swept variable that takes several values in
    ``rows``, else the first numeric one (speed as speed_m_s)."""
    keys = ["speed_m_s" if k == "speed" else k for k in axes if k not in NOT_X] or ["speed_m_s"]
    return next((k for k in keys if len({r.get(k) for r in rows}) > 1), keys[0])


def x_label(key: str) -> str:
    return {"speed_m_s": "speed v [m/s]", "gait.step_length": "step length S [m]",
            "gait.step_period": "step period T [s]"}.get(key, key)


def crossover(walk: list[tuple[float, float]], run: list[tuple[float, float]]) -> float | None:
    """The smallest x at which run's value falls to walk's, from their (x, value) points at the
    x both have (linear between neighbours); None where they do not cross."""
    def key(x):                  # the same swept value computed two ways (S/T) is the same x
        return round(float(x), 9)
    w, r = {key(x): y for x, y in walk}, {key(x): y for x, y in run}
    xs = sorted(set(w) & set(r))
    d = [r[x] - w[x] for x in xs]
    for i in range(1, len(xs)):
        if d[i - 1] > 0 >= d[i]:
            return xs[i - 1] + (xs[i] - xs[i - 1]) * d[i - 1] / (d[i - 1] - d[i])
    return None


def _series(rows: list[dict], axes: list[str], xk: str) -> dict[tuple, list[dict]]:
    """Rows grouped by gait and every swept axis but x, each group in increasing x."""
    others = [k for k in axes if (("speed_m_s" if k == "speed" else k) != xk) and k not in EXCLUDED]
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        groups.setdefault((r["gait"], *(r.get(k) for k in others)), []).append(r)
    return {k: sorted(v, key=lambda r: r[xk]) for k, v in groups.items()}, others


def _label(key: tuple, others: list[str]) -> str:
    return ", ".join([key[0], *(f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}"
                                for k, v in zip(others, key[1:]))])


def _draw(ax, rows, xk, yk, colour, label):
    x = np.array([r[xk] for r in rows], float)
    y = np.array([r.get(yk, np.nan) if r.get(yk) is not None else np.nan for r in rows], float)
    ok = np.array([bool(r["ok"]) for r in rows])
    if ok.any():
        ax.plot(x[ok], y[ok], "-", color=colour, label=label)
        ax.plot(x[ok], y[ok], "o", color=colour, ms=4)
    if (~ok).any():
        ax.plot(x[~ok], y[~ok], "o", mfc="none", mec=colour, ms=5, label=f"{label}: not verified")


@style.styled
def cost_figure(rows: list[dict], axes: list[str], cost: str, unit: str, leg_length: float | None,
                gravity: float | None):
    xk = x_key(axes, rows)
    groups, others = _series(rows, axes, xk)
    power = unit == "W"
    fig, axs = plt.subplots(2 if power else 1, 1, figsize=(8, 7 if power else 3.8), sharex=True, squeeze=False)
    axs = axs[:, 0]
    extra = iter(OTHER_COLOURS)
    colours = {}
    for key in groups:
        colours[key] = GAIT_COLOURS.get(key[0]) if len(groups) <= 2 else None
        colours[key] = colours[key] or next(extra, "#333333")
    panels = ([(f"cot.{cost}", f"cost of transport ({cost}) [-]"), (f"cost.{cost}", f"mean {cost} power [W]")]
              if power else [(f"cost.{cost}", f"{cost} [{unit}]")])
    for ax, (yk, ylabel) in zip(axs, panels):
        for key, rs in groups.items():
            _draw(ax, rs, xk, yk, colours[key], _label(key, others))
        ax.set_ylabel(ylabel)
    title = [f"minimising {cost}"]
    walk = [k for k in groups if k[0] == "walk"]
    pairs = [(w, r) for w in walk for r in groups if r[0] == "run" and r[1:] == w[1:]]
    styles = iter(((0, (4, 2)), (0, (1, 1.5)), (0, (6, 2, 1, 2)), "-."))
    for w, r in pairs if power else ():
        pts = {g: [(row[xk], row[f"cot.{cost}"]) for row in groups[k] if row["ok"]] for g, k in (("walk", w),
                                                                                          ("run", r))}
        v = crossover(pts["walk"], pts["run"])
        which = f" ({_label(('', *w[1:]), others).lstrip(', ')})" if len(pairs) > 1 else ""
        if v is not None:
            dash = next(styles, ":")
            for ax in axs:
                ax.axvline(v, color="#000000", linestyle=dash, linewidth=1.0)
            fr = ""
            if xk == "speed_m_s" and leg_length and gravity:
                fr = f", Froude number v²/(g l) = {v * v / (gravity * leg_length):.2f}"
            title.append(f"run cheaper than walk above {v:.3g}{' m/s' if xk == 'speed_m_s' else ''}{fr}{which}")
        else:
            title.append(f"walk and run do not cross (verified points){which}")
    axs[0].set_title(title[0] + "".join("\n" + t for t in title[1:]), fontsize="medium")
    axs[0].legend(loc="best")
    axs[-1].set_xlabel(x_label(xk))
    fig.tight_layout()
    return fig


@style.styled
def envelope_figure(rows: list[dict], axes: list[str], joint: str):
    xk = x_key(axes, rows)
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
    for gait in sorted({r["gait"] for r in rows}):
        rs = [r for r in rows if r["gait"] == gait and r.get(f"{joint}.peak_torque_Nm") is not None]
        if not rs:
            continue
        c = GAIT_COLOURS.get(gait, "#333333")
        ok = np.array([bool(r["ok"]) for r in rs])
        w = np.array([r[f"{joint}.peak_speed_rad_s"] for r in rs])
        t = np.array([r[f"{joint}.peak_torque_Nm"] for r in rs])
        rms = np.array([r[f"{joint}.rms_torque_Nm"] for r in rs])
        x = np.array([r[xk] for r in rs], float)
        for ax, xs, ys in ((a, w, t), (b, x, rms)):
            if ok.any():
                ax.plot(xs[ok], ys[ok], "o", color=c, ms=4, label=gait)
            if (~ok).any():
                ax.plot(xs[~ok], ys[~ok], "o", mfc="none", mec=c, ms=5, label=f"{gait}: not verified")
    ok_rows = [r for r in rows if r["ok"] and r.get(f"{joint}.peak_torque_Nm") is not None]
    if ok_rows:
        tmax = max(r[f"{joint}.peak_torque_Nm"] for r in ok_rows)
        wmax = max(r[f"{joint}.peak_speed_rad_s"] for r in ok_rows)
        a.plot([0, wmax, wmax], [tmax, tmax, 0], color="#000000", linewidth=0.9, linestyle=(0, (4, 2)),
               label=f"envelope (verified): {tmax:.4g} N m, {wmax:.4g} rad/s")
    a.set_xlabel("peak |joint speed| [rad/s]")
    a.set_ylabel("peak |joint torque| [N m]")
    a.set_xlim(left=0)
    a.set_ylim(bottom=0)
    a.set_title(f"{joint}: demands of every point")
    a.legend(loc="best")
    b.set_xlabel(x_label(xk))
    b.set_ylabel("RMS torque [N m]")
    b.set_title(f"{joint}: RMS torque")
    fig.tight_layout()
    return fig


def joints_of(rows: list[dict]) -> list[str]:
    seen: list[str] = []
    for r in rows:
        for k in r:
            if k.endswith(".peak_torque_Nm") and k[: -len(".peak_torque_Nm")] not in seen:
                seen.append(k[: -len(".peak_torque_Nm")])
    return seen


def write_sweep_plots(rows: list[dict], axes: list[str], out_dir, formats=("png",), dpi: int = 120,
                      leg_length: float | None = None, gravity: float | None = None) -> list[Path]:
    from ..costs import UNITS

    out = Path(out_dir)
    paths = []
    for cost in sorted({r["cost"] for r in rows}):
        rs = [r for r in rows if r["cost"] == cost]
        fig = cost_figure(rs, axes, cost, UNITS[cost], leg_length, gravity)
        paths += style.save(fig, out / f"sweep_cost_{cost}", formats, dpi)
    for j in joints_of(rows):
        paths += style.save(envelope_figure(rows, axes, j), out / f"sweep_envelope_{style.file_stem(j)}", formats, dpi)
    return paths
