"""gaitopt replay of a hop (docs/replay.md, "Hops"): no leg swap, the stance foot's own landing ends a
step once it has been airborne, the rigid model's step map without the swap K, and the verdict on a
hop that the phase-based PD does not carry through 20 steps."""
from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("MUJOCO_GL", "egl")
pytest.importorskip("mujoco")

from gaitopt.cli import main  # noqa: E402
from gaitopt.replay import simulate as S  # noqa: E402
from gaitopt.replay.controller import GAIN_SET, Gains  # noqa: E402
from gaitopt.views.data import load_run  # noqa: E402

pytestmark = pytest.mark.slow     # a hop solved (about 25 s) and its replays

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
DAMPED = Gains(1500.0, 600.0, 150.0, 60.0)    # the middle set's stiffness with 2.5 times its damping


@pytest.fixture(scope="module")
def hop_dir(tmp_path_factory):
    """examples/hop.toml at T = 0.4 s with the clearance at the points only: its base moves forward
    throughout the step (at T = 0.5 s it moves back, and the phase cannot index it:
    test_hop_skip.py); held between the points, its optimum loses the push-off in MuJoCo (the
    stance foot drags along the floor, docs/replay.md) and tests no landing."""
    d = tmp_path_factory.mktemp("hop")
    assert main(["solve", str(EXAMPLES / "hop.toml"), "--step-period", "0.4", "--quiet", "--out", str(d),
                 "--set", "constraints.clearance_between_points=false"]) == 0
    return d


@pytest.fixture(scope="module")
def plan(hop_dir):
    return S.Plan.from_run(load_run(hop_dir))


def test_a_hop_replays_on_one_foot_and_both_loops_agree(plan, monkeypatch):
    from gaitopt.replay import cloop
    from gaitopt.replay.export import controller_dict

    assert not plan.swaps and plan.landing_foot == plan.stance_foot
    ref = plan.reference()
    assert np.array_equal(ref.perm_odd, np.arange(len(plan.joints)))      # nothing mirrored
    assert controller_dict(plan, GAIN_SET[1])["mirror"] == {}
    runs = {}
    for loop in ("python", "c"):
        monkeypatch.setenv(cloop.ENV, loop)
        runs[loop] = S.replay(plan, steps=2, gains=DAMPED)
    a, b = runs["python"], runs["c"]
    if cloop.library() is not None:
        assert b.metrics["physics_loop"] == "compiled"
        for key in a.log:
            np.testing.assert_array_equal(a.log[key], b.log[key], err_msg=key)
        assert a.touchdowns == b.touchdowns
    L, td, m = b.log, b.touchdowns, b.metrics
    assert m["steps_completed"] == 2 and not m["fell"]
    for k in (1, 2):     # each step ends on the stance foot, on the floor, airborne in between, one step ahead
        row = td[k][2]
        assert L["foot_pos"][row, 0, 2] <= 0.0 < L["foot_pos"][row - 1, 0, 2]
        assert L["foot_pos"][td[k - 1][2]:row, 0, 2].max() > S.AIRBORNE_HEIGHT
        assert L["foot_pos"][row, 0, 0] - L["foot_pos"][td[k - 1][2], 0, 0] == pytest.approx(plan.S, rel=0.1)
    # the first step follows the plan: its time, and the joints on the plan's own (unmirrored) columns
    assert td[1][0] == pytest.approx(plan.T, rel=0.01)
    first = slice(0, td[1][2])
    assert np.sqrt(np.mean((L["q"][first, 3:] - L["q_ref"][first]) ** 2)) < 5e-3
    assert np.array_equal(L["q_ref"][td[1][2]:], np.array([ref.at_phase(p)[:len(plan.joints)]
                                                           for p in L["p"][td[1][2]:]]))


def test_the_rigid_step_map_of_a_hop_lands_the_stance_foot(plan):
    """The rigid model's step map (no leg swap) has a fixed point at the plan; its damped gains
    stabilise it, the replay's own set does not (so the verdict says so)."""
    from gaitopt.replay.floquet import RigidStepMap, floquet

    sm = RigidStepMap(plan)
    assert sm.swing == plan.stance_foot and np.array_equal(sm.K, np.eye(sm.nq))
    fl = floquet(plan, (*GAIN_SET, DAMPED), open_loop=False)
    radii = [r["spectral_radius"] for r in fl["closed_loop"]]
    assert all(r["fixed_point_residual"] < 1e-8 for r in fl["closed_loop"])
    assert min(radii[:3]) > 1.0 and radii[3] < 1.0, radii


def test_the_replay_judges_a_hop_and_calls_its_fall_a_fall(hop_dir, capsys):
    """The product path: exit 1, a verdict that names the fall; the landing against the rigid
    impact map of the stance foot's own touchdown."""
    assert main(["replay", str(hop_dir), "--gains", "1500,600,150,60"]) == 1
    out = capsys.readouterr().out
    rep = json.loads((hop_dir / "replay.json").read_text())
    m = rep["metrics"]
    assert not rep["passed"] and not rep["ran_all_steps"]
    assert m["fell"] and m["steps_completed"] < 20
    assert "steps" in {c["name"] for c in rep["checks"] if not c["passed"]}
    assert "LEFT THE PLAN" in out and "fell in step" in out
    assert rep["landing_check"]["velocity_error_rel"] < 0.01 and not rep["landing_check"]["rebound"]


def test_the_carried_foot_meets_the_floor(plan):
    """Why MuJoCo's hop falls where the rigid model's is stable: the plan carries the other foot down
    to the floor (its clearance bound at zero), and a few mrad of tracking error make that a strike."""
    import mujoco

    from gaitopt.replay.mjcf import Contact, build_model, coordinate_map

    tr = plan.traj
    model = build_model(plan.urdf, (plan.stance_foot, plan.other), Contact(mu=plan.mu), plan.gravity)
    cm = coordinate_map(model, plan.joints)
    d = mujoco.MjData(model)
    site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, plan.other)
    low = np.inf
    for i in range(len(tr["t"])):
        d.qpos[cm.qpos] = [tr["base_x"][i], tr["base_z"][i], tr["base_pitch"][i]] + [tr[f"q_{j}"][i]
                                                                                    for j in plan.joints]
        mujoco.mj_kinematics(model, d)
        low = min(low, float(d.site_xpos[site, 2]))
    assert abs(low) < 1e-4                                    # the plan's carried foot grazes the floor
    r = S.replay(plan, steps=20, gains=DAMPED)
    assert r.log["f"][:, 1, 1].max() > 1e3                    # in MuJoCo it strikes it
