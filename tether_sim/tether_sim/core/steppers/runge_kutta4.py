"""The classical fourth-order Runge-Kutta method with a fixed step."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .base import FixedStepStepper


class RungeKutta4(FixedStepStepper):
    name = "rk4"

    def _advance(self, t: float, y: NDArray[np.float64], h: float) -> NDArray[np.float64]:
        k1 = self.fun(t, y)
        k2 = self.fun(t + 0.5 * h, y + 0.5 * h * k1)
        k3 = self.fun(t + 0.5 * h, y + 0.5 * h * k2)
        k4 = self.fun(t + h, y + h * k3)
        return y + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
