"""The Rosenbrock-W stepper (rosw3): its coefficients, its linear algebra, the compiled loop against numpy, and
its accuracy contract on deployments and a fixed-length run against DOP853."""

import math

import numpy as np
import pytest
import scipy.integrate

from tether_sim.core import (
    Discretization,
    IntegrationError,
    ModelOptions,
    Perturbation,
    ReelLaw,
    TetherModel,
    TetherParameters,
    make_stepper,
    solve_equilibrium,
)
from tether_sim.core.steppers import INTEGRATORS, RosenbrockW, rosenbrock_w

from ..helpers import model as fixed_model

ORBIT = 2.0 * math.pi


def deployment(nodes: int, planar: bool = True, backend: str = "auto") -> tuple[TetherModel, np.ndarray]:
    """The bench's deployment (1 -> 20 km exponentially in one orbit, L = 3 uniform, full aerodynamics) at N nodes."""
    parameters = TetherParameters(length_m=1000.0)
    grid = Discretization(nodes, 3, "uniform")
    options = ModelOptions(planar=planar)
    law = ReelLaw("exponential", exponential_per_s=math.log(20.0) / parameters.orbit_period_s)
    model = TetherModel(parameters, grid, options, reel=law, backend=backend)
    start = solve_equilibrium(TetherModel(parameters, grid, options)).state
    return model, model.reeled_start(start)


def dop853(model: TetherModel, y0: np.ndarray, end: float) -> np.ndarray:
    with np.errstate(invalid="ignore", over="ignore"):  # its rejected trial steps may overflow
        solution = scipy.integrate.solve_ivp(model.rhs, (0.0, end), y0, method="DOP853", rtol=1e-11, atol=1e-13)
    assert solution.success
    return solution.y[:, -1]


def tip(model: TetherModel, y: np.ndarray) -> np.ndarray:
    return np.array([y[model.layout.tip(c)] for c in model.layout.positions])


def test_coefficients_meet_the_order_conditions() -> None:
    """ROS34PW2 as transcribed: the four conditions of order 3 for b, the two of order 2 for b-hat (Hairer &
    Wanner IV.7, Table 7.1, beta = alpha + Gamma), and L-stability, R(z) -> 0 as z -> infinity."""
    r = rosenbrock_w
    beta = r.ALPHA + r.GAMMAS
    strict = beta - np.diag(np.diag(beta))
    beta_sums, alpha_sums, g = strict.sum(axis=1), r.ALPHA.sum(axis=1), r.GAMMA
    for weights, conditions in ((r.B, 4), (r.B_EMBEDDED, 2)):
        residuals = [weights.sum() - 1.0, weights @ beta_sums - (0.5 - g), weights @ alpha_sums**2 - 1.0 / 3.0,
                     weights @ (strict @ beta_sums) - (1.0 / 6.0 - g + g * g)][:conditions]  # fmt: skip
        np.testing.assert_allclose(residuals, 0.0, atol=1e-15)
    assert abs(r.B_EMBEDDED @ alpha_sums**2 - 1.0 / 3.0) > 1e-3  # the embedded solution is of order 2 only
    z = -1e8
    stability = 1.0 + z * r.B @ np.linalg.solve(np.eye(4) - z * beta, np.ones(4))
    assert abs(stability) < 1e-7


def pendulum(y: np.ndarray) -> np.ndarray:
    return np.array([y[1], -np.sin(y[0])])


def test_order_three_with_a_wrong_jacobian(report) -> None:
    """A W-method keeps its order with any matrix in W: fixed steps of the numpy attempt on the pendulum with
    the Jacobian at the start, halved, converge at order 3 (the property that lets the stepper keep W)."""
    reference = scipy.integrate.solve_ivp(lambda t, y: pendulum(y), (0, 2), [1.0, 0.0], method="DOP853",
                                          rtol=1e-13, atol=1e-14).y[:, -1]  # fmt: skip
    wrong = 0.5 * np.array([[0.0, 1.0], [-np.cos(1.0), 0.0]])
    errors = []
    for steps in (40, 80, 160):
        h, y = 2.0 / steps, np.array([1.0, 0.0])
        lu, piv = np.zeros((2, 2)), np.zeros(2, dtype=np.int64)
        rosenbrock_w._factor_dense(wrong, h * rosenbrock_w.GAMMA, lu, piv, None, 2, 1, 1)
        for _ in range(steps):
            y, _ = rosenbrock_w._attempt_numpy(pendulum, y, pendulum(y), h, lu, piv, None, np.arange(2), 2, 1, 1,
                                               1e-6, 1e-6)  # fmt: skip
        errors.append(np.abs(y - reference).max())
    orders = np.log2(np.array(errors[:-1]) / errors[1:])
    report(f"rosw3, fixed steps with J/2 frozen: errors {', '.join(f'{e:.2e}' for e in errors)}, orders {orders}")
    assert np.all(np.abs(orders - 3.0) < 0.2)


