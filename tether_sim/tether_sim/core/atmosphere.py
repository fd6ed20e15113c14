"""Atmospheric density rho(h) for eq. (12): rho = rho_1 f(R_B - R_E - x).

The dynamics only see the `Atmosphere` interface: density and its logarithmic
altitude derivative, both evaluated on arrays.  Complex altitudes are accepted
(the segment is chosen from the real part) so that complex-step derivatives of
the right-hand side are exact and consistent with `log_density_slope`.
"""

from __future__ import annotations

import csv
from importlib import resources
from pathlib import Path
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

USSA1976_TABLE = "ussa1976-table1-density.csv"


@runtime_checkable
class Atmosphere(Protocol):
    """A density model: kg/m^3 versus geometric altitude in metres."""

    def density(self, altitude_m: ArrayLike) -> NDArray: ...

    def log_density_slope(self, altitude_m: ArrayLike) -> NDArray:
        """d ln(rho) / dh in 1/m."""
        ...


class TabulatedAtmosphere:
    """Density interpolated linearly in ln(rho) between tabulated altitudes.

    Outside the table the end segments are extended (exponential atmosphere
    with the end scale heights).  The slope is piecewise constant and is the
    exact derivative of the interpolant.
    """

    def __init__(self, altitude_m: ArrayLike, density_kg_m3: ArrayLike, source: str = "") -> None:
        h = np.asarray(altitude_m, dtype=float)
        rho = np.asarray(density_kg_m3, dtype=float)
        if h.ndim != 1 or h.shape != rho.shape or h.size < 2:
            raise ValueError("atmosphere table: need two 1-D columns of equal length >= 2")
        if np.any(np.diff(h) <= 0):
            raise ValueError("atmosphere table: altitudes must increase strictly")
        if np.any(~np.isfinite(rho)) or np.any(rho <= 0):
            raise ValueError("atmosphere table: densities must be finite and > 0")
        self.altitude_m = h
        self.density_kg_m3 = rho
        self.source = source
        #: ln(rho) at the tabulated altitudes, and d ln(rho)/dh on each segment between them (1/m).
        self.log_density = np.log(rho)
        self.segment_slope = np.diff(self.log_density) / np.diff(h)

    @classmethod
    def from_csv(cls, path: str | Path) -> TabulatedAtmosphere:
        """Read `altitude_m,density_kg_m3` rows; `#` lines are the source description."""
        text = Path(path).read_text(encoding="utf-8")
        return cls._parse(text, str(path))

    @classmethod
    def ussa1976(cls) -> TabulatedAtmosphere:
        """US Standard Atmosphere 1976, Table I, 80-300 km (shipped with the package)."""
        text = resources.files("tether_sim.core").joinpath("data", USSA1976_TABLE).read_text(encoding="utf-8")
        return cls._parse(text, USSA1976_TABLE)

    @classmethod
    def _parse(cls, text: str, origin: str) -> TabulatedAtmosphere:
        comments = [line[1:].strip() for line in text.splitlines() if line.startswith("#")]
        rows = [line for line in text.splitlines() if line.strip() and not line.startswith("#")]
        reader = csv.DictReader(rows)
        h, rho = [], []
        for row in reader:
            h.append(float(row["altitude_m"]))
            rho.append(float(row["density_kg_m3"]))
        return cls(h, rho, source=" ".join(comments) or origin)

    def _segment(self, altitude_m: NDArray) -> NDArray[np.intp]:
        index = np.searchsorted(self.altitude_m, np.real(altitude_m), side="right") - 1
        return np.minimum(np.maximum(index, 0), self.altitude_m.size - 2)  # (np.clip is slower here)

    def density(self, altitude_m: ArrayLike) -> NDArray:
        h = np.asarray(altitude_m)
        j = self._segment(h)
        return np.exp(self.log_density[j] + self.segment_slope[j] * (h - self.altitude_m[j]))

    def log_density_slope(self, altitude_m: ArrayLike) -> NDArray:
        return self.segment_slope[self._segment(np.asarray(altitude_m))]
