"""The stepper contract, after scipy.integrate's OdeSolver.

A stepper integrates y' = fun(t, y) from (t0, y0).  `step(t_limit)` takes
one internal step and updates `t`, `y`, `status` (fixed-step methods stop on
t_limit, adaptive ones may pass it); `step_toward(t_limit, max_steps)` takes
at most max_steps of them in one call (compiled loops run them without
returning to Python); `advance_to(t)` returns the state at exactly time t
(landing on it, or interpolating inside the last step) and never goes
backwards.  A ROS timer drives any of them.  Physics lives only in `fun`.

Every stepper meets its accuracy contract or raises `IntegrationError`: a non-finite state, a method
that gives up, or one of its `guards` (callables of (t, y), see `tether_sim.core.guards`) refusing
the state after a call that moved it.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable
from typing import Literal

import numpy as np
from numpy.typing import NDArray

Status = Literal["running", "failed"]
#: max_steps of step_toward that means no limit.
UNLIMITED_STEPS = 2**62
RhsFunction = Callable[[float, NDArray[np.float64]], NDArray[np.float64]]
#: A check of (t, y) that raises IntegrationError with the reason when the run must stop.
StateGuard = Callable[[float, NDArray[np.float64]], None]


class IntegrationError(RuntimeError):
    """The integration cannot go on: a non-finite state, the method gave up, or a guard refused the state
    (a step beyond the stability limit, the energy budget spent, a physically implausible state)."""


def checked_tolerances(rtol: float, atol: float) -> tuple[float, float]:
    """(rtol, atol) as floats; ValueError naming the first that is not finite and > 0."""
    for key, value in (("rtol", rtol), ("atol", atol)):
        if not (np.isfinite(value) and value > 0):
            raise ValueError(f"{key}: must be finite and > 0, got {value!r}")
    return float(rtol), float(atol)


def starting_step(
    fun: Callable[[float, NDArray[np.float64]], NDArray[np.float64]],
    t: float,
    y: NDArray[np.float64],
    f: NDArray[np.float64],
    error_order: int,
    rtol: float,
    atol: float,
) -> float:
    """Hairer, Norsett & Wanner's starting step (II.4, as scipy selects it) for a method whose error estimate
    is of order error_order, from (t, y) with f = fun(t, y); one more evaluation of fun."""
    scale = atol + np.abs(y) * rtol
    d0 = np.sqrt(np.mean((y / scale) ** 2))
    d1 = np.sqrt(np.mean((f / scale) ** 2))
    h0 = 1e-6 if d0 < 1e-5 or d1 < 1e-5 else 0.01 * d0 / d1
    f1 = fun(t + h0, y + h0 * f)
    d2 = np.sqrt(np.mean(((f1 - f) / scale) ** 2)) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / (error_order + 1))
    return float(min(100 * h0, h1))


class Stepper(ABC):
    """Base class: t, y, status, nfev, and the two ways to move forward."""

    #: Name used in configuration files and on the command line.
    name: str = ""
    #: Seconds per unit of t, for messages (make_stepper sets 1 / orbit rate: the model's t is omega t).
    time_unit_s: float | None = None

    def __init__(self, fun: RhsFunction, t0: float, y0: NDArray[np.float64]) -> None:
        y0 = np.array(y0, dtype=float)
        if y0.ndim != 1 or not np.all(np.isfinite(y0)):
            raise ValueError("y0: initial state must be a finite 1-D array")
        self._fun = fun
        self.t = float(t0)
        self.y = y0
        self.status: Status = "running"
        self.message = ""
        self.nfev = 0
        self.nsteps = 0
        self._t_output = self.t
        self.guards: tuple[StateGuard, ...] = ()

    def attach(self, *guards: StateGuard) -> None:
        """Add guards, checked at once on the current state and after every call that moves the stepper."""
        self.guards = (*self.guards, *guards)
        self._guard()

    def _guard(self) -> None:
        for guard in self.guards:
            try:
                guard(self.t, self.y)
            except IntegrationError as error:
                self.status = "failed"
                self.message = str(error)
                raise IntegrationError(f"{self.name}: {error}") from None

    @property
    def output_time(self) -> float:
        """Time of the last state returned by advance_to (the solver itself may be ahead)."""
        return self._t_output

    def time_text(self, t: float) -> str:
        """`t = ... s` in SI when the time unit is known, else the solver's own (dimensionless) time."""
        if self.time_unit_s is None:
            return f"t = {t:.6g} (dimensionless)"
        return f"t = {t * self.time_unit_s:.6g} s"

    def fun(self, t: float, y: NDArray[np.float64]) -> NDArray[np.float64]:
        self.nfev += 1
        return self._fun(t, y)

    def step(self, t_limit: float = np.inf) -> None:
        """Take one internal step, not beyond t_limit for methods that land exactly (adaptive ones may
        step past it; advance_to then interpolates).  A non-finite result marks the stepper failed and raises."""
        if not t_limit > self.t:
            raise ValueError(f"step: t_limit = {t_limit} is not after t = {self.t}")
        self.step_toward(t_limit, 1)

    def advance_to(self, t: float) -> NDArray[np.float64]:
        """State at time t >= self.t."""
        if t < self._t_output - 1e-12 * max(1.0, abs(self._t_output)):
            raise ValueError(f"advance_to: t = {t} is before the last output time {self._t_output}")
        self._t_output = t
        if self.status == "running":
            self.step_toward(t, UNLIMITED_STEPS)
        if self.status != "running":
            raise IntegrationError(f"{self.name}: {self.message}")
        return self._state_at(t)

    def step_toward(self, t_limit: float, max_steps: int) -> int:
        """Take up to max_steps steps toward t_limit; returns how many were taken.

        Fixed-step methods land on t_limit; adaptive ones may step past it (advance_to then
        interpolates).  This is how a caller bounds the work of one call, e.g. per timer tick.
        """
        if self.status != "running":
            raise IntegrationError(f"{self.name}: cannot step a {self.status} integration ({self.message})")
        steps = 0
        with np.errstate(over="ignore", invalid="ignore"):  # a blow-up is reported by _check
            while steps < max_steps and self.t < t_limit:
                self._step_impl(t_limit)
                self._check(guard=False)
                steps += 1
        self._guard()
        return steps

    def _check(self, steps: int = 1, guard: bool = True) -> None:
        """Count the steps, fail on a non-finite state, then (unless told not to) run the guards."""
        self.nsteps += steps
        if not np.all(np.isfinite(self.y)):
            self.status = "failed"
            self.message = f"non-finite state at {self.time_text(self.t)} after {self.nsteps} steps (step too large?)"
            raise IntegrationError(f"{self.name}: {self.message}")
        if guard:
            self._guard()

    @abstractmethod
    def _step_impl(self, t_limit: float) -> None:
        """Advance self.t, self.y by one step, not beyond t_limit when the method lands exactly."""

    def _state_at(self, t: float) -> NDArray[np.float64]:
        """State at t in the last step; fixed-step methods land on t, so this is y."""
        return self.y.copy()


