"""Actuator, take-off, posture and touchdown rows of the collocation NLP.

What a designer sizes motors with needs actuators that behave like actuators
and a gait a robot can live with (``[constraints]`` in the config):

- torque continuity at lift-off and at landing (the last torque of the step
  equals the next step's first torque, legs swapped by the joint part of K);
- a torque-rate limit |τ_{k+1} − τ_k| ≤ r·h_k between consecutive knots, per
  actuator type or one value for all joints (the control is linear on each
  interval, the ``linear_control`` rows, so this bounds dτ/dt everywhere);
  across the transitions, where no time passes, it is continuity;
- a take-off ramp: F_n(t) ≤ r·m g·(t_liftoff − t) in the stance phase that
  ends with a lift-off, so the force reaches zero over a time, not one interval;
- the base (torso) pitch range;
- the landing foot's velocity just before impact (a "soft landing").
- each drive's limits (``drive_limits``; config.Drive): the terminal voltage
  ``R (τ + τ_f)/(k_t G) + k_t G ω`` within ±``voltage`` and the current's torque
  ``τ + τ_f`` within ±``k_t G peak_current`` (:func:`drive_rows`).

(The friction cone at the quarter points of each interval was tried and dropped: near lift-off,
where the ramp makes the cone tiny, both sides of it are nearly active at every point and quarter
point, the constraints are degenerate, and IPOPT's Hessian regularisation rose to 1e7: 0.8 s per
iteration instead of 0.1 s on the default case.)

The functions only read the phase blocks (Q, V, A, U, F: rows × points,
knots at even and midpoints at odd columns) and the phase's interval lengths,
and use operations valid for casadi SX and MX alike (slicing, concatenation,
arithmetic, ``mtimes``, Function calls on single columns).  Rows are scaled to
O(1) like the others: torques by ``TORQUE_SCALE``, forces by m g.  Hooked into
``collocation.build`` by two calls: :func:`phase_rows` once per phase and
:func:`transition_rows` once after the phases.
"""
from __future__ import annotations

import casadi as cs
import numpy as np

from ..config import FRICTION_SPEED

TORQUE_SCALE = 50.0   # N m, as the other torque rows of the transcription


def torque_rate_limits(problem) -> np.ndarray:
    """|dτ/dt| bound per joint in N m/s (inf: none): the joint's actuator type's
    ``torque_rate_limit``, else ``constraints.max_torque_rate``."""
    default = problem.config.constraints.max_torque_rate
    out = []
    for d in problem.joint_drives:
        r = d.torque_rate_limit if d.torque_rate_limit is not None else default
        out.append(np.inf if r is None else float(r))
    return np.array(out)


def _tanh(x):
    return cs.tanh(x) if isinstance(x, (cs.SX, cs.MX, cs.DM)) else np.tanh(x)


def friction_torque(drive, omega):
    """The drive's friction at the joint, ``τ_f = c·tanh(ω/ω_c) + b·ω`` (N m; ω_c
    config.FRICTION_SPEED), for numbers, numpy arrays or casadi expressions."""
    out = drive.viscous_friction * omega
    if drive.coulomb_friction:
        out = out + drive.coulomb_friction * _tanh(omega / FRICTION_SPEED)
    return out


def _ratio(drive, gear):
    return drive.gear_ratio if gear is None else gear


def drive_current(drive, tau, omega, gear=None):
    """The motor current ``i = (τ + τ_f)/(k_t G)`` (A) at joint torque τ and speed ω (``gear``:
    G as a number or casadi expression, a design variable; None: the drive's)."""
    return (tau + friction_torque(drive, omega)) / (drive.torque_constant * _ratio(drive, gear))


def terminal_voltage(drive, tau, omega, gear=None):
    """The motor's terminal voltage ``R i + k_t G ω`` (V): the motor equation V = R i + k_e ω_m
    with ω_m = G ω and k_e = k_t (SI), inductance neglected (config.Drive)."""
    return (drive.resistance * drive_current(drive, tau, omega, gear)
            + drive.torque_constant * _ratio(drive, gear) * omega)


