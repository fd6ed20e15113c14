"""The compiled reeled right-hand side (kernels, TetherModel._rhs_reeled's twin) against numpy.

One evaluation agrees to round-off (1e-12 of the largest component; 6e-14 measured) on states away
from lambda = 1 and lambda-dot = 0, where a kernel that mixed up s0 and lambda s0, left out the outer 1/lambda
or the transport terms would still agree with numpy at the reeled start; trajectories of rk4 and dopri5
agree to 1e-9 of the tip position (1e-15 measured): round-off only.
"""

import numpy as np
import pytest

from tether_sim.core import (
    Discretization,
    ModelOptions,
    ReelLaw,
    TetherModel,
    TetherParameters,
    kernels,
    make_stepper,
    solve_equilibrium,
)
from tether_sim.core.steppers import dormand_prince, stable_step

pytestmark = pytest.mark.skipif(not kernels.AVAILABLE, reason="numba is not installed")

PARAMETERS = TetherParameters(length_m=5000.0, youngs_modulus_pa=7e9)
#: Every reel law of core.reel, with rate limits the states below cross.
LAWS = [
    ReelLaw("rate", rate_m_s=3.0),
    ReelLaw("exponential", exponential_per_s=5e-4, rate_m_s=4.0),
    ReelLaw("to", target_length_m=9000.0, rate_m_s=5.0, acceleration_m_s2=0.02),
    ReelLaw("tension", tension_n=2.0, gain_n_m=1e-3, damping_n_s_m=0.5, target_length_m=9000.0, rate_m_s=4.0,
            tension_min_n=0.5, tension_max_n=6.0),
    ReelLaw("follow", rate_m_s=-2.0, acceleration_m_s2=0.01),
    ReelLaw("hold", acceleration_m_s2=0.01),
]  # fmt: skip
GRID = Discretization(12)


def test_every_reel_law_has_a_kernel_code() -> None:
    """A law added to core.reel without a branch in kernels._reel_acceleration falls back to numpy (compile_rhs);
    this test names the laws that should have one."""
    from tether_sim.core.reel import REEL_KINDS

    assert set(REEL_KINDS) == set(kernels.REEL_CODES)


def pair(law: ReelLaw, planar: bool, aerodynamics: bool, grid: Discretization = GRID):
    options = ModelOptions(planar=planar, damping=False, tether_aerodynamics=aerodynamics,
                           subsatellite_aerodynamics=aerodynamics)  # fmt: skip
    fixed = TetherModel(PARAMETERS, grid, options)
    compiled = TetherModel(PARAMETERS, grid, options, reel=law, backend="compiled")
    reference = TetherModel(PARAMETERS, grid, options, reel=law, backend="numpy")
    return compiled, reference, reference.reeled_start(solve_equilibrium(fixed).state)


