"""The guards: a run meets its contract or stops with the reason, in SI units."""

import numpy as np
import pytest

from tether_sim.core import (
    Discretization,
    IntegrationError,
    ModelOptions,
    Perturbation,
    TetherModel,
    TetherParameters,
    guards,
    make_stepper,
    record,
    solve_equilibrium,
)
from tether_sim.core.guards import KEVLAR_29, JacobiBudget, PlausibilityGuard, has_jacobi_integral
from tether_sim.core.steppers import RK4_IMAGINARY_LIMIT, spectral_radius, stable_step

from .helpers import model, spectrum


def test_breaking_load_of_the_paper_tether():
    """sigma_u pi a^2 / 4 = 2.92e9 Pa x 2.83e-7 m^2, and the paper's equilibrium is within both bounds."""
    m = model()
    assert KEVLAR_29.breaking_load_n(m) == pytest.approx(2.92e9 * np.pi * 0.6e-3**2 / 4, rel=1e-12)
    eq = spectrum(m)[1]
    assert PlausibilityGuard(m, eq.state).violation(eq.state) == ""
    assert 0.015 < np.max(m.strain(eq.state)) < KEVLAR_29.elongation_at_break


@pytest.mark.parametrize(("integrator", "h_rho"), [("rk4", 1.05 * RK4_IMAGINARY_LIMIT), ("rational_rk", 0.28)])
def test_a_step_beyond_the_stability_limit_is_refused_at_the_start(integrator, h_rho):
    """RK4 beyond 2 sqrt(2) / rho; the rational RK at h rho = 0.28, where it was measured to diverge."""
    m = model(Discretization(12))
    eq = spectrum(m)[1]
    y0 = Perturbation(tip_velocity_m_s=(0.0, 0.1)).apply(m, eq.state)
    radius = spectral_radius(m, y0)
    pattern = rf"{integrator}: step .* s times the Jacobian's spectral radius .* rad/s is .*, above the method's"
    with pytest.raises(IntegrationError, match=pattern):
        make_stepper(integrator, m, y0, step_size=h_rho / radius)
    limit = make_stepper(integrator, m, y0).stability_limit
    assert make_stepper(integrator, m, y0, step_size=0.9 * limit / radius).status == "running"


def test_default_steps_are_inside_the_limits():
    m = model(Discretization(12))
    y0 = spectrum(m)[1].state
    for integrator in ("rk4", "rational_rk"):
        stepper = make_stepper(integrator, m, y0)
        assert stepper.step_size * spectral_radius(m, y0) < 0.6 * stepper.stability_limit


def test_stretch_tension_and_excursion_bounds_name_the_value_in_si():
    m = model(Discretization(12))
    eq = spectrum(m)[1]
    guard = PlausibilityGuard(m, eq.state)
    n = m.moving_nodes
    stretched = eq.state.copy()
    stretched[: 2 * n] *= 1.03  # ~5 % stretch everywhere
    assert guard.violation(stretched).startswith("implausible state: stretch 5.")
    assert "exceeds the elongation at break 3.6% of the tether (Kevlar 29 yarn)" in guard.violation(stretched)
    compressed = eq.state.copy()
    compressed[: 2 * n] *= 0.92  # about -6 % strain: slack, no tension, and a slack tether may be shorter
    assert guard.violation(compressed) == ""
    rotated = eq.state.copy()  # a rigid rotation by 90 degrees: no stretch, the tip ~ sqrt(2) l0 away
    x, y = eq.state[:n], eq.state[n : 2 * n]
    rotated[:n], rotated[n : 2 * n] = -y, x
    reason = guard.violation(rotated)
    assert "the subsatellite is 11" in reason and "more than the tether length l0 = 80 km" in reason
    with pytest.raises(IntegrationError, match=r"implausible state: .* at t = 0 s"):
        guard(0.0, rotated)


def test_an_implausible_start_is_refused():
    m = model(Discretization(12))
    eq = spectrum(m)[1]
    y0 = Perturbation(tip_displacement_m=(0.0, 90e3)).apply(m, eq.state)
    with pytest.raises(IntegrationError, match="dopri5: implausible state"):
        make_stepper("dopri5", m, y0, reference=eq.state)


def test_jacobi_budget_exists_only_where_the_integral_is_conserved():
    assert has_jacobi_integral(model(reading="consistent", drag=False))
    assert not has_jacobi_integral(model(reading="consistent"))
    assert not has_jacobi_integral(model(reading="paper", drag=False))
    assert not has_jacobi_integral(model(reading="consistent", drag=False, damping_kg_s=2.0))


def test_jacobi_budget_refuses_a_drift(report):
    m = model(Discretization(12), reading="consistent", drag=False)
    eq = spectrum(m)[1]
    y0 = Perturbation(tip_velocity_m_s=(0.0, 0.1)).apply(m, eq.state)
    budget = JacobiBudget(m, y0, eq.state)
    budget(0.0, y0)
    drifted = y0.copy()
    drifted[m.layout.tip("v")] *= 1.5  # tip speed x 1.5: the perturbation energy changes by order one
    with pytest.raises(IntegrationError, match=r"energy budget exceeded: the Jacobi integral drifted by .* J"):
        budget(1.0, drifted)
    # RK4 at its default step keeps the budget over an orbit, far inside it
    stepper = make_stepper("rk4", m, y0, reference=eq.state)
    y = stepper.advance_to(2 * np.pi)
    drift = abs(m.jacobi_integral(y) - budget.initial) / budget.scale
    report(f"rk4, N = 12, consistent reading without drag, 0.1 m/s kick: Jacobi drift {drift:.1e} over an orbit")
    assert drift < 1e-2 * budget.budget


