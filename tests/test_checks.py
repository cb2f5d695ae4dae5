"""The verification table (results/checks.py): a planted error in any figure is caught."""
from __future__ import annotations

from dataclasses import replace

import pytest

from gaitopt.config import Config, preset
from gaitopt.results.checks import FIGURES, check_rows, failed_checks

CHECKS = [f for f in FIGURES if f.is_check]


def _passing(cfg) -> dict:
    """A figure set just inside every bound."""
    fig = {}
    for f in FIGURES:
        if not f.is_check:
            fig[f.key] = 1.0
            continue
        b = f.bound(cfg)
        fig[f.key] = {"max": b * 0.5 if b > 0 else b - 1, "min": b + 1, "abs": 0.5 * b}[f.kind]
    return fig


@pytest.mark.parametrize("check", CHECKS, ids=[f.key for f in CHECKS])
def test_a_planted_violation_fails_exactly_that_check(check):
    cfg = Config()
    fig = _passing(cfg)
    assert failed_checks(cfg, fig) == []
    b = check.bound(cfg)
    fig[check.key] = {"max": b + abs(b) * 1e-3 + 1e-12, "min": b - abs(b) * 1e-3 - 1e-12, "abs": -1.01 * b}[check.kind]
    assert failed_checks(cfg, fig) == [check.key]
    row = next(r for r in check_rows(cfg, fig) if r["figure"] == check.key)
    assert row["ok"] is False and row["tolerance"]


def test_switched_off_constraints_are_not_checked():
    cfg = preset("paper")             # contact, clearance and limits off
    fig = _passing(cfg)
    fig["min_normal_force_N"] = -100.0
    fig["max_torque_ratio"] = 3.0
    assert failed_checks(cfg, fig) == []
    fig["periodicity_q"] = 1.0
    assert failed_checks(cfg, fig) == ["periodicity_q"]


def test_tolerances_follow_the_config():
    cfg = Config()
    loose = replace(cfg, solver=replace(cfg.solver, verify_power_tol=2.0))
    fig = _passing(cfg)
    fig["energy_balance_residual_W"] = 1.0
    assert failed_checks(cfg, fig) == ["energy_balance_residual_W"] and failed_checks(loose, fig) == []
