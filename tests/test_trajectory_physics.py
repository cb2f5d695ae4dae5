"""trajectory.csv obeys the physics, per Pinocchio (independent of gaitopt's dynamics).

At every row, Pinocchio's inverse dynamics of the written (q, v, a), minus
J_stanceᵀ f in stance rows (f = grf_x, grf_z; zero in flight), must be zero on
the base rows and τ on the joint rows:

    r = rnea(q, v, a) − J_stanceᵀ f − [0; τ]  ≈ 0.

*Collocation rows* (Hermite–Simpson knots and midpoints, where the solver
enforced the dynamics) are found from the CSV time grid and the interval
counts in solution.json.  There the only errors are the solver's constraint
violation and the CSV's 10 significant digits.  The bound used, per row and
per component, is

    2 · Σ_inputs |∂r/∂input| · ½·10^(e−9)   (first-order rounding bound, e = exponent of the value)
    + 2 · m·g · worst scaled NLP violation   (the dynamics rows are scaled by 1/(m g))
    + 1e-9,

with ∂r/∂q, ∂r/∂v, ∂r/∂a from Pinocchio's RNEA derivatives (and a central
difference for ∂(Jᵀf)/∂q).  In practice r stays below ~0.4 of this bound
(≤ ~2 µN·m against forces of ~2 kN); a 1e-4 relative change of one torque
column, a sign flip of grf_x or a 1e-3 change of a link mass in robot.urdf
fails it.

Pinocchio's model carries the reflected rotor inertia G² J_m of the solve's drives as its
``armature`` (read from the config in solution.json, pin_oracle.solution_armature); where there
is one, the same rows without it fail the bound.

*All rows* (between collocation points the values are the HS interpolants, so
the equations hold only approximately): the residual, converted to an
acceleration error δa (M δa = r, with the stance foot pinned in stance), must
satisfy δa · h ≤ 20 · verify_state_tol — the acceleration error that, held over
one interval h, would reach the verification's own per-interval velocity
tolerance (solver.verify_state_tol, ×20 for rad/s).
"""
from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from gaitopt.models.biped import JOINTS
from gaitopt.results.io import read_solution, read_trajectory

from pin_oracle import Oracle

BASE = ("x", "z", "pitch")
STANCE_FOOT, SWING_FOOT = "left_foot", "right_foot"


@pytest.fixture(scope="module")
def run(solved_dir):
    """The shared default solve (tests/conftest.py ``solved_dir``), read back."""
    d = solved_dir
    tr = read_trajectory(d / "trajectory.csv")
    js = read_solution(d / "solution.json")
    cfg = js["config"]
    # with the reflected rotor inertias of the solve's drives (read from its config) on M's diagonal
    oracle = Oracle.for_solution((d / "robot.urdf").read_text(), js)
    joints = list(js["joints"])
    assert joints == list(JOINTS)
    Q = np.array([tr[f"base_{b}"] for b in BASE] + [tr[f"q_{j}"] for j in joints]).T
    V = np.array([tr[f"v_base_{b}"] for b in BASE] + [tr[f"v_{j}"] for j in joints]).T
    A = np.array([tr[f"a_base_{b}"] for b in BASE] + [tr[f"a_{j}"] for j in joints]).T
    U = np.array([tr[f"tau_{j}"] for j in joints]).T
    F = np.array([tr["grf_x"], tr["grf_z"]]).T
    return dict(tr=tr, js=js, cfg=cfg, o=oracle, Q=Q, V=V, A=A, U=U, F=F, joints=joints,
                phase=tr["phase"], t=tr["t"], urdf=(d / "robot.urdf").read_text())


def _half_digit(x):
    """Half a unit in the 10th significant digit of each value (what %.10g loses)."""
    x = np.abs(np.asarray(x, float))
    out = np.zeros_like(x)
    nz = x > 0
    out[nz] = 0.5 * 10.0 ** (np.floor(np.log10(x[nz])) - 9)
    return out


def _residual(o, q, v, a, tau, f, stance: bool):
    r = o.rnea(q, v, a)
    if stance:
        r = r - o.foot_jac(q, STANCE_FOOT).T @ f
    r[3:] -= tau
    return r


