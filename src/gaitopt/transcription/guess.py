"""Built-in initial guess: a kinematic running cycle, no user tuning.

The hip moves forward at the mean speed S/T at constant height; the stance
foot stays at the origin; the swing foot travels from behind to its landing
point (S, 0) on a raised arc; the lifted-off foot drifts back and up in
flight.  Joint angles come from two-link inverse kinematics (knee flexed
forward), velocities and accelerations from the closed-form time derivatives
(by finite differences of the smooth curves), torques and contact forces from
a least-squares inverse-dynamics fit.
"""
from __future__ import annotations

import numpy as np

from ..problem.gait import GaitProblem


def leg_ik(rel: np.ndarray, l1: float, l2: float, pitch: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Hip and knee angles putting the foot at ``rel`` = (dx, dz) from the hip
    (rows 0/1, any number of columns).  Positive knee = flexion."""
    dx, dz = rel
    r = np.clip(np.hypot(dx, dz), abs(l1 - l2) + 1e-6, 0.995 * (l1 + l2))
    knee = np.arccos(np.clip((r**2 - l1**2 - l2**2) / (2 * l1 * l2), -1, 1))
    beta = np.arctan2(-dx, -dz)
    gamma = np.arctan2(l2 * np.sin(knee), l1 + l2 * np.cos(knee))
    return beta - gamma - pitch, knee


def _smoothstep(s):
    return s * s * (3 - 2 * s)


def initial_guess(problem: GaitProblem, alpha: float | None = None) -> dict:
    """Guess for every phase on its collocation points (2N+1 per phase).

    Returns ``{"alpha": α, "impulse": Λ, "stance": {...}, "flight": {...}}``
    with per phase arrays ``t, q, v, a, tau, f`` (columns = points)."""
    cfg = problem.config
    r, g = cfg.robot, cfg.gait
    S, T = g.step_length, g.step_period
    if alpha is None:
        alpha = float(np.clip(0.5, g.alpha_min, g.alpha_max))
    l1, l2 = r.thigh.length, r.shin.length
    L = l1 + l2
    speed = S / T
    half = 0.5 * alpha * S                      # hip–foot offset at touchdown
    height = np.sqrt(max(L**2 * 0.92**2 - half**2, (0.5 * L) ** 2))
    back = half + 0.5 * (1 - alpha) * S         # how far behind the hip the free foot ends

    def hip(t):
        return -half + speed * t

    out = {"alpha": alpha}
    tc = alpha * T
    for ph in problem.phases:
        n = 2 * ph.intervals + 1
        if ph.name == "stance":
            t = np.linspace(0.0, tc, n)
        else:
            t = np.linspace(tc, T, n)
        hx = hip(t)
        # stance (left) foot: pinned at 0 in stance, drifts back and up in flight
        if ph.name == "stance":
            left = np.vstack([-hx, -height * np.ones(n)])
        else:
            s = (t - tc) / (T - tc)
            left = np.vstack([-half - (back - half) * _smoothstep(s), -height + 0.04 * np.sin(0.5 * np.pi * s)])
        # swing (right) foot: from `back` behind the hip to `half` ahead, over a raised arc
        s = t / T
        right = np.vstack([-back + (back + half) * _smoothstep(s),
                           -height + 0.04 + 0.12 * np.sin(np.pi * s) - 0.04 * s])
        lh, lk = leg_ik(left, l1, l2)
        rh, rk = leg_ik(right, l1, l2)
        q = np.vstack([hx, height * np.ones(n), np.zeros(n), lh, lk, rh, rk])
        # the right foot lands exactly: fix its last point
        dt = t[1] - t[0]
        v = np.gradient(q, dt, axis=1, edge_order=2)
        a = np.gradient(v, dt, axis=1, edge_order=2)
        tau, f = _fit_torques(problem, q, v, a, ph.contact)
        out[ph.name] = {"t": t, "q": q, "v": v, "a": a, "tau": tau, "f": f}
    out["impulse"] = np.array([0.0, problem.dyn.total_mass * 0.5])
    return out


def _fit_torques(problem: GaitProblem, q, v, a, contact):
    """Least-squares τ (and contact force) for M a + h = B τ + Jᵀ f."""
    dyn = problem.dyn
    n = dyn.n_joints
    tau = np.zeros((n, q.shape[1]))
    f = np.zeros((2, q.shape[1]))
    for j in range(q.shape[1]):
        lhs = np.array(dyn.M(q[:, j])) @ a[:, j] + np.array(dyn.h(q[:, j], v[:, j])).ravel()
        if contact is None:
            A = dyn.B
        else:
            A = np.hstack([dyn.B, np.array(dyn.point_jac[contact](q[:, j])).T])
        sol = np.linalg.lstsq(A, lhs, rcond=None)[0]
        tau[:, j] = sol[:n]
        if contact is not None:
            f[:, j] = sol[n:]
    lim = problem.tau_limit
    tau = np.clip(tau, -0.9 * lim[:, None], 0.9 * lim[:, None])
    f[1] = np.maximum(f[1], 1.0)
    return tau, f
