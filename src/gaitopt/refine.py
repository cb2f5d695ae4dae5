"""Adaptive mesh refinement with an error estimate, and the mesh uncertainty
of every figure a designer sizes motors with.

The standard loop of direct transcription (Betts, *Practical Methods for
Optimal Control*, §4.7; GPOPS-II's h-refinement): solve on a mesh, estimate
each interval's local error, subdivide where it is large, solve again, until
the answers stop moving.  Then refine systematically, to see whether they
really stopped.

- **Error estimate.** Each interval is re-integrated from its own knot under
  the solution's torque interpolant (8th-order DOP853, the verifier's
  per-interval defect, ``results/verify.py``); its largest state error at the
  next knot, divided by the accuracy tolerance (``solver.verify_state_tol``,
  20× for velocities), is the interval's error e_k.
- **Error-driven refinement.** Hermite–Simpson's local error falls like h⁵, so
  an interval with e_k above the target is cut into ⌈(e_k/target)^{1/5}⌉ equal
  parts (2 to 4); when every interval meets the target but the figures still
  move, the intervals with the largest errors (a quarter of them) are halved:
  that is where the solution changes fastest (landing, take-off).
- **The halving check.** Once every interval meets the accuracy tolerance and
  the cost and every actuator figure — per joint type peak |τ|, peak |ω|, peak
  positive and negative power, RMS τ; the peak normal force and the landing
  impulse — change by less than ``rtol`` between the last two meshes, every
  interval of the last mesh is halved and the problem solved again; it is
  halved again (within ``max_rounds`` and ``max_intervals``) until one halving
  moves every figure by less than ``rtol``: only then is the result
  *converged*.  Why: the error-driven meshes are graded where the *state*
  error is largest, which is not where a figure's error lives (a peak torque is
  set by the optimum's whole control structure, which moves with the mesh
  everywhere); two such meshes can agree while a finer one does not.  Measured
  (default gait, rate limit 3000 N m/s): the error-driven meshes gave the hip's
  peak torque 141.0 and 142.2 N m and stopped; a uniform 240 + 48 mesh gives
  148.0.  Halving is the systematic refinement (ratio 2 everywhere, nested
  meshes, the grading kept) that Richardson extrapolation and Roache's grid
  convergence index (GCI) assume.  With it that case converges on 36, 45, 57
  and 114 intervals, hip peak torque 144.0 ± 5.3 N m, and every figure's band
  holds the uniform 180 + 48 and 240 + 48 meshes' figures
  (``tests/test_refine.py``).
- **Uncertainty** (Roache, *Verification and Validation in Computational
  Science and Engineering*, 1998; the three-mesh procedure of Celik et al.,
  *J. Fluids Eng.* 130, 078001, 2008).  With the figure φ₁, φ₂, φ₃ on the last
  three meshes (finest first), ε₂₁ = φ₂ − φ₁, ε₃₂ = φ₃ − φ₂: by default the
  band is 3 × max(|ε₂₁|, |ε₃₂|) — Roache's Fs = 3 of a two-mesh estimate, on
  the larger of the last two changes, since one change can be small by chance
  (the error-driven meshes moved the hip's peak torque by 1.2 N m, the halving
  after them by 1.8 N m and a uniform 180 + 48 mesh by 4.5 N m more).  Only
  when the last three meshes are two successive halvings (systematic, r = 2),
  the changes monotone and shrinking at an observed order p ≥ 0.5 (the model
  φ = φ* + C h^p through the three: ε₃₂/ε₂₁ = r₂₁^p (r₃₂^p − 1)/(r₂₁^p − 1)),
  is the band Roache's three-mesh GCI = 1.25 |ε₂₁| / (r₂₁^p − 1), p credited
  up to 2 (the figures are functions of the piecewise-linear torque, second
  order at best; Roache: never more than the formal order).  Not on
  error-driven meshes: their refinement ratio is no ratio of mesh sizes, and
  two of them agreeing says little (above); a three-mesh order through them
  (p = 1.5) gave the hip's peak torque 144.0 ± 1.2 N m, against 148.5 on a
  uniform 180 + 48 mesh.  A figure at its bound on one of the three meshes has no order
  either (Fs = 3).  A band without an observed order is never less than the stop test's
  ``rtol`` × |figure|: two meshes that agree to rtol establish no more, and peak figures wander
  by about 1 % between finer meshes without converging.  Measured on the default gait (drives
  with a 3000 N m/s slew): refined on 36, 45, 57 and 114 intervals, the knee's peak torque went
  117.40, 115.97, 115.59, 115.90 N m (3 × the last changes: ± 1.14), and uniform meshes of
  120 + 24, 184 + 44 and 240 + 48 intervals gave 115.80, 114.63 and 115.06 N m; the hip's
  138.75 (± 1.38) against 140.53 at 240 + 48, the peak normal force 1259.7 (± 8.9) against
  1242.1 at 184 + 44.  Never less than the figure's resolution (``FLOORS``:
  1 N m, 0.1 rad/s, 5 W of peak power, 1 N, 0.01 N s, 0.5 W of cost, 1 ms of an optimal
  stride's period).  The
  reported figure and the written solution are the last (finest) mesh's.
- **Figures at their bound.** A peak torque at the joint's torque limit (or at
  its drive's peak current or supply voltage), a peak speed at the speed limit
  (or at the supply voltage), within ``BOUND_TOL`` (relative), is set by the
  bound, not by the mesh: its change says nothing about the mesh error.  It is
  reported "at its bound (limit X)", with no band (``uncertainty`` null in
  solution.json's ``mesh_convergence``, ``at_bound`` the limit); at its bound
  on both of the last two meshes, it takes no part in the stop test (one that
  reached or left its bound does: that change is real).  Without a
  torque-rate limit the default gait's knee and hip peak torques sit at their
  limits (250 and 150 N m) on the finer meshes: there the peak is the limit,
  and the mesh says nothing about how much torque the gait would want.

Each mesh is solved from the built-in guess: IPOPT started from the coarser
mesh's solution (primal only) took 3–6× more iterations in our measurements.
"""
from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from .problem.gait import GaitProblem
from .results.solution import Solution
from .transcription import stride
from .transcription.sampling import knot_times

