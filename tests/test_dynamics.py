"""gaitopt's planar dynamics (ADAM + casadi) against Pinocchio, the independent oracle.

On ≥ 20 random states (seeded, large pitch and joint angles, fast velocities)
plus a few hand-picked extreme ones, and on the default robot as well as a
robot whose every link parameter (length, mass, COM, inertia) and gravity
differ from the defaults, checks within 1e-9:

    M (crba, symmetrised), h (nle), foot position, foot Jacobian
    (LOCAL_WORLD_ALIGNED, linear x/z rows), J̇v (classical foot acceleration
    at zero q̈), COM, kinetic and potential energy, total mass.

The last tests check that the comparison has teeth: a 1 % mass change in one
thigh only, or a 1 mm longer shin on one side, is caught.
"""
from __future__ import annotations

import numpy as np
import pytest

from gaitopt.models.biped import FEET, JOINTS, biped_urdf
from gaitopt.models.dynamics import PlanarDynamics

from gaitopt.config import Robot

from pin_oracle import ROBOTS, Oracle, perturbed_urdf

TOL = 1e-9
N_RANDOM = 24



def random_states(n: int = N_RANDOM, seed: int = 20240611):
    """(q, v) pairs: n random ones (pitch and joints anywhere in ±π) plus extremes."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        q = np.concatenate([rng.uniform(-2, 2, 2), rng.uniform(-np.pi, np.pi, 5)])
        v = rng.uniform(-10, 10, 7)
        out.append((q, v))
    out.append((np.zeros(7), np.zeros(7)))                                   # standing still
    out.append((np.array([0.3, 0.9, np.pi / 2, 0, 0, 0, 0]), np.ones(7)))   # torso horizontal
    out.append((np.array([0, 0, np.pi, np.pi, np.pi, -np.pi, 2.6]), -3 * np.ones(7)))  # upside down
    out.append((np.array([1, -1, -2.5, 2.0, 2.6, -2.0, 0.0]), np.array([5, -5, 12, -15, 20, 15, -20.0])))
    return out


STATES = random_states()


@pytest.fixture(scope="module", params=list(ROBOTS))
def pair(request):
    robot = ROBOTS[request.param]
    urdf = biped_urdf(robot)
    dyn = PlanarDynamics(urdf, JOINTS, tuple(FEET.values()), robot.gravity)
    return request.param, robot, dyn, Oracle(urdf, robot.gravity)


def _np(x):
    return np.array(x, dtype=float)


def _close(actual, expected, what, k, tol=TOL):
    err = float(np.max(np.abs(np.asarray(actual) - np.asarray(expected))))
    assert err <= tol, f"{what}: state #{k} differs from Pinocchio by {err:.3g} (> {tol:g})"
    return err


def test_oracle_is_the_planar_model():
    """The Pinocchio model is built in gaitopt's coordinates: same joint order,
    base translation in world, pitch about +y (a +pitch tilts the torso
    forward, so the torso's top moves to +x)."""
    o = Oracle.from_robot(Robot())
    assert list(o.perm) == list(range(7))
    q = np.array([0.1, 0.2, 0.3, 0, 0, 0, 0])
    import pinocchio as pin
    pin.framesForwardKinematics(o.model, o.data, o.to_pin(q))
    torso = o.data.oMf[o.model.getFrameId("torso")]
    np.testing.assert_allclose(torso.translation[[0, 2]], [0.1, 0.2], atol=1e-15)
    c, s = np.cos(0.3), np.sin(0.3)
    np.testing.assert_allclose(torso.rotation, [[c, 0, s], [0, 1, 0], [-s, 0, c]], atol=1e-15)
    # foot straight below the hip at zero joint angles, a leg length down
    np.testing.assert_allclose(o.foot_pos(np.zeros(7), "left_foot"), [0, -0.6], atol=1e-15)


def test_mass_matrix(pair):
    name, robot, dyn, o = pair
    for k, (q, _) in enumerate(STATES):
        M = _np(dyn.M(q))
        _close(M, o.M(q), f"{name} M", k)
        np.testing.assert_allclose(M, M.T, atol=1e-12)
    assert dyn.total_mass == pytest.approx(o.mass, abs=1e-12)
    assert dyn.total_mass == pytest.approx(robot.total_mass, abs=1e-12)


def test_bias_forces(pair):
    name, _, dyn, o = pair
    for k, (q, v) in enumerate(STATES):
        _close(_np(dyn.h(q, v)).ravel(), o.h(q, v), f"{name} h", k)
        # gravity part alone (v = 0) — separates a gravity error from a Coriolis one
        _close(_np(dyn.h(q, 0 * v)).ravel(), o.h(q, 0 * v), f"{name} g(q)", k)


@pytest.mark.parametrize("foot", list(FEET.values()))
def test_foot_kinematics(pair, foot):
    name, _, dyn, o = pair
    for k, (q, v) in enumerate(STATES):
        _close(_np(dyn.point_pos[foot](q)).ravel(), o.foot_pos(q, foot), f"{name} {foot} position", k)
        _close(_np(dyn.point_jac[foot](q)), o.foot_jac(q, foot), f"{name} {foot} Jacobian", k)
        _close(_np(dyn.point_jdotv[foot](q, v)).ravel(), o.foot_jdotv(q, v, foot),
               f"{name} {foot} Jdot v", k)


def test_com_and_energy(pair):
    name, _, dyn, o = pair
    for k, (q, v) in enumerate(STATES):
        _close(_np(dyn.com(q)).ravel(), o.com(q), f"{name} COM", k)
        _close(float(dyn.kinetic(q, v)), o.kinetic(q, v), f"{name} kinetic energy", k)
        _close(float(dyn.potential(q)), o.potential(q), f"{name} potential energy", k)


def test_forward_dynamics_free(pair):
    """dyn.forward in flight is Pinocchio's ABA."""
    import pinocchio as pin
    name, _, dyn, o = pair
    rng = np.random.default_rng(7)
    for k, (q, v) in enumerate(STATES[:8]):
        tau = rng.uniform(-100, 100, 4)
        a, f = dyn.forward(q, v, tau, None)
        a_pin = o.from_pin(pin.aba(o.model, o.data, o.to_pin(q), o.to_pin(v), o.to_pin(np.r_[0, 0, 0, tau])))
        _close(a, a_pin, f"{name} forward (flight)", k, tol=1e-8 * max(1.0, np.abs(a_pin).max()))
        assert np.all(f == 0)


@pytest.mark.parametrize("foot", list(FEET.values()))
def test_forward_dynamics_pinned(pair, foot):
    """dyn.forward with a contact: Pinocchio's inverse dynamics of (q, v, a)
    equals Bτ + Jᵀf and the foot's acceleration is zero."""
    name, _, dyn, o = pair
    rng = np.random.default_rng(11)
    for k, (q, v) in enumerate(STATES[:8]):
        tau = rng.uniform(-100, 100, 4)
        a, f = dyn.forward(q, v, tau, foot)
        J = o.foot_jac(q, foot)
        scale = max(1.0, np.abs(o.M(q) @ a).max(), np.abs(f).max())
        _close(o.rnea(q, v, a) - J.T @ f, np.r_[0, 0, 0, tau], f"{name} pinned dynamics", k, tol=1e-10 * scale)
        _close(J @ a + o.foot_jdotv(q, v, foot), 0.0, f"{name} pinned foot acceleration", k,
               tol=1e-10 * max(1.0, np.abs(a).max()))


# ------------------------------------------------------------- the checks can fail
@pytest.mark.parametrize("link,factor", [("left_thigh", 1.01), ("right_shin", 0.99)])
def test_oracle_detects_one_sided_mass_change(link, factor):
    """If one leg's link were 1 % heavier in gaitopt than in the URDF, the
    comparisons above would fail (by orders of magnitude over TOL)."""
    robot = Robot()
    urdf = biped_urdf(robot)
    dyn = PlanarDynamics(urdf, JOINTS, tuple(FEET.values()), robot.gravity)
    bad = Oracle(perturbed_urdf(urdf, link, factor), robot.gravity)
    q, v = STATES[0]
    assert np.max(np.abs(_np(dyn.M(q)) - bad.M(q))) > 1e3 * TOL
    assert np.max(np.abs(_np(dyn.h(q, v)).ravel() - bad.h(q, v))) > 1e3 * TOL


def test_oracle_detects_one_sided_length_change():
    robot = Robot()
    urdf = biped_urdf(robot)
    dyn = PlanarDynamics(urdf, JOINTS, tuple(FEET.values()), robot.gravity)
    tip = '<joint name="right_ankle_fixed" type="fixed"><parent link="right_shin"/><child link="right_foot"/>' \
          '<origin xyz="0 0 -0.3"'
    assert tip in urdf
    bad = Oracle(urdf.replace(tip, tip.replace("-0.3", "-0.301")), robot.gravity)
    q, v = STATES[1]
    assert np.max(np.abs(_np(dyn.point_pos["right_foot"](q)).ravel() - bad.foot_pos(q, "right_foot"))) > 1e-4
    assert np.max(np.abs(_np(dyn.point_jdotv["right_foot"](q, v)).ravel()
                         - bad.foot_jdotv(q, v, "right_foot"))) > 1e-4


# ------------------------------------------------------------ the model's on-disk cache

def _same_model(a, b, states=STATES[:8]):
    for q, v in states:
        assert np.array_equal(_np(a.M(q)), _np(b.M(q)))
        assert np.array_equal(_np(a.h(q, v)), _np(b.h(q, v)))
        for p in a.points:
            assert np.array_equal(_np(a.point_pos[p](q)), _np(b.point_pos[p](q)))
            assert np.array_equal(_np(a.point_jac[p](q)), _np(b.point_jac[p](q)))
            assert np.array_equal(_np(a.point_jdotv[p](q, v)), _np(b.point_jdotv[p](q, v)))
            for x, y in zip(a.impact_map[p](q, v), b.impact_map[p](q, v)):
                assert np.array_equal(_np(x), _np(y))
        assert np.array_equal(_np(a.com(q)), _np(b.com(q)))
        assert a.energy(q, v) == b.energy(q, v)
    assert a.total_mass == b.total_mass and np.array_equal(a.B, b.B) and a.nq == b.nq


def test_the_on_disk_model_is_the_built_one(tmp_path, monkeypatch):
    from gaitopt.models import dynamics as D
    monkeypatch.setenv("GAITOPT_CACHE", str(tmp_path))
    urdf = biped_urdf(Robot())
    D.planar_dynamics.cache_clear()
    built = D.planar_dynamics(urdf, JOINTS, tuple(FEET.values()), 9.81)
    files = list((tmp_path / "models").glob("planar_*.json"))
    assert len(files) == 1
    D.planar_dynamics.cache_clear()

    def no_build(self):
        raise AssertionError("rebuilt although the model was on disk")
    monkeypatch.setattr(D.PlanarDynamics, "_build", no_build)
    loaded = D.planar_dynamics(urdf, JOINTS, tuple(FEET.values()), 9.81)
    monkeypatch.undo()
    D.planar_dynamics.cache_clear()
    assert "_kd" not in loaded.__dict__                 # ADAM not needed to load it
    _same_model(built, loaded)
    assert set(loaded.link_points) == set(built.link_points)   # the drawing frames too
    for q, _ in STATES[:4]:
        for name, f in built.link_points.items():
            assert np.array_equal(_np(f(q)), _np(loaded.link_points[name](q)))
    assert "_kd" not in loaded.__dict__                 # still without ADAM: the views draw from it


def test_the_views_draw_from_the_model_the_solve_cached(solved_dir, default_solution, monkeypatch):
    """A view of a solve's directory takes the robot model that solve built (the same object in
    its process, from disk in another): no ADAM build, and the same points as a model built here."""
    from gaitopt.models import dynamics as D
    from gaitopt.problem.gait import GaitProblem
    from gaitopt.views import data
    from gaitopt.views.kinematics import StickModel

    solver_model = GaitProblem(default_solution.config).dyn
    monkeypatch.setattr(D.PlanarDynamics, "_build", lambda self: (_ for _ in ()).throw(AssertionError("built")))
    run = data.load_run(solved_dir)
    assert run.model.dyn is solver_model
    monkeypatch.undo()
    fresh = StickModel.__new__(StickModel)
    fresh.urdf, fresh.joints, fresh.feet = run.urdf, tuple(run.joints), tuple(run.contacts)
    fresh.dyn = PlanarDynamics(run.urdf, fresh.joints, fresh.feet)
    fresh.base, fresh.edges, fresh.top = run.model.base, run.model.edges, run.model.top
    fresh._fns = fresh.dyn.link_points
    for q, _ in STATES[:4]:
        a, b = run.model.points(q), fresh.points(q)
        assert a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)


