"""Table 3's first modes in NRLMSIS 2.1 atmospheres of solar minimum, mean and maximum, beside the
paper's US Standard Atmosphere 1976: how much the stability verdict depends on solar activity.

The activity levels are the long-term low, moderate and high levels of ECSS-E-ST-10-04C (Space
environment, Table 6-3): F10.7 = F10.7a = 65, 140, 250 sfu with Ap = 0, 15, 45.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from tether_sim.core import AtmosphereOptions, Discretization

from ..core.stability import Verdict, analyse
from .reference import TABLE3, Table3Row
from .tables import TABLE3_GRID, case_model

#: (F10.7, F10.7a, Ap) of each activity level.
SOLAR_ACTIVITY: dict[str, tuple[float, float, float]] = {
    "minimum": (65.0, 65.0, 0.0),
    "mean": (140.0, 140.0, 15.0),
    "maximum": (250.0, 250.0, 45.0),
}


def solar_levels(base: AtmosphereOptions | None = None) -> dict[str, AtmosphereOptions]:
    """The paper's atmosphere, then NRLMSIS 2.1 at each activity level (time and longitude: base's)."""
    base = replace(base or AtmosphereOptions(), model="nrlmsis")
    levels = {"ussa1976": AtmosphereOptions()}
    for name, (f107, f107a, ap) in SOLAR_ACTIVITY.items():
        levels[name] = replace(base, f107=f107, f107a=f107a, ap=ap)
    return levels


@dataclass(frozen=True)
class SolarRow:
    """One Table 3 case: its first eigenvalue n + i phi (1/s, rad/s) and verdict in each atmosphere."""

    row: Table3Row
    first: dict[str, complex]
    verdict: dict[str, Verdict]

    def record(self) -> dict[str, object]:
        return {
            "l0_km": self.row.length_km,
            "M_kg": self.row.mass_kg,
            "c_kg_s": self.row.damping_kg_s,
            "paper_first_real_1_s": self.row.first.real,
            "first": {
                name: {"real_1_s": z.real, "imag_rad_s": z.imag, "verdict": self.verdict[name],
                       "stable": self.verdict[name] == "stable"}
                for name, z in self.first.items()
            },
        }


def solar_table(
    grid: Discretization = TABLE3_GRID,
    levels: dict[str, AtmosphereOptions] | None = None,
    rows: tuple[Table3Row, ...] = TABLE3,
) -> list[SolarRow]:
    """Each Table 3 case (the paper's damping law c s-dot, as Table 3) in each atmosphere of `levels`."""
    levels = levels or solar_levels()
    out = []
    for row in rows:
        first, verdict = {}, {}
        for name, atmosphere in levels.items():
            model = case_model(row.length_km, row.mass_kg, row.damping_kg_s, grid, atmosphere=atmosphere)
            result = analyse(model, modes=1)
            first[name] = complex(result.modes[0].real_1_s, result.modes[0].imag_rad_s)
            verdict[name] = result.verdict
        out.append(SolarRow(row, first, verdict))
    return out
