"""Tables 3 and 4 of the paper, recomputed beside the printed values."""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass

import numpy as np

from tether_sim.core import AtmosphereOptions, Discretization, ModelOptions, TetherModel, TetherParameters

from ..core.modes import tip_components
from ..core.stability import StabilityResult, Verdict, analyse
from .reference import TABLE3, TABLE4, TABLE4_CASE, TABLE4_FREQUENCIES, Table3Row

#: Table 3 is computed on this grid: the global polynomial on 24 Chebyshev nodes (frequencies
#: converged to 5 digits; real parts fluctuate by ~1 % with N through the kinked density table).
TABLE3_GRID = Discretization(24)
#: Table 4's components depend on N through the unit-norm normalization (as (N - 1)^-1/2); the paper
#: does not give its N ("as high as 115"), 101 nodes (L = 5, clustered) stand for it.
TABLE4_GRID = Discretization(101, 5, "chebyshev")


def case_model(
    length_km: float,
    mass_kg: float,
    damping_kg_s: float,
    grid: Discretization,
    aero: bool = True,
    atmosphere: AtmosphereOptions | None = None,
) -> TetherModel:
    drag = {} if aero else {"tether_drag_coefficient": 0.0, "subsatellite_drag_coefficient": 0.0}
    parameters = TetherParameters(
        length_m=length_km * 1e3, subsatellite_mass_kg=mass_kg, damping_kg_s=damping_kg_s, **drag
    )
    # Table 3: the paper's planar model with its c s-dot
    options = ModelOptions(planar=True, damping_model="paper", atmosphere=atmosphere or AtmosphereOptions())
    return TetherModel(parameters, grid, options)


@dataclass(frozen=True)
class Table3Comparison:
    row: Table3Row
    first: complex  # computed, 1/s + i rad/s
    longitudinal: complex
    verdict: Verdict

    @staticmethod
    def _cells(ours: complex, paper: complex) -> dict[str, float | str]:
        return {
            "n": ours.real,
            "n_paper": paper.real,
            "n_ratio": ours.real / paper.real,
            "sign": "agrees" if np.sign(ours.real) == np.sign(paper.real) else "differs",
            "phi": ours.imag,
            "phi_paper": paper.imag,
            "phi_deviation": ours.imag / paper.imag - 1,
        }

    def record(self) -> dict[str, float | str]:
        out: dict[str, float | str] = {
            "l0_km": self.row.length_km,
            "M_kg": self.row.mass_kg,
            "c_kg_s": self.row.damping_kg_s,
        }
        for name, ours, paper in (
            ("first", self.first, self.row.first),
            ("long", self.longitudinal, self.row.longitudinal),
        ):
            out.update({f"{name}_{k}": v for k, v in self._cells(ours, paper).items()})
        out["verdict"] = self.verdict
        return out


def _complex(result: StabilityResult, kind: str | None) -> complex:
    mode = result.modes[0] if kind is None else result.first(kind)  # type: ignore[arg-type]
    return complex(mode.real_1_s, mode.imag_rad_s)


def table3(grid: Discretization = TABLE3_GRID) -> list[Table3Comparison]:
    out = []
    for row in TABLE3:
        result = analyse(case_model(row.length_km, row.mass_kg, row.damping_kg_s, grid), modes=12)
        out.append(Table3Comparison(row, _complex(result, None), _complex(result, "longitudinal"), result.verdict))
    return out


@dataclass(frozen=True)
class Table4Entry:
    aerodynamics: bool
    mode: int
    frequency: float  # dimensionless
    frequency_paper: float
    x: complex
    y: complex
    x_paper: complex
    y_paper: complex

    def record(self) -> dict[str, float | str | int]:
        def mags(z: complex) -> tuple[float, float]:
            return abs(z.real), abs(z.imag)

        (xr, xi), (yr, yi) = mags(self.x), mags(self.y)
        (pxr, pxi), (pyr, pyi) = mags(self.x_paper), mags(self.y_paper)
        return {
            "aero": "C_d=C_D=2" if self.aerodynamics else "C_d=C_D=0",
            "mode": self.mode,
            "phi": self.frequency,
            "phi_paper_header": self.frequency_paper,
            "x_re": xr, "x_re_paper": pxr, "x_im": xi, "x_im_paper": pxi,
            "y_re": yr, "y_re_paper": pyr, "y_im": yi, "y_im_paper": pyi,
            "x_over_y": abs(self.x / self.y), "x_over_y_paper": abs(self.x_paper / self.y_paper),
        }  # fmt: skip


def table4(grid: Discretization = TABLE4_GRID) -> list[Table4Entry]:
    out = []
    for aero in (False, True):
        model = case_model(TABLE4_CASE["length_km"], TABLE4_CASE["mass_kg"], TABLE4_CASE["damping_kg_s"], grid, aero)
        result = analyse(model, modes=3, method="shift-invert", shifts=(0.0,))
        for k, mode in enumerate(result.modes):
            x, y = tip_components(model, mode.vector)
            px, py = TABLE4[aero][k]
            out.append(Table4Entry(aero, k + 1, mode.eigenvalue.imag, TABLE4_FREQUENCIES[k], x, y, px, py))
    return out


def to_markdown(records: list[dict[str, float | str | int]]) -> str:
    keys = list(records[0])
    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    for rec in records:
        lines.append("| " + " | ".join(_fmt(rec[k]) for k in keys) + " |")
    return "\n".join(lines) + "\n"


def to_csv(records: list[dict[str, float | str | int]]) -> str:
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(records[0]))
    writer.writeheader()
    writer.writerows(records)
    return buffer.getvalue()


def _fmt(value: float | str | int) -> str:
    if isinstance(value, float):
        return f"{value:.3g}"
    return str(value)
