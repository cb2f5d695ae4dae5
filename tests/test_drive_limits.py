"""The drives' voltage envelope and peak current as rows of the NLP (transcription/actuation.py)
and as verified figures (results/feasibility.py, results/checks.py).

Solves on the coarse mesh (30 + 6 intervals, about 2 s each)."""
from __future__ import annotations

import math
from dataclasses import replace

import casadi as cs
import numpy as np
import pytest

import gaitopt
from gaitopt import config as C
from gaitopt.errors import ConfigError
from gaitopt.problem.gait import GaitProblem
from gaitopt.results.checks import check_rows
from gaitopt.transcription import actuation
from gaitopt.transcription.adjoint import check_options
from gaitopt.transcription.collocation import build
from gaitopt.transcription.sampling import _cubic

COARSE = {"intervals_stance": 30, "intervals_flight": 6}
# the ideal knee drive reaches 42 V in the coarse optimum: 30 V binds, and costs 1.8 %
KNEE_VOLTAGE = 30.0
OPEN_LOOP = {"reintegration_position_defect", "reintegration_velocity_defect"}


def _config(drive: dict | None = None, **constraints) -> dict:
    """Ideal drives (the placeholder Drive(): no voltage, current or rate limit, no rotor inertia) at
    the hips, and at the knees unless ``drive`` is given: the limits are the knee drive's alone.
    The feet's clearance at the points only: on this coarse mesh the swing foot's margin breaks a
    control point between them (by 64 µm), and the rows that hold it there (screened too, api.py:
    _screened; tests/test_clearance_between_points.py) would be added to every solve here."""
    drives = {"ideal": {}} if drive is None else {"ideal": {}, "d": drive}
    robot = {"drives": drives, "hip": {"drive": "ideal"}, "knee": {"drive": "ideal" if drive is None else "d"}}
    return {"solver": dict(COARSE), "constraints": {"clearance_between_points": False, **constraints},
            "robot": robot}


@pytest.fixture(scope="module")
def free():
    return gaitopt.solve(_config())


@pytest.fixture(scope="module")
def limited():
    return gaitopt.solve(_config({"voltage": KNEE_VOLTAGE}))


# ------------------------------------------------------------------ the envelope's lines

DRIVE = C.Drive(torque_constant=0.08, resistance=0.6, gear_ratio=40.0, voltage=48.0, peak_current=20.0,
                coulomb_friction=1.5, viscous_friction=0.2)


@pytest.mark.parametrize("omega, tau", [(0.0, 10.0), (20.0, -50.0), (-5.0, 80.0)])
def test_envelope_is_the_motor_equation(omega, tau):
    """V = R i + k_e ω_m with ω_m = G ω, i = (τ + c tanh(ω/ω_c) + b ω)/(k_t G), k_e = k_t."""
    d = DRIVE
    i = (tau + d.coulomb_friction * math.tanh(omega / C.FRICTION_SPEED) + d.viscous_friction * omega) / (
        d.torque_constant * d.gear_ratio)
    v = d.resistance * i + d.torque_constant * (d.gear_ratio * omega)
    assert actuation.drive_current(d, tau, omega) == pytest.approx(i, rel=1e-14, abs=1e-14)
    assert actuation.terminal_voltage(d, tau, omega) == pytest.approx(v, rel=1e-14, abs=1e-14)
    assert actuation.drive_ratio(d, "voltage", tau, omega) == pytest.approx(v / d.voltage, rel=1e-14, abs=1e-14)
    assert actuation.drive_ratio(d, "current", tau, omega) == pytest.approx(i / d.peak_current, rel=1e-14, abs=1e-14)
    # the NLP's rows are the same function of casadi expressions
    t, w = cs.MX.sym("t"), cs.MX.sym("w")
    f = cs.Function("v", [t, w], [actuation.terminal_voltage(d, t, w)])
    assert float(f(tau, omega)) == pytest.approx(v, rel=1e-14, abs=1e-12)


