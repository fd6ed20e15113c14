"""The numerical studies behind Figs. 2-8, returning data (plots are in `figures`)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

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
from ..core.sweep import StabilityMap
from ..sweeps.engine import open_engine
from ..sweeps.maps import stability_map

#: The paper's model is planar: every study here runs the planar model.
PAPER = ModelOptions(planar=True)
NO_AERO = ModelOptions(planar=True, tether_aerodynamics=False, subsatellite_aerodynamics=False)
#: Fig. 6: case 1 massless tether without tether drag; case 2 massive, no tether drag; case 3 full.
FIG6_CASES = {
    variant.label: variant.options(PAPER) for variant in sorted(MODEL_VARIANTS.values(), key=lambda v: v.fig6_case)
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
        out[f"M = {mass:g} kg"] = solve_equilibrium(TetherModel(p, options=PAPER))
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
    reference_result = analyse(TetherModel(p, Discretization(max(nodes)), PAPER), modes=5)
    reference = np.array([m.eigenvalue for m in reference_result.modes])
    table = {}
    for label, (stencil, distribution) in FIG3_STENCILS.items():
        rows = []
        for n in nodes:
            grid = Discretization(n, None if stencil is None else min(stencil, n), distribution)
            model = TetherModel(p, grid, PAPER)
            eq = solve_equilibrium(model)
            values = np.linalg.eigvals(model.jacobian(eq.state))
            rows.append([values[np.argmin(np.abs(values - target))] for target in reference])
        table[label] = np.array(rows)
    return ConvergenceStudy(tuple(nodes), reference, table, p.orbit_rate_rad_s)


def fig45_map(
    lengths_km: Sequence[float], masses_kg: Sequence[float], jobs: int | None = None, progress=None
) -> StabilityMap:
    """Figs. 4-5: first-mode real part over (Pi_l^-1, Pi_M Pi_l)."""
    return stability_map(lengths_km, masses_kg, options=PAPER, jobs=jobs, progress=progress)


def fig6_models(
    lengths_km: Sequence[float] = (40.0, 80.0),
    masses_kg: Sequence[float] = tuple(np.geomspace(100, 3000, 25)),
    jobs=None,
) -> dict[float, dict[str, StabilityMap]]:
    """Fig. 6: first-mode real part versus M for the three models, per length (one engine for all)."""
    points = len(FIG6_CASES) * len(lengths_km) * len(masses_kg)
    with open_engine(jobs, tasks=points, points=points) as engine:
        maps = {label: stability_map(lengths_km, masses_kg, options=options, engine=engine)
                for label, options in FIG6_CASES.items()}  # fmt: skip
    return {length: {label: _row(grid, i) for label, grid in maps.items()} for i, length in enumerate(lengths_km)}


def _row(grid: StabilityMap, i: int) -> StabilityMap:
    """The map of the i-th length alone."""
    return replace(
        grid, lengths_m=grid.lengths_m[i : i + 1], first_real_1_s=grid.first_real_1_s[i : i + 1],
        first_imag_rad_s=grid.first_imag_rad_s[i : i + 1], max_real_1_s=grid.max_real_1_s[i : i + 1],
        verdict=grid.verdict[i : i + 1],
    )  # fmt: skip


@dataclass(frozen=True)
class SpectrumStudy:
    """Fig. 7: spectrum of y_l(t) - y_l(0) from a nonlinear run, beside the eigenfrequencies."""

    label: str
    time_s: NDArray[np.float64]
    y_l_m: NDArray[np.float64]
    spectrum: Spectrum
    stability: StabilityResult


#: Fig. 7's perturbation: the equilibrium line turned rigidly about the Shuttle by this angle (1 km at the
#: tip of 80 km), at rest.  A tip velocity kick excites every mode alike in both runs and hides the
#: effects of drag the paper describes; a rigid rotation excites the pendular motion first, and drag and
#: the density gradient then feed the others.
FIG7_ROTATION_RAD = 1.25e-2


def rotated_line(state: NDArray[np.float64], model: TetherModel, angle_rad: float) -> NDArray[np.float64]:
    """The positions of state turned by angle_rad about the Shuttle (towards +y at the tip), velocities zero."""
    bx, by = model.layout.block("x"), model.layout.block("y")
    x, y = state[bx], state[by]
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    out = np.zeros_like(state)
    out[bx], out[by] = c * x - s * y, s * x + c * y
    return out


#: Fig. 7's peaks: down to this fraction of the largest (-80 dB), above the Blackman-Harris window's sidelobes
#: (-92 dB).  With a Hann window the pendular peak's second and third sidelobes (-41 dB at +-3.5 bins, -62 dB at
#: 7.5) were the "second largest peaks" and the elastic modes' peaks (-66 dB) lay beneath them.
FIG7_PEAK_THRESHOLD = 1e-4


def fig7_spectra(orbits: float = 10.0, sample_s: float = 10.0) -> list[SpectrumStudy]:
    """Fig. 7: spectra of y_l(t) - y_l(0) after a rigid rotation of the equilibrium line, without (case 1)
    and with (case 2) aerodynamics, through a 4-term Blackman-Harris window."""
    out = []
    for label, options in (("case 1: C_d = C_D = 0", NO_AERO), ("case 2: C_d = C_D = 2", PAPER)):
        model = TetherModel(paper_parameters(80.0, 1000.0), RUN_GRID, options)
        stability = analyse(model, modes=8)
        y0 = rotated_line(stability.equilibrium.state, model, FIG7_ROTATION_RAD)
        duration = orbits * model.parameters.orbit_period_s
        history = record(
            model, make_stepper("rk4", model, y0, reference=stability.equilibrium.state), duration, sample_s
        )
        signal = history.tip_y_m - history.tip_y_m[0]
        estimator = StreamingSpectrum(sample_s, signal.size, zero_pad=4, max_peaks=12,
                                      peak_threshold=FIG7_PEAK_THRESHOLD, window="blackman_harris")  # fmt: skip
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
    model = TetherModel(paper_parameters(95.0, 1000.0), RUN_GRID, PAPER)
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


@dataclass(frozen=True)
class SignStudy:
    """The first-mode real part of one Table 3 case under changes of the model and its data (1/s)."""

    length_km: float
    mass_kg: float
    baseline_1_s: float
    variations: dict[str, float]  # label -> first-mode real part

    @property
    def flips(self) -> list[str]:
        """The variations that change the sign of the baseline."""
        return [k for k, v in self.variations.items() if np.sign(v) != np.sign(self.baseline_1_s)]


#: The changes of sign_study: parameters (TetherParameters fields), grids and readings.
SIGN_VARIATIONS: dict[str, tuple[dict[str, float], Discretization, ModelOptions]] = {
    "altitude 195 km": ({"altitude_m": 195e3}, Discretization(24), PAPER),
    "altitude 205 km": ({"altitude_m": 205e3}, Discretization(24), PAPER),
    "S = 0.5 m^2": ({"subsatellite_area_m2": 0.5}, Discretization(24), PAPER),
    "S = 2 m^2": ({"subsatellite_area_m2": 2.0}, Discretization(24), PAPER),
    "S = 3 m^2": ({"subsatellite_area_m2": 3.0}, Discretization(24), PAPER),
    "C_d = 1": ({"tether_drag_coefficient": 1.0}, Discretization(24), PAPER),
    "C_D = 1": ({"subsatellite_drag_coefficient": 1.0}, Discretization(24), PAPER),
    "no tether drag": ({}, Discretization(24), ModelOptions(planar=True, tether_aerodynamics=False)),
    "no subsatellite drag": ({}, Discretization(24), ModelOptions(planar=True, subsatellite_aerodynamics=False)),
    "N = 16": ({}, Discretization(16), PAPER),
    "N = 48": ({}, Discretization(48), PAPER),
    "N = 40, L = 3": ({}, Discretization(40, 3), PAPER),
    "N = 40, L = 5": ({}, Discretization(40, 5), PAPER),
    "consistent reading": ({}, Discretization(24), ModelOptions(planar=True, reading="consistent")),
}


def sign_study(length_km: float = 80.0, mass_kg: float = 250.0) -> SignStudy:
    """Table 3's 80 km / 250 kg case, c = 0: does any change of data, grid or reading flip the sign of
    the first mode's real part (the paper prints -9.0e-7 1/s)?"""

    def first_real(changes: dict[str, float], grid: Discretization, options: ModelOptions) -> float:
        model = TetherModel(paper_parameters(length_km, mass_kg, **changes), grid, options)
        return float(analyse(model, modes=1).modes[0].real_1_s)

    baseline = first_real({}, Discretization(24), PAPER)
    variations = {label: first_real(*change) for label, change in SIGN_VARIATIONS.items()}
    return SignStudy(length_km, mass_kg, baseline, variations)


