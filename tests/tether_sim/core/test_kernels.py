"""The compiled right-hand side and RK4 loop against the numpy reference.

Both paths evaluate the same arithmetic in a different order (BLAS sums, fused loops), so they
agree to round-off, not bit for bit: 1e-13 of the largest component for one evaluation, and 1e-9
of the state after hundreds of RK4 steps (round-off accumulating through a marginally stable
system).
"""

import numpy as np
import pytest

from tether_sim.core import (
    Discretization,
    IntegrationError,
    ModelOptions,
    Perturbation,
    TabulatedAtmosphere,
    TetherModel,
    TetherParameters,
    kernels,
    make_stepper,
    solve_equilibrium,
)
from tether_sim.core.steppers import stable_step

pytestmark = pytest.mark.skipif(not kernels.AVAILABLE, reason="numba is not installed")

GRIDS = [Discretization(12), Discretization(20), Discretization(40, 3, "uniform"), Discretization(16, 5, "chebyshev")]
#: (c in kg/s, damping model): undamped, and each damping model at the paper's c.
DAMPINGS = [(0.0, "kelvin_voigt"), (2.0, "kelvin_voigt"), (2.0, "paper")]
VARIANTS = [
    {},
    {"tether_aerodynamics": False},
    {"subsatellite_aerodynamics": False},
    {"tether_aerodynamics": False, "subsatellite_aerodynamics": False},
]


def pair(discretization, reading="paper", damping_kg_s=2.0, damping_model="kelvin_voigt", **options):
    parameters = TetherParameters(damping_kg_s=damping_kg_s)
    opts = ModelOptions(reading=reading, damping_model=damping_model, **options)
    return (
        TetherModel(parameters, discretization, opts, backend="compiled"),
        TetherModel(parameters, discretization, opts, backend="numpy"),
    )


def random_states(model, count=5, scale=1e-3):
    """Perturbed equilibria: every node off the straight line, moving, in several table segments."""
    rng = np.random.default_rng(7)
    eq = solve_equilibrium(model).state
    return [eq + scale * rng.standard_normal(eq.size) for _ in range(count)]


@pytest.mark.parametrize("discretization", GRIDS, ids=str)
@pytest.mark.parametrize("variant", VARIANTS, ids=lambda v: ",".join(v) or "full")
@pytest.mark.parametrize(("damping_kg_s", "damping_model"), DAMPINGS)
def test_paper_reading_equals_numpy(discretization, variant, damping_kg_s, damping_model):
    compiled, reference = pair(discretization, damping_kg_s=damping_kg_s, damping_model=damping_model, **variant)
    assert compiled.compiled_rhs is not None and reference.compiled_rhs is None
    for state in random_states(reference):
        expected = reference.rhs(0.0, state)
        np.testing.assert_allclose(compiled.rhs(0.0, state), expected, rtol=0, atol=1e-13 * np.abs(expected).max())


@pytest.mark.parametrize("variant", VARIANTS, ids=lambda v: ",".join(v) or "full")
@pytest.mark.parametrize(("damping_kg_s", "damping_model"), DAMPINGS)
def test_consistent_reading_equals_numpy(variant, damping_kg_s, damping_model):
    compiled, reference = pair(Discretization(14), "consistent", damping_kg_s, damping_model, **variant)
    for state in random_states(reference):
        expected = reference.rhs(0.0, state)
        np.testing.assert_allclose(compiled.rhs(0.0, state), expected, rtol=0, atol=1e-13 * np.abs(expected).max())