# figure floors (absolute): changes are relative to max(|figure|, floor), so a figure near zero
# (the paper's net work, ~0.005 W) is judged in absolute terms; the cost's floor is the
# energy-balance tolerance's default (solver.verify_power_tol)
FLOORS = {"cost": 0.5, "torque": 1.0, "speed": 0.1, "power": 5.0, "force": 1.0, "impulse": 0.01, "period": 1e-3}
# Roache's safety factors: three meshes with an observed order; two meshes (or no order)
FS_THREE = 1.25
FS_TWO = 3.0
SAFETY = FS_TWO                 # the two-mesh factor (the name before the three-mesh estimate)
ORDER_MIN = 0.5                 # an observed order below this is no convergence worth extrapolating
ORDER_MAX = 2.0                 # the most credited: figures of a piecewise-linear torque
# a figure within this (relative) of its bound is at its bound: IPOPT holds bounds to ~1e-8, the
# torque is linear between knots (its peak on a knot, sampled exactly), ω a cubic sampled 24 times
BOUND_TOL = 1e-3


def figures(sol: Solution) -> dict[str, tuple[float, str, str]]:
    """The figures a designer sizes actuators with: key → (value, unit, floor kind)."""
    unit = "W" if sol.cost_name != "torque-squared" else "N^2 m^2"
    out = {f"cost {sol.cost_name}": (float(sol.costs[sol.cost_name]), unit, "cost")}
    for kind, a in sol.actuator_types.items():
        out[f"{kind} peak torque"] = (a["peak_torque_Nm"], "N m", "torque")
        out[f"{kind} RMS torque"] = (a["rms_torque_Nm"], "N m", "torque")
        out[f"{kind} peak speed"] = (a["peak_speed_rad_s"], "rad/s", "speed")
        out[f"{kind} peak positive power"] = (a["peak_positive_power_W"], "W", "power")
        out[f"{kind} peak negative power"] = (a["peak_negative_power_W"], "W", "power")
    f = np.asarray(sol.samples.get("f_contacts", sol.samples["f"]))    # each foot's
    if sol.config.robot.sole.flat and "roll" in sol.base:   # a 3-D flat foot's wrench: f_z its third row
        normal = f[2::6] if "f_contacts" in sol.samples else f[-1:]
    elif sol.config.robot.sole.flat:       # a flat foot's rows: F_x, F_z at the heel, F_z at the toe
        normal = f[1::3] + f[2::3] if "f_contacts" in sol.samples else f[-1:]
    else:
        nd = 3 if "roll" in sol.base else 2                             # rows per foot: the normal last
        normal = f[nd - 1::nd]
    out["peak normal force"] = (float(np.max(normal)) if f.size else 0.0, "N", "force")
    out["landing impulse"] = (float(sol.verification.get("landing_impulse_normal_Ns", np.nan)), "N s", "impulse")
    if sol.stride:                # an optimal stride: its solved period is a figure of the mesh too
        out["step period"] = (float(sol.stride["step_period_s"]), "s", "period")
    return out


