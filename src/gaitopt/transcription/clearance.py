"""A free foot's clearance between the collocation points.

The clearance rows of collocation.py hold a free foot's height z at the points: the landing
foot's above the swing-height profile (problem/gait.py: swing_profile), every other free foot's
above the ground, and a pivoting flat foot's lifted heel or toe above the ground
(collocation.pivot_clearance_rows).  Between the points the foot follows z(q(t)), q(t) the
interval's Hermite–Simpson cubic (what the verification and trajectory.csv sample, sampling.py).
Each interval has three points, its knots and its midpoint, with q and v (v the cubic's slope
there too).  On a half interval of length h/2 the margin d(t) = z(q(t)) − least(t) (least: the
profile, or 0) has the cubic Hermite interpolant through d_j, d_{j+1} with slopes
d'_j = J_z(q_j) v_j − least'(t_j), d'_{j+1}; its Bézier control points are d_j, d_j + (h/2) d'_j/3,
d_{j+1} − (h/2) d'_{j+1}/3, d_{j+1}.  The point rows hold the outer two ≥ 0; :func:`between_rows`
bounds the inner two ≥ −SLACK (10 µm), so the whole interpolant lies above −SLACK (convex hull;
sufficient, conservative by its bend: O(h²), a quarter of a whole interval's hull's, whose rows
made the default walk 806.1 W instead of 727.4 W).  The sampled height z(q(t)) differs from that
interpolant by O(h⁴): at most 0.17 µm measured (the default run 0.05 µm, the walk 0.17 µm); the
verification's tolerance (results/checks.py) is SLACK plus 20 µm.

The rows are screened like the drive limits (api.py: _screened): a solve is made without them
first and kept where its control points hold (between_margin ≥ −SLACK), else solved again with
them from that solution.

Where the foot is on the ground by construction, a row would repeat the contact's own zero
height and speed (nearly dependent rows), or force what the contact does not choose:

- a foot released at touchdown gets no row at its first interval's first control point: d_0 is
  zero there and d'_0 ≥ 0 the release-speed row (collocation.py: ``landing.release_velocity``);
- a foot's lift-off interval gets none: it leaves at rest (zero height and speed) with the
  acceleration its force's ramp to zero leaves it, so its margin starts at third order, where the
  second control point is zero (tight: Bolt in 3-D took 743 iterations, 105 without it) or, under
  the from-rest profile's curvature after a double support, negative in the continuous problem
  too (the double-support walk did not converge in 806 iterations, against 32); the
  verification leaves that interval out as well;
- the landing foot's touchdown interval gets none: it ends on the ground at the speed the
  touchdown rows allow, which may be slower than the profile's descent (the verification leaves
  that interval out too); nor does the touchdown interval of a foot landing within the step (a
  skip's hop) or of a hop's foot, alike;
- a pivoting foot's lifted point gets none on a heel rise's first interval (it leaves the ground
  at rest) nor on a toe strike's last (it lands there): :func:`pivot_plan`.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as cs
import numpy as np

from ..models.dynamics import PlanarDynamics, function_name
from ..problem.gait import swing_from_rest, swing_profile

# How far below zero (m) an inner control point may lie.  At 0 the rows of a point where the foot
# grazes its bound (d = 0, d' = 0: the point row and the control points on both sides, three rows
# in the span of ∇d and ∇d') are linearly dependent: the default run (the rows in its NLP from the
# start, on whole intervals) then took 844 iterations to a 3 % dearer optimum, at 10 µm 105 to the
# optimum it has without these rows.  The interpolant is held above −SLACK; results/checks.py's
# tolerance adds the sampled gap to it.
SLACK = 1e-5


@dataclass(frozen=True)
class Plan:
    """A free foot's clearance rows in one phase (:func:`plan`)."""

    knots: np.ndarray     # an inner control point's row each: the collocation point (0 … 2N) it is taken at
    consts: np.ndarray    # 2 × len(knots): the point's fraction of the phase, the signed half-interval length
    points: np.ndarray    # the collocation points (0 … 2N) that keep a point row


def height_rate(dyn: PlanarDynamics, foot: str) -> cs.Function:
    """``(q, v) → (z, ż)`` of ``foot``'s normal rows (a point foot's z; a flat foot's heel and
    toe z, columns of two): ż = J_z(q) v, the normal rows of the model's contact Jacobian (no
    differentiation here: a build from the derivative cache differentiates nothing)."""
    q, v = cs.SX.sym("q", dyn.nq), cs.SX.sym("v", dyn.nq)
    pos, rate = dyn.contact_pos[foot](q), cs.mtimes(dyn.contact_jac[foot](q), v)
    rows = list(dyn.layout.normal)
    return cs.Function(function_name("height_rate", foot), [q, v],
                       [cs.vertcat(*[pos[r] for r in rows]), cs.vertcat(*[rate[r] for r in rows])],
                       ["q", "v"], ["z", "z_dot"])