def _rounding_bound(o, q, v, a, tau, f, stance: bool):
    dq, dv, da = pin.computeRNEADerivatives(o.model, o.data, o.to_pin(q), o.to_pin(v), o.to_pin(a))
    da = np.triu(da) + np.triu(da, 1).T
    dq, dv, da = (o.from_pin_mat(x) for x in (dq, dv, da))
    b = np.abs(dq) @ _half_digit(q) + np.abs(dv) @ _half_digit(v) + np.abs(da) @ _half_digit(a)
    b[3:] += _half_digit(tau)
    if stance:
        J = o.foot_jac(q, STANCE_FOOT)
        b += np.abs(J.T) @ _half_digit(f)
        eps = 1e-6
        G = np.array([(o.foot_jac(q + eps * e, STANCE_FOOT).T @ f - o.foot_jac(q - eps * e, STANCE_FOOT).T @ f)
                      / (2 * eps) for e in np.eye(len(q))]).T
        b += np.abs(G) @ _half_digit(q)
    return b


def _phases(run):
    """Per phase: (row indices, start time, duration, its knots' times from solution.json's mesh)."""
    js, ph = run["js"], run["phase"]
    return {p["name"]: (np.where(ph == p["name"])[0], p["start_s"], p["duration_s"],
                        p["start_s"] + np.asarray(p["mesh"], float) * p["duration_s"]) for p in js["phases"]}


def _collocation_rows(idx, t, t0, duration, knots):
    """Rows whose time is a knot or an interval midpoint of the phase, and which point each is."""
    points = np.empty(2 * len(knots) - 1)
    points[0::2], points[1::2] = knots, (knots[:-1] + knots[1:]) / 2
    nearest = np.abs(t[idx][:, None] - points[None, :]).argmin(axis=1)
    hit = np.abs(t[idx] - points[nearest]) < 1e-6 * duration / len(knots)
    return idx[hit], nearest[hit]


# --------------------------------------------------------------------------- layout
def test_rows_phases_and_time_grid(run):
    t, ph, js, cfg = run["t"], run["phase"], run["js"], run["cfg"]
    T, alpha = cfg["gait"]["step_period"], js["alpha"]
    assert len(t) >= 200
    assert set(ph) == {"stance", "flight"}
    st, fl = np.where(ph == "stance")[0], np.where(ph == "flight")[0]
    assert st.max() < fl.min(), "stance rows must come before flight rows"
    # both ends of each phase are rows (t written with 10 significant digits)
    assert t[st[0]] == 0.0
    assert t[st[-1]] == pytest.approx(alpha * T, abs=1e-9)
    assert t[fl[0]] == pytest.approx(alpha * T, abs=1e-9)
    assert t[fl[-1]] == pytest.approx(T, abs=1e-9)
    assert np.all(np.diff(t[st]) > 0) and np.all(np.diff(t[fl]) > 0)
    assert all(s == STANCE_FOOT for s in run["tr"]["stance_foot"][st])
    assert all(s == "" for s in run["tr"]["stance_foot"][fl])
    assert np.all(run["F"][fl] == 0.0)
    # every knot and midpoint of each phase is a row (the CSV samples ≥ 2 points per interval, even)
    for name, (idx, t0, dur, knots) in _phases(run).items():
        rows, half = _collocation_rows(idx, t, t0, dur, knots)
        assert sorted(half) == list(range(2 * len(knots) - 1)), f"{name}: knots/midpoints missing from the CSV"


def test_power_columns_are_tau_times_v(run):
    tr = run["tr"]
    for j in run["joints"]:
        p, tau, v = tr[f"power_{j}"], tr[f"tau_{j}"], tr[f"v_{j}"]
        tol = 2e-9 * np.abs(tau * v) + 1e-12
        assert np.all(np.abs(p - tau * v) <= tol), j


