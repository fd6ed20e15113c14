"""Guards that stop a run with a reason instead of letting it return garbage (no ROS).

A guard is called by a stepper after each call that moved it (`Stepper.guards`) with the time and
state, dimensionless; it raises `IntegrationError` with the reason in SI units.  Three kinds:

- `StepStabilityGuard`: an explicit fixed-step method's h times the spectral radius of the current
  Jacobian (eq. 23) against the method's stability limit (`FixedStepStepper.stability_limit`).
- `JacobiBudget`: where the model has an exact Jacobi integral (the consistent reading without drag
  and damping), its drift against a budget.
- `LinearizationGuard`: for the exponential integrator about the equilibrium (`steppers.exponential`),
  the local error estimate of a step from the state against the method's limit (its steps check
  their own; this refuses a start too far from the equilibrium).
- `PlausibilityGuard`: the physical bounds of the tether's material: the stretch of eq. (18) against
  the elongation at break, the tension of eq. (4) against the breaking load sigma_u A, and the
  subsatellite's excursion from its reference (equilibrium) position against l0.

`default_guards` builds those that apply to a model and stepper; `make_stepper` attaches them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .equilibrium import solve_equilibrium
from .model import TetherModel
from .steppers import RK4_IMAGINARY_LIMIT, spectral_radius
from .steppers.base import FixedStepStepper, IntegrationError, StateGuard, Stepper
from .steppers.exponential import ExponentialEquilibrium


@dataclass(frozen=True)
class TetherMaterial:
    """Strength of the tether's material.

    The paper gives E = 7e10 Pa, a = 0.6 mm and m = 5.76e-3 kg/m, not the material.  E is that of an
    aramid yarn: DuPont's *Kevlar Aramid Fiber Technical Guide* lists for Kevlar 29 yarn a tensile
    modulus of 70.5 GPa, a tensile strength of 2920 MPa and an elongation at break of 3.6 %, the
    defaults here (single filaments test higher, about 3.6 GPa and 4 %: Morgan & Allred, 1993).
    """

    name: str = "Kevlar 29 yarn"
    tensile_strength_pa: float = 2.92e9  # sigma_u
    elongation_at_break: float = 0.036  # eps_b

    def breaking_load_n(self, model: TetherModel) -> float:
        """sigma_u A with A = pi a^2 / 4 of the model's tether (826 N for the paper's a = 0.6 mm)."""
        return self.tensile_strength_pa * model.parameters.cross_section_m2


KEVLAR_29 = TetherMaterial()

#: The Jacobi integral may drift by this fraction of the perturbation energy H(0) - H_e before the run is
#: refused.  Measured over one orbit of the 80 km / 1000 kg case at N = 20 (consistent reading, no drag):
#: RK4 at its default step drifts by 1.8e-5 of it after a 0.1 m/s tip kick and 1.0e-3 after (0.2, 0.5)
#: m/s, dopri5 by 1.4e-7 and 2.2e-6; the rational RK at its default step by 9e-7, and by 8e6 after the
#: larger kick (it diverges).
JACOBI_BUDGET = 5e-2
#: The stability guard recomputes the spectral radius when the strain field has moved by this fraction
#: of its largest value since the last computation (the radius follows the stretch and the tension).
RADIUS_RECHECK = 0.25
#: A reeled run's fixed step is brought back to the method's default for the current spectral radius once it is
#: this many times that default (StepStabilityGuard); the length is rechecked when it has moved by 5 %.
STEP_FOLLOW = 1.2
#: Shortest reeled length, as a fraction of l0: the grid eta = s0/l stiffens as 1/l^2 when l goes to 0.
MIN_REELED_FRACTION = 0.01


def has_jacobi_integral(model: TetherModel) -> bool:
    """Whether `model.jacobi_integral` is conserved: the consistent reading without drag and damping."""
    o, p = model.options, model.parameters
    return (
        o.reading == "consistent"
        and not o.massless_tether
        and not (o.tether_aerodynamics and p.tether_drag_coefficient > 0)
        and not (o.subsatellite_aerodynamics and p.subsatellite_drag_coefficient > 0)
        and not (o.damping and p.damping_kg_s > 0)
    )


class PlausibilityGuard:
    """Stretch, tension and subsatellite excursion within the material's and geometry's bounds."""

    def __init__(
        self,
        model: TetherModel,
        reference: NDArray[np.float64],
        material: TetherMaterial = KEVLAR_29,
        reference_name: str = "equilibrium",
    ) -> None:
        self.model = model
        self.reference_name = reference_name
        self.material = material
        self.breaking_load_n = material.breaking_load_n(model)
        self._tip_index = [model.layout.tip(c) for c in model.layout.positions]
        self._reference_tip = np.array([reference[i] for i in self._tip_index], dtype=float)

    def __call__(self, t: float, state: NDArray[np.float64]) -> None:
        reason = self.violation(state)
        if reason:
            raise IntegrationError(f"{reason} at t = {t / self.model.parameters.orbit_rate_rad_s:.6g} s")

    def violation(self, state: NDArray[np.float64]) -> str:
        """The first bound the state breaks, in words with SI values; '' when none.  A stretch beyond the
        elongation at break is named for what it is: a numerical breakdown where the strain jumps by more than
        that between neighbouring nodes or the collocated reading has gone slack, a snap load where slack nodes
        remain in a reading that carries slack, else the material's bound."""
        m, p, mat = self.model, self.model.parameters, self.material
        if m.reel is not None:
            length_m = m.unstretched_length(state) * p.length_m
            if not MIN_REELED_FRACTION * p.length_m < length_m < p.altitude_m:
                shortest = MIN_REELED_FRACTION * p.length_m
                return (
                    f"implausible state: the reeled length {length_m:.6g} m left ({shortest:g} m, {p.altitude_m:g} m) "
                    "(1 % of l0 up to the altitude)"
                )
        strain = m.strain(state)
        k = int(np.argmax(strain))
        where = f"s0 = {m.s0[k] * p.length_m / 1e3:.3g} km"
        if strain[k] > mat.elongation_at_break:
            slack = int(np.count_nonzero(m.slack_nodes(state)))
            jump = float(np.max(np.abs(np.diff(strain)))) if strain.size > 1 else 0.0
            collocated = m.options.reading == "paper" and not m.options.massless_tether
            if (slack and collocated) or jump > mat.elongation_at_break:
                what = "a slack tether" if slack else "the strain field"
                return (
                    f"numerical breakdown of {what}, not a material failure: the strain runs from "
                    f"{float(np.min(strain)):.3%} ({slack} of {strain.size} nodes slack) to {strain[k]:.3%} at "
                    f"{where}, {jump:.3%} between neighbouring nodes; the paper reading, collocated, does not carry "
                    "slack (run slack cases with the consistent reading and an adaptive integrator)"
                )
            if slack:
                return (
                    f"snap load: stretch {strain[k]:.3%} at {where}, beyond the elongation at break "
                    f"{mat.elongation_at_break:.1%} of the tether ({mat.name}), as it snaps taut with {slack} of "
                    f"{strain.size} nodes still slack"
                )
            return (
                f"implausible state: stretch {strain[k]:.3%} at {where} exceeds the elongation at break "
                f"{mat.elongation_at_break:.1%} of the tether ({mat.name})"
            )
        tension = m.tension(state) * p.tension_scale_n
        k = int(np.argmax(np.abs(tension)))
        if abs(tension[k]) > self.breaking_load_n:
            return (
                f"implausible state: tension {tension[k]:.4g} N at s0 = {m.s0[k] * p.length_m / 1e3:.3g} km "
                f"beyond the breaking load {self.breaking_load_n:.4g} N ({mat.name}, "
                f"{mat.tensile_strength_pa / 1e9:g} GPa over a = {p.diameter_m * 1e3:g} mm)"
            )
        tip = np.array([state[i] for i in self._tip_index])
        excursion = float(np.linalg.norm(tip - self._reference_tip)) * p.length_m
        reeled = abs(m.unstretched_length(state) - 1.0) * p.length_m  # a reel moves it by its length change too
        if excursion > p.length_m + reeled:
            more = f" and the length reeled, {reeled / 1e3:.4g} km" if m.reel is not None else ""
            return (
                f"implausible state: the subsatellite is {excursion / 1e3:.4g} km from its {self.reference_name} "
                f"position, more than the tether length l0 = {p.length_m / 1e3:g} km{more}"
            )
        return ""