def test_bezier_points_are_the_verification_interpolants():
    """The rows' control points describe the curves the verification samples: the linear torque
    and the Hermite–Simpson cubic speed (sampling._cubic) of an interval."""
    rng = np.random.default_rng(3)
    w0, a0, am, a1, u0, u1 = rng.standard_normal(6)
    h = 0.013
    w1 = w0 + h / 6 * (a0 + 4 * am + a1)            # the hs_step row
    taus, oms = actuation.bezier_points(u0, u1, w0, w1, a0, a1, h)
    s = np.linspace(0, 1, 25)
    bern = np.array([(1 - s) ** 3, 3 * s * (1 - s) ** 2, 3 * s ** 2 * (1 - s), s ** 3])
    sampled = _cubic(np.array([w0]), np.array([a0]), np.array([am]), np.array([a1]), s, [h])[0]
    assert np.allclose(np.array(oms) @ bern, sampled, atol=1e-13)
    assert np.allclose(np.array(taus) @ bern, u0 + (u1 - u0) * s, atol=1e-13)


def test_allowance_only_with_coulomb_friction():
    d = DRIVE
    assert actuation.coulomb_allowance(d, "voltage") == pytest.approx(
        2 * d.resistance * d.coulomb_friction / (d.torque_constant * d.gear_ratio * d.voltage))
    assert actuation.coulomb_allowance(d, "current") == pytest.approx(2 * d.coulomb_friction / d.peak_torque)
    plain = replace(d, coulomb_friction=0.0)
    assert actuation.coulomb_allowance(plain, "voltage") == actuation.coulomb_allowance(plain, "current") == 0.0


def test_which_limits_become_rows():
    pb = GaitProblem(C.from_dict(_config({"voltage": 30.0, "peak_current": 100.0})))
    # knees: 0.1 N m/A x 50 x 100 A = 500 N m above their 400 N m torque limit, no friction: no row
    assert actuation.drive_limit_list(pb) == [(1, "voltage"), (3, "voltage")]
    pb = GaitProblem(C.from_dict(_config({"peak_current": 30.0})))
    assert actuation.drive_limit_list(pb) == [(1, "current"), (3, "current")]
    pb = GaitProblem(C.from_dict(_config({"voltage": 30.0}, drive_limits=False)))
    assert actuation.drive_limit_list(pb) == []
    assert actuation.drive_limit_list(GaitProblem(C.from_dict(_config()))) == []      # ideal drives
    # the built-in robot's drives (config.BUILTIN_DRIVE) set 96 V at every joint; their peak current,
    # 0.1 N m/A x 50 x 100 A = 500 N m, above the 400 N m torque limit, without friction: voltage rows alone
    assert actuation.drive_limit_list(GaitProblem(C.Config())) == [(i, "voltage") for i in range(4)]


def test_defaults_on_paper_preset_off():
    assert C.Config().constraints.drive_limits
    assert not C.preset("paper").constraints.drive_limits


def test_adjoint_refuses_drive_limits():
    cfg = C.preset("paper")
    robot = replace(cfg.robot, drives={"d": C.Drive(voltage=30.0)}, knee=replace(cfg.robot.knee, drive="d"))
    cfg = replace(cfg, robot=robot, solver=replace(cfg.solver, name="adjoint-cg"))
    check_options(GaitProblem(cfg))                   # the paper preset: drive_limits off
    with pytest.raises(ConfigError) as e:
        check_options(GaitProblem(replace(cfg, constraints=replace(cfg.constraints, drive_limits=True))))
    assert e.value.field == "constraints.drive_limits"
    assert "constraints.drive_limits = false" in str(e.value)


# ------------------------------------------------------------------ solves

