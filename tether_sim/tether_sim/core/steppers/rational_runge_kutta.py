"""Rational Runge-Kutta method of Wambecq (Computing 20, 1978), the paper's integrator (section IV).

    g1 = h f(y_n),  g2 = h f(y_n + c2 g1),  g3 = b1 g1 + b2 g2,
    y_n+1 = y_n + [2 g1 (g1.g3) - g3 (g1.g1)] / (g3.g3)

with Euclidean inner products.  With b1 + b2 = 1 and b2 c2 = -1/2 it is of
second order, and for y' = lambda y it is the (1,1) Pade approximant
(1 + z/2)/(1 - z/2), A-stable.  Defaults c2 = 1, b2 = -1/2.  For systems the
update is not linear in y and that stability does not carry over: on the
tether's spectrum the usable step is a small fraction of RK4's (`stability_limit`), and on the
nonlinear model with drag even a step well inside it diverges within minutes of simulated time
from a 0.5 m/s kick; the plausibility guards then stop the run.

Its accuracy is watched: every CHECK_EVERY steps one step is also taken as two half steps, and their
difference (Richardson, order 2: 4/3 of it) estimates that step's local error; the estimates, each counted
for the CHECK_EVERY steps it stands for, add up to an estimate of the global error, and a run whose
estimate passes ERROR_BUDGET (the accuracy the method's tests hold it to) is refused with it.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .base import FixedStepStepper, IntegrationError, RhsFunction

#: Steps between two error checks (each costs four right-hand sides more: 20 % over CHECK_EVERY steps).
CHECK_EVERY = 10
#: Largest estimated global error of the watched entries (the positions, in l0): the bound of the method's
#: tests (tests/tether_sim/core/steppers/test_steppers.py).  Measured on the 80 km case (N = 20, 0.1 m/s kick)
#: the estimate follows the true position error: 2.0e-9, 7.8e-9, 2.7e-8 l0 against 4.2e-9, 6.7e-9, 3.0e-8 at
#: 0.1, 0.5 and 2 / omega.
ERROR_BUDGET = 1e-5


class RationalRungeKutta(FixedStepStepper):
    name = "rational_rk"
    #: Measured on the linearization of the 80 km / 1000 kg case at N = 20 over one orbit from a tip
    #: kick (h rho = h times the Jacobian's spectral radius): with drag (paper reading) it diverges at
    #: h rho = 0.28, errs by 71 % at 0.14 and by 1.9 % at 0.057; without drag (consistent reading)
    #: 26 % at 0.14, 1.2 % at 0.057, 0.28 % at 0.028 (second order).  Limit: 0.06.
    stability_limit = 0.06
    #: h rho = 0.028: a tenth of 0.28, where it diverges.
    default_step_fraction = 0.01

    def __init__(
        self,
        fun: RhsFunction,
        t0: float,
        y0: NDArray[np.float64],
        step_size: float,
        c2: float = 1.0,
        watched: slice | None = None,
        error_budget: float | None = None,
    ) -> None:
        """error_budget: the largest estimated global error of the `watched` entries (None: the error is not
        watched; make_stepper watches the tether's positions against ERROR_BUDGET)."""
        super().__init__(fun, t0, y0, step_size)
        if not c2 > 0:
            raise ValueError(f"c2: must be > 0, got {c2!r}")
        self.c2 = c2
        self.b2 = -0.5 / c2
        self.b1 = 1.0 - self.b2
        #: The running estimate of the global error of the watched entries (the checked steps' local errors,
        #: each times CHECK_EVERY).
        self.error_estimate = 0.0
        self._since_check = 0
        self._watched = slice(None) if watched is None else watched
        self.error_budget = error_budget

    def step_toward(self, t_limit: float, max_steps: int) -> int:
        steps = super().step_toward(t_limit, max_steps)
        if self.error_budget is not None and self.error_estimate > self.error_budget:
            self.status = "failed"
            self.message = (
                f"estimated position error {self.error_estimate:.2g} l0 beyond its accuracy contract "
                f"{self.error_budget:g} l0 (a second-order step too long for this motion: take rk4, dopri5 or "
                f"rosw3) at {self.time_text(self.t)}"
            )
            raise IntegrationError(f"{self.name}: {self.message}")
        return steps

    def _advance(self, t: float, y: NDArray[np.float64], h: float) -> NDArray[np.float64]:
        out = self._rational_step(t, y, h)
        self._since_check += 1
        if self.error_budget is not None and self._since_check >= CHECK_EVERY and np.all(np.isfinite(out)):
            self._since_check = 0
            half = self._rational_step(t + 0.5 * h, self._rational_step(t, y, 0.5 * h), 0.5 * h)
            self.error_estimate += CHECK_EVERY * (4.0 / 3.0) * float(np.max(np.abs((out - half)[self._watched])))
        return out

    def _rational_step(self, t: float, y: NDArray[np.float64], h: float) -> NDArray[np.float64]:
        g1 = h * self.fun(t, y)
        g2 = h * self.fun(t + self.c2 * h, y + self.c2 * g1)
        g3 = self.b1 * g1 + self.b2 * g2
        g3g3 = float(g3 @ g3)
        if g3g3 == 0.0:  # at a fixed point g1 = g3 = 0
            return y + g1
        return y + (2.0 * float(g1 @ g3) * g1 - float(g1 @ g1) * g3) / g3g3
