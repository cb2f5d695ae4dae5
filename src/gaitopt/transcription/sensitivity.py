"""What each limit of the problem costs: the objective's derivative with respect to it, from
IPOPT's multipliers at the optimum.

casadi's Lagrangian is L = f + λ_xᵀx + λ_gᵀg with λ > 0 where an upper bound is active and
λ < 0 where a lower one is.  At a (regular, strictly complementary) optimum the envelope
theorem gives the optimal objective's derivative with respect to a quantity L of the problem:

    dJ*/dL = ∂f/∂L + Σ λ_g ∂g/∂L − Σ (λ⁺ ∂ub/∂L + λ⁻ ∂lb/∂L)      (λ⁺ = max(λ, 0), λ⁻ = min(λ, 0))

over every variable and row whose bound (lb, ub, in the NLP's scaled units) or expression (g)
holds L.  So a bound b alone gives dJ*/db = −λ.  A limit that bounds many variables (a torque
limit bounds the torque at every knot of every phase of each joint of its type) sums their
terms, each divided by the variable's scale (the NLP's unit of the variable: ``Layout.add``'s
``scale``); a limit inside a row (a torque-rate limit r in (Δτ − r h)/TORQUE_SCALE ≤ 0, the
take-off ramp's rate) enters through ∂g/∂L at the solution.

J is the objective IPOPT minimised: the cost's Simpson quadrature (a mean over the step: W, or
(N m)² for torque-squared) *plus* the τ² regularisation, ``cost.regularization``·mean Σ τ².  The
derivative of the reported cost alone would also need the optimum's own motion (dx*/dL, a KKT
solve); on the default problem (30 + 6 intervals) the regularisation's part was 0.1–2.5 % of
it, measured with re-solves (the derivative itself matched them to 0.01–1.7 %).

The limits (config paths as in the TOML file; ``robot.TYPE`` is ``robot.actuators.TYPE`` for a
URDF robot): per actuator type ``torque_limit``, ``speed_limit``, ``lower``, ``upper`` (each
where its ``constraints`` switch is on) and the torque-rate limit (the type's, its drive's or
``constraints.max_torque_rate``, where it is set); ``gait.alpha_min``, ``gait.alpha_max`` (a
free support ratio); ``gait.step_period_min``, ``step_period_max`` (an optimal stride);
``constraints.pitch_min``, ``pitch_max``, ``touchdown_forward_speed``,
``touchdown_down_speed``, ``max_normal_force_rate`` (where their rows are on); each drive's
``gear_ratio_min`` and ``gear_ratio_max`` where the gear ratio is a design variable; and the NLP
parameters ``constraints.mu`` and ``swing_height`` (their ∂f/∂p and ∂g/∂p by a central
difference of f and g: both enter linearly).  Where each one is in the NLP is read from the
layout's block names and the constraint groups' names (``collocation.build``,
``actuation.phase_rows``, ``actuation.transition_rows``); ``tests/test_sensitivity.py`` checks
every ∂/∂L here against a transcription built with the limit changed.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import casadi as cs
import numpy as np

from ..config import LIMITS, drive_ratio_bounds
from . import actuation, stride
from .collocation import point_fractions, speed_limited_joints
from .design import GEAR

# the units of the limits that config.LIMITS does not name
UNITS = {"lower": "rad", "upper": "rad", "alpha_min": "", "alpha_max": "", "pitch_min": "rad",
         "pitch_max": "rad", "touchdown_forward_speed": "m/s", "touchdown_down_speed": "m/s",
         "swing_height": "m"}
PARAMETER_LIMITS = ("mu", "swing_height")     # NLP parameters that are limits (constraints.*)


def unit_of(key: str) -> str:
    return LIMITS[key][2] if key in LIMITS else UNITS.get(key, "")


@dataclass
class Part:
    """Where one limit enters the NLP: variables (``on`` "x") or rows ("g") at ``index``, with
    ∂lb/∂L and ∂ub/∂L of their bounds and (rows) ∂g/∂L of their expression, in the NLP's units;
    ``joint``: the joint the part belongs to (None: none)."""

    on: str
    index: np.ndarray
    d_lb: np.ndarray
    d_ub: np.ndarray
    d_expr: np.ndarray | None = None
    joint: str | None = None


@dataclass
class Limit:
    """One limit of the problem (its config path, value, unit) and where it enters the NLP;
    ``d_f``: ∂f/∂L (parameters only)."""

    limit: str
    value: float
    unit: str
    parts: list = field(default_factory=list)
    d_f: float = 0.0

    def sensitivity(self, lam_x, lam_g) -> tuple[float, dict]:
        """dJ*/dL, and its share per joint (joint → part of dJ*/dL) where the parts have joints."""
        total, per = self.d_f, {}
        for part in self.parts:
            lam = np.asarray(lam_x if part.on == "x" else lam_g, float)[part.index]
            s = -float(np.sum(np.maximum(lam, 0.0) * part.d_ub + np.minimum(lam, 0.0) * part.d_lb))
            if part.d_expr is not None:
                s += float(np.sum(lam * part.d_expr))
            total += s
            if part.joint is not None:
                per[part.joint] = per.get(part.joint, 0.0) + s
        return total, per


def _block_rows(lay, name: str, row: int) -> np.ndarray:
    """Flat indices of one row of a layout block (stored column by column)."""
    b = lay.blocks[name]
    rows, cols = b.shape
    return b.offset + row + rows * np.arange(cols)


def _bound_part(lay, name: str, row: int, lower: float, upper: float, joint=None) -> Part:
    """The bounds of one block row as ``lower``·L ≤ x ≤ ``upper``·L where they are finite
    (∂lb/∂L = lower/scale, ∂ub/∂L = upper/scale; an infinite bound does not hold L)."""
    idx = _block_rows(lay, name, row)
    scale = lay.blocks[name].scale
    return Part("x", idx, lower * np.isfinite(lay.lb[idx]) / scale, upper * np.isfinite(lay.ub[idx]) / scale,
                joint=joint)


def _groups(cons, name: str) -> list[np.ndarray]:
    """Row indices of each constraint group called ``name``, in the order added."""
    return [np.arange(a, b) for gname, a, b in cons.groups if gname == name]


def _row_bound_parts(cons, name: str, lower: float, upper: float) -> list[Part]:
    """Rows ``name`` with lb = lower·L, ub = upper·L where finite."""
    return [Part("g", idx, lower * np.isfinite(cons.lb[idx]), upper * np.isfinite(cons.ub[idx]))
            for idx in _groups(cons, name)]


def _parameter(tr, p, name: str) -> tuple[int, int]:
    """The slice of the NLP parameter ``name`` in p."""
    start = 0
    for key, (rows, _) in tr.params.getters.items():
        if key == name:
            return start, start + rows
        start += rows
    raise KeyError(name)


def _rate_source(problem, joint_index: int) -> str:
    """The config path a joint's torque-rate limit comes from (actuation.torque_rate_limits)."""
    t = problem.robot.actuator_types[joint_index]
    act = problem.robot.actuator_table[t]
    if act.torque_rate_limit is not None:
        return f"{_type_path(problem, t)}.torque_rate_limit"
    if problem.joint_drives[joint_index].torque_rate_limit is not None and act.drive is not None:
        return f"robot.drives.{act.drive}.torque_rate_limit"
    return "constraints.max_torque_rate"