def profile_and_slope(s, height, from_rest: bool):
    """The swing-height profile at swing fraction ``s`` (problem/gait.py: swing_profile) and its
    slope d/ds (casadi or floats): h·4(1 − 2s), or from rest h·(27/4)(2s − 3s²)."""
    slope = height * 6.75 * (2 * s - 3 * s * s) if from_rest else height * 4 * (1 - 2 * s)
    return swing_profile(s, height, from_rest), slope


def leaves_ground(problem, ip: int, foot: str) -> bool:
    """Whether ``foot`` leaves the ground at phase ``ip``'s start: released at the transition
    before it, or (the first phase) released at the touchdown that began the step."""
    sched = problem.schedule
    if ip == 0:
        return foot in sched.on_ground_at_start()
    return foot in sched.released_after(ip - 1)


def sides(problem, ip: int, foot: str, N: int) -> tuple[list[bool], list[bool]]:
    """Per interval of phase ``ip`` (N intervals) whether its first inner control point, and whether
    its other three (:func:`half_rows`), get a row (the module's docstring: none at the first of the
    interval after a release at touchdown, none on a lift-off interval, none on the landing foot's
    touchdown interval, nor any foot's whose touchdown ends the phase)."""
    touchdown = problem.schedule.lands_at_end(ip, foot)
    n = N - 1 if touchdown else N
    leaves = leaves_ground(problem, ip, foot)
    lift_off = leaves and ip > 0          # at rest, off a contact whose force has gone to zero
    second = [k < n and not (k == 0 and lift_off) for k in range(N)]
    first = [k < n and not (k == 0 and leaves) for k in range(N)]
    return first, second


def half_rows(m: np.ndarray, first: list[bool], second: list[bool]) -> tuple[list, list]:
    """(point, (fraction, signed half length)) of each inner control point of the halves of the
    intervals of knots ``m`` that ``first`` and ``second`` name (:func:`sides`): points 2k, 2k+1 and
    2k+1, 2k+2 bound interval k's halves; ``first[k]`` false leaves out the first half's first inner
    point, ``second[k]`` false the interval's other three."""
    dm = np.diff(m)
    knots, consts = [], []
    for k in range(len(m) - 1):
        mid = (m[k] + m[k + 1]) / 2
        if first[k]:
            knots.append(2 * k)
            consts.append((m[k], dm[k] / 2))
        if second[k]:
            knots += [2 * k + 1, 2 * k + 1, 2 * k + 2]
            consts += [(mid, -dm[k] / 2), (mid, dm[k] / 2), (m[k + 1], -dm[k] / 2)]
    return knots, consts


def pivot_plan(problem, meshes: dict, ip: int, key: str) -> Plan:
    """The rows of a pivoting flat foot's lifted sole point (contact key ``key`` of phase ``ip``,
    on its heel or toe) between the points: none on the phase's first interval where the foot was
    flat before it (the point leaves the ground at rest, a heel rise), none on its last where it is
    flat after (the toe strike lands the point).  ``points``: the point rows
    (collocation.pivot_clearance_rows)."""
    phases = problem.phases
    ph = phases[ip]
    foot = ph.contacts[ph.keys.index(key)]
    m = np.asarray(meshes[ph.name], float)
    N = len(m) - 1
    before = phases[ip - 1] if ip > 0 else None
    after = phases[ip + 1] if ip + 1 < len(phases) else None
    rise = before is not None and foot in before.contacts and before.pivot(foot) == ""
    strike = after is not None and foot in after.contacts and after.pivot(foot) == ""
    keep = [not (k == 0 and rise) and not (k == N - 1 and strike) for k in range(N)]
    knots, consts = half_rows(m, keep, keep)
    pts = np.arange(int(rise), 2 * N + 1 - int(strike))
    return Plan(np.array(knots, dtype=int), np.array(consts, float).reshape(-1, 2).T, pts)


def lifted_rate(dyn: PlanarDynamics, key: str, row: int) -> cs.Function:
    """``(q, v) → (z, ż)`` of contact ``key``'s lifted sole point (its pinned row ``row``)."""
    q, v = cs.SX.sym("q", dyn.nq), cs.SX.sym("v", dyn.nq)
    return cs.Function(function_name("lifted_rate", key), [q, v],
                       [dyn.contact_pos[key](q)[row], cs.mtimes(dyn.contact_jac[key](q), v)[row]],
                       ["q", "v"], ["z", "z_dot"])


def pivot_between_rows(st, dyn: PlanarDynamics, name: str, key: str, row: int, rows: Plan, *, timing,
                       alpha_in: list) -> None:
    """Rows ``NAME.pivot_clearance_between``: the inner Bézier control points of the lifted sole
    point's height on the half intervals ``rows`` names ≥ −SLACK (``timing`` as :func:`between_rows`)."""
    knots, consts = rows.knots, rows.consts
    if not len(knots):
        return
    zr = lifted_rate(dyn, key, row)

    def body(v, p, cc):
        z, zd = zr(v[0], v[1])
        return [(f"{name}.pivot_clearance_between", z + cc[1] * timing(v, p)[0] * zd / 3, -SLACK, np.inf)], None
    st.piece(f"{name}_pivot_clearance_between_{key}", [(f"{name}.q", knots), (f"{name}.v", knots)] + alpha_in,
             len(knots), body, consts=consts)


