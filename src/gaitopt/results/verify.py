"""Independent checks of a solution, from its own numbers only.

- re-integration under the solution's (interpolated) torques with an
  adaptive Dormand–Prince 5(4) integrator (integrate.py), stance with the foot pinned
  (eq. 6), flight free (eq. 8); largest state defect at the knots of
  (a) each interval from its own knot and (b) windows of
  ``solver.verify_window`` seconds from their first knot (multiple shooting;
  the accuracy checks), (c) each whole phase from its first point (open loop;
  reported for information only: it measures the phase's instability);
- energy balance: actuator work − impact loss − change of mechanical energy
  over the step (zero for an exact solution), in W;
- periodicity through the numerically recomputed impact map (eq. 50) and K;
- worst constraint values: least normal force, largest friction ratio, least
  foot clearance, largest torque/speed relative to its limit; the friction ratio where the normal
  force reaches FORCE_RESOLUTION, the cone's excess |F_t| − μ F_z (N; F_t the tangential force,
  F_x, in 3-D (F_x, F_y)) everywhere.
"""
from __future__ import annotations

import casadi as cs
import numpy as np

from ..models.dynamics import contact_key
from ..problem.gait import GaitProblem, release_speed_least
from ..transcription import soles, wrench
from ..transcription.sampling import knot_times, sample_phase
from . import checks, feasibility, guide
from .integrate import dopri5, stepper

DENSE = 24  # samples per interval for quadratures and defects
# N: a normal force below this is zero to the verification (the least normal force's tolerance):
# the friction ratio is taken where F_z reaches it; below, the cone's excess |F_x| − μ F_z in N is
# what is checked.  A ratio of forces both zero within the solver's tolerances (1e-8 N against
# 1e-7 N where a walk unloads its stance foot) measures nothing: it read 0.855 against μ = 0.8
FORCE_RESOLUTION = 1e-3
# N s: the same for an impulse (the kept foot's at touchdown, the least normal impulse's tolerance):
# its friction ratio is taken where the normal impulse reaches it, the cone's excess
# |Λ_t| − μ Λ_n in N s everywhere.  The double-support walk with swing_height = 0 kept its rear foot
# down with a normal impulse of −5e-10 N s, whose ratio read 1.62 against μ = 0.8
IMPULSE_RESOLUTION = 1e-6


def impulse_friction(impulses, lay, mu: float) -> tuple[float, float]:
    """(largest friction ratio |Λ_t| / Λ_n over the contacts' ``impulses`` whose normal impulse
    reaches IMPULSE_RESOLUTION, 0 where none does; largest cone excess |Λ_t| − μ Λ_n, N s)."""
    ratio, excess = 0.0, -np.inf
    for lam in impulses:
        t, n = float(np.linalg.norm(soles.tangential(lam, lay))), float(soles.normal_total(lam, lay))
        if n >= IMPULSE_RESOLUTION:
            ratio = max(ratio, t / n)
        excess = max(excess, t - mu * n)
    return ratio, excess