def _type_joints(problem: GaitProblem) -> dict[str, list[int]]:
    """Joint indices behind each actuator-type label of ``Solution.actuator_types`` (a joint and
    its mirror image; labelled as ``results.actuators.by_type`` labels them)."""
    types = dict(zip(problem.joints, problem.robot.actuator_types))
    mirror = problem.mirror
    pairs, seen = [], set()
    for j, m in mirror.items():
        if j not in seen:
            seen |= {j, m}
            pairs.append((j, m))
    count: dict = {}
    for j, _ in pairs:
        count[types[j]] = count.get(types[j], 0) + 1
    out = {}
    for j, m in pairs:
        kind = types[j] if count[types[j]] == 1 and types[j] == types[m] else (j if j == m else f"{j}+{m}")
        out[kind] = sorted({problem.joints.index(j), problem.joints.index(m)})
    return out


def at_bound(problem: GaitProblem, sol: Solution, tol: float = BOUND_TOL) -> dict[str, str]:
    """The figures of ``sol`` that sit at a bound of the NLP: key → the bound, in words.  A peak
    torque at the joint's torque limit, its drive's peak current or supply voltage; a peak speed at
    the speed limit or the supply voltage — where the peak occurs, within ``tol`` (relative)."""
    from .results.solution import QUADRATURE_SAMPLES, dense_samples
    from .transcription.actuation import drive_limit_list, drive_ratio

    fine = dense_samples(problem, sol.raw, per=QUADRATURE_SAMPLES)    # as the figures were taken
    omega, tau = np.asarray(fine["v"])[problem.nb:], np.asarray(fine["tau"])
    tlim, slim = problem.tau_limit, problem.speed_limit
    drives = problem.joint_drives
    held = set(drive_limit_list(problem))
    out = {}

    def drive_bounds(j: int, s: int) -> str | None:
        d = drives[j]
        for kind, words in (("current", lambda: f"peak current {d.peak_current:g} A"),
                            ("voltage", lambda: f"supply {d.voltage:g} V")):
            if (j, kind) in held and abs(float(drive_ratio(d, kind, tau[j, s], omega[j, s]))) >= 1 - tol:
                return words()
        return None

    for kind, js in _type_joints(problem).items():
        # the peak torque: where it occurs, at the torque limit or a drive limit?
        j, s = max(((j, int(np.argmax(np.abs(tau[j])))) for j in js), key=lambda p: abs(tau[p[0], p[1]]))
        if math.isfinite(tlim[j]) and abs(tau[j, s]) >= (1 - tol) * tlim[j]:
            out[f"{kind} peak torque"] = f"limit {tlim[j]:g} N m"
        elif (b := drive_bounds(j, s)) is not None:
            out[f"{kind} peak torque"] = b
        j, s = max(((j, int(np.argmax(np.abs(omega[j])))) for j in js), key=lambda p: abs(omega[p[0], p[1]]))
        if math.isfinite(slim[j]) and abs(omega[j, s]) >= (1 - tol) * slim[j]:
            out[f"{kind} peak speed"] = f"limit {slim[j]:g} rad/s"
        elif (b := drive_bounds(j, s)) is not None and b.startswith("supply"):
            out[f"{kind} peak speed"] = b
    return out


def interval_errors(problem: GaitProblem, raw: dict) -> dict[str, np.ndarray]:
    """Per phase, each interval's local error divided by the accuracy tolerance."""
    from .results.verify import _shoot

    tol = problem.config.solver.verify_state_tol
    out = {}
    alpha = float(raw["alpha"])
    for ph in problem.phases:
        d = raw[ph.name]
        h = np.diff(knot_times(d, problem.phase_start(ph, alpha), problem.phase_duration(ph, alpha)))
        eq, ev = _shoot(problem, d, ph.keys, h, [(k, 1) for k in range(len(h))], {})
        out[ph.name] = np.maximum(eq / tol, ev / (20 * tol))
    return out


