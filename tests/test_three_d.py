"""The 3-D floating-base gait (robot.base = "floating"): Bolt runs in 3-D, verified; its written
trajectory obeys Pinocchio's equations of motion; the mirrored step is a step of the mirrored
problem; bad input is one line.
"""
from __future__ import annotations

import csv
import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from gaitopt import config as C
from gaitopt.cli import main

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


@pytest.fixture(scope="module")
def bolt_3d(tmp_path_factory):
    """examples/bolt_3d.toml solved and written (Solution, its folder)."""
    import gaitopt

    out = tmp_path_factory.mktemp("bolt3d") / "out"
    sol = gaitopt.solve(C.load(EXAMPLES / "bolt_3d.toml"))
    gaitopt.write_outputs(sol, out)
    return sol, out


def _columns(path: Path) -> dict:
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    head, body = rows[0], rows[1:]
    return {h: np.array([r[i] for r in body]) for i, h in enumerate(head)}


@pytest.mark.slow
def test_bolt_runs_in_3d_verified_with_its_abduction_joints(bolt_3d):
    solved, out = bolt_3d
    assert solved.ok, (solved.status, solved.failed_checks)     # solved and verified
    sol = json.loads((out / "solution.json").read_text())
    assert sol["base"] == ["x", "y", "z", "roll", "pitch", "yaw"]
    assert sol["step_width_m"] == pytest.approx(0.1)
    assert "FL_HAA" in sol["joints"] and sol["actuators"]["FL_HAA"]["peak_torque_Nm"] > 0.05
    cols = _columns(out / "trajectory.csv")
    for c in ("base_y", "base_roll", "base_yaw", "grf_y", "base_qw", "base_qx", "base_qy", "base_qz"):
        assert c in cols
    quat = np.array([cols[c].astype(float) for c in ("base_qw", "base_qx", "base_qy", "base_qz")])
    np.testing.assert_allclose(np.linalg.norm(quat, axis=0), 1.0, atol=1e-9)
    # the quaternion is the Euler angles' rotation (R_z R_y R_x)
    from gaitopt.models.floating import rotation
    k = len(cols["t"]) // 2
    w, x, y, z = quat[:, k]
    R_q = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                    [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                    [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
    R_e = np.array(rotation(*(float(cols[f"base_{a}"][k]) for a in ("roll", "pitch", "yaw"))))
    np.testing.assert_allclose(R_q, R_e, atol=1e-9)
    # the landing foot lands on the other side of the centre line, the step width away
    assert sol["verification"]["periodicity_q"] < 1e-6


def eom_worst(out: Path) -> float:
    """The worst row of M(q) a + h(q, v) − Bτ − (the ground's generalised force) from
    trajectory.csv alone (Pinocchio, Euler root joint), at every stance and flight row (between the
    collocation points too): the base's force rows over the robot's weight, its moment rows and the
    joints' over the peak joint torque.  A point foot's force (grf_x, grf_y, grf_z) acts at its
    frame; a 3-D flat foot's wrench (grf_*_FOOT, grm_*_FOOT) at its sole point c = o + R (0, 0, z_s),
    its generalised force (J_o,lin − [R (0, 0, z_s)]× J_ω)ᵀ f + J_ωᵀ m, with J_o and J_ω the foot
    frame's Pinocchio Jacobian (local world aligned)."""
    from test_floating_dynamics import Oracle3D
    import pinocchio as pin

    sol = json.loads((out / "solution.json").read_text())
    cols = _columns(out / "trajectory.csv")
    joints, base = sol["joints"], sol["base"]
    names = [f"base_{b}" for b in base] + joints
    oracle = Oracle3D((out / "robot.urdf").read_text(), joints, sol["contacts"],
                      sol["config"]["robot"]["gravity"])
    sole = sol["config"]["robot"].get("sole") or {}
    z_s = float(sole["heel"][1]) if sole.get("heel") else None

    m, d = oracle.model, oracle.data
    key = {n: (f"{n}" if n.startswith("base_") else f"q_{n}") for n in names}
    q = np.array([cols[key[n]].astype(float) for n in names])
    v = np.array([cols[("v_" + n) if n.startswith("base_") else f"v_{n}"].astype(float) for n in names])
    a = np.array([cols[("a_" + n) if n.startswith("base_") else f"a_{n}"].astype(float) for n in names])
    tau = np.array([cols[f"tau_{j}"].astype(float) for j in joints])
    f = np.array([cols[c].astype(float) for c in ("grf_x", "grf_y", "grf_z")])
    peak = np.abs(tau).max()
    weight = sum(i.mass for i in m.inertias) * 9.81
    scale = np.concatenate([np.full(3, weight), np.full(len(names) - 3, peak)])
    worst = 0.0
    for k in range(len(cols["t"])):
        qp, vp, ap = oracle.to_pin(q[:, k]), oracle.to_pin(v[:, k]), oracle.to_pin(a[:, k])
        rhs = pin.rnea(m, d, qp, vp, ap)                          # M a + h, Pinocchio's order
        res = rhs[oracle.perm] - np.concatenate([np.zeros(6), tau[:, k]])
        pin.computeJointJacobians(m, d, qp)
        pin.updateFramePlacements(m, d)
        for foot in [s for s in cols["stance_foot"][k].split(",") if s]:
            J6 = pin.getFrameJacobian(m, d, oracle.fid[foot], pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:, oracle.perm]
            if z_s is None:
                res = res - J6[:3].T @ f[:, k]
                continue
            r = d.oMf[oracle.fid[foot]].rotation @ np.array([0.0, 0.0, z_s])
            cross = np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])
            Jc = J6[:3] - cross @ J6[3:]
            fw = np.array([cols[f"{c}_{foot}"].astype(float)[k] for c in ("grf_x", "grf_y", "grf_z")])
            mw = np.array([cols[f"{c}_{foot}"].astype(float)[k] for c in ("grm_x", "grm_y", "grm_z")])
            res = res - Jc.T @ fw - J6[3:].T @ mw
        worst = max(worst, float(np.max(np.abs(res) / scale)))
    return worst


