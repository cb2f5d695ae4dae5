"""What each limit costs: IPOPT's multipliers against re-solves with the limit moved.

transcription/sensitivity.py turns the multipliers into dJ*/dL per limit; results/limits.py
picks the ones that bind for the Solution, solution.json, the CLI summary and the report."""
from __future__ import annotations

import dataclasses
import html
import io
import json

import casadi as cs
import numpy as np
import pytest

import gaitopt
from gaitopt import config as C
from gaitopt.cli import print_summary
from gaitopt.problem.gait import GaitProblem
from gaitopt.results.io import json_text
from gaitopt.results.limits import binding_limits, summary_lines, text
from gaitopt.results.schema import check_solution
from gaitopt.results.solution import solution_dict
from gaitopt.transcription.collocation import build
from gaitopt.transcription.sensitivity import limits
from gaitopt.views import report

R = dataclasses.replace


def _nested(path: str, value) -> dict:
    out = value
    for key in reversed(path.split(".")):
        out = {key: out}
    return out


# ------------------------------------------------------------------ where each limit enters the NLP

# A joint's torque-rate limit comes from its actuator type, else its drive, else
# constraints.max_torque_rate (actuation.torque_rate_limits): two joint types, so two
# configurations for the three sources.  "type, drive": the hip's own 4000 N m/s, the knee's
# drive's (the built-in drive's 3000 N m/s); "drive, common": the hip's drive's, the knee on a
# drive without a rate (the placeholder Drive()) and the common 5000 N m/s.
RATE_SOURCES = {
    "type, drive": ({"robot": {"hip": {"torque_rate_limit": 4000.0}}},
                    {"robot.hip.torque_rate_limit", "robot.drives.knee.torque_rate_limit"}),
    "drive, common": ({"constraints": {"max_torque_rate": 5000.0},
                       "robot": {"drives": {"unrated": {}}, "knee": {"drive": "unrated"}}},
                      {"robot.drives.hip.torque_rate_limit", "constraints.max_torque_rate"}),
}


# The built-in torque limits (400 N m) equal the built-in drive's peak torque k_t G i_peak, and
# the NLP holds the drive's current rows only where the peak torque is below the torque limit
# (actuation.drive_limit_list): moved up from the tie, the torque limit would add rows, not move
# bounds.  300 N m keeps the torque limits the only bound on |τ| on both sides.
TORQUE = 300.0


def _every_limit_on(sources: str) -> C.Config:
    """Every limit kind in the NLP: the default's, with the torque-rate limits from ``sources``."""
    cfg = C.Config()
    cfg = R(cfg, solver=R(cfg.solver, intervals_stance=6, intervals_flight=4, jit=False))
    cfg = C.with_settings(cfg, {"robot": {"hip": {"torque_limit": TORQUE}, "knee": {"torque_limit": TORQUE}}})
    return C.with_settings(cfg, RATE_SOURCES[sources][0])


def _dense(tr, lim):
    """The limit's parts as dense ∂/∂L vectors: lbx, ubx, lbg, ubg, g."""
    out = {k: np.zeros(tr.layout.size) for k in ("lbx", "ubx")}
    out.update({k: np.zeros(tr.cons.size) for k in ("lbg", "ubg", "g")})
    for part in lim.parts:
        side = "x" if part.on == "x" else "g"
        np.add.at(out["lb" + side], part.index, part.d_lb)
        np.add.at(out["ub" + side], part.index, part.d_ub)
        if part.d_expr is not None:
            np.add.at(out["g"], part.index, part.d_expr)
    return out


