"""Dense samples of a collocation solution (Hermite–Simpson interpolants).

On each interval the derivative is the quadratic through its values at the
knot, midpoint and next knot; the state is its integral (Kelly 2017, §4.2).
Controls and contact forces are quadratic.  Exact at knots and midpoints.

A phase's mesh may be non-uniform: ``ph["mesh"]`` (optional) holds the N+1
increasing knot positions normalised to [0, 1]; interval k spans
``[t0 + mesh[k]·D, t0 + mesh[k+1]·D]`` (D the phase duration) with its
midpoint (column 2k+1) at the centre.  Absent: ``linspace(0, 1, N+1)``.
"""
from __future__ import annotations

import numpy as np


def mesh(ph: dict) -> np.ndarray:
    """The phase's normalised knot positions (N+1 values from 0 to 1); checked."""
    N = (ph["q"].shape[1] - 1) // 2
    m = ph.get("mesh")
    if m is None:
        return np.linspace(0.0, 1.0, N + 1)
    m = np.array(m, float)
    if (m.shape != (N + 1,) or not np.all(np.isfinite(m)) or abs(m[0]) > 1e-9 or abs(m[-1] - 1) > 1e-9
            or np.any(np.diff(m) <= 0)):
        raise ValueError(f"mesh must hold {N + 1} increasing knot positions from 0 to 1 "
                         f"(one per knot of the {N} intervals), got shape {m.shape}")
    m[0], m[-1] = 0.0, 1.0
    return m


def knot_times(ph: dict, t0: float, duration: float) -> np.ndarray:
    """Times of the N+1 knots of the phase (s)."""
    return t0 + mesh(ph) * duration


def point_times(ph: dict, t0: float, duration: float) -> np.ndarray:
    """Times of the 2N+1 collocation points: knots and interval centres (s)."""
    tk = knot_times(ph, t0, duration)
    out = np.empty(2 * len(tk) - 1)
    out[0::2], out[1::2] = tk, (tk[:-1] + tk[1:]) / 2
    return out


def _quad(y0, ym, y1, s):
    """Quadratic through (0, y0), (1/2, ym), (1, y1) at s ∈ [0, 1]."""
    return (y0[:, None] * (2 * s - 1) * (s - 1) + ym[:, None] * 4 * s * (1 - s)
            + y1[:, None] * s * (2 * s - 1))


def _cubic(x0, d0, dm, d1, s, h):
    """x0 + ∫₀^{sh} quad(d) dt."""
    return x0[:, None] + h * (d0[:, None] * (s - 1.5 * s**2 + 2 / 3 * s**3)
                              + dm[:, None] * (2 * s**2 - 4 / 3 * s**3)
                              + d1[:, None] * (-0.5 * s**2 + 2 / 3 * s**3))


def sample_phase(ph: dict, t0: float, duration: float, per_interval: int) -> dict:
    """Samples at ``per_interval`` evenly spaced points per interval (of each
    interval's own length) plus the phase's final point.  ``ph`` holds arrays
    on the 2N+1 collocation points (and optionally its ``mesh``)."""
    tk = knot_times(ph, t0, duration)
    N = len(tk) - 1
    s = np.arange(per_interval) / per_interval
    cols = {k: [] for k in ("t", "q", "v", "a", "tau", "f")}
    for k in range(N):
        h = tk[k + 1] - tk[k]
        i0, im, i1 = 2 * k, 2 * k + 1, 2 * k + 2
        cols["t"].append(tk[k] + s * h)
        cols["q"].append(_cubic(ph["q"][:, i0], ph["v"][:, i0], ph["v"][:, im], ph["v"][:, i1], s, h))
        cols["v"].append(_cubic(ph["v"][:, i0], ph["a"][:, i0], ph["a"][:, im], ph["a"][:, i1], s, h))
        for key in ("a", "tau", "f"):
            cols[key].append(_quad(ph[key][:, i0], ph[key][:, im], ph[key][:, i1], s))
    cols["t"].append(np.array([t0 + duration]))
    for key in ("q", "v", "a", "tau", "f"):
        cols[key].append(ph[key][:, -1:])
    return {k: (np.concatenate(v) if k == "t" else np.hstack(v)) for k, v in cols.items()}


def controls(ph: dict, t0: float, duration: float):
    """τ(t) on the phase as a callable (the quadratic interpolant)."""
    tk = knot_times(ph, t0, duration)
    N = len(tk) - 1

    def tau(t):
        k = int(np.clip(np.searchsorted(tk, t, side="right") - 1, 0, N - 1))
        s = np.array([np.clip((t - tk[k]) / (tk[k + 1] - tk[k]), 0.0, 1.0)])
        return _quad(ph["tau"][:, 2 * k], ph["tau"][:, 2 * k + 1], ph["tau"][:, 2 * k + 2], s)[:, 0]
    return tau
