"""Hop and skip (docs/gaits.md, "Hop and skip"): a hop lands the foot it stood on (no leg swap); a
skip lands a foot within the step, with its own impact, impulse and foothold in the NLP, which the
verification recomputes from the solved state before it."""
from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pytest

import gaitopt
from gaitopt.cli import main
from gaitopt.config import Gait, from_dict
from gaitopt.errors import ConfigError
from gaitopt.problem.gait import GaitProblem
from gaitopt.problem.schedule import schedule_of
from gaitopt.results.verify import failed_checks, verify

FEET = ("left_foot", "right_foot")
EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def test_a_hop_lands_the_foot_it_stood_on_without_a_leg_swap():
    s = schedule_of(Gait(kind="hop"), FEET, (30, 10))
    assert [p.contacts for p in s.phases] == [("left_foot",), ()]
    assert s.landing == "left_foot" and not s.mirrors and s.swapped("right_foot") == "right_foot"
    assert s.phases[1].intervals == 30           # its flight is as long as its stance: intervals_stance
    problem = GaitProblem(from_dict({"gait": {"kind": "hop"}}))
    assert np.array_equal(problem.K, np.eye(problem.nq))
    run = GaitProblem(from_dict({}))
    assert not np.array_equal(run.K, np.eye(run.nq))      # a run swaps the legs


def test_the_built_in_skip_steps_then_hops_on_one_foot():
    s = schedule_of(Gait(kind="skip", alpha_min=0.3, alpha_max=0.8), FEET, (30, 10))
    assert [(p.name, p.contacts) for p in s.phases] == [
        ("stance", ("left_foot",)), ("hop_flight", ()), ("hop", ("left_foot",)), ("flight", ())]
    assert s.mirrors and s.landing == "right_foot" and s.alpha_bounds == (0.3, 0.8)
    for alpha in (0.3, 0.55, 0.8):
        shares = [p.fraction(alpha) for p in s.phases]
        assert shares == pytest.approx([alpha / 2, (1 - alpha) / 2] * 2) and sum(shares) == pytest.approx(1)
    assert s.touchdown_transitions() == (1,) and s.touchdowns_after(1) == ("left_foot",)
    assert s.touchdowns_after(0) == () and s.touchdowns_after(3) == ()


@pytest.mark.parametrize("cfg, key, words", [
    ({"gait": {"kind": "hop"}, "robot": {"base": "floating"}}, "gait.kind", "a hop is planar"),
    ({"gait": {"kind": "skip"}, "robot": {"base": "floating"}}, "gait.kind", "within the step is planar"),
])
def test_hop_and_skip_in_3d_are_refused_naming_the_key(cfg, key, words):
    with pytest.raises(ConfigError, match=words) as e:
        GaitProblem(from_dict(cfg))
    assert e.value.field == key


def test_a_pivot_changing_as_another_foot_lands_is_refused():
    """A walk whose rear foot lifts and lands again while the front foot stays down (a shuffle):
    the foot kept down keeps its pivot through that touchdown."""
    from gaitopt.config import PhaseSpec

    phases = {"double": PhaseSpec(["left_foot", "right_foot"], duration=0.2),
              "rear": PhaseSpec(["right_foot"], duration=0.2),
              "again": PhaseSpec(["left_foot", "right_foot"], pivot={"right_foot": "toe"}, duration=0.2),
              "single": PhaseSpec(["left_foot"])}
    with pytest.raises(ConfigError, match="keeps its pivot through a touchdown") as e:
        schedule_of(Gait(kind="walk", phases=phases), FEET, (30, 10))
    assert e.value.field == "gait.phases.again.pivot"
    phases["again"] = PhaseSpec(["left_foot", "right_foot"], duration=0.2)
    s = schedule_of(Gait(kind="walk", phases=phases), FEET, (30, 10))
    assert s.touchdowns_after(1) == ("left_foot",)


