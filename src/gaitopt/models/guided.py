"""The 3-D floating-base model held in its sagittal plane by an ideal guide
(``robot.base = "floating"`` with ``robot.lateral = "guided"``).

The guide fixes the base's lateral coordinates y, roll and yaw at 0, as a planarising boom
does.  It is written by elimination: the configuration is ``q = [x, z, pitch, θ]`` and the
floating model's (models/floating.py) configuration ``E q = [x, 0, z, 0, pitch, 0, θ]``, so

    M = Eᵀ M₃(E q) E,    h = Eᵀ h₃(E q, E v),    point (x, z) = rows x, z of p₃(E q),
    J = rows x, z of J₃(E q) E,    J̇v = rows x, z of J̇₃v(E q, E v),

every Function composed from the 3-D model's own (its Euler-rate map included: with
roll = yaw = 0 its pitch column is e_y), none from the planar model's (models/dynamics.py).
The eliminated rows of the 3-D equations of motion are the guide's reaction, the generalised
forces it applies along y, roll and yaw (:meth:`GuidedDynamics.guide_wrench`):

    λ = Sᵀ (M₃ E a + h₃ − B₃ τ − Σ J₃ᵀ [f_x, 0, f_z]),    S selecting y, roll, yaw.

The foot's lateral force is the guide's to carry (it is indeterminate beside λ), so the
contact is the planar one: (f_x, f_z) in the cone |f_x| ≤ μ f_z.  A joint not about the pitch
axis is locked (as with the planar base), so the feet keep their lateral positions.
"""
from __future__ import annotations

from functools import cached_property

import casadi as cs
import numpy as np

from .dynamics import PlanarDynamics, function_name
from .floating import floating_dynamics

LATERAL = (1, 3, 5)       # y, roll, yaw in the floating model's q
IN_PLANE = (0, 2, 4)      # x, z, pitch


def embedding(n_joints: int) -> np.ndarray:
    """E ((6 + n) × (3 + n)): the guided q into the floating model's q."""
    E = np.zeros((6 + n_joints, 3 + n_joints))
    for i, row in enumerate(IN_PLANE):
        E[row, i] = 1.0
    E[6:, 3:] = np.eye(n_joints)
    return E


class GuidedDynamics(PlanarDynamics):
    """M, h, B and the points' (x, z) kinematics of the guided 3-D model (module docstring), with
    the planar model's interface: the transcription, verification and outputs are the plane's."""

    CACHE_PREFIX = "guided"

    @staticmethod
    def SOURCES() -> tuple[str, ...]:
        from . import floating

        return (floating.__file__,)

    @cached_property
    def floating(self):
        """The 3-D model without armature or springs (they act on the joints' rows alone)."""
        return floating_dynamics(self.urdf, self.joints, self.points, self.gravity)

    def _build(self) -> None:
        fl = self.floating
        n = self.n_joints
        E = cs.DM(embedding(n))
        q = cs.SX.sym("q", self.nq)
        v = cs.SX.sym("v", self.nq)
        Q, V = cs.mtimes(E, q), cs.mtimes(E, v)
        M = cs.mtimes([E.T, fl.M_links(Q), E])
        h = cs.mtimes(E.T, fl.h_links(Q, V))
        opts = dict(cse=True)
        self.M_links = cs.Function("M", [q], [M], ["q"], ["M"], opts).expand()
        self.h_links = cs.Function("h", [q, v], [h], ["q", "v"], ["h"], opts).expand()
        self.B = np.vstack([np.zeros((3, n)), np.eye(n)])
        self.point_pos, self.point_jac, self.point_jdotv = {}, {}, {}
        xz = [0, 2]
        for name in self.points:
            pos = fl.point_pos[name](Q)[xz]
            J = cs.mtimes(fl.point_jac[name](Q), E)[xz, :]
            jdv = fl.point_jdotv[name](Q, V)[xz]
            self.point_pos[name] = cs.Function(function_name("pos", name), [q], [pos], opts).expand()
            self.point_jac[name] = cs.Function(function_name("J", name), [q], [J], opts).expand()
            self.point_jdotv[name] = cs.Function(function_name("Jdv", name), [q, v], [jdv], opts).expand()
        com = fl.com(Q)
        self._finish_build(q, v, M, cs.vertcat(com[0], com[2]), com[2])

    def guide_wrench(self, q, v, a, tau, f=None, contacts=()) -> np.ndarray:
        """The guide's reaction (y force in N; roll and yaw generalised moments in N m) at one
        state: the 3-D equations of motion's lateral rows with the contact forces ``f`` ((x, z)
        per contact in ``contacts``) applied, f_y = 0.  Armature and springs act on the joints'
        rows only, so the 3-D model without them gives the lateral rows."""
        fl = self.floating
        E = embedding(self.n_joints)
        Q, V, A = E @ np.asarray(q, float), E @ np.asarray(v, float), E @ np.asarray(a, float)
        res = np.array(fl.M_links(Q)) @ A + np.array(fl.h_links(Q, V)).ravel() - fl.B @ np.asarray(tau, float)
        f = np.zeros(0) if f is None else np.asarray(f, float).ravel()
        for j, c in enumerate(contacts):
            fxyz = np.array([f[2 * j], 0.0, f[2 * j + 1]])
            res = res - np.array(fl.point_jac[c](Q)).T @ fxyz
        return res[list(LATERAL)]


def guided_dynamics(urdf: str, joints: tuple[str, ...], points: tuple[str, ...],
                    gravity: float = 9.81, armature=(), springs=()) -> GuidedDynamics:
    """A shared GuidedDynamics per model, kept on disk like the planar and floating ones."""
    from .dynamics import shared_dynamics

    return shared_dynamics(GuidedDynamics, urdf, joints, points, gravity, armature, springs)
