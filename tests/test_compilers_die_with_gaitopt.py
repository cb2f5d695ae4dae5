"""No compiler outlives the gaitopt that started it: not when a compile is abandoned, not when
gaitopt is stopped by a signal, not when it is killed outright (SIGKILL) while gcc compiles
(children.py: on Linux the kernel tells a guard shell, which kills the compiler and its cc1)."""
from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from gaitopt import children

needs_gcc = pytest.mark.skipif(shutil.which("gcc") is None, reason="no gcc")


def _descendants(pid: int) -> set[int]:
    parents = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
            except OSError:
                continue
            parents[int(d.name)] = int(stat.rsplit(")", 1)[1].split()[1])
    out, todo = set(), [pid]
    while todo:
        p = todo.pop()
        kids = {c for c, pp in parents.items() if pp == p}
        out |= kids
        todo += kids
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _names(pids) -> set[str]:
    out = set()
    for p in pids:
        try:
            out.add(Path(f"/proc/{p}/comm").read_text().strip())
        except OSError:
            pass
    return out


def _gone(pids, wait: float = 20.0) -> set[int]:
    """The processes of ``pids`` still alive after at most ``wait`` s (a guard, not a timing claim)."""
    end = time.monotonic() + wait
    while time.monotonic() < end:
        left = {p for p in pids if _alive(p)}
        if not left:
            return set()
        time.sleep(0.05)
    return {p for p in pids if _alive(p)}


@pytest.mark.skipif(not children.guarded(), reason="the guard needs Linux's prctl")
@needs_gcc
@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM], ids=["SIGKILL", "SIGTERM"])
def test_a_gaitopt_killed_while_gcc_compiles_leaves_no_compiler(tmp_path, sig):
    src = str(Path(__file__).resolve().parents[1] / "src")
    env = dict(os.environ, GAITOPT_CACHE=str(tmp_path / "cache"), CC="gcc",
               PYTHONPATH=os.pathsep.join([src, os.environ.get("PYTHONPATH", "")]))
    p = subprocess.Popen([sys.executable, "-m", "gaitopt", "solve", "-q", "--out", str(tmp_path / "o")],
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    seen: set[int] = set()
    end = time.monotonic() + 240
    while time.monotonic() < end and p.poll() is None:        # until gcc's cc1 runs
        seen |= _descendants(p.pid)
        if "cc1" in _names(seen):
            break
        time.sleep(0.02)
    assert "cc1" in _names(seen), "gcc's cc1 was never seen"
    p.send_signal(sig)
    p.wait(timeout=120)
    assert not _gone(seen), _names(seen)


def test_a_guarded_child_reports_its_own_command_and_status(tmp_path):
    r = children.run([sys.executable, "-c", "import sys; print('out'); sys.exit(3)"], timeout=60)
    assert (r.returncode, r.stdout.strip(), r.args[0]) == (3, "out", sys.executable)


def test_killing_a_guarded_child_kills_what_it_started(tmp_path):
    script = ("import subprocess, sys, time; subprocess.Popen([sys.executable, '-c', 'import time; "
              "time.sleep(600)']); print('started', flush=True); time.sleep(600)")
    proc = children.popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "started"
    tree = _descendants(proc.pid)
    assert len(tree) >= 2                     # the child (under the guard shell) and its own child
    children.kill(proc)
    assert not _gone(tree)
