"""Hostile load: heavy but valid configurations (a single step longer than the tick) neither overrun the tick
nor block the executor or a stop; a flood of stability queries meets a bounded queue that answers "busy"
with the reason beyond it, drops work nobody waits for, and keeps cached queries fast."""

from __future__ import annotations

import signal
import time

from diagnostic_msgs.msg import DiagnosticArray
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from std_srvs.srv import SetBool

from tether_analysis.nodes.analysis import MAX_PENDING_QUERIES, AnalysisNode
from tether_msgs.msg import TetherState
from tether_msgs.srv import QueryStability
from tether_msgs_py import names
from tether_msgs_py.qos import STREAM_QOS
from tether_sim.config import RunConfig
from tether_sim.core import INTEGRATORS
from tether_sim.runner import SimulationRunner
from tether_sim.testing import call, wait_for

from .support import TIMEOUT_S

PROPERTY = settings(
    deadline=None, database=None, suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow]
)
_RUNNERS: dict[str, SimulationRunner] = {}


# ---------------------------------------------------------------------------------------------- tick budget
@settings(PROPERTY, max_examples=20)
@given(integrator=st.sampled_from(INTEGRATORS), step_s=st.floats(0.02, 0.25), budget_s=st.floats(0.0, 0.2))
def test_a_tick_lasts_at_most_its_budget_and_one_step_for_every_integrator(integrator, step_s, budget_s):
    """Each step made to cost step_s: a tick never starts a step that the measured cost says will not fit,
    and the first tick of a run (cost not yet measured) takes one step, not a batch."""
    if integrator not in _RUNNERS:
        _RUNNERS[integrator] = SimulationRunner(
            RunConfig().with_values({"nodes": 6, "integrator": integrator, "rate_factor": 1e5})
        )
        _RUNNERS[integrator].advance(0.1, 0.0)  # compiles the integrator's loops (numba), once per process
    runner = _RUNNERS[integrator]
    runner.reset()
    stepper = runner.stepper
    original = stepper.step_toward

    def costly(target: float, chunk: int) -> int:
        taken = original(target, chunk)
        time.sleep(step_s * taken)
        return taken

    stepper.step_toward = costly
    for _ in range(5):
        start = time.monotonic()
        runner.advance(0.1, budget_s)
        elapsed = time.monotonic() - start
        assert elapsed <= max(budget_s, step_s) + step_s / 2 + 0.1, (integrator, elapsed, budget_s, step_s)
    assert stepper.nsteps >= 3 and not runner.failure


def set_parameters_request(values: dict) -> SetParameters.Request:
    kinds = {int: (ParameterType.PARAMETER_INTEGER, "integer_value"), str: (ParameterType.PARAMETER_STRING,
             "string_value"), float: (ParameterType.PARAMETER_DOUBLE, "double_value")}  # fmt: skip
    parameters = []
    for name, value in values.items():
        kind, field = kinds[type(value)]
        parameters.append(ParameterMsg(name=name, value=ParameterValue(type=kind, **{field: value})))
    return SetParameters.Request(parameters=parameters)


