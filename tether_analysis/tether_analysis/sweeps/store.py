"""Where a sweep's records go: numpy arrays in memory, mirrored chunk by chunk to a Zarr store.

The store is flat along `point` (grid points in C order, samples and runs in draw order), chunked as
the sweep's tasks are, one variable per field, the swept parameters as coordinates along `point`, the
modes of stability sweeps along `mode`.  Every variable exists, filled, from the start, so xarray can
open the store while the sweep runs; `status` is -1 where a point is not computed yet and is written
last for each chunk, so a chunk whose every status is set is done and a rerun does not compute it
again.  The sweep's definition lives in the attribute `tether_sweep`: a store is only resumed (or, for
random samples and Monte Carlo draws, extended) by the same sweep.
"""

from __future__ import annotations

import json
import math
import shutil
import warnings
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..core.stability import VERDICTS
from ..core.sweep import INTEGER_FIELDS, MODE_KINDS, STATUSES
from .design import Design
from .parameters import parameter
from .tasks import Chunk, ChunkResult, Work

#: Version of the store layout.
LAYOUT = 1
#: Chunks of a sweep: about TARGET_TASKS of them, each of 1 to MAX_CHUNK_POINTS points, and none of
#: less than MIN_TASK_S of work where the sweep has that much (a task costs the scheduler about 3 ms,
#: bench/run.py: about 1 % of such a task).
TARGET_TASKS = 128
MAX_CHUNK_POINTS = 200
MIN_TASK_S = 0.25
UNITS = {
    "first_real_1_s": "1/s", "first_imag_rad_s": "rad/s", "max_real_1_s": "1/s", "max_real_unresolved_1_s": "1/s",
    "x_l_m": "m", "y_l_m": "m",
    "tension_shuttle_N": "N", "tension_subsatellite_N": "N", "mode_real_1_s": "1/s", "mode_imag_rad_s": "rad/s",
    "peak_pitch_deg": "degree", "equilibrium_pitch_deg": "degree", "tension_min_N": "N", "tension_max_N": "N",
    "final_x_l_m": "m", "final_y_l_m": "m", "final_u_l_m_s": "m/s", "final_v_l_m_s": "m/s", "final_length_m": "m",
}  # fmt: skip


class StoreError(ValueError):
    """A store that cannot take this sweep; the message says why."""


def chunk_points(points: int, point_cost_s: float = 0.0) -> int:
    """Points per task (and per Zarr chunk) for a sweep of `points` of about point_cost_s each; it
    depends on the sweep only, so a resumed sweep keeps its chunks on any cluster."""
    by_count = math.ceil(points / TARGET_TASKS)
    by_cost = math.ceil(MIN_TASK_S / point_cost_s) if point_cost_s > 0 else 1
    return max(1, min(MAX_CHUNK_POINTS, max(by_count, by_cost), max(1, math.ceil(points / 2))))


def _fill(dtype: np.dtype) -> Any:
    return np.nan if np.issubdtype(dtype, np.floating) else -1


