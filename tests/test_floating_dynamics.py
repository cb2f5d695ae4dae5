"""The 3-D floating-base model (models/floating.py) against Pinocchio, on random states.

Pinocchio's model is built from the same URDF text with the root joint
PX ∘ PY ∘ PZ ∘ RZ ∘ RY ∘ RX: its configuration is then gaitopt's base (x, y, z) and Z-Y-X
Euler angles (in the order yaw, pitch, roll) and its velocity is q̇, so M, h, the foot
positions, Jacobians and J̇v compare entry by entry after a permutation.  Nothing here
uses ADAM.
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from gaitopt.config import Robot
from gaitopt.models.biped import FEET, JOINTS, biped_urdf
from gaitopt.models.floating import FloatingDynamics, rotation

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def euler_root() -> pin.JointModelComposite:
    root = pin.JointModelComposite()
    for j in (pin.JointModelPX(), pin.JointModelPY(), pin.JointModelPZ(),
              pin.JointModelRZ(), pin.JointModelRY(), pin.JointModelRX()):
        root.addJoint(j)
    return root


class Oracle3D:
    """Pinocchio in gaitopt's floating coordinates (q = [x, y, z, roll, pitch, yaw, θ])."""

    def __init__(self, urdf: str, joints, feet, gravity: float = 9.81):
        self.model = pin.buildModelFromXML(urdf, euler_root())
        self.model.gravity = pin.Motion(np.array([0.0, 0.0, -gravity]), np.zeros(3))
        self.data = self.model.createData()
        idx = [self.model.idx_qs[self.model.getJointId(j)] for j in joints]
        self.perm = np.array([0, 1, 2, 5, 4, 3] + idx)       # gaitopt index → Pinocchio index
        assert sorted(self.perm) == list(range(self.model.nq)) and self.model.nq == self.model.nv
        self.fid = {f: self.model.getFrameId(f) for f in feet}

    def to_pin(self, x):
        out = np.empty(self.model.nq)
        out[self.perm] = x
        return out

    def terms(self, q, v, foot):
        m, d = self.model, self.data
        qp, vp = self.to_pin(q), self.to_pin(v)
        M = pin.crba(m, d, qp)
        M = np.triu(M) + np.triu(M, 1).T
        h = pin.rnea(m, d, qp, vp, np.zeros(m.nv))
        pin.forwardKinematics(m, d, qp, vp, np.zeros(m.nv))
        pin.updateFramePlacements(m, d)
        fid = self.fid[foot]
        pos = d.oMf[fid].translation.copy()
        pin.computeJointJacobians(m, d, qp)
        J = pin.getFrameJacobian(m, d, fid, LWA)[:3]
        jdv = pin.getFrameClassicalAcceleration(m, d, fid, LWA).linear.copy()
        P = np.ix_(self.perm, self.perm)
        return M[P], h[self.perm], pos, J[:, self.perm], jdv


def _legs(model: pin.Model, feet) -> list[str]:
    """The movable joints on the paths from the root to the feet, in model order."""
    out = set()
    for f in feet:
        j = model.frames[model.getFrameId(f)].parentJoint
        while j > 0:
            out.add(j)
            j = model.parents[j]
    return [model.names[j] for j in sorted(out)]


def _wild(name: str):
    """(urdf text, leg joints, feet) of an example-robot-data biped, everything above the hips locked."""
    from gaitopt.problem import urdf_model
    from gaitopt.problem.robot import KNOWN_FEET, resolve_urdf_path

    path = resolve_urdf_path(f"example-robot-data:{name}")
    parsed = urdf_model.parse(urdf_model.read_text(path), str(path))
    feet = KNOWN_FEET[path.stem]
    legs = set(_legs(parsed.model, feet))
    locked = {j.name: 0.0 for j in parsed.joints if j.name not in legs}
    urdf = urdf_model.normalised_urdf(parsed, locked)
    joints = [j.name for j in parsed.joints if j.name in legs]
    return urdf, joints, feet


def _five_link():
    return biped_urdf(Robot()), list(JOINTS), list(FEET.values())


def _robot(name):
    if name == "five_link":
        return _five_link()
    return _wild(name)


