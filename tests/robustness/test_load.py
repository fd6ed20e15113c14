"""Load: fifty concurrent stability queries against the analysis process while a sim process runs.
Every query is answered in time, the valid ones exactly as the offline analysis, the invalid ones with
success = false; the state and the spectra keep flowing meanwhile."""

from __future__ import annotations

import random
import time

import numpy as np

from tether_analysis.core import analyse, analyse_auto
from tether_analysis.nodes.analysis import QUERY_QOS
from tether_msgs.msg import Spectrum, TetherState
from tether_msgs.srv import QueryStability
from tether_msgs_py import names
from tether_msgs_py.qos import STREAM_QOS
from tether_sim.config import RunConfig
from tether_sim.core import TetherModel
from tether_sim.testing import call, wait_for

from .support import TIMEOUT_S, alive_or_fail

QUERIES = 50
SIM_NODES = 8
#: (length_m, subsatellite_mass_kg, nodes, modes): the distinct valid queries, each asked several times.
DISTINCT = [
    (40e3, 250.0, 8, 3), (40e3, 1000.0, 12, 5), (60e3, 250.0, 16, 4), (60e3, 1000.0, 20, 6),
    (80e3, 250.0, 24, 3), (80e3, 1000.0, 12, 5), (80e3, 1000.0, 20, 10), (60e3, 500.0, 16, 2),
    (80e3, 1000.0, 40, 4), (40e3, 250.0, 36, 3),  # long ones (setting up the grid alone takes 0.5 s)
]  # fmt: skip
INVALID = [
    QueryStability.Request(override_names=["subsatellite_mass_kg"], override_values=[-1.0]),
    QueryStability.Request(override_names=["nodes"], override_values=[2.5]),
    QueryStability.Request(override_names=["length_m"], override_values=[float("nan")]),
    QueryStability.Request(override_names=["warp_factor"], override_values=[9.0]),
    QueryStability.Request(variant="balloon"),
    QueryStability.Request(modes=100000),
]
ANSWER_TIMEOUT_S = 60.0


def percentile(values: list[float], q: float) -> float:
    return float(np.percentile(values, q)) if values else float("nan")


