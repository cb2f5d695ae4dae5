"""Sagittal-plane rigid-body dynamics on casadi, computed by ADAM.

This is the only module that imports ADAM.  It exposes the paper's eq. (1),
``M(q) v̇ + h(q, v) = B τ + Jᵀ f``, for a floating-base robot projected onto
the sagittal plane: generalised coordinates ``q = [x, z, pitch, θ]`` (base
link origin in world x, z and its rotation about +y, then the actuated joint
angles in URDF order) and velocities ``v = q̇``.

ADAM's floating base uses the mixed representation (base linear velocity in
world, angular velocity in world), so planar velocities map to its 6-D base
twist by a constant selection ``P`` (x→vx, z→vz, pitch→ωy) and the projection
``Pᵀ M P``, ``Pᵀ h`` is exact for motion restricted to the plane.

The drives' reflected rotor inertia (``armature``, G² J_m per joint: config.Drive) is added to
the joints' diagonal entries, as Pinocchio's and MuJoCo's *armature*:
``M(q) = M_links(q) + diag(0 for the base, armature)``.  ADAM gives ``M_links`` (and is
cached on disk as such, valid for every armature); ``M``, the kinetic energy, the impact map,
:meth:`PlanarDynamics.forward` and everything else built on ``M`` use the total.  The
armature is constant, so ``h`` has no term of it.

Parallel springs (``springs``, per joint a stiffness k and rest angle θ_0: config.Actuator
``spring_stiffness``, ``spring_rest_angle``) act on the link beside the drive's torque τ,
τ_spring = −k (θ − θ_0); they are written into the bias force and the potential energy,
``h = h_links + [0; k ⊙ (θ − θ_0)]``, ``V = V_links + Σ ½ k (θ − θ_0)²``, so that
``M v̇ + h = B τ + Jᵀ f`` keeps τ the drive's torque, and everything built on ``h`` and the
energy (the forward dynamics, the verification's re-integration and energy balance) has them.

Contacts.  Each foot frame of ``points`` is a point (``point_pos``, ``point_jac``, ``point_jdotv``:
its (x, z)) and a *contact*: the coordinates a pinned foot holds still (``contact_pos``,
``contact_jac``, ``contact_jdotv``; ``contact_dim`` rows, :class:`ContactLayout` says which are
tangential and which normal).  A point foot's contact is its point.  A foot with a sole
(``soles``: foot → heel (x, z) and toe (x, z) in the foot frame, config.Sole) is a *flat foot*:
its contact is the heel's x and z and the toe's z (three independent rows for the foot's three
planar degrees of freedom), its force rows (F_x at the heel, F_z at the heel, F_z at the toe),
and ``sole_points`` gives the heel's and toe's world (x, z).  The impact maps, the pinned
dynamics and everything that pins a foot use the contact's rows.  A flat foot on its heel or its
toe alone (problem/schedule.py: a phase's pivot) has its own contact key, ``FOOT@heel`` (the same
rows, the toe's z released) or ``FOOT@toe`` (the toe's x, the heel's z, the toe's z: the heel's z
released), and ``active_rows`` says which rows hold it; the released row's force is zero.
"""
from __future__ import annotations

import hashlib
import json
import os
import re
from dataclasses import dataclass
from functools import cached_property, lru_cache
from pathlib import Path

import casadi as cs
import numpy as np

from .. import diskcache

_PLANE = (0, 2, 4)  # indices of vx, vz, ωy in ADAM's 6-D base twist


def function_name(prefix: str, frame: str) -> str:
    """A casadi Function name for ``frame`` (:func:`valid_function_name` of ``prefix_frame``)."""
    return valid_function_name(f"{prefix}_{frame}")


def valid_function_name(name: str) -> str:
    """``name`` as casadi takes a Function's name (a letter first, then letters, digits and single
    underscores): a name with ``. - /`` (a URDF's names may hold them) or ``__`` gets them replaced
    by single underscores and a short hash of the name appended, so that two names stay apart."""
    if cs.Function.check_name(name):
        return name
    clean = re.sub(r"_+", "_", re.sub(r"[^A-Za-z0-9]", "_", name)).strip("_")
    if not clean[:1].isalpha():
        clean = "f_" + clean
    return f"{clean}_{hashlib.sha1(name.encode()).hexdigest()[:8]}"


