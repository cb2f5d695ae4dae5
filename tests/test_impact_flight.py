"""The impact map (Appendix, eqs. 48–50) and passive motion, checked with
Pinocchio's energies and momenta (independent of gaitopt's M).

Impact ``dyn.impact(q, v⁻, foot)``:
  * the foot's velocity is zero afterwards;
  * kinetic energy does not increase, and for a generic v⁻ strictly decreases
    by exactly ½ (Jv⁻)ᵀ (J M⁻¹ Jᵀ)⁻¹ (Jv⁻);
  * the angular momentum about the contact point is conserved (the impulse
    acts there), from Pinocchio's centroidal momentum;
  * the impulse satisfies M (v⁺ − v⁻) = Jᵀ Λ, and v⁺ is eq. (50);
  * the map is a projection (an impact at rest changes nothing).

Passive flight (τ = 0, no contact) integrated with DOP853 for 0.3 s: energy
constant, horizontal momentum constant, vertical momentum falling at m·g,
angular momentum about the COM constant, COM on the ballistic parabola.
Passive stance (foot pinned): energy constant, foot fixed, and the contact
force returned by ``dyn.forward`` is the one Newton's law needs.
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from gaitopt.models.biped import FEET, JOINTS, biped_urdf
from gaitopt.models.dynamics import PlanarDynamics

from pin_oracle import ROBOTS, Oracle

FOOT_NAMES = tuple(FEET.values())


@pytest.fixture(scope="module", params=list(ROBOTS))
def pair(request):
    robot = ROBOTS[request.param]
    urdf = biped_urdf(robot)
    dyn = PlanarDynamics(urdf, JOINTS, FOOT_NAMES, robot.gravity)
    return request.param, robot, dyn, Oracle(urdf, robot.gravity)


def pre_impact_states(n=12, seed=3):
    """Running-like configurations (feet below the hip, knees flexed) with
    generic velocities, and a few arbitrary ones."""
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n):
        if k % 3 == 2:   # anything
            q = np.concatenate([rng.uniform(-1, 1, 2), rng.uniform(-np.pi, np.pi, 5)])
        else:
            q = np.array([rng.uniform(-0.5, 0.5), rng.uniform(0.4, 0.6), rng.uniform(-0.4, 0.4),
                          rng.uniform(-1, 1), rng.uniform(0, 2), rng.uniform(-1, 1), rng.uniform(0, 2)])
        v = np.concatenate([[rng.uniform(0.5, 3), rng.uniform(-2, -0.2)], rng.uniform(-5, 5, 5)])
        out.append((q, v))
    return out


STATES = pre_impact_states()


# --------------------------------------------------------------------------- impact
@pytest.mark.parametrize("foot", FOOT_NAMES)
def test_impact_map(pair, foot):
    name, _, dyn, o = pair
    for k, (q, vm) in enumerate(STATES):
        vp, lam = dyn.impact(q, vm, foot)
        vp, lam = np.asarray(vp, float), np.asarray(lam, float)
        M, J = o.M(q), o.foot_jac(q, foot)
        scale = max(1.0, np.abs(vm).max())
        where = f"{name}, {foot}, state #{k}"

        # foot at rest after the impact (Pinocchio's frame velocity)
        assert np.max(np.abs(o.foot_vel(q, vp, foot))) <= 1e-10 * scale, where

        # impulse: M (v⁺ − v⁻) = Jᵀ Λ
        np.testing.assert_allclose(M @ (vp - vm), J.T @ lam, rtol=0,
                                   atol=1e-9 * max(1.0, np.abs(M @ vm).max()), err_msg=where)

        # eq. (50): v⁺ = (I − M⁻¹Jᵀ (J M⁻¹ Jᵀ)⁻¹ J) v⁻
        Minv_JT = np.linalg.solve(M, J.T)
        Lam_op = np.linalg.inv(J @ Minv_JT)
        np.testing.assert_allclose(vp, vm - Minv_JT @ Lam_op @ J @ vm, rtol=0, atol=1e-9 * scale,
                                   err_msg=where)
        np.testing.assert_allclose(lam, -Lam_op @ J @ vm, rtol=0,
                                   atol=1e-9 * max(1.0, np.abs(lam).max()), err_msg=where)

        # energy: never gained; lost exactly ½ (Jv⁻)ᵀ Λ_op (Jv⁻) > 0 for this generic v⁻
        ke_m, ke_p = o.kinetic(q, vm), o.kinetic(q, vp)
        loss = 0.5 * (J @ vm) @ Lam_op @ (J @ vm)
        assert ke_p <= ke_m + 1e-12 * ke_m, where
        assert loss > 1e-6 * ke_m, where
        assert ke_m - ke_p == pytest.approx(loss, rel=1e-9, abs=1e-10 * ke_m), where

        # angular momentum about the contact point conserved (impulse acts there)
        p = o.foot_pos(q, foot)
        L_m, L_p = o.angular_momentum_about(q, vm, p), o.angular_momentum_about(q, vp, p)
        assert L_p == pytest.approx(L_m, abs=1e-10 * max(1.0, abs(L_m))), where
        # … and the linear momentum changes by exactly the impulse
        _, P_m, _ = o.centroidal(q, vm)
        _, P_p, _ = o.centroidal(q, vp)
        np.testing.assert_allclose(P_p - P_m, lam, rtol=0, atol=1e-9 * max(1.0, np.abs(lam).max()),
                                   err_msg=where)


def test_impact_is_a_projection(pair):
    """A second impact changes nothing (foot already at rest, zero impulse)."""
    _, _, dyn, _ = pair
    for q, vm in STATES[:4]:
        for foot in FOOT_NAMES:
            vp, _ = dyn.impact(q, vm, foot)
            vpp, lam2 = dyn.impact(q, vp, foot)
            np.testing.assert_allclose(vpp, vp, atol=1e-10 * max(1.0, np.abs(vm).max()))
            assert np.max(np.abs(lam2)) <= 1e-9 * max(1.0, np.abs(vm).max())


def test_impact_does_not_depend_on_base_position(pair):
    """Shifting the base in x, z (not pitch) leaves the impact map unchanged."""
    _, _, dyn, _ = pair
    q, vm = STATES[0]
    v1, l1 = dyn.impact(q, vm, "right_foot")
    v2, l2 = dyn.impact(q + np.array([3.0, -1.0, 0, 0, 0, 0, 0]), vm, "right_foot")
    np.testing.assert_allclose(v1, v2, atol=1e-12)
    np.testing.assert_allclose(l1, l2, atol=1e-10)


# --------------------------------------------------------------------------- passive motion
def _integrate(dyn, q0, v0, contact, duration, n_eval=31):
    nq = dyn.nq
    zero = np.zeros(dyn.n_joints)

    def rhs(_, x):
        a, _f = dyn.forward(x[:nq], x[nq:], zero, contact)
        return np.concatenate([x[nq:], a])

    t_eval = np.linspace(0.0, duration, n_eval)
    sol = solve_ivp(rhs, (0.0, duration), np.concatenate([q0, v0]), method="DOP853",
                    rtol=1e-12, atol=1e-12, t_eval=t_eval)
    assert sol.success, sol.message
    return sol.t, sol.y[:nq], sol.y[nq:]


FLIGHT_STARTS = [
    (np.array([0.1, 0.8, 0.3, -0.5, 1.2, 0.7, 0.4]), np.array([2.0, 1.5, -3.0, 4.0, -6.0, 5.0, 3.0])),
    (np.array([-0.4, 1.2, -2.0, 2.5, 0.3, -1.5, 2.2]), np.array([-1.0, 3.0, 5.0, -8.0, 2.0, 6.0, -7.0])),
]


@pytest.mark.parametrize("start", range(len(FLIGHT_STARTS)))
def test_passive_flight_conserves_energy_and_momentum(pair, start):
    name, robot, dyn, o = pair
    g, m = robot.gravity, o.mass
    q0, v0 = FLIGHT_STARTS[start]
    t, Q, V = _integrate(dyn, q0, v0, None, 0.3)
    E0 = o.energy(q0, v0)
    c0, P0, L0 = o.centroidal(q0, v0)
    assert abs(P0[0]) > 1.0 and abs(L0) > 1.0   # a generic, tumbling flight
    ke_scale = max(abs(E0), o.kinetic(q0, v0))
    for k in range(len(t)):
        q, v = Q[:, k], V[:, k]
        where = f"{name}, start {start}, t={t[k]:.3f}"
        assert abs(o.energy(q, v) - E0) <= 1e-7 * ke_scale, where
        c, P, L = o.centroidal(q, v)
        assert P[0] == pytest.approx(P0[0], abs=1e-8 * m), where                      # no horizontal force
        assert P[1] == pytest.approx(P0[1] - m * g * t[k], abs=1e-8 * m), where       # gravity only
        assert L == pytest.approx(L0, abs=1e-8 * max(1.0, abs(L0))), where            # about the COM
        ballistic = c0 + P0 / m * t[k] + np.array([0.0, -0.5 * g * t[k] ** 2])
        np.testing.assert_allclose(c, ballistic, rtol=0, atol=1e-9, err_msg=where)
    # the motion is not trivial: the robot rotated and the joints moved
    assert np.max(np.abs(Q[2:, -1] - q0[2:])) > 0.1


@pytest.mark.parametrize("foot", FOOT_NAMES)
def test_passive_stance_pinned_foot(pair, foot):
    """τ = 0 with the foot pinned: energy constant, the foot does not move, and
    the returned contact force is the ground reaction Newton's law needs,
    f = m·a_COM − m·g (gravity (0, −g))."""
    import pinocchio as pin
    name, robot, dyn, o = pair
    g, m = robot.gravity, o.mass
    q0 = np.array([0.0, 0.55, 0.2, -0.3, 0.6, 0.4, 1.0])
    v0 = np.array([0.0, 0.0, 0.5, 1.0, -2.0, 3.0, -1.0])
    # make v0 consistent with the pinned foot: project it (that is the impact map)
    v0, _ = dyn.impact(q0, v0, foot)
    p0 = o.foot_pos(q0, foot)
    t, Q, V = _integrate(dyn, q0, v0, foot, 0.15, n_eval=16)
    E0 = o.energy(q0, v0)
    for k in range(len(t)):
        q, v = Q[:, k], V[:, k]
        where = f"{name}, {foot}, t={t[k]:.3f}"
        assert abs(o.energy(q, v) - E0) <= 1e-7 * abs(E0), where
        np.testing.assert_allclose(o.foot_pos(q, foot), p0, rtol=0, atol=1e-8, err_msg=where)
        a, f = dyn.forward(q, v, np.zeros(4), foot)
        pin.centerOfMass(o.model, o.data, o.to_pin(q), o.to_pin(v), o.to_pin(a))
        a_com = o.data.acom[0][[0, 2]]
        np.testing.assert_allclose(f, m * a_com - m * np.array([0.0, -g]), rtol=0,
                                   atol=1e-8 * max(1.0, m * g), err_msg=where)