def _difference(a, b, step):
    """(b − a)/step where both are finite, 0 where both are the same infinity."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    same = a == b
    out = np.zeros_like(a)
    out[~same] = (b[~same] - a[~same]) / step
    return out


@pytest.mark.parametrize("sources", list(RATE_SOURCES))
def test_every_limit_enters_the_nlp_where_its_derivative_says(sources):
    """For every limit: a transcription built with it moved has bounds, rows and objective that
    differ from the nominal one's exactly as the parts say (at a point off the guess, with α
    inside its bounds), and nowhere else."""
    cfg = _every_limit_on(sources)
    problem = GaitProblem(cfg)
    tr = build(problem)
    p = tr.parameter_values(problem)
    rng = np.random.default_rng(1)
    x = tr.layout.guess * (1 + 0.01 * rng.standard_normal(tr.layout.size))
    fg = cs.Function("fg", [tr.x, tr.p], [tr.objective, tr.g])
    f0, g0 = (np.array(v).ravel() for v in fg(x, p))
    found = limits(problem, tr, x, p)
    names = {lim.limit for lim in found}
    for kind in ("torque_limit", "speed_limit", "lower", "upper"):
        assert {f"robot.hip.{kind}", f"robot.knee.{kind}"} <= names
    assert {"gait.alpha_min", "gait.alpha_max", "constraints.pitch_min", "constraints.pitch_max",
            "constraints.touchdown_forward_speed", "constraints.touchdown_down_speed",
            "constraints.max_normal_force_rate", "constraints.mu", "constraints.swing_height"} <= names
    rates = {n for n in names if n.endswith("torque_rate_limit") or n == "constraints.max_torque_rate"}
    assert rates == RATE_SOURCES[sources][1]
    for lim in found:
        step = 1e-3 * (abs(lim.value) or 1.0)
        moved = GaitProblem(C.with_settings(cfg, _nested(lim.limit, lim.value + step)))
        other = build(moved)
        q = other.parameter_values(moved)
        f1, g1 = (np.array(v).ravel() for v in cs.Function("fg", [other.x, other.p],
                                                           [other.objective, other.g])(x, q))
        want = {"lbx": _difference(tr.layout.lb, other.layout.lb, step),
                "ubx": _difference(tr.layout.ub, other.layout.ub, step),
                "lbg": _difference(tr.cons.lb, other.cons.lb, step),
                "ubg": _difference(tr.cons.ub, other.cons.ub, step),
                "g": (g1 - g0) / step}
        got = _dense(tr, lim)
        for key, w in want.items():
            np.testing.assert_allclose(got[key], w, rtol=1e-5, atol=1e-6 * max(1.0, np.abs(w).max()),
                                       err_msg=f"{lim.limit}: {key}")
        assert lim.d_f == pytest.approx((f1 - f0) / step, rel=1e-5, abs=1e-9), lim.limit


def test_the_gear_ratios_bounds_are_limits_where_the_ratio_is_a_design_variable():
    """design.optimize = gear_ratio: each drive's gear_ratio_min and gear_ratio_max (set, or the
    G/4 and 4 G they default to) bound the design variable, as the parts say."""
    cfg = C.with_settings(_every_limit_on("type, drive"), {"design": {"optimize": ["gear_ratio"]},
                                                           "robot": {"drives": {"knee": {"gear_ratio_max": 120.0}}}})
    problem = GaitProblem(cfg)
    tr = build(problem)
    p = tr.parameter_values(problem)
    found = {lim.limit: lim for lim in limits(problem, tr, tr.layout.guess, p)}
    gear = {k: v for k, v in found.items() if ".gear_ratio_" in k}
    assert set(gear) == {f"robot.drives.{d}.gear_ratio_{m}" for d in ("hip", "knee") for m in ("min", "max")}
    assert gear["robot.drives.knee.gear_ratio_max"].value == 120.0
    assert gear["robot.drives.hip.gear_ratio_max"].value == pytest.approx(200.0)          # 4 x 50
    for lim in gear.values():
        step = 1e-3 * lim.value
        moved = GaitProblem(C.with_settings(cfg, _nested(lim.limit, lim.value + step)))
        other = build(moved)
        got = _dense(tr, lim)
        for key in ("lbx", "ubx"):
            want = _difference(getattr(tr.layout, key[:2]), getattr(other.layout, key[:2]), step)
            np.testing.assert_allclose(got[key], want, rtol=1e-6, atol=1e-9, err_msg=f"{lim.limit}: {key}")
        assert np.count_nonzero(got["lbx"]) + np.count_nonzero(got["ubx"]) == 1


# ------------------------------------------------------------------ multipliers against re-solves

# The default problem on a coarse mesh.  Its built-in drives' torque-rate limits (3000 N m/s)
# bind; its torque limits (400 N m) do not (peaks 150 N m at the hips, 117 N m at the knees
# here): a knee torque limit of 100 N m makes that one bind (the peak current's 400 N m stays
# above it, so the torque limit alone bounds |τ|).
KNEE = 100.0


@pytest.fixture(scope="module")
def solver():
    cfg = C.Config()
    cfg = R(cfg, solver=R(cfg.solver, intervals_stance=30, intervals_flight=6))
    return gaitopt.Solver(C.with_settings(cfg, {"robot": {"knee": {"torque_limit": KNEE}}}))


@pytest.fixture(scope="module")
def nominal(solver):
    sol = solver.solve()
    assert sol.ok, (sol.status, sol.failed_checks)
    return sol


@pytest.fixture(scope="module")
def restarted(solver, nominal):
    """The optimum that a new Solver of the same config finds from ``nominal``'s primal values
    alone (a new Solver has not its multipliers): where the re-solves of a changed NLP start.
    It may be a neighbouring local optimum (measured: 0.03 W above ``nominal``'s, its rate
    limits' sensitivities 5–8 % apart), so their differences are compared with its own
    multipliers; started from its own primal values a new Solver finds it again."""
    sol = gaitopt.Solver(solver.problem.config).solve(guess=nominal)
    assert sol.ok, (sol.status, sol.failed_checks)
    again = gaitopt.Solver(solver.problem.config).solve(guess=sol)
    assert again.objective == pytest.approx(sol.objective, rel=1e-9, abs=1e-9)
    return sol


def _record(sol, limit):
    return next(r for r in sol.binding_limits if r["limit"] == limit)


@pytest.mark.parametrize("limit", ["robot.knee.torque_limit", "gait.alpha_max", "constraints.pitch_max"])
def test_the_sensitivity_of_a_binding_limit_is_the_objectives_change_in_re_solves(solver, nominal, limit):
    """A central difference of two warm re-solves, the limit ± 1 %, within 5 % (measured: 1e-6
    for the knee torque, 2 % for α_max, 1 % for the pitch: the same optimum, moved)."""
    rec = _record(nominal, limit)
    value = rec["value"]
    ends = []
    for sign in (1, -1):
        sol = solver.solve(settings=_nested(limit, value * (1 + sign * 0.01)), guess=nominal)
        assert sol.success, (limit, sign, sol.status)
        ends.append(sol.objective)
    fd = (ends[0] - ends[1]) / (0.02 * value)
    assert rec["sensitivity"] < 0        # each is an upper limit: raising it saves
    assert rec["sensitivity"] == pytest.approx(fd, rel=0.05)


@pytest.mark.parametrize("limit", ["robot.drives.knee.torque_rate_limit", "robot.drives.hip.torque_rate_limit"])
def test_the_sensitivity_of_a_binding_rate_limit_is_the_objectives_change_in_re_solves(solver, restarted, limit):
    """The torque-rate limit r sits in rows' expressions ((Δτ − r h)/scale ≤ 0), which a built
    Solver keeps: each end is a new Solver's solve from ``restarted``'s primal values, the limit
    ± 0.3 %, against ``restarted``'s multipliers, within 5 % (measured: 1e-7 for the knees' drive,
    3e-5 for the hips'; at ± 1 % one hip re-solve fell onto a neighbouring optimum)."""
    rec = _record(restarted, limit)
    value, rel = rec["value"], 0.003
    assert value == C.BUILTIN_DRIVE.torque_rate_limit and rec["unit"] == "N m/s"
    ends = []
    for sign in (1, -1):
        cfg = C.with_settings(solver.problem.config, _nested(limit, value * (1 + sign * rel)))
        sol = gaitopt.Solver(cfg).solve(guess=restarted)
        assert sol.success, (limit, sign, sol.status)
        ends.append(sol.objective)
    fd = (ends[0] - ends[1]) / (2 * rel * value)
    assert rec["sensitivity"] < 0        # an upper limit: raising it saves
    assert rec["sensitivity"] == pytest.approx(fd, rel=0.05)


def test_the_binding_limits_are_in_the_solution_the_file_the_summary(nominal):
    names = [r["limit"] for r in nominal.binding_limits]
    assert {"robot.knee.torque_limit", "robot.drives.hip.torque_rate_limit", "robot.drives.knee.torque_rate_limit",
            "gait.alpha_max"} <= set(names)
    assert "robot.knee.speed_limit" not in names         # 8 rad/s of 25: not active
    assert "robot.hip.torque_limit" not in names         # 150 N m of 400: not active
    knee = _record(nominal, "robot.knee.torque_limit")
    assert knee["unit"] == "N m" and knee["value"] == KNEE
    assert knee["text"].startswith(f"robot.knee.torque_limit = 100 N m: 1 N m more saves {-knee['sensitivity']:.3g} W")
    assert set(knee["joints"]) <= {"left_knee", "right_knee"}
    d = json.loads(json_text(solution_dict(nominal)))
    check_solution(d, "solution.json")
    assert [r["limit"] for r in d["binding_limits"]] == names
    out = io.StringIO()
    print_summary(nominal, out)
    lines = out.getvalue().splitlines()
    head = lines.index("limits that bind (the objective's change, from IPOPT's multipliers):")
    assert lines[head - 1].startswith("total consumption power")   # right after the actuator table
    assert f"  {knee['text']}" in lines[head + 1:head + 1 + len(names)]
    table = report.limits_table(d)                      # the HTML report's section
    assert table.startswith('<table id="limits">') and table.count("<tr>") == 1 + len(names)
    assert html.escape(knee["text"]) in table
    assert report.limits_table(dict(d, binding_limits=[])) == "<p>No limit binds.</p>"
    assert report.limits_table({k: v for k, v in d.items() if k != "binding_limits"}) == ""


# ------------------------------------------------------------------ choosing and wording

def test_only_limits_whose_1_percent_moves_the_objective_by_1e_4_bind():
    recs = [{"limit": "robot.knee.torque_limit", "value": 250.0, "unit": "N m", "sensitivity": -0.01,
             "joints": {"left_knee": -0.007, "right_knee": -0.003}},
            {"limit": "robot.knee.speed_limit", "value": 25.0, "unit": "rad/s", "sensitivity": -1e-9, "joints": {}},
            {"limit": "robot.knee.lower", "value": 0.0, "unit": "rad", "sensitivity": 5.0, "joints": {}},
            {"limit": "gait.alpha_max", "value": 0.9, "unit": "", "sensitivity": -400.0, "joints": {}}]
    out = binding_limits(recs, objective=160.0, cost_unit="W")
    assert [r["limit"] for r in out] == ["gait.alpha_max", "robot.knee.lower", "robot.knee.torque_limit"]
    assert out[2]["text"] == "robot.knee.torque_limit = 250 N m: 1 N m more saves 0.01 W (at left_knee, right_knee)"
    assert out[1]["text"] == "robot.knee.lower = 0 rad: 0.01 rad less saves 0.05 W"   # a lower limit: lower it
    assert out[0]["text"] == "gait.alpha_max = 0.9: 0.01 more saves 4 W"
    assert binding_limits(recs[1:2], 160.0, "W") == ()
    assert binding_limits(None, 160.0, "W") is None
    assert summary_lines(()) == ["limits that bind: none"]
    assert summary_lines(None) == ["limits that bind: not known (no multipliers from this solve)"]
    assert text(recs[0], "W").startswith("robot.knee.torque_limit = 250 N m: 1 N m more saves 0.01 W")


@pytest.mark.slow
def test_the_sensitivity_of_a_binding_gear_ratio_bound_is_the_objectives_change_in_re_solves():
    """Battery cost with the gear ratios optimised: the hip's ratio stops at its upper bound
    (4 x 50); its multiplier against a central difference of two re-solves at 199 and 201
    (measured: -0.01109 against -0.01112 W per unit of ratio)."""
    cfg = C.with_settings(C.Config(), {"cost": {"name": "battery"}, "design": {"optimize": ["gear_ratio"]},
                                       "solver": {"intervals_stance": 30, "intervals_flight": 6}})
    solver = gaitopt.Solver(cfg)
    nominal = solver.solve()
    assert nominal.success and nominal.raw["design"]["gear_ratio"]["hip"] == pytest.approx(200.0)
    (lim,) = [b for b in nominal.binding_limits if b["limit"] == "robot.drives.hip.gear_ratio_max"]
    f = {}
    for v in (199.0, 201.0):
        sol = solver.solve(guess=nominal, settings={"robot": {"drives": {"hip": {"gear_ratio_max": v}}}})
        assert sol.success
        f[v] = sol.objective
    assert lim["sensitivity"] == pytest.approx((f[201.0] - f[199.0]) / 2, rel=0.05)
