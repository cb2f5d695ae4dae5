"""Where a solve's time goes: wall-clock seconds per stage (``gaitopt solve --timings``).

``collect()`` opens a record for one solve; ``stage(name)`` adds the time of
its block to that record (nothing happens outside a record).  Stages: model
(dynamics from the URDF), transcription (the NLP's graph), nlp setup (casadi
expands it and builds derivatives), solver (IPOPT or the adjoint's
iterations), verification, results (costs, tables, samples), writing.
``current_stage()`` names the innermost stage the main thread is in (stop.py acts on a signal
by it).  With ``GAITOPT_LOG_STAGES=1`` in the environment each stage's start is printed on
stderr as ``gaitopt: stage NAME`` (where a long run spends its time, live).
"""
from __future__ import annotations

import contextlib
import os
import sys
import threading
import time
from contextvars import ContextVar

_record: ContextVar[dict | None] = ContextVar("gaitopt_timings", default=None)
_open: list[str] = []             # the main thread's stages in progress, innermost last
# called with a stage's name as the main thread begins it (stop.py: a stop a C extension swallowed
# is raised there, before the stage runs)
entry_checks: list = []


@contextlib.contextmanager
def collect():
    """``with collect() as times:`` … ``times`` maps stage → seconds."""
    times: dict[str, float] = {}
    token = _record.set(times)
    try:
        yield times
    finally:
        _record.reset(token)


@contextlib.contextmanager
def stage(name: str):
    main = threading.current_thread() is threading.main_thread()
    if main:
        for check in entry_checks:
            check(name)
        _open.append(name)
    if os.environ.get("GAITOPT_LOG_STAGES", "") not in ("", "0"):
        try:
            print(f"gaitopt: stage {name}", file=sys.stderr, flush=True)
        except (OSError, ValueError):
            pass                  # no stderr: nothing to log to
    t0 = time.perf_counter()
    try:
        yield
    finally:
        if main:
            del _open[len(_open) - 1 - _open[::-1].index(name)]
        times = _record.get()
        if times is not None:
            times[name] = times.get(name, 0.0) + time.perf_counter() - t0


def current_stage() -> str | None:
    """The innermost stage the main thread is in, or None outside every stage."""
    return _open[-1] if _open else None


def format_timings(times) -> str:
    total = sum(times.values())
    parts = ", ".join(f"{k} {v:.2f} s" for k, v in times.items())
    return f"timings: {parts} (total {total:.2f} s)"