@pytest.mark.parametrize("planar", [True, False])
def test_banded_bordered_solve_equals_the_dense_one(planar: bool) -> None:
    """The banded LU of the tether block and the reel's border through its Schur complement solve W x = b to the
    backward error of a dense LU (a residual of 1e-14 |W| |x|; the solutions themselves differ by cond(W) times
    the float resolution), W from the model's Jacobian at a reeled state (N = 20, sparse), large and small h."""
    model, y0 = deployment(20, planar)
    stepper = make_stepper("rosw3", model, y0, guarded=False)
    jac = model.jacobian(y0)[np.ix_(stepper.ordering, stepper.ordering)]
    rng = np.random.default_rng(1)
    n = y0.size
    for h in (1e-4, 0.3):
        lu, piv = np.zeros((n, n)), np.zeros(n, dtype=np.int64)
        packed = np.zeros_like(stepper._packed)
        size, kl, ku = stepper._size, stepper._kl, stepper._ku
        assert size == n - 2 and kl < n // 4 and ku < n // 4  # banded in the interleaved order
        assert rosenbrock_w._factor(jac, h * rosenbrock_w.GAMMA, lu, piv, packed, size, kl, ku)
        b = rng.standard_normal(n)
        w = np.eye(n) - h * rosenbrock_w.GAMMA * jac
        x = rosenbrock_w._solve(lu, piv, packed, size, kl, ku, b.copy())
        scale = np.abs(w).sum(axis=1).max() * np.abs(x).max()
        assert np.abs(w @ x - b).max() < 1e-14 * scale
        np.testing.assert_allclose(x, np.linalg.solve(w, b), rtol=0, atol=1e-6 * np.abs(x).max())


def test_compiled_attempt_equals_the_numpy_step() -> None:
    """One attempted step on a reeled state from the same Jacobian: the compiled attempt (kernel, banded LU with the
    border) against the numpy one (numpy's right-hand side, scipy's dense LU): the new state and the error norm."""
    compiled, y0 = deployment(20)
    reference, _ = deployment(20, backend="numpy")
    stepper = make_stepper("rosw3", compiled, y0, guarded=False)
    y = make_stepper("dopri5", compiled, y0, guarded=False).advance_to(0.05)
    order, size, kl, ku = stepper.ordering, stepper._size, stepper._kl, stepper._ku
    jac = reference.jacobian(y)[np.ix_(order, order)]
    n, h = y.size, 2e-3
    banded = (np.zeros((n, n)), np.zeros(n, dtype=np.int64), np.zeros_like(stepper._packed))
    dense = (np.zeros((n, n)), np.zeros(n, dtype=np.int64), None)
    assert rosenbrock_w._factor(jac, h * rosenbrock_w.GAMMA, *banded, size, kl, ku)
    assert rosenbrock_w._factor_dense(jac, h * rosenbrock_w.GAMMA, *dense, size, kl, ku)
    f = reference.rhs(0.0, y)
    fast = rosenbrock_w._attempt(compiled.compiled_rhs.data, y, f, h, *banded, order, size, kl, ku, 1e-6, 1e-9)
    slow = rosenbrock_w._attempt_numpy(lambda s: reference.rhs(0.0, s), y, f, h, *dense, order, size, kl, ku,
                                       1e-6, 1e-9)  # fmt: skip
    np.testing.assert_allclose(fast[0], slow[0], rtol=0, atol=1e-12 * np.abs(y).max())
    assert fast[1] == pytest.approx(slow[1], rel=1e-6) and fast[1] > 0.0


def test_compiled_loop_follows_numpy(report) -> None:
    """The compiled loop (banded LU, compiled kernel) against the numpy loop (scipy's dense LU, numpy's right-hand
    side) over a tenth of the N = 12 deployment: the same steps to 2 % (1.1 % measured), tip and length to 1e-8 l0
    (1.3e-9 measured)."""
    compiled, y0 = deployment(12)
    reference, _ = deployment(12, backend="numpy")
    fast = make_stepper("rosw3", compiled, y0, rtol=1e-6, atol=1e-9)
    slow = make_stepper("rosw3", reference, y0, rtol=1e-6, atol=1e-9)
    assert fast.kernel is not None and slow.kernel is None
    a, b = fast.advance_to(0.1 * ORBIT), slow.advance_to(0.1 * ORBIT)
    report(f"rosw3 compiled {fast.nsteps} steps, numpy {slow.nsteps}; tip difference "
           f"{np.abs(tip(compiled, a) - tip(reference, b)).max():.2e} l0")  # fmt: skip
    assert abs(fast.nsteps - slow.nsteps) <= 0.02 * slow.nsteps
    np.testing.assert_allclose(tip(compiled, a), tip(reference, b), rtol=0, atol=1e-8)
    assert a[-2] == pytest.approx(b[-2], abs=1e-8)


