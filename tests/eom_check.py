"""An independent equations-of-motion check of a result directory, with Pinocchio.

From trajectory.csv's rows alone (q, v, a, τ and the ground force on the pinned foot, as written)
and the solve's robot.urdf and solution.json (gravity, joints, the drives' reflected inertia),
the residual of every row

    r = M(q) a + h(q, v) − Sᵀτ − J_cᵀ f        (Pinocchio's RNEA; J_c of the row's pinned foot)

(with several pinned feet, double support, each foot's own columns ``grf_x_FOOT, grf_z_FOOT``; with
flat feet, ``robot.sole``, each foot's ``grf_x_FOOT, grf_z_heel_FOOT`` at its heel and
``grf_z_toe_FOOT`` at its toe, the heel's and toe's Jacobians those of the sole's points in the
foot frame, from solution.json's config; ``grf_x_FOOT`` at the toe where the row's phase has the
foot on its toe, solution.json's ``phases[].pivots``)

relative to the peak |τ| of the trajectory.  At the collocation points it is the solver's
constraint violation; between them (the CSV's rows at fractions of an interval) it is what the
Hermite–Simpson interpolants of the solution miss of the physics: the figure that measures
whether the mesh resolves the motion.  Nothing here uses gaitopt's dynamics, sampling or mesh.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gaitopt.results.io import read_solution, read_trajectory

from pin_oracle import Oracle, solution_armature


@dataclass(frozen=True)
class EomResidual:
    """The worst row of a trajectory: |r| relative to the peak |τ|, the row, its time and
    phase, the coordinate (base x/z/pitch or a joint) and |r| itself (N | N m)."""

    relative: float
    row: int
    t: float
    phase: str
    coordinate: str
    absolute: float
    peak_torque: float


def trajectory_arrays(out_dir: Path) -> dict:
    """The CSV's columns as arrays in gaitopt's coordinate order (base, then joints)."""
    out_dir = Path(out_dir)
    tr = read_trajectory(out_dir / "trajectory.csv")
    js = read_solution(out_dir / "solution.json")
    base, joints = list(js["base"]), list(js["joints"])
    Q = np.array([tr[f"base_{b}"] for b in base] + [tr[f"q_{j}"] for j in joints]).T
    V = np.array([tr[f"v_base_{b}"] for b in base] + [tr[f"v_{j}"] for j in joints]).T
    A = np.array([tr[f"a_base_{b}"] for b in base] + [tr[f"a_{j}"] for j in joints]).T
    U = np.array([tr[f"tau_{j}"] for j in joints]).T
    F = np.array([tr["grf_x"], tr["grf_z"]]).T
    sole = js["config"]["robot"].get("sole") or {}
    flat = sole.get("heel") is not None
    per_foot = {}
    for foot in js["contacts"]:
        keys = ([f"grf_x_{foot}", f"grf_z_heel_{foot}", f"grf_z_toe_{foot}"] if flat
                else [f"grf_x_{foot}", f"grf_z_{foot}"])
        if all(k in tr for k in keys):
            per_foot[foot] = np.array([tr[k] for k in keys]).T
    return dict(js=js, base=base, joints=joints, Q=Q, V=V, A=A, U=U, F=F, t=np.asarray(tr["t"], float),
                per_foot=per_foot, sole=(tuple(sole["heel"]), tuple(sole["toe"])) if flat else None,
                phase=np.asarray(tr["phase"]), pinned=np.asarray(tr["stance_foot"]),
                pivots={p["name"]: dict(zip(p["contacts"], p.get("pivots") or [""] * len(p["contacts"])))
                        for p in js["phases"]},
                urdf=(out_dir / "robot.urdf").read_text())


def residuals(out_dir: Path) -> tuple[np.ndarray, dict]:
    """r of every row (rows × coordinates) and the arrays it came from."""
    d = trajectory_arrays(out_dir)
    js = d["js"]
    feet = tuple(js["contacts"])
    oracle = Oracle(d["urdf"], js["config"]["robot"]["gravity"], joints=tuple(d["joints"]), feet=feet,
                    armature=solution_armature(js))
    nb = len(d["base"])
    R = np.zeros_like(d["Q"])
    for k in range(len(d["t"])):
        q, v, a = d["Q"][k], d["V"][k], d["A"][k]
        r = oracle.rnea(q, v, a)
        r[nb:] -= d["U"][k]
        pinned = [f for f in str(d["pinned"][k]).split(",") if f]
        for foot in pinned:
            if d["sole"] is not None:              # a flat foot: F_x, F_z at the heel, F_z at the toe
                heel, toe = (oracle.sole_point_jac(q, foot, p) for p in d["sole"])
                fx, fh, ft = d["per_foot"][foot][k]
                at = toe if d["pivots"].get(str(d["phase"][k]), {}).get(foot) == "toe" else heel
                r -= at[0] * fx + heel[1] * fh + toe[1] * ft
            elif len(pinned) > 1:
                r -= oracle.foot_jac(q, foot).T @ d["per_foot"][foot][k]
            else:
                r -= oracle.foot_jac(q, foot).T @ d["F"][k]
        R[k] = r
    return R, d


def worst_residual(out_dir: Path) -> EomResidual:
    """The row with the largest |r| / peak |τ| (:func:`residuals`)."""
    R, d = residuals(out_dir)
    peak = float(np.max(np.abs(d["U"])))
    k, i = np.unravel_index(int(np.argmax(np.abs(R))), R.shape)
    names = [f"base_{b}" for b in d["base"]] + list(d["joints"])
    return EomResidual(float(abs(R[k, i]) / peak), int(k), float(d["t"][k]), str(d["phase"][k]), names[i],
                       float(abs(R[k, i])), peak)
