"""Time histories of the nonlinear model, sampled at fixed intervals, in SI units."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .model import TetherModel
from .steppers import Stepper


@dataclass(frozen=True)
class TimeHistory:
    """Sampled run: times (s) and, per sample, subsatellite position (m) and end tensions (N)."""

    time_s: NDArray[np.float64]
    tip_x_m: NDArray[np.float64]
    tip_y_m: NDArray[np.float64]
    tension_shuttle_n: NDArray[np.float64]
    tension_subsatellite_n: NDArray[np.float64]
    states: NDArray[np.float64]  # dimensionless, one row per sample

    def summary(self) -> dict[str, float]:
        def span(a: NDArray[np.float64]) -> tuple[float, float]:
            return float(np.min(a)), float(np.max(a))

        (x_lo, x_hi), (y_lo, y_hi) = span(self.tip_x_m), span(self.tip_y_m)
        (t_lo, t_hi) = span(self.tension_shuttle_n)
        return {
            "duration_s": float(self.time_s[-1] - self.time_s[0]),
            "samples": float(self.time_s.size),
            "x_l_min_m": x_lo,
            "x_l_max_m": x_hi,
            "y_l_min_m": y_lo,
            "y_l_max_m": y_hi,
            "y_l_excursion_m": float(np.max(np.abs(self.tip_y_m - self.tip_y_m[0]))),
            "tension_shuttle_min_N": t_lo,
            "tension_shuttle_max_N": t_hi,
        }


def record(model: TetherModel, stepper: Stepper, duration_s: float, sample_interval_s: float) -> TimeHistory:
    """Advance the stepper by duration_s, sampling every sample_interval_s (both in seconds)."""
    if not (duration_s > 0 and np.isfinite(duration_s)):
        raise ValueError(f"duration_s: must be finite and > 0, got {duration_s!r}")
    if not (sample_interval_s > 0 and np.isfinite(sample_interval_s)):
        raise ValueError(f"sample_interval_s: must be finite and > 0, got {sample_interval_s!r}")
    p = model.parameters
    w = p.orbit_rate_rad_s
    count = int(np.floor(duration_s / sample_interval_s + 1e-9)) + 1
    times = stepper.t / w + sample_interval_s * np.arange(count)
    states = np.empty((count, model.state_size))
    for k, t in enumerate(times):
        states[k] = stepper.advance_to(t * w)
    n = model.moving_nodes
    tensions = np.array([model.tension(s)[[0, -1]] for s in states]) * p.tension_scale_n
    return TimeHistory(
        time_s=times,
        tip_x_m=states[:, n - 1] * p.length_m,
        tip_y_m=states[:, 2 * n - 1] * p.length_m,
        tension_shuttle_n=tensions[:, 0],
        tension_subsatellite_n=tensions[:, 1],
        states=states,
    )