class FixedStepStepper(Stepper):
    """Explicit one-step methods with a fixed step h (the last step before a target is shortened)."""

    #: Default step as a fraction of 2 sqrt(2) / spectral radius (measured stable and accurate).
    default_step_fraction = 0.5
    #: Largest h times the spectral radius of the Jacobian the method is stable at (inf: not checked).
    stability_limit = math.inf

    def __init__(self, fun: RhsFunction, t0: float, y0: NDArray[np.float64], step_size: float) -> None:
        super().__init__(fun, t0, y0)
        if not (np.isfinite(step_size) and step_size > 0):
            raise ValueError(f"step_size: must be finite and > 0, got {step_size!r}")
        self.step_size = float(step_size)

    def _step_impl(self, t_limit: float) -> None:
        remaining = t_limit - self.t
        lands = remaining <= self.step_size * (1.0 + 1e-9)
        h = remaining if lands else self.step_size
        self.y = self._advance(self.t, self.y, h)
        self.t = t_limit if lands else self.t + h

    def step_toward(self, t_limit: float, max_steps: int) -> int:
        if self.status != "running":
            raise IntegrationError(f"{self.name}: cannot step a {self.status} integration ({self.message})")
        with np.errstate(over="ignore", invalid="ignore"):  # a blow-up is reported by _check
            steps = self._full_steps(t_limit, max_steps)
            self._check(steps)
            if steps < max_steps and self.t < t_limit:  # the last, shortened step lands on t_limit
                self._step_impl(t_limit)
                self._check()
                steps += 1
        return steps

    def _full_steps(self, t_limit: float, max_steps: int) -> int:
        """Steps of the full length h while t + h stays short of t_limit, at most max_steps,
        stopping after a non-finite state; returns how many (nsteps is counted by the caller)."""
        steps = 0
        h = self.step_size
        while steps < max_steps and t_limit - self.t > h * (1.0 + 1e-9):
            self.y = self._advance(self.t, self.y, h)
            self.t += h
            steps += 1
            if not np.all(np.isfinite(self.y)):
                break
        return steps

    @abstractmethod
    def _advance(self, t: float, y: NDArray[np.float64], h: float) -> NDArray[np.float64]:
        """One step of length h from (t, y)."""