@dataclass(frozen=True)
class RowConsistency:
    """Closed-form checks of one printed Table 3 case (c = 0 and c = 2 rows together).

    frequency_deviation: printed longitudinal frequency against the spring-mass estimate
    sqrt(EA / (l0 M_eff) + omega^2), M_eff = M + m l0 / 3 (physics notes); damping_ratio: the printed
    change of the longitudinal real part with damping, -(n(c) - n(0)) 2 M_eff / c.
    """

    length_km: float
    mass_kg: float
    frequency_deviation: float
    damping_ratio: float


def table3_consistency() -> list[RowConsistency]:
    """The printed Table 3 against two closed forms, case by case (no computation of ours involved)."""
    from .reference import TABLE3

    out = []
    for undamped, damped in zip(TABLE3[::2], TABLE3[1::2], strict=True):
        p = paper_parameters(undamped.length_km, undamped.mass_kg)
        effective_mass = p.subsatellite_mass_kg + p.linear_density_kg_m * p.length_m / 3
        estimate = np.sqrt(p.axial_stiffness_n / (p.length_m * effective_mass) + p.orbit_rate_rad_s**2)
        ratio = -(damped.longitudinal.real - undamped.longitudinal.real) * 2 * effective_mass / damped.damping_kg_s
        out.append(
            RowConsistency(undamped.length_km, undamped.mass_kg, undamped.longitudinal.imag / estimate - 1, ratio)
        )
    return out