@pytest.mark.parametrize(("planar", "rtol", "tolerance"), [(True, 1e-6, 1e-6), (True, 1e-8, 1e-8), (False, 1e-6, 1e-6)])
def test_deployment_against_dop853(planar: bool, rtol: float, tolerance: float, report) -> None:
    """The accuracy contract on a tenth of the N = 12 deployment: tip and length against DOP853 at rtol 1e-11."""
    model, y0 = deployment(12, planar)
    end = 0.1 * ORBIT
    stepper = make_stepper("rosw3", model, y0, rtol=rtol, atol=1e-3 * rtol)
    y, exact = stepper.advance_to(end), dop853(model, y0, end)
    tip_error, length_error = np.abs(tip(model, y) - tip(model, exact)).max(), abs(y[-2] - exact[-2])
    report(f"rosw3 deployment N = 12, {'planar' if planar else '3-D'}, rtol {rtol:g}: {stepper.nsteps} steps, "
           f"{stepper.njev} Jacobians, tip error {tip_error:.2e} l0, length error {length_error:.2e} l0")  # fmt: skip
    assert stepper.t >= end and exact[-2] > 1.3  # the tether paid out
    assert tip_error < tolerance and length_error < tolerance


def test_the_bench_deployment_against_dopri5(report) -> None:
    """The accuracy contract on the bench's run: one orbit of the N = 40 deployment at rtol 1e-4, atol 1e-7,
    tip and length within 5e-4 l0 of dopri5 at rtol 1e-11."""
    model, y0 = deployment(40)
    stepper = make_stepper("rosw3", model, y0, rtol=1e-4, atol=1e-7)
    y = stepper.advance_to(ORBIT)
    exact = make_stepper("dopri5", model, y0, rtol=1e-11, atol=1e-13).advance_to(ORBIT)
    tip_error, length_error = np.abs(tip(model, y) - tip(model, exact)).max(), abs(y[-2] - exact[-2])
    report(
        f"rosw3 deployment 1 -> 20 km, N = 40, rtol 1e-4: {stepper.nsteps} steps, {stepper.njev} Jacobians, "
        f"{stepper.nlu} factorizations; tip error {tip_error:.2e} l0, length error {length_error:.2e} l0"
    )
    assert exact[-2] == pytest.approx(20.0, rel=1e-4)
    assert tip_error < 5e-4 and length_error < 5e-4


@pytest.mark.parametrize(("rtol", "tolerance"), [(1e-6, 1e-6), (1e-8, 1e-8)])
def test_fixed_length_orbit_against_dop853(rtol: float, tolerance: float, report) -> None:
    """One orbit of the 80 km case (N = 12, L = 3 uniform, full aerodynamics, tip kick 0.1 m/s) against DOP853."""
    model = fixed_model(Discretization(12, 3, "uniform"))
    y0 = Perturbation(tip_velocity_m_s=(0.0, 0.1)).apply(model, solve_equilibrium(model).state)
    stepper = make_stepper("rosw3", model, y0, rtol=rtol, atol=1e-3 * rtol)
    y, exact = stepper.advance_to(ORBIT), dop853(model, y0, ORBIT)
    error = np.abs(tip(model, y) - tip(model, exact)).max()
    report(f"rosw3 80 km orbit, rtol {rtol:g}: {stepper.nsteps} steps, {stepper.rejected} rejected, "
           f"{stepper.njev} Jacobians, {stepper.nlu} factorizations; tip error {error:.2e} l0")  # fmt: skip
    assert error < tolerance


def test_named_built_and_guarded() -> None:
    model, y0 = deployment(8)
    assert "rosw3" in INTEGRATORS
    stepper = make_stepper("rosw3", model, y0)
    assert isinstance(stepper, RosenbrockW) and stepper.guards
    stepper.advance_to(0.01)
    assert stepper.t == 0.01 and stepper.nsteps > 0 and stepper.njev >= 1 and stepper.nlu >= 1


def test_gives_up_on_a_singularity() -> None:
    """y' = y^2 from y = 1 blows up at t = 1: the stepper fails with a reason rather than step through."""
    stepper = RosenbrockW(lambda t, y: y * y, 0.0, np.array([1.0]), rtol=1e-8, atol=1e-10)
    with pytest.raises(IntegrationError, match="rosw3"):
        stepper.advance_to(2.0)
    assert stepper.status == "failed" and stepper.t < 1.0 + 1e-6 and stepper.y[0] > 1e6


def test_rejects_bad_arguments() -> None:
    with pytest.raises(ValueError, match="rtol"):
        RosenbrockW(lambda t, y: -y, 0.0, np.ones(2), rtol=0.0)
    with pytest.raises(ValueError, match="ordering"):
        RosenbrockW(lambda t, y: -y, 0.0, np.ones(2), ordering=np.array([0, 0]))
