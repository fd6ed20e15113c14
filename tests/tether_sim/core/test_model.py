"""The discretized right-hand side: its Jacobian, its variants, its conservation law."""

import time

import numpy as np
import pytest

from tether_sim.core import (
    Discretization,
    ModelOptions,
    Perturbation,
    TetherModel,
    TetherParameters,
    make_stepper,
)
from tether_sim.core.model import MAX_UNIFORM_STENCIL, grid_operators

from .helpers import model, spectrum


def test_complex_step_jacobian_matches_finite_differences():
    m = model(damping_kg_s=2.0)
    eq = spectrum(m)[1]
    rng = np.random.default_rng(1)
    state = eq.state + 1e-4 * rng.standard_normal(m.state_size)
    jac = m.jacobian(state)
    h = 1e-7
    for j in rng.choice(m.state_size, 12, replace=False):
        e = np.zeros(m.state_size)
        e[j] = h
        fd = (m.rhs(0, state + e) - m.rhs(0, state - e)) / (2 * h)
        np.testing.assert_allclose(jac[:, j], fd, rtol=1e-5, atol=1e-6 * np.max(np.abs(jac)))


def test_batched_rhs_equals_column_by_column():
    m = model(Discretization(12, 3, "uniform"), damping_kg_s=2.0)
    eq = spectrum(m)[1]
    batch = eq.state[:, None] + 1e-3 * np.random.default_rng(2).standard_normal((m.state_size, 4))
    together = m.rhs(0, batch)
    for k in range(4):
        np.testing.assert_allclose(together[:, k], m.rhs(0, batch[:, k]), rtol=1e-12, atol=1e-12)


def test_readings_differ_by_order_strain(report):
    """Paper and consistent readings: frequencies within ~1-2 % (O(eps), eps ~ 2 %)."""
    paper = spectrum(model(reading="paper"))[0][:5]
    consistent = spectrum(model(reading="consistent"))[0][:5]
    rel = np.abs(consistent.imag / paper.imag - 1)
    report("frequency ratio consistent/paper - 1, first five modes: " + ", ".join(f"{r:.2e}" for r in rel))
    assert np.max(rel) < 0.03
    assert np.max(rel) > 1e-4  # they are different models


def test_consistent_reading_needs_the_global_chebyshev_grid():
    with pytest.raises(ValueError, match="global stencil"):
        model(Discretization(20, 3, "uniform"), reading="consistent")


def test_jacobi_integral_is_conserved_without_drag_and_damping(report):
    """Consistent reading: drift <= 1e-6 of the perturbation energy over one orbit."""
    m = TetherModel(
        TetherParameters(),
        Discretization(12),
        ModelOptions(reading="consistent", tether_aerodynamics=False, subsatellite_aerodynamics=False, damping=False),
    )
    eq = spectrum(m)[1]
    y0 = Perturbation(tip_velocity_m_s=(0.3, 0.5), tip_displacement_m=(0.0, 20.0)).apply(m, eq.state)
    h_eq, h0 = m.jacobi_integral(eq.state), m.jacobi_integral(y0)
    stepper = make_stepper("dop853", m, y0, rtol=1e-12, atol=1e-14)
    drift = max(abs(m.jacobi_integral(stepper.advance_to(t)) - h0) for t in np.linspace(0, 2 * np.pi, 25)[1:])
    report(f"perturbation energy {h0 - h_eq:.3e}, max drift / perturbation energy {drift / (h0 - h_eq):.2e}")
    assert drift <= 1e-6 * (h0 - h_eq)


def test_variants_switch_their_terms_off():
    p = TetherParameters(damping_kg_s=2.0)
    full = TetherModel(p)
    state = spectrum(full)[1].state.copy()
    state[full.layout.tip("u")] += 1e-3  # a tip velocity: damping and drag both act
    base = full.rhs(0, state)
    for option in ("tether_aerodynamics", "subsatellite_aerodynamics", "damping"):
        other = TetherModel(p, options=ModelOptions(**{option: False}))
        assert np.max(np.abs(other.rhs(0, state) - base)) > 1e-8, option
    massless = TetherModel(p, options=ModelOptions(massless_tether=True))
    assert massless.state_size == 6
    assert TetherModel(p, options=ModelOptions(massless_tether=True, planar=True)).state_size == 4