def drive_limit_list(problem) -> list[tuple[int, str]]:
    """The drive limits the NLP holds: (joint, "voltage" | "current") for each joint whose drive
    sets ``voltage`` or ``peak_current``, none with ``constraints.drive_limits`` off.  A peak
    current of a frictionless drive at or above the joint's torque limit is left out: the
    torque bounds hold it already (the same bound, at the same knots), unless its gear ratio is
    a design variable (``design.optimize``: gear_ratio), whose lower values lower the peak torque."""
    if not problem.config.constraints.drive_limits:
        return []
    out = []
    tlim = problem.tau_limit
    variable = "gear_ratio" in problem.config.design.optimize
    for i, d in enumerate(problem.joint_drives):
        if d.voltage is not None:
            out.append((i, "voltage"))
        if d.peak_current is not None and not (d.coulomb_friction == 0 and d.viscous_friction == 0
                                               and d.peak_torque >= tlim[i] and not variable):
            out.append((i, "current"))
    return out


def drive_ratio(drive, kind: str, tau, omega, gear=None):
    """Terminal voltage / supply (``kind`` "voltage") or current / peak current ("current");
    ``gear``: G (a design variable), None: the drive's."""
    if kind == "voltage":
        return terminal_voltage(drive, tau, omega, gear) / drive.voltage
    return drive_current(drive, tau, omega, gear) / drive.peak_current


def coulomb_allowance(drive, kind: str) -> float:
    """How far above 1 the ratio of :func:`drive_ratio` may rise between the rows' points, in
    the worst case, through the Coulomb friction alone: 2·R c/(k_t G V) for the voltage,
    2 c/(k_t G i_peak) for the current (0 without Coulomb friction; :func:`drive_rows`)."""
    if not drive.coulomb_friction:
        return 0.0
    kG = drive.torque_constant * drive.gear_ratio
    if kind == "voltage":
        return 2 * drive.resistance * drive.coulomb_friction / (kG * drive.voltage)
    return 2 * drive.coulomb_friction / (kG * drive.peak_current)


def bezier_points(u0, u1, w0, w1, a0, a1, h):
    """The cubic Bézier control points, four each, of an interval's torque (linear from u0 to
    u1) and joint speed (the cubic from w0 to w1 with slopes a0, a1 over its length h):
    ``([u0, (2u0 + u1)/3, (u0 + 2u1)/3, u1], [w0, w0 + h a0/3, w1 − h a1/3, w1])``."""
    return ([u0, (2 * u0 + u1) / 3, (u0 + 2 * u1) / 3, u1], [w0, w0 + h * a0 / 3, w1 - h * a1 / 3, w1])


def drive_rows(problem, cons, ip: int, blocks, hrow, gear=None) -> None:
    """The drive limits of phase ``ip`` (:func:`drive_limit_list`), each row a
    :func:`drive_ratio` in [−1, 1] (``gear``: per joint G as a casadi expression, a design
    variable, or None; None: the drives' ratios).

    Where they sit.  On an interval of length h the torque is linear (the ``linear_control``
    rows) and the joint speed ω the cubic with ω(0) = ω_k, ω(h) = ω_{k+1}, ω'(0) = a_k,
    ω'(h) = a_{k+1} (Hermite–Simpson; the interpolants the verification samples,
    transcription/sampling.py).  Both written as cubic Bézier curves, their control points are
    τ_k, (2τ_k + τ_{k+1})/3, (τ_k + 2τ_{k+1})/3, τ_{k+1} and ω_k, ω_k + h a_k/3,
    ω_{k+1} − h a_{k+1}/3, ω_{k+1}; the rows sit at these four pairs of every interval (the
    knots once: at a lift-off with continuous torques the first knot of the next phase is the
    same point).  Where the ratio has no term linear in ω (the current of a drive without
    viscous friction) only the knots: the torque's line lies between them.

    What holds.  Without Coulomb friction the ratio is an affine function of (τ, ω), so on
    every interval a cubic whose Bézier control points are the rows: the whole curve, knots,
    midpoints and every point between them, lies in [−1, 1] (convex hull; sufficient, and
    conservative by the curve's bend, O(h²)).  At the knots the rows are the motor equation
    itself, Coulomb friction included.  With Coulomb friction c the term c·tanh(ω/ω_c) is taken
    at the control points' ω, and between them it may differ by up to its whole range: the
    ratio stays within 1 + :func:`coulomb_allowance` (2 R c/(k_t G V) for the voltage), and
    within 1/400 of that allowance on an interval whose ω control points all lie beyond 3 ω_c
    on one side (tanh saturated there)."""
    for i, kind, ratio in _drive_ratios(problem, ip, blocks, hrow, gear):
        cons.add(f"{problem.phases[ip].name}.drive_{kind}", ratio, -1.0, 1.0)


