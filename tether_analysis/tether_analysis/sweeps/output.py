"""A sweep's records as files: the map CSV (`tether map`'s columns, rows in grid order), the CSV of
any sweep or Monte Carlo run, and the map plot."""

from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import Any

import numpy as np

from ..core.sweep import MODE_KINDS, STATUSES
from ..output import atomic_output
from .parameters import SWEEP_PARAMETERS, parameter
from .store import SweepStore

#: The columns of `tether map --out FILE.csv`, in this order, then any other swept parameter (its
#: RunConfig key, after mass_kg), for converged maps the nodes of each point, and the verdict's code
#: (stability.VERDICTS: 0 stable, 1 unstable, 2 unresolved; -1 a failed point).
MAP_COLUMNS = ("length_m", "mass_kg", "inv_Pi_l", "Pi_M_Pi_l", "first_real_1_s", "first_imag_rad_s", "max_real_1_s")


def si_values(store: SweepStore, key: str) -> np.ndarray:
    """A RunConfig key's SI value at every point: the swept values, or the base's everywhere."""
    for j, name in enumerate(store.design.names):
        if SWEEP_PARAMETERS[name].key == key and SWEEP_PARAMETERS[name].component is None:
            return store.parameters[:, j] * SWEEP_PARAMETERS[name].scale
    return np.full(store.points, float(store.work.base[key]))


def map_table(store: SweepStore) -> tuple[str, np.ndarray]:
    """The header and rows of the map CSV."""
    base = store.work.base
    l0, mass = si_values(store, "length_m"), si_values(store, "subsatellite_mass_kg")
    radius = float(base["earth_radius_m"]) + si_values(store, "altitude_m")
    density = float(base["linear_density_kg_m"])
    extra = [SWEEP_PARAMETERS[n].key for n in store.design.names if n not in ("length_km", "mass_kg")]
    columns = [l0, mass, *[si_values(store, k) for k in extra], l0 / radius, density * radius / mass]
    c = store.columns
    columns += [c["first_real_1_s"], c["first_imag_rad_s"], c["max_real_1_s"]]
    header = ["length_m", "mass_kg", *extra, *MAP_COLUMNS[2:]]
    if store.work.kind == "converged":
        columns.append(c["nodes_used"].astype(float))
        header.append("nodes")
    columns.append(c["verdict"].astype(float))
    header.append("verdict")
    return ",".join(header), np.column_stack(columns)


def write_map_csv(store: SweepStore, path: Path) -> None:
    """The map CSV (%.8g, as `tether map` has always written it)."""
    header, rows = map_table(store)
    with atomic_output(path) as stream:
        np.savetxt(stream, rows, delimiter=",", header=header, comments="", fmt="%.8g")


def write_sweep_csv(store: SweepStore, path: Path) -> None:
    """Every point: its index, the swept parameters (user units), status, the fields, each mode's
    fields (mode1_real_1_s, ...), and the reason of a failed point."""
    text = io.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    modes = store.work.modes if store.work.mode_fields else 0
    mode_header = [f"mode{k + 1}_{f.removeprefix('mode_')}" for k in range(modes) for f in store.work.mode_fields]
    writer.writerow(["point", *store.design.names, "status", *store.work.fields, *mode_header, "reason"])
    for i in range(store.points):
        row: list[Any] = [i, *(_number(v) for v in store.parameters[i])]
        row.append(STATUSES[store.status[i]] if store.status[i] >= 0 else "pending")
        row += [_number(store.columns[f][i]) for f in store.work.fields]
        for k in range(modes):
            for f in store.work.mode_fields:
                value = store.columns[f][i, k]
                row.append(_kind(value) if f == "mode_kind" else _number(value))
        row.append(store.reasons[i])
        writer.writerow(row)
    with atomic_output(path) as stream:
        stream.write(text.getvalue().encode())


def _number(value: Any) -> str:
    if isinstance(value, np.integer | int):
        return str(int(value))
    return "nan" if not np.isfinite(value) else f"{float(value):.10g}"


def _kind(code: Any) -> str:
    return MODE_KINDS[int(code)] if code >= 0 else ""


def plot_map(store: SweepStore, path: Path) -> Path:
    """The first mode's real part over a two-parameter grid with the n = 0 contour (PNG and PDF)."""
    from ..paper.figures import plot_sweep_map

    names = store.design.names
    shape = store.design.shape
    x, y = (np.asarray(store.design.axes[j].values) for j in range(2))
    n = store.columns["first_real_1_s"].reshape(shape)
    labels = (parameter(names[0]).label, parameter(names[1]).label)
    resolution = store.resolution()
    if store.work.kind == "converged":
        used = store.columns["nodes_used"][store.columns["nodes_used"] > 0]
        if used.size:
            resolution += f"; N used {used.min()}-{used.max()}"
    return plot_sweep_map(x, y, n, labels, resolution, store.columns["verdict"].reshape(shape), path)