def test_a_heavy_run_keeps_the_sim_serving_and_a_signal_stops_it_at_once(processes, graph, report):
    """N = 300 with radau (a step takes a few tenths of a second): the pause service answers while a step runs, the
    diagnostics say the rate is not kept, and SIGINT exits 0 at once, without a traceback."""
    sim = processes("tether_sim", "sim", "-p", "nodes:=300", "-p", "integrator:=radau", "-p", "rate_factor:=1000.0",
                    "-p", "publish_rate_hz:=10.0")  # fmt: skip
    node = graph.node("heavy_watcher")
    states: list[TetherState] = []
    diagnostics: list[DiagnosticArray] = []
    node.create_subscription(TetherState, names.STATE_TOPIC, states.append, STREAM_QOS)
    node.create_subscription(DiagnosticArray, names.DIAGNOSTICS_TOPIC, diagnostics.append, STREAM_QOS)
    sim.wait_line(lambda line: "equilibrium x_l" in line, "the run built", timeout_s=180)
    wait_for(lambda: states, TIMEOUT_S, "the first state")
    steps = lambda: [float(kv.value) for d in diagnostics for s in d.status for kv in s.values  # noqa: E731
                     if kv.key == "step_wall_s" and kv.value not in ("inf", "nan")]  # fmt: skip
    wait_for(lambda: any(v > 0.08 for v in steps()), 120, "a step longer than the tick budget (80 % of 0.1 s)")
    warned = lambda: [s.message for d in diagnostics for s in d.status if "one radau step takes" in s.message]  # noqa: E731
    wait_for(warned, 120, "a WARN naming the step's wall time")
    client = node.create_client(SetBool, names.PAUSE_SERVICE)
    latencies = []
    for _ in range(5):
        start = time.monotonic()
        answer = call(node, client, SetBool.Request(data=False))
        latencies.append(time.monotonic() - start)
        assert answer.success, answer.message
    alive = sim.alive()
    signalled = time.monotonic()
    code = sim.stop(signal.SIGINT, timeout_s=30)
    stop_s = time.monotonic() - signalled
    assert alive and code == 0 and "Traceback" not in sim.output, sim.tail
    step_s = max(steps())
    assert max(latencies) < max(1.0, step_s / 2), latencies  # the executor does not wait for the step
    assert stop_s < 5.0, stop_s
    report(f"N = 300 radau: one step {step_s:.2f} s against a tick budget of 0.08 s; pause answered in "
           f"{max(latencies) * 1e3:.0f} ms at most; SIGINT exit 0 after {stop_s:.2f} s; {warned()[-1]!r}")  # fmt: skip


def test_sigterm_while_a_parameter_change_builds_a_heavy_run_exits_at_once(processes, graph, report):
    """SIGTERM while the parameter services build a run of N = 399 radau (seconds): exit 0 at once, without a
    traceback (SIGINT after a completed heavy rebuild: test_a_rebuild_at_run_time_holds_neither_pause...)."""
    sim = processes("tether_sim", "sim", "-p", "nodes:=8", "-p", "rate_factor:=100.0")
    node = graph.node("rebuild_watcher")
    states: list[TetherState] = []
    node.create_subscription(TetherState, names.STATE_TOPIC, states.append, STREAM_QOS)
    wait_for(lambda: len(states) > 3, TIMEOUT_S, "states")
    client = node.create_client(SetParameters, "/tether_sim/set_parameters")
    wait_for(client.service_is_ready, TIMEOUT_S, "the parameter service")
    pending = client.call_async(set_parameters_request({"nodes": 399, "integrator": "radau"}))
    time.sleep(1.0)  # the rebuild (equilibrium of N = 399) takes seconds
    building = not pending.done()
    signalled = time.monotonic()
    code = sim.stop(signal.SIGTERM, timeout_s=30)
    stop_s = time.monotonic() - signalled
    assert building and code == 0 and "Traceback" not in sim.output, (building, sim.tail)
    assert stop_s < 5.0, stop_s
    report(f"SIGTERM during a rebuild to N = 399 radau: exit 0 after {stop_s:.2f} s")