class SweepStore:
    """The records of one sweep (work + design), in memory and, with a path, in a Zarr store."""

    def __init__(self, work: Work, design: Design, path: Path | None = None, chunk: int | None = None) -> None:
        self.work, self.design, self.path = work, design, path
        self.points = design.points
        self.chunk = chunk or chunk_points(self.points, work.point_cost_s)
        self.parameters = design.table()
        self.columns: dict[str, NDArray[Any]] = {}
        for name, dtype, shape in self._schema():
            self.columns[name] = np.full(shape, _fill(dtype), dtype=dtype)
        self.status = np.full(self.points, -1, dtype=np.int8)
        self.reasons = np.full(self.points, "", dtype=object)
        self._group: Any = None
        if path is not None:
            self._attach(path)

    # ------------------------------------------------------------------ layout
    def _schema(self) -> list[tuple[str, np.dtype, tuple[int, ...]]]:
        out = []
        for name in self.work.fields:
            dtype = np.dtype(np.int32 if name in INTEGER_FIELDS else np.float64)
            out.append((name, dtype, (self.points,)))
        for name in self.work.mode_fields:
            dtype = np.dtype(np.int8 if name == "mode_kind" else np.float64)
            out.append((name, dtype, (self.points, self.work.modes)))
        return out

    def definition(self) -> dict[str, Any]:
        """What the records depend on (the store's `tether_sweep` attribute without the count)."""
        definition = {"layout": LAYOUT, "work": asdict(self.work), "design": self.design.identity()}
        definition["chunk"] = self.chunk
        return json.loads(json.dumps(definition))  # as stored: tuples as lists

    def _attributes(self) -> dict[str, Any]:
        return {
            "tether_sweep": json.dumps({**self.definition(), "points": self.points}, sort_keys=True),
            "kind": self.work.kind, "method": self.design.method, "parameters": list(self.design.names),
            "grid_shape": list(self.design.shape) if self.design.method == "grid" else [],
            "statuses": list(STATUSES), "mode_kinds": list(MODE_KINDS), "resolution": self.resolution(),
        }  # fmt: skip

    def resolution(self) -> str:
        """The discretization the records were computed with, in words."""
        base = self.work.base
        grid = f"{'global' if not base.get('stencil') else 'L = ' + str(base['stencil'])} {base.get('distribution')}"
        if self.work.kind == "converged":
            return (f"N per point (verdict resolved, first-mode real part within 1 % between N and 3N/4), from "
                    f"N = {base['nodes']} to at most {self.work.max_nodes}, {grid}")  # fmt: skip
        return f"N = {base['nodes']} {grid}"

    # ------------------------------------------------------------------ Zarr
    def _attach(self, path: Path) -> None:
        import zarr

        if path.exists():
            try:
                group = zarr.open_group(str(path), mode="r+")
                stored = json.loads(group.attrs["tether_sweep"])
            except Exception as error:  # not a store of ours: refuse rather than overwrite
                raise StoreError(f"{path} exists and is not a sweep store ({error.__class__.__name__})") from None
            self._resume(group, stored, path)
        else:
            self._create(path)

    def _create(self, path: Path) -> None:
        import zarr

        group = zarr.open_group(str(path), mode="w", zarr_format=3)
        self._group = group
        self._define(group)
        self._consolidate()

    def _define(self, group: Any, start: int = 0) -> None:
        """Create the variables (start 0) or grow them to self.points (start: the old count), with the
        coordinates of the new points written."""
        c = self.chunk
        arrays: list[tuple[str, np.dtype, tuple[int, ...], list[str], dict[str, str]]] = [
            ("point", np.dtype(np.int64), (self.points,), ["point"], {}),
            ("status", np.dtype(np.int8), (self.points,), ["point"], {"flag_meanings": " ".join(STATUSES)}),
            ("reason", np.dtype(str), (self.points,), ["point"], {}),
        ]
        for name in self.design.names:
            arrays.append((name, np.dtype(np.float64), (self.points,), ["point"], {"long_name": parameter(name).label}))
        coordinates = {"coordinates": " ".join(self.design.names)} if self.design.names else {}
        arrays[1][4].update(coordinates)
        arrays[2][4].update(coordinates)
        for name, dtype, shape in self._schema():
            dims = ["point"] if len(shape) == 1 else ["point", "mode"]
            attrs = {"units": UNITS[name]} if name in UNITS else {}
            if name == "mode_kind":
                attrs = {"flag_meanings": " ".join(MODE_KINDS)}
            if name == "verdict":  # -1: a failed point
                attrs = {"flag_values": list(range(len(VERDICTS))), "flag_meanings": " ".join(VERDICTS)}
            arrays.append((name, dtype, shape, dims, {**attrs, **coordinates}))
        for name, dtype, shape, dims, attrs in arrays:
            if start == 0:
                fill = "" if dtype.kind == "U" else _fill(dtype)
                array = group.create_array(name, shape=shape, chunks=(c, *shape[1:]), dtype=dtype if dtype.kind != "U"
                                           else str, fill_value=fill, dimension_names=dims)  # fmt: skip
                array.attrs.update(attrs)
            else:
                group[name].resize(shape)
        group["point"][start:] = np.arange(start, self.points)
        for j, name in enumerate(self.design.names):
            group[name][start:] = self.parameters[start:, j]
        group.attrs.update(self._attributes())

    def _consolidate(self) -> None:
        import zarr

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            zarr.consolidate_metadata(str(self.path))

    def _resume(self, group: Any, stored: dict[str, Any], path: Path) -> None:
        stored_points = int(stored.pop("points"))
        mine = self.definition()
        if stored != mine:
            differ = sorted(k for k in mine if stored.get(k) != mine[k])
            inner = [f"{k}.{j}" for k in differ if isinstance(mine[k], dict)
                     for j in mine[k] if stored.get(k, {}).get(j) != mine[k][j]]  # fmt: skip
            raise StoreError(f"{path} holds a different sweep (it differs in {', '.join(inner or differ)}): "
                             "choose another output or remove it")  # fmt: skip
        if stored_points > self.points or (stored_points < self.points and not self.design.extensible):
            what = "a sweep only grows" if self.design.extensible else "remove it or choose another output"
            raise StoreError(f"{path} holds {stored_points} points, this sweep has {self.points}: {what}")
        self._group = group
        for name, _, _ in self._schema():
            self.columns[name][:stored_points] = group[name][:]
        self.status[:stored_points] = group["status"][:]
        self.reasons[:stored_points] = np.asarray(group["reason"][:], dtype=object)
        if stored_points < self.points:
            self._define(group, stored_points)
            self._consolidate()

    # ------------------------------------------------------------------ chunks
    def chunks(self) -> list[Chunk]:
        """Every chunk of the sweep."""
        starts = range(0, self.points, self.chunk)
        return [Chunk(i, s, self.parameters[s : s + self.chunk]) for i, s in enumerate(starts)]

    def pending(self) -> list[Chunk]:
        """The chunks not yet done (a chunk is done when every one of its points has a status)."""
        return [c for c in self.chunks() if np.any(self.status[c.start : c.start + len(c.values)] < 0)]

    @property
    def done(self) -> int:
        return int(np.sum(self.status >= 0))

    def write(self, result: ChunkResult) -> None:
        """A chunk's records, in the store (status last), then in memory: what is in memory is stored."""
        s = slice(result.start, result.start + result.points)
        if self._group is not None:
            for name, values in result.columns.items():
                self._group[name][s] = values
            self._group["reason"][s] = np.array(result.reasons, dtype=str)
            self._group["status"][s] = result.status
        for name, values in result.columns.items():
            self.columns[name][s] = values
        self.reasons[s] = result.reasons
        self.status[s] = result.status

    # ------------------------------------------------------------------ views
    def dataset(self) -> Any:
        """The records as an xarray Dataset along `point` (as_grid turns a grid's into its axes)."""
        import xarray as xr

        data: dict[str, Any] = {"status": ("point", self.status), "reason": ("point", self.reasons.astype(str))}
        for name, values in self.columns.items():
            data[name] = (("point",) if values.ndim == 1 else ("point", "mode"), values)
        coords: dict[str, Any] = {"point": np.arange(self.points)}
        for j, name in enumerate(self.design.names):
            coords[name] = ("point", self.parameters[:, j])
        attrs = self._attributes()
        return xr.Dataset(data, coords=coords, attrs=attrs)

    def remove(self) -> None:
        """Delete the Zarr store (once its records are written elsewhere)."""
        if self.path is not None and self.path.exists():
            shutil.rmtree(self.path)
            self._group = None


def as_grid(dataset: Any) -> Any:
    """A grid sweep's Dataset with `point` unstacked into one dimension per swept parameter."""
    names = list(dataset.attrs["parameters"])
    shape = [int(n) for n in dataset.attrs["grid_shape"]]
    if not shape:
        raise ValueError("as_grid: the sweep is not a grid (random, lhs or montecarlo points)")
    table = {name: dataset[name].values.reshape(shape) for name in names}
    axes = {name: np.moveaxis(table[name], j, 0)[(slice(None),) + (0,) * (len(shape) - 1)]
            for j, name in enumerate(names)}  # fmt: skip
    out = dataset.drop_vars([*names, "point"])
    grid = {}
    for var in out.data_vars:
        values = out[var].values
        grid[var] = (names + list(out[var].dims[1:]), values.reshape(shape + list(values.shape[1:])))
    import xarray as xr

    return xr.Dataset(grid, coords={name: axes[name] for name in names}, attrs=dataset.attrs)
