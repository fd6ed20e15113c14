"""The unit of work a sweep submits: a chunk of points, computed by one call in one process.

`compute_chunk` is what every engine runs (the in-process loop and any Dask worker): it takes the
sweep's `Work` (the same for every chunk) and one `Chunk` of point values, and returns the chunk's
records column by column.  What a process builds once (the BLAS thread pool pinned to one thread,
the grid operators and the compiled right-hand side, which tether_sim caches per process) is built by
the first chunk it runs, not by every task.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import NDArray

from tether_sim.config import ConfigError, RunConfig
from tether_sim.core import Discretization, TetherModel, TetherParameters

from ..core.stability import Neighbour
from ..core.sweep import (
    INTEGER_FIELDS,
    MODE_FIELDS,
    MONTECARLO_FIELDS,
    STABILITY_FIELDS,
    Record,
    converged_point,
    invalid_record,
    montecarlo_run,
    stability_point,
)
from .parameters import point_config

#: The kinds of work: a stability point at fixed N, one at the N a resolution check chooses, a run.
KINDS = ("stability", "converged", "montecarlo")


@dataclass(frozen=True)
class Work:
    """What every point of a sweep shares: the kind, the base RunConfig (as its mapping), the names of
    the swept parameters (SWEEP_PARAMETERS) and the kind's settings."""

    kind: str
    base: dict[str, Any]
    names: tuple[str, ...]
    modes: int = 1
    max_nodes: int = 0  # converged: the most nodes tried
    duration_s: float = 0.0  # montecarlo
    sample_s: float = 0.0
    integrator: str = "auto"

    @property
    def point_cost_s(self) -> float:
        """A rough cost of one point (two shared cores, numba kernels loaded): a stability point at N
        nodes takes about 7.5 ms (N / 16)^1.3 (bench/run.py, 3-D, global stencil), a converged one a few
        of those; a run is taken as costly (its cost depends on its duration and integrator)."""
        if self.kind == "montecarlo":
            return 1.0
        stability = 0.0075 * (int(self.base.get("nodes", 16)) / 16.0) ** 1.3
        return stability * (4.0 if self.kind == "converged" else 1.0)

    @property
    def fields(self) -> tuple[str, ...]:
        """The scalar fields of a record (then, for stability kinds, the per-mode ones)."""
        return MONTECARLO_FIELDS if self.kind == "montecarlo" else STABILITY_FIELDS

    @property
    def mode_fields(self) -> tuple[str, ...]:
        return () if self.kind == "montecarlo" else MODE_FIELDS


@dataclass(frozen=True)
class Chunk:
    """Points start .. start + len(values) - 1 of a sweep, one row of parameter values each."""

    index: int
    start: int
    values: NDArray[np.float64]  # (points, len(names)), in the parameters' user units


@dataclass
class ChunkResult:
    """A chunk's records, one array per field (and per mode field, (points, modes)), status codes,
    reasons (empty where ok), and the wall time its points took in the worker."""

    index: int
    start: int
    columns: dict[str, NDArray[Any]] = field(default_factory=dict)
    status: NDArray[np.int8] = field(default_factory=lambda: np.zeros(0, np.int8))
    reasons: list[str] = field(default_factory=list)
    compute_s: float = 0.0

    @property
    def points(self) -> int:
        return int(self.status.size)


#: glibc's mallopt parameters (malloc.h) and the values prepare_process gives them: freed memory above
#: 32 MiB at the top of the heap goes back to the system, and blocks of 4 MiB or more are mapped apart
#: (the largest value glibc's own dynamic threshold reaches is 32 MiB).
M_TRIM_THRESHOLD, M_MMAP_THRESHOLD = -1, -3
TRIM_THRESHOLD_BYTES = 32 * 2**20
MMAP_THRESHOLD_BYTES = 4 * 2**20


