"""Every example's trajectory.csv obeys the equations of motion, per Pinocchio (tests/eom_check.py):
at every row, knots, midpoints and the rows between them, |M a + h − Sᵀτ − J_cᵀ f| stays within 1 %
of the trajectory's peak |τ|.  Between the collocation points the rows are the Hermite–Simpson
interpolants, so this measures whether the mesh resolves the motion where it changes fastest:
after touchdown and before lift-off (the graded mesh, solver.mesh_grading)."""
from __future__ import annotations

from pathlib import Path

import pytest

import gaitopt

from eom_check import worst_residual

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
TOLERANCE = 0.01        # of the peak |τ|
# the solves that take more than a few seconds
# (the flat-footed Kelly walker is checked in the fast suite by tests/test_flat_feet.py, its toe-off
# by tests/test_foot_rotation.py)
SLOW = {"bolt", "five_link_urdf", "light_runner_2ms", "talos_legs", "g1_legs", "kelly_walker_feet",
        "kelly_walker_toe_off", "kelly_walker_heel_toe", "hop"}
# the planar examples (this check's oracle is the planar model): the 3-D ones are checked against
# Pinocchio's 3-D model in tests/test_three_d.py (Bolt), and G1's 3-D walk does not verify (docs/robots.md)
TOMLS = sorted(p.stem for p in EXAMPLES.glob("*.toml")
               if p.stem != "drives" and 'base = "floating"' not in p.read_text())


def _solved(config, out: Path, go_on: bool = False) -> Path:
    """``config`` solved, converged and verified, written to ``out``; ``go_on``: a solve that
    stopped at IPOPT's acceptable level goes on from where it stopped (a warm start of the same
    NLP), and must then converge."""
    if go_on:
        solver = gaitopt.Solver(config)
        sol = solver.solve()
        if sol.status == "acceptable":
            sol = solver.solve(guess=sol)
    else:
        sol = gaitopt.solve(config)
    assert sol.success and sol.verified, (sol.status, sol.failed_checks)
    gaitopt.write_outputs(sol, out)
    return out


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.slow) if n in SLOW else n for n in TOMLS])
def test_every_example_obeys_the_equations_of_motion(name, tmp_path):
    worst = worst_residual(_solved(str(EXAMPLES / f"{name}.toml"), tmp_path / name))
    assert worst.relative <= TOLERANCE, worst


def test_the_check_finds_a_wrong_torque(solved_dir, tmp_path):
    """A 2 % change of one torque column (of the shared default solve) fails the 1 % check."""
    import shutil

    out = tmp_path / "changed"
    shutil.copytree(solved_dir, out)
    csv = (out / "trajectory.csv").read_text().splitlines()
    head = csv[0].split(",")
    col = head.index("tau_left_knee")
    rows = [csv[0]]
    for line in csv[1:]:
        cells = line.split(",")
        cells[col] = repr(float(cells[col]) * 1.02 + 3.0)
        rows.append(",".join(cells))
    (out / "trajectory.csv").write_text("\n".join(rows) + "\n")
    assert worst_residual(solved_dir).relative <= TOLERANCE
    assert worst_residual(out).relative > TOLERANCE


@pytest.mark.parametrize("intervals", [60, pytest.param(120, marks=pytest.mark.slow)])
def test_the_default_walk_verdict_is_the_same_at_60_and_120_stance_intervals(intervals, tmp_path):
    # at 120 stance intervals IPOPT stops at its acceptable level (since the released foot's least
    # upward speed is 4h/T): the solve goes on from there, and must then converge
    worst = worst_residual(_solved({"gait": {"kind": "walk"}, "solver": {"intervals_stance": intervals}},
                                   tmp_path / "walk", go_on=True))
    assert worst.relative <= TOLERANCE, worst