def test_binding_voltage(free, limited):
    """30 V on the knees: the envelope binds, holds on the dense samples and costs power."""
    assert limited.success and set(limited.failed_checks) <= OPEN_LOOP, limited.failed_checks
    v = limited.verification["max_voltage_ratio"]
    assert 0.98 <= v <= 1 + 1e-6
    rows = {r["figure"]: r for r in check_rows(limited.config, limited.verification)}
    assert rows["max_voltage_ratio"]["ok"] is True and rows["max_voltage_ratio"]["tolerance"]
    # measured: 163.87 W against 160.99 W
    assert limited.costs["electrical"] > free.costs["electrical"] * 1.005
    assert "max_voltage_ratio" not in free.verification        # no drive sets a voltage


def test_rows_absent_with_drive_limits_off(free):
    """drive_limits = false: the same NLP as without a voltage (the same optimum), and the
    voltage reported but not checked."""
    with_v = GaitProblem(C.from_dict(_config({"voltage": KNEE_VOLTAGE}, drive_limits=False)))
    without = GaitProblem(C.from_dict(_config()))
    a, b = build(with_v), build(without)
    assert a.cons.groups == b.cons.groups
    assert not any("drive" in name for name, _, _ in a.cons.groups)
    assert any("drive_voltage" in name for name, _, _ in
               build(GaitProblem(C.from_dict(_config({"voltage": KNEE_VOLTAGE})))).cons.groups)
    sol = gaitopt.solve(_config({"voltage": KNEE_VOLTAGE}, drive_limits=False))
    assert sol.success
    assert sol.objective == pytest.approx(free.objective, rel=1e-10)
    assert sol.verification["max_voltage_ratio"] > 1.2          # 42 V of 30 V
    row = next(r for r in check_rows(sol.config, sol.verification) if r["figure"] == "max_voltage_ratio")
    assert row["ok"] is None and row["tolerance"] == ""


def test_friction_peak_and_continuous_current():
    """A drive with Coulomb and viscous friction, a supply, a peak and a continuous current: both
    limits within their tolerances, the stride's RMS current reported per joint, unchecked."""
    drive = {"voltage": 30.0, "peak_current": 30.0, "continuous_current": 20.0, "coulomb_friction": 2.0,
             "viscous_friction": 0.5}
    sol = gaitopt.solve(_config(drive))
    assert sol.success and set(sol.failed_checks) <= OPEN_LOOP, sol.failed_checks
    fig = sol.verification
    d = C.Drive(**drive)
    assert fig["max_voltage_ratio"] <= 1 + 1e-6 + actuation.coulomb_allowance(d, "voltage")
    assert 0.98 <= fig["max_current_ratio"] <= 1 + 1e-6 + actuation.coulomb_allowance(d, "current")
    rows = {r["figure"]: r for r in check_rows(sol.config, fig)}
    for key in ("max_voltage_ratio", "max_current_ratio"):
        assert rows[key]["ok"] is True, key
    # over a stride the left and right knees run the same course
    left, right = fig["rms_current_ratio_left_knee"], fig["rms_current_ratio_right_knee"]
    assert left == pytest.approx(right, rel=1e-6) and 0 < left < 1
    assert rows["rms_current_ratio_left_knee"]["ok"] is None
    assert "left_knee" in rows["rms_current_ratio_left_knee"]["label"]
    assert "rms_current_ratio_left_hip" not in fig
    # the figure is what its name says: √(mean i² over both steps) / 20 A, from the raw knots
    # and midpoints by Simpson's rule (the current is not a polynomial: agreement to 1 %)
    pb = GaitProblem(sol.config)
    Kj = pb.K[pb.nb:, pb.nb:]
    sq = 0.0
    for ph in pb.phases:
        r = sol.raw[ph.name]
        dur = pb.phase_duration(ph, sol.raw["alpha"])
        for K in (np.eye(4), Kj):
            i = actuation.drive_current(d, (K @ r["tau"])[1], (K @ r["v"][pb.nb:])[1])
            sq += dur * np.sum(_simpson(r["mesh"], i ** 2))
    assert np.sqrt(sq / (2 * sol.config.gait.step_period)) / 20.0 == pytest.approx(left, rel=1e-2)


