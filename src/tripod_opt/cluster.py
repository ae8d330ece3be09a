"""A Dask client for work that runs in parallel: a local cluster of single-threaded worker processes, or an
existing scheduler. Shared by the study runner (`study.runner`, one task per study point) and the execution's
Monte Carlo (`execution.monte_carlo`, one task per chunk of samples), which sit in different layers.

Workers take plain data and return plain data; the dashboard binds any free port (another engineer's cluster
may hold the default), and each worker ignores Ctrl-C (`dask_setup`, the preload hook): the client alone
decides, cancels the tasks and closes the cluster.
"""

from __future__ import annotations

import logging
import signal


def dask_setup(worker) -> None:
    """Dask preload hook of the local cluster's workers: Ctrl-C in the terminal reaches the whole process
    group, but only the client should act on it (it cancels the tasks and closes the cluster); a worker
    killed by it would only print tracebacks."""
    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    except ValueError:  # not the worker process's main thread: leave the default
        pass


def open_client(scheduler: str, workers: int):
    """A Dask client of the scheduler at `scheduler`, or of a new LocalCluster of `workers` processes; and the
    cluster to close afterwards (None for an existing scheduler)."""
    from distributed import Client, LocalCluster

    if scheduler:
        return Client(scheduler), None
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0",
                           silence_logs=logging.ERROR, preload=["tripod_opt.cluster"])
    return Client(cluster), cluster
