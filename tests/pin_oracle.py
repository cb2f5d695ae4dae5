"""Pinocchio as an independent numerical oracle for gaitopt's planar dynamics.

The Pinocchio model is built from the very URDF text gaitopt uses, with a
planar root joint ``PX ∘ PZ ∘ RY``: the configuration is then exactly gaitopt's
``q = [x, z, pitch, joints…]`` (x, z of the base origin in world, pitch about
+y) and the velocity is ``v = q̇`` (PX/PZ velocities are world-frame since they
come first in the chain; RY's velocity is the pitch rate).  Nothing here uses
gaitopt's M, h or Jacobians.
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from gaitopt.config import Actuator, Link, Robot, effective_drive, from_dict
from gaitopt.models.biped import FEET, JOINTS, biped_urdf

# a robot with every parameter changed, so that nothing only works for the defaults
CUSTOM = Robot(
    torso=Link(0.55, 14.0, com=0.21, inertia=0.61),
    thigh=Link(0.37, 6.5, com=0.12, inertia=0.093),
    shin=Link(0.29, 3.1, com=0.19, inertia=0.021),
    hip_width=0.27,
    gravity=7.3,
)
ROBOTS = {"default": Robot(), "custom": CUSTOM}

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
ROWS_XZ = [0, 2]  # linear x, z rows of a 6-D LOCAL_WORLD_ALIGNED frame Jacobian


def planar_root() -> pin.JointModelComposite:
    root = pin.JointModelComposite()
    root.addJoint(pin.JointModelPX())
    root.addJoint(pin.JointModelPZ())
    root.addJoint(pin.JointModelRY())
    return root


class Oracle:
    """Pinocchio model of a gaitopt URDF in gaitopt's coordinates.

    ``armature`` (kg m² per joint, in ``joints`` order; empty: none) is Pinocchio's
    ``model.armature``, which crba, rnea (and its derivatives), aba and the kinetic energy add
    on the joint's diagonal of M: the drives' reflected rotor inertia G² J_m (see
    :func:`solution_armature` for a solve's, read from its config)."""

    def __init__(self, urdf: str, gravity: float, joints=JOINTS, feet=tuple(FEET.values()), armature=()):
        self.model = pin.buildModelFromXML(urdf, planar_root())
        self.model.gravity = pin.Motion(np.array([0.0, 0.0, -gravity]), np.zeros(3))
        self.data = self.model.createData()
        assert self.model.nq == self.model.nv == 3 + len(joints)
        # Pinocchio's joint order must be gaitopt's (URDF) order; map explicitly anyway.
        idx = [self.model.idx_qs[self.model.getJointId(j)] for j in joints]
        assert all(self.model.idx_qs[self.model.getJointId(j)] == self.model.idx_vs[self.model.getJointId(j)]
                   for j in joints)
        self.armature = tuple(float(a) for a in armature) or (0.0,) * len(joints)
        assert len(self.armature) == len(joints) and all(a >= 0 for a in self.armature)
        for j, a in zip(joints, self.armature):
            self.model.armature[self.model.idx_vs[self.model.getJointId(j)]] = a
        self.perm = np.array([0, 1, 2] + idx)   # gaitopt index -> Pinocchio index
        assert sorted(self.perm) == list(range(self.model.nq))
        self.fid = {f: self.model.getFrameId(f) for f in feet}
        for f, i in self.fid.items():
            assert i < len(self.model.frames), f"frame {f} missing"
        self.mass = float(sum(inert.mass for inert in self.model.inertias))

    @classmethod
    def from_robot(cls, robot) -> "Oracle":
        return cls(biped_urdf(robot), robot.gravity)

    @classmethod
    def for_solution(cls, urdf: str, solution: dict) -> "Oracle":
        """The oracle of a solve (its robot.urdf text and solution.json): its gravity, joints and
        the reflected inertias of its drives (:func:`solution_armature`)."""
        return cls(urdf, solution["config"]["robot"]["gravity"], joints=tuple(solution["joints"]),
                   armature=solution_armature(solution))

    # gaitopt vector -> Pinocchio vector and back
    def to_pin(self, x) -> np.ndarray:
        out = np.empty(self.model.nq)
        out[self.perm] = np.asarray(x, float)
        return out

    def from_pin(self, x) -> np.ndarray:
        return np.asarray(x, float)[self.perm]

    def from_pin_mat(self, A) -> np.ndarray:
        return np.asarray(A)[np.ix_(self.perm, self.perm)]

    # ------------------------------------------------------------ dynamics
    def M(self, q) -> np.ndarray:
        M = pin.crba(self.model, self.data, self.to_pin(q)).copy()
        M = np.triu(M) + np.triu(M, 1).T   # crba fills the upper triangle
        return self.from_pin_mat(M)

    def h(self, q, v) -> np.ndarray:
        return self.from_pin(pin.nonLinearEffects(self.model, self.data, self.to_pin(q), self.to_pin(v)))

    def rnea(self, q, v, a) -> np.ndarray:
        return self.from_pin(pin.rnea(self.model, self.data, self.to_pin(q), self.to_pin(v), self.to_pin(a)))

    def foot_pos(self, q, foot) -> np.ndarray:
        pin.framesForwardKinematics(self.model, self.data, self.to_pin(q))
        return self.data.oMf[self.fid[foot]].translation[ROWS_XZ].copy()

    def foot_jac(self, q, foot) -> np.ndarray:
        J = pin.computeFrameJacobian(self.model, self.data, self.to_pin(q), self.fid[foot], LWA)
        return J[ROWS_XZ][:, self.perm].copy()

    def sole_point_jac(self, q, foot, offset) -> np.ndarray:
        """(x, z) rows of the Jacobian of the point at ``offset`` (x, z) in the foot frame (a flat
        foot's heel or toe): v_p = v_o + ω × (R r), so J_p = J_v − [R r]× J_ω."""
        J = pin.computeFrameJacobian(self.model, self.data, self.to_pin(q), self.fid[foot], LWA)
        r = self.data.oMf[self.fid[foot]].rotation @ np.array([offset[0], 0.0, offset[1]])
        Jp = J[:3] - pin.skew(r) @ J[3:]
        return Jp[ROWS_XZ][:, self.perm].copy()

    def foot_jdotv(self, q, v, foot) -> np.ndarray:
        """Classical (spatial-to-point) acceleration of the foot point at zero q̈."""
        z = np.zeros(self.model.nv)
        pin.forwardKinematics(self.model, self.data, self.to_pin(q), self.to_pin(v), z)
        pin.updateFramePlacements(self.model, self.data)
        acc = pin.getFrameClassicalAcceleration(self.model, self.data, self.fid[foot], LWA)
        return acc.linear[ROWS_XZ].copy()

    def foot_vel(self, q, v, foot) -> np.ndarray:
        pin.forwardKinematics(self.model, self.data, self.to_pin(q), self.to_pin(v))
        pin.updateFramePlacements(self.model, self.data)
        return pin.getFrameVelocity(self.model, self.data, self.fid[foot], LWA).linear[ROWS_XZ].copy()

    # ------------------------------------------------ energy and momentum
    def kinetic(self, q, v) -> float:
        return float(pin.computeKineticEnergy(self.model, self.data, self.to_pin(q), self.to_pin(v)))

    def potential(self, q) -> float:
        return float(pin.computePotentialEnergy(self.model, self.data, self.to_pin(q)))

    def energy(self, q, v) -> float:
        return self.kinetic(q, v) + self.potential(q)

    def com(self, q) -> np.ndarray:
        return pin.centerOfMass(self.model, self.data, self.to_pin(q))[ROWS_XZ].copy()

    def centroidal(self, q, v):
        """(com xz, linear momentum xz, angular momentum about the COM, y)."""
        qp, vp = self.to_pin(q), self.to_pin(v)
        hg = pin.computeCentroidalMomentum(self.model, self.data, qp, vp)
        c = self.data.com[0].copy()
        return c[ROWS_XZ], hg.linear[ROWS_XZ].copy(), float(hg.angular[1])

    def angular_momentum_about(self, q, v, point_xz) -> float:
        """y-component of the angular momentum about a world point (x, z):
        L_p = L_G + (c − p) × P."""
        c, P, LG = self.centroidal(q, v)
        r = c - np.asarray(point_xz, float)          # (x, z) lever arm
        # y-component of (r × P) with r = (rx, 0, rz), P = (Px, 0, Pz): rz·Px − rx·Pz
        return LG + r[1] * P[0] - r[0] * P[1]


def solution_armature(solution: dict) -> tuple[float, ...]:
    """G² J_m per joint (``solution["joints"]`` order) of a solve's drives, read from the config
    in its solution.json (each joint's actuator type, its drive with the actuator's overrides:
    config.effective_drive) — not from gaitopt's model or problem."""
    robot = from_dict(solution["config"]).robot
    table = {"hip": robot.hip, "knee": robot.knee, **robot.actuators}
    types = solution["joint_types"]
    # a joint whose actuator comes from its URDF <limit> alone (no table entry) has no drive
    return tuple(effective_drive(robot, table.get(types[j], Actuator())).reflected_inertia
                 for j in solution["joints"])


def perturbed_urdf(urdf: str, link: str, factor: float) -> str:
    """The URDF with the mass of ``link`` multiplied by ``factor`` (for
    checking that the comparisons can fail)."""
    import re

    start = urdf.index(f'<link name="{link}">')
    m = re.compile(r'<mass value="([^"]+)"/>').search(urdf, start)
    new = f'<mass value="{float(m.group(1)) * factor:.12g}"/>'
    return urdf[: m.start()] + new + urdf[m.end():]
