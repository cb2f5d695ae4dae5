"""``gaitopt cache build``: the optimised build of the compiled derivatives (transcription/jit.py:
OPT_FLAGS), made on request and waited for, loaded by later builds from the cache, the same
numbers; and no process of gaitopt's left running after a solve, a build or a process's exit."""
from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
from pathlib import Path

import casadi as cs
import numpy as np
import pytest

from gaitopt import cache_command
from gaitopt import config as C
from gaitopt.transcription import jit


def children(pid: int | None = None) -> list[int]:
    """The processes whose parent is ``pid`` (default: this one), zombies included, from /proc."""
    pid = os.getpid() if pid is None else pid
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            status = (entry / "status").read_text()
        except OSError:
            continue                            # gone meanwhile
        ppid = next((line.split()[1] for line in status.splitlines() if line.startswith("PPid:")), None)
        if ppid == str(pid):
            found.append(int(entry.name))
    return sorted(found)


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.delenv("CC", raising=False)
    if jit.optimiser() is None:
        pytest.skip("needs tcc and gcc")
    monkeypatch.setenv("GAITOPT_CACHE", str(tmp_path))
    return tmp_path / "jit"


def _tiny(tag: str):
    x = cs.SX.sym("x", 3)
    return [cs.Function(f"{tag}_f", [x], [cs.sin(x) * x[0] + cs.exp(x[1]) / (1 + x[2] ** 2)]),
            cs.Function(f"{tag}_g", [x], [cs.cos(x).T @ x * x])]


def _small() -> C.Config:
    """The least code to build with gcc (the paper's formulation: no contact or limit rows)."""
    base = C.preset("paper")
    return dataclasses.replace(base, solver=dataclasses.replace(base.solver, intervals_stance=6, intervals_flight=4))


def test_the_optimised_build_is_made_on_request_and_later_builds_load_it(cache):
    fs = _tiny("build_a")
    before = children()
    with jit.recording() as made:
        first = jit.Compile(fs, "gaitopt_test")
    got = first.result()
    assert made == [first]
    assert not first.optimised and os.path.basename(first._cc).startswith("tcc")
    assert not first.upgrade_landed()             # nothing built unless asked for
    built = []
    assert jit.build_optimised(made, lambda lib, what: built.append((lib, what))) == []
    assert sorted(lib for lib, _ in built) == sorted(first._optimised_libs)
    assert all("-O1" in what for _, what in built)
    assert first.upgrade_landed() and children() == before
    assert not list(cache.glob("build-*")) and not list(cache.glob("tmp*"))   # no temporary folder left
    assert jit.build_optimised(made) == []        # built already: nothing to do
    second = jit.Compile(fs, "gaitopt_test")
    opt = second.result()
    assert second.optimised and not second.upgrade_landed()
    assert {f.class_name() for f in opt} == {"External"}
    x0 = np.array([0.3, -1.2, 2.5])
    for a, b in zip(got, opt):
        assert np.array_equal(np.array(a(x0)), np.array(b(x0)))   # the same arithmetic, to the bit


def test_no_optimised_build_when_cc_is_set(cache, monkeypatch):
    monkeypatch.setenv("CC", "tcc")
    assert jit.optimiser() is None
    with jit.recording() as made:
        job = jit.Compile(_tiny("build_b"), "gaitopt_test")
    job.result()
    assert jit.build_optimised(made) == [] and not job._optimised_libs
    assert not any("-O1" in p.name for p in cache.iterdir())


def test_a_failed_build_says_so_and_leaves_nothing_behind(cache, monkeypatch):
    with jit.recording() as made:
        job = jit.Compile(_tiny("build_c"), "gaitopt_test")
    job.result()
    monkeypatch.setattr(jit, "OPT_FLAGS", ("-O1", "-fno-such-flag", "-fPIC", "-shared"))
    before = children()
    errors = jit.build_optimised(made)
    assert errors and "no-such-flag" in errors[0]
    assert not job.upgrade_landed() and children() == before and not list(cache.glob("build-*"))