@pytest.mark.slow
def test_the_written_3d_trajectory_obeys_pinocchios_equations_of_motion(bolt_3d):
    """:func:`eom_worst` of Bolt's 3-D run within 1 %."""
    assert eom_worst(bolt_3d[1]) < 0.01


def mirrored_step_residuals(solved, force_mirror: np.ndarray) -> tuple[str, float, float, float]:
    """The solved step mirrored (K on q, v, a; the joints' torques by K's joint block; each
    contact's force rows by ``force_mirror``) in the NLP of the same robot started on the other foot:
    (its worst row's name, that row, the URDF's own left/right asymmetry on the dynamics rows
    (M(Kq) K a + h(Kq, Kv) − K (M a + h), over the weight), the unmirrored step's worst row in its own
    problem)."""
    import casadi as cs

    from gaitopt.problem.gait import GaitProblem
    from gaitopt.transcription.collocation import build

    cfg = solved.config
    pb = GaitProblem(cfg)
    other = GaitProblem(replace(cfg, robot=replace(cfg.robot, feet=list(reversed(cfg.robot.feet)))))
    raw = {k: (dict(v) if hasattr(v, "keys") else v) for k, v in solved.raw.items()}
    K, nb = pb.K, pb.nb
    Kj, Y = K[nb:, nb:], force_mirror
    nd = Y.shape[0]

    def mirror_f(f):
        f = np.asarray(f, float)
        return np.vstack([Y @ f[i:i + nd] for i in range(0, f.shape[0], nd)]) if f.ndim == 2 else \
            np.concatenate([Y @ f[i:i + nd] for i in range(0, f.shape[0], nd)])
    mirrored = {k: v for k, v in raw.items() if not isinstance(v, dict)}
    for ph in pb.phases:
        d = raw[ph.name]
        mirrored[ph.name] = dict(d, q=K @ d["q"], v=K @ d["v"], a=K @ d["a"], tau=Kj @ d["tau"], f=mirror_f(d["f"]))
    mirrored["impulse"] = mirror_f(raw["impulse"])
    tr = build(other, guess=mirrored)
    x = tr.pack(mirrored)
    g = np.array(cs.Function("g", [tr.x, tr.p], [tr.g])(x, tr.parameter_values())).ravel()
    name, worst = tr.cons.worst(g)
    dyn = pb.dyn
    asym = 0.0
    for ph in pb.phases:
        d = raw[ph.name]
        for k in range(d["q"].shape[1]):
            q, v, a, u, f = (np.asarray(d[key], float)[:, k] for key in ("q", "v", "a", "tau", "f"))

            def residual(q, v, a, u, f, foot):
                r = np.array(dyn.M(q)) @ a + np.array(dyn.h(q, v)).ravel() - dyn.B @ u
                return r - np.array(dyn.contact_jac[foot](q)).T @ f[:nd] if foot else r
            foot = ph.contacts[0] if ph.contacts else None
            mfoot = pb.robot.contact_mirror[foot] if foot else None
            asym = max(asym, float(np.abs(residual(K @ q, K @ v, K @ a, Kj @ u, mirror_f(f), mfoot)
                                          - K @ residual(q, v, a, u, f, foot)).max()))
    asym /= dyn.total_mass * dyn.gravity                 # the dynamics rows' scale
    own = build(pb, guess=raw)
    g0 = np.array(cs.Function("g", [own.x, own.p], [own.g])(own.pack(raw), own.parameter_values())).ravel()
    return name, worst, asym, own.cons.worst(g0)[1]


@pytest.mark.slow
def test_the_mirrored_step_is_a_step_of_the_mirrored_problem(bolt_3d):
    """Bolt's step mirrored (the forces with y negated) satisfies the NLP started on the other foot,
    up to the URDF's own left/right asymmetry: Bolt's numbers differ by up to 1e-5, and the
    mirrored dynamics rows miss by exactly that."""
    name, worst, asym, own = mirrored_step_residuals(bolt_3d[0], np.diag([1.0, -1.0, 1.0]))
    assert asym < 1e-3
    assert worst <= asym * (1 + 1e-6) + 1e-8, (name, worst, asym)
    assert own < 1e-6


def test_3d_bad_input_is_one_line(tmp_path, capsys):
    world = (EXAMPLES / "five_link.urdf").read_text().replace(
        '<link name="torso"', '<link name="world"/><joint name="fix" type="fixed"><parent link="world"/>'
        '<child link="torso"/></joint><link name="torso"', 1)
    (tmp_path / "world.urdf").write_text(world)
    cases = [
        (["--urdf", str(tmp_path / "world.urdf"), "--base", "floating"], "robot.urdf"),
        (["--base", "floating", "--set", "gait.step_width=-0.1"], "gait.step_width"),
        (["--set", "gait.step_width=0.1"], "gait.step_width"),                     # planar
        (["--urdf", "example-robot-data:bolt", "--base", "floating", "--feet", "FL_FOOT,nope"], "robot.feet"),
    ]
    for args, field in cases:
        assert main(["solve", *args, "--out", str(tmp_path / "out")]) == 2, args
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and field in err[0], (args, err)
