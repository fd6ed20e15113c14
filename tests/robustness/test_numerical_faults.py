"""Numerical faults across processes: a blow-up of the explicit integrator is caught before a NaN
reaches a topic (ERROR diagnostics with the reason, the run paused, a reset brings it back), and the
analysis node refuses states with non-finite values."""

from __future__ import annotations

import math
import signal
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from std_srvs.srv import SetBool, Trigger

from tether_msgs.msg import Spectrum, TetherState
from tether_msgs.srv import QueryStability
from tether_msgs_py import conversions, names
from tether_msgs_py.qos import STREAM_QOS
from tether_sim.config import RunConfig
from tether_sim.core import EquilibriumError, TetherModel, solve_equilibrium
from tether_sim.nodes.sim import SimNode
from tether_sim.testing import call, wait_for

from .support import TIMEOUT_S, alive_or_fail

ERROR = DiagnosticStatus.ERROR


def test_a_blow_up_in_the_sim_process_is_reported_paused_and_reset(processes, graph, report):
    """Uniform nodes with L = 5 carry a spurious growing mode (README): rk4 diverges within seconds."""
    sim = processes(
        "tether_sim", "sim", "-p", "nodes:=30", "-p", "stencil:=5", "-p", "distribution:=uniform",
        "-p", "rate_factor:=5000.0", "-p", "publish_rate_hz:=20.0",
    )  # fmt: skip
    node = graph.node("blow_up_watcher")
    states: list[tuple[float, float, bool]] = []  # (wall, sim time, all finite)
    statuses: list[tuple[float, DiagnosticStatus]] = []

    def on_state(msg: TetherState) -> None:
        arrays = conversions.state_from_msg(msg)
        finite = all(bool(np.all(np.isfinite(a))) for a in arrays.values())
        states.append((time.monotonic(), conversions.from_time(msg.header.stamp), finite))

    node.create_subscription(TetherState, names.STATE_TOPIC, on_state, STREAM_QOS)
    node.create_subscription(
        DiagnosticArray, names.DIAGNOSTICS_TOPIC, lambda m: statuses.append((time.monotonic(), m.status[0])), STREAM_QOS
    )
    reset = node.create_client(Trigger, names.RESET_SERVICE)
    pause = node.create_client(SetBool, names.PAUSE_SERVICE)

    def errors_since(wall: float) -> list[DiagnosticStatus]:
        return [s for t, s in list(statuses) if t >= wall and s.level == ERROR]

    started = time.monotonic()
    wait_for(lambda: errors_since(started), TIMEOUT_S, "ERROR diagnostics from the sim process")
    failed_at = time.monotonic()
    first = errors_since(started)[0]
    # the guards (tether_sim.core.guards) see the stretch beyond the material's limit, or the breakdown the strain
    # field shows, before any overflow
    seen = ("rk4: implausible state: ", "rk4: numerical breakdown of ", "non-finite")
    assert any(text in first.message for text in seen), first.message
    sim_time = float(next(kv.value for kv in first.values if kv.key == "sim_time_s"))
    # (the client may match the sim only after the blow-up: discovery takes up to 2.5 s on loopback)
    assert all(finite for _, _, finite in states), "a non-finite state reached tether/state"
    assert all(t <= sim_time + 1e-6 for _, t, _ in states)

    # paused: no state after the failure, the next diagnostics still say ERROR, resuming is refused
    wait_for(lambda: len([t for t, _ in statuses if t > failed_at + 0.05]) >= 1, 5.0, "the next diagnostics")
    later = [s for t, s in statuses if t > failed_at + 0.05]
    assert later[0].level == ERROR
    assert not [w for w, _, _ in states if w > failed_at + 0.2]
    resume = call(node, pause, SetBool.Request(data=False), timeout_s=TIMEOUT_S)
    assert not resume.success and "reset" in resume.message, resume.message

    answer = call(node, reset, Trigger.Request(), timeout_s=TIMEOUT_S)
    reset_at = time.monotonic()
    assert answer.success, answer.message
    wait_for(lambda: [t for w, t, _ in states if w > reset_at and t < sim_time], TIMEOUT_S, "states after the reset")
    # the same configuration blows up again, and is caught again: the reset restarted the run
    wait_for(lambda: errors_since(reset_at), TIMEOUT_S, "the second blow-up")
    assert all(finite for _, _, finite in states)
    alive_or_fail(sim)
    report(
        f"blow-up (N=30, L=5, uniform, rk4, rate 5000): ERROR {failed_at - started:.2f} s after start at "
        f"sim time {sim_time:.0f} s; {len(states)} states received, all finite; reset -> running -> caught again"
    )


