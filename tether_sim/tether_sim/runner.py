"""A simulation paced against wall time, with reset, pause and blow-up detection (no ROS).

The ROS node drives `advance(wall_dt)` from a timer; everything it publishes comes from
`snapshot()`, in SI units.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .config import RunConfig
from .core import Equilibrium, IntegrationError, TetherModel, make_stepper, solve_equilibrium


@dataclass(frozen=True)
class Snapshot:
    """The tether at one simulation time, SI units, node 1 at the Shuttle."""

    sim_time_s: float
    s0_m: NDArray[np.float64]
    x_m: NDArray[np.float64]
    y_m: NDArray[np.float64]
    u_m_s: NDArray[np.float64]
    v_m_s: NDArray[np.float64]
    tension_n: NDArray[np.float64]
    strain: NDArray[np.float64]
    jacobi_integral_j: float  # NaN when the model has no exact integral
    step_count: int


class SimulationRunner:
    """Owns the model, its equilibrium and the stepper of one configuration."""

    def __init__(self, config: RunConfig) -> None:
        self.config = config
        self.model = TetherModel(config.parameters, config.discretization, config.options)
        self.equilibrium: Equilibrium = solve_equilibrium(self.model)
        self.conserves_energy = (
            config.options.reading == "consistent"
            and not config.options.massless_tether
            and not (config.options.tether_aerodynamics and config.parameters.tether_drag_coefficient > 0)
            and not (config.options.subsatellite_aerodynamics and config.parameters.subsatellite_drag_coefficient > 0)
            and not (config.options.damping and config.parameters.damping_kg_s > 0)
        )
        self.failure = ""
        self.paused = False
        self.reset()

    def reset(self) -> None:
        """Back to the equilibrium plus the configured perturbation, at t = 0."""
        state = self.config.perturbation.apply(self.model, self.equilibrium.state)
        self.stepper = make_stepper(self.config.integrator, self.model, state)
        self._state = state
        self._initial_jacobi = self.model.jacobi_integral(state)
        self.failure = ""
        self.paused = False

    @property
    def sim_time_s(self) -> float:
        return self.stepper.output_time / self.model.parameters.orbit_rate_rad_s

    def advance(self, wall_dt_s: float, budget_s: float) -> None:
        """Advance by rate_factor * wall_dt_s of simulated time (rate 0: as far as budget_s of wall
        time allows). A blow-up pauses the run and records the reason in `failure`."""
        if self.paused:
            return
        w = self.model.parameters.orbit_rate_rad_s
        try:
            if self.config.rate_factor > 0:
                self._state = self.stepper.advance_to((self.sim_time_s + self.config.rate_factor * wall_dt_s) * w)
            else:
                deadline = time.monotonic() + budget_s
                while time.monotonic() < deadline:
                    self.stepper.step()
                self._state = self.stepper.advance_to(self.stepper.t)
        except IntegrationError as error:
            self.failure = str(error)
            self.paused = True
            return
        if not np.all(np.isfinite(self._state)):
            self.failure = f"non-finite state at t = {self.sim_time_s:.6g} s"
            self.paused = True

    def jacobi_drift(self) -> float:
        """|H(t) - H(0)| / |H(0) - H_e| when the model conserves its Jacobi integral, else NaN."""
        if not self.conserves_energy:
            return math.nan
        h_e = self.model.jacobi_integral(self.equilibrium.state)
        scale = abs(self._initial_jacobi - h_e) or 1.0
        return abs(self.model.jacobi_integral(self._state) - self._initial_jacobi) / scale

    def snapshot(self) -> Snapshot:
        m, p = self.model, self.model.parameters
        x, y = m.node_coordinates(self._state)
        _, _, u, v = m.split(self._state)
        zero = np.zeros(1)
        velocity = p.orbit_rate_rad_s * p.length_m
        if m.options.massless_tether:  # a straight massless tether moves rigidly with s0
            u_all, v_all = m.s0 * u[0], m.s0 * v[0]
        else:
            u_all, v_all = np.concatenate((zero, u)), np.concatenate((zero, v))
        energy_scale = p.linear_density_kg_m * p.orbit_rate_rad_s**2 * p.length_m**3
        return Snapshot(
            sim_time_s=self.sim_time_s,
            s0_m=m.s0 * p.length_m,
            x_m=x * p.length_m,
            y_m=y * p.length_m,
            u_m_s=u_all * velocity,
            v_m_s=v_all * velocity,
            tension_n=m.tension(self._state) * p.tension_scale_n,
            strain=m.strain(self._state),
            jacobi_integral_j=m.jacobi_integral(self._state) * energy_scale if self.conserves_energy else math.nan,
            step_count=self.stepper.nsteps,
        )
