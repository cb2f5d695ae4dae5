"""A walk with double support: the schedule, the two-contact dynamics and impact against
Pinocchio, the solve (slow), the configuration's faults."""
from __future__ import annotations

import csv

import numpy as np
import pytest

from gaitopt import config
from gaitopt.cli import main
from gaitopt.errors import ConfigError
from gaitopt.models.biped import FEET, JOINTS, biped_urdf
from gaitopt.models.dynamics import PlanarDynamics
from gaitopt.problem.schedule import schedule
from gaitopt.transcription.points import dynamics_residual

from pin_oracle import ROBOTS, Oracle

LEFT, RIGHT = FEET["left"], FEET["right"]


def test_double_support_walk_schedule():
    s = schedule("walk", (LEFT, RIGHT), (30, 10), double_support=True)
    assert [ph.name for ph in s.phases] == ["double", "stance"]
    assert s.phases[0].contacts == (LEFT, RIGHT) and s.phases[1].contacts == (LEFT,)
    assert s.phases[0].intervals == 10 and s.phases[1].intervals == 30
    assert s.alpha_fixed is None
    # the stance foot stays down through the touchdown (the next step's rear foot)
    assert s.kept_at_touchdown() == (LEFT,) and s.released_at_touchdown() == () and s.on_ground_at_start() == ()
    assert s.released_after(0) == (RIGHT,) and s.released_after(1) == ()
    assert s.released_before(1) == {RIGHT}
    for alpha in (0.6, 0.85):
        assert s.phases[0].fraction(alpha) + s.phases[1].fraction(alpha) == pytest.approx(1.0)
        assert s.swing_start(alpha) == pytest.approx(1 - alpha)


def test_single_support_schedules_unchanged():
    walk = schedule("walk", (LEFT, RIGHT), (30, 10))
    assert len(walk.phases) == 1 and walk.alpha_fixed == 1.0
    assert walk.kept_at_touchdown() == () and walk.released_at_touchdown() == (LEFT,)
    assert walk.on_ground_at_start() == (RIGHT,) and walk.swing_start(1.0) == 0
    run = schedule("run", (LEFT, RIGHT), (30, 10))
    assert run.kept_at_touchdown() == run.released_at_touchdown() == () and run.swing_start(0.4) == 0
    assert run.released_after(0) == (LEFT,)


@pytest.fixture(scope="module", params=list(ROBOTS))
def pair(request):
    robot = ROBOTS[request.param]
    urdf = biped_urdf(robot)
    dyn = PlanarDynamics(urdf, JOINTS, tuple(FEET.values()), robot.gravity)
    return dyn, Oracle(urdf, robot.gravity)


def test_two_contact_dynamics_against_pinocchio(pair):
    """The double-support residual M a + h − B τ − J_Lᵀ f_L − J_Rᵀ f_R and both feet's
    accelerations J a + J̇ v, against Pinocchio's rnea, frame Jacobians and classical
    accelerations."""
    dyn, o = pair
    mg = dyn.total_mass * dyn.gravity
    fn = dynamics_residual(dyn, (LEFT, RIGHT), mg)
    rng = np.random.default_rng(34)
    for _ in range(12):
        q = np.concatenate([rng.uniform(-1, 1, 2), rng.uniform(-np.pi, np.pi, 5)])
        v, a = rng.uniform(-8, 8, 7), rng.uniform(-30, 30, 7)
        tau, f = rng.uniform(-150, 150, 4), rng.uniform(-400, 400, 4)
        acc, res = (np.array(x).ravel() for x in fn(q, v, a, tau, f))
        JL, JR = o.foot_jac(q, LEFT), o.foot_jac(q, RIGHT)
        want = o.rnea(q, v, a) - dyn.B @ tau - JL.T @ f[:2] - JR.T @ f[2:]
        np.testing.assert_allclose(res * mg, want, rtol=0, atol=1e-8 * max(1.0, np.abs(want).max()))
        want_acc = np.r_[JL @ a + o.foot_jdotv(q, v, LEFT), JR @ a + o.foot_jdotv(q, v, RIGHT)]
        np.testing.assert_allclose(acc, want_acc, rtol=0, atol=1e-8 * max(1.0, np.abs(want_acc).max()))


def test_two_contact_impact_against_pinocchio(pair):
    """The touchdown with the other foot staying down: M (v⁺ − v⁻) = J_Lᵀ Λ_L + J_Rᵀ Λ_R with
    both feet at rest after, in Pinocchio's M and Jacobians; one contact gives impact()'s numbers."""
    dyn, o = pair
    rng = np.random.default_rng(7)
    for _ in range(8):
        q = np.concatenate([rng.uniform(-1, 1, 2), rng.uniform(-2, 2, 5)])
        v = rng.uniform(-4, 4, 7)
        vp, lam = dyn.impact_pinned(q, v, (RIGHT, LEFT))
        JR, JL = o.foot_jac(q, RIGHT), o.foot_jac(q, LEFT)
        M = o.M(q)
        np.testing.assert_allclose(M @ (vp - v), JR.T @ lam[:2] + JL.T @ lam[2:], atol=1e-8)
        np.testing.assert_allclose(np.r_[JR @ vp, JL @ vp], 0.0, atol=1e-10)
        one, lam1 = dyn.impact_pinned(q, v, RIGHT)
        ref, lam_ref = dyn.impact(q, v, RIGHT)
        np.testing.assert_allclose(one, ref, atol=1e-10)
        np.testing.assert_allclose(lam1, lam_ref, atol=1e-8)


