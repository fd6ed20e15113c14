"""The paced runner without ROS: a tick lands on its paced target, or stops on its wall budget and lags."""

import math
import re
import time

import pytest

from tether_sim.config import RunConfig
from tether_sim.runner import SimulationRunner

#: Damping 1e5 kg/s makes rk4's stable step 7.6e-7 / omega: 1.6e5 steps per 0.1 s tick at rate 1000. The paper's
#: c s-dot law: on the Kelvin-Voigt law the kick's strain rate alone would put 1.7 kN on the tether, beyond its
#: breaking load, and the guards stop the run at t = 0 (as they should).
STIFF = {"nodes": 8, "rate_factor": 1000.0, "damping_kg_s": 1e5, "damping_model": "paper"}


def runner(**values) -> SimulationRunner:
    return SimulationRunner(RunConfig().with_values({"nodes": 8, "rate_factor": 200.0, **values}))


def test_a_stiff_tick_returns_on_its_budget_and_the_run_lags(report):
    run = runner(**STIFF)
    budget, wall_dt, walls = 0.05, 0.1, []
    for _ in range(5):
        start = time.monotonic()
        run.advance(wall_dt, budget_s=budget)
        walls.append(time.monotonic() - start)
    assert not run.failure
    # a step takes well under a millisecond: the budget is met to within one step (plus scheduling)
    assert budget <= min(walls) and max(walls) < budget + 0.15, walls
    paced = 5 * STIFF["rate_factor"] * wall_dt
    assert 0 < run.sim_time_s < 0.5 * paced  # it moves on, far behind the pace
    assert run.lag_s == pytest.approx(STIFF["rate_factor"] * wall_dt)  # one tick's advance carried, no more
    # every simulated second asked for is reached, carried to the next tick or given up
    assert run.sim_time_s + run.lag_s + run.dropped_s == pytest.approx(paced, rel=1e-12)
    report(
        f"stiff rk4 (N=8, c=1e5 kg/s), rate 1000: ticks of {budget * 1e3:.0f} ms budget took "
        f"{min(walls) * 1e3:.1f}-{max(walls) * 1e3:.1f} ms; achieved rate factor {run.sim_time_s / (5 * wall_dt):.2f}"
    )


@pytest.mark.parametrize("integrator", ["rk4", "rational_rk", "dopri5", "dop853", "etd2"])
def test_a_tick_that_fits_its_budget_lands_exactly_on_the_paced_time(integrator):
    run = runner(integrator=integrator)
    walls, ahead = [0.05, 0.013, 0.1, 0.0, 0.07, 0.031], []
    for k, wall_dt in enumerate(walls):
        run.advance(wall_dt, budget_s=30.0)
        assert run.sim_time_s == pytest.approx(200.0 * math.fsum(walls[: k + 1]), rel=1e-13, abs=1e-12)
        ahead.append(run.stepper.t > run.stepper.output_time)
    assert run.lag_s == 0.0 and run.dropped_s == 0.0 and not run.failure
    # scipy's adaptive solver steps past its targets and interpolates back, etd2 steps on its grid and
    # takes a step from the last grid point to them; the others land on them
    assert any(ahead) == (integrator in ("dop853", "etd2"))


def test_a_short_tick_is_made_up_by_the_next_one():
    run = runner()
    run.advance(0.1, budget_s=0.0)  # one step only: a passing hiccup
    assert 0 < run.sim_time_s < 20.0 and run.lag_s == pytest.approx(20.0 - run.sim_time_s)
    run.advance(0.1, budget_s=30.0)
    assert run.sim_time_s == pytest.approx(40.0, rel=1e-13)
    assert run.lag_s == 0.0 and run.dropped_s == 0.0


def test_a_paused_run_does_not_move_and_forgets_its_lag():
    run = runner(**STIFF)
    run.advance(0.1, budget_s=0.01)
    assert run.lag_s > 0
    run.paused = True
    t = run.sim_time_s
    run.advance(0.1, budget_s=1.0)
    assert run.sim_time_s == t and run.lag_s == 0.0


def test_rate_zero_runs_for_its_budget():
    run = runner(rate_factor=0.0)
    start = time.monotonic()
    run.advance(0.1, budget_s=0.05)
    assert 0.05 <= time.monotonic() - start < 0.2
    assert run.sim_time_s > 0 and run.sim_time_s == run.stepper.t / run.model.parameters.orbit_rate_rad_s
    assert run.lag_s == 0.0 and run.dropped_s == 0.0


@pytest.mark.parametrize(("wall_dt", "budget", "name"), [(math.nan, 0.1, "wall_dt_s"), (0.1, -1.0, "budget_s")])
def test_rejects_bad_tick_arguments(wall_dt, budget, name):
    run = runner()
    with pytest.raises(ValueError, match=name):
        run.advance(wall_dt, budget_s=budget)
    assert run.sim_time_s == 0.0


def test_a_refused_start_is_a_failure_with_the_reason():
    run = runner(tip_displacement_m=[0.0, 90e3])
    assert run.paused and run.failure.startswith("rk4: implausible state: stretch ")
    assert run.failure.endswith("at t = 0 s") and run.snapshot().sim_time_s == 0.0
    run.advance(0.1, budget_s=1.0)
    assert run.sim_time_s == 0.0  # paused: nothing moves


def test_a_diverging_integrator_is_stopped_by_the_guards_and_paused():
    """The rational RK at its default step from a (0.2, 0.5) m/s kick (N = 20) passes the material's
    bounds within about 100 s; the run pauses with the reason in SI units."""
    run = runner(nodes=20, integrator="rational_rk", tip_velocity_m_s=[0.2, 0.5], rate_factor=0.0)
    for _ in range(100):
        run.advance(0.0, budget_s=0.5)
        if run.failure:
            break
    # the stretch or the (compressive) tension, whichever a tick's end sees first
    refused = r"rational_rk: (implausible state: (stretch|tension)|estimated position error) .* at t = "
    assert run.paused and re.match(refused, run.failure)
    failed_at = float(run.failure.rsplit("at t = ", 1)[1].removesuffix(" s"))
    # the guards look at the state after each stepping call, whose length follows the wall-time budget: the
    # divergence (about 100 s in) is seen within a few hundred seconds
    assert 0 < failed_at < 1000.0 and run.sim_time_s < failed_at  # the state shown stays before the failure
    state = run.snapshot()
    assert max(state.strain) < 0.036  # the last state published is the last plausible one


def test_a_run_started_later_labels_its_states_from_there():
    """A restarted run keeps the clock: it starts exactly at the given time and paces from it; the model is
    autonomous, so the states are those of a run from 0, shifted."""
    config = RunConfig().with_values({"nodes": 8, "rate_factor": 200.0})
    early, late = SimulationRunner(config), SimulationRunner(config, start_time_s=123456.789)
    assert late.sim_time_s == 123456.789 and late.snapshot().sim_time_s == 123456.789
    for run in (early, late):
        run.advance(0.5, budget_s=5.0)
    assert late.sim_time_s - 123456.789 == pytest.approx(early.sim_time_s, rel=1e-9) == pytest.approx(100.0)
    assert late.snapshot().y_m[-1] == pytest.approx(early.snapshot().y_m[-1], rel=1e-6)
    late.reset(0.0)
    assert late.sim_time_s == 0.0
    with pytest.raises(ValueError, match="start_time_s"):
        late.reset(-1.0)
