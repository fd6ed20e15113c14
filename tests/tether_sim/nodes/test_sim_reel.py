"""The sim applies reel commands from tether/reel_command (in process, through the `graph` fixture): each mode
changes the length as commanded, bad commands are dropped with the field (a flood logs a warning a second), stale
ones fall back to hold, the configurations that cannot reel refuse with the reason.  Assertions are on simulated
time and states."""

import time

import numpy as np
import pytest

from tether_msgs.msg import ReelCommand
from tether_sim.config import REEL_SERVO_DAMPING_N_S_M, ConfigError, RunConfig
from tether_sim.nodes.sim import REEL_WARNING_THROTTLE_S
from tether_sim.testing import reel_command

from .reel_sims import BASE, TIMEOUT_S, ReelSim, stamp


def between(states, start_s, end_s):
    return [s for s in states if start_s <= stamp(s) <= end_s]


def test_rate_then_hold(graph, report):
    bench = ReelSim(graph, "reel_client")
    sent = bench.command(reel_command("rate", 1.0))
    t0 = bench.applied(ReelCommand.MODE_RATE, sent)
    report(f"rate command: first state in rate mode {t0 - sent:.1f} simulated s after the last state before it")
    # 0 -> 1 m/s at 0.01 m/s^2 takes 100 s; the follower's time constant is 1 s
    states = between(bench.until(t0 + 210), t0 + 120, t0 + 210)
    t, length = np.array([stamp(s) for s in states]), np.array([s.length_m for s in states])
    rate = np.polyfit(t, length, 1)[0]
    assert abs(rate - 1.0) < 0.02, rate
    assert all(abs(s.reel_rate_m_s - 1.0) < 0.02 and s.reel_mode == ReelCommand.MODE_RATE for s in states)
    assert states[-1].length_m > 10100.0 and states[-1].s0[-1] == states[-1].length_m
    t1 = bench.applied(ReelCommand.MODE_HOLD, bench.command(reel_command("hold")))
    states = between(bench.until(t1 + 190), t1 + 130, t1 + 190)  # braking at 0.01 m/s^2: 100 s
    assert all(abs(s.reel_rate_m_s) < 0.01 and s.reel_mode == ReelCommand.MODE_HOLD for s in states)
    assert abs(states[-1].length_m - states[0].length_m) < 0.5


def test_tension_is_held_at_the_reel(graph):
    bench = ReelSim(graph, "reel_client")
    hanging = bench.states[-1].reel_tension_n
    commanded = hanging + 1.5  # above the hanging tension: the reel takes the tether in as it needs to
    t0 = bench.applied(ReelCommand.MODE_TENSION, bench.command(reel_command("tension", commanded)))
    states = between(bench.until(t0 + 250), t0 + 50, t0 + 250)
    assert all(s.reel_mode == ReelCommand.MODE_TENSION for s in states)
    tension = np.array([s.reel_tension_n for s in states])
    assert np.all(np.abs(tension - commanded) < 0.03 * commanded), (tension.min(), tension.max(), commanded)
    held = tension - REEL_SERVO_DAMPING_N_S_M * np.array([s.reel_rate_m_s for s in states])
    assert abs(np.mean(held) - commanded) < 0.01 * commanded  # the servo's law, value + B l-dot
    assert states[-1].length_m < states[0].length_m < 10000.0  # retrieving


def test_a_bad_command_is_dropped_with_its_field(graph):
    bench = ReelSim(graph, "reel_client")
    bad = reel_command("rate", 1.0)
    bad.value = float("nan")
    t0 = bench.command(bad)
    assert "value: non-finite" in bench.log("reel command dropped")
    time.sleep(REEL_WARNING_THROTTLE_S)  # the warnings are throttled: the next one is logged after this
    unknown = reel_command("rate", 1.0)
    unknown.mode = 9
    bench.command(unknown)
    assert "mode: 9 is not a ReelCommand MODE_" in bench.log("mode: 9")
    states = between(bench.until(t0 + 60), t0, t0 + 60)
    assert all(s.length_m == 10000.0 and s.reel_mode == ReelCommand.MODE_HOLD for s in states)


@pytest.mark.parametrize("warning, overrides", [("reel command dropped", {}),
                                               ("reel command refused", {"damping_kg_s": 2.0})])  # fmt: skip
def test_a_flood_of_bad_commands_logs_a_warning_a_second(graph, warning, overrides):
    bench = ReelSim(graph, "reel_client", **overrides)
    command = reel_command("rate", 1.0)  # refused by a damped configuration
    if not overrides:
        command.value = float("nan")
    start = time.monotonic()
    for _ in range(40):
        bench.command(command)
    bench.until(stamp(bench.states[-1]) + 20.0)  # a few ticks on: every command was taken
    bench.log(warning)
    time.sleep(0.5)  # the lines still on their way
    logged = sum(warning in line for line in bench.logs)
    assert 1 <= logged <= 1 + (time.monotonic() - start) / REEL_WARNING_THROTTLE_S, logged