def test_no_drift_from_the_discretization_at_equilibrium(report):
    """Integrated from the equilibrium itself, the state stays there (to its round-off floor)."""
    m = model(drag=True)
    eq = spectrum(m)[1]
    y = make_stepper("rk4", m, eq.state).advance_to(2 * np.pi)
    drift = np.max(np.abs(y - eq.state))
    report(f"max state change over one orbit from equilibrium: {drift:.2e} (units l0, omega l0)")
    assert drift < 1e-8


def test_small_perturbation_follows_the_linearization(report):
    """Nonlinear - linear = O(delta^2): relative deviation from expm(J t) delta halves with delta."""
    from scipy.linalg import expm

    m = model(drag=True)
    eq = spectrum(m)[1]
    jac = m.jacobian(eq.state)
    t_end = 1.0
    deviations = []
    for kick in (0.005, 0.0025):
        y0 = Perturbation(tip_velocity_m_s=(0.0, kick)).apply(m, eq.state)
        delta = y0 - eq.state
        nonlinear = make_stepper("dop853", m, y0, rtol=1e-11, atol=1e-14).advance_to(t_end) - eq.state
        linear = expm(jac * t_end) @ delta
        deviations.append(np.linalg.norm(nonlinear - linear) / np.linalg.norm(linear))
    report(f"relative nonlinear-linear deviation for kicks 0.005, 0.0025 m/s: {deviations[0]:.2e}, {deviations[1]:.2e}")
    assert deviations[0] < 1e-3
    assert deviations[0] / deviations[1] == pytest.approx(2.0, rel=0.1)


@pytest.mark.parametrize(
    ("grid", "share"),
    [(Discretization(60, 3, "uniform"), 0.1), (Discretization(24), 0.55), (Discretization(110), 0.55)],
    ids=["L = 3", "global", "global N = 110"],
)
@pytest.mark.parametrize("planar", [True, False], ids=["planar", "3-D"])
def test_coloured_jacobian_equals_the_dense_one(grid, share, planar, report):
    """The Jacobian from coloured columns is the full complex-step Jacobian (bit for bit in the planar
    model; in 3-D to 1 ulp: a few entries sum their complex parts in another order).  Local stencils
    take a few colours; a global one a colour per position column and a few for the velocities, which
    act on their own node (at N = 110 the pattern's generic state must keep every node taut: a random
    disturbance of 1e-6 l0 there strains the tether by more than its 1 % stretch)."""
    m = model(grid, planar=planar)
    state = Perturbation(tip_velocity_m_s=(0.2, 0.4, 0.3 * (not planar))).apply(m, spectrum(m)[1].state)
    coloured = m.jacobian(state)
    dense = m._dense_jacobian(state)
    colours = m.jacobian_pattern()[3]
    report(f"{grid}, {'planar' if planar else '3-D'}: {colours} colours for {m.state_size} columns")
    assert colours < share * m.state_size
    np.testing.assert_allclose(coloured, dense, rtol=0 if planar else 2e-15, atol=0)


@pytest.mark.parametrize("stencil", [None, 3], ids=["global", "L = 3"])
@pytest.mark.parametrize("planar", [True, False], ids=["planar", "3-D"])
def test_the_position_columns_are_those_of_the_full_jacobian(stencil, planar):
    """jacobian(positions_only=True), what Newton on the equilibrium takes, is the full Jacobian's
    position columns (dense: the same complex evaluations, fewer of them; to 1 ulp, as a matrix product
    over fewer columns may sum in another order)."""
    m = model(Discretization(16, stencil), planar=planar)
    state = Perturbation(tip_velocity_m_s=(0.2, 0.4, 0.3 * (not planar))).apply(m, spectrum(m)[1].state)
    columns = m.jacobian(state, positions_only=True)
    assert columns.shape == (m.state_size, m.layout.position_slice.stop)
    np.testing.assert_allclose(columns, m.jacobian(state)[:, m.layout.position_slice], rtol=2e-15, atol=0)


