"""The frozen result of a solve: plain arrays + metadata + verification.

Built from solver-agnostic *raw* arrays: per phase the values on 2N+1
Hermite–Simpson points (knots and midpoints) of q, v, a, τ, f and optionally
the phase's ``mesh`` (N+1 knot positions in [0, 1]; absent: uniform; see
transcription/sampling.py), plus α and the landing impulse, and optionally every
limit's sensitivity (``limits``: results/limits.py).  Views, tables and files are functions
of a Solution.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from ..config import Config, to_dict
from ..problem.gait import GaitProblem
from ..transcription.sampling import mesh, sample_phase
from .actuators import by_type, joint_requirements
from .limits import binding_limits
from ..timing import stage
from .verify import failed_checks, verify

MIN_ROWS = 240
QUADRATURE_SAMPLES = 24  # per interval, for costs and peaks (the CSV is coarser)


@dataclass(frozen=True)
class Solution:
    config: Config
    status: str                 # optimal | acceptable | infeasible | max-iterations | ...
    success: bool               # the solver converged (status == optimal)
    solver: str
    iterations: int
    solve_time_s: float
    alpha: float
    cost_name: str
    objective: float            # value the solver minimised (incl. regularisation)
    # every mapping and array below is read-only (deeply): a Solution cannot be edited after the fact
    costs: Mapping              # every cost as mean over the step (W; torque-squared (N m)²)
    mirror: Mapping
    verification: Mapping
    failed_checks: tuple
    actuators: Mapping          # per joint, Table III figures over one step
    actuator_types: Mapping     # hip / knee over a stride (the paper's Table III)
    total_mean_power_W: float   # Σ joints' mean net power (paper's "total consumption power")
    cost_of_transport: float    # mean positive mechanical power / (m g v)
    battery_energy_J_per_m: float      # battery energy per metre: mean battery power × T / S
    battery_cost_of_transport: float   # mean battery power / (m g v)
    worst_constraint: tuple     # (name, violation) of the NLP constraints
    urdf: str
    joints: tuple
    stance_foot: str
    samples: dict = field(repr=False)   # t, phase, q, v, a, tau, f (columns = samples)
    raw: dict = field(repr=False)
    message: str = ""
    base: tuple = ("x", "z", "pitch")   # base coordinates at the head of q
    step_width: float | None = None     # m, 3-D: the lateral distance between footholds (None: planar)
    contacts: tuple = ()                # the robot's point feet
    contact_mirror: Mapping = field(default_factory=lambda: MappingProxyType({}))
    landing_foot: str = ""
    phases: tuple = ()                  # per phase: name, contacts, start_s, duration_s
    gait: str = "run"
    locked: Mapping = field(default_factory=lambda: MappingProxyType({}))
    joint_types: Mapping = field(default_factory=lambda: MappingProxyType({}))
    timings: Mapping = field(default_factory=lambda: MappingProxyType({}))   # stage → s (timing.py)
    mesh_convergence: Mapping = field(default_factory=lambda: MappingProxyType({}))  # refine.py, if adaptive
    starts: tuple = ()          # per start of the solve (starts.py): start, status, objective, iterations, kept
    # the limits that bind (results/limits.py): limit, value, unit, sensitivity (the objective's unit per
    # unit of the limit, from the solver's multipliers), joints, text; None: not known (no multipliers)
    binding_limits: tuple | None = None
    # with design variables ([design]; api._written_in): optimized, the optimised values (gear_ratio,
    # springs), configured, and fixed_design and saving where the fixed design was solved; None: none
    design: Mapping | None = None
    # with an optimal stride (gait.stride = "optimal"; transcription/stride.py: record): mode, the solved
    # step_length_m and step_period_s (also the config's), speed_m_s, the bounds, at_bound; None: fixed
    stride: Mapping | None = None

    @property
    def verified(self) -> bool:
        return not self.failed_checks

    @property
    def ok(self) -> bool:
        return self.success and self.verified


def _frozen_array(a: np.ndarray) -> np.ndarray:
    """A read-only copy whose memory is an immutable bytes object: ``setflags(write=True)`` fails."""
    a = np.ascontiguousarray(a)
    if a.dtype.hasobject:
        a = a.astype(str)
    out = np.frombuffer(a.tobytes(), dtype=a.dtype).reshape(a.shape)
    assert not out.flags.writeable
    return out


def _freeze(value):
    """Deep read-only view: dicts → MappingProxyType, lists → tuples, arrays → read-only arrays."""
    if isinstance(value, np.ndarray):
        return _frozen_array(value)
    if isinstance(value, (dict, MappingProxyType)):
        return MappingProxyType({k: _freeze(v) for k, v in value.items()})
    if isinstance(value, (list, tuple)):
        return tuple(_freeze(v) for v in value)
    return value


def dense_samples(problem: GaitProblem, raw: dict, per: int | None = None) -> dict:
    """Samples over the step: ``per`` per interval (default: enough for
    MIN_ROWS rows) plus both ends of each phase.  ``f`` is the ground force on the robot summed
    over the pinned contacts (x, z, in 3-D x, y, z; zero in flight), ``f_contacts`` each contact's (its rows
    per contact of the robot, in ``problem.contacts``' order; zero where it is not pinned)."""
    a = raw["alpha"]
    total_intervals = sum((raw[ph.name]["q"].shape[1] - 1) // 2 for ph in problem.phases)
    per = per or max(2, math.ceil(MIN_ROWS / total_intervals))
    parts, labels = [], []
    t0 = 0.0
    for ph in problem.phases:
        dur = problem.phase_duration(ph, a)
        s = sample_phase(raw[ph.name], t0, dur, per)
        s["f"], s["f_contacts"] = contact_forces(problem, ph, s["f"])
        if problem.dyn.soles:
            s["cop_x"] = centres_of_pressure(problem, s["q"], s["f_contacts"])
        parts.append(s)
        labels += [ph.name] * len(s["t"])
        t0 += dur
    out = {k: (np.concatenate([p[k] for p in parts]) if k == "t" else np.hstack([p[k] for p in parts]))
           for k in parts[0]}
    out["phase"] = np.array(labels)
    return out


def contact_forces(problem: GaitProblem, ph, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A phase's force rows (contact_dim per pinned contact, ``ph.contacts``' order) as (the total on
    the robot, every robot contact's (per contact of ``problem.contacts``, zero where free))."""
    f = np.asarray(f, float)
    nd = problem.dyn.contact_dim                 # rows per contact: (x, z), in 3-D (x, y, z), flat (x, z_heel, z_toe)
    per = np.zeros((nd * len(problem.contacts), f.shape[1]))
    for j, foot in enumerate(ph.contacts):
        k = list(problem.contacts).index(foot)
        per[nd * k:nd * k + nd] = f[nd * j:nd * j + nd]
    total = problem.dyn.layout.total             # a contact's rows summed to its force on the robot
    return np.einsum("ij,kjn->in", total, per.reshape(-1, nd, f.shape[1])), per


def centres_of_pressure(problem: GaitProblem, q: np.ndarray, per: np.ndarray) -> np.ndarray:
    """Each flat foot's centre of pressure, world x (one row per contact of ``problem.contacts``; a
    3-D flat foot's world x and y, two rows per contact),
    from the samples' q and every contact's force rows ``per`` (:func:`contact_forces`); NaN where
    the foot bears less than 1 mN (free, or lifting off)."""
    from ..transcription.soles import cop_x

    dyn, nd = problem.dyn, problem.dyn.contact_dim
    lay = dyn.layout
    if lay.moment:     # a 3-D flat foot's wrench: its centre of pressure's world (x, y), rows per foot
        out = np.full((2 * len(problem.contacts), q.shape[1]), np.nan)
        for k, foot in enumerate(problem.contacts):
            c = np.array(dyn.contact_pos[foot].map(q.shape[1])(q))[:3]
            w = per[nd * k:nd * k + nd]
            fz = w[lay.normal[0]]
            with np.errstate(invalid="ignore", divide="ignore"):
                xy = np.vstack([c[0] - w[lay.moment[1]] / fz, c[1] + w[lay.moment[0]] / fz])
            out[2 * k:2 * k + 2] = np.where(fz >= 1e-3, xy, np.nan)
        return out
    out = np.full((len(problem.contacts), q.shape[1]), np.nan)
    for k, foot in enumerate(problem.contacts):
        sole = np.array(dyn.sole_points[foot].map(q.shape[1])(q))
        out[k] = cop_x(sole, per[nd * k:nd * k + nd], dyn.layout)
    return out


def cost_gap(reported: float, objective: float, regularization: float, floor: float = 0.0) -> dict:
    """Reported cost (dense quadrature of the samples) − the solver's own value of it
    (objective − regularisation term; for the collocation the Simpson quadrature of the
    integrand and its positive-part slacks, with the impact-loss form of ∫Στθ̇ for net
    work, eq. 9): absolute, and relative to the reported cost but never to less than
    ``floor`` (a cost near zero, e.g. the paper's net work, is judged in absolute terms)."""
    gap = float(reported - (objective - regularization))
    scale = max(abs(reported), floor)
    rel = gap / scale if scale else (0.0 if gap == 0 else float("inf"))
    return {"cost_quadrature_gap": gap, "cost_quadrature_gap_rel": float(rel)}


def _mean_costs(problem: GaitProblem, fine: dict) -> dict:
    omega, tau, t = fine["v"][problem.nb:], fine["tau"], fine["t"]
    T = problem.config.gait.step_period
    return {name: float(np.trapezoid(c.integrand(tau, omega), t) / T) for name, c in problem.costs.items()}


def mean_costs(problem: GaitProblem, raw: dict) -> dict:
    """Every cost of ``raw`` as its mean over the step (W; torque-squared (N m)²), as reported
    (with design variables, config.Design: for raw's design written in; with an optimal stride,
    at its solved step length and period)."""
    from ..transcription.stride import written_in

    problem = written_in(problem, raw)          # an optimal stride: at its solved S and T
    if raw.get("design") and problem.config.design.optimize:
        from ..transcription.design import fixed_problem
        problem = fixed_problem(problem, raw["design"])
    return _mean_costs(problem, dense_samples(problem, raw, per=QUADRATURE_SAMPLES))


def build_solution(problem: GaitProblem, raw: dict, *, status: str, success: bool, solver: str,
                   iterations: int, solve_time: float, objective: float,
                   worst_constraint: tuple = ("none", 0.0), message: str = "",
                   regularization: float | None = None, starts: tuple = (),
                   design: dict | None = None, stride: dict | None = None) -> Solution:
    """The Solution of ``raw``.  ``objective``: the value the solver minimised;
    ``regularization``: the part of it that is the τ² regularisation (W), if
    the method knows it — then the verification reports how far the reported
    cost lies from the solver's own quadrature of it (``cost_quadrature_gap``).
    ``starts``: the solve's start records (starts.py); one without a cost is this
    solution's own start, and gets its cost.  ``raw["limits"]`` (optional: the collocation's,
    from IPOPT's multipliers) gives ``binding_limits`` (results/limits.py) of a solve that
    converged; None without it.  ``design``: the Solution's design record (api._written_in);
    ``problem`` is then the one with the optimised design written in.  ``stride``: the optimal
    stride's record (transcription/stride.py), ``problem`` then the one at the solved S and T."""
    cfg = problem.config
    T = cfg.gait.step_period
    with stage("results"):
        smp = dense_samples(problem, raw)
        fine = dense_samples(problem, raw, per=QUADRATURE_SAMPLES)   # for integrals and peaks
        omega, tau, t = fine["v"][problem.nb:], fine["tau"], fine["t"]
        costs = _mean_costs(problem, fine)
        per_joint = {j: joint_requirements(t, omega[i], tau[i], T) for i, j in enumerate(problem.joints)}
        types = by_type(per_joint, problem.mirror, dict(zip(problem.joints, problem.robot.actuator_types)))
    with stage("verification"):
        fig = verify(problem, raw)
        if regularization is not None:
            s = cfg.solver           # |gap| <= max(tol x cost, verify_power_tol)
            fig.update(cost_gap(costs[cfg.cost.name], objective, regularization,
                                floor=s.verify_power_tol / s.verify_cost_gap_tol))
        bad = tuple(failed_checks(problem, fig))
    mgv = problem.dyn.total_mass * problem.dyn.gravity * cfg.gait.speed
    a = float(raw["alpha"])
    phases = tuple({"name": ph.name, "contacts": list(ph.contacts),
                    "start_s": float(problem.phase_start(ph, a)),
                    "duration_s": float(problem.phase_duration(ph, a)),
                    "mesh": mesh(raw[ph.name]).tolist(),
                    # a flat foot on its heel or toe: "heel" / "toe" per contact ("" the whole sole)
                    **({"pivots": list(ph.pivots)} if any(ph.pivots) else {})} for ph in problem.phases)
    return Solution(
        config=cfg, status=status, success=success, solver=solver, iterations=iterations,
        solve_time_s=solve_time, alpha=float(raw["alpha"]), cost_name=cfg.cost.name,
        objective=float(objective), costs=_freeze(costs), mirror=_freeze(dict(problem.mirror)),
        verification=_freeze(fig), failed_checks=bad, actuators=_freeze(per_joint),
        actuator_types=_freeze(types),
        total_mean_power_W=float(sum(v["mean_power_W"] for v in per_joint.values())),
        cost_of_transport=costs["positive-work"] / mgv,
        battery_energy_J_per_m=costs["battery"] * T / cfg.gait.step_length,
        battery_cost_of_transport=costs["battery"] / mgv,
        worst_constraint=tuple(worst_constraint), urdf=problem.urdf, joints=tuple(problem.joints),
        stance_foot=problem.stance_foot, samples=_freeze(smp), raw=_freeze(raw), message=message,
        base=tuple(problem.base.coordinates), contacts=tuple(problem.contacts),
        step_width=float(raw["step_width"]) if "step_width" in raw else None,
        contact_mirror=_freeze(dict(problem.robot.contact_mirror)), landing_foot=problem.schedule.landing,
        phases=_freeze(phases), gait=problem.schedule.kind, locked=_freeze(dict(problem.robot.locked)),
        joint_types=_freeze(dict(zip(problem.joints, problem.robot.actuator_types))),
        starts=_freeze(tuple(dict(r, cost=costs[cfg.cost.name]) if r.get("cost") is None else r
                             for r in starts)),
        binding_limits=_freeze(binding_limits(raw.get("limits") if success else None, objective,
                                              problem.cost.spec.unit)),
        design=None if design is None else _freeze(design),
        stride=None if stride is None else _freeze(stride))


def _plain(value):
    """Frozen mappings and tuples back to dicts and lists (for JSON)."""
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (tuple, list)):
        return [_plain(v) for v in value]
    return value


def solution_dict(sol: Solution) -> dict:
    """Everything in solution.json (no arrays)."""
    from .._version import __version__
    from .actuators import PAPER_TABLE_III, is_paper_case
    from .checks import check_rows
    from .schema import SCHEMA_VERSION
    from ..costs import UNITS
    return {
        "schema_version": SCHEMA_VERSION,
        "gaitopt_version": __version__,
        "config": to_dict(sol.config),
        "status": sol.status,
        "success": sol.success,
        "verified": sol.verified,
        "failed_checks": list(sol.failed_checks),
        "message": sol.message,
        "solver": sol.solver,
        "iterations": sol.iterations,
        "solve_time_s": sol.solve_time_s,
        "timings_s": dict(sol.timings),
        **({"mesh_convergence": _plain(sol.mesh_convergence)} if sol.mesh_convergence else {}),
        **({"starts": _plain(sol.starts)} if sol.starts else {}),
        **({"binding_limits": _plain(sol.binding_limits)} if sol.binding_limits is not None else {}),
        **({"design": _plain(sol.design)} if sol.design is not None else {}),
        **({"stride": _plain(sol.stride)} if sol.stride is not None else {}),
        "alpha": sol.alpha,
        "cost": {"name": sol.cost_name, "objective": sol.objective,
                 "regularization": sol.config.cost.regularization},
        "costs": {k: {"value": v, "unit": UNITS[k]} for k, v in sol.costs.items()},
        "mirror": sol.mirror,
        "verification": sol.verification,
        "checks": check_rows(sol.config, sol.verification),
        "worst_constraint": {"name": sol.worst_constraint[0], "violation": sol.worst_constraint[1]},
        "actuators": sol.actuators,
        "actuator_types": sol.actuator_types,
        "total_mean_power_W": sol.total_mean_power_W,
        "cost_of_transport": sol.cost_of_transport,
        "battery_energy_J_per_m": sol.battery_energy_J_per_m,
        "battery_cost_of_transport": sol.battery_cost_of_transport,
        "joints": list(sol.joints),
        "stance_foot": sol.stance_foot,
        "gait": sol.gait,
        "base": list(sol.base),
        **({"step_width_m": sol.step_width} if sol.step_width is not None else {}),
        "contacts": list(sol.contacts),
        "contact_mirror": sol.contact_mirror,
        "landing_foot": sol.landing_foot,
        "phases": [dict(p) for p in sol.phases],
        "locked_joints": sol.locked,
        "joint_types": sol.joint_types,
        # the paper's Table III, only where it is a comparison (Table I robot, Table II gait)
        "paper_table_iii": PAPER_TABLE_III if is_paper_case(sol.config) else {},
    }
