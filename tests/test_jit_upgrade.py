"""The optimised build of the compiled derivatives (transcription/jit.py: OPT_FLAGS): made in the
background after a tcc compile, used by later builds from the cache, the same numbers."""
from __future__ import annotations

import dataclasses
import os
import time

import casadi as cs
import numpy as np
import pytest

from gaitopt import config as C
from gaitopt.problem.gait import GaitProblem
from gaitopt.transcription import jit
from gaitopt.transcription.collocation import build


def _small():
    base = C.Config()
    return dataclasses.replace(base, solver=dataclasses.replace(base.solver, intervals_stance=6,
                                                                intervals_flight=4))


@pytest.fixture
def upgrades(tmp_path, monkeypatch):
    monkeypatch.delenv("CC", raising=False)
    if jit.optimiser() is None:
        pytest.skip("needs tcc and gcc")
    monkeypatch.setenv("GAITOPT_CACHE", str(tmp_path))
    monkeypatch.setenv(jit.UPGRADE_ENV, "1")
    return tmp_path / "jit"


def _values(tr, x0, lam):
    pv = tr.parameter_values()
    out = []
    for key, args in (("grad_f", (x0, pv)), ("jac_g", (x0, pv)), ("hess_lag", (x0, pv, 0.7, lam))):
        r = tr.derivatives[key](*args)
        out.append(np.array(cs.densify(r[-1] if isinstance(r, (list, tuple)) else r)))
    return out


def test_a_tcc_build_is_followed_by_an_optimised_one_that_later_builds_load(upgrades):
    first = build(GaitProblem(_small()))
    assert not first.compiled.optimised and os.path.basename(first.compiled._cc).startswith("tcc")
    assert jit.wait_for_upgrades(120)
    assert first.compiled.upgrade_landed()
    # nothing of the background build is left: no lock, no temporary folder
    assert not list(upgrades.glob("*.building")) and not list(upgrades.glob("upgrade-*"))
    second = build(GaitProblem(_small()))
    assert second.compiled.optimised and not second.compiled.upgrade_landed()
    assert {f.class_name() for f in second.derivatives["hess_lag"].find_functions()} >= {"External"}
    rng = np.random.default_rng(2)
    x0 = first.layout.guess * (1 + 0.05 * rng.standard_normal(first.layout.size))
    lam = rng.standard_normal(first.g.shape[0])
    for a, b in zip(_values(first, x0, lam), _values(second, x0, lam)):
        assert np.array_equal(a, b)          # the same arithmetic: the same numbers to the bit


def test_a_build_in_progress_elsewhere_is_not_started_twice_and_a_stale_one_is_taken_over(upgrades, monkeypatch):
    monkeypatch.setenv(jit.UPGRADE_ENV, "0")
    tr = build(GaitProblem(_small()))             # tcc only: no optimised build yet
    job = tr.compiled
    monkeypatch.setenv(jit.UPGRADE_ENV, "1")
    locks = [lib.with_name(lib.name + ".building") for lib in job._optimised_libs]
    for lock in locks:
        lock.touch()                              # another process's build, under way
    before = len(jit._UPGRADES)
    job._upgrade()
    assert len(jit._UPGRADES) == before and not job.upgrade_landed()
    old = time.time() - 2 * jit.UPGRADE_STALE_S
    for lock in locks:
        os.utime(lock, (old, old))                # one that died without cleaning up
    job._upgrade()
    assert jit.wait_for_upgrades(120) and job.upgrade_landed()
    assert not any(lock.exists() for lock in locks)


def test_no_optimised_build_when_cc_is_set_or_they_are_turned_off(upgrades, monkeypatch):
    monkeypatch.setenv("CC", "tcc")
    assert jit.optimiser() is None
    monkeypatch.delenv("CC")
    monkeypatch.setenv(jit.UPGRADE_ENV, "0")
    before = len(jit._UPGRADES)
    tr = build(GaitProblem(_small()))
    assert len(jit._UPGRADES) == before and not list(upgrades.glob("*.building"))
    assert not tr.compiled.upgrade_landed()


def test_gaitopt_solve_moves_to_the_optimised_build_once_it_lands(upgrades):
    import gaitopt
    from gaitopt import api

    cfg = _small()
    a = gaitopt.solve(cfg)
    assert jit.wait_for_upgrades(120)
    b = gaitopt.solve(cfg)
    built = [tr for tr, _ in api._BUILT.cache.values() if tr.compiled is not None and tr.compiled.optimised]
    assert built, "the built NLP was not rebuilt on the optimised code"
    assert b.iterations == a.iterations and b.costs == a.costs     # bitwise the same iterates
