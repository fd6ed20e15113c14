"""The stepper contract and the order and stability of each method."""

import numpy as np
import pytest
import scipy.linalg

from tether_sim.core import Discretization, IntegrationError, ModelOptions, Perturbation, TetherModel, make_stepper
from tether_sim.core.steppers import DormandPrince45, RationalRungeKutta, RungeKutta4, ScipyStepper, stable_step

from ..helpers import model, spectrum


def pendulum(t, y):
    return np.array([y[1], -np.sin(y[0])])


def exact_pendulum(t_end):
    return ScipyStepper("dop853", pendulum, 0.0, np.array([1.0, 0.0]), rtol=1e-13, atol=1e-14).advance_to(t_end)


@pytest.mark.parametrize(("method", "order"), [(RationalRungeKutta, 2), (RungeKutta4, 4)])
def test_observed_order_on_a_nonlinear_system(method, order, report):
    reference = exact_pendulum(2.0)
    errors = [
        np.linalg.norm(method(pendulum, 0.0, np.array([1.0, 0.0]), h).advance_to(2.0) - reference)
        for h in (0.04, 0.02, 0.01)
    ]
    observed = np.log2(np.array(errors[:-1]) / errors[1:])
    report(f"{method.name}: errors " + ", ".join(f"{e:.2e}" for e in errors) + f", orders {np.round(observed, 3)}")
    assert np.all(np.abs(observed - order) < 0.15)


def test_rational_rk_is_the_pade_approximant_on_a_linear_scalar():
    for z in (-0.3, 0.7, -50.0):
        step = RationalRungeKutta(lambda t, y, z=z: z * y, 0.0, np.array([1.0]), 1.0)
        step.step()
        assert step.y[0] == pytest.approx((1 + z / 2) / (1 - z / 2), rel=1e-13)


def test_rational_rk_stays_put_at_a_fixed_point():
    step = RationalRungeKutta(lambda t, y: np.zeros_like(y), 0.0, np.array([1.0, 2.0]), 0.1)
    np.testing.assert_array_equal(step.advance_to(1.0), [1.0, 2.0])


def test_advance_to_lands_exactly_and_never_goes_back():
    step = RungeKutta4(pendulum, 0.0, np.array([1.0, 0.0]), 0.03)
    step.advance_to(0.1)
    assert step.t == 0.1
    y = step.advance_to(0.25)
    assert step.t == 0.25
    np.testing.assert_allclose(y, exact_pendulum(0.25), atol=1e-7)
    with pytest.raises(ValueError, match="before"):
        step.advance_to(0.2)


def test_step_stops_on_its_limit_for_fixed_step_methods():
    step = RungeKutta4(pendulum, 0.0, np.array([1.0, 0.0]), 0.03)
    step.step(0.05)
    assert step.t == pytest.approx(0.03)
    step.step(0.05)
    assert step.t == 0.05 and step.output_time == 0.0  # stepping moves the solver, not the output
    np.testing.assert_allclose(step.advance_to(0.05), exact_pendulum(0.05), atol=1e-8)
    with pytest.raises(ValueError, match="t_limit"):
        step.step(0.05)


def test_scipy_stepper_interpolates_inside_its_last_step():
    step = ScipyStepper("dop853", pendulum, 0.0, np.array([1.0, 0.0]), rtol=1e-12, atol=1e-13)
    step.step()
    inside = step.t / 2
    np.testing.assert_allclose(step.advance_to(inside), exact_pendulum(inside), atol=1e-10)
    assert step.t > inside


@pytest.mark.parametrize(
    ("integrator", "tolerance"),
    # the rational RK is of second order: at its default step it is the least accurate
    [("rational_rk", 1e-5), ("rk4", 1e-6), ("dopri5", 1e-6), ("radau", 1e-6), ("bdf", 1e-6), ("rk45", 1e-6)],
)
def test_every_integrator_follows_the_tether(integrator, tolerance, report):
    m = model()
    eq = spectrum(m)[1]
    y0 = Perturbation(tip_velocity_m_s=(0.0, 0.1)).apply(m, eq.state)
    reference = make_stepper("dop853", m, y0, rtol=1e-12, atol=1e-13).advance_to(0.5)
    stepper = make_stepper(integrator, m, y0)
    error = np.max(np.abs(stepper.advance_to(0.5) - reference)[: 2 * m.moving_nodes])
    report(f"{integrator}: max position error after 0.5/omega {error:.2e} l0, {stepper.nfev} rhs evaluations")
    assert error < tolerance


