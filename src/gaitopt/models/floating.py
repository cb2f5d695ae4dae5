"""Three-dimensional rigid-body dynamics with a free-floating base (the paper's Section II:
base position p, posture φ, joint angles θ; N + 6 degrees of freedom), on casadi, by ADAM.

Coordinates: ``q = [x, y, z, roll, pitch, yaw, θ]``, the base link's origin in world (REP-103:
x forward, y left, z up) and its orientation as Z-Y-X Euler angles,
``R = R_z(yaw) R_y(pitch) R_x(roll)``, then the joint angles in URDF order; velocities
``v = q̇``.  With nq = nv the Hermite–Simpson defects, the bounds and the leg swap act on
plain vectors as in the planar model.  The parametrisation is singular at pitch = ±π/2
(``E`` below loses rank): the floating base's pitch bounds (problem/robot.py ``FLOATING``)
keep it 0.27 rad away, which no gait of an upright biped reaches.

ADAM's floating base uses the mixed representation: the base twist is ν = [ṗ; ω] with ω the
angular velocity in world.  For Z-Y-X angles ω = E(φ) φ̇ with
``E = [R_z R_y e_x, R_z e_y, e_z]``, so ν = P(q) v with ``P = diag(I₃, E, I_N)``, and the
equations of motion in q (eq. 1) are ADAM's premultiplied by Pᵀ:

    M_q = Pᵀ M P,    h_q = Pᵀ (h + M Ṗ v),    J_q = J P,    J̇_q v = J̇ ν + J Ṗ v,

Ṗ v = [0; Ė φ̇; 0].  The planar model is the special case y = roll = yaw = 0 (E's middle
column is then e_y: ω_y is the pitch rate).  Everything else (armature, springs, impact map,
forward dynamics, energies, the on-disk form) is :class:`~gaitopt.models.dynamics.PlanarDynamics`'s,
with 3-D points: their positions, Jacobians and J̇v have rows x, y, z.

Flat feet (``soles``: foot → (heel x, heel z, toe x, toe z, width) in the foot frame, config.Sole
with its ``width``): the foot is pinned flat by six independent rows, and its ground reaction is a
6-D wrench at the *sole point* c = o + R (0, 0, z_s), the foot frame's origin o carried down its
own z axis to the sole's plane (z_s the heel's z = the toe's):

    contact_pos = [c_x, c_y, c_z, R₃₂, −R₃₁, R₂₁]          (R the foot frame's rotation in world)
    contact_jac = [∂c/∂q; J_ω]                               (J_ω: the frame's angular velocity in world)

The last three position rows are the foot's roll, pitch and yaw to first order at R = I (their
rates there are ω_x, ω_y, ω_z); a foot lands with all six at (S, ±w, 0, 0, 0, 0) and is held by
J a + J̇v = 0, so its frame stays parallel to the world's while it bears weight and the wrench's
rows (f_x, f_y, f_z, m_x, m_y, m_z), world axes, moments about c, are also the foot frame's
(:data:`~gaitopt.models.dynamics.FLAT_3D`).  The generalised force is J_cᵀ f + J_ωᵀ m.
``sole_points`` gives the heel's and toe's world (x, z) on the sole's centre line, as the planar
model's (the side view draws them).
"""
from __future__ import annotations

import casadi as cs
import numpy as np

from .dynamics import FLAT_3D, POINT_3D, PlanarDynamics, function_name, shared_dynamics


def rotation(roll, pitch, yaw):
    """R = R_z(yaw) R_y(pitch) R_x(roll) (casadi SX or numbers)."""
    cr, sr, cp, sp, cy, sy = cs.cos(roll), cs.sin(roll), cs.cos(pitch), cs.sin(pitch), cs.cos(yaw), cs.sin(yaw)
    return cs.vertcat(
        cs.horzcat(cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr),
        cs.horzcat(sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr),
        cs.horzcat(-sp, cp * sr, cp * cr),
    )


def euler_rate_map(pitch, yaw):
    """E with ω (world) = E [roll˙, pitch˙, yaw˙]: columns R_z R_y e_x, R_z e_y, e_z."""
    cp, sp, cy, sy = cs.cos(pitch), cs.sin(pitch), cs.cos(yaw), cs.sin(yaw)
    return cs.vertcat(
        cs.horzcat(cy * cp, -sy, 0),
        cs.horzcat(sy * cp, cy, 0),
        cs.horzcat(-sp, 0, 1),
    )


def floating_base_transform(q):
    """4×4 homogeneous transform of the base link for q = [x, y, z, roll, pitch, yaw, ...]."""
    R = rotation(q[3], q[4], q[5])
    return cs.vertcat(cs.horzcat(R, q[0:3]), cs.horzcat(0, 0, 0, 1))