# --------------------------------------------------------------------------- equations of motion
def test_equations_of_motion_at_collocation_rows(run):
    o, Q, V, A, U, F, ph, t = (run[k] for k in ("o", "Q", "V", "A", "U", "F", "phase", "t"))
    js, cfg = run["js"], run["cfg"]
    mg = o.mass * cfg["robot"]["gravity"]
    solver_part = 2 * mg * float(js["worst_constraint"]["violation"])
    worst_ratio, worst_abs, count = 0.0, 0.0, 0
    for name, (idx, t0, dur, knots) in _phases(run).items():
        stance = name == "stance"
        rows, _ = _collocation_rows(idx, t, t0, dur, knots)
        for k in rows:
            args = (Q[k], V[k], A[k], U[k], F[k], stance)
            r = _residual(o, *args)
            bound = 2 * _rounding_bound(o, *args) + solver_part + 1e-9
            assert np.all(np.abs(r) <= bound), (
                f"{name} row {k} (t={t[k]}): |r| = {np.abs(r)} exceeds {bound}")
            worst_ratio = max(worst_ratio, float(np.max(np.abs(r) / bound)))
            worst_abs = max(worst_abs, float(np.max(np.abs(r))))
            count += 1
    assert count >= 2 * (cfg["solver"]["intervals_stance"] + cfg["solver"]["intervals_flight"])
    # the forces themselves are large: the check is at ~1e-9 relative
    assert np.abs(F).max() > mg and worst_abs < 1e-4
    # the drives' reflected inertia is in these dynamics: without Pinocchio's armature they fail
    if any(o.armature):
        bare = Oracle(run["urdf"], cfg["robot"]["gravity"])
        idx, t0, dur, knots = _phases(run)["flight"]
        rows, _ = _collocation_rows(idx, t, t0, dur, knots)
        assert any(np.any(np.abs(_residual(bare, Q[k], V[k], A[k], U[k], F[k], False))
                          > 2 * _rounding_bound(bare, Q[k], V[k], A[k], U[k], F[k], False) + solver_part + 1e-9)
                   for k in rows)


def test_equations_of_motion_at_all_rows(run):
    o, Q, V, A, U, F, ph, t = (run[k] for k in ("o", "Q", "V", "A", "U", "F", "phase", "t"))
    cfg = run["cfg"]
    limit_dv = 20 * cfg["solver"]["verify_state_tol"]
    for name, (idx, t0, dur, knots) in _phases(run).items():
        stance = name == "stance"
        for k in idx:
            # the length of the interval the row is in (the mesh may be graded)
            j = int(np.clip(np.searchsorted(knots, t[k], side="right") - 1, 0, len(knots) - 2))
            h = knots[j + 1] - knots[j]
            r = _residual(o, Q[k], V[k], A[k], U[k], F[k], stance)
            M = o.M(Q[k])
            if stance:
                J = o.foot_jac(Q[k], STANCE_FOOT)
                K = np.block([[M, -J.T], [J, np.zeros((2, 2))]])
                da = np.linalg.solve(K, np.concatenate([r, np.zeros(2)]))[:7]
            else:
                da = np.linalg.solve(M, r)
            assert np.max(np.abs(da)) * h <= limit_dv, (
                f"{name} row {k} (t={t[k]}): acceleration error {np.abs(da).max():.3g} over h={h:.3g}")


# --------------------------------------------------------------------------- contact geometry
def test_stance_foot_pinned_and_landing(run):
    o, Q, ph, js, cfg = run["o"], run["Q"], run["phase"], run["js"], run["cfg"]
    drift = float(js["verification"]["stance_foot_drift"])
    assert drift <= cfg["solver"]["verify_state_tol"]
    st = np.where(ph == "stance")[0]
    worst = max(float(np.max(np.abs(o.foot_pos(Q[k], STANCE_FOOT)))) for k in st)
    assert worst <= drift + 1e-8, f"stance foot leaves (0, 0) by {worst:.3g} (drift figure {drift:.3g})"
    S = cfg["gait"]["step_length"]
    np.testing.assert_allclose(o.foot_pos(Q[-1], SWING_FOOT), [S, 0.0], rtol=0, atol=1e-8)
    # the stance foot is on the ground at the start of flight, the swing foot never below it
    assert abs(o.foot_pos(Q[st[-1]], STANCE_FOOT)[1]) <= drift + 1e-8


