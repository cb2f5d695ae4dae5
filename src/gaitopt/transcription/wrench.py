"""A 3-D flat foot's contact wrench in the NLP (models/floating.py; docs/feet.md "Flat feet in 3-D").

A flat foot on the ground in 3-D takes a wrench (f_x, f_y, f_z, m_x, m_y, m_z) at its sole point c
(the foot frame's origin on the sole's plane), in world axes, which are the pinned foot frame's.
A vertical load f_z at (d_x, d_y) from c has the moment (d_y f_z, −d_x f_z, 0) about c, so the
centre of pressure is (x, y) = (−m_y / f_z, m_x / f_z) from c, and the rectangle of the sole
(heel x ≤ x ≤ toe x, |y| ≤ w/2, in the foot frame) and the yaw friction torque's bound
(|m_z| ≤ μ_t f_z, μ_t ``robot.sole.yaw_friction``, in m) are six rows linear in the wrench, each
≥ 0 (:func:`wrench_rows`):

    m_y + toe_x f_z,   −m_y − heel_x f_z,   w/2 f_z − m_x,   w/2 f_z + m_x,   μ_t f_z − m_z,   μ_t f_z + m_z

(with f_z ≥ 0, the variables' bound).  The tangential force keeps to the smooth cone of
transcription/soles.py.  The rows are linear, so kept at the knots and at each interval's middle
Bézier control point of the force's quadratic they hold on the whole curve (convex hull, as the
friction cone between the points).  The yaw torque is bounded about c, not about the centre of
pressure (Crocoddyl's WrenchCone bounds it about the centre of pressure, a bilinear row).
"""
from __future__ import annotations

import casadi as cs
import numpy as np

from ..models.dynamics import ContactLayout

ROWS = ("cop_toe", "cop_heel", "cop_left", "cop_right", "yaw_pos", "yaw_neg")


def wrench_rows(f, sole, yaw_friction: float, layout: ContactLayout):
    """The six rows ≥ 0 (module docstring) of one contact's wrench rows ``f`` (casadi or numpy,
    rows first) for ``sole`` (heel x, heel z, toe x, toe z, width)."""
    hx, tx, w = sole[0], sole[2], sole[4]
    fz = f[layout.normal[0]]
    mx, my, mz = (f[r] for r in layout.moment)
    rows = [my + tx * fz, -my - hx * fz, w / 2 * fz - mx, w / 2 * fz + mx,
            yaw_friction * fz - mz, yaw_friction * fz + mz]
    if isinstance(f, np.ndarray):
        return np.stack(rows)
    return cs.vertcat(*rows)


def between_rows(st, name: str, j: int, N: int, layout: ContactLayout, nd: int, sole, yaw_friction: float,
                 releasing) -> None:
    """The wrench rows of the phase's j-th contact at its knots (not the last one of a contact that
    lifts off there: its wrench is fixed at zero by the lift-off rows) and at each interval's middle
    Bézier control point 2 f_m − (f_k + f_{k+1})/2: ``NAME.wrench``."""
    if not layout.moment:
        return
    P = 2 * N + 1
    rows = list(range(nd * j, nd * j + nd))
    tag = "" if j == 0 else f"_{j}"
    knots = np.arange(0, P - 1, 2) if j in releasing else np.arange(0, P, 2)
    st.piece(f"{name}_wrench{tag}", [(f"{name}.f", knots, rows)], len(knots), lambda v, p, cc, name=name: (
        [(f"{name}.wrench", wrench_rows(v[0], sole, yaw_friction, layout), 0.0, np.inf)], None))
    iv = np.arange(N)
    st.piece(f"{name}_wrench_between{tag}",
             [(f"{name}.f", 2 * iv, rows), (f"{name}.f", 2 * iv + 1, rows), (f"{name}.f", 2 * iv + 2, rows)], N,
             lambda v, p, cc, name=name: (
                 [(f"{name}.wrench", wrench_rows(2 * v[1] - (v[0] + v[2]) / 2, sole, yaw_friction, layout),
                   0.0, np.inf)], None))


def margins(f: np.ndarray, sole, yaw_friction: float, layout: ContactLayout, least: float = 1e-3):
    """One contact's wrench samples ``f`` (6 × n) as (the centre of pressure's least distance to the
    sole's heel or toe edge (m), to its side edges (m), |m_z| / (μ_t f_z)), each a row of n, NaN
    where the foot bears less than ``least`` (N); a negative margin is outside the sole."""
    fz = f[layout.normal[0]]
    r = wrench_rows(f, sole, yaw_friction, layout)
    with np.errstate(invalid="ignore", divide="ignore"):
        mx_ = np.minimum(r[0], r[1]) / fz
        my_ = np.minimum(r[2], r[3]) / fz
        yaw = np.abs(f[layout.moment[2]]) / (yaw_friction * fz) if yaw_friction > 0 else np.where(
            np.abs(f[layout.moment[2]]) > 0, np.inf, 0.0)
    loaded = fz >= least
    return tuple(np.where(loaded, a, np.nan) for a in (mx_, my_, yaw))
