"""scipy.integrate's adaptive solvers behind the stepper contract.

Radau and BDF (stiff, implicit) receive the model's exact Jacobian as a
sparse matrix; RK45 and DOP853 (explicit) are the baselines.  `advance_to`
interpolates with the solver's dense output inside the last step.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import csc_matrix

from .base import IntegrationError, RhsFunction, Stepper

JacobianFunction = Callable[[float, NDArray[np.float64]], NDArray[np.float64]]

SCIPY_METHODS = {"radau": "Radau", "bdf": "BDF", "rk45": "RK45", "dop853": "DOP853"}
IMPLICIT = {"radau", "bdf"}
#: scipy needs a finite end time; the stepper is driven by advance_to instead.
T_BOUND = 1e12


class ScipyStepper(Stepper):
    def __init__(
        self,
        method: str,
        fun: RhsFunction,
        t0: float,
        y0: NDArray[np.float64],
        rtol: float = 1e-8,
        atol: float = 1e-10,
        jacobian: JacobianFunction | None = None,
        max_step: float = np.inf,
    ) -> None:
        if method not in SCIPY_METHODS:
            raise ValueError(f"integrator: unknown scipy method '{method}' ({', '.join(SCIPY_METHODS)})")
        super().__init__(fun, t0, y0)
        self.name = method
        options: dict[str, object] = {"rtol": rtol, "atol": atol, "max_step": max_step}
        if method in IMPLICIT and jacobian is not None:
            options["jac"] = lambda t, y: csc_matrix(jacobian(t, y))
        from scipy import integrate  # here: its import costs every process a third of a second

        self._solver = SCIPY_METHODS[method]
        self._ode = getattr(integrate, self._solver)(self.fun, self.t, self.y, T_BOUND, **options)

    def _step_impl(self, t_limit: float) -> None:
        message = self._ode.step()
        if self._ode.status == "failed":
            self.status = "failed"
            self.message = str(message)
            raise IntegrationError(f"{self.name}: {message}")
        self.t, self.y = self._ode.t, self._ode.y.copy()

    def _state_at(self, t: float) -> NDArray[np.float64]:
        if t >= self.t or self._ode.t_old is None:
            return self.y.copy()
        return self._ode.dense_output()(t)

    @property
    def njev(self) -> int:
        return int(getattr(self._ode, "njev", 0))
