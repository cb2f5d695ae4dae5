"""The chains of a sweep as dependent tasks, on Dask or in this process, each point written as it ends.

Per chain, point i's ``forward`` task takes point i-1's result (its warm start) and point i's
``repair`` task takes point i's and point i+1's (the other neighbour).  The chains are independent
and run in parallel; within a chain the dependencies keep the order.  The client writes each
point's repair result as it arrives (store.Store.write: each point once, even when Dask ran a task
twice after losing a worker).  ``SerialClient`` runs the same tasks in this process, each when its
result is first asked for, in the order the points are consumed.
"""
from __future__ import annotations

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


class SerialClient:
    """The part of dask.distributed.Client that the schedule uses, in this process."""

    def submit(self, fn, *args, **_):
        return _Lazy(fn, args)

    @staticmethod
    def as_completed(futures):
        for f in futures:
            f.result()
            yield f


def _dask_as_completed(futures):
    from distributed import as_completed

    return as_completed(futures)


def run(client, chains: list[list[dict]], store, on_point: Callable[[dict, bool], None]) -> None:
    """Solve the ``chains`` of jobs (point.py) on ``client``, skipping points ``store`` holds; write
    each point and call ``on_point(result, written)``."""
    finals = []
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
            if job["id"] in store.rows:
                continue
            right = fwd[i + 1] if i + 1 < len(chain) else None
            finals.append(client.submit(P.repair, job, fwd[i], right, pure=False))
    done = client.as_completed(finals) if isinstance(client, SerialClient) else _dask_as_completed(finals)
    for fut in done:
        res = fut.result()
        written = store.write(res)
        if written:
            store.write_tables()
        on_point(res, written)
        if hasattr(fut, "release"):
            fut.release()          # a Dask future: its result is written, the cluster may forget it