def _example(name: str, tmp_path_factory):
    """examples/NAME.toml solved and written: (solution, its folder)."""
    sol = gaitopt.solve(str(EXAMPLES / f"{name}.toml"))
    out = tmp_path_factory.mktemp(name)
    gaitopt.write_outputs(sol, out)
    return sol, out


@pytest.fixture(scope="module")
def skip(tmp_path_factory):
    return _example("skip", tmp_path_factory)


def test_a_skip_solves_verified_with_its_touchdown_within_the_step(skip):
    sol, out = skip
    assert sol.success and sol.verified, (sol.status, sol.failed_checks)
    v = sol.verification
    assert v["within_step_impact_v"] <= 1e-5 and v["within_step_impulse_normal_Ns"] > 1.0
    # the energy balance holds only with both impacts' losses: the touchdown within the step takes some
    assert abs(v["energy_balance_residual_W"]) <= 0.5
    written = json.loads((out / "solution.json").read_text())
    assert written["gait"] == "skip" and [p["contacts"] for p in written["phases"]] == [
        ["left_foot"], [], ["left_foot"], []]
    # the hop's foothold is ahead of the step's first (the optimiser's), on the ground
    hop = next(p for p in written["phases"] if p["name"] == "hop")
    assert hop["duration_s"] >= 0.15 * 0.5 - 1e-9


def test_the_verification_catches_a_velocity_after_the_touchdown_that_is_no_impact(skip):
    sol, _ = skip
    problem = GaitProblem(sol.config)
    raw = {k: ({n: np.array(a, copy=True) for n, a in v.items()} if isinstance(v, Mapping) else v)
           for k, v in sol.raw.items()}
    assert "within_step_impact_v" not in failed_checks(problem, verify(problem, raw))
    raw["hop"]["v"][:, 0] += 0.01                 # the state after the touchdown, not the impact map's
    assert "within_step_impact_v" in failed_checks(problem, verify(problem, raw))


def test_the_touchdown_within_the_step_costs_energy_in_the_balance(skip):
    """Net work equals both impacts' kinetic-energy losses (periodic step, work–energy theorem)."""
    sol, _ = skip
    problem = GaitProblem(sol.config)
    from gaitopt.results.verify import within_step_touchdowns

    within = within_step_touchdowns(problem, sol.raw)
    assert len(within) == 1 and within[0]["loss"] > 0.01
    v = sol.verification
    assert v["impact_loss_W"] * 0.5 > within[0]["loss"] - 1e-9   # part of the reported loss (J over T = 0.5 s)
    assert v["actuator_work_W"] == pytest.approx(v["impact_loss_W"], abs=0.5)


def test_a_skip_replays_twenty_steps_landing_its_hop_in_each(skip, capsys):
    """The product path (docs/replay.md, "Skips"): the hop's landing within the step moves the
    phase's origin and ends no step; the replay follows the plan."""
    pytest.importorskip("mujoco")
    _, out = skip
    assert main(["replay", str(out)]) == 0
    rep = json.loads((out / "replay.json").read_text())
    m = rep["metrics"]
    assert rep["passed"] and m["steps_completed"] == 20 and m["within_step_touchdowns"] == 20
    assert rep["floquet"]["computed"] is False and "skip" in rep["floquet"]["why"]
    assert all(abs(e["ratio"] - 1) < 0.05 for e in m["energy_per_metre"].values())
    assert "20 landings of the stance foot within the steps" in capsys.readouterr().out