def plan(problem, meshes: dict, ip: int, foot: str) -> Plan:
    """The rows of ``foot``'s clearance in phase ``ip`` (``meshes``: each phase's knots): the inner
    control points of :func:`sides`, and every point but the landing point and, from lift-off on,
    the first (the contact's own zero height; after the first phase without the contact, a
    repeat of the previous phase's last point)."""
    phases = problem.phases
    m = np.asarray(meshes[phases[ip].name], float)
    N = len(m) - 1
    first, second = sides(problem, ip, foot, N)
    knots, consts = half_rows(m, first, second)
    sched = problem.schedule
    landing = foot == sched.landing
    pts = np.arange(2 * N + 1)
    if foot in sched.released_before(ip) or (landing and ip == 0 and foot in sched.on_ground_at_start()):
        pts = pts[1:]
    if problem.schedule.lands_at_end(ip, foot):
        pts = pts[:-1]
    return Plan(np.array(knots, dtype=int), np.array(consts, float).reshape(-1, 2).T, pts)


def between_rows(st, dyn: PlanarDynamics, name: str, foot: str, rows: Plan, *, timing, alpha_in: list,
                 swing=None) -> None:
    """Rows ``NAME.swing_clearance_between`` (``swing`` given: the landing foot above its profile)
    or ``NAME.liftoff_clearance_between`` (above the ground): the inner Bézier control points of
    ``foot``'s margin on the intervals of phase ``name`` that ``rows`` names ≥ −SLACK (the
    module's docstring).

    ``timing(var, p) → (duration, start)`` of the phase (s; α and an optimal stride's period the
    last inputs, ``alpha_in``); ``swing``: ``least(var, p, fraction) → (least, least')`` with
    least' in m/s, or None for the ground."""
    knots, consts = rows.knots, rows.consts
    if not len(knots):
        return
    zr = height_rate(dyn, foot)
    group = f"{name}.swing_clearance_between" if swing is not None else f"{name}.liftoff_clearance_between"

    def body(v, p, cc):
        dur, _ = timing(v, p)
        z, zd = zr(v[0], v[1])
        if swing is not None:
            least, rate = swing(v, p, cc[0])
            z, zd = z - least, zd - rate
        return [(group, z + cc[1] * dur * zd / 3, -SLACK, np.inf)], None
    st.piece(f"{name}_{group.split('.')[1]}_{foot}", [(f"{name}.q", knots), (f"{name}.v", knots)] + alpha_in,
             len(knots), body, consts=consts)


def between_margin(problem, raw: dict) -> float:
    """The least inner Bézier control point (m) of every free foot's clearance margin over the
    intervals :func:`between_rows` constrains, at a solution's arrays ``raw``
    (Transcription.unpack): ≥ −SLACK where the rows hold; +inf where there are none."""
    c = problem.config.constraints
    if not c.clearance or not c.clearance_between_points:
        return np.inf
    sched, dyn = problem.schedule, problem.dyn
    T = problem.config.gait.step_period
    H = problem.config.constraints.swing_height
    alpha = raw["alpha"]
    lo = float(sched.swing_start(alpha))
    from_rest = swing_from_rest(problem)
    meshes = {ph.name: np.asarray(raw[ph.name]["mesh"], float) for ph in problem.phases}
    worst = np.inf
    for ip, ph in enumerate(problem.phases):
        d = raw[ph.name]
        t0, dur = problem.phase_start(ph, alpha), problem.phase_duration(ph, alpha)
        for foot in sched.free_contacts(ph, (sched.landing,) + tuple(problem.contacts)):
            landing = sched.has_swing_profile(foot)
            rows = plan(problem, meshes, ip, foot)
            knots, consts = rows.knots, rows.consts
            if not len(knots):
                continue
            zr = height_rate(dyn, foot)
            for j, (frac, dmk) in zip(knots, consts.T):
                z, zd = (np.array(a).ravel() for a in zr(d["q"][:, j], d["v"][:, j]))
                if landing:
                    s = ((t0 + frac * dur) / T - lo) / (1 - lo)
                    least, slope = profile_and_slope(s, H, from_rest)
                    z, zd = z - float(least), zd - float(slope) / (T * (1 - lo))
                worst = min(worst, float(np.min(z + dmk * dur * zd / 3)))
        if not c.unilateral:
            continue
        for key in ph.keys:
            r = dyn.lifted_row(key)
            if r is None:
                continue
            rows = pivot_plan(problem, meshes, ip, key)
            zr = lifted_rate(dyn, key, r)
            for j, dmk in zip(rows.knots, rows.consts[1]):
                z, zd = (float(a) for a in zr(d["q"][:, j], d["v"][:, j]))
                worst = min(worst, z + dmk * dur * zd / 3)
    return worst