def test_step_closes_through_pinocchio_impact(run):
    """Landing impact at the last row (eq. 50 with Pinocchio's M and J), the
    leg swap and the shift by −S give back the first row; the impact loss
    matches solution.json."""
    o, Q, V, js, cfg, joints = (run[k] for k in ("o", "Q", "V", "js", "cfg", "joints"))
    q, vm = Q[-1], V[-1]
    M, J = o.M(q), o.foot_jac(q, SWING_FOOT)
    Minv_JT = np.linalg.solve(M, J.T)
    vp = vm - Minv_JT @ np.linalg.solve(J @ Minv_JT, J @ vm)
    swap = [0, 1, 2] + [3 + joints.index(j.replace("left", "@").replace("right", "left").replace("@", "right"))
                        for j in joints]
    q_next = q[swap] - np.r_[cfg["gait"]["step_length"], np.zeros(6)]
    v_next = vp[swap]
    np.testing.assert_allclose(q_next, Q[0], rtol=0, atol=1e-8)
    np.testing.assert_allclose(v_next, V[0], rtol=0, atol=1e-7)
    T = cfg["gait"]["step_period"]
    loss = o.kinetic(q, vm) - o.kinetic(q, vp)
    assert loss / T == pytest.approx(js["verification"]["impact_loss_W"], rel=1e-6, abs=1e-8)
    _, P_m, _ = o.centroidal(q, vm)
    _, P_p, _ = o.centroidal(q, vp)
    assert P_p[1] - P_m[1] == pytest.approx(js["verification"]["landing_impulse_normal_Ns"], rel=1e-6)


# --------------------------------------------------------------------------- solution.json
def test_solution_json_verification_within_tolerances(run):
    """Every check of the table in results/checks.py is in solution.json with its verdict."""
    js = run["js"]
    assert js["status"] == "optimal" and js["success"] is True
    assert js["verified"] is True and js["failed_checks"] == []
    rows = {r["figure"]: r for r in js["checks"]}
    assert set(rows) == set(js["verification"])
    assert all(r["ok"] in (True, None) for r in rows.values())
    assert rows["energy_balance_residual_W"]["ok"] is True and rows["impact_loss_W"]["ok"] is None
    assert math.isfinite(js["costs"][js["cost"]["name"]]["value"])


def test_energy_balance_residual_is_recomputed_from_the_trajectory(run):
    """Not the same three figures again: the actuator work from the CSV's own
    power columns and the impact loss from Pinocchio's impact map close the
    energy balance to the reported residual (tolerance: quadrature)."""
    tr, js, cfg, t = run["tr"], run["js"], run["cfg"], run["t"]
    P = sum(tr[f"power_{j}"] for j in run["joints"])
    keep = np.concatenate([[True], np.diff(t) > 0])
    T = cfg["gait"]["step_period"]
    work = float(np.trapezoid(P[keep], t[keep])) / T
    loss = js["verification"]["impact_loss_W"]
    scale = float(np.mean(np.abs(P)))
    assert abs(work - loss) <= 0.01 * scale, (work, loss)


def test_csv_power_integrates_to_actuator_work(run):
    """The CSV's power columns, integrated over the step with Simpson's rule
    on the collocation rows (knot, midpoint, knot), give solution.json's mean
    actuator power (mechanical, τ·ω summed over joints)."""
    tr, t, js, cfg = run["tr"], run["t"], run["js"], run["cfg"]
    P = sum(tr[f"power_{j}"] for j in run["joints"])
    work = 0.0
    for name, (idx, t0, dur, knots) in _phases(run).items():
        rows, half = _collocation_rows(idx, t, t0, dur, knots)
        p = P[rows[np.argsort(half)]]
        h = np.diff(knots)
        work += float(np.sum(h / 6 * (p[0:-1:2] + 4 * p[1::2] + p[2::2])))
    T = cfg["gait"]["step_period"]
    expected = js["verification"]["actuator_work_W"]
    # Simpson on the collocation points vs gaitopt's trapezoid on 24 samples per interval: both
    # approximate the same integral of a piecewise quintic (quadratic τ × cubic ω); allow 0.5 %
    # of the positive-work scale (mean |power|) for the quadrature difference.
    scale = float(np.mean(np.abs(P)))
    assert abs(work / T - expected) <= 0.005 * scale, (work / T, expected, scale)
