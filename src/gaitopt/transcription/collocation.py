"""Direct collocation of the gait problem: Hermite–Simpson (separated form)
per phase, implicit (inverse-dynamics) dynamics, exact Hessians via casadi.

Per phase with N intervals there are 2N+1 points (knots at even, midpoints at
odd indices) holding q, v, a, τ and — in stance — the contact force f.  At
every point: ``M(q) a + h(q, v) = B τ + J_cᵀ f`` (eqs. 5–8 in descriptor
form) and in stance ``J_c a + J̇_c v = 0`` (eq. 4).  Hermite–Simpson links
points (4th-order accurate) on each interval k of length h_k::

    x_m = (x_k + x_{k+1})/2 + h_k/8 (ẋ_k − ẋ_{k+1}),   x_{k+1} − x_k = h_k/6 (ẋ_k + 4ẋ_m + ẋ_{k+1})

A phase's mesh may be non-uniform: ``mesh[phase]`` holds its N+1 knot
positions in [0, 1] (``h_k = (mesh[k+1] − mesh[k])·duration``).

Transitions: continuity at lift-off; at landing the impact (eqs. 48–50)
``M (v⁺ − v⁻) = J_swᵀ Λ, J_sw v⁺ = 0`` with the swing foot at (S, 0); then
periodicity ``q₀ = K q_T − S``, ``v₀ = K v⁺`` (eqs. 10–13).  The phase
durations are αT and (1−α)T with α a decision variable (eq. 18).

The NLP is assembled from *pieces* (``structured.py``): the dynamics, the
Hermite–Simpson rows, friction, clearance and the cost integrand are each one
SX function of one point or interval, with its own exact Jacobian and
Hessian, mapped over the mesh; only the few transition rows are plain casadi
MX.  The step length S, period T, friction coefficient, swing height, Joule
coefficients and regularisation weight are NLP *parameters*
(``PARAMETERS``), so one built solver serves many gaits (``api.Solver``).

With ``[design]`` (config.Design) the gear ratios and parallel springs are decision variables
too, blocks after the landing impulse (transcription/design.py), read by the dynamics, cost,
drive-limit and landing rows; without it the NLP has none of them.  With ``gait.stride =
"optimal"`` the step period is one too, and S = v T (transcription/stride.py).
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as cs
import numpy as np

from ..costs import part_value
from ..models.dynamics import contact_key, function_name
from ..problem.gait import GaitProblem, release_speed_least, swing_from_rest, swing_profile
from . import actuation, clearance, design, lateral, points, soles, stride, wrench
from .guess import initial_guess
from .layout import Constraints, Layout, Parameters
from .structured import Structured

# The electrical and positive-work costs' slacks s ≥ max(part, 0): their scale (W per NLP unit; at
# 10 the slow gait (S 0.3, T 0.6) trapped IPOPT's adaptive barrier parameter at its ceiling) and how
# far above the part they start.  The start decides the iteration count more than any IPOPT option
# (measured, cold solves of the default, slow, positive-work, 2 m/s (S 1, T 0.5) and 2 m/s (S 0.8,
# T 0.4) problems): a constant 1 W start 286/426/420/-/590 iterations, part + 0.01 W 256/721/481/-/350,
# constant 100 W 134/81/192/299/-, 300 W 74/60/223/193/118, 500 W 89/82/112/132/111, 1000 W
# 103/80/243/231/-, part + 100 W 101/110/112/382/-, part + 500 W 112/74/112/138/86, part + m g v
# (589 W at 1 m/s) 91/72/217/-/84.  Interior-point methods want inequality slacks away from their
# bounds.  Adopted: part + 500 W for the built-in 60 kg robot at 1 m/s, scaled by the robot's weight
# times its mean speed (m g S/T; 112/74/112/-/98), so that a small robot's slacks start as far inside
# as a large one's: Bolt took 1319 iterations with a fixed 500 W, 410 with this, 348 with the old 1 W.
# (0.85 m g S/T, 500.3 W here, led the default problem to another local optimum, 0.1 % dearer: the
# path is that sensitive.)
SLACK_SCALE = 100.0
TORQUE_SCALE = actuation.TORQUE_SCALE  # N m per NLP unit, as the torque rows; both at the reference robot
SLACK_START_W = 500.0                  # at the reference weight × speed below
SLACK_START_REFERENCE = 60.0 * 9.81 * 1.0


def slack_start(problem: GaitProblem) -> float:
    """How far above its positive part each cost slack starts (W): 500 W × m g (S/T) / (60 kg ×
    9.81 m/s² × 1 m/s)."""
    g = problem.config.gait
    weight_speed = problem.dyn.total_mass * problem.dyn.gravity * g.step_length / g.step_period
    return SLACK_START_W * weight_speed / SLACK_START_REFERENCE


def robot_scales(problem: GaitProblem) -> dict[str, float]:
    """The robot's torque and power scales relative to the built-in robot's (60 kg, 0.6 m from
    base to foot with every joint at 0): torque ∝ m g L, power ∝ m g √(g L).  Robot-only (not S,
    T), so one built NLP serves every speed; exactly 1 for the built-in robot."""
    dyn = problem.dyn
    foot = np.array(dyn.point_pos[problem.stance_foot](np.zeros(problem.nq))).ravel()
    leg = max(float(np.hypot(foot[0], foot[-1])), 1e-3)      # in the sagittal plane (x, z)
    m, g = dyn.total_mass, dyn.gravity
    return {"torque": m * g * leg / (60.0 * 9.81 * 0.6),
            "power": m * g * np.sqrt(g * leg) / (60.0 * 9.81 * np.sqrt(9.81 * 0.6))}


def objective_scale(problem: GaitProblem, rs: dict[str, float]) -> float:
    """The objective's scale for IPOPT: 1 over the robot's power scale (a cost in W) or torque
    scale squared (torque-squared).  Measured on Bolt (1.25 kg, a 2 W optimum): 410 iterations
    unscaled, 124 scaled, to a 0.9 % better optimum; 56 is its factor."""
    unit = problem.cost.spec.unit
    return 1.0 / (rs["power"] if unit == "W" else rs["torque"] ** 2)


# the NLP parameters: name → (rows, value for a problem)
PARAMETERS = {
    "step_length": (1, lambda p: p.config.gait.step_length),
    "step_period": (1, lambda p: p.config.gait.step_period),
    "mu": (1, lambda p: p.config.constraints.mu),
    "swing_height": (1, lambda p: p.config.constraints.swing_height),
    "regularization": (1, lambda p: p.config.cost.regularization),
    "joule": (None, lambda p: [d.joule_coefficient for d in p.joint_drives]),
}


def uniform_mesh(problem: GaitProblem) -> dict[str, np.ndarray]:
    """Every phase's knots evenly spaced (``solver.intervals_*`` intervals)."""
    return {ph.name: np.linspace(0.0, 1.0, ph.intervals + 1) for ph in problem.phases}