def refine_mesh(mesh: dict, errors: dict, target: float = 0.1, share: float = 0.25) -> dict:
    """A finer mesh: intervals with error above ``target`` cut into ⌈(e/target)^{1/5}⌉
    parts (2–4); if none is above it, the ``share`` of intervals with the largest errors
    halved."""
    allerr = np.concatenate([errors[k] for k in mesh])
    over = allerr > target
    if over.any():
        cut = {k: np.where(errors[k] > target,
                           np.clip(np.ceil((errors[k] / target) ** 0.2), 2, 4), 1).astype(int) for k in mesh}
    else:
        n_top = max(1, int(math.ceil(share * len(allerr))))
        thresh = np.sort(allerr)[-n_top]
        cut = {k: np.where(errors[k] >= thresh, 2, 1) for k in mesh}
    return _cut(mesh, cut)


def halve_mesh(mesh: dict) -> dict:
    """Every interval halved: the systematic refinement (ratio 2, nested, grading kept)."""
    return _cut(mesh, {k: np.full(len(m) - 1, 2) for k, m in mesh.items()})


def _cut(mesh: dict, cut: dict) -> dict:
    out = {}
    for k, m in mesh.items():
        pts = [m[:1]]
        for i in range(len(m) - 1):
            pts.append(np.linspace(m[i], m[i + 1], cut[k][i] + 1)[1:])
        out[k] = np.concatenate(pts)
        out[k][-1] = 1.0
    return out


def observed_order(e21: float, e32: float, r21: float, r32: float) -> float:
    """The order p of φ = φ* + C h^p through three meshes (Celik et al. 2008, non-constant
    ratios): the root of ε₃₂/ε₂₁ = r₂₁^p (r₃₂^p − 1)/(r₂₁^p − 1); nan where the changes are not
    monotone and shrinking (no p > 0), inf where p exceeds 20."""
    if not (e21 * e32 > 0 and r21 > 1 and r32 > 1):
        return math.nan
    target = math.log(e32 / e21)

    def g(p: float) -> float:            # increasing in p
        return p * math.log(r21) + math.log(math.expm1(p * math.log(r32)) / math.expm1(p * math.log(r21))) - target

    lo, hi = 1e-9, 20.0
    if g(lo) >= 0:
        return math.nan
    if g(hi) < 0:
        return math.inf
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if g(mid) < 0 else (lo, mid)
    return 0.5 * (lo + hi)


def uncertainty(values: list[float], intervals: list[int], floor: float, pinned: list[bool] | None = None,
                systematic: bool = False, rtol: float = 0.0) -> dict:
    """The band of the last of ``values`` (one per mesh, coarsest first; ``intervals`` their
    total intervals).  When the last three meshes are ``systematic`` (each the previous one with
    every interval halved) and none of the three figures is ``pinned`` (at its bound): the
    three-mesh GCI, Fs 1.25 at the observed order, if the changes are monotone at an order of at
    least ORDER_MIN (credited up to ORDER_MAX).  Otherwise Fs 3 × the largest of the last two
    changes, and at least ``rtol`` × |figure| (the tolerance the meshes were found to agree to:
    without an observed order that is all they establish).  Never less than ``floor``."""
    pinned = pinned or [False] * len(values)
    if len(values) < 2:
        return {"uncertainty": math.inf, "method": "one mesh", "order": None}
    changes = [abs(values[-2] - values[-1])] + ([abs(values[-3] - values[-2])] if len(values) >= 3 else [])
    if len(values) >= 3 and systematic and not any(pinned[-3:]):
        e21, e32 = values[-2] - values[-1], values[-3] - values[-2]
        r21, r32 = intervals[-1] / intervals[-2], intervals[-2] / intervals[-3]
        p = observed_order(e21, e32, r21, r32)
        if p >= ORDER_MIN:                         # nan (not monotone and shrinking) compares False
            band = FS_THREE * abs(e21) / (r21 ** min(p, ORDER_MAX) - 1)
            return {"uncertainty": max(band, floor), "method": f"GCI of three halvings, order {min(p, 99):.2g}",
                    "order": min(p, 99.0)}
    band = FS_TWO * max(changes)
    if rtol * abs(values[-1]) > max(band, floor):
        return {"uncertainty": rtol * abs(values[-1]), "method": f"the stop test's tolerance ({rtol:.0%})",
                "order": None}
    return {"uncertainty": max(band, floor),
            "method": f"3 x the largest of the last {len(changes)} change{'s' if len(changes) > 1 else ''}",
            "order": None}