def test_a_rebuild_at_run_time_holds_neither_pause_nor_a_signal(processes, graph, report):
    """nodes=250 with radau set at run time from one client: the pause service, called from another client
    meanwhile, answers in well under a second while the run is built (seconds); the set then succeeds and the
    next states have 250 nodes; SIGINT during a further rebuild exits 0 at once."""
    sim = processes("tether_sim", "sim", "-p", "nodes:=8", "-p", "rate_factor:=100.0")
    setter, pauser = graph.node("rebuild_setter"), graph.node("rebuild_pauser")
    states: list[TetherState] = []
    pauser.create_subscription(TetherState, names.STATE_TOPIC, states.append, STREAM_QOS)
    wait_for(lambda: len(states) > 3, TIMEOUT_S, "states")
    client = setter.create_client(SetParameters, "/tether_sim/set_parameters")
    pause = pauser.create_client(SetBool, names.PAUSE_SERVICE)
    wait_for(lambda: client.service_is_ready() and pause.service_is_ready(), TIMEOUT_S, "the services")
    started = time.monotonic()
    rebuilt = client.call_async(set_parameters_request({"nodes": 250, "integrator": "radau"}))
    time.sleep(0.3)
    latencies = []  # of the pause calls asked and answered while the rebuild was under way
    while not rebuilt.done() and time.monotonic() - started < 180:
        asked = time.monotonic()
        answer = call(pauser, pause, SetBool.Request(data=False), timeout_s=180)
        if not rebuilt.done():
            latencies.append(time.monotonic() - asked)
        assert answer.success, answer.message
        time.sleep(0.2)
    wait_for(rebuilt.done, 180, "the rebuild's answer")
    build_s = time.monotonic() - started
    assert all(r.successful for r in rebuilt.result().results), rebuilt.result()
    assert len(latencies) >= 3, (latencies, build_s)  # the build lasts seconds: several answers came meanwhile
    assert max(latencies) < 0.5, latencies
    acknowledged = len(states)
    wait_for(lambda: len(states) > acknowledged, 60, "a state after the rebuild")
    assert len(states[acknowledged].x) == 250
    pending = client.call_async(set_parameters_request({"nodes": 399}))
    time.sleep(1.0)  # the rebuild (equilibrium of N = 399) takes seconds
    building = not pending.done()
    signalled = time.monotonic()
    code = sim.stop(signal.SIGINT, timeout_s=30)
    stop_s = time.monotonic() - signalled
    assert building and code == 0 and "Traceback" not in sim.output, (building, sim.tail)
    assert stop_s < 5.0, stop_s
    report(f"rebuild to N = 250 radau acknowledged after {build_s:.2f} s; {len(latencies)} pause calls during it "
           f"answered in {min(latencies) * 1e3:.0f}-{max(latencies) * 1e3:.0f} ms; SIGINT during a rebuild to "
           f"N = 399: exit 0 after {stop_s:.2f} s")  # fmt: skip


# ---------------------------------------------------------------------------------------------- query flood
@st.composite
def floods(draw) -> list[tuple[str, QueryStability.Request]]:
    """A burst of queries: distinct expensive ones, duplicates, cached ones and invalid ones."""
    out = []
    kinds = ["expensive", "expensive", "expensive", "duplicate", "cached", "invalid"]
    for kind in draw(st.lists(st.sampled_from(kinds), min_size=10, max_size=30)):
        if kind == "expensive":
            nodes = float(draw(st.integers(60, 100)))  # an analysis each: a burst fills the queue (8 of 8 seen)
            request = QueryStability.Request(override_names=["nodes"], override_values=[nodes], modes=3)
        elif kind == "duplicate":
            request = QueryStability.Request(override_names=["nodes"], override_values=[170.0], modes=3)
        elif kind == "cached":
            request = QueryStability.Request(override_names=["nodes"], override_values=[8.0], modes=2)
        else:
            request = QueryStability.Request(override_names=["nodes"], override_values=[-1.0], modes=2)
        out.append((kind, request))
    return out


