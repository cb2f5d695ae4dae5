"""Actuator requirements (the paper's Table III) from dense samples."""
from __future__ import annotations

import numpy as np

# Table III of the paper (hip, knee): what `gaitopt solve` prints beside ours.
PAPER_TABLE_III = {
    "hip": {"peak_speed_rad_s": 14.5, "peak_torque_Nm": 48.2, "peak_positive_power_W": 355.0,
            "peak_negative_power_W": -699.0, "mean_power_W": 27.9},
    "knee": {"peak_speed_rad_s": 11.6, "peak_torque_Nm": 117.6, "peak_positive_power_W": 1265.0,
             "peak_negative_power_W": -849.0, "mean_power_W": -5.37},
    "total_mean_power_W": 45.1,
}

def is_paper_case(cfg) -> bool:
    """Table I robot and Table II gait: only then is Table III a comparison."""
    from dataclasses import replace

    from ..config import Gait, Robot

    r, d, g = cfg.robot, Robot(), Gait()
    same_robot = replace(r, hip=d.hip, knee=d.knee, hip_width=d.hip_width) == d   # links, gravity, no URDF
    return same_robot and (cfg.gait.kind, cfg.gait.step_length, cfg.gait.step_period) == (
        g.kind, g.step_length, g.step_period)


ROWS = (
    ("peak_speed_rad_s", "peak angular velocity [rad/s]"),
    ("peak_torque_Nm", "peak torque [N m]"),
    ("peak_positive_power_W", "peak power (positive) [W]"),
    ("peak_negative_power_W", "peak power (negative) [W]"),
    ("mean_power_W", "consumption power [W]"),
    ("rms_torque_Nm", "RMS torque [N m]"),
)


def joint_requirements(t: np.ndarray, omega: np.ndarray, tau: np.ndarray, period: float) -> dict:
    """Table III figures of one joint over one step."""
    p = omega * tau
    return {
        "peak_speed_rad_s": float(np.max(np.abs(omega))),
        "peak_torque_Nm": float(np.max(np.abs(tau))),
        "peak_positive_power_W": float(max(np.max(p), 0.0)),
        "peak_negative_power_W": float(min(np.min(p), 0.0)),
        "mean_power_W": float(np.trapezoid(p, t) / period),
        "mean_positive_power_W": float(np.trapezoid(np.maximum(p, 0), t) / period),
        "rms_torque_Nm": float(np.sqrt(np.trapezoid(tau**2, t) / period)),
    }


def by_type(per_joint: dict, mirror: dict, types: dict) -> dict:
    """Combine a joint with its mirror image: by the left/right symmetry the
    pair over one step is one joint over a full stride (two steps), which is
    how the paper's Table III reports 'hip' and 'knee'.  Each pair is labelled
    by its actuator type (``types``: joint → type), or by the joint's name where
    two pairs share a type."""
    out, seen = {}, set()
    count: dict = {}
    for j, m in mirror.items():
        if j not in seen:
            seen |= {j, m}
            count[types[j]] = count.get(types[j], 0) + 1
    seen = set()
    for j, m in mirror.items():
        if j in seen:
            continue
        seen |= {j, m}
        a, b = per_joint[j], per_joint[m]
        kind = types[j] if count[types[j]] == 1 else j
        out[kind] = {
            "peak_speed_rad_s": max(a["peak_speed_rad_s"], b["peak_speed_rad_s"]),
            "peak_torque_Nm": max(a["peak_torque_Nm"], b["peak_torque_Nm"]),
            "peak_positive_power_W": max(a["peak_positive_power_W"], b["peak_positive_power_W"]),
            "peak_negative_power_W": min(a["peak_negative_power_W"], b["peak_negative_power_W"]),
            "mean_power_W": 0.5 * (a["mean_power_W"] + b["mean_power_W"]),
            "mean_positive_power_W": 0.5 * (a["mean_positive_power_W"] + b["mean_positive_power_W"]),
            "rms_torque_Nm": float(np.sqrt(0.5 * (a["rms_torque_Nm"] ** 2 + b["rms_torque_Nm"] ** 2))),
        }
    return out


def format_table(types: dict, total: float, paper: bool = True) -> str:
    """Plain-text table of our figures beside the paper's Table III."""
    kinds = list(types)
    head = f"{'actuator requirements':34s}" + "".join(
        f"{k + ' (gaitopt)':>16s}" + (f"{k + ' (paper)':>14s}" if paper and k in PAPER_TABLE_III else "")
        for k in kinds)
    lines = [head, "-" * len(head)]
    for key, label in ROWS:
        row = f"{label:34s}"
        for k in kinds:
            row += f"{types[k][key]:16.4g}"
            if paper and k in PAPER_TABLE_III:
                ref = PAPER_TABLE_III[k].get(key)
                row += f"{ref:14.4g}" if ref is not None else f"{'-':>14s}"
        lines.append(row)
    tot = f"{'total consumption power of robot [W]':34s}{total:16.4g}"
    if paper:
        tot += f"{PAPER_TABLE_III['total_mean_power_W']:14.4g}"
    lines.append(tot)
    return "\n".join(lines)
