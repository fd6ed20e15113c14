"""Atmospheric density rho(h) for eq. (12): rho = rho_1 f(R_B - R_E - x).

Two profiles: the US Standard Atmosphere 1976 (the paper's, tabulated) and NRLMSIS 2.1 sampled on a
fine grid, both interpolated log-linearly (`AtmosphereOptions` chooses).

The dynamics only see the `Atmosphere` interface: density and its logarithmic
altitude derivative, both evaluated on arrays.  Complex altitudes are accepted
(the segment is chosen from the real part) so that complex-step derivatives of
the right-hand side are exact and consistent with `log_density_slope`.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from datetime import UTC, datetime
from functools import lru_cache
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


#: The density models a run can take: the tabulated US Standard Atmosphere 1976, or NRLMSIS 2.1.
ATMOSPHERE_MODELS: tuple[str, ...] = ("ussa1976", "nrlmsis")
#: NRLMSIS 2.1 is sampled once on this altitude grid (m) and interpolated log-linearly between the
#: samples, as the tabulated atmosphere is: measured against pymsis called directly, the interpolant's
#: density is within 6e-5 (relative) of it from 80 to 600 km for F10.7 = 70..300 and Ap = 4..400 (the
#: largest error near 115 km, where the scale height changes fastest; 2.3e-4 at a 500 m step).
NRLMSIS_STEP_M = 250.0
NRLMSIS_FLOOR_M = 70_000.0
NRLMSIS_CEILING_M = 1_000_000.0
#: Bounds of the solar and geomagnetic indices, with their reasons.
F107_RANGE_SFU = (50.0, 400.0)  # solar radio flux at 10.7 cm, 1e-22 W m^-2 Hz^-1: the quiet Sun is near 65
AP_RANGE = (0.0, 400.0)  # the daily mean of the 3-hourly a indices, whose scale ends at 400 (K = 9)


@dataclass(frozen=True)
class AtmosphereOptions:
    """Which density profile rho(h) of eq. (12) the tether hangs in.

    model: "ussa1976", the US Standard Atmosphere 1976 (Table I, the paper's); "nrlmsis", NRLMSIS 2.1
    (pymsis) with the solar and geomagnetic indices given here (nothing is fetched): f107, the daily
    F10.7 of the previous day, f107a its 81-day mean, ap the daily Ap (sfu, sfu, 1), at the time
    time_utc (ISO 8601, UTC) and the longitude longitude_deg of an equatorial orbit (latitude 0).
    NRLMSIS then gives one profile, that of this time and place: the density is a function of altitude
    only, as in the paper (the day-night variation along the orbit is not modelled).  Under "ussa1976"
    the other fields are not used.
    """

    model: str = "ussa1976"
    f107: float = 140.0
    f107a: float = 140.0
    ap: float = 15.0
    time_utc: str = "2000-03-20T12:00:00"
    longitude_deg: float = 0.0

    def __post_init__(self) -> None:
        if self.model not in ATMOSPHERE_MODELS:
            raise ValueError(f"atmosphere: must be one of {', '.join(ATMOSPHERE_MODELS)}, got {self.model!r}")
        for key in ("f107", "f107a", "ap", "longitude_deg"):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"{key}: must be a finite number, got {value!r}")
            object.__setattr__(self, key, float(value))
        low, high = F107_RANGE_SFU
        for key in ("f107", "f107a"):
            value = getattr(self, key)
            if not low <= value <= high:
                raise ValueError(
                    f"{key}: must be in [{low:g}, {high:g}] sfu (solar minimum is about 65, a strong maximum "
                    f"about 250), got {value!r}"
                )
        if not AP_RANGE[0] <= self.ap <= AP_RANGE[1]:
            raise ValueError(f"ap: must be in [0, 400] (the a index scale ends at 400), got {self.ap!r}")
        if not -180.0 <= self.longitude_deg <= 180.0:
            raise ValueError(f"longitude_deg: must be in [-180, 180] degrees, got {self.longitude_deg!r}")
        object.__setattr__(self, "time_utc", utc_time(self.time_utc))

    def build(self) -> TabulatedAtmosphere:
        """The atmosphere these options describe (an NRLMSIS profile is sampled once per process)."""
        if self.model == "ussa1976":
            return ussa1976_profile()
        return nrlmsis_profile(self.f107, self.f107a, self.ap, self.time_utc, self.longitude_deg)


def utc_time(text: str) -> str:
    """An ISO 8601 date and time as YYYY-MM-DDTHH:MM:SS in UTC (naive times are UTC; ValueError
    naming time_utc otherwise)."""
    if not isinstance(text, str):
        raise ValueError(f"time_utc: must be an ISO 8601 date and time, got {text!r}")
    try:
        moment = datetime.fromisoformat(text)
    except ValueError:
        raise ValueError(f"time_utc: not an ISO 8601 date and time (e.g. 2000-03-20T12:00:00Z), got {text!r}") from None
    if moment.tzinfo is not None:
        moment = moment.astimezone(UTC).replace(tzinfo=None)
    return moment.isoformat(timespec="seconds")


def nrlmsis_density(
    altitude_m: ArrayLike, f107: float, f107a: float, ap: float, time_utc: str, longitude_deg: float
) -> NDArray[np.float64]:
    """NRLMSIS 2.1 total mass density (kg/m^3) at geometric altitudes over the equator, from pymsis with
    every index given (pymsis fetches historical indices only for those left out)."""
    import pymsis  # only this atmosphere needs it

    altitude_km = np.atleast_1d(np.asarray(altitude_m, dtype=float)) / 1e3
    output = pymsis.calculate(
        np.datetime64(utc_time(time_utc)), longitude_deg, 0.0, altitude_km, [f107], [f107a], [[ap] * 7],
        version=2.1,
    )  # fmt: skip
    return np.asarray(output[..., pymsis.Variable.MASS_DENSITY], dtype=float).reshape(altitude_km.shape)


def _shared(atmosphere: TabulatedAtmosphere) -> TabulatedAtmosphere:
    """The profile with its arrays read-only: one instance is shared by every model of the process."""
    for array in (atmosphere.altitude_m, atmosphere.density_kg_m3, atmosphere.log_density, atmosphere.segment_slope):
        array.setflags(write=False)
    return atmosphere


@lru_cache(maxsize=1)
def ussa1976_profile() -> TabulatedAtmosphere:
    """The shipped US Standard Atmosphere 1976 table, read once per process."""
    return _shared(TabulatedAtmosphere.ussa1976())


@lru_cache(maxsize=16)
def nrlmsis_profile(f107: float, f107a: float, ap: float, time_utc: str, longitude_deg: float) -> TabulatedAtmosphere:
    """NRLMSIS 2.1 sampled every NRLMSIS_STEP_M from NRLMSIS_FLOOR_M to NRLMSIS_CEILING_M, log-linear
    between the samples (TabulatedAtmosphere: the compiled kernel and the complex-step Jacobian take it as
    they take the 1976 table; its slope is the exact derivative of the interpolant)."""
    count = round((NRLMSIS_CEILING_M - NRLMSIS_FLOOR_M) / NRLMSIS_STEP_M) + 1
    altitude = np.linspace(NRLMSIS_FLOOR_M, NRLMSIS_CEILING_M, count)
    density = nrlmsis_density(altitude, f107, f107a, ap, time_utc, longitude_deg)
    source = (f"NRLMSIS 2.1 (pymsis), F10.7 = {f107:g}, F10.7a = {f107a:g}, Ap = {ap:g}, {time_utc} UTC, "
              f"longitude {longitude_deg:g} deg, latitude 0")  # fmt: skip
    return _shared(TabulatedAtmosphere(altitude, density, source=source))