def _shoot(problem: GaitProblem, ph: dict, contact, h: np.ndarray, wins, fwd_cache: dict,
           tol: float = 1e-10):
    """Largest state error at the knots of each of ``wins`` — (first knot, number of
    intervals) pairs — each re-integrated open loop from the solution's own state at its first
    knot under the phase's torque interpolant, interval by interval (no integrator step
    crosses a kink of τ).  The j-th intervals of all windows are integrated together as one
    stacked ODE in the normalised time s ∈ [0, 1] of each interval (dx/ds = h_k f(x, τ_k(s)),
    so every interval keeps its own length h_k on a non-uniform mesh); the tolerance is
    tightened so that the stacked error norm still bounds each window's error.

    Returns (worst |Δq| per window, worst |Δv| per window), arrays of len(wins)."""
    nq = problem.nq
    W = len(wins)
    k0 = np.array([w[0] for w in wins])
    length = np.array([w[1] for w in wins])
    x = np.vstack([ph["q"][:, 2 * k0], ph["v"][:, 2 * k0]])
    err_q, err_v = np.zeros(W), np.zeros(W)
    for j in range(int(length.max())):
        act = np.flatnonzero(length > j)
        k, n = k0[act] + j, len(act)
        if n not in fwd_cache:
            fwd_cache[n] = _stepper(problem.dyn, contact, problem.config.solver.jit, n)
        f, step = fwd_cache[n]
        # the interval's torques (knots and centre) and length, one casadi matrix per step
        fixed_np = np.vstack([ph["tau"][:, 2 * k], ph["tau"][:, 2 * k + 1], ph["tau"][:, 2 * k + 2],
                              h[k][None, :]])
        fixed = cs.DM(fixed_np)
        shape = (2 * nq, n)

        def rhs(s, y, fixed=fixed, f=f, shape=shape):
            return np.asarray(f(y.reshape(shape), fixed, s)).ravel()

        def one_step(s, y, k0, hs, fixed=fixed_np, step=step):
            return step(s, y, k0, hs, fixed)

        t = tol / np.sqrt(n)
        # first try the whole interval in one step (accepted only within tolerance, as any step).
        # Dormand–Prince 5(4) (integrate.py), not scipy's DOP853: the same interval and window
        # defects to 6 digits and no 0.53-s scipy.integrate import; its extra steps are paid for
        # by the compiled right-hand side (_rhs_one)
        yend, ok, _ = dopri5(rhs, 0.0, 1.0, x[:, act].ravel(), rtol=t, atol=t, first_step=1.0,
                             step=one_step)
        if not ok:  # pragma: no cover - integrator failure is reported as a huge defect
            return np.full(W, np.inf), np.full(W, np.inf)
        y = yend.reshape(shape)
        err_q[act] = np.maximum(err_q[act], np.max(np.abs(y[:nq] - ph["q"][:, 2 * k + 2]), axis=0))
        err_v[act] = np.maximum(err_v[act], np.max(np.abs(y[nq:] - ph["v"][:, 2 * k + 2]), axis=0))
        x[:, act] = y
    return err_q, err_v


def _stepper(dyn, contact, compiled: bool, n: int):
    """The right-hand side of one state (:func:`_rhs_one`) mapped over ``n`` stacked states, and
    a whole Dormand–Prince step of the stack as one call (``integrate.stepper``): ``(s, y, k0,
    h, fixed) -> (y_new, e, k_last)``.  Built once per model, contact and ``n``."""
    cache = dyn.__dict__.setdefault("_verify_step", {})
    key = (contact, compiled, n)
    if key not in cache:
        one = _rhs_one(dyn, contact, compiled)
        f = one.map(n)
        rows = one.size1_in(0)
        y, s, fixed = cs.MX.sym("y", rows * n), cs.MX.sym("s"), cs.MX.sym("fixed", one.size1_in(1), n)
        # numpy's row-major stacking of the (rows, n) states, as in _shoot
        stacked = cs.Function("stacked_rhs", [y, s, fixed], [cs.vec(f(cs.reshape(y, n, rows).T, fixed, s).T)])
        cache[key] = (f, stepper(stacked))
    return cache[key]


def windows(knots: np.ndarray, window: float) -> list[tuple[int, int]]:
    """Consecutive runs of whole intervals, each the shortest reaching ``window`` seconds
    (at least one interval; the last run may be shorter), covering the phase."""
    out, k, N = [], 0, len(knots) - 1
    while k < N:
        j = k + 1
        while j < N and knots[j] - knots[k] < window - 1e-12:
            j += 1
        out.append((k, j - k))
        k = j
    return out


def phase_defects(problem: GaitProblem, ph: dict, contact, t0: float, duration: float,
                  window: float) -> dict:
    """Re-integration defects of one phase (m | rad, m/s | rad/s):

    - ``interval``: every interval from its own knot (local accuracy, the
      transcription error of eqs. 6/8 under Hermite–Simpson);
    - ``window``: multiple shooting over windows of about ``window`` seconds,
      each restarted from the solution's state at its first knot — the error
      accumulated over a fixed short time, which does not grow with the
      phase's open-loop instability;
    - ``open_loop``: the whole phase from its first point (for information:
      it grows like the phase's instability, e^{λD})."""
    tk = knot_times(ph, t0, duration)
    h, N = np.diff(tk), len(tk) - 1
    cache: dict = {}
    out = {}
    # interval and window defects to 1e-10 (they are 1e-6 or more: 4 digits; 1e-11 changed no
    # reported digit and cost 15 % more); the whole-phase figure is information, not a check: 1e-8
    for name, wins, tol in (("interval", [(k, 1) for k in range(N)], 1e-10),
                            ("window", windows(tk, window), 1e-10), ("open_loop", [(0, N)], 1e-8)):
        eq, ev = _shoot(problem, ph, contact, h, wins, cache, tol)
        out[name] = (float(eq.max()), float(ev.max()))
    return out


