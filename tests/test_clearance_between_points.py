"""A free foot's clearance between collocation points: the rows on the inner Bézier control points
of the margin's Hermite interpolant (transcription/clearance.py) hold the whole interpolant above
−SLACK, and the sampled height within the verification's tolerance, not only the points."""
from __future__ import annotations

from dataclasses import replace

import casadi as cs
import numpy as np
import pytest

import gaitopt
from gaitopt.config import Config
from gaitopt.problem.gait import GaitProblem, swing_profile
from gaitopt.results.checks import CLEARANCE_TOL
from gaitopt.results.verify import verify
from gaitopt.transcription import clearance
from gaitopt.transcription.collocation import build, default_mesh, point_fractions


def _walk():
    cfg = Config()
    return replace(cfg, gait=replace(cfg.gait, kind="walk"))


@pytest.fixture(scope="module")
def walk():
    return gaitopt.solve(_walk())


def test_the_walk_stays_above_its_profile_between_the_points(walk):
    """With rows at the points only the default walk dipped 64 µm below its swing profile between
    them (the verification then allowed 1 mm); the rows hold the sampled margin within the
    tolerance, and every inner control point at ≥ −SLACK."""
    assert walk.ok
    v = walk.verification
    assert v["min_swing_height_margin_m"] >= -CLEARANCE_TOL
    assert v["min_foot_clearance_m"] >= -CLEARANCE_TOL
    pb = GaitProblem(_walk())
    assert clearance.between_margin(pb, walk.raw) >= -clearance.SLACK - 1e-7


def test_the_rows_are_the_control_points_of_the_margin(walk):
    """The NLP's swing_clearance_between rows at the solved walk are the inner Bézier control points
    d_k ± h d'_k/3 that between_margin computes from the arrays (J_z v by casadi, the profile's
    slope at the knot's time), one row each."""
    pb = GaitProblem(_walk())
    raw = walk.raw
    tr = build(pb, mesh={ph.name: raw[ph.name]["mesh"] for ph in pb.phases})
    g = np.array(cs.Function("g", [tr.x, tr.p], [tr.g])(tr.pack(raw), tr.parameter_values())).ravel()
    rows = np.concatenate([g[a:b] for name, a, b in tr.cons.groups if name.endswith("clearance_between")])
    assert len(rows) == sum(len(clearance.plan(pb, tr.mesh, ip, f).knots) for ip, ph in enumerate(pb.phases)
                            for f in pb.schedule.free_contacts(ph, (pb.schedule.landing,) + tuple(pb.contacts)))
    assert np.isclose(rows.min(), clearance.between_margin(pb, raw), atol=1e-9)


def test_a_dip_between_the_points_breaks_the_rows(walk):
    """The solved walk with the swing foot's velocity at the knot where its margin is least turned
    to leave it downwards (-0.5 m/s more, q unchanged): the point rows still hold, the sampled
    foot dips below its profile between the points, and the control-point row there says so."""
    pb = GaitProblem(_walk())
    raw = {k: (dict(v) if hasattr(v, "keys") else v) for k, v in walk.raw.items()}
    d = raw["stance"]
    foot = pb.schedule.landing
    zr = clearance.height_rate(pb.dyn, foot)
    rows = clearance.plan(pb, {"stance": d["mesh"]}, 0, foot)
    t = pb.phase_start(pb.phases[0], raw["alpha"]) + point_fractions(d["mesh"]) * pb.phase_duration(
        pb.phases[0], raw["alpha"])
    z = np.array([float(zr(d["q"][:, j], d["v"][:, j])[0]) for j in range(len(t))])
    margin = z - pb.swing_height_profile(t, raw["alpha"])
    inner = [j for j in set(rows.knots) if 4 < j < len(t) - 6 and j % 2 == 0]
    k = min(inner, key=lambda j: margin[j])
    q = d["q"][:, k]
    sym = cs.SX.sym("q", pb.nq)
    J = np.array(cs.Function("J", [sym], [cs.jacobian(zr(sym, cs.SX.zeros(pb.nq))[0], sym)])(q)).ravel()
    v = np.array(d["v"], float)
    v[:, k] += -0.5 * J / (J @ J)
    d["v"] = v
    before = clearance.between_margin(pb, walk.raw)
    assert clearance.between_margin(pb, raw) < -clearance.SLACK - 5e-5 < before
    assert float(zr(q, v[:, k])[1]) == pytest.approx(float(zr(q, walk.raw["stance"]["v"][:, k])[1]) - 0.5)
    dipped = verify(pb, raw)["min_swing_height_margin_m"]
    assert dipped < -CLEARANCE_TOL < walk.verification["min_swing_height_margin_m"]