GRADING_GROWTH = 1.5    # each interval's length over the previous one's, from a phase's end inwards


def graded_knots(N: int, first: float, growth: float = GRADING_GROWTH) -> np.ndarray:
    """N+1 knots in [0, 1] with short intervals at both ends: the interval d intervals from the
    nearer end is ``first·growth^d`` times as long as an interior one (at most 1), the lengths
    then scaled to fill the phase.  ``first`` 1: uniform (``linspace``'s knots exactly)."""
    if first >= 1.0:
        return np.linspace(0.0, 1.0, N + 1)
    d = np.minimum(np.arange(N), np.arange(N)[::-1])
    widths = np.minimum(1.0, first * growth ** d.astype(float))
    knots = np.concatenate([[0.0], np.cumsum(widths)])
    knots /= knots[-1]
    knots[-1] = 1.0
    return knots


def default_mesh(problem: GaitProblem) -> dict[str, np.ndarray]:
    """Every phase's knots (``solver.intervals_*`` intervals), graded towards both ends by
    ``solver.mesh_grading`` (:func:`graded_knots`): each end of a phase is a touchdown or a
    lift-off, where the contact force and the accelerations change fastest."""
    first = problem.config.solver.mesh_grading
    return {ph.name: graded_knots(ph.intervals, first) for ph in problem.phases}


def point_fractions(mesh: np.ndarray) -> np.ndarray:
    """Positions in [0, 1] of the 2N+1 collocation points (knots and interval centres)."""
    out = np.empty(2 * len(mesh) - 1)
    out[0::2], out[1::2] = mesh, (mesh[:-1] + mesh[1:]) / 2
    return out


def simpson_weights(mesh: np.ndarray) -> np.ndarray:
    """P×N matrix W with ∫ L dt / duration = L_points · W · (Δmesh)ᵀ (Simpson per interval)."""
    N = len(mesh) - 1
    W = np.zeros((2 * N + 1, N))
    for k in range(N):
        W[2 * k, k] += 1 / 6
        W[2 * k + 1, k] += 4 / 6
        W[2 * k + 2, k] += 1 / 6
    return W


