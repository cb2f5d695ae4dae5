"""The paper's own solver (Fujimoto, Sections III–IV): penalty on take-off
continuity, adjoint (costate) gradients and nonlinear conjugate gradients in
function space — ``gaitopt solve --solver adjoint-cg``.

The algorithm, steps 1–8 of Section III:

1. unknowns ``[z'_0, v(τ)]``: the independent initial state
   z'_0 = [θ_s(0), φ_s(0), θ̇_f(0), φ̇_f(0), ṗ_f(0), α] and the joint torques
   v(τ) = [n_s(τ), n_f(τ)] on the reflected time axis τ ∈ [0, 1] (eq. 14);
2. z_0 from z'_0 by eqs. 24–27 (leg swap K, shift S, inelastic impact of the
   landing foot, Appendix eqs. 48–50) — :mod:`.adjoint_dynamics`;
3. forward integration of dz/dτ = f(z, v) (eq. 30 with eqs. 16–18, 21);
4. λ_1 = −∂g/∂z_1 (eq. 28) for the take-off penalty g of eq. 22;
5. backward integration of the costate, dλ/dτ = ∂f_0/∂z − (∂f/∂z)ᵀλ (eq. 29);
6. gradients ∂Ẽ/∂z'_0 = −(∂z_0/∂z'_0)ᵀλ_0 (eq. 31) and
   ∂Ẽ/∂v = ∂f_0/∂v − (∂f/∂v)ᵀλ (eq. 32);
7. a Polak–Ribière (PR+) conjugate-gradient step with a strong-Wolfe line
   search, restarted every ``restart`` iterations and whenever the direction
   is not a descent direction or the active bound set changes;
8. back to 2 until the gradient is small.

Discretisation.  z is integrated by classical RK4 on a uniform τ grid of
M = k·lcm(2N_s, 2N_f) steps (k RK4 sub-steps per cell) (N_s, N_f = ``solver.intervals_stance/_flight``), so
every Hermite–Simpson point of both phases is a grid node; the result is
handed to the shared raw format on the RK4 nodes themselves (M/2 intervals
per phase, see ``to_raw``), so the verification sees the integrated states.  n_s and n_f are
continuous piecewise-linear on N_s and N_f equal τ-intervals — the same
control space as the collocation (linear torque on each interval).  Step 5 is
the *discrete* adjoint of that RK4 scheme: the costate recursion of eq. 29
written for the discretised system (stage by stage, the transposed RK4
tableau), so eqs. 31–32 give the exact gradient of the discrete objective
(a central-difference check agrees to ~1e-8).  Partial derivatives
(∂f/∂z, ∂f/∂v, ∂f_0/∂z, ∂z_0/∂z'_0: the paper's eqs. 33–47) are casadi AD of
the shared model, as vector–Jacobian products.

Function space.  The CG works in the Hilbert space R^12 × L²(0,1)^8 with the
L² inner product of the piecewise-linear controls (lumped mass matrix) —
the paper's "conjugate gradient method in infinite dimensional space" —
with fixed unit scales (torques in units of ``TORQUE_SCALE``) so the
directions are mesh-independent.

Penalty (eq. 22).  g(z_1) = W‖c(z_1) + s‖², c = the take-off continuity
residual (θ, φ, p and their rates; p_s, ṗ_s from w_s).  W is continued
(×``W_GROWTH``) until max|c| < 1e-4.  ``s`` is the classical multiplier
shift (Hestenes–Powell, s ← s + c after each outer round); with
``shift=False`` g is exactly the paper's eq. 22 and only W grows (much slower:
the residual then falls like 1/W).

Costs.  ``net-work`` (eqs. 9, 15, 20: the integral ∫θ̇ᵀn with regeneration —
*not* the impact-loss identity the collocation minimises), ``torque-squared``
and ``electrical`` with ``regeneration = true`` (smooth); the configured
``cost.regularization`` Σ τ² is added as in the collocation.  ``positive-work``
and ``electrical`` without regeneration contain max(·, 0) and are refused.

Constraints.  Only equality structure is built in (pinned stance foot,
periodicity through eqs. 24–27, continuity by the penalty).  α is kept in
[alpha_min, alpha_max] and, with ``constraints.torque_limits``, the torques
in their box by projection (projected CG: bound-active variables are frozen
and CG restarts when that set changes).  Unilateral contact, friction,
clearance and joint limits cannot be enforced and are refused with a
ConfigError; speed limits (off in the paper preset) are not enforced but,
when on, checked afterwards by the shared verification.

Status.  Default method (``Options.method = "restoration"``, see
``_solve_restoration``): ``optimal`` (success) only when max|c| < ``feas_tol``
(1e-9) and the reduced L² gradient norm is <= max(``gtol``, ``gtol_rel`` × its
value at the first feasible point).  Penalty method: max|c| < 1e-4 *and* a
CG-converged final round.  The iteration limit gives ``max-iterations``; a
line search that cannot decrease the objective ``line-search-failed``; a
feasibility phase that does not close the take-off ``infeasible``.  Never
success otherwise.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ..api import register_solver
from ..errors import ConfigError
from ..problem.gait import GaitProblem
from ..results.solution import Solution, build_solution
from .adjoint_dynamics import (
    CONTINUITY_NAMES,
    NJ,
    NXF,
    NXS,
    NZ0,
    AdjointModel,
)

SUPPORTED_COSTS = ("net-work", "torque-squared", "electrical (with cost.regeneration = true)")
TORQUE_SCALE = 50.0     # N m: unit of the controls in the CG inner product
STATE_SCALE = np.array([1.0] * NXS + [3.0] * NXF + [0.1])   # z'_0: rad, rad/s | m/s, α
# default number of RK4 steps on τ ∈ [0, 1]: the grid lcm(2N_s, 2N_f) is refined by an
# integer factor until it has at least this many steps, and MIN_STEPS_PER_CONTROL per control interval
MIN_RK4_STEPS = 120
MIN_STEPS_PER_CONTROL = 8   # and at least this many RK4 steps per control interval of either phase


@dataclass
class Options:
    """Settings of the penalty continuation and the CG (not in the config file:
    they belong to this baseline only)."""

    W0: float = 1e3                # first penalty weight (W per unit² of residual)
    W_growth: float = 10.0         # W ← W·growth when a round did not cut the residual by 4
    W_max: float = 1e9
    shift: bool = True             # multiplier shift of the penalty (False: eq. 22 as printed)
    residual_tol: float = 1e-4     # max |take-off continuity residual|
    gtol: float = 1e-3             # final L² gradient norm (W per scaled unit)
    # restoration method: ``optimal`` when the reduced L² gradient norm is
    # <= max(gtol, gtol_rel × its value at the first feasible point), at max|c| < feas_tol
    gtol_rel: float = 1e-3
    round_rtol: float = 1e-3       # a round ends when the gradient fell by this factor ...
    round_iter: int = 300          # ... or after this many CG iterations
    restart: int = 50              # CG restart period
    precond_every: int = 0         # >0: Gauss–Newton preconditioner of the penalty (not the paper's)
    max_iter: int | None = None    # None: config.solver.max_iter (total CG iterations)
    # ``method``: "restoration" (default; see solve_adjoint) or "penalty" (the
    # paper's eq. 22 continuation alone, which does not converge on the paper case)
    method: str = "restoration"
    feas_tol: float = 1e-9         # max|c| the Gauss–Newton restoration drives to
    feas_iter: int = 60            # Gauss–Newton iterations of the first feasibility phase
    # RK4 steps per cell of the lcm(2N_s, 2N_f) grid (every Hermite–Simpson point stays a
    # node).  None: the smallest factor giving >= MIN_RK4_STEPS steps, so that coarse control
    # grids do not let the optimiser harvest RK4 error in the unstable stance.
    substeps: int | None = None


# --------------------------------------------------------------------------- options check

def check_options(problem: GaitProblem) -> None:
    """Refuse what this solver cannot do, naming the alternatives."""
    cfg = problem.config
    c = cfg.constraints
    alt = "use --preset paper (the paper's formulation) or --solver collocation"
    ph = problem.phases
    if (len(ph) != 2 or len(ph[0].contacts) != 1 or ph[1].contacts or problem.schedule.alpha_fixed is not None
            or problem.n_joints != NJ or problem.nb != 3):
        raise ConfigError("solver.name", "the adjoint-cg solver is written for the paper's case: a planar "
                          f"robot with {NJ} joints and a gait of one stance and one flight phase "
                          f"(here {problem.n_joints} joints, phases {', '.join(p.name for p in ph)}); "
                          "use --solver collocation")
    cost = cfg.cost.name
    if cost == "positive-work" or (cost == "electrical" and not cfg.cost.regeneration):
        raise ConfigError("cost.name", f"{cost!r} is not smooth (max(power, 0)); the adjoint-cg "
                          f"solver minimises {', '.join(SUPPORTED_COSTS)}; {alt}")
    for name, what in (("unilateral", "a unilateral contact (normal force >= 0)"),
                       ("friction", "a friction cone"), ("clearance", "foot clearance"),
                       ("joint_limits", "joint limits")):
        if getattr(c, name):
            raise ConfigError(f"constraints.{name}", f"the adjoint-cg solver cannot enforce {what} "
                              f"(only a penalty on take-off continuity and box limits on torques and "
                              f"alpha); set constraints.{name} = false, {alt}")


# --------------------------------------------------------------------------- discretisation

def _hat_weights(tau: np.ndarray, n: int) -> np.ndarray:
    """Rows: interpolation weights of the piecewise-linear function with n
    equal intervals on [0, 1] at the points ``tau``."""
    P = np.zeros((len(tau), n + 1))
    x = np.clip(tau * n, 0.0, n)
    k = np.minimum(np.floor(x).astype(int), n - 1)
    s = x - k
    P[np.arange(len(tau)), k] = 1 - s
    P[np.arange(len(tau)), k + 1] += s
    return P


@dataclass
class Evaluation:
    x: np.ndarray
    J: float                    # objective incl. penalty
    E: float                    # ∫f0 (mean power incl. regularisation)
    E_plain: float              # ∫f0 without regularisation
    residual: np.ndarray        # take-off continuity c(z_1)
    Z: np.ndarray               # states at the M+1 grid nodes (NZ × (M+1))
    grad: np.ndarray | None = None


@dataclass
class AdjointProblem:
    """The discretised Bolza problem (eq. 19) with its exact discrete gradient."""

    problem: GaitProblem
    substeps: int | None = None     # RK4 steps per lcm(2N_s, 2N_f) cell; None: from MIN_RK4_STEPS
    model: AdjointModel = field(init=False)

    def __post_init__(self):
        pb = self.problem
        self.model = m = AdjointModel(pb)
        self.Ns, self.Nf = pb.phases[0].intervals, pb.phases[1].intervals
        base = math.lcm(2 * self.Ns, 2 * self.Nf)
        # enough RK4 steps overall and per control interval: with fewer, the unstable stance lets
        # the optimiser harvest integration error (seen on 60 + 12 with 2 steps per interval)
        need = max(MIN_RK4_STEPS, MIN_STEPS_PER_CONTROL * max(self.Ns, self.Nf))
        k = self.substeps if self.substeps is not None else max(1, math.ceil(need / base))
        if int(k) != k or k < 1:
            raise ValueError(f"substeps must be a positive integer, got {k!r}")
        self.substeps = int(k)
        self.M = M = base * self.substeps
        self.h = 1.0 / M
        t0 = np.arange(M) / M
        self.P = {}
        for tag, n in (("s", self.Ns), ("f", self.Nf)):
            self.P[tag] = [_hat_weights(t0, n), _hat_weights(t0 + 0.5 / M, n), _hat_weights(t0 + 1.0 / M, n)]
        self.fwd = m.step.mapaccum("fwd", M)
        self.bwd = m.adj_step.mapaccum("bwd", M)
        self.n_x = NZ0 + (self.Ns + 1) * NJ + (self.Nf + 1) * NJ
        # lumped L² weights of the hat functions (τ ∈ [0, 1])
        ws = np.full(self.Ns + 1, 1.0 / self.Ns)
        ws[[0, -1]] /= 2
        wf = np.full(self.Nf + 1, 1.0 / self.Nf)
        wf[[0, -1]] /= 2
        self.scale = np.concatenate([STATE_SCALE, np.repeat(TORQUE_SCALE / np.sqrt(ws), NJ),
                                     np.repeat(TORQUE_SCALE / np.sqrt(wf), NJ)])
        g = pb.config.gait
        lo = np.full(self.n_x, -np.inf)
        hi = np.full(self.n_x, np.inf)
        lo[NZ0 - 1], hi[NZ0 - 1] = g.alpha_min, g.alpha_max
        if pb.config.constraints.torque_limits:
            lim = pb.tau_limit
            nctl = self.n_x - NZ0
            lo[NZ0:] = -np.tile(lim, nctl // NJ)
            hi[NZ0:] = np.tile(lim, nctl // NJ)
        self.lo, self.hi = lo, hi
        self.n_fwd = 0   # forward sweeps (4M evaluations of f each)
        self.n_bwd = 0   # adjoint sweeps (4M evaluations of f and of its VJP each)

    # ------------------------------------------------------------ variables
    def split(self, x):
        z0p = x[:NZ0]
        a = NZ0 + (self.Ns + 1) * NJ
        Us = x[NZ0:a].reshape(self.Ns + 1, NJ)
        Uf = x[a:].reshape(self.Nf + 1, NJ)
        return z0p, Us, Uf

    def join(self, z0p, Us, Uf):
        return np.concatenate([np.asarray(z0p, float).ravel(), np.asarray(Us, float).ravel(),
                               np.asarray(Uf, float).ravel()])

    def stage_controls(self, Us, Uf):
        """u at τ_k, τ_k + h/2, τ_k + h for every RK4 step (NU × M each)."""
        return [np.hstack([Ps @ Us, Pf @ Uf]).T for Ps, Pf in zip(self.P["s"], self.P["f"])]

    def project(self, x):
        return np.clip(x, self.lo, self.hi)

    # ------------------------------------------------------------ steps 2–6
    def evaluate(self, x, W: float, shift: np.ndarray, grad: bool = True) -> Evaluation:
        m = self.model
        z0p, Us, Uf = self.split(x)
        u1, u2, u4 = self.stage_controls(Us, Uf)
        hrow = np.full((1, self.M), self.h)
        z0 = np.array(m.z0(z0p)).ravel()                                  # step 2, eqs. 24–27
        Zn, dE, dEp = self.fwd(z0, u1, u2, u4, hrow)                      # step 3, eq. 30
        self.n_fwd += 1
        Zn = np.array(Zn)
        Z = np.hstack([z0[:, None], Zn])
        E, Ep = float(np.sum(np.array(dE))), float(np.sum(np.array(dEp)))
        z1 = Z[:, -1]
        gval, dg = m.g(z1, W, shift)
        res = np.array(m.cont(z1)).ravel()
        ev = Evaluation(x=x, J=E + float(gval), E=E, E_plain=Ep, residual=res, Z=Z)
        if not grad or not np.isfinite(ev.J):
            return ev
        ev.grad = self.backward(ev, -np.array(dg).ravel(), 1.0)   # step 4, eq. 28
        return ev

    def backward(self, ev: Evaluation, lam1: np.ndarray, omega: float) -> np.ndarray:
        """Steps 5–6: the discrete costate recursion (eq. 29) from λ_1 and the
        gradients of eqs. 31–32.  ``omega`` = 1 includes the running cost f_0
        (the gradient of Ẽ), 0 gives the gradient of the terminal function
        whose −∂/∂z_1 is λ_1 alone."""
        m = self.model
        z0p, Us, Uf = self.split(ev.x)
        u1, u2, u4 = self.stage_controls(Us, Uf)
        hrow = np.full((1, self.M), self.h)
        rev = slice(None, None, -1)
        lam, g1, g2, g4 = self.bwd(lam1, ev.Z[:, :-1][:, rev], u1[:, rev], u2[:, rev], u4[:, rev], hrow,
                                   np.full((1, self.M), omega))
        self.n_bwd += 1
        lam0 = np.array(lam)[:, -1]
        g1, g2, g4 = (np.array(gg)[:, rev] for gg in (g1, g2, g4))        # columns in step order
        gz0 = np.array(m.z0_vjp(z0p, lam0)).ravel()                       # eq. 31
        gUs = sum(P.T @ gg[:NJ].T for P, gg in zip(self.P["s"], (g1, g2, g4)))   # eq. 32
        gUf = sum(P.T @ gg[NJ:].T for P, gg in zip(self.P["f"], (g1, g2, g4)))
        return self.join(gz0, gUs, gUf)

    def residual_jacobian(self, ev: Evaluation) -> np.ndarray:
        """∂c(z_1)/∂x (14 × n_x): one costate sweep per residual component."""
        Jz = np.array(self.model.cont_jac(ev.Z[:, -1]))
        return np.vstack([self.backward(ev, -Jz[k], 0.0) for k in range(Jz.shape[0])])

    # ------------------------------------------------------------ mapping to/from the raw format
    def from_raw(self, raw: dict) -> np.ndarray:
        """z'_0 and the controls from arrays on Hermite–Simpson points (a guess,
        a collocation solution or an adjoint solution on its RK4 grid): θ, φ at
        the stance start, the flight-end velocity (just before landing), α;
        torques at the control knots τ = k/N, the flight ones reversed (τ = 0
        is landing).  The raw grid must contain the control knots."""
        st, fl = (raw[p.name] for p in self.problem.phases)
        qs0 = np.asarray(st["q"])[:, 0]
        vT = np.asarray(fl["v"])[:, -1]
        z0p = np.concatenate([qs0[3:], [qs0[2]], vT[3:], [vT[2]], vT[:2], [raw["alpha"]]])

        def knots(tau, n):
            tau = np.asarray(tau)
            P = tau.shape[1]
            if (P - 1) % n:
                raise ValueError(f"raw grid of {P} points does not contain the {n + 1} control knots")
            return tau[:, :: (P - 1) // n]
        Us = knots(st["tau"], self.Ns).T
        Uf = knots(fl["tau"], self.Nf)[:, ::-1].T
        return self.project(self.join(z0p, Us, Uf))

    def to_raw(self, ev: Evaluation) -> dict:
        """The trajectory on the RK4 grid itself, in the shared raw format: per
        phase the M + 1 RK4 nodes are the 2N' + 1 points of N' = M/2 intervals
        (even nodes knots, odd nodes midpoints), so every integrated state is
        handed over and sampling/verification interpolate between RK4 nodes
        only (not between the far coarser control knots).  q, v from the
        integration (full planar coordinates); a and the stance contact force f
        from the full equations M a + h = Bτ + Jᵀf at those nodes; τ the
        piecewise-linear controls there (an interval of two RK4 steps lies in one
        control interval, as M is a multiple of 2N, so the quadratic interpolant
        of the sampling reproduces them exactly)."""
        pb, m, dyn = self.problem, self.model, self.problem.dyn
        z0p, Us, Uf = self.split(ev.x)
        alpha = float(z0p[-1])
        out = {"alpha": alpha}
        M = self.M
        j = np.arange(M + 1)
        first, second = (p.name for p in pb.phases)
        for name, n, U in ((first, self.Ns, Us), (second, self.Nf, Uf)):
            if name == first:
                idx, tau_pts = j, j / M
            else:   # t = αT + j(1−α)T/M  ↔  τ = 1 − j/M
                idx, tau_pts = M - j, 1 - j / M
            tau = (_hat_weights(tau_pts, n) @ U).T
            q, v, a = (np.zeros((pb.nq, M + 1)) for _ in range(3))
            f = np.zeros((2, M + 1))
            full = m.stance_full if name == first else m.flight_full
            contact = pb.phases[0].contact if name == first else None
            for c, i in enumerate(idx):
                qq, vv = full(ev.Z[:, i])
                q[:, c], v[:, c] = np.array(qq).ravel(), np.array(vv).ravel()
                a[:, c], f[:, c] = dyn.forward(q[:, c], v[:, c], tau[:, c], contact)
            out[name] = {"q": q, "v": v, "a": a, "tau": tau, "f": f}
        _, out["impulse"] = dyn.impact(out[second]["q"][:, -1], out[second]["v"][:, -1],
                                       pb.schedule.landing)
        return out


# --------------------------------------------------------------------------- CG (steps 7–8)

@dataclass
class CGResult:
    ev: Evaluation
    iterations: int
    gnorm: float
    reason: str          # converged | max-iterations | line-search-failed


class _Scaled:
    """The objective in scaled variables y = x / scale (the Hilbert-space
    coordinates), with projection onto the box."""

    def __init__(self, ap: AdjointProblem, W, shift):
        self.ap, self.W, self.shift = ap, W, shift
        self.s = ap.scale
        self.lo, self.hi = ap.lo / self.s, ap.hi / self.s

    def __call__(self, y):
        ev = self.ap.evaluate(y * self.s, self.W, self.shift, grad=True)
        gy = ev.grad * self.s if ev.grad is not None else None
        return ev, gy


def _free(y, gy, lo, hi):
    """Variables not held at a bound by the gradient."""
    return ~(((y <= lo) & (gy > 0)) | ((y >= hi) & (gy < 0)))


def _line_search(fun, y, ev0, g0, d, lo, hi, s_init, c1=1e-4, c2=0.1, max_eval=25):
    """Strong-Wolfe line search (Nocedal & Wright, Alg. 3.5/3.6, cubic
    interpolation) on φ(s) = J(P(y + s d))."""
    def phi(s):
        yy = np.clip(y + s * d, lo, hi)
        ev, gy = fun(yy)
        if not np.isfinite(ev.J) or gy is None or not np.all(np.isfinite(gy)):
            return yy, ev, gy, np.inf, np.inf
        moving = (y + s * d > lo) & (y + s * d < hi)
        return yy, ev, gy, ev.J, float(np.dot(gy[moving], d[moving]))

    f0, df0 = ev0.J, float(np.dot(g0, d))
    best = None
    s_prev, f_prev, df_prev = 0.0, f0, df0
    s = s_init
    n = 0

    def zoom(s_lo, f_lo, df_lo, s_hi, f_hi, df_hi):
        nonlocal n, best
        while n < max_eval:
            s_j = _cubic_min(s_lo, f_lo, df_lo, s_hi, f_hi, df_hi)
            n += 1
            out = phi(s_j)
            f_j, df_j = out[3], out[4]
            if f_j < f0 and (best is None or f_j < best[3]):
                best = out
            if f_j > f0 + c1 * s_j * df0 or f_j >= f_lo:
                s_hi, f_hi, df_hi = s_j, f_j, df_j
            else:
                if abs(df_j) <= -c2 * df0:
                    return out
                if df_j * (s_hi - s_lo) >= 0:
                    s_hi, f_hi, df_hi = s_lo, f_lo, df_lo
                s_lo, f_lo, df_lo = s_j, f_j, df_j
            if abs(s_hi - s_lo) < 1e-14 * max(1.0, abs(s_lo)):
                break
        return best

    while n < max_eval:
        n += 1
        out = phi(s)
        f_s, df_s = out[3], out[4]
        if f_s < f0 and (best is None or f_s < best[3]):
            best = out
        if f_s > f0 + c1 * s * df0 or (n > 1 and f_s >= f_prev) or not np.isfinite(f_s):
            if not np.isfinite(f_s):
                df_s = np.inf
            return zoom(s_prev, f_prev, df_prev, s, f_s if np.isfinite(f_s) else 1e300, df_s), n
        if abs(df_s) <= -c2 * df0:
            return out, n
        if df_s >= 0:
            return zoom(s, f_s, df_s, s_prev, f_prev, df_prev), n
        s_prev, f_prev, df_prev = s, f_s, df_s
        s = 2.5 * s
    return best, n


def _cubic_min(a, fa, dfa, b, fb, dfb):
    """Minimiser of the cubic through (a, fa, dfa), (b, fb, dfb), safeguarded
    into the middle 80 % of [a, b] (bisection when it is not defined)."""
    lo, hi = min(a, b), max(a, b)
    if np.isfinite(fb) and np.isfinite(dfb) and fb < 1e299:
        d1 = dfa + dfb - 3 * (fa - fb) / (a - b)
        disc = d1 * d1 - dfa * dfb
        if disc >= 0:
            d2 = np.sign(b - a) * np.sqrt(disc)
            s = b - (b - a) * (dfb + d2 - d1) / (dfb - dfa + 2 * d2)
            if np.isfinite(s) and lo + 0.1 * (hi - lo) <= s <= hi - 0.1 * (hi - lo):
                return float(s)
    elif np.isfinite(dfa) and np.isfinite(fb) and fb < 1e299:
        pass
    return 0.5 * (a + b) if not (np.isfinite(fb) and fb < 1e299) else 0.5 * (a + b)


def conjugate_gradient(fun: _Scaled, y0, gtol, max_iter, restart, on_iter=None,
                       precond_every: int = 0) -> CGResult:
    """Projected Polak–Ribière (PR+) nonlinear CG, steps 7–8 of Section III.

    ``precond_every`` > 0: preconditioned CG with P = I + 2W J_cᵀJ_c, the
    Gauss–Newton curvature of the penalty (J_c = ∂c/∂y from 14 costate
    sweeps, refreshed every that many iterations, CG restarted then); P⁻¹ by
    the Woodbury identity.  0: plain CG in the L² metric, as in the paper."""
    lo, hi = fun.lo, fun.hi
    y = np.clip(y0, lo, hi)
    ev, g = fun(y)
    if g is None:
        return CGResult(ev, 0, np.inf, "line-search-failed")
    Pinv = None

    def precondition(e, free):
        if precond_every <= 0:
            return lambda v: v
        Js = fun.ap.residual_jacobian(e) * fun.s[None, :] * free[None, :]
        C = np.linalg.cholesky(np.eye(Js.shape[0]) / (2 * fun.W) + Js @ Js.T)

        def apply(v):
            w = np.linalg.solve(C.T, np.linalg.solve(C, Js @ v))
            return v - Js.T @ w
        return apply

    free = _free(y, g, lo, hi)
    gf = np.where(free, g, 0.0)
    Pinv = precondition(ev, free)
    pg = np.where(free, Pinv(gf), 0.0)
    d = -pg
    s_last = None
    it = 0
    since_restart = 0
    while True:
        gnorm = float(np.linalg.norm(gf))
        if gnorm <= gtol:
            return CGResult(ev, it, gnorm, "converged")
        if it >= max_iter:
            return CGResult(ev, it, gnorm, "max-iterations")
        dnorm = float(np.linalg.norm(d))
        s_init = min(1.0, 0.05 / max(dnorm, 1e-300)) if s_last is None else s_last
        out, _ = _line_search(fun, y, ev, g, d, lo, hi, s_init)
        if out is None or not (out[3] < ev.J):
            if since_restart > 0:            # retry once along the (preconditioned) steepest descent
                d, since_restart, s_last = -pg, 0, None
                continue
            return CGResult(ev, it, gnorm, "line-search-failed")
        y_new, ev_new, g_new = out[0], out[1], out[2]
        step = float(np.linalg.norm(y_new - y))
        s_last = max(step / max(dnorm, 1e-300), 1e-12)
        free_new = _free(y_new, g_new, lo, hi)
        gf_new = np.where(free_new, g_new, 0.0)
        it += 1
        since_restart += 1
        refresh = precond_every > 0 and it % precond_every == 0
        if refresh or not np.array_equal(free_new, free):
            Pinv = precondition(ev_new, free_new)
        pg_new = np.where(free_new, Pinv(gf_new), 0.0)
        beta = max(0.0, float(np.dot(gf_new - gf, pg_new)) / max(float(np.dot(gf, pg)), 1e-300))
        if since_restart >= restart or refresh or not np.array_equal(free_new, free):
            beta, since_restart = 0.0, 0
        d_new = -pg_new + beta * np.where(free_new, d, 0.0)
        if float(np.dot(d_new, gf_new)) >= -1e-12 * np.linalg.norm(d_new) * np.linalg.norm(gf_new):
            d_new, since_restart = -pg_new, 0
        # first trial step of the next search: ratio of directional derivatives (N&W eq. 3.60)
        dd_old, dd_new = float(np.dot(gf, d)), float(np.dot(gf_new, d_new))
        if dd_new < 0 and dd_old < 0:
            s_last = s_last * min(10.0, dd_old / dd_new)
        y, ev, g, gf, pg, free, d = y_new, ev_new, g_new, gf_new, pg_new, free_new, d_new
        if on_iter is not None:
            on_iter(it, ev)



# --------------------------------------------------------------------------- feasibility restoration + reduced CG

class _Feasible:
    """Gauss–Newton restoration of the take-off continuity c(x) = 0 and the
    reduced (tangent-space) gradient, in the scaled Hilbert-space coordinates
    y = x / scale.  Not in the paper: an addition that replaces the penalty
    term of eq. 22 by an exact restoration after every CG step (the classical
    sequential gradient–restoration idea); the cost gradient itself is still
    the adjoint gradient of eqs. 28–32 (with W = 0)."""

    def __init__(self, ap: AdjointProblem, tol: float):
        self.ap, self.tol = ap, tol
        self.s = ap.scale
        self.lo, self.hi = ap.lo / self.s, ap.hi / self.s
        self.zero = np.zeros(len(CONTINUITY_NAMES))

    def ev(self, y, grad=False):
        return self.ap.evaluate(y * self.s, 0.0, self.zero, grad=grad)

    def jac(self, ev, y):
        """∂c/∂y with the columns of bound-held variables removed (14 costate sweeps)."""
        J = self.ap.residual_jacobian(ev) * self.s
        at = (y <= self.lo) | (y >= self.hi)
        J[:, at] = 0.0
        return J

    def gn_step(self, J, c, mu=0.0):
        """Minimum-norm (Levenberg–Marquardt for mu > 0) step of J dy = −c."""
        return -J.T @ np.linalg.solve(J @ J.T + (mu + 1e-14) * np.eye(len(c)), c)

    def restore(self, y, ev, J, max_it=8):
        """Chord Gauss–Newton (J fixed: the Jacobian of the base point) from y
        to max|c| < tol; one Jacobian refresh when the chord iteration stalls.
        Returns (y, ev, ok)."""
        refreshed = False
        for _ in range(max_it):
            c = ev.residual
            if not np.all(np.isfinite(c)):
                return y, ev, False
            if np.max(np.abs(c)) < self.tol:
                return y, ev, True
            yn = np.clip(y + self.gn_step(J, c), self.lo, self.hi)
            en = self.ev(yn)
            if not (np.isfinite(en.J) and np.max(np.abs(en.residual)) < 0.5 * np.max(np.abs(c))):
                if refreshed:
                    return y, ev, False
                J, refreshed = self.jac(ev, y), True
                continue
            y, ev = yn, en
        return y, ev, bool(np.max(np.abs(ev.residual)) < self.tol)

    def reduced(self, y):
        """Adjoint gradient of Ẽ (W = 0), its projection on the tangent space
        of c = 0 and the least-squares multipliers m (∇E + J_cᵀm ⟂ range J_cᵀ).

        A variable at a bound is *held* when the Lagrangian gradient ∇E + J_cᵀm
        (not the bare ∇E) points out of the box; the held set and m are iterated
        to agreement (a few passes).  Testing the bare ∇E let the search direction
        push α or a torque through its bound, the clipped trial step then missed
        the predicted decrease and the Armijo steps shrank to nothing."""
        ev = self.ev(y, grad=True)
        g = ev.grad * self.s
        J0 = self.ap.residual_jacobian(ev) * self.s
        at_lo, at_hi = y <= self.lo, y >= self.hi
        held = (at_lo & (g > 0)) | (at_hi & (g < 0))
        seen = []
        for _ in range(6):
            J = J0.copy()
            J[:, held] = 0.0
            gf = np.where(held, 0.0, g)
            m = -np.linalg.solve(J @ J.T + 1e-14 * np.eye(J.shape[0]), J @ gf)
            lg = g + J0.T @ m
            new = (at_lo & (lg > 0)) | (at_hi & (lg < 0))
            if np.array_equal(new, held) or any(np.array_equal(new, h) for h in seen):
                break
            seen.append(held)
            held = new
        return ev, gf + J.T @ m, J, ~held, m

    def tangent(self, J, d):
        return d - J.T @ np.linalg.solve(J @ J.T + 1e-14 * np.eye(J.shape[0]), J @ d)


def _solve_restoration(ap: AdjointProblem, y, opt: Options, max_iter: int, progress):
    """Phase 1: Levenberg–Marquardt on c(x) = 0 alone from the initial guess
    (a shooting problem for the 13 initial variables and the control
    coefficients).  Phase 2: projected PR+ CG on the cost restricted to c = 0
    (reduced adjoint gradient, Armijo search along the restored arc
    y(t) = R(y + t d)).  Returns (ev, iterations, status, message, info)."""
    F = _Feasible(ap, opt.feas_tol)
    it = 0
    ev = F.ev(y)

    def report(e):
        if progress is not None:
            progress(it, e.E, float(np.max(np.abs(e.residual))))

    # ---------------- phase 1: feasibility (LM on ‖c‖²)
    mu = 1e-4
    feas_it = 0
    while np.max(np.abs(ev.residual)) >= opt.feas_tol:
        if it >= max_iter:
            return ev, it, "max-iterations", "iteration limit reached in the feasibility phase", {}
        if feas_it >= opt.feas_iter:
            return ev, it, "infeasible", (f"feasibility phase: {feas_it} Gauss–Newton iterations "
                                          f"left max|c| = {np.max(np.abs(ev.residual)):.2e}"), {}
        c = ev.residual
        dy = F.gn_step(F.jac(ev, y), c, mu)
        f0, t = float(c @ c), 1.0
        while t > 1e-4:
            yn = np.clip(y + t * dy, F.lo, F.hi)
            en = F.ev(yn)
            if np.isfinite(en.J) and float(en.residual @ en.residual) < (1 - 1e-4 * t) * f0:
                break
            t *= 0.5
        else:
            return ev, it, "infeasible", "feasibility phase: no decrease of |c|", {}
        y, ev = yn, en
        mu = max(mu * 0.1, 1e-12) if t == 1.0 else mu * 4
        it += 1
        feas_it += 1
        report(ev)
    # ---------------- phase 2: reduced CG on the feasible set
    ev, gr, J, free, m = F.reduced(y)
    g0n = float(np.linalg.norm(gr))
    tol = max(opt.gtol, opt.gtol_rel * g0n)
    d = -gr
    step = 1e-3 / max(float(np.linalg.norm(d)), 1e-300)
    since = 0
    cg_it = 0
    status, message = "max-iterations", ""
    while True:
        gn = float(np.linalg.norm(gr))
        if gn <= tol and np.max(np.abs(ev.residual)) < opt.feas_tol:
            status = "optimal"
            message = (f"reduced L2 gradient norm {gn:.2e} <= {tol:.2e} = max(gtol {opt.gtol:g}, "
                       f"{opt.gtol_rel:g} x start {g0n:.3g}) at max|c| = "
                       f"{np.max(np.abs(ev.residual)):.1e} after {feas_it} Gauss–Newton and {cg_it} CG "
                       f"iterations")
            break
        if it >= max_iter:
            message = (f"iteration limit {max_iter} reached ({feas_it} Gauss–Newton + {cg_it} CG); "
                       f"reduced L2 gradient norm {gn:.2e} (start {g0n:.2e})")
            break
        dd = float(gr @ d)
        if dd >= 0:
            d, since = -gr, 0
            dd = float(gr @ d)
        t, acc, tries = step, None, 0
        while tries < 25:
            tries += 1
            yt = np.clip(y + t * d, F.lo, F.hi)
            yt, et, ok = F.restore(yt, F.ev(yt), J)
            if ok and et.E <= ev.E + 1e-4 * t * dd:
                acc = (t, yt, et)
                if tries == 1:          # accepted at once: grow the step while E keeps falling
                    for _ in range(6):
                        t2 = 2.5 * acc[0]
                        y2 = np.clip(y + t2 * d, F.lo, F.hi)
                        y2, e2, ok2 = F.restore(y2, F.ev(y2), J)
                        if not (ok2 and e2.E < acc[2].E):
                            break
                        acc = (t2, y2, e2)
                break
            t *= 0.3
        if acc is None:
            if since > 0:
                d, since = -gr, 0
                continue
            status = "line-search-failed"
            message = (f"no decrease along the restored steepest-descent arc after {cg_it} CG "
                       f"iterations; reduced L2 gradient norm {gn:.2e}")
            break
        t, y, _ = acc
        ev_new, gr_new, J_new, free_new, m = F.reduced(y)
        since += 1
        dp = F.tangent(J_new, np.where(free_new, d, 0.0))   # transport d to the new tangent space
        beta = max(0.0, float(gr_new @ (gr_new - gr)) / max(float(gr @ gr), 1e-300))
        if since >= opt.restart or not np.array_equal(free, free_new):
            beta, since = 0.0, 0
        d_new = -gr_new + beta * dp
        dd_new = float(gr_new @ d_new)
        step = t * min(10.0, dd / dd_new) if dd_new < 0 else t
        ev, gr, J, free, d = ev_new, gr_new, J_new, free_new, d_new
        it += 1
        cg_it += 1
        report(ev)
    info = {"feas_it": feas_it, "cg_it": cg_it, "gnorm": float(np.linalg.norm(gr)), "g0": g0n,
            "multipliers": m}
    return ev, it, status, message, info

# --------------------------------------------------------------------------- the solver

def solve_adjoint(problem: GaitProblem, progress: Callable | None = None, *,
                  options: Options | None = None, x0: np.ndarray | None = None) -> Solution:
    """Penalty continuation (eq. 22) around the adjoint-gradient CG (steps 1–8).

    Rounds of at most ``round_iter`` CG iterations at fixed W and shift; after
    each, the shift takes up the residual (s ← s + c, i.e. the multiplier
    μ = 2W(c + s)) and W grows unless the residual fell by 4.  Success needs
    max|c| < ``residual_tol`` and a CG-converged round (‖∇Ẽ‖ ≤ ``gtol``)."""
    check_options(problem)
    opt = options or Options()
    t_start = time.perf_counter()
    ap = AdjointProblem(problem, substeps=opt.substeps)
    if x0 is None:
        from .guess import initial_guess
        x0 = ap.from_raw(initial_guess(problem))
    max_iter = opt.max_iter if opt.max_iter is not None else problem.config.solver.max_iter
    y = ap.project(np.asarray(x0, float)) / ap.scale
    if opt.method == "restoration":
        ev, total_it, status, message, _ = _solve_restoration(ap, y, opt, max_iter, progress)
        return _finish(problem, ap, ev, status, total_it, time.perf_counter() - t_start, message)
    if opt.method != "penalty":
        raise ValueError(f"unknown adjoint method {opt.method!r}")
    W = opt.W0
    shift = np.zeros(len(CONTINUITY_NAMES))
    total_it, rounds = 0, 0
    res_prev = np.inf
    status, message = "max-iterations", ""

    def on_iter(it, e):
        if progress is not None:
            progress(total_it + it, e.E, float(np.max(np.abs(e.residual))))

    while True:
        rounds += 1
        fun = _Scaled(ap, W, shift)
        ev0, g0 = fun(y)
        g0n = float(np.linalg.norm(g0)) if g0 is not None else np.inf
        tol = max(opt.gtol, opt.round_rtol * g0n)
        budget = min(opt.round_iter, max_iter - total_it)
        r = conjugate_gradient(fun, y, tol, budget, opt.restart, on_iter, opt.precond_every)
        total_it += r.iterations
        ev = r.ev
        y = ev.x / ap.scale
        res = float(np.max(np.abs(ev.residual)))
        converged = r.reason == "converged" and r.gnorm <= opt.gtol
        if converged and res < opt.residual_tol:
            status = "optimal"
            message = (f"converged in {rounds} penalty rounds (final W = {W:.3g}); take-off residual "
                       f"{res:.2e}, L2 gradient norm {r.gnorm:.2e}")
            break
        if total_it >= max_iter:
            status = "max-iterations"
            message = (f"iteration limit {max_iter} reached in penalty round {rounds} (W = {W:.3g}); "
                       f"take-off residual {res:.2e}, L2 gradient norm {r.gnorm:.2e}")
            break
        if r.reason == "line-search-failed" and r.iterations == 0:
            status = "line-search-failed"
            message = (f"no descent along the (restarted) gradient in round {rounds} (W = {W:.3g}); "
                       f"take-off residual {res:.2e}, L2 gradient norm {r.gnorm:.2e}")
            break
        if W >= opt.W_max:
            status = "penalty-not-converged"
            message = f"penalty continuation stopped at W = {W:.3g}; take-off residual {res:.2e}"
            break
        grow = res > 0.25 * res_prev or not opt.shift
        if opt.shift:
            shift = shift + ev.residual          # μ = 2W(c + s) carried to the next round
            if grow:
                shift = shift / opt.W_growth     # same μ at the larger W
        if grow:
            W = min(W * opt.W_growth, opt.W_max)
        res_prev = res
    return _finish(problem, ap, ev, status, total_it, time.perf_counter() - t_start, message)


def _finish(problem, ap, ev, status, total_it, solve_time, message):
    raw = ap.to_raw(ev)
    res_abs = np.abs(ev.residual)
    worst = (f"liftoff.continuity_{CONTINUITY_NAMES[int(np.argmax(res_abs))]}", float(np.max(res_abs)))
    message += (f"; {ap.n_fwd} forward and {ap.n_bwd} adjoint sweeps of {4 * ap.M} RK4 stages; "
                f"penalty term {ev.J - ev.E:.3g} W")
    return build_solution(problem, raw, status=status, success=(status == "optimal"), solver="adjoint-cg",
                          iterations=total_it, solve_time=solve_time, objective=ev.E,
                          worst_constraint=worst, message=message)


register_solver("adjoint-cg", solve_adjoint)
