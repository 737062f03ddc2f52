"""Scale-out on Dask distributed: an embedded LocalCluster, or an existing scheduler."""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable
from contextlib import contextmanager

from k2gen.errors import K2GenError

#: a chunk whose worker died is sent again this many times
RETRIES = 2
#: how long a scheduler has to answer before ``--scheduler`` is refused, s
SCHEDULER_TIMEOUT_S = 3.0


@contextmanager
def dask_client(scheduler: str | None, workers: int | None):
    """A client of ``scheduler`` (``tcp://HOST:8786``), or of a LocalCluster started here.

    The local cluster has one single-threaded worker process per core (or ``workers``).

    Raises
    ------
    K2GenError
        When the scheduler does not answer within :data:`SCHEDULER_TIMEOUT_S`, or what
        answers is not a Dask scheduler.

    """
    from dask.distributed import Client, LocalCluster

    if scheduler:
        try:
            client = Client(scheduler, timeout=f"{SCHEDULER_TIMEOUT_S:g}s")
        except (OSError, TimeoutError) as exc:
            raise K2GenError("--scheduler", "a Dask scheduler that answers within "
                             f"{SCHEDULER_TIMEOUT_S:g} s", scheduler) from exc
        except Exception as exc:  # noqa: BLE001 -- something answered, in another protocol
            raise K2GenError("--scheduler", "the address of a Dask scheduler (what answers "
                             f"there does not speak Dask's protocol: {type(exc).__name__})",
                             scheduler) from None
        try:
            yield client
        finally:
            client.close()
        return
    n = workers or os.cpu_count() or 1
    # the dashboard on a free local port: None still asks for 8787 and warns when taken
    with LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                      dashboard_address="127.0.0.1:0") as cluster, Client(cluster) as client:
        yield client


def run_all(client, function: Callable, jobs: Iterable[tuple], on_done: Callable) -> None:
    """Submit ``function(*job)`` for every job (retried on worker loss); ``on_done(result)``.

    Results are handled as they finish, in any order: every job writes its own file.
    """
    from dask.distributed import as_completed

    futures = [client.submit(function, *job, retries=RETRIES, pure=False) for job in jobs]
    for future in as_completed(futures):
        on_done(future.result())