@pytest.mark.parametrize("reading", ["paper", "consistent"])
@pytest.mark.parametrize(("damping_kg_s", "damping_model"), DAMPINGS)
def test_slack_ramp_equals_numpy(reading, damping_kg_s, damping_model):
    """States with slack stretches, ramp and taut nodes all present: the tension floor agrees too."""
    compiled, reference = pair(Discretization(14), reading, damping_kg_s, damping_model)
    eq = solve_equilibrium(reference).state
    n = reference.moving_nodes
    layout = reference.layout
    rng = np.random.default_rng(3)
    for _ in range(5):
        state = eq.copy()
        state[:n] = reference.s0[1:] * (1.0 + 2e-8 * rng.standard_normal(n))  # strains within the ramp
        state[: n // 2] *= 0.99  # a compressed stretch near the Shuttle
        state[layout.velocity_slice] = 1e-6 * rng.standard_normal(layout.size // 2)
        slack = reference.slack_nodes(state)
        assert slack.any() and not slack.all()
        expected = reference.rhs(0.0, state)
        np.testing.assert_allclose(compiled.rhs(0.0, state), expected, rtol=0, atol=1e-13 * np.abs(expected).max())
        assert np.min(reference.tension(state)) >= 0.0


def test_density_outside_the_table_follows_the_extended_end_segments():
    """A tip swinging below 80 km and a Shuttle above 300 km: both ends of the table extended."""
    for altitude_m, tip_m in ((100e3, 79e3), (320e3, 305e3)):
        parameters = TetherParameters(altitude_m=altitude_m, length_m=15e3)
        compiled = TetherModel(parameters, Discretization(10), backend="compiled")
        reference = TetherModel(parameters, Discretization(10), backend="numpy")
        state = random_states(reference, count=1)[0]
        n = reference.moving_nodes
        state[:n] *= (altitude_m - tip_m) / 15e3 / state[n - 1]  # stretched to put the tip at tip_m
        expected = reference.rhs(0.0, state)
        np.testing.assert_allclose(compiled.rhs(0.0, state), expected, rtol=0, atol=1e-13 * np.abs(expected).max())


def test_batches_and_complex_states_take_the_numpy_path():
    """The Jacobian (complex step over a batch) is the numpy reference's, whatever the backend."""
    compiled, reference = pair(Discretization(12))
    state = random_states(reference, count=1)[0]
    np.testing.assert_array_equal(compiled.jacobian(state), reference.jacobian(state))
    batch = np.stack(random_states(reference, count=3), axis=1)
    np.testing.assert_array_equal(compiled.rhs(0.0, batch), reference.rhs(0.0, batch))


def test_rk4_loop_follows_the_python_steps():
    compiled, reference = pair(Discretization(40, 3, "uniform"))
    y0 = Perturbation(tip_velocity_m_s=(0.0, 0.1)).apply(reference, solve_equilibrium(reference).state)
    h = stable_step(reference, y0)
    fast = make_stepper("rk4", compiled, y0, step_size=h)
    slow = make_stepper("rk4", reference, y0, step_size=h)
    assert fast.kernel is not None and slow.kernel is None
    end = 300.5 * h  # a shortened last step
    np.testing.assert_allclose(fast.advance_to(end), slow.advance_to(end), rtol=0, atol=1e-9 * np.abs(y0).max())
    assert (fast.t, fast.nsteps, fast.nfev) == (slow.t, slow.nsteps, slow.nfev) == (end, 301, 1204)


def test_step_toward_bounds_the_work_of_a_call():
    compiled, reference = pair(Discretization(12))
    y0 = random_states(reference, count=1)[0]
    for model in (compiled, reference):
        stepper = make_stepper("rk4", model, y0, step_size=1e-3, guarded=False)
        assert stepper.step_toward(1.0, 10) == 10
        assert stepper.t == pytest.approx(10e-3, rel=1e-12) and stepper.nsteps == 10
        assert stepper.step_toward(10.5e-3, 10) == 1 and stepper.t == 10.5e-3  # lands on the limit


def test_compiled_blow_up_is_detected():
    compiled, reference = pair(Discretization(12))
    y0 = Perturbation(tip_velocity_m_s=(0.0, 0.1)).apply(reference, solve_equilibrium(reference).state)
    stepper = make_stepper("rk4", compiled, y0, step_size=20 * stable_step(reference, y0), guarded=False)
    with pytest.raises(IntegrationError, match="non-finite"):
        stepper.advance_to(50.0)
    assert stepper.status == "failed" and stepper.t < 50.0


def test_configurations_the_kernel_does_not_cover():
    massless = ModelOptions(massless_tether=True)
    assert TetherModel(options=massless).compiled_rhs is None  # auto: numpy
    with pytest.raises(ValueError, match="backend: no compiled right-hand side"):
        TetherModel(options=massless, backend="compiled")

    class Exponential(TabulatedAtmosphere):
        """Another atmosphere model: the kernel knows only the tabulated one."""

    base = TabulatedAtmosphere.ussa1976()
    other = Exponential(base.altitude_m, base.density_kg_m3)
    assert TetherModel(atmosphere=other).compiled_rhs is None
    with pytest.raises(ValueError, match="backend: unknown"):
        TetherModel(backend="fortran")


def test_dopri5_loop_follows_the_python_steps():
    """One attempted step agrees to round-off; a whole run to its tolerance (round-off in the
    starting step and near-threshold error estimates can shift individual step decisions).
    (Without damping: the paper's damping makes the top of a global spectrum grow, and an adaptive
    method chases that mode with ever smaller steps.)"""
    from tether_sim.core.steppers import dormand_prince

    compiled, reference = pair(Discretization(20), damping_kg_s=0.0)
    y0 = Perturbation(tip_velocity_m_s=(0.0, 0.1)).apply(reference, solve_equilibrium(reference).state)
    f0 = reference.rhs(0.0, y0)
    # a step inside the stability region (h rho(J) = 0.9): at its edge (h = 1e-3, h rho = 3.1) the stages
    # amplify the two paths' round-off by their own growth, ten times over for some equilibria
    h = 3e-4
    python = dormand_prince._attempt_numpy(lambda y: reference.rhs(0.0, y), y0, f0, h, 1e-9, 1e-11)
    loops = dormand_prince._attempt_compiled(compiled.compiled_rhs.data, y0, f0, h, 1e-9, 1e-11)
    # the new state to round-off of its O(1) components; the slope there to round-off of the
    # elastic terms it sums (|D| tau, which near the equilibrium exceed the sum by 1e4); the error
    # estimate, a norm of stage differences, to 1e-6
    np.testing.assert_allclose(loops[0], python[0], rtol=0, atol=1e-13 * np.abs(y0).max())
    terms = np.abs(reference.derivative_matrix).max() * np.abs(reference.tension(y0)).max()
    np.testing.assert_allclose(loops[1], python[1], rtol=0, atol=1e-13 * terms)
    assert loops[2] == pytest.approx(python[2], rel=1e-6)
    fast = make_stepper("dopri5", compiled, y0, rtol=1e-9, atol=1e-11)
    slow = make_stepper("dopri5", reference, y0, rtol=1e-9, atol=1e-11)
    assert fast.kernel is not None and slow.kernel is None
    np.testing.assert_allclose(fast.advance_to(0.5), slow.advance_to(0.5), rtol=0, atol=1e-9 * np.abs(y0).max())
    assert abs(fast.nsteps - slow.nsteps) <= 0.02 * slow.nsteps


def test_a_numba_that_cannot_compile_leaves_numpy_in_charge(monkeypatch):
    """Another numba version may fail to compile a kernel: the model and the steppers warn once and
    go on with the numpy path, with the same results."""
    from numba.core.errors import TypingError

    from tether_sim.core.steppers import dormand_prince, runge_kutta4

    def fails(*args):
        raise TypingError("cannot type this")

    compiled, reference = pair(Discretization(12), damping_kg_s=0.0)
    # taut (a larger disturbance slackens nodes, whose kinks make dopri5's step choice round-off sensitive)
    y0 = random_states(reference, count=1, scale=1e-5)[0]
    monkeypatch.setattr(runge_kutta4, "_rk4_steps_compiled", fails)
    monkeypatch.setattr(dormand_prince, "_steps_compiled", fails)
    for name in ("rk4", "dopri5"):
        stepper = (
            make_stepper(name, compiled, y0, step_size=1e-3, guarded=False)
            if name == "rk4"
            else make_stepper(name, compiled, y0, guarded=False)
        )
        with pytest.warns(RuntimeWarning, match="numba could not compile it"):
            state = stepper.advance_to(0.05)
        assert stepper.kernel is None
        expected = (
            make_stepper(name, reference, y0, step_size=1e-3, guarded=False)
            if name == "rk4"
            else make_stepper(name, reference, y0, guarded=False)
        )
        np.testing.assert_allclose(state, expected.advance_to(0.05), rtol=0, atol=1e-9)
    monkeypatch.setattr(kernels, "tether_rhs", fails)
    with pytest.warns(RuntimeWarning, match="right-hand side: numba could not compile it"):
        assert TetherModel(backend="auto").compiled_rhs is None


@pytest.mark.parametrize(("reading", "discretization"), [
    ("paper", Discretization(12)), ("paper", Discretization(40, 3, "uniform")), ("consistent", Discretization(14)),
])  # fmt: skip
def test_planar_model_equals_numpy(reading, discretization):
    """The kernel's planar layout (x, y, u, v) against numpy, as the 3-D one above."""
    compiled, reference = pair(discretization, reading, planar=True)
    assert compiled.compiled_rhs is not None and compiled.state_size == 4 * compiled.moving_nodes
    for state in random_states(reference):
        expected = reference.rhs(0.0, state)
        np.testing.assert_allclose(compiled.rhs(0.0, state), expected, rtol=0, atol=1e-13 * np.abs(expected).max())
