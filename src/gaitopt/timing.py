"""Where a solve's time goes: wall-clock seconds per stage (``gaitopt solve --timings``).

``collect()`` opens a record for one solve; ``stage(name)`` adds the time of
its block to that record (nothing happens outside a record).  Stages: model
(dynamics from the URDF), transcription (the NLP's graph), nlp setup (casadi
expands it and builds derivatives), solver (IPOPT or the adjoint's
iterations), verification, results (costs, tables, samples), writing.
"""
from __future__ import annotations

import contextlib
import time
from contextvars import ContextVar

_record: ContextVar[dict | None] = ContextVar("gaitopt_timings", default=None)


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
    t0 = time.perf_counter()
    try:
        yield
    finally:
        times = _record.get()
        if times is not None:
            times[name] = times.get(name, 0.0) + time.perf_counter() - t0


def format_timings(times) -> str:
    total = sum(times.values())
    parts = ", ".join(f"{k} {v:.2f} s" for k, v in times.items())
    return f"timings: {parts} (total {total:.2f} s)"