@dataclass(frozen=True)
class ContactLayout:
    """The rows of one contact's force (and of its pinned coordinates): ``dim`` rows, of which
    ``tangent`` are along the ground and ``normal`` normal to it (each ≥ 0 for a unilateral
    contact).  ``total`` maps them to the force on the robot (x, z; in 3-D x, y, z): the sum of
    the tangential rows per axis and of the normal rows."""

    dim: int
    tangent: tuple[int, ...]
    normal: tuple[int, ...]
    moment: tuple[int, ...] = ()     # a 3-D flat foot's moment rows (m_x, m_y, m_z: transcription/wrench.py)

    @property
    def total(self) -> np.ndarray:
        """(force axes) × dim: the contact's rows summed to its force on the robot."""
        out = np.zeros((len(self.tangent) + 1, self.dim))
        for i, r in enumerate(self.tangent):
            out[i, r] = 1.0
        out[-1, list(self.normal)] = 1.0
        return out


POINT_PLANAR = ContactLayout(2, (0,), (1,))         # (F_x, F_z)
POINT_3D = ContactLayout(3, (0, 1), (2,))           # (F_x, F_y, F_z)
FLAT_PLANAR = ContactLayout(3, (0,), (1, 2))        # (F_x at the heel, F_z at the heel, F_z at the toe)
FLAT_3D = ContactLayout(6, (0, 1), (2,), (3, 4, 5))  # a wrench at the sole point (models/floating.py)


PIVOTS = ("heel", "toe")    # what of a flat foot may touch the ground alone (problem/schedule.py)


def contact_key(foot: str, pivot: str = "") -> str:
    """The contact functions' key of ``foot`` touching the ground with ``pivot``: the foot's own
    name for the whole sole (or a point foot), ``FOOT@heel`` or ``FOOT@toe`` for a flat foot
    rotating about its heel or toe."""
    return f"{foot}@{pivot}" if pivot else foot


def split_key(key: str) -> tuple[str, str]:
    """(foot, pivot) of a contact key (:func:`contact_key`; pivot "" for the whole foot)."""
    foot, _, pivot = key.partition("@")
    return foot, pivot


def base_transform(q):
    """4×4 homogeneous transform of the base link for q = [x, z, pitch, ...]."""
    c, s = cs.cos(q[2]), cs.sin(q[2])
    return cs.vertcat(
        cs.horzcat(c, 0, s, q[0]),
        cs.horzcat(0, 1, 0, 0),
        cs.horzcat(-s, 0, c, q[1]),
        cs.horzcat(0, 0, 0, 1),
    )


def _twist(v):
    z = cs.SX(0)
    return cs.vertcat(v[0], z, v[1], z, v[2], z)