def test_a_damaged_model_file_is_rebuilt(tmp_path, monkeypatch):
    from gaitopt.models import dynamics as D
    monkeypatch.setenv("GAITOPT_CACHE", str(tmp_path))
    urdf = biped_urdf(Robot())
    D.planar_dynamics.cache_clear()
    D.planar_dynamics(urdf, JOINTS, tuple(FEET.values()), 9.81)
    (path,) = (tmp_path / "models").glob("planar_*.json")
    path.write_text('{"nq": 7, "functions": {"M": "garbage"')
    D.planar_dynamics.cache_clear()
    from gaitopt.diskcache import CacheRepaired
    with pytest.warns(CacheRepaired, match="was damaged"):        # found by its checksum, never read
        dyn = D.planar_dynamics(urdf, JOINTS, tuple(FEET.values()), 9.81)
    D.planar_dynamics.cache_clear()
    _same_model(dyn, PlanarDynamics(urdf, JOINTS, tuple(FEET.values()), 9.81))
    assert D.PlanarDynamics.from_json(path.read_text(), urdf, JOINTS, tuple(FEET.values()), 9.81).nq == 7


def test_another_model_gets_another_file(tmp_path, monkeypatch):
    from gaitopt.models import dynamics as D
    monkeypatch.setenv("GAITOPT_CACHE", str(tmp_path))
    D.planar_dynamics.cache_clear()
    a = D.planar_dynamics(biped_urdf(Robot()), JOINTS, tuple(FEET.values()), 9.81)
    b = D.planar_dynamics(biped_urdf(Robot()), JOINTS, tuple(FEET.values()), 3.71)   # Mars
    D.planar_dynamics.cache_clear()
    assert len(list((tmp_path / "models").glob("planar_*.json"))) == 2
    q, v = STATES[1]
    assert not np.allclose(_np(a.h(q, v)), _np(b.h(q, v)))


_FRESH_IMPORT = """
import sys
from gaitopt.models.biped import biped_urdf, JOINTS, FEET
from gaitopt.models.dynamics import PlanarDynamics
from gaitopt.config import Robot
dyn = PlanarDynamics(biped_urdf(Robot()), JOINTS, tuple(FEET.values()))
dyn._kd
real = type(sys.modules.get("scipy.spatial")) is type(sys) and hasattr(sys.modules["scipy.spatial"], "KDTree")
import adam.model.mj_factory.mujoco_model as mj
from scipy.spatial.transform import Rotation
print(real, mj.R is Rotation, Rotation.__module__.startswith("scipy.spatial.transform"))
"""


def test_adam_is_imported_as_it_is_with_the_real_scipy_spatial(tmp_path):
    """ADAM is imported normally: its MuJoCo factory holds scipy's own Rotation, and nothing in
    sys.modules stands in for scipy.spatial."""
    import subprocess
    import sys
    env = {"GAITOPT_CACHE": str(tmp_path), "PATH": "/usr/bin:/bin"}
    out = subprocess.run([sys.executable, "-c", _FRESH_IMPORT], capture_output=True,
                         text=True, env=env, check=True).stdout.split()
    assert out == ["True", "True", "True"]