def _hcat(*parts):
    if any(isinstance(x, (cs.SX, cs.MX)) for x in parts):
        return cs.horzcat(*parts)
    return np.hstack([np.asarray(x, float).reshape(1, -1) for x in parts])


def _drive_ratios(problem, ip: int, blocks, hrow, gear=None):
    """(joint, kind, row of :func:`drive_ratio` at the points of :func:`drive_rows`) for each
    drive limit of phase ``ip``: casadi rows in the NLP, numbers from a solution's arrays."""
    limits = drive_limit_list(problem)
    if not limits:
        return
    _, V, A, U, _ = blocks
    P = U.shape[1]
    nb = problem.nb
    first = 2 if ip > 0 and continuity_required(problem) else 0
    drives = problem.joint_drives
    for i, kind in limits:
        d = drives[i]
        u, w, acc = U[i:i + 1, :], V[nb + i:nb + i + 1, :], A[nb + i:nb + i + 1, :]
        tau, om = u[:, first:P:2], w[:, first:P:2]                       # the knots
        if kind == "voltage" or d.viscous_friction:
            u0, u1, w0, w1 = u[:, 0:P - 1:2], u[:, 2:P:2], w[:, 0:P - 1:2], w[:, 2:P:2]
            a0, a1 = acc[:, 0:P - 1:2], acc[:, 2:P:2]
            taus, oms = bezier_points(u0, u1, w0, w1, a0, a1, hrow)
            tau, om = _hcat(tau, *taus[1:3]), _hcat(om, *oms[1:3])
        yield i, kind, drive_ratio(d, kind, tau, om, None if gear is None else gear[i])


def drive_limit_excess(problem, raw: dict, step_period: float) -> float:
    """The largest |:func:`drive_ratio`| of ``raw`` (a solution's arrays: transcription.unpack)
    at the points where :func:`drive_rows` bounds it, over every phase and drive limit of
    ``problem`` (0 where it has none): at most 1 where the rows hold.  With the drives' fixed
    gear ratios (not for design variables)."""
    worst = 0.0
    alpha = raw["alpha"]
    for ip, ph in enumerate(problem.phases):
        d = raw[ph.name]
        blocks = (d["q"], np.asarray(d["v"], float), np.asarray(d["a"], float), np.asarray(d["tau"], float), None)
        hrow = (float(ph.fraction(alpha)) * step_period * np.diff(np.asarray(d["mesh"], float)))[None, :]
        for _, _, ratio in _drive_ratios(problem, ip, blocks, hrow):
            worst = max(worst, float(np.max(np.abs(ratio))))
    return worst


def continuity_required(problem) -> bool:
    """Torques continuous across the transitions: asked for, or implied by a rate limit."""
    return problem.config.constraints.torque_continuity or bool(np.isfinite(torque_rate_limits(problem)).any())


def _interval_row(h, N: int):
    """The N interval lengths as a 1×N row (h: a scalar or N values, casadi or numeric)."""
    if not isinstance(h, (cs.SX, cs.MX, cs.DM)):
        h = cs.DM(np.asarray(h, float))
    if h.numel() == 1:
        return h * cs.DM.ones(1, N)
    if h.numel() != N:
        raise ValueError(f"{h.numel()} interval lengths for {N} intervals")
    return cs.reshape(h, 1, N)


def _remaining_time(hrow, N: int):
    """Time left to the end of the phase at each of the 2N+1 points (1×(2N+1))."""
    gaps = cs.reshape(cs.repmat(hrow / 2, 2, 1), 1, 2 * N)      # h_0/2, h_0/2, h_1/2, ...
    tri = cs.DM(np.tril(np.ones((2 * N, 2 * N + 1))))          # rem_j = Σ_{i ≥ j} gap_i
    return cs.mtimes(gaps, cs.sparsify(tri))


def releases_contact(problem, ip: int) -> bool:
    """Phase ip ends with a lift-off of one of its contacts (the next phase does not pin it)."""
    return bool(problem.schedule.released_after(ip))