@dataclass(frozen=True)
class Adaptive:
    """The adaptive solve: the solution on the last mesh, each round's record and
    every figure with its mesh uncertainty (``uncertainty``; nan, with ``at_bound``
    the bound, for a figure at its bound)."""

    solution: Solution
    rounds: tuple                  # per mesh: intervals, refinement, iterations, wall time, max error, figures
    figures: MappingProxyType      # key → {value, uncertainty, relative, unit, at_bound, method, order}
    converged: bool
    rtol: float
    message: str = ""
    meshes: tuple = field(default=(), repr=False)

    def as_dict(self) -> dict:
        """For solution.json (non-finite numbers, e.g. no uncertainty after one mesh, as null)."""
        def fin(v):
            return v if not isinstance(v, float) or math.isfinite(v) else None
        return {"converged": self.converged, "rtol": self.rtol, "message": self.message,
                "figures": {k: {kk: fin(vv) for kk, vv in v.items()} for k, v in self.figures.items()},
                "rounds": [{k: (dict(v) if isinstance(v, dict | MappingProxyType) else fin(v))
                            for k, v in r.items()} for r in self.rounds]}


def _relative(v: float, old: float, kind: str) -> float:
    d = abs(v - old)
    return d / max(abs(v), FLOORS[kind]) if d > FLOORS[kind] * 1e-3 else 0.0


def _estimate(history: list, rtol: float = 0.0) -> dict:
    """Every figure of the last mesh with its band: ``history`` per mesh (intervals, how it was
    refined, figures, at_bound); ``rtol`` the stop test's (:func:`uncertainty`)."""
    _, _, figs, bound = history[-1]
    systematic = len(history) >= 3 and all(h[1] == "halved" for h in history[-2:])
    out = {}
    for k, (v, unit, kind) in figs.items():
        past = [(n, f[k][0], k in b) for n, _, f, b in history if k in f]
        rel = _relative(v, past[-2][1], kind) if len(past) >= 2 else math.inf
        if k in bound:
            out[k] = {"value": v, "uncertainty": math.nan, "relative": rel, "unit": unit,
                      "at_bound": bound[k], "method": "at its bound", "order": None}
            continue
        est = uncertainty([p[1] for p in past], [p[0] for p in past], FLOORS[kind], [p[2] for p in past],
                          systematic=systematic and len(past) == len(history), rtol=rtol)
        out[k] = {"value": v, "uncertainty": est["uncertainty"], "relative": rel, "unit": unit,
                  "at_bound": None, "method": est["method"], "order": est["order"]}
    return out


def _settled(history: list, worst: float, rtol: float) -> bool:
    """The stop test on the last two meshes of ``history`` (intervals, refinement, figures,
    at_bound): every interval within the accuracy tolerance (``worst`` ≤ 1) and every figure
    changed by at most ``rtol``, except a figure at its bound on both meshes (the bound says
    nothing about the mesh); one that reached or left its bound counts (its change is real)."""
    if len(history) < 2 or worst > 1.0:
        return False
    (_, _, old, old_bound), (_, _, new, bound) = history[-2:]
    return all(_relative(v, old[k][0], kind) <= rtol for k, (v, _, kind) in new.items()
               if k in old and not (k in bound and k in old_bound))


