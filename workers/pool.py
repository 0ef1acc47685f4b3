"""The worker pool the service runs its tasks on: a Dask cluster.

By default the service starts a local one, worker processes on this machine that live
and die with it. Given a scheduler address (``SCANDET_DASK_SCHEDULER=tcp://host:8786``)
the same tasks go to that cluster instead; its workers must see the service's data
folder at the same path (docker/compose.yaml mounts one volume everywhere), because
tasks take file paths.

Dask's nannies restart a worker process that dies (a segfault, the memory limit), and
the task on it fails with ``KilledWorker`` after a few tries instead of taking the
service down. Dask serialises task arguments and results with (cloud)pickle between
the processes it runs; what crosses is our own paths, numbers and JSON-able dicts, never
a client's upload, and nothing it pickles is stored.
"""

from __future__ import annotations

import asyncio
import logging

import dask
from distributed import Client, LocalCluster, Nanny

#: Seconds to wait for a remote scheduler to answer before giving up at start-up.
CONNECT_TIMEOUT_S = 30


#: What a nanny sets before starting its worker process. Dask's default also sets
#: MALLOC_TRIM_THRESHOLD_=65536, which hands freed memory back to the system at once;
#: detection allocates and frees large temporaries, and ran 1.6x slower with it. One
#: thread per numeric library, as in Dask's default: parallelism comes from processes.
WORKER_ENVIRONMENT = {"OMP_NUM_THREADS": 1, "MKL_NUM_THREADS": 1, "OPENBLAS_NUM_THREADS": 1}


def _configure_nannies() -> None:
    # Global, not a context: a nanny reads it again whenever it restarts its worker.
    dask.config.set({"distributed.nanny.pre-spawn-environ": WORKER_ENVIRONMENT})


def start_pool(scheduler_address: str | None = None, n_workers: int = 2) -> Client:
    """A client of the cluster at ``scheduler_address``, or of a new local cluster of
    ``n_workers`` single-threaded worker processes (no dashboard) when it is None."""
    if scheduler_address:
        return Client(scheduler_address, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
    # Dask logs every worker's start and stop at INFO, too much for a service's log.
    logging.getLogger("distributed").setLevel(logging.WARNING)
    _configure_nannies()
    # A task that kills its worker is tried on a second one, not on four.
    dask.config.set({"distributed.scheduler.allowed-failures": 1})
    cluster = LocalCluster(
        n_workers=n_workers,
        threads_per_worker=1,
        processes=True,
        silence_logs=logging.WARNING,
        dashboard_address=None,
        # No dashboard; the scheduler's HTTP endpoints on a free port, not 8787.
        scheduler_kwargs={"dashboard_address": ":0"},
    )
    return Client(cluster, set_as_default=False)


def stop_pool(client: Client) -> None:
    """Close ``client``, and its cluster too when :func:`start_pool` started it here."""
    cluster = client.cluster if isinstance(client.cluster, LocalCluster) else None
    client.close()
    if cluster is not None:
        cluster.close()


def pool_workers(client: Client) -> int:
    """How many workers the cluster has now."""
    return len(client.scheduler_info()["workers"])


def run_worker(scheduler_address: str, n_threads: int = 1) -> None:
    """Serve as a worker of the cluster at ``scheduler_address`` until the scheduler goes
    away or the process is interrupted (``scandet worker``). A nanny runs the worker in
    a child process and restarts it when it dies, as in the local pool."""

    _configure_nannies()

    async def serve() -> None:
        async with Nanny(scheduler_address, nthreads=n_threads) as nanny:
            await nanny.finished()

    asyncio.run(serve())