def _type_path(problem, t: str) -> str:
    return f"robot.{t}" if problem.config.robot.urdf is None else f"robot.actuators.{t}"


def limits(problem, tr, x, p) -> list[Limit]:
    """Every limit of ``problem`` that the NLP of ``tr`` holds, with where it enters, at the
    point ``x`` (scaled, as IPOPT's) and parameters ``p`` (the rows whose ∂g/∂L depends on the
    phase durations read α and T there).  ``problem``: the problem solved (its limits are those
    of ``tr``'s bounds; its S and T may differ from ``tr.problem``'s: they are parameters)."""
    c = problem.config.constraints
    lay, cons = tr.layout, tr.cons
    nb = problem.nb
    x = np.asarray(x, float).ravel()
    p = np.asarray(p, float).ravel()
    phases = problem.phases
    out: dict[str, Limit] = {}

    def add(path: str, key: str, value: float, parts: list[Part]) -> None:
        lim = out.setdefault(path, Limit(path, float(value), unit_of(key)))
        lim.parts += parts

    # per actuator type: torque, speed, joint range
    switches = {"torque_limit": (c.torque_limits, "tau", 0, -1.0, 1.0),
                "speed_limit": (c.speed_limits, "v", nb, -1.0, 1.0),
                "lower": (c.joint_limits, "q", nb, 1.0, 0.0),
                "upper": (c.joint_limits, "q", nb, 0.0, 1.0)}
    # the speed limit bounds the knots' speeds and the rows between them (collocation.speed_between_rows:
    # one group per phase and limited joint, in joint order)
    between = {}
    limited = list(speed_limited_joints(problem))
    for ph in phases:
        groups = _groups(cons, f"{ph.name}.speed_between")
        if len(groups) not in (0, len(limited)):
            raise ValueError(f"{len(groups)} {ph.name}.speed_between groups for {len(limited)} limited joints")
        for i, idx in zip(limited, groups):
            between.setdefault(int(i), []).append(idx)
    for i, (joint, t) in enumerate(zip(problem.joints, problem.robot.actuator_types)):
        act = problem.robot.actuator_table[t]
        for key, (on, block, first, lower, upper) in switches.items():
            if on:
                parts = [_bound_part(lay, f"{ph.name}.{block}", first + i, lower, upper, joint) for ph in phases]
                if key == "speed_limit":
                    parts += [Part("g", idx, -np.ones(len(idx)), np.ones(len(idx)), joint=joint)
                              for idx in between.get(i, [])]
                add(f"{_type_path(problem, t)}.{key}", key, getattr(act, key), parts)

    # the support ratio's bounds (a free α only)
    if "alpha" in lay.blocks:
        (lo, hi), (lo_key, hi_key) = problem.schedule.alpha_bounds, problem.schedule.bound_keys
        add(lo_key, "alpha_min", lo, [_bound_part(lay, "alpha", 0, 1.0, 0.0)])
        add(hi_key, "alpha_max", hi, [_bound_part(lay, "alpha", 0, 0.0, 1.0)])

    # the step period's bounds, where it is a decision variable (gait.stride = "optimal")
    if stride.PERIOD in lay.blocks:
        g = problem.config.gait
        for key, lower, upper in (("step_period_min", 1.0, 0.0), ("step_period_max", 0.0, 1.0)):
            add(f"gait.{key}", key, getattr(g, key), [_bound_part(lay, stride.PERIOD, 0, lower, upper)])

    # the gear ratios' bounds, where they are design variables (design.optimize: gear_ratio)
    des = getattr(tr, "design", None)
    if des is not None and GEAR in lay.blocks:
        lo, hi = des.bounds[GEAR]
        drives, acts = problem.robot.drive_table, problem.robot.actuator_table
        for r, grp in enumerate(des.gear_types):
            for k, key, value, lower, upper in ((0, "gear_ratio_min", lo[r], 1.0, 0.0),
                                                (1, "gear_ratio_max", hi[r], 0.0, 1.0)):
                # the type whose drive sets the group's bound (the tightest of the group's)
                t = next(t for t in grp if drive_ratio_bounds(drives[t])[k] == value)
                if acts[t].drive is not None:
                    add(f"robot.drives.{acts[t].drive}.{key}", key, float(value),
                        [_bound_part(lay, GEAR, r, lower, upper)])

    # rows with the limit as a bound
    for path, key, group, lower, upper in (
            ("constraints.pitch_min", "pitch_min", "posture.pitch", 1.0, 0.0),
            ("constraints.pitch_max", "pitch_max", "posture.pitch", 0.0, 1.0),
            ("constraints.touchdown_forward_speed", "touchdown_forward_speed",
             "landing.touchdown_forward_speed", -1.0, 1.0),
            ("constraints.touchdown_down_speed", "touchdown_down_speed", "landing.touchdown_down_speed", -1.0, 0.0)):
        parts = _row_bound_parts(cons, group, lower, upper)
        if parts:
            add(path, key, getattr(c, key), parts)

    # rows with the limit in their expression: torque rate, take-off ramp (∂g/∂L at α, T of x, p)
    alpha = float(lay.view(x, "alpha")[0, 0]) if "alpha" in lay.blocks else problem.schedule.alpha_fixed
    a, b = _parameter(tr, p, "step_period")
    T = float(lay.view(x, stride.PERIOD)[0, 0]) if stride.PERIOD in lay.blocks else float(p[a])
    rate = actuation.torque_rate_limits(problem)
    rated = [int(i) for i in np.flatnonzero(np.isfinite(rate))]
    for ph in phases:
        m = np.asarray(tr.mesh[ph.name], float)
        dur = float(ph.fraction(alpha)) * T
        h = np.diff(m) * dur
        groups = _groups(cons, f"{ph.name}.torque_rate")
        if len(groups) != len(rated):
            raise ValueError(f"{len(groups)} {ph.name}.torque_rate groups for {len(rated)} rate-limited joints")
        for i, idx in zip(rated, groups):
            if len(idx) != 2 * len(h):
                raise ValueError(f"{ph.name}.torque_rate of {problem.joints[i]}: {len(idx)} rows for "
                                 f"{len(h)} intervals")
            zero = np.zeros(len(idx))
            add(_rate_source(problem, i), "max_torque_rate", rate[i],
                [Part("g", idx, zero, zero, np.r_[-h, h] / actuation.TORQUE_SCALE, problem.joints[i])])
        for idx in _groups(cons, f"{ph.name}.takeoff_ramp"):
            remaining = dur - point_fractions(m) * dur          # time to lift-off at each point
            if len(idx) != len(remaining) - 1:
                raise ValueError(f"{ph.name}.takeoff_ramp: {len(idx)} rows for {len(remaining)} points")
            zero = np.zeros(len(idx))
            add("constraints.max_normal_force_rate", "max_normal_force_rate", c.max_normal_force_rate,
                [Part("g", idx, zero, zero, -remaining[:-1])])

    # NLP parameters that are limits: ∂f/∂p and ∂g/∂p by a central difference (both linear in them)
    fg = None
    for key in PARAMETER_LIMITS:
        a, b = _parameter(tr, p, key)
        if fg is None:
            fg = cs.Function("sensitivity_fg", [tr.x, tr.p], [tr.objective, tr.g])
        step = 1e-3 * max(abs(float(p[a])), 1e-3)
        hi, lo = p.copy(), p.copy()
        hi[a:b] += step
        lo[a:b] -= step
        (f1, g1), (f0, g0) = fg(x, hi), fg(x, lo)
        dg = (np.array(g1).ravel() - np.array(g0).ravel()) / (2 * step)
        dg[np.abs(dg) < 1e-12 * max(1.0, float(np.abs(dg).max(initial=0.0)))] = 0.0
        rows = np.flatnonzero(dg)
        if len(rows) == 0:
            continue
        zero = np.zeros(len(rows))
        lim = Limit(f"constraints.{key}", float(getattr(c, key)), unit_of(key),
                    [Part("g", rows, zero, zero, dg[rows])], float(f1 - f0) / (2 * step))
        out[lim.limit] = lim
    return list(out.values())


def limit_sensitivities(problem, tr, x, lam_x, lam_g, p) -> list[dict]:
    """Every limit's record at a solution (x, IPOPT's λ_x and λ_g, parameters p): ``limit``
    (config path), ``value``, ``unit``, ``sensitivity`` (dJ*/dL: the objective's unit per unit
    of the limit; negative where raising the limit lowers the objective) and ``joints`` (joint
    → its part of ``sensitivity``, for the actuator limits).  The raw solution's ``limits``
    (results/limits.py chooses the ones that bind)."""
    out = []
    for lim in limits(problem, tr, x, p):
        s, per = lim.sensitivity(lam_x, lam_g)
        out.append({"limit": lim.limit, "value": lim.value, "unit": lim.unit, "sensitivity": s,
                    "joints": per})
    return out