def phase_rows(problem, cons, ip: int, blocks, h, gear=None) -> None:
    """Rows of phase ``ip``: torque rate, take-off ramp, pitch range, drive limits.

    ``blocks`` = (Q, V, A, U, F) of the phase (F None in flight); ``h`` its
    interval lengths (one value for a uniform mesh, or N values); ``gear``: per joint the
    gear ratio's design variable or None (:func:`drive_rows`)."""
    c = problem.config.constraints
    ph = problem.phases[ip]
    Q, _, _, U, F = blocks
    P = U.shape[1]
    N = (P - 1) // 2
    hrow = _interval_row(h, N)
    name = ph.name

    rate = torque_rate_limits(problem)
    for i in map(int, np.flatnonzero(np.isfinite(rate))):
        du = U[i, 2:P:2] - U[i, 0:P - 1:2]      # knot to knot (casadi: no negative slice bounds)
        step = float(rate[i]) * hrow        # a Python float: numpy scalars do not multiply casadi types
        cons.add(f"{name}.torque_rate", cs.horzcat(du - step, du + step) / TORQUE_SCALE,
                 np.r_[np.full(N, -np.inf), np.zeros(N)], np.r_[np.zeros(N), np.full(N, np.inf)])

    if c.takeoff_ramp and c.unilateral and F is not None and releases_contact(problem, ip):
        mg = problem.dyn.total_mass * problem.dyn.gravity
        rem = _remaining_time(hrow, N)
        # the last point is liftoff.normal_force_zero (an equality): not repeated here
        gone = problem.schedule.released_after(ip)
        nd = problem.dyn.contact_dim
        for j in (j for j, foot in enumerate(ph.contacts) if foot in gone):
            normal = problem.dyn.layout.normal          # the normal force: its rows' sum (a flat foot's two)
            fz = sum((F[nd * j + r, :P - 1] for r in normal[1:]), F[nd * j + normal[0], :P - 1])
            cons.add(f"{name}.takeoff_ramp", fz / mg - c.max_normal_force_rate * rem[:, :P - 1],
                     -np.inf, 0.0)

    if c.pitch_limits and "pitch" in problem.base.coordinates:
        k = problem.base.coordinates.index("pitch")
        last = len(problem.phases) - 1
        # a phase's first point equals the previous phase's last (continuity) and the step's
        # last pitch equals its first (periodicity): each value bounded once
        first = 1 if ip > 0 else 0
        end = P - 1 if ip == last else P
        cons.add("posture.pitch", Q[k, first:end], c.pitch_min, c.pitch_max)

    drive_rows(problem, cons, ip, blocks, hrow, gear)


def transition_rows(problem, cons, phase_blocks) -> None:
    """Torque continuity at lift-off and at landing, touchdown velocity bounds (at the step's touchdown
    and at each within it).

    ``phase_blocks``: (Q, V, A, U, F) of every phase in order."""
    c = problem.config.constraints
    nb = problem.nb
    if continuity_required(problem):
        for (_, _, _, Ua, _), (_, _, _, Ub, _) in zip(phase_blocks, phase_blocks[1:]):
            cons.add("liftoff.torque_continuity", (Ub[:, 0] - Ua[:, -1]) / TORQUE_SCALE)
        # the next step starts with the legs swapped: its first torque is Kj τ(T)
        Kj = cs.DM(problem.K[nb:, nb:])
        U_first, U_last = phase_blocks[0][3], phase_blocks[-1][3]
        cons.add("landing.torque_continuity", (cs.mtimes(Kj, U_last[:, -1]) - U_first[:, 0]) / TORQUE_SCALE)
    if c.soft_landing:
        Q, V = phase_blocks[-1][0], phase_blocks[-1][1]
        qT, vT = Q[:, -1], V[:, -1]
        v_foot = cs.mtimes(problem.dyn.point_jac[problem.schedule.landing](qT), vT)
        cons.add("landing.touchdown_forward_speed", v_foot[0], -c.touchdown_forward_speed,
                 c.touchdown_forward_speed)
        cons.add("landing.touchdown_down_speed", v_foot[-1], -c.touchdown_down_speed, np.inf)
        sched = problem.schedule
        for i in sched.touchdown_transitions():     # the touchdowns within the step, alike
            Q, V = phase_blocks[i][0], phase_blocks[i][1]
            for foot in sched.touchdowns_after(i):
                v_foot = cs.mtimes(problem.dyn.point_jac[foot](Q[:, -1]), V[:, -1])
                cons.add("touchdown.forward_speed", v_foot[0], -c.touchdown_forward_speed, c.touchdown_forward_speed)
                cons.add("touchdown.down_speed", v_foot[-1], -c.touchdown_down_speed, np.inf)
