"""Independent checks of a solution, from its own numbers only.

- re-integration: each phase from the solution's start state under its
  (interpolated) torques with an adaptive 8th-order integrator (DOP853),
  stance with the foot pinned (eq. 6), flight free (eq. 8); largest defect;
- energy balance: actuator work − impact loss − change of mechanical energy
  over the step (zero for an exact solution), in W;
- periodicity through the numerically recomputed impact map (eq. 50) and K;
- worst constraint values: least normal force, largest friction ratio, least
  foot clearance, largest torque/speed relative to its limit.
"""
from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from ..problem.gait import GaitProblem
from . import checks, feasibility
from .sampling import sample_phase

DENSE = 24  # samples per interval for quadratures and defects


def _reintegrate(problem: GaitProblem, ph: dict, contact, t0, duration, times):
    """The phase integrated open loop from its first point under its torques, evaluated at
    ``times``.  Integrated interval by interval (each continuing from where the previous one
    ended), so the integrator never steps across a kink of the torque interpolant."""
    nq = problem.nq
    N = (ph["q"].shape[1] - 1) // 2
    h = duration / N
    fwd = _batch_forward(problem.dyn, contact, 1)
    times = np.clip(np.asarray(times, float), t0, t0 + duration)
    out = np.full((2 * nq, len(times)), np.inf)
    x = np.concatenate([ph["q"][:, 0], ph["v"][:, 0]])
    for k in range(N):
        u0, um, u1 = (ph["tau"][:, 2 * k + i][:, None] for i in range(3))
        ta = t0 + k * h

        def rhs(t, y):
            s = (t - ta) / h
            tau = u0 * (2 * s - 1) * (s - 1) + um * 4 * s * (1 - s) + u1 * s * (2 * s - 1)
            return np.concatenate([y[nq:], fwd(y[:nq, None], y[nq:, None], tau)[:, 0]])

        last = k == N - 1
        sel = np.flatnonzero((times >= ta) & ((times <= ta + h) if last else (times < ta + h)))
        t_eval = times[sel]
        if not (len(sel) and t_eval[-1] >= ta + h):
            t_eval = np.append(t_eval, ta + h)          # the end state starts the next interval
        sol = solve_ivp(rhs, (ta, ta + h), x, method="DOP853", rtol=1e-10, atol=1e-10, t_eval=t_eval)
        if not sol.success:  # pragma: no cover - integrator failure is reported as a huge defect
            return out, False
        out[:, sel] = sol.y[:, : len(sel)]
        x = sol.y[:, -1]
    return out, True


def _batch_forward(dyn, contact, n: int):
    """Accelerations of eq. (6)/(8) for ``n`` states at once (columns): one call of a mapped
    casadi function for M, h, J, J̇v and one batched linear solve, instead of n Python-level
    calls of ``dyn.forward``.  In stance ``[M −Jᵀ; J 0][a; f] = [Bτ − h; −J̇v]``."""
    import casadi as cs

    nq = dyn.nq
    q, v = cs.SX.sym("q", nq), cs.SX.sym("v", nq)
    outs = [dyn.M(q), dyn.h(q, v)]
    if contact:
        outs += [dyn.point_jac[contact](q), dyn.point_jdotv[contact](q, v)]
    parts = cs.Function("dynamics_parts", [q, v], outs).map(n)

    def fwd(q, v, tau):
        res = parts(q, v)
        Mb = np.array(res[0]).reshape(nq, n, nq).transpose(1, 0, 2)
        rhs = (dyn.B @ tau - np.array(res[1])).T                       # (n, nq)
        if not contact:
            return np.linalg.solve(Mb, rhs[..., None])[..., 0].T
        Jb = np.array(res[2]).reshape(2, n, nq).transpose(1, 0, 2)
        K = np.zeros((n, nq + 2, nq + 2))
        K[:, :nq, :nq], K[:, :nq, nq:], K[:, nq:, :nq] = Mb, -Jb.transpose(0, 2, 1), Jb
        b = np.concatenate([rhs, -np.array(res[3]).T], axis=1)
        return np.linalg.solve(K, b[..., None])[:, :nq, 0].T
    return fwd


