"""Where a sweep's tasks run: this process, a local Dask cluster (``--workers N``) or an existing
one (``--scheduler tcp://HOST:PORT``).

The local cluster has N worker processes of one thread each (a solve uses one core) and is
closed, its processes ended, when the sweep returns, however it returns.  An address where no
scheduler answers within ``CONNECT_TIMEOUT_S`` is a ConfigError (one line, exit 2).
"""
from __future__ import annotations

import contextlib
import logging
import re

from ..errors import ConfigError

CONNECT_TIMEOUT_S = 3


def _quiet() -> None:
    """Dask's own log lines (a lost worker, a closed comm) are not the user's business: the sweep
    reports what happened to each point."""
    for name in ("distributed", "distributed.nanny", "distributed.scheduler", "distributed.worker",
                 "distributed.core", "distributed.comm", "distributed.client"):
        logging.getLogger(name).setLevel(logging.CRITICAL)


@contextlib.contextmanager
def open_client(workers: int | None, scheduler: str | None):
    """A Client (distributed's, or schedule.SerialClient when neither is given)."""
    from .schedule import SerialClient

    if workers is not None and scheduler is not None:
        raise ConfigError("--workers", "give --workers (a local cluster) or --scheduler (an existing one), not both")
    if workers is None and scheduler is None:
        yield SerialClient()
        return
    import dask
    from distributed import Client, LocalCluster

    _quiet()
    # a task is given back to another worker when its worker dies (up to 5 times); the local workers
    # run without Dask's statistical profiler (a stack sample of every thread each 10 ms, under the GIL)
    with dask.config.set({"distributed.scheduler.allowed-failures": 5, "distributed.worker.profile.enabled": False}):
        if scheduler is not None:
            if not re.fullmatch(r"(tcp|tls|inproc|ws|wss)://[^\s/]+(:\d+)?/?", scheduler):
                raise ConfigError("--scheduler", f"{scheduler!r} is not a scheduler address such as tcp://HOST:8786")
            try:
                client = Client(scheduler, timeout=CONNECT_TIMEOUT_S)
            except (OSError, TimeoutError) as exc:
                raise ConfigError("--scheduler", f"no Dask scheduler answered at {scheduler} within "
                                  f"{CONNECT_TIMEOUT_S} s ({type(exc).__name__}); start one with `dask scheduler` "
                                  "or give its address") from None
            if not client.scheduler_info().get("workers"):
                import sys
                print(f"gaitopt: warning: no worker is connected to {scheduler} yet; the sweep waits for one "
                      "(`dask worker " + scheduler + "`)", file=sys.stderr)
            try:
                yield client
            finally:
                client.close()
            return
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None)
        try:
            client = Client(cluster)
            try:
                yield client
            finally:
                client.close()
        finally:
            cluster.close()
