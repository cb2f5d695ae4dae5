"""A contact's rows in the NLP, for point feet and flat feet alike (models/dynamics.py's
:class:`~gaitopt.models.dynamics.ContactLayout`): which rows of a contact's force are tangential and
which normal, the friction cone on their sums, where a landing contact touches down, and the
centre-of-pressure rows of a flat foot between the collocation points.

A flat foot's force rows are (F_x at the heel, F_z at the heel, F_z at the toe): its centre of
pressure x_cop = (F_z,heel x_heel + F_z,toe x_toe) / (F_z,heel + F_z,toe) lies on the sole exactly
when both normal rows are ≥ 0, which the variables' bounds hold at the points and
:func:`cop_between_rows` between them.
"""
from __future__ import annotations

import casadi as cs
import numpy as np

from ..models.dynamics import ContactLayout


def normal_total(f, layout: ContactLayout):
    """The contact's normal force: the sum of its normal rows (casadi or numpy, rows first)."""
    out = f[layout.normal[0]]
    for r in layout.normal[1:]:
        out = out + f[r]
    return out


def tangential(f, layout: ContactLayout):
    """The contact's tangential force rows (a column of one in the plane, two in 3-D)."""
    if isinstance(f, np.ndarray):
        return f[list(layout.tangent)]
    return cs.vertcat(*[f[r] for r in layout.tangent])


def friction_cone(f, mu, scale, layout: ContactLayout):
    """Rows ≤ 0 keeping the contact force (or impulse) ``f`` (one contact's rows) in its friction
    cone, on its tangential force F_t and its normal force F_n (the sums of :func:`tangential`
    and :func:`normal_total`): in the plane the pair ±F_t − μ F_n; in 3-D the circular cone,
    smooth, √(F_x² + F_y² + ε²) − μ F_n with ε = 10⁻³ ``scale`` (the robot's weight, or its mass
    for an impulse): a second-order cone shrunk by ε at its apex (conservative; the verification
    checks the cone itself), convex, so the Bézier control points argument holds.  Linear in
    ``f`` in the plane, so a flat foot's cone is convex in its three rows too."""
    ft, fn = tangential(f, layout), normal_total(f, layout)
    if ft.shape[0] == 1:
        return cs.vertcat(ft[0] - mu * fn, -ft[0] - mu * fn)
    return cs.sqrt(ft[0] ** 2 + ft[1] ** 2 + (1e-3 * scale) ** 2) - mu * fn


def contact_target(layout: ContactLayout, point):
    """A landing contact's pinned coordinates at touchdown for the landing ``point`` ((S, 0), in
    3-D (S, σ w, 0); casadi): its tangential rows at the point's, its normal rows (a flat foot's
    heel and toe heights) 0, and any other rows (a 3-D flat foot's roll, pitch and yaw) 0.  A flat
    foot lands flat with its heel at (S, 0)."""
    rows = [0] * layout.dim
    for i, r in enumerate(layout.tangent):
        rows[r] = point[i]
    for r in layout.normal:
        rows[r] = 0
    return cs.vertcat(*rows)


def cop_between_rows(st, name: str, j: int, N: int, layout: ContactLayout, nd: int,
                     active: tuple[int, ...] | None = None) -> None:
    """A flat foot's centre of pressure on its sole everywhere between the points: each normal row
    of the phase's j-th contact is the quadratic through f_k, f_m, f_{k+1} on interval k, whose
    middle Bézier control point 2 f_m − (f_k + f_{k+1})/2 is kept ≥ 0 (with the points' own bounds
    the curve then lies in [0, ∞): convex hull), ``NAME.cop_between``.  Sufficient, conservative
    by the curve's bend, O(h²); point feet have one normal row and no rows here (the friction cone
    or the unilateral rows bound it, and so do they a flat foot on its heel or toe: ``active``, its
    rows holding the foot, has one normal row)."""
    normal = [r for r in layout.normal if active is None or r in active]
    if len(normal) < 2:
        return
    iv = np.arange(N)
    z = [nd * j + r for r in normal]
    tag = "" if j == 0 else f"_{j}"
    st.piece(f"{name}_cop_between{tag}",
             [(f"{name}.f", 2 * iv, z), (f"{name}.f", 2 * iv + 1, z), (f"{name}.f", 2 * iv + 2, z)], N,
             lambda v, p, cc, name=name: ([(f"{name}.cop_between", 2 * v[1] - (v[0] + v[2]) / 2, 0.0, np.inf)],
                                          None))


def cop_x(sole_xz: np.ndarray, f: np.ndarray, layout: ContactLayout, least: float = 1e-3) -> np.ndarray:
    """The centre of pressure's world x of one flat foot's force rows ``f`` (3 × n) with its sole's
    world points ``sole_xz`` (4 × n: heel x, z, toe x, z): NaN where the foot bears less than
    ``least`` (N)."""
    fh, ft = f[layout.normal[0]], f[layout.normal[1]]
    total = fh + ft
    with np.errstate(invalid="ignore", divide="ignore"):
        out = (fh * sole_xz[0] + ft * sole_xz[2]) / total
    return np.where(total >= least, out, np.nan)


def cop_margin(f: np.ndarray, layout: ContactLayout, length: float, least: float = 1e-3) -> np.ndarray:
    """The centre of pressure's distance (m) to the nearer end of a sole ``length`` long, from one
    flat foot's force rows ``f`` (3 × n): length · min(F_heel, F_toe) / (F_heel + F_toe),
    negative outside the sole; NaN where the foot bears less than ``least`` (N)."""
    fh, ft = f[layout.normal[0]], f[layout.normal[1]]
    total = fh + ft
    with np.errstate(invalid="ignore", divide="ignore"):
        out = length * np.minimum(fh, ft) / total
    return np.where(total >= least, out, np.nan)
