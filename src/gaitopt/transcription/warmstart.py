"""A solution as the starting point of another transcription: its raw arrays
evaluated on another mesh's collocation points, through the Hermite–Simpson
interpolants (cubic state, quadratic acceleration, torque and force;
Kelly 2017, §4.2)."""
from __future__ import annotations

import numpy as np

from ..problem.gait import GaitProblem
from .collocation import point_fractions
from .sampling import _cubic, _quad, mesh as mesh_of


def same_mesh(a: np.ndarray, b: np.ndarray) -> bool:
    return len(a) == len(b) and bool(np.allclose(a, b, rtol=0, atol=1e-12))


def phase_on_mesh(ph: dict, duration: float, target: np.ndarray) -> dict:
    """Phase arrays ``ph`` (on their own mesh) at the 2N+1 points of mesh ``target``."""
    src = mesh_of(ph)
    if same_mesh(src, target):
        return {k: np.array(ph[k], float) for k in ("q", "v", "a", "tau", "f")} | {"mesh": target.copy()}
    cols = {k: [] for k in ("q", "v", "a", "tau", "f")}
    for s in point_fractions(target):
        k = int(np.clip(np.searchsorted(src, s, side="right") - 1, 0, len(src) - 2))
        h = (src[k + 1] - src[k]) * duration
        u = np.array([(s - src[k]) / (src[k + 1] - src[k])])
        i0, im, i1 = 2 * k, 2 * k + 1, 2 * k + 2
        cols["q"].append(_cubic(ph["q"][:, i0], ph["v"][:, i0], ph["v"][:, im], ph["v"][:, i1], u, h))
        cols["v"].append(_cubic(ph["v"][:, i0], ph["a"][:, i0], ph["a"][:, im], ph["a"][:, i1], u, h))
        for key in ("a", "tau", "f"):
            y = np.asarray(ph[key], float)
            cols[key].append(_quad(y[:, i0], y[:, im], y[:, i1], u))
    out = {k: np.hstack(v) for k, v in cols.items()}
    out["mesh"] = target.copy()
    return out


def raw_on_mesh(problem: GaitProblem, raw: dict, mesh: dict) -> dict:
    """``raw`` (a solution's hand-over: α, impulse, per phase arrays, and the design variables'
    values and the solved step period where it has them) on ``mesh``."""
    alpha = float(raw["alpha"])
    out = {"alpha": alpha, "impulse": np.asarray(raw["impulse"], float)}
    if "design" in raw:
        out["design"] = raw["design"]
    if "step_period" in raw:
        out["step_period"] = float(raw["step_period"])
    period = float(raw.get("step_period", problem.config.gait.step_period))
    for ph in problem.phases:
        out[ph.name] = phase_on_mesh(raw[ph.name], float(ph.fraction(alpha)) * period, mesh[ph.name])
        if "impulse" in raw[ph.name]:     # the touchdown within the step that begins it
            out[ph.name]["impulse"] = np.asarray(raw[ph.name]["impulse"], float)
    return out