@dataclass(frozen=True)
class Fig7Claims:
    """The two effects of aerodynamics the paper reads off Fig. 7, measured on the two spectra.

    at_modes: per eigenfrequency of case 2 (rad/s), the spectral amplitude within 1.5 bins of it without
    and with drag (m); separation: distance between the two largest peaks (above two bins), per case
    (rad/s); pendular: the largest peak's frequency, per case (rad/s).
    """

    at_modes: list[tuple[float, float, float]]
    separation_rad_s: tuple[float, float]
    pendular_rad_s: tuple[float, float]

    @property
    def amplified(self) -> int:
        """At how many eigenfrequencies drag makes the spectrum larger."""
        return sum(with_drag > without for _, without, with_drag in self.at_modes)


def fig7_claims(spectra: list[SpectrumStudy]) -> Fig7Claims:
    """Amplitudes at the eigenfrequencies without (case 1) and with (case 2) drag, and the peak spacing."""
    without, with_drag = (s.spectrum for s in spectra)

    def near(spectrum: Spectrum, omega: float) -> float:
        window = np.abs(spectrum.omega - omega) <= 1.5 * spectrum.resolution
        return float(np.max(spectrum.amplitude[window]))

    at_modes = [
        (m.imag_rad_s, near(without, m.imag_rad_s), near(with_drag, m.imag_rad_s)) for m in spectra[1].stability.modes
    ]

    def two_largest(spectrum: Spectrum) -> tuple[float, float]:
        above_mean = [p for p in spectrum.peaks if p.omega > 5 * spectrum.resolution]  # not the mean's main lobe
        first, second = sorted(above_mean, key=lambda p: -p.amplitude)[:2]
        return abs(second.omega - first.omega), first.omega

    (s1, p1), (s2, p2) = two_largest(without), two_largest(with_drag)
    return Fig7Claims(at_modes, (s1, s2), (p1, p2))