def reeled_states(model: TetherModel, start: np.ndarray, count: int = 6) -> list[np.ndarray]:
    """The start stretched to lambda in [0.6, 2.5] (taut: the strain kept) and disturbed, moving, at reel rates
    within and beyond the law's limit of either sign; one state with a slack stretch near the Shuttle."""
    rng = np.random.default_rng(11)
    layout, n = model.layout, model.moving_nodes
    limit = model.scaled_reel.rate or 0.1
    states = []
    for k in range(count):
        state = start.copy()
        lam = rng.uniform(0.6, 2.5)
        state[layout.position_slice] *= lam
        state[: layout.size] += 1e-4 * rng.standard_normal(layout.size)
        state[layout.velocity_slice] += 1e-2 * rng.standard_normal(layout.size // 2)
        state[-2] = lam
        state[-1] = (1.0 if k % 2 else -1.0) * limit * (rng.uniform(0.2, 0.9) if k < count - 2 else 1.5)
        states.append(state)
    slack = states[0].copy()
    slack[: n // 2] *= 0.99  # compressed: held at zero tension by the slack ramp
    return [*states, slack]


@pytest.mark.parametrize("law", LAWS, ids=lambda law: law.kind)
@pytest.mark.parametrize("planar", [True, False], ids=["planar", "3d"])
@pytest.mark.parametrize("aerodynamics", [True, False], ids=["drag", "no-drag"])
def test_reeled_kernel_equals_numpy(law: ReelLaw, planar: bool, aerodynamics: bool) -> None:
    compiled, reference, start = pair(law, planar, aerodynamics)
    assert compiled.compiled_rhs is not None and reference.compiled_rhs is None
    size = reference.layout.size
    for state in reeled_states(reference, start):
        before = state.copy()
        expected = reference.rhs(0.0, state)
        got = compiled.rhs(0.0, state)
        np.testing.assert_array_equal(state, before)  # the kernel only reads its input ...
        assert got.shape == expected.shape and not np.shares_memory(got, state)  # ... and returns its own array
        np.testing.assert_allclose(got[:size], expected[:size], rtol=0, atol=1e-12 * np.abs(expected[:size]).max())
        assert got[-2] == expected[-2] == state[-1]  # d lambda / dt = lambda-dot
        assert got[-1] == pytest.approx(expected[-1], rel=1e-12, abs=1e-300)  # lambda'' of the law


def test_reeled_kernel_on_a_local_stencil() -> None:
    """Sparse DQ rows (L = 3, uniform nodes): the transport's d/d eta reads the same compressed rows."""
    compiled, reference, start = pair(LAWS[2], False, True, Discretization(16, 3, "uniform"))
    for state in reeled_states(reference, start, count=3):
        expected = reference.rhs(0.0, state)
        np.testing.assert_allclose(compiled.rhs(0.0, state), expected, rtol=0, atol=1e-12 * np.abs(expected).max())


def test_reeled_jacobian_stays_on_numpy() -> None:
    """The complex-step Jacobian (linearization, implicit steppers) takes the numpy path of the reeled model."""
    compiled, reference, start = pair(LAWS[3], False, True)
    state = reeled_states(reference, start, count=2)[1]
    np.testing.assert_array_equal(compiled.jacobian(state), reference.jacobian(state))


def tip(model: TetherModel, state: np.ndarray) -> np.ndarray:
    return state[[model.layout.tip(c) for c in model.layout.positions]]


#: (law, duration) of runs away from the laws' switches (a rate limit, a tension limit), where round-off may flip a
#: branch and the two paths then part by the law's jump rather than by round-off: paying out at 10 m/s for 250 s
#: (lambda from 1 to 1.5), and hauling in under tension control for 34 s, by 12 m (T_c above the 21.5 N at the
#: Shuttle; the reel coupled to the tether's stiff end takes dopri5 ten times the steps of the constant rate).
RUNS = [
    (ReelLaw("rate", rate_m_s=10.0), 0.3),
    (ReelLaw("tension", tension_n=30.0, gain_n_m=1e-3, damping_n_s_m=5.0, target_length_m=9000.0, rate_m_s=4.0), 0.04),
]


@pytest.mark.parametrize(("law", "end"), RUNS, ids=["rate", "tension"])
@pytest.mark.parametrize("planar", [True, False], ids=["planar", "3d"])
def test_reeled_runs_follow_numpy(law: ReelLaw, end: float, planar: bool) -> None:
    """rk4 and dopri5 in their compiled loops against the numpy path over a reeled run: the tip to 1e-9 relative,
    lambda to 1e-12, the same steps (1e-15 and equal counts measured).  A compiled dopri5 that collapses its step on
    a reeled run (what a kernel wrong away from lambda = 1 does, its strain off by lambda - 1) fails here."""
    compiled, reference, y0 = pair(law, planar, True, Discretization(10))
    if not planar:
        y0[reference.layout.tip("w")] += 1e-3
    h = stable_step(reference, y0)
    for name, settings in (("rk4", {"step_size": h}), ("dopri5", {"rtol": 1e-9, "atol": 1e-11})):
        fast = make_stepper(name, compiled, y0, **settings)
        slow = make_stepper(name, reference, y0, **settings)
        assert fast.kernel is not None and slow.kernel is None
        a, b = fast.advance_to(end), slow.advance_to(end)
        np.testing.assert_allclose(tip(compiled, a), tip(reference, b), rtol=0,
                                   atol=1e-9 * np.abs(tip(reference, b)).max())  # fmt: skip
        assert a[-2] == pytest.approx(b[-2], rel=1e-12)
        assert fast.t == slow.t == end and abs(fast.nsteps - slow.nsteps) <= 0.02 * slow.nsteps
    assert a[-2] > 1.4 if law.kind == "rate" else a[-2] < 0.998  # lambda moved off 1 (12 m hauled in)


def test_compiled_dopri5_attempt_on_a_reeled_state() -> None:
    """One attempted step of the compiled Dormand-Prince loop on a reeled state against the Python step: the new
    state (the reel's entries included), the slope there and the error estimate."""
    compiled, reference, start = pair(LAWS[1], False, True)
    y = reeled_states(reference, start, count=2)[1]
    f = reference.rhs(0.0, y)
    python = dormand_prince._attempt_numpy(lambda s: reference.rhs(0.0, s), y, f, 1e-4, 1e-9, 1e-11)
    loops = dormand_prince._attempt_compiled(compiled.compiled_rhs.data, y, f, 1e-4, 1e-9, 1e-11)
    np.testing.assert_allclose(loops[0], python[0], rtol=0, atol=1e-13 * np.abs(y).max())
    np.testing.assert_allclose(loops[1], python[1], rtol=0, atol=1e-12 * np.abs(python[1]).max())
    assert loops[2] == pytest.approx(python[2], rel=1e-6)


def test_a_new_process_loads_the_compiled_loops_from_the_cache() -> None:
    """What setup.sh warms is what a first run uses: a second process running the fixed and the reeled model
    with rk4, dopri5 and rosw3 loads every kernel and loop from numba's cache and compiles none (a loop written
    as a closure was keyed on its cells, new in every process, and compiled again in each: 3 s at a first
    dopri5)."""
    import os
    import subprocess
    import sys

    script = """
from tether_sim.core import Discretization, ModelOptions, ReelLaw, TetherModel, make_stepper, solve_equilibrium
options = ModelOptions(planar=True)
fixed = TetherModel(discretization=Discretization(8), options=options)
reeled = TetherModel(discretization=Discretization(8), options=options, reel=ReelLaw("rate", rate_m_s=1.0))
state = solve_equilibrium(fixed).state
for integrator in ("rk4", "dopri5", "rosw3"):
    make_stepper(integrator, fixed, state).advance_to(0.01)
    make_stepper(integrator, reeled, reeled.reeled_start(state)).advance_to(0.01)
"""
    environment = {**os.environ, "NUMBA_DEBUG_CACHE": "1"}
    runs = [subprocess.run([sys.executable, "-c", script], env=environment, capture_output=True, text=True,
                           timeout=300, check=True) for _ in range(2)]  # fmt: skip
    second = runs[1].stdout + runs[1].stderr
    assert "data loaded" in second
    assert [line for line in second.splitlines() if "data saved" in line] == []
