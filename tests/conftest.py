"""Shared fixtures: one default solve per test session."""
from __future__ import annotations

import os

os.environ.setdefault("MPLBACKEND", "Agg")  # headless before anything imports pyplot
# no background optimised builds of the compiled derivatives (transcription/jit.py): each new robot
# or constraint set in the suite would start a 2-5 s gcc beside the two test workers;
# tests/test_jit_upgrade.py turns them on where it tests them
os.environ.setdefault("GAITOPT_JIT_UPGRADE", "0")

import pytest  # noqa: E402


@pytest.fixture(scope="session")
def default_solution():
    """The default configuration solved once per session (about 20 s)."""
    import gaitopt

    return gaitopt.solve()


@pytest.fixture(scope="session")
def solved_dir(tmp_path_factory, default_solution):
    """Directory with robot.urdf, trajectory.csv, solution.json of the default
    configuration.  Treat it as read-only: copy it before writing into it."""
    import gaitopt

    d = tmp_path_factory.mktemp("solved")
    gaitopt.write_outputs(default_solution, d)
    return d


# Hypothesis: "ci" (default) is derandomised and quick, so `make test` is repeatable;
# HYPOTHESIS_PROFILE=explore runs many more random examples.
from hypothesis import settings as _hsettings  # noqa: E402

_hsettings.register_profile("ci", max_examples=60, derandomize=True, deadline=None)
_hsettings.register_profile("explore", max_examples=2000, deadline=None)
_hsettings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