def _simpson(mesh, y):
    """Σ over intervals of Δmesh_k (y_k + 4 y_m + y_{k+1})/6 (per interval)."""
    dm = np.diff(mesh)
    return dm * (y[0:-1:2] + 4 * y[1::2] + y[2::2]) / 6


# ------------------------------------------------------------------ screening (api.py: _screened)

def _screen_off(cfg: dict) -> dict:
    return {**cfg, "solver": {**cfg["solver"], "screen_drive_limits": False}}


def test_screen_checks_the_nlp_rows_themselves(limited):
    """drive_limit_excess, which decides whether a screened solution stands, is the largest
    |row| of the NLP's own drive rows at that solution (the rows' points, not a resampling)."""
    pb = GaitProblem(limited.config)
    tr = build(pb)
    nlp = tr.nlp()
    g = np.array(cs.Function("g", [nlp["x"], nlp["p"]], [nlp["g"]])(
        tr.pack(limited.raw, pb), tr.parameter_values(pb))).ravel()
    rows = np.concatenate([np.arange(a, b) for name, a, b in tr.cons.groups if ".drive_" in name])
    assert rows.size > 0
    excess = actuation.drive_limit_excess(pb, limited.raw, pb.config.gait.step_period)
    assert excess == pytest.approx(float(np.max(np.abs(g[rows]))), rel=1e-9)
    assert 0.98 <= excess <= 1 + 1e-6


def test_a_broken_screen_is_solved_with_the_rows(limited):
    """30 V on the knees breaks the screened optimum (42 V): the rows are added and solved from
    it, to the optimum a solve with the rows throughout reaches, and the counts add up."""
    assert "a drive limit broken" in limited.message and limited.success
    assert limited.iterations == sum(r["iterations"] + r["start_iterations"] for r in limited.starts)
    whole = gaitopt.solve(_screen_off(_config({"voltage": KNEE_VOLTAGE})))
    assert whole.success and "drive limit" not in whole.message
    assert limited.costs["electrical"] == pytest.approx(whole.costs["electrical"], rel=1e-4)


def test_an_inactive_screen_is_the_answer(free):
    """A 60 V knee supply, never reached (42 V): the screened solution stands, says so, and is
    a local optimum of the problem with the rows; the voltage verified within the supply.  A
    solve with the rows throughout takes another path, here to an optimum 0.06 % cheaper
    (160.99 W against 161.08 W): as close as two starts' optima."""
    cfg = _config({"voltage": 60.0})
    sol = gaitopt.solve(cfg)
    assert sol.success and "drive limits checked on the solution: inactive" in sol.message
    assert sol.objective == pytest.approx(free.objective, rel=1e-10)       # the NLP without the rows
    assert 0.6 < sol.verification["max_voltage_ratio"] < 0.8
    whole = gaitopt.solve(_screen_off(cfg))
    assert whole.success and whole.costs["electrical"] == pytest.approx(sol.costs["electrical"], rel=2e-3)


def test_a_solver_screens_too_and_adds_the_rows_where_one_breaks(limited):
    """gaitopt.Solver: the same screen (its NLP without the rows, checked after each solve); the
    30 V knee breaks it, the NLP with the rows is solved from there, and a warm start after it
    (multipliers of the other NLP left out) keeps the limit."""
    s = gaitopt.Solver(_config({"voltage": KNEE_VOLTAGE}))
    assert not any(".drive_" in name for name, _, _ in s.transcription.cons.groups)
    a = s.solve()
    assert a.success and "a drive limit broken" in a.message, a.message
    assert a.verification["max_voltage_ratio"] <= 1 + 1e-6
    assert a.costs["electrical"] == pytest.approx(limited.costs["electrical"], rel=1e-3)
    b = s.solve(step_length=0.52)
    assert b.success and b.verification["max_voltage_ratio"] <= 1 + 1e-6, b.message
    free = gaitopt.Solver(_config({"voltage": 60.0})).solve()
    assert free.success and "drive limits checked on the solution: inactive" in free.message