@pytest.mark.parametrize(
    "variant",
    [{"damping_kg_s": 2.0}, {"drag": False}, {"subsatellite_mass_kg": 300.0, "length_m": 40e3}],
    ids=["damping", "no drag", "other parameters"],
)
def test_a_shared_colouring_fits_every_model_of_its_pattern(variant):
    """The colouring is found once per sparsity pattern (grid and which terms are present) and
    shared: the Jacobian of each model stays exactly the dense one."""
    m = model(Discretization(30, 3, "uniform"), **variant)
    state = Perturbation(tip_velocity_m_s=(0.2, 0.4)).apply(m, spectrum(m)[1].state)
    np.testing.assert_allclose(m.jacobian(state), m._dense_jacobian(state), rtol=2e-15, atol=0)
    again = model(Discretization(30, 3, "uniform"), **variant)
    again.jacobian(state)
    assert again._colouring is m._colouring


def smooth_state(m):
    """A stretched, bent, moving tether given by smooth functions of s0 (the same curve on every grid)."""
    s = m.s0[1:]
    blocks = {"x": 1.02 * s + 0.01 * np.sin(np.pi * s), "y": 0.05 * s**2, "z": 0.03 * s**3, "u": 0.01 * s,
              "v": -0.02 * np.sin(s), "w": 0.01 * np.cos(s)}  # fmt: skip
    return np.concatenate([blocks[name] for name in m.layout.names])


def test_the_largest_global_chebyshev_grid_builds_quickly_and_agrees_with_a_small_one(report):
    """N = 400, L = N: operators built in well under a second (minutes before they were vectorized); the
    tip accelerations at a smooth state match N = 40 to round-off amplified by |D| ~ N^2 (measured 4e-10)."""
    start = time.perf_counter()
    grid_operators.__wrapped__(400, 400, "chebyshev")
    build = time.perf_counter() - start
    report(f"N = 400 global chebyshev grid operators built in {build:.3f} s")
    assert build < 5.0
    tips = []
    for n in (40, 400):
        m = TetherModel(TetherParameters(damping_kg_s=2.0), Discretization(n))
        rate = m.rhs(0.0, smooth_state(m))
        assert np.all(np.isfinite(rate))
        tips.append(rate[[m.layout.tip(c) for c in m.layout.velocities]])
    np.testing.assert_allclose(tips[1], tips[0], rtol=1e-8)


def test_uniform_stencils_are_limited_to_their_conditioning(report):
    for nodes, stencil in [(MAX_UNIFORM_STENCIL + 1, None), (60, MAX_UNIFORM_STENCIL + 1), (400, 400)]:
        with pytest.raises(ValueError, match=f"ill-conditioned .* more than {MAX_UNIFORM_STENCIL} nodes"):
            Discretization(nodes, stencil, "uniform")
    assert Discretization(400, MAX_UNIFORM_STENCIL, "uniform").stencil_size == MAX_UNIFORM_STENCIL
    assert Discretization(400, 100, "chebyshev").stencil_size == 100
    # at the limit a smooth problem is still resolved: without drag, the first five frequencies of the
    # widest uniform stencil match the Chebyshev grid's (measured 1e-8, round-off amplified ~2^L)
    reference = spectrum(model(Discretization(40), drag=False))[0][:5]
    widest = spectrum(model(Discretization(MAX_UNIFORM_STENCIL, None, "uniform"), drag=False))[0][:5]
    deviation = np.max(np.abs(widest.imag / reference.imag - 1))
    report(f"N = L = {MAX_UNIFORM_STENCIL} uniform, no drag: first five frequencies within {deviation:.1e}")
    assert deviation < 1e-6