def _random_state(rng, nq):
    q = rng.uniform(-0.6, 0.6, nq)
    q[2] = rng.uniform(0.3, 1.2)
    v = rng.uniform(-2.0, 2.0, nq)
    return q, v


@pytest.mark.parametrize("name", ["five_link", "bolt", "talos", "g1"])
def test_floating_terms_match_pinocchio_on_random_states(name):
    urdf, joints, feet = _robot(name)
    dyn = FloatingDynamics(urdf, tuple(joints), tuple(feet), gravity=9.81)
    oracle = Oracle3D(urdf, joints, feet)
    rng = np.random.default_rng(7)
    for _ in range(4):
        q, v = _random_state(rng, dyn.nq)
        for foot in feet:
            M, h, pos, J, jdv = oracle.terms(q, v, foot)
            scale_m, scale_h = np.abs(M).max(), max(np.abs(h).max(), 1.0)
            np.testing.assert_allclose(np.array(dyn.M(q)), M, atol=1e-9 * scale_m)
            np.testing.assert_allclose(np.array(dyn.h(q, v)).ravel(), h, atol=1e-9 * scale_h)
            np.testing.assert_allclose(np.array(dyn.point_pos[foot](q)).ravel(), pos, atol=1e-12)
            np.testing.assert_allclose(np.array(dyn.point_jac[foot](q)), J, atol=1e-12)
            np.testing.assert_allclose(np.array(dyn.point_jdotv[foot](q, v)).ravel(), jdv,
                                       atol=1e-9 * max(np.abs(jdv).max(), 1.0))


def test_floating_model_in_the_plane_is_the_planar_model():
    """y = roll = yaw = 0 and their rates 0: the floating model's sagittal rows are the planar one's."""
    from gaitopt.models.dynamics import PlanarDynamics

    urdf, joints, feet = _five_link()
    flo = FloatingDynamics(urdf, tuple(joints), tuple(feet))
    pla = PlanarDynamics(urdf, tuple(joints), tuple(feet))
    rows = [0, 2, 4] + list(range(6, flo.nq))                  # x, z, pitch, joints
    rng = np.random.default_rng(3)
    for _ in range(3):
        qp, vp = _random_state(rng, pla.nq)
        q, v = np.zeros(flo.nq), np.zeros(flo.nq)
        q[rows], v[rows] = qp, vp
        np.testing.assert_allclose(np.array(flo.M(q))[np.ix_(rows, rows)], np.array(pla.M(qp)), atol=1e-12)
        np.testing.assert_allclose(np.array(flo.h(q, v)).ravel()[rows], np.array(pla.h(qp, vp)).ravel(), atol=1e-10)
        for f in feet:
            np.testing.assert_allclose(np.array(flo.point_pos[f](q)).ravel()[[0, 2]],
                                       np.array(pla.point_pos[f](qp)).ravel(), atol=1e-12)
        assert abs(flo.energy(q, v) - pla.energy(qp, vp)) < 1e-9


def test_pinned_forward_dynamics_and_impact_hold_their_constraints():
    urdf, joints, feet = _five_link()
    dyn = FloatingDynamics(urdf, tuple(joints), tuple(feet), armature=(0.02, 0.01, 0.02, 0.01))
    rng = np.random.default_rng(5)
    q, v = _random_state(rng, dyn.nq)
    tau = rng.uniform(-50, 50, dyn.n_joints)
    a, f = dyn.forward(q, v, tau, feet[0])
    J = np.array(dyn.point_jac[feet[0]](q))
    assert f.shape == (3,)
    np.testing.assert_allclose(J @ a + np.array(dyn.point_jdotv[feet[0]](q, v)).ravel(), 0, atol=1e-9)
    residual = (np.array(dyn.M(q)) @ a + np.array(dyn.h(q, v)).ravel() - dyn.B @ tau - J.T @ f)
    assert np.abs(residual).max() < 1e-8
    v_plus, impulse = dyn.impact(q, v, feet[1])
    np.testing.assert_allclose(np.array(dyn.point_jac[feet[1]](q)) @ v_plus, 0, atol=1e-10)
    assert impulse.shape == (3,)