def test_double_support_needs_a_walk(capsys):
    with pytest.raises(ConfigError, match="gait.double_support"):
        config.from_dict({"gait": {"kind": "run", "double_support": True}})
    assert main(["solve", "--set", "gait.double_support=true", "--out", "/nonexistent/x"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "gait.double_support" in err[0]


@pytest.mark.slow
def test_default_robot_walks_with_double_support(tmp_path):
    """The default robot's double-support walk: converged and verified, both feet's forces in
    their cones during double support, the rear foot's force zero at its lift-off, the
    per-foot columns of trajectory.csv adding up to the total."""
    import gaitopt

    cfg = config.from_dict({"gait": {"kind": "walk", "double_support": True}})
    sol = gaitopt.solve(cfg)
    assert sol.ok, (sol.status, sol.failed_checks)
    assert [p["name"] for p in sol.phases] == ["double", "stance"]
    ds = sol.raw["double"]["f"]
    assert ds.shape[0] == 4
    assert np.all(ds[1::2] >= -1e-6) and np.all(np.abs(ds[0::2]) <= cfg.constraints.mu * ds[1::2] + 1e-6)
    assert abs(ds[3, -1]) < 1e-6 and abs(ds[2, -1]) < 1e-6           # the rear foot lifts off force-free
    assert cfg.gait.alpha_min - 1e-9 <= sol.alpha <= cfg.gait.alpha_max + 1e-9
    v = sol.verification
    assert v["kept_impulse_normal_Ns"] >= -1e-6 and "min_release_speed_m_s" not in v
    gaitopt.write_outputs(sol, tmp_path)
    with open(tmp_path / "trajectory.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    for r in rows:
        for k in ("x", "z"):
            total = float(r[f"grf_{k}"])
            assert total == pytest.approx(float(r[f"grf_{k}_{LEFT}"]) + float(r[f"grf_{k}_{RIGHT}"]), abs=1e-6)
    assert any(float(r[f"grf_z_{RIGHT}"]) > 10 for r in rows if r["phase"] == "double")
    assert all(float(r[f"grf_z_{RIGHT}"]) == 0 for r in rows if r["phase"] == "stance")
    _pinocchio_checks(tmp_path)


def _pinocchio_checks(d):
    """trajectory.csv against Pinocchio alone: rnea(q, v, a) − Σ J_footᵀ f_foot − [0; τ] over the
    pinned feet is zero at the collocation rows (to the CSV's digits) and within 1 % of the peak
    torque between them; the touchdown with both feet pinned, the leg swap and the shift by −S
    give back the first row."""
    from gaitopt.results.io import read_solution, read_trajectory

    tr, js = read_trajectory(d / "trajectory.csv"), read_solution(d / "solution.json")
    o = Oracle.for_solution((d / "robot.urdf").read_text(), js)
    joints = js["joints"]
    base = ("x", "z", "pitch")
    Q, V, A = (np.array([tr[f"{pre}base_{b}"] for b in base] + [tr[f"{k}_{j}"] for j in joints]).T
               for pre, k in (("", "q"), ("v_", "v"), ("a_", "a")))
    U = np.array([tr[f"tau_{j}"] for j in joints]).T
    at_points, everywhere = 0.0, 0.0
    for p in js["phases"]:
        mesh = np.asarray(p["mesh"])
        pts = np.sort(np.r_[mesh, (mesh[:-1] + mesh[1:]) / 2]) * p["duration_s"] + p["start_s"]
        for k in np.flatnonzero(tr["phase"] == p["name"]):
            r = o.rnea(Q[k], V[k], A[k])
            r[3:] -= U[k]
            for foot in p["contacts"]:
                r -= o.foot_jac(Q[k], foot).T @ np.array([tr[f"grf_x_{foot}"][k], tr[f"grf_z_{foot}"][k]])
            everywhere = max(everywhere, float(np.abs(r).max()))
            if np.min(np.abs(pts - tr["t"][k])) < 1e-9:
                at_points = max(at_points, float(np.abs(r).max()))
    assert at_points < 1e-4 and everywhere < 0.01 * np.abs(U).max(), (at_points, everywhere)
    q, vm = Q[-1], V[-1]
    J = np.vstack([o.foot_jac(q, RIGHT), o.foot_jac(q, LEFT)])
    M = o.M(q)
    vp = np.linalg.solve(np.block([[M, -J.T], [J, np.zeros((4, 4))]]), np.r_[M @ vm, np.zeros(4)])[:7]
    swap = [0, 1, 2] + [3 + joints.index(j.replace("left", "@").replace("right", "left").replace("@", "right"))
                        for j in joints]
    S = js["config"]["gait"]["step_length"]
    np.testing.assert_allclose(q[swap] - np.r_[S, np.zeros(6)], Q[0], atol=1e-8)
    np.testing.assert_allclose(vp[swap], V[0], atol=1e-7)