def test_a_solve_after_cache_build_loads_the_optimised_libraries_and_gives_the_same_numbers(cache):
    import gaitopt
    from gaitopt import api

    cfg = _small()
    before = children()
    a = gaitopt.solve(cfg)
    assert children() == before                   # nothing left running by a solve
    assert not any(tr.compiled.optimised for tr, _ in api._BUILT.cache.values() if tr.compiled is not None)
    lines = []
    built, errors = cache_command.build(cfg, log=lines.append)
    assert not errors and built and len(lines) == len(built) and all(s.startswith("built ") for s in lines)
    assert children() == before                   # every compiler it started waited for
    assert any("pieces" in p.name for p in built) and any("verify" in p.name for p in built)
    assert cache_command.build(cfg) == ([], [])   # all in the cache now
    b = gaitopt.solve(cfg)
    assert children() == before
    built_now = [tr for tr, _ in api._BUILT.cache.values() if tr.compiled is not None and tr.compiled.optimised]
    assert built_now, "the built NLP was not rebuilt on the optimised code"
    assert {f.class_name() for f in built_now[0].derivatives["hess_lag"].find_functions()} >= {"External"}
    assert b.iterations == a.iterations and b.costs == a.costs     # bitwise the same iterates


_ELSEWHERE = """
import json, sys
import gaitopt
from gaitopt import api, cache_command
sys.path.insert(0, sys.argv[1])
from test_cache_build import _small, children
cfg = _small()
a = gaitopt.solve(cfg)
after_solve = children()
optimised = [str(p) for tr, _ in api._BUILT.cache.values() if tr.compiled is not None
             for p in tr.compiled._optimised_libs]
if sys.argv[2] == "build":
    built, errors = cache_command.build(cfg)
    assert built and not errors, errors
print(json.dumps([a.iterations > 0, after_solve, children(), optimised]))
"""


@pytest.mark.parametrize("then", ["exit", "build"])
def test_a_process_leaves_no_process_behind(cache, then):
    """A process that solves (tcc compiles), and one that then builds the optimised libraries,
    have no child process left when they finish, and once they have exited no build of theirs
    goes on: the optimised libraries are there only when asked for, and the cache stays as the
    process left it."""
    import time

    out = subprocess.run([sys.executable, "-c", _ELSEWHERE, str(Path(__file__).parent), then],
                         env=dict(os.environ), capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    solved, after_solve, at_end, optimised = json.loads(out.stdout.strip().splitlines()[-1])
    assert solved and after_solve == [] and at_end == [] and optimised
    held = sorted(p.name for p in cache.iterdir())
    time.sleep(2.0)                               # a build begun at exit would be under way by now
    assert all(os.path.exists(p) == (then == "build") for p in optimised)
    assert sorted(p.name for p in cache.iterdir()) == held
    assert not [p for p in cache.iterdir() if not p.name.endswith((".so", ".so.sha256"))]  # no temporary folder


def test_the_cache_command_line(cache, capsys):
    from gaitopt import cli

    assert cli.main(["cache", "path"]) == 0
    assert capsys.readouterr().out.strip() == str(cache.parent)
    before = children()
    args = ["cache", "build", "--preset", "paper", "--set", "solver.intervals_stance=6",
            "--set", "solver.intervals_flight=4"]
    assert cli.main(args) == 0
    out = capsys.readouterr().out.splitlines()
    assert out and all(line.startswith("built ") and "-O1" in line for line in out)
    assert all(Path(line.split()[1]).is_file() for line in out)
    assert children() == before
    assert cli.main(args) == 0
    assert "nothing to build" in capsys.readouterr().out
    assert cli.main(["cache", "clear"]) == 0
    assert "cleared" in capsys.readouterr().out and list(cache.parent.iterdir()) == []