def test_the_analysis_process_refuses_non_finite_states(processes, graph, report):
    analysis = processes(
        "tether_analysis", "analysis", "-p", "window_samples:=16", "-p", "sample_interval_s:=10.0",
        "-p", "spectrum_rate_hz:=10.0",
    )  # fmt: skip
    node = graph.node("bad_state_feeder")
    publisher = node.create_publisher(TetherState, names.STATE_TOPIC, STREAM_QOS)
    spectra: list[Spectrum] = []
    node.create_subscription(Spectrum, names.SPECTRUM_TOPIC, spectra.append, STREAM_QOS)
    wait_for(lambda: publisher.get_subscription_count() > 0, TIMEOUT_S, "the analysis subscription")
    s0 = np.linspace(0.0, 80e3, 8)

    def state(t: float, poison: str | None = None) -> TetherState:
        arrays = {
            "s0": s0, "x": 1.01 * s0, "y": 20.0 * math.sin(2e-3 * t) * s0 / 80e3, "u": np.zeros(8),
            "v": np.zeros(8), "tension": 400.0 - s0 / 1e3, "strain": np.full(8, 1e-3),
        }  # fmt: skip
        if poison:
            arrays[poison] = np.where(np.arange(8) == 7, np.nan if poison != "tension" else np.inf, arrays[poison])
        return conversions.state_to_msg(t, arrays)

    poisoned = 0
    for k in range(40):
        publisher.publish(state(10.0 * k))
        if k % 4 == 2:
            publisher.publish(state(10.0 * k + 5.0, ("y", "x", "tension", "u")[poisoned % 4]))
            poisoned += 1
        time.sleep(0.005)  # a tiny pacing, below the stream's queue depth
    line = analysis.wait_line(lambda s: "rejected a state: " in s and "non-finite" in s, "the rejection")
    wait_for(lambda: [s for s in spectra if s.signal == "y_l"], TIMEOUT_S, "a spectrum of the finite states")
    assert all(np.all(np.isfinite(s.amplitudes)) and np.all(np.isfinite(s.frequencies_rad_s)) for s in spectra)
    client = node.create_client(QueryStability, names.STABILITY_SERVICE)
    answer = call(node, client, QueryStability.Request(override_names=["nodes"], override_values=[8.0], modes=2))
    assert answer.success, answer.message
    alive_or_fail(analysis)
    logged = line.rsplit("]: ", 1)[-1]
    report(f"analysis process: {poisoned} poisoned states among 40 good ones refused, logged {logged!r}")


def test_a_heavy_tether_has_a_converged_equilibrium_or_none():
    """A diverging Newton iterate is refused rather than accepted on its own (growing) round-off floor."""
    config = RunConfig().with_values({"linear_density_kg_m": 1.0, "nodes": 8})
    model = TetherModel(config.parameters, config.discretization, config.options)
    try:
        equilibrium = solve_equilibrium(model)
    except EquilibriumError as error:  # refusing is fine: the sim answers with the reason
        assert "equilibrium" in str(error)
        return
    assert equilibrium.summary()["residual"] < 1e-6


def test_a_change_without_equilibrium_is_refused_and_the_sim_runs_on(graph):
    """The same heavy tether set on a running sim: refused at once naming the key, the old run goes on."""
    values = {"rate_factor": 500.0, "publish_rate_hz": 20.0, "nodes": 8}
    sim = graph.add(
        SimNode(context=graph.context, parameter_overrides=[Parameter(k, value=v) for k, v in values.items()])
    )
    states: list[float] = []
    graph.node("heavy_watcher").create_subscription(
        TetherState, names.STATE_TOPIC, lambda m: states.append(conversions.from_time(m.header.stamp)), STREAM_QOS
    )
    wait_for(lambda: len(states) >= 3, TIMEOUT_S, "the sim publishing")
    before = sim.runner.config
    start = time.monotonic()
    result = sim.set_parameters([Parameter("linear_density_kg_m", value=1.0)])[0]
    assert time.monotonic() - start < 5.0
    assert not result.successful and "linear_density_kg_m" in result.reason and "equilibrium" in result.reason
    assert sim.runner.config == before
    n = len(states)
    wait_for(lambda: len(states) >= n + 3, TIMEOUT_S, "the sim still publishing")