class FloatingDynamics(PlanarDynamics):
    """M, h, B and the points' 3-D kinematics as casadi Functions of ``q``, ``v`` (module
    docstring); the constructor, the armature and springs, the impact map and the numerics are
    :class:`PlanarDynamics`'s.

    >>> dyn = FloatingDynamics(urdf, joints=[...], points=["left_foot", "right_foot"])
    >>> dyn.M(q), dyn.h(q, v), dyn.point_pos["left_foot"](q)   # point_pos: (x, y, z)
    """

    BASE_DOF = 6          # x, y, z, roll, pitch, yaw
    force_dim = 3         # a force's (x, y, z); a point foot's contact is its (x, y, z)
    POINT_LAYOUT = POINT_3D
    FLAT_LAYOUT = FLAT_3D
    CACHE_PREFIX = "floating"

    def _velocity_map(self, q, v):
        """P(q) (6 + N) × nq with ν = P v, and Ṗ v."""
        n = self.n_joints
        E = euler_rate_map(q[4], q[5])
        P = cs.diagcat(cs.SX.eye(3), E, cs.SX.eye(n))
        rates = v[3:6]
        held = cs.SX.sym("w", 3)                  # E(φ) w with w held: its time derivative along φ˙
        Edot_w = cs.jtimes(cs.mtimes(E, held), q[3:6], rates)
        Edot_rates = cs.substitute(Edot_w, held, rates)
        Pdot_v = cs.vertcat(cs.SX.zeros(3), Edot_rates, cs.SX.zeros(n))
        return P, Pdot_v

    def _build(self) -> None:
        kd = self._kd
        n = self.n_joints
        q = cs.SX.sym("q", self.nq)
        v = cs.SX.sym("v", self.nq)
        H = self._base_transform(q)
        s, sd = q[6:], v[6:]
        P, Pdot_v = self._velocity_map(q, v)
        nu = cs.mtimes(P, v)
        M_full = kd.mass_matrix(H, s)
        h_full = kd.bias_force(H, s, nu[:6], sd)
        M = cs.mtimes([P.T, M_full, P])
        h = cs.mtimes(P.T, h_full + cs.mtimes(M_full, Pdot_v))
        opts = dict(cse=True)
        self.M_links = cs.Function("M", [q], [M], ["q"], ["M"], opts).expand()
        self.h_links = cs.Function("h", [q, v], [h], ["q", "v"], ["h"], opts).expand()
        self.B = np.vstack([np.zeros((6, n)), np.eye(n)])
        self.point_pos, self.point_jac, self.point_jdotv = {}, {}, {}
        for name in self.points:
            T = kd.forward_kinematics(name, H, s)
            J_nu = kd.jacobian(name, H, s)[0:3, :]
            Jd_nu = kd.jacobian_dot(name, H, s, nu[:6], sd)[0:3, :]
            J = cs.mtimes(J_nu, P)
            jdv = cs.mtimes(Jd_nu, nu) + cs.mtimes(J_nu, Pdot_v)
            self.point_pos[name] = cs.Function(function_name("pos", name), [q], [self._position(T)], opts).expand()
            self.point_jac[name] = cs.Function(function_name("J", name), [q], [J], opts).expand()
            self.point_jdotv[name] = cs.Function(function_name("Jdv", name), [q, v], [jdv], opts).expand()
        com = kd.CoM_position(H, s)
        self._finish_build(q, v, M, com[0:3], com[2])

    def _contacts(self, q, v) -> None:
        """The point feet's contacts (their points) or the flat feet's six rows and wrench Jacobian
        (module docstring), in the symbols q, v (v = q̇: J̇v = ∂(J v)/∂q v)."""
        self.contact_pos, self.contact_jac, self.contact_jdotv = (dict(d) for d in (
            self.point_pos, self.point_jac, self.point_jdotv))
        self.sole_points = {}
        if not self.soles:
            return
        opts = dict(cse=True)
        H = self._base_transform(q)
        s = q[self.BASE_DOF:]
        P, _ = self._velocity_map(q, v)
        for foot, sole in self.soles:
            hx, hz, tx, tz = sole[:4]
            T = self._kd.forward_kinematics(foot, H, s)
            R, o = T[0:3, 0:3], T[0:3, 3]
            c = o + cs.mtimes(R, cs.DM([0.0, 0.0, hz]))
            heel, toe = (o + cs.mtimes(R, cs.DM([x, 0.0, z])) for x, z in ((hx, hz), (tx, tz)))
            J_w = cs.mtimes(self._kd.jacobian(foot, H, s)[3:6, :], P)
            self._contact(foot, q, v, cs.vertcat(c, R[2, 1], -R[2, 0], R[1, 0]),
                          cs.vertcat(cs.jacobian(c, q), J_w))
            self.sole_points[foot] = cs.Function(function_name("sole", foot), [q], [
                cs.vertcat(heel[0], heel[2], toe[0], toe[2])], opts).expand()

    def _base_transform(self, q):
        return floating_base_transform(q)

    @staticmethod
    def _position(T):
        """A frame's world position: (x, y, z)."""
        return T[0:3, 3]


def floating_dynamics(urdf: str, joints: tuple[str, ...], points: tuple[str, ...],
                      gravity: float = 9.81, armature=(), springs=(), soles=()) -> FloatingDynamics:
    """A shared FloatingDynamics per model, kept on disk like
    :func:`~gaitopt.models.dynamics.planar_dynamics`'s (``soles``: flat feet, module docstring)."""
    return shared_dynamics(FloatingDynamics, urdf, joints, points, gravity, armature, springs, soles)