def test_rotation_is_zyx():
    r, p, y = 0.3, -0.4, 1.1
    Rx = np.array([[1, 0, 0], [0, np.cos(r), -np.sin(r)], [0, np.sin(r), np.cos(r)]])
    Ry = np.array([[np.cos(p), 0, np.sin(p)], [0, 1, 0], [-np.sin(p), 0, np.cos(p)]])
    Rz = np.array([[np.cos(y), -np.sin(y), 0], [np.sin(y), np.cos(y), 0], [0, 0, 1]])
    np.testing.assert_allclose(np.array(rotation(r, p, y)), Rz @ Ry @ Rx, atol=1e-15)


# ----------------------------------------------------------------------------- the leg swap in 3-D

# how far each URDF's left and right legs differ (relative, in M): Bolt's to rounding of its
# numbers, Talos's by 1.1 % (its torso off the plane), G1's by 0.2 %
ASYMMETRY = {"bolt": 1e-4, "talos": 1.5e-2, "g1": 3e-3}


@pytest.mark.parametrize("name", ["bolt", "talos", "g1"])
def test_mirror_map_in_3d_is_an_involution_preserving_energy(name):
    """K (the descriptor's signed permutation, base y, roll, yaw negated) is twice the identity,
    maps each foot onto its partner's mirror image and keeps kinetic and potential energy (to
    the URDF's own asymmetry)."""
    from gaitopt.problem.mirror_check import mirror_defects
    from gaitopt.problem.robot import FLOATING, from_urdf

    d = from_urdf(Robot(urdf=f"example-robot-data:{name}"), base=FLOATING)
    K = d.mirror_matrix
    np.testing.assert_array_equal(K @ K, np.eye(d.nq))
    dyn = FloatingDynamics(d.urdf, d.joints, d.contacts)
    rng = np.random.default_rng(11)
    for _ in range(3):
        q, v = _random_state(rng, dyn.nq)
        scale = max(dyn.energy(q, v), 1.0)
        assert abs(float(dyn.kinetic(K @ q, K @ v)) - float(dyn.kinetic(q, v))) < ASYMMETRY[name] * scale
        assert abs(float(dyn.potential(K @ q)) - float(dyn.potential(q))) < ASYMMETRY[name] * scale
    d3 = mirror_defects(dyn, K, d.contact_mirror)
    assert d3["foot"] < 1e-9 and d3["M"] < ASYMMETRY[name]
    # the abduction (roll) and rotation (yaw) joints change sign under the swap, pitch joints do not
    axes = {j: a for j, a in _joint_axes(d.urdf).items() if j in d.joints}
    for j, s in zip(d.joints, d.joint_mirror_sign):
        about_y = abs(abs(axes[j][1]) - 1) < 1e-9
        assert (s > 0) == about_y, (j, axes[j], s)


def _joint_axes(urdf: str) -> dict:
    import xml.etree.ElementTree as ET

    out = {}
    for j in ET.fromstring(urdf).iter("joint"):
        ax = j.find("axis")
        if ax is not None:
            out[j.get("name")] = np.array([float(x) for x in ax.get("xyz").split()])
    return out


def test_a_left_leg_heavier_than_the_right_is_refused_in_one_line(tmp_path, capsys):
    from gaitopt.cli import main

    urdf = biped_urdf(Robot())
    left = urdf.index('<link name="left_thigh"')
    i = urdf.index('<mass value="10"', left)
    heavy = urdf[:i] + '<mass value="12"' + urdf[i + len('<mass value="10"'):]
    (tmp_path / "heavy.urdf").write_text(heavy)
    (tmp_path / "heavy.toml").write_text(
        (__import__("pathlib").Path(__file__).parents[1] / "examples" / "five_link_urdf.toml").read_text()
        .replace('urdf = "five_link.urdf"', 'urdf = "heavy.urdf"'))
    assert main(["solve", str(tmp_path / "heavy.toml"), "--out", str(tmp_path / "out"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "robot.mirror" in err[0] and "mass distribution" in err[0], err
    assert not (tmp_path / "out" / "solution.json").exists()
