"""Initial states: the equilibrium plus a chosen perturbation (paper eq. 7 with a disturbance).

Inputs are in SI units and converted with the model's scales (length l0,
velocity omega l0).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .model import TetherModel


@dataclass(frozen=True)
class Perturbation:
    """A subsatellite velocity kick (m/s), a displacement (m) growing linearly from the Shuttle
    to the subsatellite, and/or a multiple of a mode shape (eigenvector of the linearized system)."""

    tip_velocity_m_s: tuple[float, float] = (0.0, 0.0)
    tip_displacement_m: tuple[float, float] = (0.0, 0.0)
    mode_shape: NDArray[np.complex128] | None = None
    mode_tip_amplitude_m: float = 0.0

    def __post_init__(self) -> None:
        values = (*self.tip_velocity_m_s, *self.tip_displacement_m, self.mode_tip_amplitude_m)
        if not all(np.isfinite(values)):
            raise ValueError("perturbation: every component must be finite")

    def apply(self, model: TetherModel, equilibrium_state: NDArray[np.float64]) -> NDArray[np.float64]:
        """The perturbed dimensionless state."""
        p = model.parameters
        n = model.moving_nodes
        state = np.array(equilibrium_state, dtype=float)
        velocity_scale = p.orbit_rate_rad_s * p.length_m
        state[3 * n - 1] += self.tip_velocity_m_s[0] / velocity_scale
        state[4 * n - 1] += self.tip_velocity_m_s[1] / velocity_scale
        ramp = model.s0[-n:]
        state[:n] += ramp * self.tip_displacement_m[0] / p.length_m
        state[n : 2 * n] += ramp * self.tip_displacement_m[1] / p.length_m
        if self.mode_shape is not None and self.mode_tip_amplitude_m:
            shape = np.asarray(self.mode_shape)
            if shape.shape != state.shape:
                raise ValueError(f"mode_shape: expected {state.shape[0]} components, got {shape.shape}")
            tip = np.hypot(abs(shape[n - 1]), abs(shape[2 * n - 1]))
            if tip == 0:
                raise ValueError("mode_shape: the mode does not move the subsatellite")
            state += np.real(shape) * (self.mode_tip_amplitude_m / p.length_m) / tip
        return state