def test_a_skips_hop_moves_the_phase_origin_in_both_loops_alike(skip, monkeypatch):
    """Both physics loops to the bit; the hop's landing (the stance foot, airborne first) puts
    the phase back on the plan's base x there, and only the other foot's landing ends a step."""
    pytest.importorskip("mujoco")
    from gaitopt.replay import cloop
    from gaitopt.replay import simulate as S
    from gaitopt.replay.controller import GAIN_SET
    from gaitopt.views.data import load_run

    plan = S.Plan.from_run(load_run(skip[1]))
    assert plan.swaps and plan.hop_time == pytest.approx(0.5 * 0.1 + plan.flights[0][0])
    runs = {}
    for loop in ("python", "c"):
        monkeypatch.setenv(cloop.ENV, loop)
        runs[loop] = S.replay(plan, steps=2, gains=GAIN_SET[1])
    a, b = runs["python"], runs["c"]
    for key in a.log:
        np.testing.assert_array_equal(a.log[key], b.log[key], err_msg=key)
    assert a.touchdowns == b.touchdowns and a.metrics["within_step_touchdowns"] == 2
    L, td, ref = a.log, a.touchdowns, plan.reference()
    import mujoco

    from gaitopt.replay.mjcf import Contact, build_model, coordinate_map
    model = build_model(plan.urdf, (plan.stance_foot, plan.other), Contact(mu=plan.mu), plan.gravity)
    hop_x = S.foothold_x(plan, model, coordinate_map(model, plan.joints),
                         mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, plan.stance_foot))
    assert 0.0 < hop_x < 5e-3               # the plan's hop moves the foot forward, a little
    assert [round(t1 - t0, 1) for (t0, _, _), (t1, _, _) in zip(td, td[1:])] == [0.5, 0.5]
    p_hop = ref.phase_of_time(plan.hop_time)
    for k, foot in ((0, 0), (1, 1)):          # step 1 stands on the plan's stance foot, step 2 on the other
        rows = np.arange(td[k][2], td[k + 1][2])
        z = L["foot_pos"][rows, foot, 2]
        up = int(np.argmax(z > S.HOP_HEIGHT))             # the hop's lift-off ...
        assert up > 0 and L["t"][rows[up]] - td[k][0] < plan.hop_time
        first = rows[up + int(np.argmax(z[up:] <= 0.0))]  # ... and landing: the phase jumps back onto the plan
        assert L["t"][first] - td[k][0] == pytest.approx(plan.hop_time, abs=0.02)
        # before it the phase is measured from the step's foothold, after it from the hop's, less hop_x
        assert L["p"][first] == L["q"][first, 0] - L["foot_pos"][td[k][2], foot, 0]
        assert L["p"][first + 1] == pytest.approx(L["q"][first + 1, 0] - L["foot_pos"][first, foot, 0] + hop_x,
                                                  abs=1e-12)
        assert abs(L["p"][first + 1] - p_hop) < 2e-3
        assert L["step"][first + 1] == k       # ... within the same step


@pytest.fixture(scope="module")
def hop(tmp_path_factory):
    return _example("hop", tmp_path_factory)


def test_a_hop_solves_verified_and_its_next_step_is_the_same_leg(hop):
    from gaitopt.views.data import load_run, stance_foot_of_step, step

    sol, out = hop
    assert sol.success and sol.verified, (sol.status, sol.failed_checks)
    assert "min_swing_height_margin_m" not in sol.verification     # its foot's swing is its flight
    assert sol.verification["periodicity_v"] <= 1e-5
    run = load_run(out)
    assert not run.swaps and stance_foot_of_step(run, 1) == "left_foot"
    one, two = step(run, 0), step(run, 1)
    assert np.array_equal(one["q_left_knee"], two["q_left_knee"])         # no leg swap between hops
    assert np.allclose(two["base_x"] - one["base_x"], 0.5)
    # the carried leg stays clear of the ground; the hopping leg does the work
    assert sol.verification["min_foot_clearance_m"] >= -1e-3
    written = json.loads((out / "solution.json").read_text())["actuators"]
    assert written["left_knee"]["rms_torque_Nm"] > written["right_knee"]["rms_torque_Nm"]


def test_the_replay_refuses_this_hop_in_one_line_naming_its_backward_base(hop, capsys):
    """examples/hop.toml brakes so hard in stance that its base moves back: the phase (base x minus
    stance-foot x) cannot index the reference, and the replay says where (exit 2)."""
    _, out = hop
    assert main(["replay", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "base_x is not increasing" in err[0] and "moves back" in err[0], err
