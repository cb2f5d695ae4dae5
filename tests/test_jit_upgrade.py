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
from gaitopt.transcription import jit


@pytest.fixture
def upgrades(tmp_path, monkeypatch):
    monkeypatch.delenv("CC", raising=False)
    if jit.optimiser() is None:
        pytest.skip("needs tcc and gcc")
    monkeypatch.setenv("GAITOPT_CACHE", str(tmp_path))
    monkeypatch.setenv(jit.UPGRADE_ENV, "1")
    return tmp_path / "jit"


def _tiny(tag: str):
    x = cs.SX.sym("x", 3)
    return [cs.Function(f"{tag}_f", [x], [cs.sin(x) * x[0] + cs.exp(x[1]) / (1 + x[2] ** 2)]),
            cs.Function(f"{tag}_g", [x], [cs.cos(x).T @ x * x])]


def test_a_tcc_build_is_followed_by_an_optimised_one_that_later_builds_load(upgrades):
    fs = _tiny("upgrade_a")
    first = jit.Compile(fs, "gaitopt_test")
    got = first.result()
    assert not first.optimised and os.path.basename(first._cc).startswith("tcc")
    assert not first.upgrade_landed()             # begun at exit (or by start_upgrades), not now
    jit.start_upgrades()
    assert jit.wait_for_upgrades(120)
    assert first.upgrade_landed()
    # nothing of the background build is left: no lock, no temporary folder
    assert not list(upgrades.glob("*.building")) and not list(upgrades.glob("upgrade-*"))
    second = jit.Compile(fs, "gaitopt_test")
    opt = second.result()
    assert second.optimised and not second.upgrade_landed()
    assert {f.class_name() for f in opt} == {"External"}
    x0 = np.array([0.3, -1.2, 2.5])
    for a, b in zip(got, opt):
        assert np.array_equal(np.array(a(x0)), np.array(b(x0)))   # the same arithmetic, to the bit


def test_a_build_in_progress_elsewhere_is_not_started_twice_and_a_stale_one_is_taken_over(upgrades, monkeypatch):
    monkeypatch.setenv(jit.UPGRADE_ENV, "0")
    job = jit.Compile(_tiny("upgrade_b"), "gaitopt_test")
    job.result()                                  # tcc only: no optimised build yet
    monkeypatch.setenv(jit.UPGRADE_ENV, "1")
    locks = [lib.with_name(lib.name + ".building") for lib in job._optimised_libs]
    for lock in locks:
        lock.touch()                              # another process's build, under way
    before = len(jit._UPGRADES)
    jit._queue((job._optimiser, job._optimised_libs, job._sources))
    jit.start_upgrades()
    assert len(jit._UPGRADES) == before and not job.upgrade_landed()
    old = time.time() - 2 * jit.UPGRADE_STALE_S
    for lock in locks:
        os.utime(lock, (old, old))                # one that died without cleaning up
    jit._queue((job._optimiser, job._optimised_libs, job._sources))
    jit.start_upgrades()
    assert jit.wait_for_upgrades(120) and job.upgrade_landed()
    assert not any(lock.exists() for lock in locks)


def test_no_optimised_build_when_cc_is_set_or_they_are_turned_off(upgrades, monkeypatch):
    monkeypatch.setenv("CC", "tcc")
    assert jit.optimiser() is None
    monkeypatch.delenv("CC")
    monkeypatch.setenv(jit.UPGRADE_ENV, "0")
    before = len(jit._UPGRADES)
    job = jit.Compile(_tiny("upgrade_c"), "gaitopt_test")
    job.result()
    jit.start_upgrades()
    assert len(jit._UPGRADES) == before and not list(upgrades.glob("*.building"))
    assert not job.upgrade_landed()


def test_gaitopt_solve_moves_to_the_optimised_build_once_it_lands(upgrades):
    import gaitopt
    from gaitopt import api

    base = C.preset("paper")        # the least code to build with gcc (no contact or limit rows)
    cfg = dataclasses.replace(base, solver=dataclasses.replace(base.solver, intervals_stance=6,
                                                               intervals_flight=4))
    a = gaitopt.solve(cfg)
    jit.start_upgrades()
    assert jit.wait_for_upgrades(120)
    b = gaitopt.solve(cfg)
    built = [tr for tr, _ in api._BUILT.cache.values() if tr.compiled is not None and tr.compiled.optimised]
    assert built, "the built NLP was not rebuilt on the optimised code"
    assert {f.class_name() for f in built[0].derivatives["hess_lag"].find_functions()} >= {"External"}
    assert b.iterations == a.iterations and b.costs == a.costs     # bitwise the same iterates


def test_a_process_that_compiled_with_tcc_leaves_the_optimised_build_behind_at_exit(upgrades):
    """The command-line path: the build begins when the process exits and lands in the cache
    after it (its own session, low priority), for the next run."""
    import subprocess
    import sys

    code = ("import casadi as cs\nfrom gaitopt.transcription import jit\n"
            "x = cs.SX.sym('x', 3)\n"
            "fs = [cs.Function('upgrade_d', [x], [cs.sin(x) * cs.exp(x[0])])]\n"
            "job = jit.Compile(fs, 'gaitopt_test'); job.result()\n"
            "print(job.optimised, ' '.join(str(p) for p in job._optimised_libs))\n")
    out = subprocess.run([sys.executable, "-c", code], env=dict(os.environ), capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr[-1000:]
    optimised, *libs = out.stdout.split()
    assert optimised == "False" and libs
    deadline = time.time() + 120
    while time.time() < deadline and not all(os.path.exists(p) for p in libs):
        time.sleep(0.1)
    assert all(os.path.exists(p) for p in libs)
    while time.time() < deadline and list(upgrades.glob("*.building")):
        time.sleep(0.1)                           # the shell removes its lock after the move
    assert not list(upgrades.glob("*.building")) and not list(upgrades.glob("upgrade-*"))
