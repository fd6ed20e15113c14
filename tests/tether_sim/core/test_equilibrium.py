"""Steady states, eqs. (19)-(22), and Fig. 2 of the paper."""

import numpy as np
import pytest

from tether_sim.core import Discretization, TetherModel, TetherParameters, solve_equilibrium
from tether_sim.core.equilibrium import FLOOR_FACTOR, RESIDUAL_TOLERANCE, interpolated_guess, solve_started_from

from .helpers import model


def _bow(eq):
    """Largest deviation of the tether from the Shuttle-subsatellite chord (units l0, + is behind)."""
    deviation = eq.y - eq.x * eq.tip_y / eq.tip_x
    return deviation[np.argmax(np.abs(deviation))]


@pytest.mark.parametrize("mass_kg", [1000.0, 250.0])
def test_fig2_shapes(mass_kg, report):
    """With drag the tip trails the local vertical (y > 0) and the tether bows further back; the
    effect decreases with the subsatellite's weight (section III)."""
    eq = solve_equilibrium(model(subsatellite_mass_kg=mass_kg))
    bare = solve_equilibrium(model(drag=False, subsatellite_mass_kg=mass_kg))
    s = eq.summary()
    report(
        f"M={mass_kg:g} kg: x_l={s['x_l_m']:.1f} m, y_l={s['y_l_m']:.1f} m, angle={s['angle_deg']:.3f} deg, "
        f"bow={_bow(eq) * 8e4:.1f} m, tension {s['tension_shuttle_N']:.2f} / {s['tension_subsatellite_N']:.2f} N; "
        f"without aerodynamics y_l={bare.tip_y * 8e4:.2e} m"
    )
    assert eq.tip_y > 0
    assert _bow(eq) > 0  # the tether curves backwards between the ends
    assert np.all(np.diff(eq.y) > 0)  # monotone trailing, as in Fig. 2
    assert abs(bare.tip_y) < 1e-12 and np.max(np.abs(bare.y)) < 1e-12
    assert eq.tension_shuttle_n > eq.tension_subsatellite_n > 0


def test_lighter_subsatellite_trails_further():
    light = solve_equilibrium(model(subsatellite_mass_kg=250.0))
    heavy = solve_equilibrium(model(subsatellite_mass_kg=1000.0))
    assert light.angle_rad > 2 * heavy.angle_rad


@pytest.mark.parametrize(
    "discretization",
    [Discretization(12), Discretization(40, 3, "uniform"), Discretization(60, 5, "uniform"), Discretization()],
)
def test_residual(discretization, report):
    eq = solve_equilibrium(model(discretization, damping_kg_s=2.0))
    report(f"{discretization}: residual {eq.residual:.2e}, floor {eq.residual_floor:.2e}, {eq.iterations} Newton steps")
    assert eq.residual <= max(RESIDUAL_TOLERANCE, 10 * eq.residual_floor)
    if discretization.nodes <= 12:
        assert eq.residual <= RESIDUAL_TOLERANCE


def test_discretizations_agree_on_the_equilibrium():
    reference = solve_equilibrium(model(Discretization(32)))
    local = solve_equilibrium(model(Discretization(80, 5, "uniform")))
    assert local.tip_x == pytest.approx(reference.tip_x, rel=1e-6)
    assert local.tip_y == pytest.approx(
        reference.tip_y, rel=1e-3
    )  # the kinked log-linear density limits y_l to algebraic convergence
    assert local.tension_shuttle_n == pytest.approx(reference.tension_shuttle_n, rel=1e-5)


def test_damping_does_not_change_the_equilibrium():
    undamped = solve_equilibrium(model())
    damped = solve_equilibrium(model(damping_kg_s=2.0))
    np.testing.assert_allclose(damped.state, undamped.state, atol=1e-12)


def test_massless_tether_is_straight():
    from tether_sim.core import ModelOptions

    eq = solve_equilibrium(TetherModel(TetherParameters(), options=ModelOptions(massless_tether=True)))
    np.testing.assert_allclose(eq.y / eq.tip_y, eq.x / eq.tip_x)
    assert eq.tip_y > 0


@pytest.mark.parametrize("stencil", [None, 3])
def test_a_start_from_a_coarser_grid_finds_the_same_root_sooner(stencil, report):
    """solve_started_from: Newton from the interpolated equilibrium of 3/4 of the nodes reaches the root the
    straight guess reaches, to Newton's tolerance (positions within 1e-8 l0), in fewer iterations."""
    fine = model(Discretization(24, stencil, "chebyshev"))
    coarse = model(Discretization(18, stencil, "chebyshev"))
    cold = solve_equilibrium(fine)
    warm = solve_started_from(fine, coarse, solve_equilibrium(coarse).state)
    report(f"L = {stencil}: {cold.iterations} iterations from the straight guess, {warm.iterations} from N = 18; "
           f"positions differ by {np.max(np.abs(warm.state - cold.state)):.1e} l0")  # fmt: skip
    assert warm.residual <= max(RESIDUAL_TOLERANCE, FLOOR_FACTOR * warm.residual_floor)
    assert np.max(np.abs(warm.state - cold.state)) < 1e-8
    assert warm.iterations < cold.iterations


@pytest.mark.parametrize(("mass_kg", "borrowed"), [(1030.0, True), (4000.0, False)], ids=["near", "far"])
def test_a_neighbours_jacobian_starts_the_chord_steps_where_it_fits(mass_kg, borrowed, monkeypatch, report):
    """solve_equilibrium(jacobian=): Newton's chord steps start from a nearby configuration's factored
    Jacobian (a map's neighbour 3 % heavier: no Jacobian of its own is formed) or, where its first step
    does not converge fast (4 times heavier), drop it and form their own; the root is the one a solve
    without it finds, to Newton's tolerance.  A Jacobian of another grid is ignored.  The neighbour is
    solved from its own neighbour, as in a map, so that its Jacobian was formed near its root."""
    formed = []
    original = TetherModel.jacobian
    monkeypatch.setattr(TetherModel, "jacobian", lambda self, *a, **k: formed.append(1) or original(self, *a, **k))
    start = solve_equilibrium(model(Discretization(24), subsatellite_mass_kg=990.0)).state
    neighbour = solve_equilibrium(model(Discretization(24), subsatellite_mass_kg=1000.0), start)
    target = model(Discretization(24), subsatellite_mass_kg=mass_kg)
    formed.clear()
    own = solve_equilibrium(target, neighbour.state)
    own_count = len(formed)
    formed.clear()
    warm = solve_equilibrium(target, neighbour.state, jacobian=neighbour.newton_jacobian)
    report(f"{mass_kg:g} kg from 1000 kg: {own_count} Jacobians formed without the neighbour's, {len(formed)} "
           f"with it; positions differ by {np.max(np.abs(warm.state - own.state)):.1e} l0")  # fmt: skip
    assert warm.residual <= max(RESIDUAL_TOLERANCE, FLOOR_FACTOR * warm.residual_floor)
    assert np.max(np.abs(warm.state - own.state)) < 1e-8
    assert (len(formed) == 0) == borrowed and len(formed) <= own_count
    other = solve_equilibrium(model(Discretization(18), subsatellite_mass_kg=1000.0))
    formed.clear()
    solve_equilibrium(target, neighbour.state, jacobian=other.newton_jacobian)
    assert len(formed) == own_count  # ignored


def test_the_interpolated_guess_of_the_same_grid_is_the_state():
    grid = model(Discretization(12))
    eq = solve_equilibrium(grid)
    assert np.allclose(interpolated_guess(grid, grid, eq.state), eq.state, rtol=0, atol=1e-14)
