"""The friction figures of the verification (results/verify.py): the ratio |F_x|/F_z where the
normal force is a force (F_z ≥ FORCE_RESOLUTION), and the cone's excess |F_x| − μ F_z in N
everywhere, so that two forces zero within the solver's tolerances do not read as a ratio."""
from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pytest

import gaitopt
from gaitopt.problem.gait import GaitProblem
from gaitopt.results.checks import failed_checks
from gaitopt.results.verify import FORCE_RESOLUTION, verify


@pytest.fixture(scope="module")
def coarse():
    sol = gaitopt.solve({"solver": {"intervals_stance": 30, "intervals_flight": 6}})
    assert sol.verified
    return GaitProblem(sol.config), sol


def _thawed(x):
    if isinstance(x, Mapping):
        return {k: _thawed(v) for k, v in x.items()}
    return np.array(x) if isinstance(x, np.ndarray) else x


def _with_force(coarse, fx: float, fz: float) -> dict:
    """The solution's raw arrays with the stance force at the fourth knot set to (fx, fz)."""
    problem, sol = coarse
    raw = _thawed(sol.raw)
    f = np.array(raw["stance"]["f"], float)
    f[:, 6] = fx, fz
    raw["stance"]["f"] = f
    return raw


def test_forces_zero_within_tolerances_are_no_ratio(coarse):
    problem, _ = coarse
    fig = verify(problem, _with_force(coarse, 1e-7, 1e-7))       # |F_x|/F_z = 1 > μ, both 0.1 µN
    assert fig["max_friction_ratio"] <= problem.config.constraints.mu + 1e-6
    assert fig["friction_cone_excess_N"] < 1e-6
    assert "max_friction_ratio" not in failed_checks(problem.config, fig)
    assert "friction_cone_excess_N" not in failed_checks(problem.config, fig)


def test_a_force_outside_the_cone_fails_where_the_normal_force_is_zero(coarse):
    problem, _ = coarse
    fig = verify(problem, _with_force(coarse, 0.05, 1e-7))
    assert fig["friction_cone_excess_N"] == pytest.approx(0.05, rel=1e-3)
    assert "friction_cone_excess_N" in failed_checks(problem.config, fig)


def test_a_force_outside_the_cone_fails_the_ratio_where_it_is_loaded(coarse):
    problem, _ = coarse
    fz = 100.0 * FORCE_RESOLUTION
    fig = verify(problem, _with_force(coarse, 0.9 * fz, fz))
    assert set(failed_checks(problem.config, fig)) >= {"max_friction_ratio"}


def test_a_kept_impulse_zero_within_tolerances_is_no_ratio():
    """The kept foot's impulse at touchdown: a normal impulse below IMPULSE_RESOLUTION gives no
    ratio (the double-support walk with swing_height = 0 read 1.62 on Λ_n = −5e-10 N s), its
    tangential part beyond the cone still counts, in N s; a loaded one keeps its ratio."""
    from gaitopt.config import Config
    from gaitopt.results.verify import IMPULSE_RESOLUTION, impulse_friction

    cfg = Config()
    lay = GaitProblem(cfg).dyn.layout
    mu = cfg.constraints.mu
    ratio, excess = impulse_friction([np.array([8e-10, -5e-10])], lay, mu)
    assert ratio == 0.0 and excess == pytest.approx(8e-10 + mu * 5e-10)
    fig = {"kept_impulse_friction_ratio": ratio, "kept_impulse_cone_excess_Ns": excess}
    assert not set(failed_checks(cfg, fig)) & set(fig)
    ratio, excess = impulse_friction([np.array([0.0, 3.0]), np.array([1e-4, 0.5 * IMPULSE_RESOLUTION])], lay, mu)
    fig = {"kept_impulse_friction_ratio": ratio, "kept_impulse_cone_excess_Ns": excess}
    assert ratio == 0.0 and excess == pytest.approx(1e-4 - mu * 0.5 * IMPULSE_RESOLUTION)
    assert set(failed_checks(cfg, fig)) & set(fig) == {"kept_impulse_cone_excess_Ns"}
    ratio, _ = impulse_friction([np.array([0.9, 1.0])], lay, mu)
    fig = {"kept_impulse_friction_ratio": ratio, "kept_impulse_cone_excess_Ns": 0.9 - mu}
    assert ratio == pytest.approx(0.9) and set(failed_checks(cfg, fig)) & set(fig) == set(fig)