def test_blow_up_is_detected_and_stops_the_stepper():
    m = model()
    eq = spectrum(m)[1]
    y0 = Perturbation(tip_velocity_m_s=(0.0, 0.1)).apply(m, eq.state)
    stepper = make_stepper("rk4", m, y0, step_size=20 * stable_step(m, y0), guarded=False)
    with pytest.raises(IntegrationError, match="non-finite"):
        stepper.advance_to(5.0)
    assert stepper.status == "failed"
    with pytest.raises(IntegrationError):
        stepper.step()


def test_rejects_bad_arguments():
    m = model()
    with pytest.raises(ValueError, match="unknown"):
        make_stepper("euler", m, np.zeros(m.state_size))
    with pytest.raises(ValueError, match="step_size"):
        RungeKutta4(pendulum, 0.0, np.array([1.0, 0.0]), 0.0)
    with pytest.raises(ValueError, match="finite"):
        RungeKutta4(pendulum, 0.0, np.array([np.nan, 0.0]), 0.1)


def test_dopri5_error_follows_its_tolerance(report):
    """The local error per unit step is held at rtol: the global error on the pendulum falls with
    the tolerance like rtol (within a factor of 10 of it here), at the cost of ~rtol^(-1/5) steps."""
    reference = exact_pendulum(10.0)
    rows = []
    for rtol in (1e-6, 1e-8, 1e-10):
        stepper = DormandPrince45(pendulum, 0.0, np.array([1.0, 0.0]), rtol=rtol, atol=rtol)
        error = np.linalg.norm(stepper.advance_to(10.0) - reference)
        rows.append((rtol, error, stepper.nsteps))
        assert error < 10 * rtol * 10.0
    report(
        "dopri5 on the pendulum over t = 10: "
        + ", ".join(f"rtol {r:g}: error {e:.1e} in {n} steps" for r, e, n in rows)
    )
    ratios = [rows[i + 1][2] / rows[i][2] for i in range(2)]
    assert all(100**0.2 * 0.7 < r < 100**0.2 * 1.5 for r in ratios)  # steps ~ rtol^(-1/5)