def test_fifty_concurrent_queries_while_the_streams_flow(processes, graph, report):
    sim = processes("tether_sim", "sim", "-p", f"nodes:={SIM_NODES}", "-p", "rate_factor:=1000.0",
                    "-p", "publish_rate_hz:=20.0")  # fmt: skip
    analysis = processes("tether_analysis", "analysis", "-p", "window_samples:=32", "-p", "sample_interval_s:=10.0",
                         "-p", "spectrum_rate_hz:=10.0")  # fmt: skip
    node = graph.node("load_client")
    states: list[float] = []
    spectra: list[float] = []
    node.create_subscription(TetherState, names.STATE_TOPIC, lambda m: states.append(time.monotonic()), STREAM_QOS)
    node.create_subscription(Spectrum, names.SPECTRUM_TOPIC, lambda m: spectra.append(time.monotonic()), STREAM_QOS)
    client = node.create_client(QueryStability, names.STABILITY_SERVICE, qos_profile=QUERY_QOS)  # keeps all answers
    wait_for(lambda: states and spectra, TIMEOUT_S, "states and spectra")
    deadline = time.monotonic() + TIMEOUT_S
    while not call(node, client, QueryStability.Request(use_live_config=True, modes=1), TIMEOUT_S).success:
        assert time.monotonic() < deadline, "the analysis never got the live configuration"

    rng = random.Random(20260)
    cases: list[tuple[QueryStability.Request, tuple | None]] = []
    for k in range(QUERIES - len(INVALID)):
        length, mass, nodes, modes = DISTINCT[k % len(DISTINCT)]
        live = k % 11 == 3  # a few on the live configuration (the sim's N), overriding the physics only
        names_ = ["length_m", "subsatellite_mass_kg"] + ([] if live else ["nodes"])
        values = [length, mass] + ([] if live else [float(nodes)])
        request = QueryStability.Request(
            use_live_config=live, override_names=names_, override_values=values, modes=modes
        )
        cases.append((request, (length, mass, None if live else nodes, modes)))  # live: N as --nodes auto takes it
    cases += [(request, None) for request in INVALID]
    rng.shuffle(cases)

    sent: list[float] = []
    done: dict[int, float] = {}
    futures = []
    for i, (request, _) in enumerate(cases):
        sent.append(time.monotonic())
        future = client.call_async(request)
        future.add_done_callback(lambda _, i=i: done.setdefault(i, time.monotonic()))
        futures.append(future)
    try:
        wait_for(lambda: len(done) == len(cases), ANSWER_TIMEOUT_S, f"{len(cases)} answers")
    except AssertionError:
        raise AssertionError(f"{len(done)} of {len(cases)} answered: {sorted(done)}") from None
    start, end = sent[0], max(done.values())
    states_during = len([t for t in states if start <= t <= end])
    spectra_during = len([t for t in spectra if start <= t <= end])

    offline: dict[tuple, object] = {}
    latencies = {"computed": [], "cached": []}
    compute = {"computed": [], "cached": []}
    busy = 0
    for i, ((request, expected), future) in enumerate(zip(cases, futures, strict=True)):
        answer = future.result()
        if expected is None:
            assert not answer.success and answer.message, (list(request.override_names), answer.message)
            continue
        if not answer.success and answer.message.startswith("busy: "):  # beyond the bounded queue
            busy += 1
            continue
        assert answer.success, answer.message
        if expected not in offline:
            length, mass, nodes, modes = expected
            config = RunConfig().with_values({"length_m": length, "subsatellite_mass_kg": mass,
                                              "nodes": nodes or SIM_NODES})  # fmt: skip
            model = TetherModel(config.parameters, config.discretization, config.options)
            offline[expected] = analyse(model, modes) if nodes else analyse_auto(model, modes)
        result = offline[expected]
        np.testing.assert_allclose(answer.report.imag_rad_s, [m.imag_rad_s for m in result.modes], rtol=1e-9)
        np.testing.assert_allclose(answer.report.real_1_s, [m.real_1_s for m in result.modes], rtol=1e-9, atol=1e-15)
        assert answer.report.config.nodes == (expected[2] or SIM_NODES) and answer.report.nodes == result.nodes
        assert list(answer.report.kinds) == [m.kind for m in result.modes]
        note = "computed" if "(computed)" in answer.message else "cached"  # cached, or joined the same analysis
        latencies[note].append(done[i] - sent[i])
        compute[note].append(answer.report.compute_time_s)
    assert states_during > 0 and spectra_during > 0, (states_during, spectra_during)
    distinct = {(request.use_live_config, expected) for request, expected in cases if expected is not None}
    assert len(latencies["computed"]) <= len(distinct)  # the repeats came from the cache
    alive_or_fail(sim)
    alive_or_fail(analysis)
    every = latencies["computed"] + latencies["cached"]
    report(
        f"{len(cases)} concurrent queries ({len(INVALID)} invalid, {busy} answered busy) answered within "
        f"{end - start:.2f} s; latency "
        f"p50 {percentile(every, 50) * 1e3:.0f} ms, p99 {percentile(every, 99) * 1e3:.0f} ms; "
        f"cold: {len(latencies['computed'])}, p50 {percentile(latencies['computed'], 50) * 1e3:.0f} ms "
        f"(analysis {percentile(compute['computed'], 50) * 1e3:.1f} ms); cached: {len(latencies['cached'])}, "
        f"p50 {percentile(latencies['cached'], 50) * 1e3:.0f} ms (lookup {percentile(compute['cached'], 50) * 1e3:.2f}"
        f" ms); meanwhile {states_during} states and {spectra_during} spectra received"
    )
