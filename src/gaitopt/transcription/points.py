"""Per-point and per-interval pieces of the collocation NLP as casadi
Functions of one point, built once and mapped over a phase's points.

The NLP graph (MX) then holds one mapped call per phase instead of one copy
of the dynamics per point, so casadi builds the derivatives (Jacobian and the
Lagrangian's Hessian) of one point's dynamics, not of 146 unrolled copies:
the set-up time no longer grows with the mesh.
"""
from __future__ import annotations

import dataclasses

import casadi as cs

from ..costs import EnergyCost, max_rows
from ..models.dynamics import PlanarDynamics, function_name


def dynamics_residual(dyn: PlanarDynamics, contact, mg: float,
                      armature_input: bool = False, spring_input: bool = False) -> cs.Function:
    """Implicit dynamics at one point (eqs. 5–8 in descriptor form), rows scaled by 1/(m g):
    ``(M(q) a + h(q, v) − B τ − J_cᵀ f) / mg``; in stance also the pinned contact's
    acceleration ``J_c a + J̇_c v`` (eq. 4).  Inputs q, v, a, tau (and f in stance).
    ``contact``: a contact key, a tuple of keys (each pinned: J_c and f stack theirs, ``contact_dim``
    rows per key in the tuple's order: a point foot's (x, z), a flat foot's heel x, heel z and
    toe z; on its heel or toe (``FOOT@heel``, ``FOOT@toe``) only its active rows' accelerations,
    models/dynamics.py) or None / () in flight.

    ``M(q) a`` is written as ``M_links(q) a + armature ⊙ a`` on the joint rows (the drives'
    reflected rotor inertia, :class:`PlanarDynamics`): the model's armature, or with
    ``armature_input`` one more input ``armature`` (n), so that it can be an NLP
    parameter or variable.  ``h`` holds the model's parallel springs, or with ``spring_input``
    two more, last inputs ``spring_stiffness`` and ``spring_rest_angle`` (n each: the link sees
    τ − k ⊙ (θ − θ_0); design variables, transcription/design.py)."""
    nq, n = dyn.nq, dyn.n_joints
    q, v, a = (cs.SX.sym(s, nq) for s in ("q", "v", "a"))
    u = cs.SX.sym("tau", n)
    extra, extra_names = [], []
    if spring_input:
        k, rest = cs.SX.sym("spring_stiffness", n), cs.SX.sym("spring_rest_angle", n)
        bias = dyn.h_links(q, v) + dyn.spring_bias(q, k, rest)
    else:
        bias = dyn.h(q, v)
    res = cs.mtimes(dyn.M_links(q), a) + bias - cs.mtimes(cs.DM(dyn.B), u)
    arm = cs.SX.sym("armature", n) if armature_input else cs.DM(dyn.armature)
    if armature_input or any(dyn.armature):
        res = res + cs.vertcat(cs.SX.zeros(nq - n, 1), arm * a[nq - n:])
    if armature_input:
        extra, extra_names = [arm], ["armature"]
    if spring_input:
        extra, extra_names = extra + [k, rest], extra_names + ["spring_stiffness", "spring_rest_angle"]
    contacts = (contact,) if isinstance(contact, str) else tuple(contact or ())
    if not contacts:
        return cs.Function("flight_dynamics", [q, v, a, u, *extra], [res / mg],
                           ["q", "v", "a", "tau", *extra_names], ["dynamics"])
    f = cs.SX.sym("f", dyn.contact_dim * len(contacts))
    Jc = cs.vertcat(*[dyn.contact_jac[c](q) for c in contacts])
    res = res - cs.mtimes(Jc.T, f)
    if all(dyn.lifted_row(c) is None for c in contacts):
        acc = cs.mtimes(Jc, a) + cs.vertcat(*[dyn.contact_jdotv[c](q, v) for c in contacts])
    else:   # a flat foot on its heel or toe holds only its active rows (its lifted row's force is zero)
        acc = cs.vertcat(*[(cs.mtimes(dyn.contact_jac[c](q), a) + dyn.contact_jdotv[c](q, v))[list(dyn.active_rows(c))]
                           for c in contacts])
    return cs.Function(function_name("stance_dynamics", "_and_".join(contacts)), [q, v, a, u, f, *extra],
                       [acc, res / mg], ["q", "v", "a", "tau", "f", *extra_names],
                       ["contact_acceleration", "dynamics"])


def cost_integrand(cost: EnergyCost, n: int) -> tuple[cs.Function, tuple[tuple[int, bool], ...], bool]:
    """The cost's integrand at one point as ``(tau, omega, joule) → (smooth, positive parts,
    Σ τ²)``, the shape of its positive parts, and whether it carries the net power Σ θ̇ᵢnᵢ
    (costs.py).  The ``positive_parts`` output stacks every part's expressions, part after
    part; the shape holds per part ``(rows, floored)``: how many expressions its max is
    taken over and whether 0 is among them (costs.max_rows).  The Joule coefficients are an
    input, so they can be NLP parameters; the drives' other constants are in the graph."""
    u, om, joule = cs.SX.sym("tau", n), cs.SX.sym("omega", n), cs.SX.sym("joule", n)
    c = dataclasses.replace(cost, joule=tuple(joule[i] for i in range(n)))
    t = c.terms([u[i] for i in range(n)], [om[i] for i in range(n)])
    rows = [max_rows(p) for p in t.positive_parts]
    exprs = [e for r, _ in rows for e in r]
    parts = cs.vertcat(*exprs) if exprs else cs.SX(0, 1)
    f = cs.Function("cost_integrand", [u, om, joule], [cs.SX(t.smooth), parts, cs.sumsqr(u)],
                    ["tau", "omega", "joule"], ["smooth", "positive_parts", "tau_squared"])
    return f, tuple((len(r), floored) for r, floored in rows), bool(t.net_power)


def point_z(dyn: PlanarDynamics, foot: str) -> cs.Function:
    """Height of ``foot`` above the ground at one point: of its contact's normal rows (a point
    foot's z; a flat foot's heel and toe z, a column of two)."""
    q = cs.SX.sym("q", dyn.nq)
    pos = dyn.contact_pos[foot](q)
    return cs.Function(function_name("height", foot), [q], [cs.vertcat(*[pos[r] for r in dyn.layout.normal])])
