"""What a robot would need to run the replay's controller, and the MuJoCo model, as files.

``--export-controller FILE.json|FILE.csv`` writes the phase-indexed reference tables the
replay ran (:class:`.controller.Reference`, the same uniform grid in the phase p) and the gains:

    p = base x − x of the current stance foot
    τ = τ_ff(p) + Kp (q_ref(p) − q) + Kd (v_ref(p) · ẋ / ẋ_ref(p) − v),  clipped at ±τ_limit

read by linear interpolation between rows, held beyond the first and last rows; on odd steps
(stance on the mirror foot) every joint follows its mirror joint's columns (``mirror``).  The
JSON holds everything; the CSV is the table, one row per phase, with the gains and torque
limits as constant columns.  ``--export-mjcf FILE`` writes the MuJoCo model (:func:`.mjcf.mjcf`).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import ConfigError


def controller_columns(joints) -> list[str]:
    """The reference table's columns (Reference's order), after the phase."""
    return ([f"q_ref_{j}" for j in joints] + [f"v_ref_{j}" for j in joints] + [f"tau_ff_{j}" for j in joints]
            + ["v_base_x_ref", "grf_x", "grf_z"])


def controller_dict(plan, gains) -> dict:
    ref = plan.reference()
    kp, kd = gains.arrays(plan.joints, plan.joint_types or None)
    cols = controller_columns(plan.joints)
    return {"format": "gaitopt-controller/1",
            "law": "p = base_x - stance_foot_x; tau = tau_ff(p) + Kp (q_ref(p) - q) + Kd (v_ref(p) * v_base_x / "
                   "v_base_x_ref(p) - v), clipped at +-tau_limit; linear interpolation in p, held beyond the table; "
                   + ("legs swap at each touchdown, odd steps follow the mirror joint's columns" if plan.swaps else
                      "a hop: every touchdown lands the stance foot, no leg swap"),
            "joints": list(plan.joints), "mirror": dict(plan.mirror) if plan.swaps else {},
            "stance_foot_first": plan.stance_foot,
            "step_length_m": plan.S, "step_period_s": plan.T,
            "kp_N_m_per_rad": dict(zip(plan.joints, kp.tolist())),
            "kd_N_m_s_per_rad": dict(zip(plan.joints, kd.tolist())),
            "tau_limit_N_m": dict(zip(plan.joints, np.asarray(plan.tau_limit, float).tolist())),
            "phase_m": ref._pg.tolist(),
            "columns": {c: ref.tab_p[:, k].tolist() for k, c in enumerate(cols)}}


def write_controller(path, plan, gains) -> Path:
    from ..fileio import write_text

    path = Path(path)
    d = controller_dict(plan, gains)
    if path.suffix.lower() == ".json":
        from ..results.io import json_text

        return write_text(path, json_text(d))
    if path.suffix.lower() != ".csv":
        raise ConfigError("--export-controller", f"got {str(path)!r}; must end in .json or .csv")
    head = ["phase_m", *d["columns"]] + [f"kp_{j}" for j in plan.joints] + [f"kd_{j}" for j in plan.joints] \
        + [f"tau_limit_{j}" for j in plan.joints]
    const = [d["kp_N_m_per_rad"][j] for j in plan.joints] + [d["kd_N_m_s_per_rad"][j] for j in plan.joints] \
        + [d["tau_limit_N_m"][j] for j in plan.joints]
    table = np.column_stack([d["phase_m"], *d["columns"].values()])
    tail = ",".join(repr(float(c)) for c in const)
    lines = [",".join(head)] + [",".join(repr(float(x)) for x in row) + "," + tail for row in table]
    return write_text(path, "\n".join(lines) + "\n")


def check_export_path(path, option: str, suffixes: tuple) -> None:
    """Bad export paths are bad input (one line, exit 2) before any work."""
    from ..fileio import check_writable_dir

    if not str(path).lower().endswith(suffixes):
        raise ConfigError(option, f"got {str(path)!r}; must end in {' or '.join(suffixes)}")
    check_writable_dir(Path(path).resolve().parent, option)