def _interval_defect(problem: GaitProblem, ph: dict, contact, t0, duration):
    """Largest state error at each knot when re-integrating every interval
    from its own knot (local accuracy, free of open-loop amplification).

    All N intervals are integrated together, as one stacked ODE over the
    common interval length h (same torque interpolant per interval as
    ``controls``); the tolerance is tightened so that the stacked error norm
    still bounds each interval's error."""
    nq = problem.nq
    N = (ph["q"].shape[1] - 1) // 2
    h = duration / N
    fwd = _batch_forward(problem.dyn, contact, N)
    u0, um, u1 = ph["tau"][:, 0:-1:2], ph["tau"][:, 1::2], ph["tau"][:, 2::2]

    def rhs(t, x):
        X = x.reshape(2 * nq, N)
        s = t / h
        tau = u0 * (2 * s - 1) * (s - 1) + um * 4 * s * (1 - s) + u1 * s * (2 * s - 1)
        return np.vstack([X[nq:], fwd(X[:nq], X[nq:], tau)]).ravel()

    x0 = np.vstack([ph["q"][:, 0:-1:2], ph["v"][:, 0:-1:2]]).ravel()
    tol = 1e-11 / np.sqrt(N)
    sol = solve_ivp(rhs, (0.0, h), x0, method="DOP853", rtol=tol, atol=tol)
    if not sol.success:  # pragma: no cover - reported as a huge defect
        return np.inf, np.inf
    y = sol.y[:, -1].reshape(2 * nq, N)
    worst_q = float(np.max(np.abs(y[:nq] - ph["q"][:, 2::2])))
    worst_v = float(np.max(np.abs(y[nq:] - ph["v"][:, 2::2])))
    return worst_q, worst_v


