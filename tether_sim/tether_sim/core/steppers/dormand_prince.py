"""Dormand and Prince's explicit Runge-Kutta pair of orders 5(4) with error control.

The method of scipy's RK45 (Dormand & Prince, J. Comp. Appl. Math. 6, 1980; Hairer, Norsett &
Wanner, Solving ODEs I, II.4): local extrapolation, first same as last, the error of the embedded
fourth-order solution in the root-mean-square norm of atol + rtol max(|y|, |y_new|), safety 0.9,
step factor within [0.2, 10], no growth right after a rejected step; its step-size control has
the Lund stabilization of Hairer's DOPRI5 code (BETA below), which on the tether, whose step is
set by stability rather than accuracy, cuts the rejected steps from ~23 % to ~14 %.  Steps are
shortened to land on the target time instead of interpolating, so every returned state is a
step end.  With the model's compiled right-hand side
(`kernels.CompiledRhs`) the steps run in one compiled loop; the Python loop is the reference.
"""

from __future__ import annotations

import types

import numpy as np
from numpy.typing import NDArray

from ..kernels import COMPILE_ERRORS, CompiledRhs, compile_failed, jit, tether_rhs
from .base import IntegrationError, RhsFunction, Stepper, checked_tolerances, starting_step

C = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0])
A = np.array([
    [0.0, 0.0, 0.0, 0.0, 0.0],
    [1 / 5, 0.0, 0.0, 0.0, 0.0],
    [3 / 40, 9 / 40, 0.0, 0.0, 0.0],
    [44 / 45, -56 / 15, 32 / 9, 0.0, 0.0],
    [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0.0],
    [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656],
])  # fmt: skip
B = np.array([35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84])
#: Fifth- minus fourth-order weights over the seven stages (the seventh is f at the new state).
E = np.array([-71 / 57600, 0.0, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40])
SAFETY, MIN_FACTOR, MAX_FACTOR = 0.9, 0.2, 10.0
#: Lund stabilization of the step-size control (Hairer's DOPRI5, beta = 0.04): the factor
#: SAFETY err^-(1/5 - 0.75 beta) err_old^beta damps the oscillation of the step size about the
#: stability limit, where the plain err^-1/5 of scipy's RK45 rejects about a quarter of its steps.
BETA = 0.04
ERROR_EXPONENT = -(0.2 - 0.75 * BETA)
#: err_old before the first step (Hairer's facold).
INITIAL_ERROR = 1e-4
#: A step below this multiple of the spacing of floats at t cannot make progress.
MIN_STEP_ULPS = 10.0


def _attempt_numpy(fun, y, f0, h, rtol, atol):
    """One Dormand-Prince step of length h from (y, f0 = fun(y)): (y_new, fun(y_new), error norm)."""
    k = np.empty((7, y.size))
    k[0] = f0
    for s in range(1, 6):
        k[s] = fun(y + h * (A[s, :s] @ k[:s]))
    y_new = y + h * (B @ k[:6])
    k[6] = fun(y_new)
    scale = atol + rtol * np.maximum(np.abs(y), np.abs(y_new))
    return y_new, k[6], float(np.sqrt(np.mean((h * (E @ k) / scale) ** 2)))


def _attempt_tether(data, y, f0, h, rtol, atol):
    """_attempt_numpy on the compiled tether right-hand side, in loops."""
    n = y.size
    k = np.empty((7, n))
    k[0] = f0
    stage = np.empty(n)
    for s in range(1, 6):
        for i in range(n):
            total = 0.0
            for j in range(s):
                total += A[s, j] * k[j, i]
            stage[i] = y[i] + h * total
        k[s] = tether_rhs(data, stage)
    y_new = np.empty(n)
    for i in range(n):
        total = 0.0
        for j in range(6):
            total += B[j] * k[j, i]
        y_new[i] = y[i] + h * total
    k[6] = tether_rhs(data, y_new)
    squares = 0.0
    for i in range(n):
        total = 0.0
        for j in range(7):
            total += E[j] * k[j, i]
        squares += (h * total / (atol + rtol * max(abs(y[i]), abs(y_new[i])))) ** 2
    return y_new, k[6], np.sqrt(squares / n)


_attempt_compiled = jit(_attempt_tether)
#: The attempt `_steps` calls: the compiled one (None without numba, where only `_steps_numpy` runs).
_attempt = _attempt_compiled