def prepare(problem: GaitProblem) -> None:
    """Begins compiling the verifier's right-hand sides (``solver.jit``) in the background,
    so that on a model's first solve the compiler runs beside IPOPT, which uses one core
    (0.19 s of the default problem's first CLI run); :func:`verify` collects them."""
    if problem.config.solver.jit:
        for contact in dict.fromkeys(ph.keys for ph in problem.phases):
            _rhs_one(problem.dyn, contact, True, wait=False)


def _rhs_one(dyn, contact, compiled: bool = False, wait: bool = True):
    """dx/ds of a state x = [q; v] (mapped over stacked columns by the caller) at the normalised time ``s``
    of their intervals: h_k·[v; a(q, v, τ_k(s))], τ_k the interval's quadratic torque
    interpolant through its knots and centre (u0, um, u1), a from eq. (8) in flight and
    eq. (6) in stance, ``[M −Jᵀ; J 0][a; f] = [Bτ − h; −J̇v]`` solved by the Schur complement
    on M.  ``fixed`` stacks the interval's u0, um, u1 and h_k.  Built once per model and
    contact (kept on the model).  ``wait`` false: a compile begun (jit.Compile) may be
    returned instead (:func:`prepare`)."""
    from ..transcription.jit import Compile

    contact = (contact,) if isinstance(contact, str) else tuple(contact or ())
    cache = dyn.__dict__.setdefault("_verify_rhs", {})
    if (contact, compiled) in cache:
        got = cache[contact, compiled]
        if wait and isinstance(got, Compile):
            got = cache[contact, compiled] = got.result()[0]
        return got
    nq, nj = dyn.nq, dyn.n_joints
    x, fixed, s = cs.SX.sym("x", 2 * nq), cs.SX.sym("fixed", 3 * nj + 1), cs.SX.sym("s")
    u0, um, u1, hk = fixed[:nj], fixed[nj:2 * nj], fixed[2 * nj:3 * nj], fixed[3 * nj]
    q, v = x[:nq], x[nq:]
    tau = u0 * (2 * s - 1) * (s - 1) + um * 4 * s * (1 - s) + u1 * s * (2 * s - 1)
    M = dyn.M(q)
    r = cs.mtimes(cs.DM(dyn.B), tau) - dyn.h(q, v)
    if contact:
        # every pinned contact's Jacobian and J̇v stacked (double support: two)
        # (a flat foot on its heel or toe: its active rows; the lifted point's force is zero)
        J = cs.vertcat(*[dyn.contact_jac[c](q) if dyn.lifted_row(c) is None
                         else dyn.contact_jac[c](q)[list(dyn.active_rows(c)), :] for c in contact])
        jdv = cs.vertcat(*[dyn.contact_jdotv[c](q, v) if dyn.lifted_row(c) is None
                           else dyn.contact_jdotv[c](q, v)[list(dyn.active_rows(c))] for c in contact])
        both = cs.solve(M, cs.horzcat(J.T, r))          # M⁻¹[Jᵀ r], one factorisation
        MiJt, Mir = both[:, :-1], both[:, -1]
        f = -cs.solve(cs.mtimes(J, MiJt), jdv + cs.mtimes(J, Mir))
        a = Mir + cs.mtimes(MiJt, f)
    else:
        a = cs.solve(M, r)
    fn = cs.Function("verify_rhs", [x, fixed, s], [hk * cs.vertcat(v, a)], dict(cse=True))
    # compiled: the verifier's 2 200 right-hand-side calls take 0.12 s instead of 0.19 s in the SX
    # virtual machine
    cache[contact, compiled] = Compile([fn], "gaitopt_verify") if compiled else fn
    return _rhs_one(dyn, contact, compiled, wait)


