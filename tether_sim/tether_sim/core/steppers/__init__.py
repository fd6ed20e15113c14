"""Time steppers for the discretized model, all behind the `Stepper` contract of `base`."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..equilibrium import solve_equilibrium
from ..model import TetherModel
from .base import FixedStepStepper, IntegrationError, Stepper
from .dormand_prince import DormandPrince45
from .exponential import DEFAULT_STEPS_PER_ORBIT, ExponentialEquilibrium
from .rational_runge_kutta import ERROR_BUDGET as RATIONAL_ERROR_BUDGET
from .rational_runge_kutta import RationalRungeKutta
from .rosenbrock_w import RosenbrockW, factoring_order
from .runge_kutta4 import RK4_IMAGINARY_LIMIT, RungeKutta4
from .scipy_solver import SCIPY_METHODS, ScipyStepper

FIXED_STEP = {"rational_rk": RationalRungeKutta, "rk4": RungeKutta4}
INTEGRATORS = (*FIXED_STEP, DormandPrince45.name, RosenbrockW.name, *SCIPY_METHODS, ExponentialEquilibrium.name)


def spectral_radius(model: TetherModel, state: NDArray[np.float64]) -> float:
    """Largest |lambda| of the Jacobian at state (dimensionless, units of omega)."""
    return float(np.max(np.abs(np.linalg.eigvals(model.jacobian(state)))))


def stable_step(model: TetherModel, state: NDArray[np.float64], fraction: float = 0.5) -> float:
    """A fixed step (dimensionless time): fraction * 2 sqrt(2) / spectral radius of the Jacobian at state."""
    return fraction * RK4_IMAGINARY_LIMIT / spectral_radius(model, state)


def make_stepper(
    integrator: str,
    model: TetherModel,
    y0: NDArray[np.float64],
    t0: float = 0.0,
    step_size: float | None = None,
    rtol: float = 1e-8,
    atol: float = 1e-10,
    guarded: bool = True,
    reference: NDArray[np.float64] | None = None,
) -> Stepper:
    """A stepper by name (see INTEGRATORS) for the model's dimensionless equations (t is omega t;
    messages give times in seconds).

    guarded: attach `guards.default_guards` (stability limit, Jacobi budget, physical plausibility,
    with reference the equilibrium, default y0); the start is checked at once, so a step beyond the
    stability limit or an implausible initial state raises IntegrationError here.

    "etd2" (`exponential`) freezes the Jacobian at reference (default: the model's equilibrium, solved
    here) as its linear part; step_size defaults to an orbit / DEFAULT_STEPS_PER_ORBIT.
    """
    if integrator == ExponentialEquilibrium.name and model.reel is not None:
        raise ValueError("integrator: etd2 freezes the Jacobian of the fixed-length equilibrium; a reeled run "
                         "needs another one (dopri5, rk4, rosw3, radau)")  # fmt: skip
    radius = spectral_radius(model, y0) if integrator in FIXED_STEP and (guarded or step_size is None) else None
    if integrator == ExponentialEquilibrium.name:
        stepper = _exponential(model, y0, t0, step_size, reference)
    else:
        stepper = _stepper(integrator, model, y0, t0, step_size, rtol, atol, radius)
    stepper.time_unit_s = 1.0 / model.parameters.orbit_rate_rad_s
    if guarded:
        from ..guards import default_guards  # the guards build on this package

        stepper.attach(*default_guards(model, stepper, reference, radius))
    return stepper


def _exponential(
    model: TetherModel,
    y0: NDArray[np.float64],
    t0: float,
    step_size: float | None,
    reference: NDArray[np.float64] | None,
) -> ExponentialEquilibrium:
    """ETD2RK about the equilibrium: the Jacobian there is its frozen linear part."""
    equilibrium = solve_equilibrium(model).state if reference is None else np.asarray(reference, dtype=float)
    h = 2.0 * np.pi / DEFAULT_STEPS_PER_ORBIT if step_size is None else step_size
    return ExponentialEquilibrium(model.rhs, t0, y0, model.jacobian(equilibrium), h, kernel=model.compiled_rhs)


def _stepper(
    integrator: str,
    model: TetherModel,
    y0: NDArray[np.float64],
    t0: float,
    step_size: float | None,
    rtol: float,
    atol: float,
    radius: float | None,
) -> Stepper:
    """The stepper itself; radius: the Jacobian's spectral radius at y0 (fixed-step methods)."""
    if integrator in FIXED_STEP:
        method = FIXED_STEP[integrator]
        h = method.default_step_fraction * RK4_IMAGINARY_LIMIT / radius if step_size is None else step_size
        if method is RungeKutta4:
            return RungeKutta4(model.rhs, t0, y0, h, kernel=model.compiled_rhs)
        positions = slice(0, model.layout.size // 2)
        return method(model.rhs, t0, y0, h, watched=positions, error_budget=RATIONAL_ERROR_BUDGET)
    if integrator == DormandPrince45.name:
        return DormandPrince45(model.rhs, t0, y0, rtol=rtol, atol=atol, kernel=model.compiled_rhs)
    if integrator == RosenbrockW.name:
        layout = model.layout
        ordering = factoring_order(layout.nodes, len(layout.names), model.state_size)
        return RosenbrockW(model.rhs, t0, y0, rtol=rtol, atol=atol, kernel=model.compiled_rhs,
                           pattern=model.jacobian_pattern(), ordering=ordering,
                           border=model.state_size - layout.size)  # fmt: skip
    if integrator in SCIPY_METHODS:
        return ScipyStepper(
            integrator, model.rhs, t0, y0, rtol=rtol, atol=atol, jacobian=lambda t, y: model.jacobian(y)
        )
    raise ValueError(f"integrator: unknown '{integrator}' (one of {', '.join(INTEGRATORS)})")


__all__ = [
    "INTEGRATORS",
    "RK4_IMAGINARY_LIMIT",
    "DormandPrince45",
    "ExponentialEquilibrium",
    "FixedStepStepper",
    "IntegrationError",
    "RationalRungeKutta",
    "RosenbrockW",
    "RungeKutta4",
    "ScipyStepper",
    "Stepper",
    "make_stepper",
    "spectral_radius",
    "stable_step",
]