def _steps(data, y, f, t, t_limit, h, error_old, rtol, atol, max_steps):
    """Accepted steps toward t_limit (the last lands on it), at most max_steps, each attempted by the
    global `_attempt`: the compiled attempt here, `_attempt_numpy` in `_steps_numpy` (this code over
    other globals, not a closure: numba keys a closure's cache on its cells, which differ in every
    process, so a closure compiled again in each).  Returns (y, f, t, h_next, error_old, accepted,
    rejected, status), status 0 running, 1 step size below the float resolution, 2 non-finite state."""
    accepted = 0
    rejected = 0
    while accepted < max_steps and t < t_limit:
        after_rejection = False
        while True:
            if h < MIN_STEP_ULPS * (np.nextafter(t, np.inf) - t):
                return y, f, t, h, error_old, accepted, rejected, 1
            lands = h >= t_limit - t
            step = t_limit - t if lands else h
            y_new, f_new, error = _attempt(data, y, f, step, rtol, atol)
            if not np.all(np.isfinite(y_new)):
                return y_new, f_new, t + step, step, error_old, accepted, rejected, 2
            if error <= 1.0:
                error = max(error, INITIAL_ERROR)
                factor = min(MAX_FACTOR, max(MIN_FACTOR, SAFETY * error**ERROR_EXPONENT * error_old**BETA))
                h = step * (min(1.0, factor) if after_rejection else factor)
                t = t_limit if lands else t + step
                y, f, error_old = y_new, f_new, error
                accepted += 1
                break
            # a non-finite error with a finite state (overflow in the norm) shrinks like a large one
            h = step * (max(MIN_FACTOR, SAFETY * error**ERROR_EXPONENT) if np.isfinite(error) else MIN_FACTOR)
            after_rejection = True
            rejected += 1
    return y, f, t, h, error_old, accepted, rejected, 0


#: The step-size loop over the numpy attempt (fun in place of data): `_steps` on other globals.
_steps_numpy = types.FunctionType(_steps.__code__, {**globals(), "_attempt": _attempt_numpy}, "_steps_numpy")
_steps_compiled = jit(_steps) if tether_rhs is not None else None


class DormandPrince45(Stepper):
    """Adaptive explicit Runge-Kutta 5(4): the accuracy is set by rtol and atol, not by the step."""

    name = "dopri5"

    def __init__(
        self,
        fun: RhsFunction,
        t0: float,
        y0: NDArray[np.float64],
        rtol: float = 1e-8,
        atol: float = 1e-10,
        kernel: CompiledRhs | None = None,
    ) -> None:
        super().__init__(fun, t0, y0)
        self.rtol, self.atol = checked_tolerances(rtol, atol)
        self.kernel = kernel if kernel is not None and kernel.function is tether_rhs else None
        self.rejected = 0
        self._error_old = INITIAL_ERROR
        self._f = self.fun(self.t, self.y)
        self.step_size = starting_step(self.fun, self.t, self.y, self._f, 4, self.rtol, self.atol)

    def _step_impl(self, t_limit: float) -> None:
        self._run(t_limit, 1)

    def step_toward(self, t_limit: float, max_steps: int) -> int:
        if self.status != "running":
            raise IntegrationError(f"{self.name}: cannot step a {self.status} integration ({self.message})")
        with np.errstate(over="ignore", invalid="ignore"):  # a blow-up is reported below
            steps = self._run(t_limit, max_steps)
        self._check(steps)
        return steps

    def _run(self, t_limit: float, max_steps: int) -> int:
        args = (self.y, self._f, self.t, t_limit, self.step_size, self._error_old, self.rtol, self.atol, max_steps)
        result = None
        if self.kernel is not None:
            try:
                result = _steps_compiled(self.kernel.data, *args)
            except COMPILE_ERRORS as error:
                compile_failed("the Dormand-Prince loop", error)
                self.kernel = None
        if result is None:
            result = _steps_numpy(self._counted_fun, *args)
        self.y, self._f, self.t, self.step_size, self._error_old, accepted, rejected, status = result
        if self.kernel is not None:
            self.nfev += 6 * (accepted + rejected)
        self.rejected += rejected
        if status == 1:
            self.nsteps += accepted
            self.status = "failed"
            self.message = f"step size {self.step_size:.3g} below the float resolution at {self.time_text(self.t)}"
            raise IntegrationError(f"{self.name}: {self.message}")
        return accepted + (status == 2)  # a non-finite step is counted for _check to report

    def _counted_fun(self, y: NDArray[np.float64]) -> NDArray[np.float64]:
        return self.fun(self.t, y)
