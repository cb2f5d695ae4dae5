"""Flat feet in 3-D (robot.sole with robot.base = "floating", docs/feet.md "Flat feet in 3-D"): the
six pinned rows and the wrench's Jacobian against Pinocchio's, the mirror map on them (the wrench's
f_y, m_x, m_z flip), the wrench rows' centre of pressure, the Talos legs' 3-D flat-foot walk
verified and within 1 % of Pinocchio's equations of motion with the wrench at the sole point, its
mirrored step a step of the mirrored problem, and a sole without a width refused in one line."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from gaitopt import config as C
from gaitopt.cli import main
from gaitopt.errors import ConfigError
from gaitopt.models.dynamics import FLAT_3D
from gaitopt.models.floating import FloatingDynamics
from gaitopt.transcription import wrench

from test_floating_dynamics import Oracle3D, _random_state, _wild
from test_three_d import _columns, eom_worst, mirrored_step_residuals

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
TALOS = EXAMPLES / "talos_legs_3d_flat.toml"
W = np.diag([1.0, -1.0, 1.0, -1.0, 1.0, -1.0])   # the wrench (and the six rows) under the mirror y -> -y


def _skew(r):
    return np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])


def test_the_six_rows_and_the_wrench_jacobian_are_pinocchios():
    """contact_pos = (c, R₃₂, −R₃₁, R₂₁), contact_jac = (∂c/∂q, J_ω), J̇v = (c̈, ω̇) at a = 0, with c
    the sole point 0.02 m down the foot frame's z (Talos's sole frames, random states)."""
    urdf, joints, feet = _wild("talos")
    sole = (-0.11, -0.02, 0.10, -0.02, 0.13)
    dyn = FloatingDynamics(urdf, tuple(joints), tuple(feet), soles={f: sole for f in feet})
    assert dyn.layout == FLAT_3D and dyn.contact_dim == 6
    oracle = Oracle3D(urdf, joints, feet)
    m, d = oracle.model, oracle.data
    rng = np.random.default_rng(11)
    for _ in range(3):
        q, v = _random_state(rng, dyn.nq)
        qp, vp = oracle.to_pin(q), oracle.to_pin(v)
        pin.forwardKinematics(m, d, qp, vp, np.zeros(m.nv))
        pin.computeJointJacobians(m, d, qp)
        pin.updateFramePlacements(m, d)
        for foot in feet:
            fid = oracle.fid[foot]
            R, o = d.oMf[fid].rotation, d.oMf[fid].translation
            r = R @ np.array([0.0, 0.0, sole[1]])
            J6 = pin.getFrameJacobian(m, d, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:, oracle.perm]
            acc = pin.getFrameAcceleration(m, d, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
            lin = pin.getFrameClassicalAcceleration(m, d, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED).linear
            w = J6[3:] @ v
            alpha = acc.angular
            pos = np.array(dyn.contact_pos[foot](q)).ravel()
            np.testing.assert_allclose(pos, np.concatenate([o + r, [R[2, 1], -R[2, 0], R[1, 0]]]), atol=1e-12)
            J = np.array(dyn.contact_jac[foot](q))
            np.testing.assert_allclose(J, np.vstack([J6[:3] - _skew(r) @ J6[3:], J6[3:]]), atol=1e-10)
            jdv = np.array(dyn.contact_jdotv[foot](q, v)).ravel()
            want = np.concatenate([lin + np.cross(alpha, r) + np.cross(w, np.cross(w, r)), alpha])
            np.testing.assert_allclose(jdv, want, atol=1e-9 * max(1.0, np.abs(want).max()))


def test_the_mirror_map_flips_the_wrenchs_y_force_and_its_roll_and_yaw_moments():
    """For Talos's legs (left/right symmetric): the right foot's six rows at K q are W times the
    left foot's at q, and its Jacobian J_R(Kq) K = W J_L(q), so the mirrored wrench W f does at the
    mirrored state what f does at q (K (J_Lᵀ f) = J_R(Kq)ᵀ W f): f_y, m_x (roll) and m_z (yaw) flip."""
    from gaitopt.problem.gait import GaitProblem

    pb = GaitProblem(C.load(TALOS), TALOS.parent)
    dyn, K = pb.dyn, pb.K
    left, right = pb.contacts
    rng = np.random.default_rng(5)
    for _ in range(3):
        q, _ = _random_state(rng, dyn.nq)
        q[pb.nb:] = rng.uniform(-0.3, 0.3, dyn.nq - pb.nb)
        np.testing.assert_allclose(np.array(dyn.contact_pos[right](K @ q)).ravel(),
                                   W @ np.array(dyn.contact_pos[left](q)).ravel(), atol=1e-9)
        JL, JR = np.array(dyn.contact_jac[left](q)), np.array(dyn.contact_jac[right](K @ q))
        np.testing.assert_allclose(JR @ K, W @ JL, atol=1e-9)
        f = rng.normal(size=6) * np.array([50.0, 50.0, 600.0, 20.0, 20.0, 5.0])
        np.testing.assert_allclose(K @ (JL.T @ f), JR.T @ (W @ f), atol=1e-9)


def test_the_wrench_rows_place_the_centre_of_pressure_in_the_sole_rectangle():
    """A vertical load F_z at (d_x, d_y) from the sole point has m = (d_y F_z, −d_x F_z, 0): its
    margins are the distances to the rectangle's edges; outside, negative; the yaw ratio |m_z|/(μ_t F_z)."""
    sole = (-0.1, 0.0, 0.12, 0.0, 0.08)
    for dx, dy, mz in ((0.0, 0.0, 0.0), (0.1, -0.03, 2.0), (-0.12, 0.05, -6.0)):
        fz = 300.0
        f = np.array([[5.0], [-3.0], [fz], [dy * fz], [-dx * fz], [mz]])
        mx_, my_, yaw = (float(a[0]) for a in wrench.margins(f, sole, 0.01, FLAT_3D))
        assert mx_ == pytest.approx(min(0.12 - dx, dx + 0.1), abs=1e-12)
        assert my_ == pytest.approx(0.04 - abs(dy), abs=1e-12)
        assert yaw == pytest.approx(abs(mz) / (0.01 * fz))
        rows = wrench.wrench_rows(f[:, 0], sole, 0.01, FLAT_3D)
        assert (rows >= 0).all() == (mx_ >= 0 and my_ >= 0 and yaw <= 1)