@dataclass
class Transcription:
    """The NLP: x, p, f, g with bounds, the named layouts to read results and the
    structure-exploiting derivative functions (nlpsol options ``jac_g``, ``hess_lag``)."""

    problem: GaitProblem
    layout: Layout
    cons: Constraints
    params: Parameters
    mesh: dict
    x: cs.MX
    p: cs.MX
    objective: cs.MX
    g: cs.MX
    regularization: cs.MX
    derivatives: dict
    objective_scale: float = 1.0      # IPOPT's obj_scaling_factor (robot_scales: 1 for the built-in)
    compiled: object = None           # the jit.Compile of the derivative functions (solver.jit), if any
    design: object = None             # design.Design: the design variables' blocks (config.Design), if any

    def nlp(self) -> dict:
        return {"x": self.x, "p": self.p, "f": self.objective, "g": self.g}

    def differs_from(self, other: "Transcription", p: np.ndarray, seed: int = 0) -> str | None:
        """What makes ``other`` a different NLP from this one (None: the same functions of x
        and p, so one built IPOPT instance solves both, with ``other``'s bounds and
        parameters).  Compared: the variables' layout, the constraint groups, and f, g, the
        gradient, the Jacobian and the Lagrangian's Hessian at two random points near the
        guess, at parameters ``p``.  Numerically, not by graph: the same dynamics loaded from
        the model cache or built anew are equal functions but different graphs."""
        la = [(b.name, b.shape, b.scale) for b in self.layout.blocks.values()]
        lb = [(b.name, b.shape, b.scale) for b in other.layout.blocks.values()]
        if la != lb:
            return "the decision variables"
        if self.cons.groups != other.cons.groups:
            return "the constraint rows"
        rng = np.random.default_rng(seed)
        fg = [cs.Function("fg", [t.x, t.p], [t.objective, t.g]) for t in (self, other)]
        for _ in range(2):
            x = self.layout.guess * (1 + 0.01 * rng.standard_normal(self.layout.size)) \
                + 0.01 * rng.standard_normal(self.layout.size)
            lam = rng.standard_normal(self.cons.size)
            pairs = [("the objective and constraints", fg[0](x, p), fg[1](x, p))]
            for key, args in (("grad_f", (x, p)), ("jac_g", (x, p)), ("hess_lag", (x, p, 1.0, lam))):
                pairs.append((f"the NLP's {key}", self.derivatives[key](*args), other.derivatives[key](*args)))
            for what, ra, rb in pairs:
                ra, rb = ([r] if isinstance(r, cs.DM) else list(r) for r in (ra, rb))
                for u, v in zip(ra, rb):
                    if u.sparsity() != v.sparsity():
                        return what
                    a, b = np.array(u.nonzeros()), np.array(v.nonzeros())
                    if not np.allclose(a, b, rtol=1e-9, atol=1e-9 * max(1.0, float(np.abs(a).max(initial=0.0)))):
                        return what
        return None

    def ring_points(self) -> np.ndarray:
        """Each decision variable's mesh point along the step's time ring (the phases in
        order, each one's points in order; the periodicity rows close the ring), −1 for the
        variables of no point (α, the landing impulse): what solvers/kkt_split.py cuts."""
        lay = self.layout
        points = np.full(lay.size, -1, dtype=np.int64)
        first = 0
        for ph in self.problem.phases:
            n = lay.blocks[f"{ph.name}.q"].shape[1]
            for b in lay.blocks.values():
                if b.name.startswith(ph.name + ".") and b.shape[1] == n:
                    points[b.offset:b.offset + b.shape[0] * n] = first + np.repeat(np.arange(n), b.shape[0])
            first += n
        return points

    def jacobian_structure(self) -> tuple[np.ndarray, np.ndarray]:
        """(rows, columns) of the constraint Jacobian's non-zeros."""
        jac = self.derivatives["jac_g"]
        rows, cols = jac.sparsity_out(jac.n_out() - 1).get_triplet()
        return np.asarray(rows, dtype=np.int64), np.asarray(cols, dtype=np.int64)

    def parameter_values(self, problem: GaitProblem | None = None) -> np.ndarray:
        """p for ``problem`` (default: the one it was built for)."""
        return self.params.values(problem or self.problem)

    def regularization_value(self, x_opt, p_val) -> float:
        """Σ τ² term (mean over the step) at a solution, without its weight."""
        return float(cs.Function("reg", [self.x, self.p], [self.regularization])(x_opt, p_val))

    def unpack(self, x_opt: np.ndarray) -> dict:
        """Physical arrays per phase (with its mesh) plus α and the landing impulse, and the
        design variables' values (``design``: design.Design.values) where there are any."""
        lay = self.layout
        alpha = (float(lay.view(x_opt, "alpha")[0, 0]) if "alpha" in lay.blocks
                 else self.problem.schedule.alpha_fixed)
        out = {"alpha": alpha, "impulse": lay.view(x_opt, "impulse")[:, 0]}
        if self.design is not None and self.design.blocks:
            out["design"] = self.design.values(lay, x_opt)
        period = stride.period(self, x_opt)
        if period is not None:            # an optimal stride: the solved T (S = v T)
            out["step_period"] = period
        if self.problem.three_d:
            w = lateral.solved_width(self, x_opt)
            out["step_width"] = float(self.problem.config.gait.step_width) if w is None else w
        for ph in self.problem.phases:
            d = {k: lay.view(x_opt, f"{ph.name}.{k}") for k in ("q", "v", "a", "tau")}
            d["f"] = (lay.view(x_opt, f"{ph.name}.f") if ph.contacts
                      else np.zeros((self.problem.dyn.contact_dim, d["q"].shape[1])))
            d["mesh"] = np.array(self.mesh[ph.name], float)
            if mid_impulse_block(ph) in lay.blocks:       # the touchdown that begins it (within the step)
                d["impulse"] = lay.view(x_opt, mid_impulse_block(ph))[:, 0]
            out[ph.name] = d
        return out

    def pack(self, raw: dict, problem: GaitProblem | None = None) -> np.ndarray:
        """The scaled decision vector of raw arrays on this transcription's mesh (the
        inverse of ``unpack``; the cost slacks started above their parts for ``problem``'s
        gait, default the one it was built for)."""
        x = self.layout.guess.copy()
        lay = self.layout

        def put(name, val):
            b = lay.blocks[name]
            n = b.shape[0] * b.shape[1]
            x[b.offset:b.offset + n] = np.asarray(val, float).reshape(b.shape).ravel(order="F") / b.scale
        if "alpha" in lay.blocks:
            put("alpha", [[raw["alpha"]]])
        nd = self.problem.dyn.contact_dim
        put("impulse", impulse_guess(raw["impulse"], lay.blocks["impulse"].shape[0] // nd, nd)[:, None])
        if stride.PERIOD in lay.blocks:   # raw's solved period, else the configured one
            lo, hi = stride.bounds(self.problem)
            put(stride.PERIOD, [[float(np.clip(stride.solved_period(problem or self.problem, raw), lo, hi))]])
        if lateral.WIDTH in lay.blocks and "step_width" in raw:
            put(lateral.WIDTH, [[raw["step_width"]]])
        if self.design is not None:       # raw's design values, else the configured design
            for name, col in self.design.columns(raw.get("design")).items():
                put(name, col)
        nb, cost = self.problem.nb, self.problem.cost
        start = slack_start(problem or self.problem)
        for ph in self.problem.phases:
            d = raw[ph.name]
            for k in ("q", "v", "a", "tau") + (("f",) if ph.contacts else ()):
                put(f"{ph.name}.{k}", d[k])
            if mid_impulse_block(ph) in lay.blocks and "impulse" in d:
                put(mid_impulse_block(ph), np.asarray(d["impulse"], float)[:, None])
            for i, val in enumerate(slack_guess(cost, d["tau"], np.asarray(d["v"], float)[nb:], start)):
                if f"{ph.name}.cost.slack{i}" in lay.blocks:
                    put(f"{ph.name}.cost.slack{i}", val)
        return x


def slack_guess(cost, tau, omega, start: float) -> list[np.ndarray]:
    """Each positive part's slack (1 × points) at the part's value (the max of its
    expressions, costs.part_value) plus ``start`` (W, :func:`slack_start`): feasible and well
    inside its bounds."""
    parts = cost.terms(list(np.asarray(tau, float)), list(np.asarray(omega, float))).positive_parts
    return [np.asarray(part_value(part), float)[None, :] + start for part in parts]


def _check_mesh(problem: GaitProblem, mesh: dict) -> dict:
    out = {}
    for ph in problem.phases:
        m = np.asarray(mesh[ph.name], float)
        if m.ndim != 1 or len(m) < 2 or abs(m[0]) > 1e-12 or abs(m[-1] - 1) > 1e-12 or np.any(np.diff(m) <= 0):
            raise ValueError(f"mesh of phase {ph.name!r} must rise from 0 to 1, got {m}")
        out[ph.name] = m
    return out


def build(problem: GaitProblem, guess: dict | None = None, mesh: dict | None = None) -> Transcription:
    """The collocation NLP of ``problem`` on ``mesh`` (default: :func:`default_mesh`), started from
    ``guess`` (raw arrays on the mesh's points; default: the built-in guess)."""
    cfg = problem.config
    dyn = problem.dyn
    nq, n, nb = problem.nq, problem.n_joints, problem.nb
    sched = problem.schedule
    c = cfg.constraints
    mg = dyn.total_mass * dyn.gravity
    nd = dyn.contact_dim                  # a contact force's rows: (x, z), in 3-D (x, y, z), flat (x, z_heel, z_toe)
    lay_c = dyn.layout                    # which of them are tangential and which normal (soles.py)
    yaw_mu = cfg.robot.sole.yaw_friction  # a 3-D flat foot's |m_z| <= yaw_mu F_z (transcription/wrench.py)
    normal, tangent = list(lay_c.normal), list(lay_c.tangent)
    one_lo = np.array([0.0 if (r in normal and c.unilateral) else -np.inf for r in range(nd)])
    mesh = _check_mesh(problem, mesh or default_mesh(problem))
    guess = guess or initial_guess(problem, mesh=mesh)
    lay, cons, par = Layout(), Constraints(), Parameters()
    prm = {name: par.add(name, rows or n, get) for name, (rows, get) in PARAMETERS.items()}
    S, T, mu = prm["step_length"], prm["step_period"], prm["mu"]
    cost_point, part_shape, net_power = points.cost_integrand(problem.cost, n)
    n_pos = len(part_shape)
    part_start = np.concatenate([[0], np.cumsum([k for k, _ in part_shape], dtype=int)])

    # ---------------------------------------------------------------- variables
    free_alpha = sched.alpha_fixed is None
    if free_alpha:
        lo, hi = sched.alpha_bounds       # gait.alpha_min/max, or a [gait.phases] phase's duration bounds
        lay.add("alpha", 1, 1, lb=lo, ub=hi, guess=guess["alpha"])
    q_lo, q_hi = problem.q_bounds
    qlb = np.concatenate([problem.base.lower, q_lo])
    qub = np.concatenate([problem.base.upper, q_hi])
    vlim = np.concatenate([np.full(nb, np.inf), problem.speed_limit])
    tlim = problem.tau_limit
    blocks = []
    rs = robot_scales(problem)
    for ph in problem.phases:
        P = 2 * (len(mesh[ph.name]) - 1) + 1
        gs = guess[ph.name]
        Q = lay.add(f"{ph.name}.q", nq, P, qlb, qub, gs["q"])
        # joint speeds bounded at the knots and, between them, by speed_between_rows (the
        # midpoint's speed is a mean of the interval's Bézier control points: a bound on it too
        # would make the rows of a saturated interval linearly dependent)
        v_ub = np.tile(vlim[:, None], (1, P))
        v_ub[nb + speed_limited_joints(problem), 1::2] = np.inf
        V = lay.add(f"{ph.name}.v", nq, P, -v_ub, v_ub, gs["v"], scale=3.0)
        A = lay.add(f"{ph.name}.a", nq, P, -np.inf, np.inf, gs["a"], scale=30.0)
        # torque bounds at the knots only: a midpoint's torque is its knots' mean (the
        # linear_control rows), inside the bounds already; bounding it too would make three
        # active constraints of every saturated interval linearly dependent
        t_ub = np.tile(tlim[:, None], (1, P))
        t_ub[:, 1::2] = np.inf
        U = lay.add(f"{ph.name}.tau", n, P, -t_ub, t_ub, gs["tau"], scale=TORQUE_SCALE * rs["torque"])
        F = None
        if ph.contacts:
            # nd rows ((x, z), in 3-D (x, y, z)) per pinned contact, in the phase's order
            f_lo = np.tile(one_lo[:, None], (len(ph.contacts), P))
            f_hi = np.full_like(f_lo, np.inf)
            f_guess = np.array(gs["f"], float)
            for j, r in lifted_force_rows(dyn, ph):
                # a flat foot on its heel or toe: the lifted point's force row is zero
                f_lo[nd * j + r], f_hi[nd * j + r], f_guess[nd * j + r] = 0.0, 0.0, 0.0
            for j, rows in releasing_rows(problem, ph):
                # the lift-off rows fix them at zero (no bound beside them)
                f_lo[[nd * j + r for r in rows], -1] = -np.inf
            F = lay.add(f"{ph.name}.f", nd * len(ph.contacts), P, f_lo, f_hi, f_guess, scale=mg)
        for i, sg in enumerate(slack_guess(problem.cost, gs["tau"], np.asarray(gs["v"], float)[nb:],
                                           slack_start(problem))):
            lay.add(f"{ph.name}.cost.slack{i}", 1, P, lb=0.0 if part_shape[i][1] else -np.inf, ub=np.inf,
                    guess=sg, scale=SLACK_SCALE * rs["power"])
        blocks.append((Q, V, A, U, F))
    # the landing foot's impulse, then each contact's that stays on the ground (nd rows each)
    at_rest = (sched.landing,) + sched.kept_at_touchdown()
    at_rest_keys = sched.touchdown_keys()           # each as it lands or stays: a flat foot may be on its heel or toe
    lam_lo, lam_hi = np.tile(one_lo, len(at_rest)), np.full(nd * len(at_rest), np.inf)
    lam_guess = impulse_guess(guess["impulse"], len(at_rest), nd).copy()
    for j, key in enumerate(at_rest_keys):
        r = dyn.lifted_row(key)
        if r is not None:
            lam_lo[nd * j + r] = lam_hi[nd * j + r] = lam_guess[nd * j + r] = 0.0
    Lam = lay.add("impulse", nd * len(at_rest), 1, lam_lo, lam_hi, lam_guess, scale=dyn.total_mass)
    # a touchdown within the step (Schedule.touchdowns_after): the impulse of every contact the next
    # phase pins (the landing feet and those already down), nd rows each, in that phase's order
    mid_impulse = {}
    for i in sched.touchdown_transitions():
        nxt = problem.phases[i + 1]
        lo, hi = np.tile(one_lo, len(nxt.contacts)), np.full(nd * len(nxt.contacts), np.inf)
        start = mid_impulse_guess(guess, nxt, nd, lay_c.normal, dyn.total_mass)
        for j, r in lifted_force_rows(dyn, nxt):
            lo[nd * j + r] = hi[nd * j + r] = start[nd * j + r] = 0.0
        mid_impulse[i] = lay.add(mid_impulse_block(nxt), nd * len(nxt.contacts), 1, lo, hi, start,
                                 scale=dyn.total_mass)
    width = lateral.declare(problem, lay, guess)     # 3-D: the step width (a variable unless fixed)
    des = design.declare(problem, lay, guess)      # gear ratios, springs ([design]); none by default
    T_var = stride.declare(problem, lay, guess)    # the step period (gait.stride = "optimal"); none by default
    free_period = T_var is not None
    if free_period:                                # S = v T at the parameters' speed v
        S, T = S / T * T_var, T_var
    dyn_in = des.piece_inputs(des.dynamics_blocks())
    cost_in = des.piece_inputs((design.GEAR,) if des.gear_types else ())
    st = Structured(lay, par, cons)
    st.start()

    # ---------------------------------------------------------------- pieces per phase
    # the phase timing's inputs, last in a piece's: α (free) and T (an optimal stride)
    alpha_in = ([("alpha", 0)] if free_alpha else []) + ([(stride.PERIOD, 0)] if free_period else [])
    reg_total = 0
    for ip, ph in enumerate(problem.phases):
        name, m = ph.name, mesh[ph.name]
        N = len(m) - 1
        P = 2 * N + 1
        pts = np.arange(P)
        start, share = sched.starts(0.0)[ip], ph.share    # start(α) = a0 + a1 α (linear in α)
        start_slope = sched.starts(1.0)[ip] - start

        def timing(var, p, share=share, start=start, start_slope=start_slope):
            al = var[-1 - free_period] if free_alpha else sched.alpha_fixed
            period = var[-1] if free_period else p["step_period"]
            return (share[0] + share[1] * al) * period, (start + start_slope * al) * period

        def period_of(var, p):
            return var[-1] if free_period else p["step_period"]

        # dynamics at every point (implicit form)
        fd = points.dynamics_residual(dyn, ph.keys, mg, armature_input=des.gear_in_dynamics,
                                      spring_input=bool(des.spring_types))
        keys = ("q", "v", "a", "tau") + (("f",) if ph.contacts else ())

        def dynamics(v, p, cc, fd=fd, name=name, contact=bool(ph.contacts), nk=len(keys)):
            out = fd(*v[:nk], *des.dynamics_args(v[nk:]))
            if contact:
                return [(f"{name}.contact_acceleration", out[0], 0.0, 0.0),
                        (f"{name}.dynamics", out[1], 0.0, 0.0)], None
            return [(f"{name}.dynamics", out, 0.0, 0.0)], None
        st.piece(f"{name}_dynamics", [(f"{name}.{k}", pts) for k in keys] + dyn_in, P, dynamics)

        # Hermite–Simpson on every interval (h_k = Δmesh_k · duration(α))
        def hs(v, p, cc, name=name, timing=timing):
            q0, qm, q1, v0, vm, v1, a0, am, a1, u0, um, u1 = v[:12]
            h = cc[0] * timing(v, p)[0]
            rows = [(f"{name}.linear_control", um - (u0 + u1) / 2, 0.0, 0.0)]
            for (x0, xm, x1), (d0, dm, d1), tag in (((q0, qm, q1), (v0, vm, v1), "q"),
                                                    ((v0, vm, v1), (a0, am, a1), "v")):
                rows.append((f"{name}.hs_mid_{tag}", xm - (x0 + x1) / 2 - h / 8 * (d0 - d1), 0.0, 0.0))
                rows.append((f"{name}.hs_step_{tag}", x1 - x0 - h / 6 * (d0 + 4 * dm + d1), 0.0, 0.0))
            return rows, None
        k = np.arange(N)
        st.piece(f"{name}_hermite_simpson",
                 [(f"{name}.{key}", cols) for key in ("q", "v", "a", "tau") for cols in (2 * k, 2 * k + 1, 2 * k + 2)]
                 + alpha_in, N, hs, consts=np.diff(m)[None, :])

        # contact and clearance, per pinned contact j (its rows nd j … nd j + nd − 1 of the phase's f)
        releasing = lifting_off(problem, ph)
        for j, key in enumerate(ph.keys):
            active = dyn.active_rows(key)
            contact_rows(st, name, j, pts, N, c, releasing, lay_c, mg, active)
            if c.unilateral:
                soles.cop_between_rows(st, name, j, N, lay_c, nd, active)
                wrench.between_rows(st, name, j, N, lay_c, nd, problem.robot.sole, yaw_mu, releasing)
        speed_between_rows(st, problem, name, N, np.diff(m), timing, alpha_in)
        if c.unilateral:
            pivot_clearance_rows(st, problem, ip, pts)
            if c.clearance and c.clearance_between_points:
                for key in ph.keys:
                    if dyn.lifted_row(key) is not None:
                        clearance.pivot_between_rows(st, dyn, name, key, dyn.lifted_row(key),
                                                     clearance.pivot_plan(problem, mesh, ip, key),
                                                     timing=timing, alpha_in=alpha_in)
        if c.clearance:
            fr = point_fractions(m)
            for foot in sched.free_contacts(ph, (sched.landing,) + tuple(problem.contacts)):
                zf = points.point_z(dyn, foot)
                if sched.has_swing_profile(foot):
                    # the landing foot above the swing-height profile h·4s(1−s), s = t/T (zero at
                    # both ends of the step); the landing point itself is on the ground, and so is
                    # the first point where the foot was the support until touchdown (walking):
                    # a row there would repeat the contact's own zero height (nearly dependent
                    # rows, multipliers ~2e8 and 744 iterations for Kelly's walker)
                    # (and after a double support its lift-off point, where the profile is zero)
                    # (transcription/clearance.py: between the points the rows on the margin's Bézier
                    # control points; a point row only where those do not imply it)
                    rows = clearance.plan(problem, mesh, ip, foot)
                    cols = rows.points
                    lo0 = sched.swing_start(0.0)                        # t_lo / T = lo0 + lo1 α
                    lo1 = sched.swing_start(1.0) - lo0
                    from_rest = swing_from_rest(problem)

                    def swing(v, p, cc, zf=zf, name=name, timing=timing, lo0=lo0, lo1=lo1, from_rest=from_rest):
                        dur, t0 = timing(v, p)
                        lo = lo0 + lo1 * (v[-1 - free_period] if free_alpha else sched.alpha_fixed)
                        s = ((t0 + cc[0] * dur) / period_of(v, p) - lo) / (1 - lo)
                        least = swing_profile(s, p["swing_height"], from_rest)
                        return [(f"{name}.swing_clearance", zf(v[0]) - least, 0.0, np.inf)], None
                    if len(cols):
                        st.piece(f"{name}_swing_clearance_{foot}", [(f"{name}.q", cols)] + alpha_in, len(cols),
                                 swing, consts=fr[cols][None, :])

                    def least(v, p, frac, timing=timing, lo0=lo0, lo1=lo1, from_rest=from_rest):
                        dur, t0 = timing(v, p)   # the profile and its rate (m/s) at a knot
                        lo = lo0 + lo1 * (v[-1 - free_period] if free_alpha else sched.alpha_fixed)
                        span = period_of(v, p) * (1 - lo)
                        h, slope = clearance.profile_and_slope((t0 + frac * dur - lo * period_of(v, p)) / span,
                                                               p["swing_height"], from_rest)
                        return h, slope / span
                    if c.clearance_between_points:
                        clearance.between_rows(st, dyn, name, foot, rows, timing=timing, alpha_in=alpha_in,
                                               swing=least)
                else:
                    # (a hop's foot too: its swing is its flight, with no swing-height profile)
                    rows = clearance.plan(problem, mesh, ip, foot)  # from lift-off to touchdown
                    cols = rows.points
                    if len(cols):
                        st.piece(f"{name}_liftoff_clearance_{foot}", [(f"{name}.q", cols)], len(cols),
                                 lambda v, p, cc, zf=zf, name=name: (
                                     [(f"{name}.liftoff_clearance", zf(v[0]), 0.0, np.inf)], None))
                    if c.clearance_between_points:
                        clearance.between_rows(st, dyn, name, foot, rows, timing=timing, alpha_in=alpha_in)

        # cost by Simpson quadrature: Σ_j w_j L_j · duration / T, slacks s ≥ max(part, 0), a part of
        # several expressions one row per expression (s ≥ 0 its bound where floored)
        weights = simpson_weights(m) @ np.diff(m)                         # P

        def cost(v, p, cc, name=name, timing=timing):
            u, om, slacks = v[0], v[1], v[2:2 + n_pos]
            joule = des.joule(p["joule"], v[2 + n_pos]) if cost_in else p["joule"]
            smooth, parts, tau_sq = cost_point(u, om, joule)
            scale = cc[0] * timing(v, p)[0] / period_of(v, p)
            integrand = smooth + sum(slacks, cs.SX(0))
            rows = [(f"{name}.cost.slack{i}", slacks[i] - parts[int(part_start[i]):int(part_start[i + 1])],
                     0.0, np.inf) for i in range(n_pos)]
            return rows, scale * (integrand + p["regularization"] * tau_sq)
        st.piece(f"{name}_cost", [(f"{name}.tau", pts), (f"{name}.v", pts, slice(nb, None))]
                 + [(f"{name}.cost.slack{i}", pts) for i in range(n_pos)] + cost_in + alpha_in, P, cost,
                 consts=weights[None, :])
        U = blocks[ip][3]
        alpha_mx = lay_alpha(lay, st.x) if free_alpha else sched.alpha_fixed
        reg_total = reg_total + cs.mtimes(cs.sum1(U**2), cs.DM(weights)) * ph.fraction(alpha_mx)
        # torque rate, take-off ramp, pitch range (transcription/actuation.py; MX rows)
        actuation.phase_rows(problem, cons, ip, blocks[ip], ph.fraction(alpha_mx) * T * cs.DM(np.diff(m)).T,
                             gear=des.joint_gear(des.mx[design.GEAR]) if des.gear_types else None)

    # ---------------------------------------------------------------- transitions (MX rows)
    mid_losses = 0
    for (prev, (Qa, Va, _, Ua, Fa)), (ph, (Qb, Vb, _, Ub, _)) in zip(
            zip(problem.phases, blocks), list(zip(problem.phases, blocks))[1:]):
        cons.add("liftoff.continuity_q", Qb[:, 0] - Qa[:, -1])
        ip = problem.phases.index(prev)
        if ip in mid_impulse:
            mid_losses = mid_losses + touchdown_rows(problem, cons, ip, Qa[:, -1], Va[:, -1], Vb[:, 0],
                                                     mid_impulse[ip], des, mu)
            continue
        cons.add("liftoff.continuity_v", Vb[:, 0] - Va[:, -1])
        for foot, _, _ in sched.pivot_changes(ip):
            if ph.pivot(foot) == "":
                # the toe lowered onto the ground: there, and at rest (the foot's rotation about
                # its heel stops as the toe arrives: no impact); its force then starts from zero
                key = contact_key(foot, ph.pivot(foot))
                r = dyn.lifted_row(contact_key(foot, prev.pivot(foot)))
                cons.add("toe_strike.position", dyn.contact_pos[key](Qb[:, 0])[r])
                cons.add("toe_strike.velocity", cs.mtimes(dyn.contact_jac[key](Qb[:, 0]), Vb[:, 0])[r])
        gone = lifting_off(problem, prev)
        for j, rows in releasing_rows(problem, prev):
            if j not in gone:
                # a heel rising: its normal force has gone to zero (the tangential force stays, at the toe)
                cons.add("heel_rise.normal_force_zero", cs.vertcat(*[Fa[nd * j + r, -1] for r in rows]) / mg)
                continue
            # rigid unilateral contact releases only when its force has gone to zero.
            # Both components vanish (with friction, |F_x| ≤ μ F_z = 0); written as equalities
            # rather than the friction pair plus the bound F_z ≥ 0, which would be four active
            # rows on two variables (degenerate multipliers, IPOPT's dual infeasibility ~1e7)
            cons.add("liftoff.normal_force_zero", cs.vertcat(*[Fa[nd * j + r, -1] for r in rows]) / mg)
            if c.friction:
                cons.add("liftoff.tangential_force_zero", cs.vertcat(*[Fa[nd * j + r, -1] for r in tangent]) / mg)
            if lay_c.moment:              # a 3-D flat foot's wrench: its moments too (transcription/wrench.py)
                cons.add("liftoff.moment_zero", cs.vertcat(*[Fa[nd * j + r, -1] for r in lay_c.moment]) / mg)
    # touchdown impact and periodicity
    K = cs.DM(problem.K)
    Q0, V0 = blocks[0][:2]
    QT, VT = blocks[-1][:2]
    qT, vT = QT[:, -1], VT[:, -1]
    v_plus = cs.mtimes(K, V0[:, 0])
    land = sched.landing_key                      # the landing foot (on its heel or toe: its active rows)
    on = list(dyn.active_rows(land))
    Jsw = dyn.contact_jac[land](qT)
    J_rest = cs.vertcat(*[dyn.contact_jac[key](qT) for key in at_rest_keys])
    MT = dyn.mass_matrix(qT, des.armature(des.mx[design.GEAR])) if des.gear_in_dynamics else dyn.M(qT)
    cons.add("landing.position", (dyn.contact_pos[land](qT)
             - soles.contact_target(lay_c, lateral.landing_point(problem, S, width)))[on])
    # M (v⁺ − v⁻) = Σ Jᵀ Λ over the landing foot and the feet that stay on the ground, all at rest after
    cons.add("landing.impact", (cs.mtimes(MT, v_plus - vT) - cs.mtimes(J_rest.T, Lam)) / dyn.total_mass)
    cons.add("landing.foot_at_rest", cs.mtimes(Jsw, v_plus)[on])
    for key in at_rest_keys[1:]:
        cons.add("landing.kept_foot_at_rest", cs.mtimes(dyn.contact_jac[key](qT), v_plus)[list(dyn.active_rows(key))])
    if c.friction:
        for j in range(len(at_rest)):
            cons.add("landing.friction", soles.friction_cone(Lam[nd * j:nd * j + nd], mu, dyn.total_mass, lay_c),
                     -np.inf, 0.0)
    if c.unilateral and lay_c.moment:     # each impulse's centre of pressure on its sole, its yaw bounded
        for j in range(len(at_rest)):
            cons.add("landing.wrench", wrench.wrench_rows(Lam[nd * j:nd * j + nd], problem.robot.sole, yaw_mu, lay_c)
                     / dyn.total_mass, 0.0, np.inf)
    if c.unilateral:
        for foot in sched.released_at_touchdown():
            # the support passes to the landing foot: the old stance foot leaves the ground
            # at least as fast as the swing-height profile it starts under (problem/gait.py:
            # release_speed_least; 0 without clearance); a foot on its toe: the toe
            key = contact_key(foot, problem.phases[-1].pivot(foot))
            up = cs.mtimes(dyn.contact_jac[key](qT), v_plus)
            least = release_speed_least(problem, prm["swing_height"], T) if c.clearance else 0
            cons.add("landing.release_velocity", cs.vertcat(*[up[r] - least for r in normal
                                                              if r in dyn.active_rows(key)]), 0.0, np.inf)
    cons.add("periodicity.q", Q0[:, 0] - (cs.mtimes(K, qT) - lateral.mirrored_shift(problem, S, width)))
    actuation.transition_rows(problem, cons, blocks)   # torque continuity, soft landing

    if net_power:
        # ∫ Σ θ̇ᵢnᵢ dt over a periodic step = kinetic energy lost at landing
        # (work–energy theorem; the stance contact does no work).  Minimising
        # this form instead of the quadrature denies the optimiser the
        # discretisation errors that a cost linear in τ otherwise exploits.
        impact_loss = 0.5 * (cs.mtimes([vT.T, MT, vT]) - cs.mtimes([v_plus.T, MT, v_plus]))
        if mid_impulse:                            # and at each touchdown within the step
            impact_loss = impact_loss + mid_losses
        st.add_objective(impact_loss / T)
    derivatives = st.derivative_options(jit=cfg.solver.jit)     # first: it may re-express f and g
    return Transcription(problem, lay, cons, par, mesh, st.x, st.p, st.objective(), cons.vector(),
                         reg_total, derivatives, objective_scale(problem, rs), getattr(st, "compile", None), des)


def speed_limited_joints(problem: GaitProblem) -> np.ndarray:
    """The joints whose speed is bounded between the points (:func:`speed_between_rows`): a finite
    ``speed_limit``, ``constraints.speed_limits`` and ``speed_between_points`` on."""
    if not problem.config.constraints.speed_between_points:
        return np.zeros(0, dtype=int)
    return np.flatnonzero(np.isfinite(problem.speed_limit))


def speed_between_excess(problem: GaitProblem, raw: dict, step_period: float) -> float:
    """The largest |ω| / speed_limit of ``raw`` (a solution's arrays: Transcription.unpack) at the
    inner Bézier control points of every interval's speed cubic (:func:`speed_between_rows`; 0
    where no speed is limited): at most 1 where the rows hold."""
    c = problem.config.constraints
    if not c.speed_limits or not c.speed_between_points:
        return 0.0
    joints = np.flatnonzero(np.isfinite(problem.speed_limit))
    lim = problem.speed_limit[joints][:, None]
    worst = 0.0
    for ph in problem.phases:
        d = raw[ph.name]
        w = np.asarray(d["v"], float)[problem.nb + joints]
        a = np.asarray(d["a"], float)[problem.nb + joints]
        h = float(ph.fraction(raw["alpha"])) * step_period * np.diff(np.asarray(d["mesh"], float))
        _, (_, c1, c2, _) = actuation.bezier_points(0, 0, w[:, 0:-1:2], w[:, 2::2], a[:, 0:-1:2], a[:, 2::2],
                                                    h[None, :])
        if len(joints):
            worst = max(worst, float(np.max(np.abs(np.hstack([c1, c2])) / lim)))
    return worst


def speed_between_rows(st: Structured, problem: GaitProblem, name: str, N: int, dmesh: np.ndarray,
                       timing, alpha_in: list) -> None:
    """|ω| ≤ ω_max on the whole of every interval of phase ``name``, not only at its points.

    On an interval of length h the joint speed is the cubic with ω(0) = ω_k, ω(h) = ω_{k+1},
    ω'(0) = a_k, ω'(h) = a_{k+1} (Hermite–Simpson; the interpolant the verification and
    trajectory.csv sample, transcription/sampling.py).  Its Bézier control points are ω_k,
    ω_k + h a_k/3, ω_{k+1} − h a_{k+1}/3, ω_{k+1}: the knots are bounded as variables, and one
    group of rows per limited joint, ``NAME.speed_between``, bounds the two inner control points
    of every interval to [−ω_max, ω_max].  The curve lies in the hull of its control points, so
    the bound holds everywhere on it (sufficient; conservative by the curve's bend, O(h²))."""
    joints = speed_limited_joints(problem)
    if not len(joints):
        return
    lim = problem.speed_limit[joints]
    rows = problem.nb + joints
    iv = np.arange(N)

    def body(v, p, cc):
        w0, w1, a0, a1 = v[:4]
        h = cc[0] * timing(v, p)[0]
        _, (_, c1, c2, _) = actuation.bezier_points(0, 0, w0, w1, a0, a1, h)
        return [(f"{name}.speed_between", cs.vertcat(c1[j], c2[j]), -float(lim[j]), float(lim[j]))
                for j in range(len(joints))], None
    st.piece(f"{name}_speed_between", [(f"{name}.v", 2 * iv, rows), (f"{name}.v", 2 * iv + 2, rows),
                                       (f"{name}.a", 2 * iv, rows), (f"{name}.a", 2 * iv + 2, rows)]
             + alpha_in, N, body, consts=dmesh[None, :])


def lifts_off(problem: GaitProblem, ph) -> bool:
    """Whether phase ``ph`` ends with a unilateral contact released (a lift-off)."""
    return bool(lifting_off(problem, ph))


def lifting_off(problem: GaitProblem, ph) -> list[int]:
    """Indices in ``ph.contacts`` of the unilateral contacts released at the phase's end."""
    if not problem.config.constraints.unilateral:
        return []
    gone = problem.schedule.released_after(problem.phases.index(ph))
    return [j for j, foot in enumerate(ph.contacts) if foot in gone]


def mid_impulse_block(ph) -> str:
    """The layout block of the impulse of the touchdown that begins phase ``ph`` (within the step)."""
    return f"impulse.{ph.name}"


def mid_impulse_guess(guess: dict, ph, nd: int, normal, mass: float) -> np.ndarray:
    """The start of the impulse beginning phase ``ph``: the guess's (``guess[ph.name]["impulse"]``),
    else half the robot's mass times 1 m/s on each normal row, shared by the contacts."""
    given = guess.get(ph.name, {}).get("impulse")
    if given is not None and len(np.ravel(given)) == nd * len(ph.contacts):
        return np.asarray(given, float).ravel().copy()
    out = np.zeros(nd * len(ph.contacts))
    for j in range(len(ph.contacts)):
        out[[nd * j + r for r in normal]] = 0.5 * mass / (len(normal) * len(ph.contacts))
    return out


def touchdown_rows(problem: GaitProblem, cons: Constraints, i: int, q, v_minus, v_plus, Lam, des, mu):
    """A touchdown within the step, between phase i and i + 1 (eqs. 48–50 at a foothold the optimiser
    chooses): each landing foot on the ground (its normal rows at zero height; along the ground
    free), ``M (v⁺ − v⁻) = Σ Jᵀ Λ`` over every contact of phase i + 1, each of them at rest after it,
    the impulses in the friction cone (``mu``: the NLP parameter).  Returns the kinetic energy the
    impact takes (MX)."""
    dyn, sched, c = problem.dyn, problem.schedule, problem.config.constraints
    nd, lay_c = dyn.contact_dim, dyn.layout
    nxt = problem.phases[i + 1]
    landing = sched.touchdowns_after(i)
    M = dyn.mass_matrix(q, des.armature(des.mx[design.GEAR])) if des.gear_in_dynamics else dyn.M(q)
    J = cs.vertcat(*[dyn.contact_jac[key](q) for key in nxt.keys])
    for foot, key in zip(nxt.contacts, nxt.keys):
        active = list(dyn.active_rows(key))
        if foot in landing:
            cons.add("touchdown.position", dyn.contact_pos[key](q)[[r for r in lay_c.normal if r in active]])
        cons.add("touchdown.foot_at_rest", cs.mtimes(dyn.contact_jac[key](q), v_plus)[active])
    cons.add("touchdown.impact", (cs.mtimes(M, v_plus - v_minus) - cs.mtimes(J.T, Lam)) / dyn.total_mass)
    if c.friction:
        for j in range(len(nxt.contacts)):
            cons.add("touchdown.friction", soles.friction_cone(Lam[nd * j:nd * j + nd], mu, dyn.total_mass, lay_c),
                     -np.inf, 0.0)
    return 0.5 * (cs.mtimes([v_minus.T, M, v_minus]) - cs.mtimes([v_plus.T, M, v_plus]))


def impulse_guess(impulse, n: int, nd: int = 2) -> np.ndarray:
    """A landing impulse of nd·n rows (nd per contact) from ``impulse`` (nd or nd·n): the landing
    foot's, then zero for the feet that stay on the ground where it has none for them."""
    imp = np.asarray(impulse, float).ravel()
    return imp if len(imp) == nd * n else np.concatenate([imp[:nd], np.zeros(nd * n - nd)])


def lifted_force_rows(dyn, ph) -> list[tuple[int, int]]:
    """(contact index, row) of each force row of phase ``ph`` that is zero because its sole point
    is off the ground (a flat foot on its heel or toe)."""
    return [(j, dyn.lifted_row(key)) for j, key in enumerate(ph.keys) if dyn.lifted_row(key) is not None]


def releasing_rows(problem: GaitProblem, ph) -> list[tuple[int, tuple[int, ...]]]:
    """(contact index, normal rows) of phase ``ph``'s unilateral contacts whose normal force ends the
    phase released: a foot lifting off (its active normal rows), a heel rising (its normal row)."""
    if not problem.config.constraints.unilateral:
        return []
    dyn, sched = problem.dyn, problem.schedule
    ip = problem.phases.index(ph)
    out = [(j, tuple(r for r in dyn.layout.normal if r in dyn.active_rows(key)))
           for j, key in enumerate(ph.keys) if j in lifting_off(problem, ph)]
    for foot, _, after in sched.pivot_changes(ip):
        if after == "toe":
            out.append((ph.contacts.index(foot), (dyn.lifted_row(contact_key(foot, after)),)))
    return out


def pivot_clearance_rows(st: Structured, problem: GaitProblem, ip: int, pts: np.ndarray) -> None:
    """A flat foot on its heel or toe keeps its other sole point above the ground, ``NAME.pivot_clearance``,
    at the phase's points but where a transition holds that point on the ground: the toe strike
    ending a heel phase (toe_strike rows), the first point of a toe phase after a heel rise."""
    dyn = problem.dyn
    ph = problem.phases[ip]
    name, P = ph.name, len(pts)
    for foot, key in zip(ph.contacts, ph.keys):
        r = dyn.lifted_row(key)
        if r is None:
            continue
        before = problem.phases[ip - 1] if ip > 0 else None
        first = 1 if before is not None and foot in before.contacts and before.pivot(foot) == "" else 0
        after = problem.phases[ip + 1] if ip + 1 < len(problem.phases) else None
        end = P - 1 if after is not None and foot in after.contacts and after.pivot(foot) == "" else P
        cols = pts[first:end]
        q = cs.SX.sym("q", dyn.nq)
        zf = cs.Function(function_name("lifted", key), [q], [dyn.contact_pos[key](q)[r]])
        st.piece(f"{name}_pivot_clearance_{foot}", [(f"{name}.q", cols)], len(cols),
                 lambda v, p, cc, zf=zf, name=name: ([(f"{name}.pivot_clearance", zf(v[0]), 0.0, np.inf)], None))


def contact_rows(st: Structured, name: str, j: int, pts: np.ndarray, N: int, c, releasing, layout,
                 mg: float = 1.0, active: tuple[int, ...] | None = None) -> None:
    """Friction cone (with ``constraints.friction``; :func:`soles.friction_cone`) or else unilateral
    rows of the phase's j-th pinned contact, on its force's rows nd j … nd j + nd − 1 (nd =
    ``layout.dim``: 2 in the plane, 3 in 3-D and for a flat foot; ``releasing``: the contacts, by
    index, whose force the lift-off rows fix at zero at the last point)."""
    P = 2 * N + 1
    nd = layout.dim
    rows = list(range(nd * j, nd * j + nd))
    tag = "" if j == 0 else f"_{j}"          # the first contact's pieces keep their names
    if c.friction:
        def cone(fv, p):
            return soles.friction_cone(fv, p["mu"], mg, layout)
        knots = pts[0:P - 1:2] if j in releasing else pts[0::2]   # at lift-off F = 0
        st.piece(f"{name}_friction{tag}", [(f"{name}.f", knots, rows)], len(knots), lambda v, p, cc, name=name: (
            [(f"{name}.friction", cone(v[0], p), -np.inf, 0.0)], None))
        # Between the points the force is the quadratic through f_k, f_m, f_{k+1}, whose Bézier
        # control points are f_k, 2 f_m − (f_k + f_{k+1})/2 and f_{k+1}: the convex cone holds the
        # whole curve if it holds the three (convex hull), so rows on the middle control point
        # replace the midpoint's.  With rows at the points only, the force left the cone near
        # lift-off (|F_x|/F_z 0.84–0.91 against μ 0.8: two grid problems and electrical at
        # S 0.3 m, T 0.4 s failed verification); the condition is sufficient, conservative by
        # the curve's bend, O(h²)
        iv = np.arange(N)
        st.piece(f"{name}_friction_between{tag}",
                 [(f"{name}.f", 2 * iv, rows), (f"{name}.f", 2 * iv + 1, rows), (f"{name}.f", 2 * iv + 2, rows)], N,
                 lambda v, p, cc, name=name: (
                     [(f"{name}.friction", cone(2 * v[1] - (v[0] + v[2]) / 2, p), -np.inf, 0.0)], None))
    elif c.unilateral and len(on := [r for r in layout.normal if active is None or r in active]) == 1:
        # without friction rows, the normal force's curve is kept ≥ 0 the same way (a flat foot's
        # two normal rows: soles.cop_between_rows)
        iv = np.arange(N)
        z = [nd * j + on[0]]
        st.piece(f"{name}_unilateral_between{tag}",
                 [(f"{name}.f", 2 * iv, z), (f"{name}.f", 2 * iv + 1, z), (f"{name}.f", 2 * iv + 2, z)],
                 N, lambda v, p, cc, name=name: (
                     [(f"{name}.unilateral", 2 * v[1] - (v[0] + v[2]) / 2, 0.0, np.inf)], None))


def lay_alpha(lay: Layout, x):
    """α as an MX expression of x (the support ratio's block)."""
    b = lay.blocks["alpha"]
    return b.scale * x[b.offset]
