"""Retrieval of a massive tether: the outflow boundary at the Shuttle (the transport's upwind operator), whose
collocated form grew with N, converges in N, balances its energy and follows the rigid-rod Hill equation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import cumulative_trapezoid, solve_ivp

from tether_sim.core import (
    Discretization,
    ModelOptions,
    ReelLaw,
    TetherModel,
    TetherParameters,
    make_stepper,
    solve_equilibrium,
)
from tether_sim.core.quadrature import forward_derivative_matrix, node_positions
from tether_sim.core.steppers.selection import auto_options, choose_integrator

FREE = {"tether_aerodynamics": False, "subsatellite_aerodynamics": False, "damping": False}
#: 20 km / 1000 kg hauled in at 1 m/s for 8000 s (to 12 km), the subsatellite starting at rest.
CASE = TetherParameters(length_m=20e3, subsatellite_mass_kg=1000.0)
RETRIEVAL = ReelLaw("rate", rate_m_s=-1.0)
DURATION_S = 8000.0


def reeled(nodes: int, stencil: int | None = None, law: ReelLaw = RETRIEVAL, parameters: TetherParameters = CASE):
    options = ModelOptions(planar=True, **FREE)
    grid = Discretization(nodes, stencil)
    fixed = TetherModel(parameters, grid, options)
    model = TetherModel(parameters, grid, options, reel=law)
    return model, model.reeled_start(solve_equilibrium(fixed).state)


@pytest.mark.parametrize("nodes", [4, 9, 30])
def test_the_forward_operator_is_exact_on_its_polynomials_and_never_looks_back(nodes):
    s0 = node_positions(nodes, "chebyshev")
    for width in (2, 3):
        d = forward_derivative_matrix(s0, width)
        for degree in range(width):
            np.testing.assert_allclose(d @ s0**degree, degree * s0 ** max(degree - 1, 0), atol=1e-9 * nodes**2)
        assert not np.any(np.tril(d, -1)[: nodes - width + 1])  # row i uses nodes i and after it only


@pytest.mark.parametrize(("nodes", "stencil"), [(12, None), (20, None), (40, None), (60, None), (40, 3), (40, 5)])
def test_the_frozen_retrieval_spectrum_does_not_grow_with_n(nodes, stencil):
    """The linearization of the reeled model at the start of the retrieval (frozen at l = 20 km, l-dot = -1 m/s):
    with the collocation's own d/d eta at the outflow boundary its largest real part grew with N (1.9 omega at
    N = 20, 8.4 at N = 40); with the upwind outflow operator it is 0.018-0.021 omega at every N, about
    |l-dot| / (2 l) = 0.021 omega, the frozen growth of the waves of a shortening string."""
    model, start = reeled(nodes, stencil)
    values = np.linalg.eigvals(model.jacobian(start)[:-2, :-2])
    rate = abs(RETRIEVAL.rate_m_s) / (CASE.length_m * CASE.orbit_rate_rad_s)
    assert np.max(values.real) <= 0.6 * rate


def rigid_rod_pitch(parameters: TetherParameters, length_of, rate_of, times: np.ndarray, massive: bool = True):
    """The pitch (rad) at `times` of a rigid rod reeled at the origin, of length length_of(t) and rate
    rate_of(t) (m, m/s), the tip mass on it: phi'' = -2 (l-dot / l)(phi' + w)(1 + mu/2)/(1 + mu/3)
    - 3 w^2 sin phi cos phi, mu = m l / M (0: massless, Hill's pendulum), from rest on the local vertical
    (the reeled material carries no angular momentum out); scipy, independently of the model."""
    w = parameters.orbit_rate_rad_s
    ratio = parameters.linear_density_kg_m / parameters.subsatellite_mass_kg if massive else 0.0

    def rhs(t: float, z: list[float]) -> list[float]:
        length, rate = length_of(t), rate_of(t)
        mu = ratio * length
        coriolis = -2.0 * rate / length * (z[1] + w) * (1 + mu / 2) / (1 + mu / 3)
        return [z[1], coriolis - 3.0 * w * w * math.sin(z[0]) * math.cos(z[0])]

    return solve_ivp(rhs, (0.0, times[-1]), [0.0, 0.0], t_eval=times, rtol=1e-10, atol=1e-13).y[0]


def test_massive_retrieval_converges_in_n_and_follows_the_rigid_rod(report):
    """20 -> 12 km at 1 m/s.  With the integrator and tolerances `auto` takes (rosw3, rtol 1e-4, atol 1e-6): the
    final pitch and the Shuttle's tension at N = 12, 20, 40, 60 agree to 6.5e-5 deg and 1.4e-2 N (3e-4 of it,
    the integrator's tolerance); at rtol 1e-7 N = 12 and 20 agree to 3e-4 N and 5e-6 deg (the spatial error,
    spectral in N).  The pitch is the rigid massive rod's to 0.09 deg (1.8 %: the tether's 0.25 % stretch and
    its bow under the Coriolis load, which the rod has not) and 0.18 deg above Hill's massless pendulum: the
    tether mass (mu = m l / M = 0.115 to 0.069) adds mu/6 to the Coriolis torque.  Before the outflow
    operator, the run failed at 910 s at N = 40."""
    finals, tight = {}, {}
    for nodes in (12, 20, 40, 60):
        model, start = reeled(nodes)
        name = choose_integrator(model, start)
        assert name == "rosw3"
        settings = [("auto", auto_options(name))]
        if nodes <= 20:
            settings.append(("tight", {"rtol": 1e-7, "atol": 1e-10}))
        for kind, options in settings:
            stepper = make_stepper(name, model, start, reference=start, **options)
            end = stepper.advance_to(DURATION_S * CASE.orbit_rate_rad_s)
            assert model.unstretched_length(end) * CASE.length_m == pytest.approx(12e3, rel=1e-9)
            assert np.min(model.tension(end)) > 0
            pitch = math.degrees(math.atan2(end[model.layout.tip("y")], end[model.layout.tip("x")]))
            (finals if kind == "auto" else tight)[nodes] = (pitch, float(model.tension(end)[0]) * CASE.tension_scale_n)
    pitches = np.array([f[0] for f in finals.values()])
    tensions = np.array([f[1] for f in finals.values()])
    rate = RETRIEVAL.rate_m_s
    rod, hill = (math.degrees(rigid_rod_pitch(CASE, lambda t: CASE.length_m + rate * t, lambda t: rate,
                                              np.array([0.0, DURATION_S]), massive)[-1])
                 for massive in (True, False))  # fmt: skip
    report(f"N = 12, 20, 40, 60: pitch {', '.join(f'{p:.6f}' for p in pitches)} deg (rigid rod {rod:.4f}, Hill "
           f"{hill:.4f}); Shuttle tension {', '.join(f'{t:.5f}' for t in tensions)} N; at rtol 1e-7, N = 12 and 20: "
           f"{tight[12][1]:.6f} and {tight[20][1]:.6f} N")  # fmt: skip
    assert np.ptp(pitches) < 2e-4 and np.ptp(tensions) < 0.05
    assert abs(tight[12][1] - tight[20][1]) < 2e-3 and abs(tight[12][0] - tight[20][0]) < 1e-4
    assert abs(pitches[-1] - rod) < 0.12 and pitches[-1] - hill > 0.1
    hanging = 3 * CASE.orbit_rate_rad_s**2 * (1000.0 * 12e3 + CASE.linear_density_kg_m * 12e3**2 / 2)
    assert tensions[-1] == pytest.approx(hanging, rel=0.05)  # the straight hanging tether at 12 km: 3.3 % above


@pytest.mark.parametrize(("nodes", "bound"), [(5, 2e-3), (12, 2e-3)])
def test_retrieval_balances_its_energy(nodes, bound):
    """Without drag and damping, H(t) - H(0) is the work of `reel_power` while hauling in as while paying out
    (tests/tether_sim/core/test_reel.py): to O(eps) in the paper's reading, the bound of the deployment."""
    parameters = TetherParameters(length_m=5000.0, youngs_modulus_pa=7e9)
    model, start = reeled(nodes, law=ReelLaw("rate", rate_m_s=-3.0), parameters=parameters)
    # unguarded: the start's bounce stretches this soft tether (E a tenth of Kevlar's) past the break bound
    stepper = make_stepper("dopri5", model, start, rtol=1e-9, atol=1e-11, guarded=False)
    times = np.linspace(0.0, 1.5, 151)
    states = [stepper.advance_to(t) for t in times]
    energy = np.array([model.jacobi_integral(s) for s in states])
    work = cumulative_trapezoid([model.reel_power(s) for s in states], times, initial=0.0)
    assert work[-1] > 10.0  # hauling in against the tension: the reel gives energy
    assert np.max(np.abs(energy - energy[0] - work)) / abs(work[-1]) < bound


