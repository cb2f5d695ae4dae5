"""The views of a 3-D solution: the steps after the solved one are its leg-swapped mirror images
(continuous across every landing), the base plot adds the lateral position, roll and yaw, the
force plot the lateral force, and the animation looks from an oblique camera.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gaitopt import config as C

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def test_oblique_projection_is_orthonormal_and_the_side_view_at_minus_90_degrees():
    from gaitopt.views.kinematics import OBLIQUE, oblique_projection

    np.testing.assert_allclose(oblique_projection(-90.0, 0.0), [[1, 0, 0], [0, 0, 1]], atol=1e-12)
    for P in (OBLIQUE, oblique_projection(30.0, 45.0)):
        np.testing.assert_allclose(P @ P.T, np.eye(2), atol=1e-12)
    assert abs(OBLIQUE[0, 1]) > 0.3 and abs(OBLIQUE[1, 1]) > 0.1    # a sideways step shows on screen


@pytest.fixture(scope="module")
def run_3d(tmp_path_factory):
    import gaitopt
    from gaitopt.views.data import load_run

    out = tmp_path_factory.mktemp("bolt3d_views") / "out"
    gaitopt.write_outputs(gaitopt.solve(C.load(EXAMPLES / "bolt_3d.toml")), out)
    return load_run(out)


@pytest.mark.slow
def test_mirrored_steps_are_continuous_and_mirror_the_lateral_motion(run_3d):
    from gaitopt.views.data import step

    run = run_3d
    parts = [step(run, k) for k in range(4)]
    cols = [c for c in run.traj if c.startswith(("base_", "q_"))]
    for a, b in zip(parts, parts[1:]):
        for c in cols:                        # positions (and the quaternion) carry over every landing
            assert abs(a[c][-1] - b[c][0]) < 1e-8, c
    odd, even = parts[1], parts[2]
    assert run.mirror_signs["FL_HAA"] == -1.0 and run.mirror_signs["FL_HFE"] == 1.0
    np.testing.assert_allclose(odd["q_FL_HAA"], -np.asarray(run.traj["q_FR_HAA"]))
    np.testing.assert_allclose(odd["q_FL_HFE"], run.traj["q_FR_HFE"])
    np.testing.assert_allclose(odd["base_roll"], -np.asarray(run.traj["base_roll"]))
    np.testing.assert_allclose(even["base_y"], run.traj["base_y"])
    # the lateral offset of an odd step is the step width's: y(T) + y(0) = σ w
    shift = float(odd["base_y"][0] + run.traj["base_y"][0])
    assert abs(shift) == pytest.approx(run.solution["step_width_m"], abs=1e-6)


@pytest.mark.slow
def test_3d_plots_show_the_lateral_motion_and_force(run_3d):
    from gaitopt.views import plots

    fig = plots.base_plot(run_3d, 2)
    labels = [a.get_ylabel() for a in fig.axes]
    assert any("lateral" in s for s in labels) and any("roll" in s for s in labels) and len(labels) >= 4
    fig = plots.grf_plot(run_3d, 2)
    assert any("lateral" in ln.get_label() for ln in fig.axes[0].get_lines())


@pytest.mark.slow
def test_3d_animation_is_drawn_from_the_oblique_camera(run_3d):
    from gaitopt.views.animate import render_frames
    from gaitopt.views.kinematics import OBLIQUE

    frames = render_frames(run_3d, count=1, fps=10)
    assert len(frames) == 3 and frames[0].ndim == 3
    assert not np.array_equal(frames[0], frames[-1])
    q = np.zeros(run_3d.model.dyn.nq)
    q[2] = 0.4
    p = run_3d.model.points(q, "oblique")
    assert set(p) == set(run_3d.model.points(q, "front"))
    base = run_3d.model.base
    np.testing.assert_allclose(p[base], OBLIQUE @ np.r_[0.0, run_3d.model.points(q, "front")[base]])
