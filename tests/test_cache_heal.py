"""A damaged cache heals (diskcache.py): every entry is sealed with its name and checksum, checked
before it is loaded, removed and rebuilt when it does not match; a killed build's leftovers are
removed by the next build.  Real files, real damage, real processes."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
import warnings
from pathlib import Path

import pytest

from gaitopt import diskcache
from gaitopt.transcription import jit


def _dead_pid() -> int:
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def _damage(path: Path, how: str) -> None:
    data = path.read_bytes()
    if how == "truncated":
        path.write_bytes(data[: len(data) // 2])
    elif how == "flipped":
        i = len(data) // 2
        path.write_bytes(data[:i] + bytes([data[i] ^ 0xFF]) + data[i + 1:])
    elif how == "emptied":
        path.write_bytes(b"")
    else:
        raise ValueError(how)


@pytest.mark.parametrize("how", ["truncated", "flipped", "emptied"])
def test_a_damaged_entry_is_removed_with_a_warning(tmp_path, how):
    entry = tmp_path / "piece_x.json"
    diskcache.write(entry, b'{"a": 1}' * 100)
    assert diskcache.intact(entry)
    _damage(entry, how)
    with pytest.warns(diskcache.CacheRepaired, match="piece_x.json was damaged"):
        assert not diskcache.intact(entry)
    assert not entry.exists() and not (tmp_path / ("piece_x.json" + diskcache.SEAL)).exists()


def test_an_entry_without_its_seal_or_with_another_ones_is_damaged(tmp_path):
    a, b = tmp_path / "a.so", tmp_path / "b.so"
    diskcache.write(a, b"library a")
    diskcache.write(b, b"library b")
    # another entry's file in its place (a valid library, the wrong one)
    a.write_bytes(b.read_bytes())
    with pytest.warns(diskcache.CacheRepaired, match="checksum"):
        assert not diskcache.intact(a)
    # a file and its seal copied under another name
    c = tmp_path / "c.so"
    c.write_bytes(b.read_bytes())
    (tmp_path / ("c.so" + diskcache.SEAL)).write_bytes((tmp_path / ("b.so" + diskcache.SEAL)).read_bytes())
    with pytest.warns(diskcache.CacheRepaired):
        assert not diskcache.intact(c)
    # no seal at all
    d = tmp_path / "d.so"
    d.write_bytes(b"x")
    with pytest.warns(diskcache.CacheRepaired, match="no readable checksum"):
        assert not diskcache.intact(d)
    assert diskcache.intact(b)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert not diskcache.intact(tmp_path / "missing.so")        # missing: silently


def test_pruning_removes_an_entry_with_its_seal(tmp_path):
    for i in range(5):
        diskcache.write(tmp_path / f"e{i}.so", bytes([i]))
        os.utime(tmp_path / f"e{i}.so", (i, i))
    diskcache.prune(tmp_path, "*.so", keep=2)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        [f"e{i}.so{s}" for i in (3, 4) for s in ("", diskcache.SEAL)])


def test_a_killed_builds_leftovers_are_removed_by_the_next_build(tmp_path):
    dead = _dead_pid()
    left = tmp_path / f"{diskcache.WORK}{dead}-abc"
    left.mkdir()
    (left / "piece_0.c").write_text("int x;")
    half = tmp_path / f".planar_1.json.{dead}.tmp"
    half.write_text("{")
    mine = tmp_path / f"{diskcache.WORK}{os.getpid()}-live"        # a build still running: kept
    mine.mkdir()
    new = diskcache.workdir(tmp_path)
    assert not left.exists() and not half.exists() and mine.exists() and new.exists()
    assert new.name.startswith(f"{diskcache.WORK}{os.getpid()}-")


def test_a_damaged_hand_written_library_is_rebuilt_and_loads(tmp_path, monkeypatch):
    if jit.compiler() is None:
        pytest.skip("no C compiler")
    monkeypatch.setenv("GAITOPT_CACHE", str(tmp_path))
    src = tmp_path / "answer.c"
    src.write_text("int gaitopt_answer(void) { return 42; }\n")
    # built and loaded by another process (a loaded library's file is not to be damaged in place)
    code = ("import sys; from pathlib import Path; from gaitopt.transcription import jit; "
            "lib, why = jit.c_library(Path(sys.argv[1]), 'kkt', 'answer', b'v1'); "
            "sys.exit(0 if lib is not None and lib.gaitopt_answer() == 42 else 1)")
    assert subprocess.run([sys.executable, "-c", code, str(src)], timeout=120).returncode == 0
    built = sorted((tmp_path / "kkt").glob("answer_*.so"))
    assert built
    for so in built:
        _damage(so, "truncated")
    with pytest.warns(diskcache.CacheRepaired):
        lib, why = jit.c_library(src, "kkt", "answer", b"v1")
    assert lib is not None and lib.gaitopt_answer() == 42, why
    assert all(diskcache.intact(so) for so in (tmp_path / "kkt").glob("answer_*.so"))


SOLVE = textwrap.dedent("""
    import json, sys
    from gaitopt.cli import main
    sys.exit(main(["solve", "--preset", "paper", "--quiet", "--out", sys.argv[1]]))
""")


def _solve(cache: Path, out: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, GAITOPT_CACHE=str(cache))
    return subprocess.run([sys.executable, "-c", SOLVE, str(out)], env=env, capture_output=True, text=True,
                          timeout=600)


def test_a_solve_after_its_cache_was_damaged_rebuilds_it_and_verifies(tmp_path):
    """Every kind of entry a solve loads (compiled libraries, the pieces' derivatives, the
    planar model), truncated or with a byte flipped: the next solve says so in one line per
    entry, rebuilds them, and gives the same verified result."""
    cache = tmp_path / "cache"
    first = _solve(cache, tmp_path / "a")
    assert first.returncode == 0, first.stderr[-2000:]
    libs = sorted((cache / "jit").glob("*.so"))
    pieces = sorted((cache / "pieces").glob("piece_*.json"))
    models = sorted((cache / "models").glob("planar_*.json"))
    assert libs and pieces and models
    damaged = [libs[0], pieces[0], models[0]] + ([libs[-1]] if len(libs) > 1 else [])
    for i, entry in enumerate(damaged):
        _damage(entry, "flipped" if i % 2 else "truncated")
    again = _solve(cache, tmp_path / "b")
    assert again.returncode == 0, again.stderr[-2000:]
    for entry in damaged:
        assert f"{entry} was damaged" in again.stderr, (entry, again.stderr[-2000:])
    assert "Traceback" not in again.stderr
    a = json.loads((tmp_path / "a" / "solution.json").read_text())
    b = json.loads((tmp_path / "b" / "solution.json").read_text())
    assert b["verified"] and b["status"] == "optimal"
    name = a["cost"]["name"]
    assert b["costs"][name]["value"] == pytest.approx(a["costs"][name]["value"], rel=1e-9)
    for entry in damaged:
        assert diskcache.intact(entry), entry                    # rebuilt and sealed
    third = _solve(cache, tmp_path / "c")
    assert third.returncode == 0 and "damaged" not in third.stderr
