"""Scale-out on Dask distributed: an embedded LocalCluster, or an existing scheduler."""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable
from contextlib import contextmanager

from k2gen.errors import K2GenError

#: a chunk whose worker died is sent again this many times
RETRIES = 2


@contextmanager
def dask_client(scheduler: str | None, workers: int | None):
    """A client of ``scheduler`` (``tcp://HOST:8786``), or of a LocalCluster started here.

    The local cluster has one single-threaded worker process per core (or ``workers``).

    Raises
    ------
    K2GenError
        When the scheduler does not answer within 10 s.

    """
    from dask.distributed import Client, LocalCluster

    if scheduler:
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError) as exc:
            raise K2GenError("--scheduler", "a reachable Dask scheduler address",
                             scheduler) from exc
        try:
            yield client
        finally:
            client.close()
        return
    n = workers or os.cpu_count() or 1
    with LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        yield client


def run_all(client, function: Callable, jobs: Iterable[tuple], on_done: Callable) -> None:
    """Submit ``function(*job)`` for every job (retried on worker loss); ``on_done(result)``.

    Results are handled as they finish, in any order: every job writes its own file.
    """
    from dask.distributed import as_completed

    futures = [client.submit(function, *job, retries=RETRIES, pure=False) for job in jobs]
    for future in as_completed(futures):
        on_done(future.result())
