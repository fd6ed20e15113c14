"""Rational Runge-Kutta method of Wambecq (Computing 20, 1978), the paper's integrator (section IV).

    g1 = h f(y_n),  g2 = h f(y_n + c2 g1),  g3 = b1 g1 + b2 g2,
    y_n+1 = y_n + [2 g1 (g1.g3) - g3 (g1.g1)] / (g3.g3)

with Euclidean inner products.  With b1 + b2 = 1 and b2 c2 = -1/2 it is of
second order, and for y' = lambda y it is the (1,1) Pade approximant
(1 + z/2)/(1 - z/2), A-stable.  Defaults c2 = 1, b2 = -1/2.  For systems the
update is not linear in y and that stability does not carry over: on the
tether's spectrum the usable step is a small fraction of RK4's.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .base import FixedStepStepper, RhsFunction


class RationalRungeKutta(FixedStepStepper):
    name = "rational_rk"
    #: On the tether's spectrum the method was measured unstable at 0.1 of the RK4 limit 2 sqrt(2)/rho
    #: (for c2 = 1 and 1/2 alike) and stable and accurate at 0.05 and below; the default keeps a margin.
    default_step_fraction = 0.02

    def __init__(
        self,
        fun: RhsFunction,
        t0: float,
        y0: NDArray[np.float64],
        step_size: float,
        c2: float = 1.0,
    ) -> None:
        super().__init__(fun, t0, y0, step_size)
        if not c2 > 0:
            raise ValueError(f"c2: must be > 0, got {c2!r}")
        self.c2 = c2
        self.b2 = -0.5 / c2
        self.b1 = 1.0 - self.b2

    def _advance(self, t: float, y: NDArray[np.float64], h: float) -> NDArray[np.float64]:
        g1 = h * self.fun(t, y)
        g2 = h * self.fun(t + self.c2 * h, y + self.c2 * g1)
        g3 = self.b1 * g1 + self.b2 * g2
        g3g3 = float(g3 @ g3)
        if g3g3 == 0.0:  # at a fixed point g1 = g3 = 0
            return y + g1
        return y + (2.0 * float(g1 @ g3) * g1 - float(g1 @ g1) * g3) / g3g3