def verify(problem: GaitProblem, raw: dict) -> dict:
    """Verification figures (a flat dict of floats) for unpacked collocation
    arrays ``raw`` (see Transcription.unpack)."""
    cfg = problem.config
    dyn = problem.dyn
    nb = problem.nb
    sched = problem.schedule
    T = cfg.gait.step_period
    alpha = raw["alpha"]
    out: dict[str, float] = {}
    worst = {"interval": [0.0, 0.0], "window": [0.0, 0.0], "open_loop": [0.0, 0.0]}
    work = 0.0
    samples = []
    for ph in problem.phases:
        d = raw[ph.name]
        t0, dur = problem.phase_start(ph, alpha), problem.phase_duration(ph, alpha)
        smp = sample_phase(d, t0, dur, DENSE)
        samples.append(smp)
        for name, (eq, ev) in phase_defects(problem, d, ph.keys, t0, dur, cfg.solver.verify_window).items():
            worst[name] = [max(worst[name][0], eq), max(worst[name][1], ev)]
        power = np.sum(smp["tau"] * smp["v"][nb:], axis=0)
        work += float(np.trapezoid(power, smp["t"]))
    out["interval_position_defect"], out["interval_velocity_defect"] = worst["interval"]
    out["window_position_defect"], out["window_velocity_defect"] = worst["window"]
    out["reintegration_position_defect"], out["reintegration_velocity_defect"] = worst["open_loop"]

    first, final = problem.phases[0].name, problem.phases[-1].name
    q0, v0 = raw[first]["q"][:, 0], raw[first]["v"][:, 0]
    qT, vT = raw[final]["q"][:, -1], raw[final]["v"][:, -1]
    kept = sched.kept_at_touchdown()
    if kept:   # the feet that stay on the ground are at rest after the impact too, their impulse in it
        v_plus, impulse = dyn.impact_pinned(qT, vT, sched.touchdown_keys())
    else:
        v_plus, impulse = dyn.impact(qT, vT, sched.landing_key)
    loss = float(dyn.kinetic(qT, vT)) - float(dyn.kinetic(qT, v_plus))
    within = within_step_touchdowns(problem, raw)
    loss += sum(w["loss"] for w in within)
    q_next, v_next = problem.next_step_start(qT, v_plus, raw.get("step_width", 0.0))
    e0 = dyn.energy(q0, v0)
    e_end = dyn.energy(q_next, v_next)
    out["actuator_work_W"] = work / T
    out["impact_loss_W"] = loss / T
    out["energy_change_W"] = (e_end - e0) / T
    out["energy_balance_residual_W"] = (work - loss - (e_end - e0)) / T
    out["periodicity_q"] = float(np.max(np.abs(q_next - q0)))
    out["periodicity_v"] = float(np.max(np.abs(v_next - v0)))

    pos = dyn.contact_pos                         # each contact's pinned coordinates (models/dynamics.py)
    lay = dyn.layout                              # which rows are tangential, which normal
    normal = list(lay.normal)
    drift, fz_min, fric, excess, cop = 0.0, np.inf, 0.0, -np.inf, np.inf
    cop_xy, yaw_ratio = [np.inf, np.inf], 0.0       # a 3-D flat foot's wrench (transcription/wrench.py)
    mu = cfg.constraints.mu
    z_free, z_margin, t_margin = [], [], []
    last = len(problem.phases) - 1
    nd = dyn.contact_dim                          # a contact's rows: (x, z), in 3-D (x, y, z), flat (x, z, z)
    # by contact key: where the landing foot landed (the origin), and a foot kept on the ground whole
    # at touchdown, the rear foot after the swap, at −(S, 0) (one kept on its toe: from its samples)
    footholds = {problem.phases[0].keys[0]: np.zeros((nd, 1))}
    land_at = np.array(cs.DM(soles.contact_target(lay, problem.landing_at(raw.get("step_width", 0.0))))).ravel()
    footholds.update({sched.swapped(c): -land_at[:, None] for c in kept if not problem.phases[-1].pivot(c)})
    for ip, (ph, smp) in enumerate(zip(problem.phases, samples)):
        m = smp["q"].shape[1]
        at = {key: np.array(pos[key].map(m)(smp["q"]))      # (contact_dim, m) per foot and pinned key
              for key in dict.fromkeys((sched.landing,) + tuple(problem.contacts) + ph.keys)}
        for foot, key in zip(ph.contacts, ph.keys):
            if ip > 0 and foot in sched.touchdowns_after(ip - 1):    # landed within the step: from there on,
                start = np.where(np.isin(np.arange(nd), normal)[:, None], 0.0, at[key][:, :1])  # where it landed
                footholds[key] = start
        for key in ph.keys:           # from its foothold: the origin, the rear foot of a double support −(S, 0)
            on = list(dyn.active_rows(key))         # (a flat foot on its heel or toe: the rows holding it)
            xy = at[key]
            start = np.where(np.isin(np.arange(nd), normal)[:, None], 0.0, xy[:, :1])   # (a foot pinned
            drift = max(drift, float(np.max(np.abs(xy - footholds.get(key, start))[on])))  # later: where it landed)
        for j, key in enumerate(ph.keys):          # each pinned contact's force (rows nd j … nd j + nd − 1)
            fj = smp["f"][nd * j:nd * j + nd]
            ft = np.linalg.norm(soles.tangential(fj, lay), axis=0)          # tangential
            fz = soles.normal_total(fj, lay)                                # normal
            holds = [r for r in normal if r in dyn.active_rows(key)]
            fz_min = min(fz_min, float(fj[holds].min()))                    # each normal row (heel, toe)
            loaded = fz >= FORCE_RESOLUTION
            if dyn.lifted_row(key) is not None:    # on its heel or toe: the lifted point above the ground
                z_free += list(at[key][dyn.lifted_row(key)])
            if loaded.any():
                fric = max(fric, float(np.max(ft[loaded] / fz[loaded])))
                if len(holds) > 1:                 # a flat foot: its centre of pressure to the sole's ends
                    cop = min(cop, float(np.nanmin(soles.cop_margin(fj, lay, problem.robot.sole_length,
                                                                    FORCE_RESOLUTION))))
                if lay.moment:                     # a 3-D flat foot: the wrench's centre of pressure, yaw torque
                    mx, my, yr = wrench.margins(fj, problem.robot.sole, cfg.robot.sole.yaw_friction, lay,
                                                FORCE_RESOLUTION)
                    cop_xy = [min(cop_xy[0], float(np.nanmin(mx))), min(cop_xy[1], float(np.nanmin(my)))]
                    yaw_ratio = max(yaw_ratio, float(np.nanmax(yr)))
            excess = max(excess, float(np.max(ft - mu * fz)))
        released = sched.released_before(ip)
        for foot in sched.free_contacts(ph, (sched.landing,) + tuple(problem.contacts)):
            if sched.has_swing_profile(foot):
                # not the landing interval, nor (after a double support) the lift-off interval
                cols = slice(DENSE if foot in released else 0, m - DENSE if ip == last else m)
                z = list(at[foot][normal][:, cols].min(axis=0))
                z_free += z
                z_margin += z
                t_margin.append(smp["t"][cols])
            else:
                # not the lift-off interval, nor the touchdown interval of a foot landing at the phase's end
                # (a hop's, a skip's hop: transcription/clearance.py has no rows there either)
                cols = slice(DENSE if foot in released else 0, m - DENSE if sched.lands_at_end(ip, foot) else m)
                z_free += list(at[foot][normal][:, cols].min(axis=0))
    out["stance_foot_drift"] = drift
    out["min_normal_force_N"] = float(fz_min)
    out["max_friction_ratio"] = float(fric)
    if np.isfinite(excess):
        out["friction_cone_excess_N"] = float(excess)
    if lay.moment and np.isfinite(cop_xy[0]):
        cop = min(cop_xy)
        out["min_cop_margin_x_m"], out["min_cop_margin_y_m"] = cop_xy
        out["max_yaw_friction_ratio"] = yaw_ratio
    if np.isfinite(cop):
        out["min_cop_margin_m"] = float(cop)

    def ratio(lam):                                # one contact's impulse: |tangential| / normal
        return float(np.linalg.norm(soles.tangential(lam, lay)) / max(soles.normal_total(lam, lay), 1e-9))
    out["landing_impulse_normal_Ns"] = float(min(impulse[r] for r in normal   # each normal row (heel, toe)
                                                 if r in dyn.active_rows(sched.landing_key)))
    out["landing_friction_ratio"] = ratio(impulse[:nd])
    if kept:
        keys = sched.touchdown_keys()
        out["kept_impulse_normal_Ns"] = float(min(impulse[nd * j + r] for j in range(1, len(kept) + 1)
                                                  for r in normal if r in dyn.active_rows(keys[j])))
        out["kept_impulse_friction_ratio"], out["kept_impulse_cone_excess_Ns"] = impulse_friction(
            [impulse[nd * j:nd * j + nd] for j in range(1, len(kept) + 1)], lay, mu)
    if within:        # the touchdowns within the step: the solved velocity jump against the impact map's
        out["within_step_impact_v"] = max(w["map_error"] for w in within)
        out["within_step_impulse_normal_Ns"] = min(w["normal"] for w in within)
        out["within_step_friction_ratio"], out["within_step_impulse_cone_excess_Ns"] = impulse_friction(
            [w["impulse"][nd * j:nd * j + nd] for w in within for j in range(len(w["impulse"]) // nd)], lay, mu)
    rel = sched.released_at_touchdown()
    if rel:
        keys = [contact_key(f, problem.phases[-1].pivot(f)) for f in rel]    # a foot on its toe: the toe
        out["min_release_speed_m_s"] = float(min(
            float((np.array(dyn.contact_jac[k](qT)) @ v_plus)[r]) for k in keys for r in normal
            if r in dyn.active_rows(k)))
        if problem.config.constraints.clearance:
            out["release_speed_over_profile_m_s"] = out["min_release_speed_m_s"] - float(release_speed_least(
                problem, problem.config.constraints.swing_height, problem.config.gait.step_period))
    out["min_foot_clearance_m"] = float(min(z_free)) if z_free else 0.0
    t_sw = np.concatenate(t_margin) if t_margin else np.zeros(0)
    if z_margin:                                  # (a hop's foot has no swing-height profile)
        out["min_swing_height_margin_m"] = float(np.min(np.array(z_margin) - problem.swing_height_profile(t_sw, alpha)))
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
    out.update(guide.figures(problem, raw))                  # the lateral guide's reaction (guided 3-D)
    return out


def within_step_touchdowns(problem: GaitProblem, raw: dict) -> list[dict]:
    """Each touchdown within the step (Schedule.touchdowns_after), recomputed from the solved state
    before it: the kinetic energy it takes (``loss``, J, from the solved velocities on both sides),
    the largest difference between the solved velocity after it and the impact map's (eq. 50 with
    every contact of the next phase at rest; ``map_error``), the map's impulse (its contacts' rows
    in the next phase's order) and its least normal row (``normal``, N s)."""
    dyn, sched = problem.dyn, problem.schedule
    out = []
    for i in sched.touchdown_transitions():
        prev, nxt = problem.phases[i], problem.phases[i + 1]
        q, v_minus = raw[prev.name]["q"][:, -1], raw[prev.name]["v"][:, -1]
        v_solved = np.asarray(raw[nxt.name]["v"], float)[:, 0]
        v_map, impulse = dyn.impact_pinned(q, v_minus, nxt.keys)
        normal = min(float(impulse[dyn.contact_dim * j + r]) for j, key in enumerate(nxt.keys)
                     for r in dyn.layout.normal if r in dyn.active_rows(key))
        out.append({"loss": float(dyn.kinetic(q, v_minus)) - float(dyn.kinetic(q, v_solved)),
                    "map_error": float(np.max(np.abs(v_solved - v_map))), "impulse": impulse, "normal": normal})
    return out


def failed_checks(problem: GaitProblem, fig: dict) -> list[str]:
    """Names of the verification figures outside their tolerances (the table in :mod:`.checks`)."""
    return checks.failed_checks(problem.config, fig)