class JacobiBudget:
    """|H(t) - H(0)| <= budget |H(0) - H_e| for a model with an exact Jacobi integral."""

    def __init__(
        self,
        model: TetherModel,
        y0: NDArray[np.float64],
        reference: NDArray[np.float64],
        budget: float = JACOBI_BUDGET,
    ) -> None:
        self.model = model
        self.budget = budget
        self.initial = model.jacobi_integral(y0)
        h_e = model.jacobi_integral(reference)
        # an unperturbed start has no energy scale of its own: round-off of H sets the floor
        self.scale = max(abs(self.initial - h_e), 1e-12 * max(abs(h_e), 1.0))

    def __call__(self, t: float, state: NDArray[np.float64]) -> None:
        drift = abs(self.model.jacobi_integral(state) - self.initial) / self.scale
        if drift > self.budget:
            p = self.model.parameters
            joules = p.linear_density_kg_m * p.orbit_rate_rad_s**2 * p.length_m**3
            raise IntegrationError(
                f"energy budget exceeded: the Jacobi integral drifted by {drift:.3g} of the perturbation "
                f"energy ({drift * self.scale * joules:.3g} J, budget {self.budget:g}) at "
                f"t = {t / p.orbit_rate_rad_s:.6g} s (step too large for this accuracy)"
            )