def test_a_stiff_configuration_leaves_the_sim_process_responsive(processes, graph, report):
    """Damping 1e5 kg/s with rk4 (stable step 7.6e-7: 1.6e5 steps per 0.1 s tick at rate 1000) cannot keep
    the pace: each tick stops on its budget, the node keeps publishing, says so in WARN diagnostics with
    the requested and achieved rate factors, answers its services and parameters at once, and stops on SIGINT."""
    sim = processes("tether_sim", "sim", "-p", "nodes:=8", "-p", "rate_factor:=1000.0", "-p", "publish_rate_hz:=10.0",
                    "-p", "damping_model:=paper")  # Kelvin-Voigt at 1e5 kg/s: beyond the breaking load at t = 0
    node = graph.node("stiff_client")
    states: list[tuple[float, float]] = []  # (wall, sim time)
    statuses: list[tuple[float, DiagnosticStatus]] = []
    node.create_subscription(
        TetherState,
        names.STATE_TOPIC,
        lambda m: states.append((time.monotonic(), conversions.from_time(m.header.stamp))),
        STREAM_QOS,
    )
    node.create_subscription(
        DiagnosticArray, names.DIAGNOSTICS_TOPIC, lambda m: statuses.append((time.monotonic(), m.status[0])), STREAM_QOS
    )
    setter = node.create_client(SetParameters, "/tether_sim/set_parameters")
    pause = node.create_client(SetBool, names.PAUSE_SERVICE)
    wait_for(lambda: states and setter.service_is_ready() and pause.service_is_ready(), TIMEOUT_S, "the sim")

    def answered(client, request) -> tuple[object, float]:
        """The answer and how long it took (the service is ready: discovery is not counted)."""
        start = time.monotonic()
        future = client.call_async(request)
        wait_for(future.done, TIMEOUT_S, f"answer from {client.srv_name}")
        return future.result(), time.monotonic() - start

    def set_parameter(name: str, value: float) -> float:
        request = SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()])
        answer, latency = answered(setter, request)
        assert answer.results[0].successful, answer.results[0].reason
        return latency

    set_parameter("damping_kg_s", 1e5)  # a valid value: damping needs small steps, not a refusal
    changed = time.monotonic()
    wait_for(
        lambda: [s for t, s in list(statuses) if t > changed + 1.5 and s.level == DiagnosticStatus.WARN],
        TIMEOUT_S,
        "WARN diagnostics from the stiff run",
    )
    warn = next(s for t, s in list(statuses) if t > changed + 1.5 and s.level == DiagnosticStatus.WARN)
    assert "behind" in warn.message and "1000 requested" in warn.message, warn.message
    values = {kv.key: kv.value for kv in warn.values}
    achieved = float(values["achieved_rate_factor"])
    assert float(values["rate_factor"]) == 1000.0 and 0 < achieved < 500, values  # well short of 1000
    assert float(values["dropped_sim_time_s"]) > 0, values
    # it keeps publishing at its rate, the simulated time moving on (slowly)
    wait_for(lambda: len([w for w, _ in states if w > changed + 1.0]) >= 10, 5.0, "states of the stiff run")
    stiff = [t for w, t in list(states) if w > changed + 1.0]
    assert np.all(np.diff(stiff) > 0)  # every tick takes at least one step

    latencies = {"set_parameters": set_parameter("rate_factor", 2000.0)}
    answer, latencies["pause"] = answered(pause, SetBool.Request(data=True))
    assert answer.success, answer.message
    paused_at = time.monotonic()
    time.sleep(0.5)
    assert len({t for w, t in list(states) if w > paused_at + 0.2}) <= 1  # the same state, if any
    answer, latencies["resume"] = answered(pause, SetBool.Request(data=False))
    assert answer.success, answer.message
    resumed = time.monotonic()
    wait_for(lambda: len([w for w, _ in states if w > resumed]) >= 3, 5.0, "states after resuming")
    assert all(latency < 2.0 for latency in latencies.values()), latencies

    start = time.monotonic()
    code = sim.stop(signal.SIGINT, timeout_s=10.0)
    stopped = time.monotonic() - start
    assert code == 0, f"exit status {code} after SIGINT while stiff:\n{sim.output}"
    assert "cannot keep the pace" in sim.output, sim.output
    report(
        f"stiff rk4 (N=8, c=1e5 kg/s) at rate 1000: WARN {warn.message!r}, achieved rate factor {achieved:.3g}; "
        + ", ".join(f"{k} answered in {v * 1e3:.0f} ms" for k, v in latencies.items())
        + f"; SIGINT -> exit 0 in {stopped:.2f} s"
    )
