"""solver.mesh_grading: the collocation mesh graded towards both ends of every phase
(collocation.graded_knots), and its bad values refused in one line."""
from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from gaitopt import config as C
from gaitopt.errors import ConfigError
from gaitopt.problem.gait import GaitProblem
from gaitopt.transcription.collocation import GRADING_GROWTH, build, default_mesh, graded_knots


def test_uniform_at_one():
    np.testing.assert_array_equal(graded_knots(60, 1.0), np.linspace(0, 1, 61))


@pytest.mark.parametrize("N, first", [(4, 0.25), (12, 0.25), (60, 0.25), (60, 0.5), (7, 0.05)])
def test_graded_knots_grow_geometrically_from_both_ends(N, first):
    k = graded_knots(N, first)
    h = np.diff(k)
    assert len(k) == N + 1 and k[0] == 0.0 and k[-1] == 1.0 and np.all(h > 0)
    np.testing.assert_allclose(h, h[::-1], rtol=1e-12)             # symmetric
    # the interval d intervals from the nearer end: first·growth^d times an interior one, at most 1
    d = np.minimum(np.arange(N), np.arange(N)[::-1])
    want = np.minimum(1.0, first * GRADING_GROWTH ** d)
    np.testing.assert_allclose(h / h.sum(), want / want.sum(), rtol=1e-12)
    assert h[0] < h[N // 2]


def test_the_default_mesh_of_a_problem_is_graded_by_its_config():
    cfg = C.with_settings(C.Config(), {"solver": {"mesh_grading": 0.25, "intervals_stance": 20,
                                                  "intervals_flight": 8, "jit": False}})
    problem = GaitProblem(cfg)
    mesh = default_mesh(problem)
    for ph in problem.phases:
        np.testing.assert_array_equal(mesh[ph.name], graded_knots(ph.intervals, 0.25))
    h = np.diff(mesh["stance"])
    assert h[0] == pytest.approx(0.25 * h.max()) and h[-1] == pytest.approx(h[0])
    tr = build(problem)
    for ph in problem.phases:
        np.testing.assert_array_equal(tr.mesh[ph.name], mesh[ph.name])


@pytest.mark.parametrize("settings, words", [
    ({"solver": {"mesh_grading": 0.0}}, "between 0.05 and 1"),
    ({"solver": {"mesh_grading": 1.5}}, "between 0.05 and 1"),
    ({"solver": {"mesh_grading": float("nan")}}, "finite number"),
    ({"solver": {"mesh_grading": 0.5, "name": "adjoint-cg"}}, "grades the collocation mesh"),
])
def test_bad_grading_is_refused(settings, words):
    with pytest.raises(ConfigError, match=words):
        C.validate(C.with_settings(C.Config(), settings))


def test_the_cli_names_the_field_in_one_line(tmp_path):
    r = subprocess.run([sys.executable, "-m", "gaitopt", "solve", "--set", "solver.mesh_grading=2", "-q",
                        "--out", str(tmp_path / "o")], capture_output=True, text=True)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    lines = [line for line in r.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "solver.mesh_grading" in lines[0]