@dataclass
class PlanarDynamics:
    """M, h, B, contact-point kinematics (position, Jacobian, J̇v) as casadi
    Functions of planar ``q`` and ``v`` for the named point frames.

    ``armature`` (kg m² per joint, in ``joints`` order; empty: all zero) is added to the
    joints' diagonal of the mass matrix: ``M`` is the total, ``M_links`` ADAM's links alone
    (:meth:`mass_matrix` adds any armature, numbers or casadi symbols, to it).
    ``springs`` (per joint (k N m/rad, θ_0 rad); empty: none) are in ``h`` and ``potential``;
    ``h_links`` and ``potential_links`` are the links' alone (:meth:`spring_bias` adds any
    springs to ``h_links``).

    >>> dyn = PlanarDynamics(urdf, joints=["left_hip", ...], points=["left_foot", "right_foot"])
    >>> dyn.M(q), dyn.h(q, v), dyn.point_pos["left_foot"](q)
    """

    urdf: str
    joints: tuple[str, ...]
    points: tuple[str, ...]
    gravity: float = 9.81
    armature: tuple[float, ...] = ()
    springs: tuple[tuple[float, float], ...] = ()
    soles: tuple = ()     # ((foot, (heel x, heel z, toe x, toe z)), ...): flat feet; empty: point feet

    BASE_DOF = 3          # x, z, pitch
    force_dim = 2         # a force's (x, z)
    POINT_LAYOUT = POINT_PLANAR
    FLAT_LAYOUT = FLAT_PLANAR
    CACHE_PREFIX = "planar"

    @property
    def layout(self) -> ContactLayout:
        """Every contact's rows (the robot's feet are all point feet or all flat)."""
        return self.FLAT_LAYOUT if self.soles else self.POINT_LAYOUT

    @property
    def contact_dim(self) -> int:
        """Rows of one contact's force and pinned coordinates (:attr:`layout`)."""
        return self.layout.dim

    @staticmethod
    def SOURCES() -> tuple[str, ...]:
        """Source files besides this module's and the class's own that the model is built from."""
        return ()

    def __post_init__(self):
        self.joints = tuple(self.joints)
        self.points = tuple(self.points)
        self.soles = sole_tuple(self.soles)
        self.n_joints = len(self.joints)
        self.nq = self.BASE_DOF + self.n_joints
        self.armature = joint_armature(self.armature, self.n_joints)
        self.springs = joint_springs(self.springs, self.n_joints)
        self._build()
        self._add_armature()

    @cached_property
    def _kd(self):
        from adam.casadi import KinDynComputations   # local: keep ADAM behind this module

        return KinDynComputations(
            self.urdf, list(self.joints), gravity=np.array([0, 0, -self.gravity, 0, 0, 0]),
            f_opts=dict(cse=True))

    # ------------------------------------------------------------ on-disk form
    FUNCTIONS = ("M_links", "h_links", "com", "kinetic_links", "potential_links")
    PER_POINT = ("point_pos", "point_jac", "point_jdotv", "impact_map_links", "contact_pos", "contact_jac",
                 "contact_jdotv")

    def to_json(self) -> str:
        """The model's casadi Functions without the armature (ADAM's links alone, valid for every
        armature), serialised (casadi's own format), with its numbers and its links' drawing
        frames (``link_points``: the views draw from the cached model without ADAM, 0.5 s less
        per view command)."""
        d = {"nq": self.nq, "n_joints": self.n_joints, "total_mass": self.total_mass,
             "B": self.B.tolist(), "functions": {k: getattr(self, k).serialize() for k in self.FUNCTIONS},
             "per_point": {k: {p: f.serialize() for p, f in getattr(self, k).items()} for k in self.PER_POINT},
             "sole_points": {p: f.serialize() for p, f in self.sole_points.items()},
             "link_points": {name: f.serialize() for name, f in self.link_points.items()}}
        return json.dumps(d)

    @classmethod
    def from_json(cls, text: str, urdf: str, joints, points, gravity: float, armature=(),
                  springs=(), soles=()) -> "PlanarDynamics":
        """The model :meth:`to_json` wrote, without ADAM, with ``armature`` and ``springs`` added."""
        d = json.loads(text)
        self = cls.__new__(cls)
        self.urdf, self.joints, self.points, self.gravity = urdf, tuple(joints), tuple(points), float(gravity)
        self.soles = sole_tuple(soles)
        self.nq, self.n_joints, self.total_mass = int(d["nq"]), int(d["n_joints"]), float(d["total_mass"])
        if self.n_joints != len(self.joints):
            raise ValueError("cached model has other joints")
        self.armature = joint_armature(armature, self.n_joints)
        self.springs = joint_springs(springs, self.n_joints)
        self.B = np.array(d["B"], float)
        for k in cls.FUNCTIONS:
            setattr(self, k, cs.Function.deserialize(d["functions"][k]))
        for k in cls.PER_POINT:
            setattr(self, k, {p: cs.Function.deserialize(f) for p, f in d["per_point"][k].items()})
        self.sole_points = {p: cs.Function.deserialize(f) for p, f in d["sole_points"].items()}
        self.__dict__["link_points"] = {name: cs.Function.deserialize(f) for name, f in d["link_points"].items()}
        self._q_sym, self._v_sym = cs.SX.sym("q", self.nq), cs.SX.sym("v", self.nq)
        if set(self.point_pos) != set(self.points):
            raise ValueError("cached model has other points")
        self._add_armature()
        return self

    # ------------------------------------------------------------------ build
    def _build(self) -> None:
        """ADAM's links alone: ``M_links``, ``h_links``, the points' kinematics, ``impact_map_links``,
        ``com``, ``kinetic_links``, ``potential_links`` (:meth:`_add_armature` then adds the armature
        and the springs)."""
        kd = self._kd
        n = self.n_joints
        q = cs.SX.sym("q", self.nq)
        v = cs.SX.sym("v", self.nq)
        H = base_transform(q)
        s, sd = q[3:], v[3:]
        sel = list(_PLANE) + [6 + i for i in range(n)]
        M_full = kd.mass_matrix(H, s)
        h_full = kd.bias_force(H, s, _twist(v), sd)
        M = M_full[sel, sel]
        h = h_full[sel]
        opts = dict(cse=True)
        self.M_links = cs.Function("M", [q], [M], ["q"], ["M"], opts).expand()
        self.h_links = cs.Function("h", [q, v], [h], ["q", "v"], ["h"], opts).expand()
        self.B = np.vstack([np.zeros((3, n)), np.eye(n)])
        self.point_pos, self.point_jac, self.point_jdotv = {}, {}, {}
        for name in self.points:
            T = kd.forward_kinematics(name, H, s)
            pos = cs.vertcat(T[0, 3], T[2, 3])
            J = kd.jacobian(name, H, s)[[0, 2], sel]
            Jd = kd.jacobian_dot(name, H, s, _twist(v), sd)[[0, 2], sel]
            self.point_pos[name] = cs.Function(function_name("pos", name), [q], [pos], opts).expand()
            self.point_jac[name] = cs.Function(function_name("J", name), [q], [J], opts).expand()
            self.point_jdotv[name] = cs.Function(function_name("Jdv", name), [q, v], [cs.mtimes(Jd, v)], opts).expand()
        com = kd.CoM_position(H, s)
        self._finish_build(q, v, M, cs.vertcat(com[0], com[2]), com[2])

    def _finish_build(self, q, v, M, com, com_height) -> None:
        """What every base shares, from the links' mass matrix ``M`` and the centre of mass
        (``com`` as reported, ``com_height`` its z) in the symbols q, v: ``impact_map_links``,
        ``com``, ``total_mass``, ``kinetic_links``, ``potential_links``."""
        opts = dict(cse=True)
        self._contacts(q, v)
        # the perfectly inelastic impact at each contact (Appendix, eqs. 48–50), written once:
        # M (v⁺ − v⁻) = Jᵀ Λ, J v⁺ = 0  ⇒  v⁺ = v⁻ − M⁻¹Jᵀ (J M⁻¹Jᵀ)⁻¹ J v⁻
        self.impact_map_links = {name: self._impact_function(name, M, q, v) for name in self.points}
        self.com = cs.Function("com", [q], [com], opts).expand()
        self.total_mass = float(self._kd.get_total_mass())
        ke = 0.5 * cs.mtimes([v.T, M, v])
        pe = self.total_mass * self.gravity * com_height
        self.kinetic_links = cs.Function("kinetic", [q, v], [ke], opts).expand()
        self.potential_links = cs.Function("potential", [q], [pe], opts).expand()
        # joint-space frames of every link (for drawing) are in ``link_points``
        self._q_sym, self._v_sym = q, v

    def _contacts(self, q, v) -> None:
        """``contact_pos``, ``contact_jac``, ``contact_jdotv`` of every foot (a point foot's: its
        point's Functions) and ``sole_points`` of the flat ones (module docstring), in the symbols
        q, v.  A sole point is the foot frame's origin plus its rotation times the point's offset;
        the planar v is q̇, so J = ∂p/∂q and J̇v = ∂(J v)/∂q v."""
        self.contact_pos, self.contact_jac, self.contact_jdotv = (dict(d) for d in (
            self.point_pos, self.point_jac, self.point_jdotv))
        self.sole_points = {}
        if not self.soles:
            return
        opts = dict(cse=True)
        H = self._base_transform(q)
        s = q[self.BASE_DOF:]
        for foot, (hx, hz, tx, tz) in self.soles:
            T = self._kd.forward_kinematics(foot, H, s)
            R, o = T[0:3, 0:3], T[0:3, 3]
            heel, toe = (o + cs.mtimes(R, cs.DM([x, 0.0, z])) for x, z in ((hx, hz), (tx, tz)))
            self._contact(foot, q, v, cs.vertcat(heel[0], heel[2], toe[2]))
            self.sole_points[foot] = cs.Function(function_name("sole", foot), [q], [
                cs.vertcat(heel[0], heel[2], toe[0], toe[2])], opts).expand()
            # the foot on its heel: the same rows, the toe's z free; on its toe: the toe's x
            # replaces the heel's (the tangential force acts at the point on the ground)
            for pivot, first in (("heel", heel[0]), ("toe", toe[0])):
                self._contact(contact_key(foot, pivot), q, v, cs.vertcat(first, heel[2], toe[2]))

    def _contact(self, key: str, q, v, pos, J=None) -> None:
        """Contact ``key``'s Functions of q (and v): its pinned coordinates ``pos``, their Jacobian
        ``J`` (default ∂pos/∂q) and J̇v = ∂(J v)/∂q v (the planar v is q̇)."""
        opts = dict(cse=True)
        J = cs.jacobian(pos, q) if J is None else J
        jdv = cs.mtimes(cs.jacobian(cs.mtimes(J, v), q), v)
        self.contact_pos[key] = cs.Function(function_name("contact", key), [q], [pos], opts).expand()
        self.contact_jac[key] = cs.Function(function_name("Jc", key), [q], [J], opts).expand()
        self.contact_jdotv[key] = cs.Function(function_name("Jcdv", key), [q, v], [jdv], opts).expand()

    def active_rows(self, key: str) -> tuple[int, ...]:
        """The rows of contact ``key`` that hold the foot: all of the layout's, but for a flat foot
        on its heel (heel x, heel z) or toe (toe x, toe z): rows 0 and 1, or 0 and 2 (module
        docstring).  The force of the others is zero; their point is off the ground."""
        pivot = split_key(key)[1]
        return {"": tuple(range(self.contact_dim)), "heel": (0, 1), "toe": (0, 2)}[pivot]

    def lifted_row(self, key: str) -> int | None:
        """The pinned-coordinate row of the sole point off the ground (the toe's z on the heel,
        the heel's z on the toe; None for a whole foot)."""
        return {"": None, "heel": 2, "toe": 1}[split_key(key)[1]]

    def _impact_function(self, name: str, M, q, v) -> cs.Function:
        """The perfectly inelastic impact at point ``name`` (Appendix, eqs. 48–50) for the mass
        matrix expression ``M`` of the symbols q, v:
        M (v⁺ − v⁻) = Jᵀ Λ, J v⁺ = 0  ⇒  v⁺ = v⁻ − M⁻¹Jᵀ (J M⁻¹Jᵀ)⁻¹ J v⁻ (J the contact's
        Jacobian: a flat foot lands flat, heel and toe at once)."""
        J = self.contact_jac[name](q)
        MiJt = cs.solve(M, J.T)
        lam = -cs.solve(cs.mtimes(J, MiJt), cs.mtimes(J, v))
        v_plus = v + cs.mtimes(MiJt, lam)
        return cs.Function(function_name("impact", name), [q, v], [v_plus, lam], ["q", "v_minus"],
                           ["v_plus", "impulse"], dict(cse=True)).expand()

    def mass_matrix(self, q, armature=None):
        """``M_links(q) + diag(0 for the base, armature)``: the total mass matrix for any armature
        (a vector of n_joints numbers or casadi symbols, e.g. an NLP parameter; None: this
        model's)."""
        arm = self.armature if armature is None else armature
        if isinstance(arm, (tuple, list, np.ndarray)):
            arm = cs.DM(np.asarray(arm, float).reshape(-1, 1))
        nb = self.nq - self.n_joints
        return self.M_links(q) + cs.diag(cs.vertcat(cs.DM.zeros(nb, 1), arm))

    def spring_bias(self, q, stiffness=None, rest=None):
        """The springs' share of the bias force, ``[0 for the base; k ⊙ (θ − θ_0)]`` (minus
        their torque on the links), for any stiffness and rest angles (n_joints numbers or casadi
        expressions each; None: this model's)."""
        def column(values, i):
            if values is None:
                values = [s[i] for s in self.springs]
            if isinstance(values, (tuple, list, np.ndarray)):
                return cs.DM(np.asarray(values, float).reshape(-1, 1))
            return values
        nb = self.nq - self.n_joints
        k, rest = column(stiffness, 0), column(rest, 1)
        return cs.vertcat(cs.DM.zeros(nb, 1), k * (q[nb:] - rest))

    def _add_springs(self) -> None:
        """``h`` and ``potential`` with the springs (the links' own Functions when there are none)."""
        if not any(k for k, _ in self.springs):
            self.h, self.potential = self.h_links, self.potential_links
            return
        q, v = self._q_sym, self._v_sym
        nb = self.nq - self.n_joints
        opts = dict(cse=True)
        self.h = cs.Function("h", [q, v], [self.h_links(q, v) + self.spring_bias(q)], ["q", "v"], ["h"],
                             opts).expand()
        k = cs.DM([s[0] for s in self.springs])
        stretch = q[nb:] - cs.DM([s[1] for s in self.springs])
        self.potential = cs.Function("potential", [q], [self.potential_links(q) + 0.5 * cs.dot(k, stretch ** 2)],
                                     opts).expand()

    def _add_armature(self) -> None:
        """``M``, ``kinetic`` and ``impact_map`` with the armature (ADAM's own Functions, the same
        objects, when it is zero); ``h`` and ``potential`` with the springs (:meth:`_add_springs`)."""
        self._add_springs()
        if not any(self.armature):
            self.M, self.kinetic, self.impact_map = self.M_links, self.kinetic_links, dict(self.impact_map_links)
            return
        q, v = self._q_sym, self._v_sym
        opts = dict(cse=True)
        M = self.mass_matrix(q)
        self.M = cs.Function("M", [q], [M], ["q"], ["M"], opts).expand()
        ke = self.kinetic_links(q, v) + 0.5 * cs.dot(cs.DM(self.armature), v[self.nq - self.n_joints:] ** 2)
        self.kinetic = cs.Function("kinetic", [q, v], [ke], opts).expand()
        self.impact_map = {name: self._impact_function(name, M, q, v) for name in self.points}

    def _base_transform(self, q):
        """The base link's 4×4 transform for q (the planar base's; models/floating.py has its own)."""
        return base_transform(q)

    @staticmethod
    def _position(T):
        """A frame's world position as this model reports points: (x, z) in the plane."""
        return cs.vertcat(T[0, 3], T[2, 3])

    @cached_property
    def link_points(self) -> dict[str, cs.Function]:
        """World position (:meth:`_position`) of every link frame origin, for drawing stick figures."""
        H = self._base_transform(self._q_sym)
        s = self._q_sym[self.BASE_DOF:]
        out = {}
        for link in self._kd.rbdalgos.model.links:
            name = link if isinstance(link, str) else getattr(link, "name", str(link))
            try:
                T = self._kd.forward_kinematics(name, H, s)
            except Exception:  # noqa: BLE001 - frames ADAM cannot place are skipped
                continue
            out[name] = cs.Function(function_name("p", name), [self._q_sym], [self._position(T)]).expand()
        return out

    # ------------------------------------------------------------ numerics
    def forward(self, q, v, tau, contact: str | None = None):
        """Accelerations (and contact force) of eq. (6)/(8) in numpy.

        With ``contact`` the point is pinned: solves
        ``[M −Jᵀ; J 0][a; f] = [Bτ − h; −J̇v]``.  Returns (a, f) with f = 0
        in flight."""
        if contact is None:
            M = np.array(self.M(q))
            rhs = self.B @ np.asarray(tau, float) - np.array(self.h(q, v)).ravel()
            return np.linalg.solve(M, rhs), np.zeros(self.contact_dim)
        M, h, J, jdv = (np.array(o) for o in self._pinned_terms(contact)(q, v))
        rhs = self.B @ np.asarray(tau, float) - h.ravel()
        jdv = jdv.ravel()
        K = np.block([[M, -J.T], [J, np.zeros((J.shape[0], J.shape[0]))]])
        sol = np.linalg.solve(K, np.concatenate([rhs, -jdv]))
        return sol[: self.nq], sol[self.nq:]

    def impact(self, q, v_minus, contact: str):
        """Perfectly inelastic impact at ``contact`` (Appendix, eqs. 48–50):
        ``impact_map`` evaluated.  Returns (v_plus, impulse) with J v⁺ = 0 and
        M (v⁺ − v⁻) = Jᵀ Λ."""
        if split_key(contact)[1]:          # a flat foot landing on its heel or toe
            return self.impact_pinned(q, v_minus, (contact,))
        v_plus, lam = self.impact_map[contact](q, v_minus)
        return np.array(v_plus).ravel(), np.array(lam).ravel()

    def impact_pinned(self, q, v_minus, contacts) -> tuple[np.ndarray, np.ndarray]:
        """Perfectly inelastic impact with every point of ``contacts`` at rest afterwards (the
        landing foot and any foot that stays on the ground): ``M (v⁺ − v⁻) = Jᵀ Λ``, ``J v⁺ = 0``
        with J the points' Jacobians stacked, solved as one system.  Returns (v_plus, impulse),
        the impulse 2 rows per contact in ``contacts``' order.  One contact: :meth:`impact`'s
        numbers."""
        contacts = (contacts,) if isinstance(contacts, str) else tuple(contacts)
        M = np.array(self.M(q))
        rows = [[self.contact_dim * j + r for r in self.active_rows(c)] for j, c in enumerate(contacts)]
        J = np.vstack([np.array(self.contact_jac[c](q))[list(self.active_rows(c))] for c in contacts])
        k = J.shape[0]
        A = np.block([[M, -J.T], [J, np.zeros((k, k))]])
        sol = np.linalg.solve(A, np.concatenate([M @ np.asarray(v_minus, float), np.zeros(k)]))
        impulse = np.zeros(self.contact_dim * len(contacts))     # a pivot's lifted row: zero
        impulse[[r for rr in rows for r in rr]] = sol[self.nq:]
        return sol[:self.nq], impulse

    def _pinned_terms(self, contact: str):
        """M, h, J and J̇v at (q, v) in one call (the same functions, called by one MX function:
        the same numbers as four calls, a quarter of the Python-to-casadi crossings)."""
        made = self.__dict__.setdefault("_pinned", {})
        if contact not in made:
            q, v = cs.MX.sym("q", self.nq), cs.MX.sym("v", self.nq)
            made[contact] = cs.Function(function_name("pinned", contact), [q, v],
                                        [self.M(q), self.h(q, v), self.contact_jac[contact](q),
                                         self.contact_jdotv[contact](q, v)])
        return made[contact]

    def energy(self, q, v) -> float:
        return float(self.kinetic(q, v)) + float(self.potential(q))


