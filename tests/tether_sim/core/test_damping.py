"""Tether damping: the Kelvin-Voigt form dissipates by construction, the paper's c s-dot does not.

Kelvin-Voigt, tau = EA eps + c l0 eps-dot: in the consistent reading's weak form its force is
-dR/d(q-dot) of the discrete Rayleigh function R = sum_k w_k Pi_d eps-dot_k^2 / 2, so without drag
the Jacobi integral falls at exactly 2R and the damping block of the linearization is negative
semi-definite in the mass inner product; every eigenvalue then has Re <= 0.
"""

import numpy as np
import pytest

from tether_analysis.core import analyse
from tether_sim.core import Discretization, ModelOptions, Perturbation, TetherModel, TetherParameters, make_stepper

from .helpers import spectrum

NO_DRAG = {"tether_aerodynamics": False, "subsatellite_aerodynamics": False}
#: Real parts count as zero below this fraction of the spectral radius (round-off of a non-symmetric
#: eigenproblem of that norm; the measured values are reported).
ROUND_OFF = 1e-13


def damped(discretization, reading="paper", damping_model="kelvin_voigt", c=2.0, **options):
    return TetherModel(
        TetherParameters(damping_kg_s=c),
        discretization,
        ModelOptions(reading=reading, damping_model=damping_model, **{**NO_DRAG, **options}),
    )


def eigenvalues(m):
    eq = spectrum(m)[1]
    return np.linalg.eigvals(m.jacobian(eq.state)), eq


GRIDS = [
    (Discretization(20), "paper"),
    (Discretization(40), "paper"),
    (Discretization(80), "paper"),
    (Discretization(20), "consistent"),
    (Discretization(40), "consistent"),
    (Discretization(80), "consistent"),
    (Discretization(40, 3, "chebyshev"), "paper"),
    (Discretization(40, 5, "chebyshev"), "paper"),
    (Discretization(40, 3, "uniform"), "paper"),
]


@pytest.mark.parametrize(("discretization", "reading"), GRIDS, ids=lambda v: str(v))
def test_kelvin_voigt_spectrum_never_grows(discretization, reading, report):
    """Drag off, c = 2 kg/s: every eigenvalue, resolved or not, has Re <= 0 to round-off."""
    ev, _ = eigenvalues(damped(discretization, reading))
    radius = np.max(np.abs(ev))
    report(f"{reading} {discretization}: max Re = {ev.real.max():+.2e} (radius {radius:.2e})")
    assert ev.real.max() <= ROUND_OFF * radius


def test_kelvin_voigt_adds_no_growth_where_the_grid_already_has_some(report):
    """Uniform nodes with L = 5: a spurious mode grows without damping (one-sided end stencils);
    Kelvin-Voigt damping lowers it rather than adding any."""
    grid = Discretization(40, 5, "uniform")
    undamped = eigenvalues(damped(grid, c=0.0))[0].real.max()
    kv = eigenvalues(damped(grid))[0].real.max()
    report(f"uniform N = 40, L = 5: max Re undamped {undamped:+.3e}, Kelvin-Voigt {kv:+.3e} (units omega)")
    assert undamped > 0 and kv < undamped


@pytest.mark.parametrize("reading", ["paper", "consistent"])
def test_the_paper_damping_makes_the_top_of_the_spectrum_grow(reading, report):
    """The contrast: c s-dot, collocated or in weak form, has growing unresolved modes at N = 20."""
    ev, _ = eigenvalues(damped(Discretization(20), reading, "paper"))
    report(f"{reading}, c s-dot: max Re = {ev.real.max():+.2e} omega")
    assert ev.real.max() > 1.0


def test_weak_form_damping_matrix_is_negative_semidefinite(report):
    """Consistent reading: M (C - G), C the velocity block of the Jacobian at rest, G its undamped
    (Coriolis) part and M the node masses, is -D^T W Pi_d (n n^T) D: symmetric, negative semi-definite."""
    grid = Discretization(20)
    m, undamped = damped(grid, "consistent"), damped(grid, "consistent", c=0.0)
    eq = spectrum(m)[1]
    k = m.layout.velocity_slice
    block = m.jacobian(eq.state)[k, k] - undamped.jacobian(eq.state)[k, k]
    md = np.tile(m.node_masses, m.layout.dimensions)[:, None] * block
    scale = np.max(np.abs(md))
    asymmetry = np.max(np.abs(md - md.T)) / scale
    top = np.linalg.eigvalsh(0.5 * (md + md.T)).max() / scale
    report(f"|MD - (MD)^T| / |MD| = {asymmetry:.1e}, largest eigenvalue of MD / |MD| = {top:+.1e}")
    assert asymmetry <= 1e-13 and top <= 1e-13