class StepStabilityGuard:
    """h rho(J) within the stability limit of an explicit fixed-step method, at the start and whenever the
    strain field (or, reeled, the length by RADIUS_RECHECK) has moved enough to change the spectral radius.
    On a reeled tether the step follows the spectrum: rho grows as the tether shortens, and a step past
    STEP_FOLLOW times the method's default for the current rho is brought back to that default, so that the
    run goes on down to the guard's shortest length instead of being refused on a step chosen for the start."""

    def __init__(self, model: TetherModel, stepper: FixedStepStepper, radius: float | None = None) -> None:
        """radius: the spectral radius at the stepper's state when already known (not computed twice)."""
        self.model = model
        self.stepper = stepper
        self.limit = stepper.stability_limit
        self._strain: NDArray[np.float64] | None = None
        self._length = model.unstretched_length(stepper.y)
        self._known = (stepper.y.copy(), radius) if radius is not None else None

    @property
    def step_size(self) -> float:
        return self.stepper.step_size

    def __call__(self, t: float, state: NDArray[np.float64]) -> None:
        strain = self.model.strain(state)
        length = self.model.unstretched_length(state)
        if self._strain is not None:
            moved = float(np.max(np.abs(strain - self._strain)))
            reeled = abs(length / self._length - 1.0) > RADIUS_RECHECK * 0.2 if self.model.reel is not None else False
            if moved <= RADIUS_RECHECK * max(float(np.max(np.abs(self._strain))), 1e-6) and not reeled:
                return
        known, self._known = self._known, None
        radius = (
            known[1] if known is not None and np.array_equal(known[0], state) else spectral_radius(self.model, state)
        )
        self._strain, self._length = strain, length
        if self.model.reel is not None:
            default = self.stepper.default_step_fraction * RK4_IMAGINARY_LIMIT / radius
            if self.step_size > STEP_FOLLOW * default:
                self.stepper.step_size = default
        if self.step_size * radius > self.limit:
            w = self.model.parameters.orbit_rate_rad_s
            raise IntegrationError(
                f"step {self.step_size / w:.4g} s times the Jacobian's spectral radius {radius * w:.4g} rad/s "
                f"is {self.step_size * radius:.3g}, above the method's stability limit {self.limit:.3g} "
                f"(largest stable step {self.limit / radius / w:.4g} s) at t = {t / w:.6g} s"
            )


class LinearizationGuard:
    """The exponential integrator's local error estimate at the state within its limit: the frozen
    linearization about the equilibrium is good enough there (and its matrix functions trustworthy)."""

    def __init__(self, stepper: ExponentialEquilibrium) -> None:
        self.stepper = stepper

    def __call__(self, t: float, state: NDArray[np.float64]) -> None:
        stepper = self.stepper
        if stepper.setup_problem:
            raise IntegrationError(stepper.setup_problem)
        estimate = stepper.estimate(state)
        if not estimate <= stepper.local_error_limit:
            raise IntegrationError(
                f"local error estimate {estimate:.3g} of a step from the state at {stepper.time_text(t)} exceeds "
                f"{stepper.local_error_limit:g}: the state is too far from the equilibrium for the linearization "
                "this method freezes (use rk4 or dopri5)"
            )


def default_guards(
    model: TetherModel,
    stepper: Stepper,
    reference: NDArray[np.float64] | None = None,
    radius: float | None = None,
) -> tuple[StateGuard, ...]:
    """The guards that apply: stability for explicit fixed-step methods, the linearization's for the
    exponential integrator, the Jacobi budget where the integral exists, plausibility always.
    reference: the equilibrium; without it the excursion is measured from the initial state, and the
    energy budget solves the equilibrium for its scale.
    radius: the Jacobian's spectral radius at the stepper's state, when the caller has it."""
    guards: list[StateGuard] = []
    if isinstance(stepper, FixedStepStepper) and math.isfinite(stepper.stability_limit):
        guards.append(StepStabilityGuard(model, stepper, radius))
    if isinstance(stepper, ExponentialEquilibrium):
        guards.append(LinearizationGuard(stepper))
    if has_jacobi_integral(model):  # its scale is the perturbation energy: H(0) - H at the equilibrium
        equilibrium = solve_equilibrium(model).state if reference is None else reference
        guards.append(JacobiBudget(model, stepper.y, equilibrium))
    if reference is None:
        guards.append(PlausibilityGuard(model, stepper.y, reference_name="initial"))
    else:
        guards.append(PlausibilityGuard(model, np.asarray(reference, dtype=float)))
    return tuple(guards)