def joint_armature(armature, n_joints: int) -> tuple[float, ...]:
    """``armature`` as n_joints floats (kg m², each finite and ≥ 0); empty: all zero."""
    arm = tuple(float(a) for a in armature) if armature is not None else ()
    if not arm:
        return (0.0,) * n_joints
    if len(arm) != n_joints or not all(np.isfinite(a) and a >= 0 for a in arm):
        raise ValueError(f"armature must be {n_joints} finite values >= 0 (kg m^2), got {arm!r}")
    return tuple(a + 0.0 for a in arm)             # + 0.0: -0.0 is 0.0, one cache entry


def joint_springs(springs, n_joints: int) -> tuple[tuple[float, float], ...]:
    """``springs`` as n_joints (stiffness ≥ 0, rest angle) pairs of finite floats; empty: none.
    A joint without stiffness gets rest angle 0 (one model for every unused rest angle)."""
    pairs = tuple((float(k), float(r)) for k, r in springs) if springs is not None else ()
    if not pairs:
        return ((0.0, 0.0),) * n_joints
    if len(pairs) != n_joints or not all(np.isfinite(k) and k >= 0 and np.isfinite(r) for k, r in pairs):
        raise ValueError(f"springs must be {n_joints} (stiffness >= 0, rest angle) pairs, got {pairs!r}")
    return tuple((k + 0.0, r + 0.0) if k else (0.0, 0.0) for k, r in pairs)