def test_on_the_ground_by_construction_no_row():
    """The run: the flight phase's lifted foot has no row on its lift-off interval (it leaves at
    rest), the landing foot none on its touchdown interval, every other interval four (two per
    half); the walk's foot released at touchdown none at its first control point (the
    release-speed row's)."""
    pb = GaitProblem(Config())
    mesh = default_mesh(pb)
    stance, flight = (len(mesh[ph.name]) - 1 for ph in pb.phases)
    land, lifted = pb.schedule.landing, pb.phases[0].contact
    r = clearance.plan(pb, mesh, 1, lifted)          # knots: collocation points, 2k the k-th knot
    assert len(r.knots) == 4 * (flight - 1) and r.knots.min() == 2 and np.all(r.knots[r.consts[1] < 0] >= 3)
    assert r.points[0] == 1                           # nor a point row at lift-off
    r = clearance.plan(pb, mesh, 1, land)
    assert len(r.knots) == 4 * (flight - 1) and r.knots.max() == 2 * flight - 2 and r.points[-1] == 2 * flight - 1
    r = clearance.plan(pb, mesh, 0, land)             # each half interval's two inner control points
    assert len(r.knots) == 4 * stance and np.array_equal(np.bincount(r.knots), [1] + [2] * (2 * stance - 1) + [1])
    walk = GaitProblem(_walk())
    r = clearance.plan(walk, default_mesh(walk), 0, walk.schedule.landing)
    assert r.knots[0] == 1 and r.consts[1, 0] < 0     # interval 0: not its first control point
    assert len(r.knots) == 4 * (len(default_mesh(walk)["stance"]) - 1) - 5


@pytest.mark.parametrize("from_rest", [False, True])
def test_the_profile_slope_is_the_profiles_derivative(from_rest):
    """The rows' profile slope against central differences of problem/gait.py's swing_profile."""
    s = np.linspace(0.0, 1.0, 41)
    e = 1e-6
    fd = (swing_profile(s + e, 0.05, from_rest) - swing_profile(s - e, 0.05, from_rest)) / (2 * e)
    value, slope = clearance.profile_and_slope(s, 0.05, from_rest)
    assert np.allclose(value, swing_profile(s, 0.05, from_rest)) and np.allclose(slope, fd, atol=1e-8)


def test_the_height_rate_is_the_heights_derivative():
    """ż = J_z v from the model's contact Jacobian against a central difference of z(q + e v)."""
    pb = GaitProblem(Config())
    rng = np.random.default_rng(0)
    zr = clearance.height_rate(pb.dyn, pb.schedule.landing)
    q, v, e = rng.uniform(-0.5, 0.5, pb.nq), rng.uniform(-1, 1, pb.nq), 1e-6
    fd = (np.array(zr(q + e * v, v)[0]) - np.array(zr(q - e * v, v)[0])) / (2 * e)
    assert np.allclose(np.array(zr(q, v)[1]), fd, atol=1e-7)


def test_the_hull_holds_the_interpolant():
    """The convex-hull argument the rows rest on: a cubic Hermite interpolant whose four Bézier
    control points are ≥ 0 is ≥ 0 on its whole interval (random cases)."""
    rng = np.random.default_rng(3)
    s = np.linspace(0.0, 1.0, 201)
    held = 0
    for _ in range(2000):
        d0, d1 = rng.uniform(0, 1e-3, 2)
        h = rng.uniform(1e-3, 2e-2)
        p0, p1 = rng.uniform(-0.5, 0.5, 2)
        b = np.array([d0, d0 + h * p0 / 3, d1 - h * p1 / 3, d1])
        curve = (b[0] * (1 - s) ** 3 + 3 * b[1] * s * (1 - s) ** 2 + 3 * b[2] * s ** 2 * (1 - s) + b[3] * s ** 3)
        hermite = (d0 * (2 * s**3 - 3 * s**2 + 1) + h * p0 * (s**3 - 2 * s**2 + s) + d1 * (3 * s**2 - 2 * s**3)
                   + h * p1 * (s**3 - s**2))
        assert np.allclose(curve, hermite, atol=1e-15)
        if b.min() >= 0:
            held += 1
            assert hermite.min() >= -1e-15
    assert held > 100


