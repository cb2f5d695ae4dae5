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

Take-off continuity.  The paper's penalty g(z_1) = W‖c(z_1)‖² (eq. 22; c =
the take-off continuity residual: θ, φ, p and their rates) continued in W
does not converge on the paper case; instead c = 0 is restored exactly
(Levenberg–Marquardt, then Gauss–Newton after every CG step) and the CG runs
on the feasible set with the reduced adjoint gradient (W = 0 in eqs. 28–32):
:mod:`.adjoint_restoration`.  Modules: :mod:`.adjoint_dynamics` (the model,
eqs. 2–27), :mod:`.adjoint_shooting` (RK4 shooting and its discrete
adjoint), :mod:`.adjoint_restoration` (the optimiser), this driver.

Costs.  ``net-work`` (eqs. 9, 15, 20: the integral ∫θ̇ᵀn with regeneration —
*not* the impact-loss identity the collocation minimises), ``torque-squared``
and ``electrical`` with ``regeneration = true`` (smooth); the configured
``cost.regularization`` Σ τ² is added as in the collocation.  ``positive-work``
and ``electrical`` without regeneration contain max(·, 0) and are refused.

Constraints.  Only equality structure is built in (pinned stance foot,
periodicity through eqs. 24–27, continuity by restoration).  α is kept in
[alpha_min, alpha_max] and, with ``constraints.torque_limits``, the torques
in their box by projection (projected CG: bound-active variables are frozen
and CG restarts when that set changes).  Unilateral contact, friction,
clearance, joint limits, torque continuity, torque-rate limits, the pitch
range, the soft landing and the drives' voltage and peak current cannot be
enforced and are refused with a ConfigError (the take-off ramp needs
``unilateral``, refused already);
speed limits (off in the paper preset) are not enforced but, when on,
checked afterwards by the shared verification.

Status.  ``optimal`` (success) only when max|c| < ``feas_tol`` (1e-9) and
the reduced L² gradient norm is <= max(``gtol``, ``gtol_rel`` × its value at
the first feasible point).  The iteration limit gives ``max-iterations``; a
line search that cannot decrease the objective ``line-search-failed``; a
feasibility phase that does not close the take-off ``infeasible``.  Never
success otherwise.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..errors import ConfigError
from ..problem.gait import GaitProblem
from ..timing import stage
from .actuation import drive_limit_list, torque_rate_limits
from .adjoint_dynamics import CONTINUITY_NAMES, NJ
from .adjoint_restoration import solve_restoration
from .adjoint_shooting import AdjointProblem

__all__ = ["AdjointProblem", "Options", "check_options", "run_adjoint"]

@dataclass
class Options:
    """Settings of the restoration and the CG (not in the config file: they
    belong to this baseline only)."""

    # ``optimal`` when the reduced L² gradient norm is <= max(gtol, gtol_rel × its value at the
    # first feasible point), at max|c| < feas_tol
    gtol: float = 1e-3             # L² gradient norm (W per scaled unit)
    gtol_rel: float = 1e-3
    restart: int = 50              # CG restart period
    max_iter: int | None = None    # None: config.solver.max_iter (Gauss–Newton + CG iterations)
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
            or not problem.schedule.mirrors
            or problem.n_joints != NJ or problem.nb != 3):
        raise ConfigError("solver.name", "the adjoint-cg solver is written for the paper's case: a planar "
                          f"robot with {NJ} joints and a gait of one stance and one flight phase "
                          f"(here {problem.n_joints} joints, phases {', '.join(p.name for p in ph)}); "
                          "use --solver collocation")
    from ..costs import REGISTRY

    cost = cfg.cost.name
    if not problem.cost.smooth:
        smooth = [n for n, c in REGISTRY.items() if c.smooth(False)] + [
            f"{n} (with cost.regeneration = true)" for n, c in REGISTRY.items()
            if c.smooth(True) and not c.smooth(False)]
        kink = ("the max of several expressions per joint: the drive's directions and regeneration"
                if cost == "battery" else "max(power, 0)")
        raise ConfigError("cost.name", f"{cost!r} is not smooth ({kink}); the adjoint-cg "
                          f"solver minimises {', '.join(smooth)}; {alt}")
    for name, what in (("unilateral", "a unilateral contact (normal force >= 0)"),
                       ("friction", "a friction cone"), ("clearance", "foot clearance"),
                       ("joint_limits", "joint limits")):
        if getattr(c, name):
            raise ConfigError(f"constraints.{name}", f"the adjoint-cg solver cannot enforce {what} "
                              f"(only take-off continuity and box limits on torques and "
                              f"alpha); set constraints.{name} = false, {alt}")
    for name, what in (("torque_continuity", "torque continuity at lift-off and landing"),
                       ("pitch_limits", "a torso pitch range"),
                       ("soft_landing", "touchdown velocity bounds")):
        if getattr(c, name):
            raise ConfigError(f"constraints.{name}", f"the adjoint-cg solver cannot enforce {what}; set "
                              f"constraints.{name} = false, {alt}")
    if np.isfinite(torque_rate_limits(problem)).any():
        raise ConfigError("constraints.max_torque_rate", "the adjoint-cg solver cannot enforce a torque-rate "
                          "limit; unset constraints.max_torque_rate and robot.<type>.torque_rate_limit, "
                          f"{alt}")
    if drive_limit_list(problem):
        raise ConfigError("constraints.drive_limits", "the adjoint-cg solver cannot enforce a drive's voltage "
                          f"or peak current; set constraints.drive_limits = false, {alt}")


# --------------------------------------------------------------------------- the solver

def run_adjoint(problem: GaitProblem, progress: Callable | None = None, *,
                options: Options | None = None, x0: np.ndarray | None = None) -> tuple[dict, dict]:
    """Feasibility restoration, then the reduced adjoint-gradient CG (steps 1–8;
    :mod:`.adjoint_restoration`).  (The paper's penalty continuation of eq. 22
    alone does not converge on the paper case and was removed.)  Returns the raw arrays
    (as ``Transcription.unpack`` gives them) and the rest of what ``build_solution`` takes:
    :func:`gaitopt.api.solve_adjoint` makes the Solution, as it does the collocation's."""
    check_options(problem)
    opt = options or Options()
    t_start = time.perf_counter()
    ap = AdjointProblem(problem, substeps=opt.substeps)
    if x0 is None:
        from .guess import initial_guess
        x0 = ap.from_raw(initial_guess(problem))
    max_iter = opt.max_iter if opt.max_iter is not None else problem.config.solver.max_iter
    y = ap.project(np.asarray(x0, float)) / ap.scale
    with stage("solver"):
        ev, total_it, status, message, _ = solve_restoration(ap, y, opt, max_iter, progress)
    return _finish(ap, ev, status, total_it, time.perf_counter() - t_start, message)


def _finish(ap, ev, status, total_it, solve_time, message):
    raw = ap.to_raw(ev)
    res_abs = np.abs(ev.residual)
    worst = (f"liftoff.continuity_{CONTINUITY_NAMES[int(np.argmax(res_abs))]}", float(np.max(res_abs)))
    message += (f"; {ap.n_fwd} forward and {ap.n_bwd} adjoint sweeps of {4 * ap.M} RK4 stages; "
                f"penalty term {ev.J - ev.E:.3g} W")
    return raw, dict(status=status, success=(status == "optimal"), solver="adjoint-cg",
                     iterations=total_it, solve_time=solve_time, objective=ev.E,
                     worst_constraint=worst, message=message, regularization=ev.E - ev.E_plain)

