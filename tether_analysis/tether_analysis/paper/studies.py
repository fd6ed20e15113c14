"""The numerical studies behind Figs. 2-8, returning data (plots are in `figures`)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from tether_sim.config import MODEL_VARIANTS
from tether_sim.core import (
    Discretization,
    Equilibrium,
    ModelOptions,
    Perturbation,
    TetherModel,
    TetherParameters,
    make_stepper,
    record,
    solve_equilibrium,
)

from ..core.spectrum import Spectrum, StreamingSpectrum
from ..core.stability import StabilityResult, analyse
from ..core.sweep import StabilityMap, stability_map

NO_AERO = ModelOptions(tether_aerodynamics=False, subsatellite_aerodynamics=False)
#: Fig. 6: case 1 massless tether without tether drag; case 2 massive, no tether drag; case 3 full.
FIG6_CASES = {
    variant.label: variant.options() for variant in sorted(MODEL_VARIANTS.values(), key=lambda v: v.fig6_case)
}
#: Time histories (Figs. 7, 8) use 12 global Chebyshev nodes: the first modes to 0.1 % in frequency
#: and 3 % in growth rate against 24, at a quarter of the cost; the linear reference uses the same model.
RUN_GRID = Discretization(12)


def paper_parameters(length_km: float, mass_kg: float, **changes: float) -> TetherParameters:
    return TetherParameters(length_m=length_km * 1e3, subsatellite_mass_kg=mass_kg, **changes)


def fig2_equilibria(length_km: float = 80.0, masses_kg: Sequence[float] = (250.0, 1000.0)) -> dict[str, Equilibrium]:
    """Fig. 2: equilibrium shapes with and without aerodynamics."""
    out = {}
    for mass in masses_kg:
        p = paper_parameters(length_km, mass)
        out[f"M = {mass:g} kg"] = solve_equilibrium(TetherModel(p))
        out[f"M = {mass:g} kg, no aerodynamics"] = solve_equilibrium(TetherModel(p, options=NO_AERO))
    return out


@dataclass(frozen=True)
class ConvergenceStudy:
    """Fig. 3: eigenvalues of the first five modes (tracked by frequency) versus N, per stencil."""

    nodes: tuple[int, ...]
    reference: NDArray[np.complex128]  # the five modes on the finest global grid (dimensionless)
    eigenvalues: dict[str, NDArray[np.complex128]]  # label -> (len(nodes), 5)
    orbit_rate_rad_s: float

    def digits(self, label: str) -> NDArray[np.float64]:
        """Significant digits of the real parts against the reference, per N and mode."""
        rel = np.abs(self.eigenvalues[label].real / self.reference.real - 1)
        return -np.log10(np.maximum(rel, 1e-16))


FIG3_STENCILS = {
    "global, Chebyshev": (None, "chebyshev"),
    "L = 5, Chebyshev": (5, "chebyshev"),
    "L = 3, uniform": (3, "uniform"),
}


def fig3_convergence(nodes: Sequence[int] = (10, 15, 20, 30, 40, 60, 80, 115)) -> ConvergenceStudy:
    p = paper_parameters(80.0, 1000.0)
    reference_result = analyse(TetherModel(p, Discretization(max(nodes))), modes=5)
    reference = np.array([m.eigenvalue for m in reference_result.modes])
    table = {}
    for label, (stencil, distribution) in FIG3_STENCILS.items():
        rows = []
        for n in nodes:
            model = TetherModel(p, Discretization(n, None if stencil is None else min(stencil, n), distribution))
            eq = solve_equilibrium(model)
            values = np.linalg.eigvals(model.jacobian(eq.state))
            rows.append([values[np.argmin(np.abs(values - target))] for target in reference])
        table[label] = np.array(rows)
    return ConvergenceStudy(tuple(nodes), reference, table, p.orbit_rate_rad_s)


def fig45_map(
    lengths_km: Sequence[float], masses_kg: Sequence[float], jobs: int | None = None, progress=None
) -> StabilityMap:
    """Figs. 4-5: first-mode real part over (Pi_l^-1, Pi_M Pi_l)."""
    return stability_map(np.asarray(lengths_km) * 1e3, masses_kg, jobs=jobs, progress=progress)


def fig6_models(
    lengths_km: Sequence[float] = (40.0, 80.0),
    masses_kg: Sequence[float] = tuple(np.geomspace(100, 3000, 25)),
    jobs=None,
) -> dict[float, dict[str, StabilityMap]]:
    """Fig. 6: first-mode real part versus M for the three models, per length."""
    return {
        length: {
            label: stability_map([length * 1e3], masses_kg, options=options, jobs=jobs)
            for label, options in FIG6_CASES.items()
        }
        for length in lengths_km
    }


@dataclass(frozen=True)
class SpectrumStudy:
    """Fig. 7: spectrum of y_l(t) - y_l(0) from a nonlinear run, beside the eigenfrequencies."""

    label: str
    time_s: NDArray[np.float64]
    y_l_m: NDArray[np.float64]
    spectrum: Spectrum
    stability: StabilityResult


def fig7_spectra(orbits: float = 10.0, sample_s: float = 10.0) -> list[SpectrumStudy]:
    out = []
    for label, options in (("case 1: C_d = C_D = 0", NO_AERO), ("case 2: C_d = C_D = 2", ModelOptions())):
        model = TetherModel(paper_parameters(80.0, 1000.0), RUN_GRID, options)
        stability = analyse(model, modes=8)
        y0 = Perturbation(tip_velocity_m_s=(0.2, 0.5)).apply(model, stability.equilibrium.state)
        duration = orbits * model.parameters.orbit_period_s
        history = record(model, make_stepper("rk4", model, y0), duration, sample_s)
        signal = history.tip_y_m - history.tip_y_m[0]
        estimator = StreamingSpectrum(sample_s, signal.size, zero_pad=4, max_peaks=12, peak_threshold=0.002)
        for t, value in zip(history.time_s, signal, strict=True):
            estimator.add(float(t), float(value))
        out.append(SpectrumStudy(label, history.time_s, history.tip_y_m, estimator.spectrum(), stability))
    return out


@dataclass(frozen=True)
class GrowthStudy:
    """Fig. 8: subsatellite trajectory after a finite perturbation, and its fitted growth rate."""

    time_s: NDArray[np.float64]
    x_l_m: NDArray[np.float64]
    y_l_m: NDArray[np.float64]
    modal_amplitude: NDArray[np.float64]  # |w^H (xi - xi_e)| of the pendular mode
    fitted_real_1_s: float
    linear_real_1_s: float
    linear_imag_rad_s: float


def fig8_growth(orbits: float = 12.0, displacement_m: float = 500.0, sample_s: float = 20.0) -> GrowthStudy:
    """95 km / 1000 kg: the nonlinear run's pendular amplitude grows at the linear real part.

    The amplitude is the projection of the state deviation on the pendular left eigenvector, which
    removes the other modes; n is the least-squares slope of its logarithm.
    """
    model = TetherModel(paper_parameters(95.0, 1000.0), RUN_GRID)
    eq = solve_equilibrium(model)
    jac = model.jacobian(eq.state)
    values, left = _left_eigenvectors(jac)
    pendular = int(np.argmin(np.abs(values - 1j * np.sqrt(3.0))))
    w = model.parameters.orbit_rate_rad_s
    y0 = Perturbation(tip_displacement_m=(0.0, displacement_m)).apply(model, eq.state)
    history = record(model, make_stepper("rk4", model, y0), orbits * model.parameters.orbit_period_s, sample_s)
    amplitude = np.abs((history.states - eq.state) @ np.conj(left[:, pendular]))
    slope = np.polyfit(history.time_s, np.log(amplitude), 1)[0]
    return GrowthStudy(
        history.time_s,
        history.tip_x_m,
        history.tip_y_m,
        amplitude,
        float(slope),
        float(values[pendular].real * w),
        float(values[pendular].imag * w),
    )


def _left_eigenvectors(jac: NDArray[np.float64]) -> tuple[NDArray[np.complex128], NDArray[np.complex128]]:
    values, left = scipy.linalg.eig(jac, left=True, right=False)
    return values, left