def solve_adaptive(config=None, *, start: tuple[int, int] | None = None, rtol: float = 0.03,
                   target: float = 0.1, max_rounds: int = 6, max_intervals: int = 600,
                   progress=None, log=None) -> Adaptive:
    """Solve ``config`` on meshes refined by their error estimate until every interval meets
    the accuracy tolerance and the cost and every actuator figure not at its bound change by
    less than ``rtol`` (relative; with small absolute floors) between the last two meshes; then
    on that mesh with every interval halved, again until a halving changes them by less than
    ``rtol`` (converged).  ``start``: the first mesh's stance and flight intervals (default: half
    the config's).  ``max_rounds`` counts every solve, the halvings too, except the halving
    check of figures that settled on the ``max_rounds``-th mesh, which runs as one more solve."""
    from . import api
    from .api import Solver

    cfg = api._config_of(config)
    s = cfg.solver
    ns = s.intervals_stance or 60
    nf = s.intervals_flight or 12
    ns0, nf0 = start or (max(4, ns // 2), max(4, nf // 2))
    problem = GaitProblem(cfg)
    mesh = {ph.name: np.linspace(0, 1, ((ns0, nf0)[ph.count]) + 1) for ph in problem.phases}
    rounds, meshes, history, sol = [], [], [], None
    how = "initial"
    converged, message = False, ""
    for r in range(max_rounds + 1):        # the last: only the halving check of figures settled on the last mesh
        t0 = time.perf_counter()
        sol = Solver(config, mesh=mesh).solve(progress=progress)
        wall = time.perf_counter() - t0
        solved = stride.written_in(problem, sol.raw)      # an optimal stride: at its solved S and T
        err = interval_errors(solved, sol.raw)
        figs = figures(sol)
        bound = at_bound(solved, sol)
        n_int = sum(len(m) - 1 for m in mesh.values())
        history.append((n_int, how, figs, bound))
        worst = max(float(np.max(e)) for e in err.values())
        rounds.append(MappingProxyType({"intervals": {k: len(m) - 1 for k, m in mesh.items()}, "refinement": how,
                                        "status": sol.status, "verified": sol.verified,
                                        "iterations": sol.iterations, "wall_s": wall, "max_error": worst,
                                        "figures": {k: v[0] for k, v in figs.items()},
                                        "at_bound": dict(bound)}))
        meshes.append(mesh)
        if log:
            log(f"mesh {r + 1} ({how}): {n_int} intervals, {sol.status}, {sol.iterations} iterations, "
                f"{wall:.1f} s, largest interval error {worst:.2g} of the tolerance"
                + (f"; at their bound: {', '.join(bound)}" if bound else ""))
        if not sol.success:
            message = f"the solve on mesh {r + 1} ended {sol.status}"
            break
        settled = _settled(history, worst, rtol)
        if settled and how == "halved":
            converged = True
            message = (f"converged: every figure changed by less than {rtol:.0%} when every interval was halved"
                       + (f" ({len(bound)} at their bound)" if bound else ""))
            break
        # settled: check by halving; a halving that moved them: halve again (the systematic sequence)
        if settled or (how == "halved" and worst <= 1.0):
            new, nxt = halve_mesh(mesh), "halved"
        else:
            new, nxt = refine_mesh(mesh, err, target), "error-driven"
        if sum(len(m) - 1 for m in new.values()) > max_intervals:
            message = (f"not converged: stopped at {n_int} intervals, the next mesh ({nxt}) would exceed "
                       f"max_intervals = {max_intervals}")
            break
        if r >= max_rounds - 1 and not (settled and r == max_rounds - 1):
            message = f"not converged within {r + 1} meshes" + (
                " (the halving check moved the figures)" if r == max_rounds else "")
            break
        mesh, how = new, nxt
    changes = _estimate(history, rtol) if history else {}
    result = Adaptive(sol, tuple(rounds), MappingProxyType(changes), converged, rtol, message, tuple(meshes))
    if sol is not None:
        from .results.solution import _freeze
        result = dataclasses.replace(result, solution=dataclasses.replace(
            sol, mesh_convergence=_freeze(result.as_dict())))
    return result


def format_figures(adaptive: Adaptive) -> str:
    """The figures with their mesh uncertainty, one per line; a figure at its bound as such."""
    note = "" if adaptive.converged else "; the ± are estimates from meshes that had not converged"
    lines = [f"mesh convergence ({adaptive.message}{note}):"]
    for k, v in adaptive.figures.items():
        head = f"  {k:34s} {v['value']:12.4g} {v['unit']:8s}"
        if v.get("at_bound"):
            lines.append(f"{head} at its bound ({v['at_bound']}): no mesh uncertainty")
            continue
        unc = v["uncertainty"]
        rel = f"{v['relative']:.1%}" if math.isfinite(v["relative"]) else "n/a"
        lines.append(f"{head} ± {unc:.3g} (last change {rel}; {v['method']})")
    return "\n".join(lines) + "\n"