def test_the_default_run_keeps_its_screened_solve(default_solution):
    """The default run solved without the rows between the points (api.py: _screened) holds its
    clearance on every control point, so that solution is kept (81 iterations, as before the rows)."""
    sol = default_solution
    assert sol.ok
    assert "foot clearance between the points checked: held" in sol.message
    assert clearance.between_margin(GaitProblem(sol.config), sol.raw) >= -clearance.SLACK


def _coarse_run():
    cfg = Config()
    cfg = replace(cfg, solver=replace(cfg.solver, intervals_stance=30, intervals_flight=6))
    return gaitopt.config.with_settings(cfg, {"robot": {"knee": {"torque_limit": 100.0}}})


def test_a_screened_solve_that_dips_between_the_points_is_solved_again_with_the_rows():
    """The run on 30 + 6 intervals with a 100 N m knee limit: the screened solve's swing foot dips
    below a control point's −SLACK (measured −32 µm), so it is solved again with the rows from that
    solution, which hold; a Solver's next warm solve from it starts on the NLP with the rows."""
    solver = gaitopt.Solver(_coarse_run())
    sol = solver.solve()
    assert sol.ok, (sol.status, sol.failed_checks)
    assert "a foot's clearance broken between the points" in sol.message
    kept = next(r for r in sol.starts if r["kept"])           # its record: the re-solve's objective
    assert kept["objective"] == sol.objective
    assert sol.iterations == sum(r["iterations"] + r["start_iterations"] for r in sol.starts)
    pb = GaitProblem(sol.config)
    assert clearance.between_margin(pb, sol.raw) >= -clearance.SLACK - 1e-8
    pitch = sol.config.constraints.pitch_max
    again = solver.solve(settings={"constraints": {"pitch_max": pitch * 1.01}}, guess=sol)
    assert again.ok and again.message.startswith("warm on the NLP with the screened rows")
    assert clearance.between_margin(pb, again.raw) >= -clearance.SLACK - 1e-8


def test_without_the_rows_between_the_points_the_walk_dips_and_the_verification_allows_1_mm():
    """constraints.clearance_between_points = false: the rows at the points only (the NLP without
    the rows between them), the verification's allowance 1 mm, as before the rows."""
    from gaitopt.results.checks import POINTS_ONLY_CLEARANCE_TOL, failed_checks

    cfg = _walk()
    off = replace(cfg, constraints=replace(cfg.constraints, clearance_between_points=False))
    pb = GaitProblem(off)
    tr = build(pb)
    assert not [g for g, _, _ in tr.cons.groups if g.endswith("clearance_between")]
    assert clearance.between_margin(pb, {}) == np.inf
    fig = {"min_swing_height_margin_m": -6.4e-5}
    assert not failed_checks(off, fig) and failed_checks(cfg, fig) == ["min_swing_height_margin_m"]
    assert -POINTS_ONLY_CLEARANCE_TOL < -CLEARANCE_TOL


def test_a_pivoting_foots_lifted_point_has_rows_between_the_points():
    """Kelly's walker with toe-off: on its toe the lifted heel gets the inner control points of every
    half interval but the first interval's (the heel rises from the ground at rest); its point rows
    from the second point on (collocation.pivot_clearance_rows)."""
    from pathlib import Path

    from gaitopt.config import load

    path = Path(__file__).parent.parent / "examples" / "kelly_walker_toe_off.toml"
    pb = GaitProblem(load(path), path.parent)
    mesh = default_mesh(pb)
    ip = [ph.name for ph in pb.phases].index("toe")
    ph = pb.phases[ip]
    key = next(k for k in ph.keys if pb.dyn.lifted_row(k) is not None)
    N = len(mesh["toe"]) - 1
    r = clearance.pivot_plan(pb, mesh, ip, key)
    assert len(r.knots) == 4 * (N - 1) and r.knots.min() == 2 and r.points[0] == 1
    tr = build(pb, mesh=mesh)
    rows = [b - a for g, a, b in tr.cons.groups if g == "toe.pivot_clearance_between"]
    assert sum(rows) == len(r.knots)
