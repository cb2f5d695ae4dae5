"""Direct collocation of the gait problem: Hermite–Simpson (separated form)
per phase, implicit (inverse-dynamics) dynamics, exact Hessians via casadi SX.

Per phase with N intervals there are 2N+1 points (knots at even, midpoints at
odd indices) holding q, v, a, τ and — in stance — the contact force f.  At
every point: ``M(q) a + h(q, v) = B τ + J_cᵀ f`` (eqs. 5–8 in descriptor
form) and in stance ``J_c a + J̇_c v = 0`` (eq. 4).  Hermite–Simpson links
points (4th-order accurate)::

    x_m = (x_k + x_{k+1})/2 + h/8 (ẋ_k − ẋ_{k+1}),   x_{k+1} − x_k = h/6 (ẋ_k + 4ẋ_m + ẋ_{k+1})

Transitions: continuity at lift-off; at landing the impact (eqs. 48–50)
``M (v⁺ − v⁻) = J_swᵀ Λ, J_sw v⁺ = 0`` with the swing foot at (S, 0); then
periodicity ``q₀ = K q_T − S``, ``v₀ = K v⁺`` (eqs. 10–13).  The phase
durations are αT and (1−α)T with α a decision variable (eq. 18).
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as cs
import numpy as np

from ..problem.gait import GaitProblem
from . import actuation
from .guess import initial_guess
from .layout import Constraints, Layout


@dataclass
class Transcription:
    """The NLP: x, f, g with bounds and the named layouts to read results."""

    problem: GaitProblem
    layout: Layout
    cons: Constraints
    x: cs.SX
    objective: cs.SX
    g: cs.SX
    regularization: cs.SX

    def nlp(self) -> dict:
        return {"x": self.x, "f": self.objective, "g": self.g}

    def unpack(self, x_opt: np.ndarray) -> dict:
        """Physical arrays per phase plus α and the landing impulse."""
        lay = self.layout
        alpha = (float(lay.view(x_opt, "alpha")[0, 0]) if "alpha" in lay.blocks
                 else self.problem.schedule.alpha_fixed)
        out = {"alpha": alpha, "impulse": lay.view(x_opt, "impulse")[:, 0]}
        for ph in self.problem.phases:
            d = {k: lay.view(x_opt, f"{ph.name}.{k}") for k in ("q", "v", "a", "tau")}
            d["f"] = (lay.view(x_opt, f"{ph.name}.f") if ph.contact
                      else np.zeros((2, d["q"].shape[1])))
            out[ph.name] = d
        return out


def _positive_slacks(lay, cons, name, terms, n_points):
    """Slack s ≥ max(p, 0) for each positive part; returns the slack rows."""
    rows = []
    for i, p in enumerate(terms):
        s = lay.add(f"{name}.slack{i}", 1, n_points, lb=0.0, ub=np.inf, guess=1.0, scale=10.0)
        cons.add(f"{name}.slack{i}", cs.vec(s).T - p, lb=0.0, ub=np.inf)
        rows.append(s)
    return rows


def build(problem: GaitProblem, guess: dict | None = None) -> Transcription:
    cfg = problem.config
    dyn = problem.dyn
    nq, n, nb = problem.nq, problem.n_joints, problem.nb
    sched = problem.schedule
    T = cfg.gait.step_period
    c = cfg.constraints
    mg = dyn.total_mass * dyn.gravity
    guess = guess or initial_guess(problem)
    lay, cons = Layout(), Constraints()

    if sched.alpha_fixed is None:
        alpha = lay.add("alpha", 1, 1, lb=cfg.gait.alpha_min, ub=cfg.gait.alpha_max, guess=guess["alpha"])
    else:
        alpha = cs.SX(guess["alpha"])
    q_lo, q_hi = problem.q_bounds
    qlb = np.concatenate([problem.base.lower, q_lo])
    qub = np.concatenate([problem.base.upper, q_hi])
    vlim = np.concatenate([np.full(nb, np.inf), problem.speed_limit])
    tlim = problem.tau_limit
    cost_fn = problem.cost
    reg_w = cfg.cost.regularization

    total, reg_total = 0, 0
    phase_vars = []
    last = len(problem.phases) - 1
    for ip, ph in enumerate(problem.phases):
        P = 2 * ph.intervals + 1
        gs = guess[ph.name]
        Q = lay.add(f"{ph.name}.q", nq, P, qlb, qub, gs["q"])
        V = lay.add(f"{ph.name}.v", nq, P, -vlim, vlim, gs["v"], scale=3.0)
        A = lay.add(f"{ph.name}.a", nq, P, -np.inf, np.inf, gs["a"], scale=30.0)
        U = lay.add(f"{ph.name}.tau", n, P, -tlim, tlim, gs["tau"], scale=50.0)
        F = None
        if ph.contact:
            f_lo = np.array([-np.inf, 0.0 if c.unilateral else -np.inf])
            F = lay.add(f"{ph.name}.f", 2, P, f_lo, np.inf, gs["f"], scale=mg)
        duration = ph.fraction(alpha) * T
        t0 = sched.starts(alpha)[ip] * T
        h = duration / ph.intervals

        # dynamics at every point (implicit form)
        for j in range(P):
            q, v, a, u = Q[:, j], V[:, j], A[:, j], U[:, j]
            res = cs.mtimes(dyn.M(q), a) + dyn.h(q, v) - cs.mtimes(dyn.B, u)
            if ph.contact:
                Jc = dyn.point_jac[ph.contact](q)
                res = res - cs.mtimes(Jc.T, F[:, j])
                cons.add(f"{ph.name}.contact_acceleration",
                         cs.mtimes(Jc, a) + dyn.point_jdotv[ph.contact](q, v))
            cons.add(f"{ph.name}.dynamics", res / mg)
        # Hermite–Simpson
        for k in range(ph.intervals):
            i0, im, i1 = 2 * k, 2 * k + 1, 2 * k + 2
            cons.add(f"{ph.name}.linear_control", U[:, im] - (U[:, i0] + U[:, i1]) / 2)
            for X, Xd, tag in ((Q, V, "q"), (V, A, "v")):
                cons.add(f"{ph.name}.hs_mid_{tag}",
                         X[:, im] - (X[:, i0] + X[:, i1]) / 2 - h / 8 * (Xd[:, i0] - Xd[:, i1]))
                cons.add(f"{ph.name}.hs_step_{tag}",
                         X[:, i1] - X[:, i0] - h / 6 * (Xd[:, i0] + 4 * Xd[:, im] + Xd[:, i1]))
        # contact and clearance
        if ph.contact:
            if c.friction:
                cons.add(f"{ph.name}.friction", cs.vertcat(F[0, :] - c.mu * F[1, :],
                                                           -F[0, :] - c.mu * F[1, :]), -np.inf, 0.0)
        if c.clearance:
            times = [t0 + duration * j / (P - 1) for j in range(P)]
            released = sched.released_before(ip)
            for foot in sched.free_contacts(ph, (sched.landing,) + tuple(problem.contacts)):
                if foot == sched.landing:
                    # the landing foot above the swing-height profile (zero at both ends of the
                    # step); the landing point itself is on the ground
                    end = P - 1 if ip == last else P
                    zr = cs.horzcat(*[dyn.point_pos[foot](Q[:, j])[1]
                                      - problem.swing_height_profile(times[j]) for j in range(end)])
                    cons.add(f"{ph.name}.swing_clearance", zr, 0.0, np.inf)
                else:
                    first = 1 if foot in released else 0      # from lift-off on
                    zl = cs.horzcat(*[dyn.point_pos[foot](Q[:, j])[1] for j in range(first, P)])
                    cons.add(f"{ph.name}.liftoff_clearance", zl, 0.0, np.inf)
        # cost by Simpson quadrature
        L = []
        for j in range(P):
            terms = cost_fn.terms([U[i, j] for i in range(n)], [V[nb + i, j] for i in range(n)])
            L.append(terms)
        smooth = cs.horzcat(*[cs.SX(t.smooth) for t in L])
        n_pos = len(L[0].positive_parts)
        integrand = smooth
        if n_pos:
            parts = [cs.horzcat(*[L[j].positive_parts[i] for j in range(P)]) for i in range(n_pos)]
            slacks = _positive_slacks(lay, cons, f"{ph.name}.cost", parts, P)
            integrand = integrand + sum(slacks)
        reg = cs.sum1(U**2)
        w = np.ones(P)
        w[1::2] = 4.0
        w[2:-1:2] = 2.0
        total = total + h / 3 * cs.mtimes(integrand, w / 2)  # Simpson on the half-step grid
        reg_total = reg_total + h / 3 * cs.mtimes(reg, w / 2)
        phase_vars.append((Q, V, A, U, F))
        actuation.phase_rows(problem, cons, ip, phase_vars[-1], h)

    # lift-off between consecutive phases
    for (prev, (Qa, Va, _, Ua, Fa)), (ph, (Qb, Vb, _, Ub, _)) in zip(
            zip(problem.phases, phase_vars), list(zip(problem.phases, phase_vars))[1:]):
        cons.add("liftoff.continuity_q", Qb[:, 0] - Qa[:, -1])
        cons.add("liftoff.continuity_v", Vb[:, 0] - Va[:, -1])
        if c.unilateral and prev.contact and prev.contact not in ph.contacts:
            # rigid unilateral contact releases only when its force has gone to zero, and a
            # motor's torque does not jump: take-off is smooth (complementarity at lift-off)
            cons.add("liftoff.normal_force_zero", Fa[1, -1] / mg)
    # touchdown impact and periodicity
    Lam = lay.add("impulse", 2, 1, np.array([-np.inf, 0.0 if c.unilateral else -np.inf]), np.inf,
                  guess["impulse"], scale=dyn.total_mass)
    K = problem.K
    Q0, V0 = phase_vars[0][:2]
    QT, VT = phase_vars[-1][:2]
    qT, vT = QT[:, -1], VT[:, -1]
    v_plus = cs.mtimes(K, V0[:, 0])
    land = sched.landing
    Jsw = dyn.point_jac[land](qT)
    cons.add("landing.position", dyn.point_pos[land](qT) - problem.landing_point)
    cons.add("landing.impact", (cs.mtimes(dyn.M(qT), v_plus - vT) - cs.mtimes(Jsw.T, Lam)) / dyn.total_mass)
    cons.add("landing.foot_at_rest", cs.mtimes(Jsw, v_plus))
    if c.friction:
        cons.add("landing.friction", cs.vertcat(Lam[0] - c.mu * Lam[1], -Lam[0] - c.mu * Lam[1]),
                 -np.inf, 0.0)
    if c.unilateral:
        for foot in sched.released_at_touchdown():
            # the support passes to the landing foot: the old stance foot leaves the ground
            cons.add("landing.release_velocity", cs.mtimes(dyn.point_jac[foot](qT), v_plus)[1],
                     0.0, np.inf)
    cons.add("periodicity.q", Q0[:, 0] - (cs.mtimes(K, qT) - problem.step_vector))
    actuation.transition_rows(problem, cons, phase_vars)   # torque continuity, rate, soft landing

    U0 = phase_vars[0][3]
    if cost_fn.terms([U0[i, 0] for i in range(n)], [V0[nb + i, 0] for i in range(n)]).net_power:
        # ∫ Σ θ̇ᵢnᵢ dt over a periodic step = kinetic energy lost at landing
        # (work–energy theorem; the stance contact does no work).  Minimising
        # this form instead of the quadrature denies the optimiser the
        # discretisation errors that a cost linear in τ otherwise exploits.
        impact_loss = 0.5 * (cs.mtimes([vT.T, dyn.M(qT), vT]) - cs.mtimes([v_plus.T, dyn.M(qT), v_plus]))
        total = total + impact_loss
    objective = total / T + reg_w * reg_total / T
    return Transcription(problem, lay, cons, lay.vector(), objective, cons.vector(), reg_total / T)