def verify(problem: GaitProblem, raw: dict) -> dict:
    """Verification figures (a flat dict of floats) for unpacked collocation
    arrays ``raw`` (see Transcription.unpack)."""
    cfg = problem.config
    dyn = problem.dyn
    nq, nb = problem.nq, problem.nb
    sched = problem.schedule
    T = cfg.gait.step_period
    alpha = raw["alpha"]
    out: dict[str, float] = {}
    dq_max, dv_max, iq_max, iv_max = 0.0, 0.0, 0.0, 0.0
    work = 0.0
    samples = []
    for ph in problem.phases:
        d = raw[ph.name]
        t0, dur = problem.phase_start(ph, alpha), problem.phase_duration(ph, alpha)
        smp = sample_phase(d, t0, dur, DENSE)
        samples.append(smp)
        y, ok = _reintegrate(problem, d, ph.contact, t0, dur, smp["t"])
        dq_max = max(dq_max, float(np.max(np.abs(y[:nq] - smp["q"]))))
        dv_max = max(dv_max, float(np.max(np.abs(y[nq:] - smp["v"]))))
        iq, iv = _interval_defect(problem, d, ph.contact, t0, dur)
        iq_max, iv_max = max(iq_max, iq), max(iv_max, iv)
        power = np.sum(smp["tau"] * smp["v"][nb:], axis=0)
        work += float(np.trapezoid(power, smp["t"]))
    out["reintegration_position_defect"] = dq_max
    out["reintegration_velocity_defect"] = dv_max
    out["interval_position_defect"] = iq_max
    out["interval_velocity_defect"] = iv_max

    first, final = problem.phases[0].name, problem.phases[-1].name
    q0, v0 = raw[first]["q"][:, 0], raw[first]["v"][:, 0]
    qT, vT = raw[final]["q"][:, -1], raw[final]["v"][:, -1]
    v_plus, impulse = dyn.impact(qT, vT, sched.landing)
    loss = float(dyn.kinetic(qT, vT)) - float(dyn.kinetic(qT, v_plus))
    q_next, v_next = problem.next_step_start(qT, v_plus)
    e0 = dyn.energy(q0, v0)
    e_end = dyn.energy(q_next, v_next)
    out["actuator_work_W"] = work / T
    out["impact_loss_W"] = loss / T
    out["energy_change_W"] = (e_end - e0) / T
    out["energy_balance_residual_W"] = (work - loss - (e_end - e0)) / T
    out["periodicity_q"] = float(np.max(np.abs(q_next - q0)))
    out["periodicity_v"] = float(np.max(np.abs(v_next - v0)))

    pos = dyn.point_pos
    drift, fz_min, fric = 0.0, np.inf, 0.0
    z_free, z_margin, t_margin = [], [], []
    last = len(problem.phases) - 1
    for ip, (ph, smp) in enumerate(zip(problem.phases, samples)):
        m = smp["q"].shape[1]
        for foot in ph.contacts:
            p = np.hstack([np.array(pos[foot](smp["q"][:, j])) for j in range(m)])
            drift = max(drift, float(np.max(np.abs(p))))
        if ph.contacts:
            fx, fz = smp["f"]
            fz_min = min(fz_min, float(fz.min()))
            fric = max(fric, float(np.max(np.abs(fx) / np.maximum(fz, 1e-9))))
        released = sched.released_before(ip)
        for foot in sched.free_contacts(ph, (sched.landing,) + tuple(problem.contacts)):
            if foot == sched.landing:
                cols = range(m - DENSE) if ip == last else range(m)   # not the landing interval
                z = [float(pos[foot](smp["q"][:, j])[1]) for j in cols]
                z_free += z
                z_margin += z
                t_margin.append(smp["t"][list(cols)])
            else:
                cols = range(DENSE if foot in released else 0, m)       # not the lift-off interval
                z_free += [float(pos[foot](smp["q"][:, j])[1]) for j in cols]
    out["stance_foot_drift"] = drift
    out["min_normal_force_N"] = float(fz_min)
    out["max_friction_ratio"] = float(fric)
    out["landing_impulse_normal_Ns"] = float(impulse[1])
    out["landing_friction_ratio"] = float(abs(impulse[0]) / max(impulse[1], 1e-9))
    rel = sched.released_at_touchdown()
    if rel:
        out["min_release_speed_m_s"] = float(min(
            float((np.array(dyn.point_jac[f](qT)) @ v_plus)[1]) for f in rel))
    out["min_foot_clearance_m"] = float(min(z_free)) if z_free else 0.0
    t_sw = np.concatenate(t_margin) if t_margin else np.zeros(0)
    out["min_swing_height_margin_m"] = (float(np.min(np.array(z_margin) - problem.swing_height_profile(t_sw)))
                                        if z_margin else 0.0)
    tau_all = np.hstack([smp["tau"] for smp in samples])
    om_all = np.hstack([smp["v"][nb:] for smp in samples])
    q_all = np.hstack([smp["q"][nb:] for smp in samples])
    lim_t = np.array([a.torque_limit for a in problem.joint_actuators])
    lim_w = np.array([a.speed_limit for a in problem.joint_actuators])
    out["max_torque_ratio"] = float(np.max(np.abs(tau_all) / lim_t[:, None]))
    out["max_speed_ratio"] = float(np.max(np.abs(om_all) / lim_w[:, None]))
    lo = np.array([a.lower for a in problem.joint_actuators])
    hi = np.array([a.upper for a in problem.joint_actuators])
    out["max_joint_limit_violation_rad"] = float(np.max(np.maximum(lo[:, None] - q_all, 0)
                                                        + np.maximum(q_all - hi[:, None], 0)))
    out.update(feasibility.figures(problem, raw, samples))   # actuators, take-off, posture, touchdown
    return out


def failed_checks(problem: GaitProblem, fig: dict) -> list[str]:
    """Names of the verification figures outside their tolerances (the table in :mod:`.checks`)."""
    return checks.failed_checks(problem.config, fig)