def sole_tuple(soles) -> tuple:
    """``soles`` (a mapping or pairs foot → (heel x, heel z, toe x, toe z)) as sorted pairs of floats."""
    items = soles.items() if isinstance(soles, dict) else (soles or ())
    return tuple(sorted((str(f), tuple(float(x) + 0.0 for x in s)) for f, s in items))


def planar_dynamics(urdf: str, joints: tuple[str, ...], points: tuple[str, ...],
                    gravity: float = 9.81, armature=(), springs=(), soles=()) -> PlanarDynamics:
    """A shared PlanarDynamics per model (URDF text, joints, points, gravity, armature, springs:
    an empty armature is all zeros, empty springs none, the same model): building one takes about 0.1 s, which a
    process that solves the same robot many times pays once.  Its Functions are immutable;
    what is cached on it (``link_points``, the verifier's right-hand sides) depends on the
    model only.

    Also kept on disk (the cache's ``models`` folder: diskcache.py; the newest 64), keyed by the
    model without its armature, this module's source and the casadi and ADAM versions: a new
    process then loads the Functions (0.01 s) instead of importing ADAM (0.23 s, with
    scipy.spatial and mujoco) and building (0.09 s), a tenth of a command-line solve; the
    armature and springs are added after loading, so one file serves every armature and spring.
    A damaged or unreadable entry is rebuilt."""
    return shared_dynamics(PlanarDynamics, urdf, joints, points, gravity, armature, springs, soles)


