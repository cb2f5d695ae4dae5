"""Child processes (the C compilers of solver.jit and the KKT split) that cannot outlive gaitopt.

gaitopt waits for every compiler it starts, or kills it when the compile is abandoned (an error, a
signal, the interpreter's exit).  A process killed outright (SIGKILL, the out-of-memory killer)
runs none of that, so on Linux each compiler also runs under a small shell that the kernel sends
SIGTERM when gaitopt dies (``prctl(PR_SET_PDEATHSIG)``), and that shell then kills its whole process
group: the compiler driver and what it started (gcc's ``cc1``, ``as``).  Each child has a process
group of its own (started with setsid: a Ctrl-C at the terminal reaches gaitopt, which kills them).
Elsewhere the compilers run plainly (and are still waited for or killed as above).
"""
from __future__ import annotations

import ctypes
import os
import signal
import subprocess
import sys

PR_SET_PDEATHSIG = 1
# the compiler in the background, waited for: a trap runs during `wait`, not during a foreground child
_GUARD = 'trap "kill -KILL 0" TERM; "$@" & wait $!'


def _libc():
    if not sys.platform.startswith("linux") or not os.path.exists("/bin/sh"):
        return None
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return libc if hasattr(libc, "prctl") else None
    except OSError:
        return None


_LIBC = _libc()


def guarded() -> bool:
    """Whether the children die with gaitopt even when it is killed outright (Linux)."""
    return _LIBC is not None


def popen(cmd: list[str], **kw) -> subprocess.Popen:
    """``subprocess.Popen(cmd, **kw)``, guarded (see the module); ``.args`` is ``cmd``."""
    if _LIBC is None:
        return subprocess.Popen(cmd, **kw)
    parent = os.getpid()

    def die_with_parent() -> None:       # in the child, before exec
        _LIBC.prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
        if os.getppid() != parent:       # the parent died before the prctl took effect
            os._exit(1)
    proc = subprocess.Popen(["/bin/sh", "-c", _GUARD, "sh", *cmd], start_new_session=True,
                            preexec_fn=die_with_parent, **kw)
    proc.args = list(cmd)
    return proc


def kill(proc: subprocess.Popen) -> None:
    """Kills ``proc`` and, when guarded, everything it started (its process group); waits for it."""
    if proc.poll() is None:
        try:
            if _LIBC is not None:
                os.killpg(proc.pid, signal.SIGKILL)
            else:
                proc.kill()
        except (ProcessLookupError, PermissionError):
            pass
    proc.wait()


def run(cmd: list[str], *, timeout: float | None = None, **kw) -> subprocess.CompletedProcess:
    """``subprocess.run(cmd, capture_output=True, text=True)``, guarded; on ``timeout`` the
    process group is killed and ``subprocess.TimeoutExpired`` raised."""
    proc = popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)
    try:
        out, err = proc.communicate(timeout=timeout)
    except BaseException:
        kill(proc)
        raise
    return subprocess.CompletedProcess(list(cmd), proc.returncode, out, err)
