"""The chains of a sweep as dependent tasks, on Dask or in this process, each point written as it ends.

Per chain, point i's ``forward`` task takes point i-1's result (its warm start).  A point that
``forward`` leaves pending (not converged or not verified) gets a ``repair`` task, submitted
when that is known, which takes point i's and point i+1's forward results (the other
neighbour).  The chains are independent and run in parallel; within a chain the dependencies
keep the order.  The client writes each point's final result as it arrives (store.Store.write:
each point once, even when Dask ran a task twice after losing a worker).  ``SerialClient`` runs
the same tasks in this process, each when its result is first asked for, in chain order.
"""
from __future__ import annotations

import collections
from typing import Callable

from . import point as P


class _Lazy:
    """A task of SerialClient: computed (with its arguments) when its result is first asked for."""

    def __init__(self, fn, args):
        self.fn, self.args, self.done, self.value = fn, args, False, None

    def result(self):
        if not self.done:
            args = [a.result() if isinstance(a, _Lazy) else a for a in self.args]
            self.value, self.done = self.fn(*args), True
            self.args = ()
        return self.value


class _InOrder:
    """SerialClient's as_completed: the futures in the order given (and added), each computed."""

    def __init__(self, futures):
        self.queue = collections.deque(futures)

    def add(self, fut):
        self.queue.appendleft(fut)          # a point's repair right after its forward

    def __iter__(self):
        while self.queue:
            fut = self.queue.popleft()
            fut.result()
            yield fut


class SerialClient:
    """The part of dask.distributed.Client that the schedule uses, in this process."""

    def submit(self, fn, *args, **_):
        return _Lazy(fn, args)


def _as_completed(client, futures):
    if isinstance(client, SerialClient):
        return _InOrder(futures)
    from distributed import as_completed

    return as_completed(futures)


def run(client, chains: list[list[dict]], store, on_point: Callable[[dict, bool], None]) -> None:
    """Solve the ``chains`` of jobs (point.py) on ``client``, skipping points ``store`` holds; write
    each point and call ``on_point(result, written)``."""
    where: dict = {}           # forward future → (its job, the next point's forward result or future)
    todo = []
    for chain in chains:
        fwd: list = []
        last_warm = None          # the chain's latest finished point's raw values (a resumed sweep)
        for job in chain:
            if job["id"] in store.rows:
                raw = store.warm(job["id"])
                last_warm = raw if raw is not None else last_warm
                fwd.append({"id": job["id"], "final": True, "warm": last_warm, "raw": raw})
            else:
                left = fwd[-1] if fwd else None
                fwd.append(client.submit(P.forward, job, left, pure=False))
        for i, job in enumerate(chain):
            if job["id"] not in store.rows:
                where[fwd[i]] = (job, fwd[i + 1] if i + 1 < len(chain) else None)
                todo.append(fwd[i])
    done = _as_completed(client, todo)
    for fut in done:
        res = fut.result()
        if not res["final"]:                  # forward left it pending: retry from the right, then cold
            job, right = where.pop(fut)
            done.add(client.submit(P.repair, job, fut, right, pure=False))
            continue
        where.pop(fut, None)
        written = store.write(res)
        if written:
            store.write_tables()
        on_point(res, written)