def test_a_3d_sole_without_a_width_is_refused_in_one_line(tmp_path, capsys):
    with pytest.raises(ConfigError) as exc:
        C.with_settings(C.Config(), {"robot": {"sole": {"heel": [-0.1, 0.0], "toe": [0.1, 0.0]}, "base": "floating"}})
    assert exc.value.field == "robot.sole.width"
    text = TALOS.read_text().replace("width = 0.13\n", "")
    (tmp_path / "nowidth.toml").write_text(text)
    assert main(["solve", str(tmp_path / "nowidth.toml"), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "robot.sole.width" in err[0], err
    for sole, field in (({"width": 0.0}, "robot.sole.width"), ({"heel": [-0.11, 0.01]}, "robot.sole.toe"),
                        ({"yaw_friction": -0.01}, "robot.sole.yaw_friction")):
        with pytest.raises(ConfigError) as exc:
            C.with_settings(C.load(TALOS), {"robot": {"sole": sole}})
        assert exc.value.field == field, (sole, exc.value)
    with pytest.raises(ConfigError) as exc:
        C.with_settings(C.load(TALOS), {"robot": {"lateral": "guided"}})
    assert exc.value.field == "robot.sole"


@pytest.fixture(scope="module")
def talos_flat(tmp_path_factory):
    import gaitopt

    out = tmp_path_factory.mktemp("talos3dflat") / "out"
    sol = gaitopt.solve(C.load(TALOS))
    gaitopt.write_outputs(sol, out)
    return sol, out


@pytest.mark.slow
def test_talos_walks_in_3d_on_flat_feet_verified(talos_flat):
    solved, out = talos_flat
    assert solved.ok, (solved.status, solved.failed_checks)     # solved and verified
    ver = json.loads((out / "solution.json").read_text())["verification"]
    assert ver["min_cop_margin_x_m"] >= -1e-4 and ver["min_cop_margin_y_m"] >= -1e-4
    assert ver["max_yaw_friction_ratio"] <= 1 + 1e-3
    cols = _columns(out / "trajectory.csv")
    foot = solved.contacts[0]
    for c in ("grf_x", "grf_y", "grf_z", "grm_x", "grm_y", "grm_z", "cop_x", "cop_y"):
        assert f"{c}_{foot}" in cols
    stance = np.array([foot in s.split(",") for s in cols["stance_foot"]])
    fz = cols[f"grf_z_{foot}"].astype(float)[stance]
    my = cols[f"grm_y_{foot}"].astype(float)[stance]
    cx = cols[f"cop_x_{foot}"].astype(float)[stance]
    x0 = cols[f"cop_x_{foot}"].astype(float)[stance] + my / fz         # the sole point's x (pinned: fixed)
    np.testing.assert_allclose(x0, x0[0], atol=1e-5)
    assert (cx - x0[0] >= -0.11 - 1e-4).all() and (cx - x0[0] <= 0.10 + 1e-4).all()


@pytest.mark.slow
def test_the_3d_flat_foot_walk_obeys_pinocchios_equations_of_motion(talos_flat):
    assert eom_worst(talos_flat[1]) < 0.01


@pytest.mark.slow
def test_the_mirrored_flat_foot_step_is_a_step_of_the_mirrored_problem(talos_flat):
    """The step mirrored (the wrench by W) satisfies the NLP started on the other foot up to the
    URDF's own left/right asymmetry, which is in M and h (Talos's links: M(Kq) K a + h(Kq, Kv) −
    K (M a + h) reaches a few 1e-3 of the weight on random states), not in the feet's rows (exact:
    the test above)."""
    name, worst, asym, own = mirrored_step_residuals(talos_flat[0], W)
    assert asym < 1e-2
    assert worst <= asym * (1 + 1e-6) + 1e-8, (name, worst, asym)
    assert own < 1e-6