def test_a_reel_in_beyond_the_hill_limit_tumbles_the_subsatellite_as_the_rigid_rod_does():
    """10 km toward 1 km at up to 10 m/s (the profile law ramped at 0.01 m/s^2, the deployer's default): from
    about 7 km |l-dot| / l exceeds 3 omega / 4, where Hill's equation has no quasi-steady pitch, and the
    subsatellite goes over the top.  The model (N = 12, no drag, from rest) follows the rigid massive rod's
    equation, fed the model's own l(t), through it: 0.03 deg at 1000 s (25 deg), 0.3 deg at 1600 s (116 deg),
    5 deg after a full turn (2000 s, 300 deg) as the tension rises tenfold, never a numerical failure."""
    from tether_sim.config import RunConfig

    config = RunConfig().with_values({"length_m": 10e3, "nodes": 12, "planar": True, **FREE,
                                      "tip_velocity_m_s": [0.0, 0.0]})  # fmt: skip
    fixed = TetherModel(*config.model_key)
    law = ReelLaw("to", target_length_m=1000.0, rate_m_s=10.0, acceleration_m_s2=config.max_reel_acceleration_m_s2)
    model = TetherModel(*config.model_key, reel=law)
    equilibrium = solve_equilibrium(fixed).state
    stepper = make_stepper("rosw3", model, model.reeled_start(equilibrium), rtol=1e-6, atol=1e-9, reference=equilibrium)
    p, w = model.parameters, model.parameters.orbit_rate_rad_s
    times = np.arange(0.0, 2001.0, 10.0)
    samples = [stepper.advance_to(t * w) for t in times]
    length = np.array([s[-2] for s in samples]) * p.length_m
    rate = np.array([s[-1] for s in samples]) * w * p.length_m
    pitch = np.unwrap([math.atan2(s[model.layout.tip("y")], s[model.layout.tip("x")]) for s in samples])
    reference = rigid_rod_pitch(p, lambda t: np.interp(t, times, length), lambda t: np.interp(t, times, rate), times)
    error = np.degrees(np.abs(pitch - reference))
    assert np.any(np.abs(rate) / length > 0.75 * w) and np.degrees(pitch[-1]) > 270.0
    assert error[times <= 1000.0].max() < 0.1 and error[times <= 1600.0].max() < 1.0 and error.max() < 8.0
    tension = [float(np.max(model.tension(s))) * p.tension_scale_n for s in samples]
    assert min(tension) > 0 and tension[-1] > 5 * tension[0]


def test_a_fixed_step_follows_the_spectrum_as_the_tether_shortens():
    """rk4 hauling in 10 km at 5 m/s for 1000 s (to 5 km): the spectral radius grows as the tether shortens, and
    the step chosen for the start would pass rk4's stability limit at about 1030 s, where the run used to be
    refused; the guard brings the step back to rk4's default as rho grows, and the run follows dopri5's."""
    parameters = TetherParameters(length_m=10e3, subsatellite_mass_kg=1000.0)
    model, start = reeled(12, law=ReelLaw("rate", rate_m_s=-5.0), parameters=parameters)
    rk4 = make_stepper("rk4", model, start, reference=start)
    first = rk4.step_size
    reference = make_stepper("dopri5", model, start, rtol=1e-10, atol=1e-12)
    w = parameters.orbit_rate_rad_s
    for t_s in np.arange(100.0, 1001.0, 100.0):
        y, exact = rk4.advance_to(t_s * w), reference.advance_to(t_s * w)
        assert np.max(np.abs(y[:-2] - exact[:-2])) < 1e-6, t_s  # l0, l0 omega
    assert model.unstretched_length(y) * 10e3 == pytest.approx(5000.0, rel=1e-9)
    assert rk4.step_size < 0.7 * first
