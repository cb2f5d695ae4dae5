"""The lateral guide's reaction (``robot.lateral = "guided"``, models/guided.py): the largest
force along y and the largest moments about roll and yaw that holding the 3-D robot in its
sagittal plane takes, at the collocation points.  Zero for a robot that would move in its
plane unguided (legs and masses in the plane); otherwise what a real robot's own lateral
joints, or a boom, would have to supply."""
from __future__ import annotations

import numpy as np

from ..models.guided import GuidedDynamics


def figures(problem, raw: dict) -> dict[str, float]:
    """``lateral_guide_force_N``, ``lateral_guide_roll_moment_Nm``, ``lateral_guide_yaw_moment_Nm``
    (largest magnitudes over the step); none for a model without the guide."""
    dyn = problem.dyn
    if not isinstance(dyn, GuidedDynamics):
        return {}
    worst = np.zeros(3)
    for ph in problem.phases:
        d = raw[ph.name]
        q, v, a, tau = (np.asarray(d[k], float) for k in ("q", "v", "a", "tau"))
        f = np.asarray(d["f"], float) if ph.contacts else None
        for k in range(q.shape[1]):
            lam = dyn.guide_wrench(q[:, k], v[:, k], a[:, k], tau[:, k], None if f is None else f[:, k], ph.contacts)
            worst = np.maximum(worst, np.abs(lam))
    return {"lateral_guide_force_N": float(worst[0]), "lateral_guide_roll_moment_Nm": float(worst[1]),
            "lateral_guide_yaw_moment_Nm": float(worst[2])}