def tune_allocator() -> bool:
    """Keep freed memory for reuse in this process (glibc only; False elsewhere).

    Dask's nanny starts its workers with MALLOC_TRIM_THRESHOLD_=65536 (distributed.nanny.pre-spawn-environ),
    so glibc hands back to the system every freed block at the top of the heap above 64 KiB.  A stability
    point allocates and frees arrays of about that size thousands of times (the complex-step Jacobian's
    batches), and each one then faults its pages in again: at N = 24 a point took 1.6 times as long in a
    worker as in a plain process.  Setting the thresholds here makes every engine's process, and a worker
    of a cluster started by `dask worker`, allocate alike."""
    import ctypes
    import ctypes.util

    name = ctypes.util.find_library("c")
    if name is None or not name.startswith("libc.so"):
        return False
    libc = ctypes.CDLL(name)
    if not hasattr(libc, "mallopt"):
        return False
    return bool(libc.mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES)) and bool(
        libc.mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES)
    )


@lru_cache(maxsize=1)
def prepare_process() -> bool:
    """Once per process: the allocator tuned (tune_allocator), BLAS on one thread (a worker is one core; one
    thread also makes results independent of the pool size), and the grid operators and compiled kernel of
    a small model loaded."""
    from threadpoolctl import threadpool_limits

    global _limits
    tune_allocator()
    _limits = threadpool_limits(1)
    TetherModel(TetherParameters(), Discretization(8))
    return True


_limits: Any = None


@lru_cache(maxsize=8)
def _base_config(items: tuple[tuple[str, Any], ...]) -> RunConfig:
    return RunConfig().with_values({k: list(v) if isinstance(v, tuple) else v for k, v in items})


def base_config(work: Work) -> RunConfig:
    """The work's base RunConfig, built once per process."""
    return _base_config(tuple((k, tuple(v) if isinstance(v, list) else v) for k, v in sorted(work.base.items())))


def compute_point(
    work: Work, base: RunConfig, values: NDArray[np.float64], neighbour: Neighbour | None = None
) -> tuple[Record, Neighbour | None]:
    """One point's record (a refused configuration is a failed point, with its reason), and what the
    next point of a stability sweep starts its equilibrium from (this point's, None if it has none)."""
    try:
        config = point_config(base, dict(zip(work.names, values, strict=True)))
    except ConfigError as error:
        return invalid_record(work.kind, error, work.modes), None
    if work.kind == "stability":
        return stability_point(config, work.modes, neighbour)
    if work.kind == "converged":
        return converged_point(config, config.discretization.nodes, work.max_nodes, work.modes), None
    if work.kind == "montecarlo":
        return montecarlo_run(config, work.duration_s, work.sample_s, work.integrator), None
    raise ValueError(f"kind: unknown '{work.kind}' ({', '.join(KINDS)})")


def compute_chunk(work: Work, chunk: Chunk) -> ChunkResult:
    """Every point of the chunk, in order; each stability point's Newton starts from the equilibrium of
    the point before it in the chunk (a neighbour on the grid), the first from the straight guess, so a
    chunk's records are the same whichever engine and process compute it."""
    prepare_process()
    base = base_config(work)
    start = time.perf_counter()
    records, neighbour = [], None
    for row in chunk.values:
        record, neighbour = compute_point(work, base, row, neighbour)
        records.append(record)
    result = ChunkResult(chunk.index, chunk.start, compute_s=time.perf_counter() - start)
    for name in work.fields:
        dtype = np.int32 if name in INTEGER_FIELDS else np.float64
        result.columns[name] = np.array([r[name] for r in records], dtype=dtype)
    for name in work.mode_fields:
        dtype = np.int8 if name == "mode_kind" else np.float64
        result.columns[name] = np.array([r[name] for r in records], dtype=dtype).reshape(len(records), work.modes)
    result.status = np.array([r["status"] for r in records], dtype=np.int8)
    result.reasons = [r["reason"] for r in records]
    return result
