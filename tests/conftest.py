"""Shared fixtures: one default solve per test session."""
from __future__ import annotations

import os
import shutil
import tempfile

os.environ.setdefault("MPLBACKEND", "Agg")  # headless before anything imports pyplot

import pytest  # noqa: E402

_CACHE_KEY = "gaitopt_cache"
_OWN_CACHE = pytest.StashKey[str]()


def pytest_configure(config):
    """The run's own gaitopt cache (GAITOPT_CACHE, diskcache.py): a temporary folder made by the
    controlling process, shared by its xdist workers (they inherit the environment and are told
    it in their workerinput too) and removed at the end, so that no test reads or writes the
    user's cache."""
    given = getattr(config, "workerinput", {}).get(_CACHE_KEY)
    if given is None:
        given = tempfile.mkdtemp(prefix="gaitopt-test-cache-")
        config.stash[_OWN_CACHE] = given
    os.environ["GAITOPT_CACHE"] = given


@pytest.hookimpl(optionalhook=True)
def pytest_configure_node(node):
    """pytest-xdist: a worker gets the controller's cache folder."""
    node.workerinput[_CACHE_KEY] = os.environ["GAITOPT_CACHE"]


def pytest_unconfigure(config):
    own = config.stash.get(_OWN_CACHE, None)
    if own is not None:
        shutil.rmtree(own, ignore_errors=True)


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


# The heaviest modules first (seconds per module, measured: test_sweep's about 70 (a Dask cluster, SIGKILLs);
# the others 43, 38, 29, 25, 21, 19, 19, 17, 11,
# 10, 10, 10), the light ones last to fill the gaps: `make test`'s two workers take whole modules
# (pytest-xdist's loadscope), in collection order with --no-loadscope-reorder (the Makefile's);
# xdist's own order, by number of tests, began with the many cheap config tests, and one worker
# finished 10 s after the other.  Within a module the order is kept.
_HEAVY_FIRST = ("test_sweep",
                "test_reliability", "test_solver_api", "test_kkt_split", "test_replay", "test_starts", "test_fuzz",
                "test_adjoint", "test_views", "test_derivatives", "test_derivcache", "test_report", "test_cache_build")


def pytest_collection_modifyitems(config, items):
    rank = {name: i for i, name in enumerate(_HEAVY_FIRST)}
    items.sort(key=lambda item: rank.get(item.module.__name__.rpartition(".")[2] if item.module else "", len(rank)))


# Hypothesis: "ci" (default) is derandomised and quick, so `make test` is repeatable;
# HYPOTHESIS_PROFILE=explore runs many more random examples.
from hypothesis import settings as _hsettings  # noqa: E402

_hsettings.register_profile("ci", max_examples=60, derandomize=True, deadline=None)
_hsettings.register_profile("explore", max_examples=2000, deadline=None)
_hsettings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