def shared_dynamics(kind: type, urdf: str, joints, points, gravity: float = 9.81, armature=(), springs=(),
                    soles=()):
    """The shared model of class ``kind`` (PlanarDynamics or a subclass: :func:`planar_dynamics`)."""
    joints = tuple(joints)
    return _shared_dynamics(kind, urdf, joints, tuple(points), float(gravity), joint_armature(armature, len(joints)),
                            joint_springs(springs, len(joints)), sole_tuple(soles))


@lru_cache(maxsize=8)
def _shared_dynamics(kind: type, urdf: str, joints: tuple[str, ...], points: tuple[str, ...], gravity: float,
                     armature: tuple[float, ...], springs: tuple = (), soles: tuple = ()) -> PlanarDynamics:
    path = _cache_path(kind, urdf, joints, points, gravity, soles)
    if diskcache.intact(path):
        try:
            dyn = kind.from_json(path.read_text(), urdf, joints, points, gravity, armature, springs, soles)
            os.utime(path)
            return dyn
        except (OSError, ValueError, KeyError, TypeError, RuntimeError):
            pass                                   # rebuilt (and rewritten) below
    dyn = kind(urdf, joints, points, gravity, armature, springs, soles)
    try:
        diskcache.write(path, dyn.to_json().encode())   # atomic and sealed: a concurrent run reads all or nothing
        diskcache.prune(path.parent, f"{kind.CACHE_PREFIX}_*.json")
    except OSError:
        pass                                       # a read-only cache costs speed, not results
    return dyn


planar_dynamics.cache_clear = _shared_dynamics.cache_clear   # forget the shared models (tests)


def _cache_path(kind: type, urdf: str, joints, points, gravity: float, soles=()):
    """Where the model's on-disk form (without the armature) lives: keyed by the model, the
    source of this module and of ``kind``'s, and the casadi and ADAM versions."""
    from importlib import metadata
    try:
        adam_version = metadata.version("adam-robotics")
    except metadata.PackageNotFoundError:          # pragma: no cover - ADAM is a dependency
        adam_version = "?"
    import inspect
    try:
        code = "".join(Path(f).read_text() for f in dict.fromkeys(
            [__file__, inspect.getsourcefile(kind), *kind.SOURCES()]))   # these modules' source: a change rebuilds
    except (OSError, TypeError):                   # pragma: no cover - e.g. a zipped install
        from .._version import __version__ as code
    key = hashlib.sha256("\0".join([urdf, repr(joints), repr(points), repr(gravity), repr(tuple(soles)), cs.__version__,
                                     adam_version, code]).encode()).hexdigest()[:20]
    return diskcache.folder("models") / f"{kind.CACHE_PREFIX}_{key}.json"
