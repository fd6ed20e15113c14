"""Choosing an integrator for a run: the Rosenbrock-W method rosw3 for stiff runs (Kelvin-Voigt damping, a
reel), explicit RK4 where its stable step is affordable, rosw3 where not.

Damping makes the top of the spectrum stiff: Kelvin-Voigt damping gives the highest collocation
modes real parts of order Pi_d N^4, and RK4's stable step (stable_step, from the Jacobian's
spectral radius) shrinks with it, while Radau's step follows the accuracy of the physical modes.
Measured on two shared cores, one orbit of the 80 km / 1000 kg case at N = 20: RK4 takes 11-22 us
a step (compiled loop), Radau 0.5-0.8 ms a step and 1.1e4-1.7e4 steps an orbit (8-9 s) for c = 2
to 20 kg/s; RK4 needs 4.0e5 steps an orbit at c = 2 (6.7-8.8 s) and 4.0e6 at c = 20 (44 s). RK4 is
the cheaper of the two below about 6e5 steps an orbit (the undamped tether needs 1.4e4).  rosw3 at
AUTO_OPTIONS' tolerances takes that damped orbit (planar) in 519 steps, 0.05 s, the tip within 1.9 mm of RK4's;
a 1 m/s retrieval from 20 km (N = 40, L = 3 Chebyshev, one orbit) in 610 steps, 0.04 s, the tip within 7.5 mm of
dopri5's at rtol 1e-10, where dopri5 takes 2.7e5 steps (7 s); the bench's deployment 1 -> 20 km in 598 steps, the
tip within 3.5 cm (atol 1e-7: 2490, 1031 and 738 steps, 0.8 mm, 2.9 mm and 4.4 cm).  A reel's transport and the
damped top of the spectrum make these runs stiff.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ..model import TetherModel
from . import FIXED_STEP, stable_step

#: The name that lets choose_integrator decide.
AUTO = "auto"
#: RK4 is taken while its stable step needs at most this many steps per orbit (2 pi in units of 1/omega).
MAX_EXPLICIT_STEPS_PER_ORBIT = 6e5
#: What a stiff run takes instead.
STIFF_INTEGRATOR = "rosw3"
#: The tolerances of the integrator `auto` chooses (make_stepper's options): within rosw3's contract, the tip within
#: 5e-4 l0 of dopri5 at rtol 1e-11 (tests/tether_sim/core/steppers/test_rosenbrock_w.py; measured 2.3e-8 to
#: 3.5e-5 l0 on the runs above).
AUTO_OPTIONS: dict[str, dict[str, float]] = {"rosw3": {"rtol": 1e-4, "atol": 1e-6}}


def choose_integrator(model: TetherModel, state: NDArray[np.float64]) -> str:
    """STIFF_INTEGRATOR (implicit, its step set by accuracy rather than by the stiff spectrum) for a reeled
    model and Kelvin-Voigt damping; else "rk4" when its stable step at `state` takes at most
    MAX_EXPLICIT_STEPS_PER_ORBIT steps per orbit, STIFF_INTEGRATOR when it does not."""
    damped = model.damping_coefficient != 0.0 and model.options.damping_model == "kelvin_voigt"
    if model.reel is not None or damped:
        return STIFF_INTEGRATOR
    step = stable_step(model, state, FIXED_STEP["rk4"].default_step_fraction)
    return "rk4" if 2.0 * math.pi / step <= MAX_EXPLICIT_STEPS_PER_ORBIT else STIFF_INTEGRATOR


def auto_options(integrator: str) -> dict[str, float]:
    """The options make_stepper takes for an integrator that `auto` chose (AUTO_OPTIONS; none for the rest)."""
    return dict(AUTO_OPTIONS.get(integrator, {}))
