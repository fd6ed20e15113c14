"""Where the chunks of a sweep run: in this process, on a Dask LocalCluster sized to the machine, or on
any running Dask cluster (`dask scheduler` + `dask worker`, dask-jobqueue, dask-kubernetes).

Every engine runs the same function (tasks.compute_chunk) on the same chunks with BLAS on one thread,
so the records are the same bits whichever computed them; they come back in completion order.
"""

from __future__ import annotations

import contextlib
import importlib.util
import logging
import uuid
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from typing import Any

from ..core.sweep import worker_count
from .tasks import Chunk, ChunkResult, Work, compute_chunk

#: A sweep of at most this many points runs in this process unless --jobs asks for more: a cluster
#: takes seconds to start, longer than such a sweep takes.
SMALL_SWEEP_POINTS = 16


class EngineError(RuntimeError):
    """The cluster could not be reached, or was lost; the message says which."""


@dataclass
class InProcess:
    """The chunks one after the other in this process (--jobs 1)."""

    workers: int = 1
    description: str = "in-process"
    dashboard: str | None = None

    def run(self, work: Work, chunks: Iterable[Chunk]) -> Iterator[ChunkResult]:
        for chunk in chunks:
            yield compute_chunk(work, chunk)


class DaskEngine:
    """The chunks as independent tasks on a distributed.Client, results as they complete."""

    def __init__(self, client: Any, description: str) -> None:
        self.client = client
        self.description = description
        info = client.scheduler_info()
        self.workers = len(info.get("workers", {}))
        served = "dashboard" in info.get("services", {}) and importlib.util.find_spec("bokeh") is not None
        self.dashboard = client.dashboard_link if served else None  # its pages need bokeh

    def run(self, work: Work, chunks: Iterable[Chunk]) -> Iterator[ChunkResult]:
        from distributed import as_completed
        from distributed.client import FutureCancelledError

        run_id = uuid.uuid4().hex[:8]
        try:
            futures = [
                self.client.submit(compute_chunk, work, chunk, key=f"tether-chunk-{run_id}-{chunk.index}", pure=False)
                for chunk in chunks
            ]
            for future in as_completed(futures):
                result = future.result()
                future.release()
                yield result
        except (OSError, TimeoutError, FutureCancelledError) as error:  # CommClosedError is an OSError
            reason = str(error).splitlines()[0]
            raise EngineError(f"lost the Dask scheduler at {self.client.scheduler.address} ({reason})") from None


def _quiet() -> None:
    """The command line reports what goes wrong in one line: Dask's own logs stay out of it."""
    for name in ("distributed", "distributed.client", "distributed.worker", "distributed.scheduler",
                 "distributed.nanny", "distributed.comm", "tornado", "asyncio"):  # fmt: skip
        logging.getLogger(name).setLevel(logging.CRITICAL)


#: Dask's settings for the local cluster a sweep starts: its own monitoring sampled less often.  With
#: Dask's defaults (the statistical profiler every 10 ms, the GIL monitor every 1 ms, the system monitor
#: every 0.5 s, the event-loop check every 20 ms) an idle cluster of two workers keeps some 17 % of a core
#: busy, 5 % of it in each worker; with these, 5 % in all.  An external cluster keeps its own settings.
LOCAL_CLUSTER_CONFIG = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.system-monitor.gil.enabled": False,
    "distributed.admin.system-monitor.interval": "2s",
    "distributed.admin.tick.interval": "500ms",
}


def local_cluster(workers: int) -> Any:
    """A distributed.LocalCluster of `workers` single-threaded worker processes on loopback, the dashboard
    on a free port, Dask's monitoring as LOCAL_CLUSTER_CONFIG sets it (the workers take the configuration
    they are started with)."""
    import dask
    from distributed import LocalCluster

    with dask.config.set(LOCAL_CLUSTER_CONFIG):
        return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0",
                            silence_logs=logging.ERROR, host="127.0.0.1")  # fmt: skip


@contextlib.contextmanager
def open_engine(
    jobs: int | None = None,
    scheduler: str | None = None,
    scheduler_file: str | None = None,
    tasks: int = 1,
    points: int | None = None,
) -> Iterator[InProcess | DaskEngine]:
    """The engine for a sweep of `tasks` chunks: the cluster at `scheduler` (an address, tcp://HOST:PORT)
    or described by `scheduler_file`; else a LocalCluster of min(jobs, tasks, cores) single-threaded
    worker processes (jobs default: the cores), or this process when that is one (or when jobs is not
    given and the sweep has at most SMALL_SWEEP_POINTS points)."""
    if scheduler or scheduler_file:
        from distributed import Client

        _quiet()
        where = scheduler or f"the scheduler file {scheduler_file}"
        try:
            client = Client(scheduler, timeout=30) if scheduler else Client(scheduler_file=scheduler_file, timeout=30)
        except (OSError, TimeoutError, ValueError) as error:
            raise EngineError(f"cannot reach the Dask scheduler at {where}: {error}") from None
        try:
            yield DaskEngine(client, f"the Dask cluster at {client.scheduler.address}")
        finally:
            with contextlib.suppress(Exception):
                client.close(timeout=10)
        return
    workers = worker_count(jobs, tasks)
    if workers == 1 or (jobs is None and points is not None and points <= SMALL_SWEEP_POINTS):
        yield InProcess()
        return
    from distributed import Client

    _quiet()
    cluster = local_cluster(workers)
    client = Client(cluster)
    try:
        yield DaskEngine(client, f"a local Dask cluster of {workers} worker processes")
    finally:
        with contextlib.suppress(Exception):
            client.close(timeout=10)
        with contextlib.suppress(Exception):
            cluster.close(timeout=10)