def test_a_flood_of_queries_meets_a_bounded_queue(graph, tally, report):
    """Any burst: every query is answered (success, a reason, or busy with its reason); at most
    MAX_PENDING_QUERIES analyses wait at once; a cached query sent behind the burst is answered at once."""
    count = tally("stability service: query floods")
    analysis = graph.add(AnalysisNode(context=graph.context))
    node = graph.node("flooder")
    client = node.create_client(QueryStability, names.STABILITY_SERVICE)
    cheap = QueryStability.Request(override_names=["nodes"], override_values=[8.0], modes=2)
    assert call(node, client, cheap).success  # now cached
    cheap_s: list[float] = []
    most_pending = [0]

    @settings(PROPERTY, max_examples=5)
    @given(flood=floods())
    def prop(flood):
        futures = [(kind, client.call_async(request)) for kind, request in flood]
        start = time.monotonic()
        answer = call(node, client, cheap, timeout_s=TIMEOUT_S)
        cheap_s.append(time.monotonic() - start)
        assert answer.success and "cached" in answer.message, answer.message

        def all_done() -> bool:
            most_pending[0] = max(most_pending[0], len(analysis._pending))
            return all(f.done() for _, f in futures)

        wait_for(all_done, 300, "every answer")
        for kind, future in futures:
            count.tried += 1
            result = future.result()
            if result.success:
                count.accepted += 1
                assert kind != "invalid"
            else:
                count.rejected += 1
                # a full queue answers busy before it validates (validating builds the model)
                assert result.message.startswith("busy: ") or (kind == "invalid" and "nodes" in result.message), (
                    kind, result.message)  # fmt: skip
        assert most_pending[0] <= MAX_PENDING_QUERIES

    prop()
    count.notes.append(f"{analysis.queries_busy} answered busy, most queued {most_pending[0]} of "
                       f"{MAX_PENDING_QUERIES}, cached query behind a burst answered in "
                       f"{max(cheap_s) * 1e3:.0f} ms at most")  # fmt: skip
    assert max(cheap_s) < 10.0, cheap_s
    report(count.notes[-1])


def test_the_trials_flood_busy_beyond_the_bound_and_abandoned_work_dropped(graph, report):
    """200 expensive queries, then a cheap one: the cheap one is answered at once, those beyond the bound
    are told busy; when every client has gone, the analyses still queued are not computed."""
    analysis = graph.add(AnalysisNode(context=graph.context))
    node = graph.node("trial_client")
    client = node.create_client(QueryStability, names.STABILITY_SERVICE)
    cheap = QueryStability.Request(override_names=["nodes"], override_values=[8.0], modes=2)
    assert call(node, client, cheap).success
    expensive = [QueryStability.Request(override_names=["nodes", "subsatellite_mass_kg"],
                                        override_values=[200.0, 500.0 + k], modes=5) for k in range(200)]  # fmt: skip
    futures = [client.call_async(request) for request in expensive]
    start = time.monotonic()
    answer = call(node, client, cheap)
    cheap_s = time.monotonic() - start
    # the executor takes the 200 requests before it (milliseconds each), but computes none of them first:
    # without the bounded queue it waited for all 200 analyses (over a minute)
    assert answer.success and cheap_s < 10.0, (answer.message, cheap_s)
    # at most MAX_PENDING_QUERIES wait at any time; the others are told busy at once, bar the few analyses
    # that finished (freeing their places) while the flood was still arriving
    wait_for(lambda: sum(not f.done() for f in futures) <= MAX_PENDING_QUERIES, 120, "the busy answers")
    answered = [f.result() for f in futures if f.done()]
    busy = [a.message for a in answered if not a.success]
    computed = len(answered) - len(busy)
    assert all(m.startswith("busy: ") for m in busy), busy[:3]
    assert computed <= MAX_PENDING_QUERIES and len(busy) >= 200 - MAX_PENDING_QUERIES - computed, (computed, len(busy))
    # the client gives up: its node goes, and with it the only client of the service
    graph.nodes.remove(node)
    graph.executor.remove_node(node)
    node.destroy_node()
    wait_for(lambda: not analysis._pending, 300, "the queue drained")
    assert 1 <= analysis.queries_abandoned <= analysis.cache_misses - 1  # queued after the cheap one
    report(f"200 expensive queries: {len(busy)} answered busy, a cached query behind them in {cheap_s * 1e3:.0f} ms; "
           f"after the client left {analysis.queries_abandoned} queued analyses dropped")  # fmt: skip