def test_dopri5_follows_scipys_rk45_with_fewer_rejections(report):
    """Same pair and tolerances: the same solution to within the tolerance, about as many accepted
    steps, and fewer rejected ones on the tether (stability-limited steps, where the stabilized
    control keeps the step size from oscillating)."""
    import scipy.integrate

    m = model(Discretization(30, 3, "uniform"))
    eq = spectrum(m)[1]
    y0 = Perturbation(tip_velocity_m_s=(0.0, 0.1)).apply(m, eq.state)
    ours = make_stepper("dopri5", m, y0, rtol=1e-8, atol=1e-10)
    theirs = scipy.integrate.solve_ivp(m.rhs, (0.0, 3.0), y0, method="RK45", rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(ours.advance_to(3.0), theirs.y[:, -1], rtol=0, atol=1e-7)
    accepted = theirs.t.size - 1
    rejected = (theirs.nfev - 2) // 6 - accepted  # 6 evaluations per attempt, 2 for the first step
    report(f"over t = 3 (N = 30, L = 3): dopri5 {ours.nsteps} steps, {ours.rejected} rejected; "
           f"scipy RK45 {accepted} steps, {rejected} rejected")  # fmt: skip
    assert abs(ours.nsteps - accepted) <= 0.1 * accepted
    assert ours.rejected < rejected


def test_dopri5_lands_on_targets_and_bounds_its_work():
    step = DormandPrince45(pendulum, 0.0, np.array([1.0, 0.0]), rtol=1e-9, atol=1e-9)
    for t in (0.013, 0.5, 0.5, 2.0):
        np.testing.assert_allclose(step.advance_to(t), exact_pendulum(t), atol=1e-8)
        assert step.t == t
    assert step.step_toward(100.0, 3) == 3 and step.t < 100.0
    with pytest.raises(ValueError, match="rtol"):
        DormandPrince45(pendulum, 0.0, np.array([1.0, 0.0]), rtol=0.0)


def test_dopri5_gives_up_on_a_singularity():
    """y' = y^2 from y = 1 blows up at t = 1: the step size collapses and the stepper says so."""
    step = DormandPrince45(lambda t, y: y * y, 0.0, np.array([1.0]), rtol=1e-8, atol=1e-8)
    with pytest.raises(IntegrationError, match=r"step size|non-finite"):
        step.advance_to(2.0)
    assert step.status == "failed" and abs(step.t - 1.0) < 1e-3


@pytest.mark.parametrize("drag", [False, True])
def test_rational_rk_stability_limit_on_the_linearized_tether(drag, report):
    """The limit behind RationalRungeKutta.stability_limit: on the linearization y' = J y of the
    80 km / 1000 kg case (N = 20; paper reading with drag, consistent without), one orbit from a tip
    kick against the matrix exponential, the method diverges or errs by order one at h rho = 0.28 and
    errs by under 2.5 % at h rho = 0.057, just inside the limit 0.06."""
    m = model(Discretization(20), reading="paper" if drag else "consistent", drag=drag)
    jac = m.jacobian(spectrum(m)[1].state)
    radius = float(np.max(np.abs(np.linalg.eigvals(jac))))
    y0 = np.zeros(m.state_size)
    y0[m.layout.tip("v")] = 1e-3
    exact = scipy.linalg.expm(2 * np.pi * jac) @ y0
    errors = {}
    for h_rho in (0.28, 0.057):
        stepper = RationalRungeKutta(lambda t, y: jac @ y, 0.0, y0, h_rho / radius)
        try:
            errors[h_rho] = float(np.linalg.norm(stepper.advance_to(2 * np.pi) - exact) / np.linalg.norm(exact))
        except IntegrationError:
            errors[h_rho] = np.inf
    report(
        f"rational_rk on the linearized tether ({'with' if drag else 'without'} drag), one orbit: relative "
        f"error {errors[0.28]:.3g} at h rho = 0.28, {errors[0.057]:.3g} at 0.057"
    )
    assert errors[0.28] > 0.5 and errors[0.057] < 0.025
    assert RationalRungeKutta.stability_limit == pytest.approx(0.06)


def test_rational_rk_estimates_its_error_and_refuses_what_it_cannot_meet():
    """The step-doubling estimate follows the true position error (against dopri5 at rtol 1e-11) within a
    factor 2 on the 80 km case (N = 20, planar): a 0.1 m/s kick stays at 3e-8 l0 over 2000 s and runs through;
    a 5 km displacement reaches 1e-5 l0, the method's contract, at about 1200 s and is refused with the
    estimate, where it used to exit 0 with the error growing on."""
    m = TetherModel(discretization=Discretization(20), options=ModelOptions(planar=True))
    eq = spectrum(m)[1]
    w = m.parameters.orbit_rate_rad_s
    positions = slice(0, m.layout.size // 2)
    for perturbation, refused in ((Perturbation(tip_velocity_m_s=(0.0, 0.1)), False),
                                  (Perturbation(tip_displacement_m=(0.0, 5000.0)), True)):  # fmt: skip
        y0 = perturbation.apply(m, eq.state)
        reference = make_stepper("dopri5", m, y0, rtol=1e-11, atol=1e-13, guarded=False)  # compiled
        stepper = make_stepper("rational_rk", m, y0, reference=eq.state)
        true = 0.0
        for t_s in (400.0, 800.0, 1200.0, 1600.0, 2000.0):
            try:
                y = stepper.advance_to(t_s * w)
            except IntegrationError as error:
                assert refused and "estimated position error" in str(error) and true > 5e-6
                break
            true = float(np.max(np.abs(y - reference.advance_to(t_s * w))[positions]))
            assert 0.5 * true < stepper.error_estimate < 2.0 * true
        else:
            assert not refused and stepper.error_estimate < 1e-7