def test_jacobi_integral_falls_by_the_dissipated_energy(report):
    """Consistent reading, drag off, c = 2 kg/s, a first longitudinal mode of 20 m at the tip: H(t)
    decreases monotonically, and H(0) - H(t) equals int_0^t sum_k w_k Pi_d eps-dot_k^2 dt (Simpson) to 1e-8."""
    m = damped(Discretization(12), "consistent")
    result = analyse(m, modes=6)
    mode = result.first("longitudinal")
    eq = result.equilibrium
    y0 = Perturbation(mode_shape=mode.vector, mode_tip_amplitude_m=20.0).apply(m, eq.state)
    stepper = make_stepper("dop853", m, y0, rtol=1e-12, atol=1e-14)
    times = np.linspace(0.0, 2.0, 4001)  # dimensionless: about 4 periods of the mode
    weights, pi_d = m.quadrature_weights, m.damping_coefficient
    jacobi, power = [], []
    for t in times:
        state = stepper.advance_to(t)
        jacobi.append(m.jacobi_integral(state))
        power.append(pi_d * weights @ m.strain_rate(state) ** 2)
    jacobi, power = np.array(jacobi), np.array(power)
    dt = times[1] - times[0]
    # Simpson's rule over each pair of intervals: the dissipated energy at the even samples
    dissipated = np.concatenate(([0.0], np.cumsum(dt / 3.0 * (power[:-2:2] + 4.0 * power[1::2] + power[2::2]))))
    rise = np.max(np.diff(jacobi))  # between consecutive samples
    drop = jacobi[0] - jacobi[::2]
    perturbation = jacobi[0] - m.jacobi_integral(eq.state)
    balance = np.max(np.abs(drop - dissipated)) / dissipated[-1]
    report(
        f"perturbation energy {perturbation:.3e}, dissipated {dissipated[-1] / perturbation:.1%} of it, "
        f"max |drop - int P dt| / dissipated = {balance:.1e}, largest rise between samples {rise:+.1e}"
    )
    assert dissipated[-1] > 0.05 * perturbation  # the damping does act
    assert rise <= 1e-12 * abs(jacobi[0])
    assert balance <= 1e-8


def paper_case(c, nodes=20):
    """80 km / 1000 kg with drag (the paper's damped case at c = 2 kg/s), Kelvin-Voigt damping."""
    parameters = TetherParameters(length_m=80e3, subsatellite_mass_kg=1000.0, damping_kg_s=c)
    return TetherModel(parameters, Discretization(nodes))


def tip_after(model, integrator, duration_s):
    eq = spectrum(model)[1]
    y0 = Perturbation(tip_velocity_m_s=(0.0, 0.1)).apply(model, eq.state)
    stepper = make_stepper(integrator, model, y0)
    state = stepper.advance_to(duration_s * model.parameters.orbit_rate_rad_s)
    n = model.moving_nodes
    return np.array([state[n - 1], state[2 * n - 1]]) * model.parameters.length_m, model.tension(state)


@pytest.mark.parametrize(("c", "nodes"), [(2.0, 20), (1e3, 8)])
def test_damped_paper_case_integrators_agree(c, nodes, report):
    """rk4 (c = 2 only: at 1e3 its stable step is 500 times shorter), dopri5 and radau over 300 s of the
    damped 80 km / 1000 kg case: tip positions within 1e-7 m, tensions within 1e-5 of their size (the
    c eps-dot term carries the velocity errors of rtol 1e-8, times Pi_d = 1.9e3 at c = 1e3).
    (`tether simulate --damping 2 --duration-s 5310` runs a whole orbit; README.)"""
    model = paper_case(c, nodes)
    names = ("rk4", "dopri5", "radau") if c < 10 else ("dopri5", "radau")
    runs = {name: tip_after(model, name, 300.0) for name in names}
    tips = np.array([tip for tip, _ in runs.values()])
    tensions = np.array([tension for _, tension in runs.values()])
    spread = np.max(np.ptp(tips, axis=0))
    tension_spread = np.max(np.ptp(tensions, axis=0)) / np.max(tensions)
    report(f"c = {c:g} kg/s, N = {nodes}: tip spread {spread:.1e} m, tension spread {tension_spread:.1e} ({names})")
    assert spread <= 1e-7 and tension_spread <= 1e-5


def test_auto_takes_rosw3_for_kelvin_voigt_damping_and_reels_rk4_for_the_rest():
    """The stiff-safe choice of `tether simulate --integrator auto`: rk4 for the undamped case (1.4e4 steps an
    orbit) and the paper's damping law (c s-dot: no stiff top), rosw3 for any Kelvin-Voigt damping, whose
    top modes are overdamped at rates of order Pi_d N^4 (rk4 needs 4e5 steps an orbit at c = 2 kg/s), and for
    any reeled run; auto's tolerances come with it."""
    from tether_sim.core import ReelLaw
    from tether_sim.core.steppers.selection import auto_options, choose_integrator

    choices = {}
    for c in (0.0, 2.0, 20.0, 1e3):
        model = paper_case(c)
        choices[c] = choose_integrator(model, spectrum(model)[1].state)
    assert choices == {0.0: "rk4", 2.0: "rosw3", 20.0: "rosw3", 1e3: "rosw3"}
    parameters = paper_case(2.0).parameters
    paper_law = TetherModel(parameters, Discretization(20), ModelOptions(damping_model="paper"))
    assert choose_integrator(paper_law, spectrum(paper_law)[1].state) == "rk4"
    fixed = paper_case(0.0)
    reeled = TetherModel(fixed.parameters, fixed.discretization, reel=ReelLaw("rate", rate_m_s=-1.0))
    assert choose_integrator(reeled, reeled.reeled_start(spectrum(fixed)[1].state)) == "rosw3"
    assert auto_options("rosw3") == {"rtol": 1e-4, "atol": 1e-6} and auto_options("rk4") == {}