def test_a_stale_command_falls_back_to_hold(graph):
    # a tick advances 2.5 s, as do the states
    bench = ReelSim(graph, "reel_client", reel_command_timeout_s=30.0, rate_factor=50.0)
    t0 = bench.command(reel_command("rate", 0.5))
    states = bench.until(t0 + 90)
    assert "reel command stale" in bench.log("stale")
    modes = [(stamp(s), s.reel_mode) for s in states if stamp(s) > t0]
    rating = [t for t, m in modes if m == ReelCommand.MODE_RATE]
    held = [t for t, m in modes if m == ReelCommand.MODE_HOLD and rating and t > rating[0]]
    assert rating and held and max(rating) < held[0]  # rate, then hold for good
    assert held[0] >= t0 + 30.0 and max(rating) - min(rating) <= 30.0 + 2.5  # within a tick of the timeout
    assert sum("stale" in line for line in bench.logs) == 1


def test_a_configuration_that_cannot_reel_refuses_with_the_reason(graph):
    damped = ReelSim(graph, "reel_client", damping_kg_s=2.0)
    t0 = damped.command(reel_command("rate", 1.0))
    assert "takes no damping" in damped.log("reel command refused")
    states = between(damped.until(t0 + 40), t0, t0 + 40)
    assert all(s.length_m == 10000.0 and s.reel_mode == ReelCommand.MODE_HOLD for s in states)


def test_the_brake_holds_whatever_the_commands_say(graph):
    braked = ReelSim(graph, "reel_client", reel_brake=True)
    t0 = braked.command(reel_command("rate", 1.0))
    states = between(braked.until(t0 + 60), t0 + 1, t0 + 60)
    assert all(abs(s.reel_rate_m_s) < 1e-9 and s.reel_mode == ReelCommand.MODE_HOLD for s in states)
    assert all(abs(s.length_m - 10000.0) < 1e-6 for s in states)


def test_the_deployer_parameters_are_validated_and_a_command_only_narrows_them():
    config = RunConfig()
    for key, value, reason in [("max_reel_rate_m_s", 0.0, "> 0"), ("max_reel_acceleration_m_s2", -1.0, "> 0"),
                               ("min_reel_tension_n", 2000.0, "below max_reel_tension_n"),
                               ("reel_command_timeout_s", -1.0, "0: never stale"), ("reel_brake", "yes", "yes"),
                               ("max_reel_tension_n", float("inf"), "finite")]:  # fmt: skip
        with pytest.raises(ConfigError, match=reason) as caught:
            config.with_deployer({key: value})
        assert caught.value.key == key
    with pytest.raises(ConfigError, match="unknown key"):
        config.with_deployer({"reel_speed": 1.0})
    deployer = config.with_deployer({"max_reel_rate_m_s": 2.0, "max_reel_acceleration_m_s2": 0.02})
    law = deployer.commanded_reel("rate", 5.0, 1e4, max_rate_m_s=3.0, max_acceleration_m_s2=0.5)
    assert (law.kind, law.rate_m_s, law.acceleration_m_s2) == ("follow", 2.0, 0.02)  # the configured limits
    law = deployer.commanded_reel("rate", -5.0, 1e4, max_rate_m_s=1.0, max_acceleration_m_s2=0.005)
    assert (law.rate_m_s, law.acceleration_m_s2) == (-1.0, 0.005)  # the command's, narrower
    law = deployer.commanded_reel("tension", 50.0, 1e4, min_tension_n=10.0, max_tension_n=2000.0)
    assert (law.kind, law.tension_min_n, law.tension_max_n, law.rate_m_s) == ("tension", 10.0, 1000.0, 2.0)
    with pytest.raises(ValueError, match="leave nothing"):
        deployer.commanded_reel("tension", 50.0, 1e4, min_tension_n=1500.0)
    assert config.with_deployer({"reel_brake": True}).commanded_reel("rate", 1.0, 1e4).kind == "hold"
    with pytest.raises(ConfigError, match="etd2"):
        config.with_values({"integrator": "etd2"}).check_reelable(law)


def test_a_rate_command_across_processes_through_the_kit(tether_suite):
    """The sim in its own process, commanded by the kit's client; the bag has the command and the reeled states."""
    suite = tether_suite(sim={**BASE, "rate_factor": 100.0}, analysis=False, record=True)
    first = suite.wait_for_state()
    assert (first.length_m, first.reel_mode) == (10000.0, ReelCommand.MODE_HOLD)
    sent = suite.publish_reel_command(reel_command("rate", 1.0), subscribers=2)  # the sim and the recorder
    reeling = suite.wait_for(lambda s: s.length_m > 10020.0, "20 m reeled out", timeout_s=TIMEOUT_S)
    assert reeling.reel_mode == ReelCommand.MODE_RATE and 0.0 < reeling.reel_rate_m_s <= 1.0 + 1e-9
    bag = suite.bag()
    (command,) = bag.messages("/tether/reel_command")
    assert (command.mode, command.value) == (sent.mode, 1.0)
    lengths = [m.length_m for m in bag.messages("/tether/state")]
    assert lengths[0] == 10000.0 and max(lengths) > 10020.0 and lengths == sorted(lengths)
