"""The (length, mass) stability map of the paper's Figs. 4-6 as a grid sweep on an engine: the same
chunks and the same per-point function (core.sweep.stability_point) as `tether map`."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from tether_sim.config import RunConfig
from tether_sim.core import Discretization, ModelOptions, TetherParameters

from ..core.sweep import INVALID, StabilityMap
from .design import Axis, Design
from .engine import DaskEngine, InProcess, open_engine
from .runner import run_sweep
from .store import SweepStore
from .tasks import Work

#: progress(done, total) after each chunk.
Progress = Callable[[int, int], None]


def stability_map(
    lengths_km: Sequence[float],
    masses_kg: Sequence[float],
    base: TetherParameters | None = None,
    discretization: Discretization | None = None,
    options: ModelOptions | None = None,
    jobs: int | None = None,
    progress: Progress | None = None,
    engine: InProcess | DaskEngine | None = None,
) -> StabilityMap:
    """First in-plane mode and verdict at every (l0, M) of the grid (eqs. 23-24), NaN where a point has
    no equilibrium or spectrum; on `engine`, else on the one open_engine sizes for `jobs` (1: this
    process, else a LocalCluster of min(jobs, tasks, cores) workers; ValueError beyond MAX_JOBS, and
    naming the key for a grid value the run configuration refuses)."""
    config = RunConfig(base or TetherParameters(), discretization or Discretization(16), options or ModelOptions())
    axes = (Axis("length_km", tuple(float(v) for v in lengths_km)), Axis("mass_kg", tuple(float(v) for v in masses_kg)))
    store = SweepStore(Work("stability", config.to_mapping(), ("length_km", "mass_kg")), Design("grid", axes=axes))
    done = 0

    def advance(points: int) -> None:
        nonlocal done
        done += points
        if progress:
            progress(done, store.points)

    if engine is None:
        with open_engine(jobs, tasks=len(store.chunks()), points=store.points) as opened:
            run_sweep(store, opened, advance)
    else:
        run_sweep(store, engine, advance)
    refused = np.flatnonzero(store.status == INVALID)
    if refused.size:
        raise ValueError(str(store.reasons[refused[0]]).removeprefix("invalid: "))
    shape = (len(axes[0].values), len(axes[1].values))
    c = store.columns
    return StabilityMap(
        lengths_m=np.asarray(axes[0].values) * 1e3,
        masses_kg=np.asarray(axes[1].values),
        first_real_1_s=c["first_real_1_s"].reshape(shape),
        first_imag_rad_s=c["first_imag_rad_s"].reshape(shape),
        max_real_1_s=c["max_real_1_s"].reshape(shape),
        verdict=c["verdict"].reshape(shape),
        parameters=config.parameters,
    )