def test_rational_rk_divergence_on_the_conservative_model_is_refused_by_the_energy_budget():
    """At its default step (h rho = 0.028) from a (0.2, 0.5) m/s kick the rational RK diverges on the
    nonlinear consistent reading (measured drift 8e6 of the perturbation energy over an orbit at N = 20)."""
    m = model(Discretization(20), reading="consistent", drag=False)
    eq = spectrum(m)[1]
    y0 = Perturbation(tip_velocity_m_s=(0.2, 0.5)).apply(m, eq.state)
    stepper = make_stepper("rational_rk", m, y0, reference=eq.state)
    assert stepper.step_size * spectral_radius(m, y0) == pytest.approx(0.01 * RK4_IMAGINARY_LIMIT)
    refused = r"rational_rk: (energy budget exceeded|implausible state|estimated position error)"  # whichever first
    with pytest.raises(IntegrationError, match=refused):
        record(m, stepper, 5310.0, 10.0)
    assert stepper.status == "failed"


def test_rational_rk_divergence_with_drag_is_refused_by_the_material_bounds():
    """The paper reading with drag has no energy budget: the stretch stops the run (it reaches 7 % at
    t = 100 s at N = 20 from the (0.2, 0.5) m/s kick, against 2 % at equilibrium)."""
    m = model(Discretization(20))
    eq = spectrum(m)[1]
    y0 = Perturbation(tip_velocity_m_s=(0.2, 0.5)).apply(m, eq.state)
    stepper = make_stepper("rational_rk", m, y0, reference=eq.state)
    refused = r"rational_rk: (implausible state: (stretch|tension)|estimated position error) .* at t = "
    with pytest.raises(IntegrationError, match=refused):
        record(m, stepper, 5310.0, 10.0)


def test_rk4_runs_within_every_guard_over_an_orbit():
    m = model(Discretization(12))
    eq = spectrum(m)[1]
    y0 = Perturbation(tip_velocity_m_s=(0.2, 0.5)).apply(m, eq.state)
    stepper = make_stepper("rk4", m, y0, step_size=stable_step(m, y0), reference=eq.state)
    assert len(stepper.guards) == 2  # stability and plausibility (no Jacobi integral with drag)
    history = record(m, stepper, 5310.0, 10.0)
    assert np.max(history.tension_shuttle_n) < KEVLAR_29.breaking_load_n(m)


def test_the_stability_guard_recomputes_the_radius_when_the_strain_moves(monkeypatch):
    """The radius barely moves with the stretch (1050 to 1043 omega from 2.1 % to 3.7 % at N = 12): it is
    recomputed only when the strain field has moved by a quarter of its size, and a larger one refuses."""
    m = model(Discretization(12))
    eq = spectrum(m)[1]
    stepper = make_stepper("rk4", m, eq.state, guarded=False)
    radii = [spectral_radius(m, eq.state)]
    monkeypatch.setattr(guards, "spectral_radius", lambda model, state: radii[-1])
    guard = guards.StepStabilityGuard(m, stepper)
    guard(0.0, eq.state)
    n = m.moving_nodes
    nearby, moved = eq.state.copy(), eq.state.copy()
    nearby[: 2 * n] *= 1.002  # strain 2.1 % -> 2.3 %: not a quarter
    moved[: 2 * n] *= 1.02  # -> 4.2 %
    radii.append(10 * radii[0])
    guard(1.0, nearby)  # not recomputed: still the first radius
    with pytest.raises(IntegrationError, match=r"above the method's stability limit 2.83 .* at t = "):
        guard(2.0, moved)


def test_without_a_reference_the_energy_budget_is_relative_to_the_equilibrium():
    """make_stepper without reference= (as the benchmarks call it) still measures the drift against the
    perturbation energy, not against round-off of H."""
    m = model(Discretization(12), reading="consistent", drag=False)
    eq = spectrum(m)[1]
    y0 = Perturbation(tip_velocity_m_s=(0.3, 0.5)).apply(m, eq.state)
    (budget,) = [g for g in make_stepper("rk4", m, y0).guards if isinstance(g, JacobiBudget)]
    assert budget.scale == pytest.approx(JacobiBudget(m, y0, eq.state).scale, rel=1e-6)
    make_stepper("rk4", m, y0).advance_to(2 * np.pi)  # one orbit in one call, within the budget


def test_a_slack_breakdown_of_the_collocated_reading_is_named_not_called_a_broken_tether():
    """20 km / 100 kg kicked up at 20 m/s, no drag or damping: the lower tether goes slack and the paper
    reading's collocation breaks down on it (strain from -69 % to +13 % between nodes after 30 s); the
    refusal says so, where it used to report a stretch beyond the elongation at break, a material failure
    that did not happen.  (The consistent reading carries the same run through slack and the snap:
    dopri5, 3000 s, tension >= 0, Shuttle tension up to 686 N.)"""
    p = TetherParameters(length_m=20e3, subsatellite_mass_kg=100.0)
    m = TetherModel(p, Discretization(20), ModelOptions(tether_aerodynamics=False, subsatellite_aerodynamics=False))
    eq = solve_equilibrium(m)
    y0 = Perturbation(tip_velocity_m_s=(-20.0, 0.0, 0.0)).apply(m, eq.state)
    stepper = make_stepper("rk4", m, y0, reference=eq.state)
    with pytest.raises(IntegrationError, match=r"rk4: numerical breakdown of a slack tether, not a material failure: "
                       r"the strain runs from -[0-9.]+% \([0-9]+ of 20 nodes slack\)"):  # fmt: skip
        record(m, stepper, 200.0, 10.0)  # sampled as tether simulate samples it
