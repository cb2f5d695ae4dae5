"""Dense samples of a collocation solution (Hermite–Simpson interpolants).

On each interval the derivative is the quadratic through its values at the
knot, midpoint and next knot; the state is its integral (Kelly 2017, §4.2).
Controls and contact forces are quadratic.  Exact at knots and midpoints.
"""
from __future__ import annotations

import numpy as np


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
    """Samples at ``per_interval`` evenly spaced points per interval plus the
    phase's final point.  ``ph`` holds arrays on the 2N+1 collocation points."""
    P = ph["q"].shape[1]
    N = (P - 1) // 2
    h = duration / N
    s = np.arange(per_interval) / per_interval
    cols = {k: [] for k in ("t", "q", "v", "a", "tau", "f")}
    for k in range(N):
        i0, im, i1 = 2 * k, 2 * k + 1, 2 * k + 2
        cols["t"].append(t0 + (k + s) * h)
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
    P = ph["tau"].shape[1]
    N = (P - 1) // 2
    h = duration / N

    def tau(t):
        x = np.clip((t - t0) / h, 0.0, N - 1e-12)
        k = int(x)
        s = np.array([x - k])
        return _quad(ph["tau"][:, 2 * k], ph["tau"][:, 2 * k + 1], ph["tau"][:, 2 * k + 2], s)[:, 0]
    return tau
