"""The analysis node in-process: spectra from a live sim, the stability service, bad input."""

import math
import time

import numpy as np
import pytest
from rclpy.parameter import Parameter

from tether_analysis.core import analyse_auto
from tether_analysis.nodes.analysis import AnalysisNode
from tether_msgs.msg import Spectrum, StabilityReport, TetherState
from tether_msgs.srv import QueryStability
from tether_msgs_py import conversions, names
from tether_msgs_py.qos import LATCHED_QOS, STREAM_QOS
from tether_sim.config import MODEL_VARIANTS
from tether_sim.core import Discretization, TetherModel, TetherParameters
from tether_sim.nodes.sim import SimNode
from tether_sim.testing import call, wait_for


@pytest.fixture
def suite(graph):
    sim = graph.add(
        SimNode(
            context=graph.context,
            parameter_overrides=[
                Parameter("rate_factor", value=2000.0),
                Parameter("publish_rate_hz", value=20.0),
                Parameter("nodes", value=12),
            ],
        )
    )
    analysis = graph.add(
        AnalysisNode(
            context=graph.context,
            parameter_overrides=[Parameter("window_samples", value=128), Parameter("spectrum_rate_hz", value=5.0)],
        )
    )
    client_node = graph.node("client")
    client = client_node.create_client(QueryStability, names.STABILITY_SERVICE)
    wait_for(lambda: analysis.live_config is not None, what="the latched config")
    return sim, analysis, client_node, client


def test_spectra_flow_and_peak_at_the_pendular_frequency(graph, suite):
    spectra = []
    graph.node("spectra").create_subscription(Spectrum, names.SPECTRUM_TOPIC, spectra.append, STREAM_QOS)
    signals = {"y_l", "x_l", "z_l", "tension_shuttle"}
    wait_for(lambda: {s.signal for s in spectra} == signals, timeout_s=30, what="spectra")
    assert [s.unit for s in spectra if s.signal == "z_l"][-1] == "m"
    y = [s for s in spectra if s.signal == "y_l"][-1]
    assert y.unit == "m" and y.samples >= 128 and len(y.frequencies_rad_s) == len(y.amplitudes)
    pendular = 2.026e-3
    assert min(abs(f - pendular) for f in y.peak_frequencies_rad_s) < 2 * math.pi / y.window_s


def test_stability_query_live_config_matches_offline_and_is_cached(graph, suite):
    _, _, node, client = suite
    reports = []
    graph.node("reports").create_subscription(StabilityReport, names.STABILITY_TOPIC, reports.append, LATCHED_QOS)
    first = call(node, client, QueryStability.Request(use_live_config=True, modes=5))
    assert first.success and "computed" in first.message, first.message
    offline = analyse_auto(TetherModel(TetherParameters(), Discretization(12)), modes=5)  # no nodes override
    np.testing.assert_allclose(first.report.imag_rad_s, [m.imag_rad_s for m in offline.modes], rtol=1e-9)
    assert list(first.report.kinds) == [m.kind for m in offline.modes]
    assert list(first.report.planes) == [m.as_dict().get("plane", "in") for m in offline.modes]
    assert first.report.config.nodes == 12 and first.report.nodes == offline.nodes and not first.report.stable
    assert conversions.report_verdict(first.report) == offline.verdict == "unstable"
    assert list(first.report.resolved) == [m.resolved for m in offline.modes]
    second = call(node, client, QueryStability.Request(use_live_config=True, modes=5))
    assert "cached" in second.message and list(second.report.real_1_s) == list(first.report.real_1_s)
    wait_for(lambda: reports, what="latched report")


def test_queries_that_differ_in_pacing_only_are_answered_from_the_cache(suite):
    """The report is cached per model and mode count: the sim's pacing and integrator do not enter the key."""
    sim, analysis, node, client = suite
    first = call(node, client, QueryStability.Request(use_live_config=True, modes=4))
    assert first.success, first.message
    hits, misses = analysis.cache_hits, analysis.cache_misses
    pacing = [Parameter("rate_factor", value=500.0), Parameter("publish_rate_hz", value=5.0),
              Parameter("integrator", value="dop853")]  # fmt: skip
    assert all(r.successful for r in sim.set_parameters(pacing))
    wait_for(lambda: analysis.live_config.integrator == "dop853", what="the new live configuration")
    assert analysis.live_config.rate_factor == 500.0 and analysis.live_config.publish_rate_hz == 5.0
    second = call(node, client, QueryStability.Request(use_live_config=True, modes=4))
    assert second.success and "cached" in second.message, second.message
    assert (analysis.cache_hits, analysis.cache_misses) == (hits + 1, misses)
    assert list(second.report.real_1_s) == list(first.report.real_1_s)
    assert second.report.config.rate_factor == 500.0 and second.report.config.integrator == "dop853"
    physics = QueryStability.Request(
        use_live_config=True, override_names=["subsatellite_mass_kg"], override_values=[900.0], modes=4
    )
    for request in (physics, QueryStability.Request(use_live_config=True, modes=5)):
        answer = call(node, client, request)
        assert answer.success and "computed" in answer.message, answer.message
    assert (analysis.cache_hits, analysis.cache_misses) == (hits + 1, misses + 2)


def test_overrides_and_variants(suite):
    _, _, node, client = suite
    request = QueryStability.Request(
        use_live_config=False, override_names=["length_m", "subsatellite_mass_kg", "damping_kg_s"],
        override_values=[40e3, 250.0, 2.0], modes=16,
    )  # fmt: skip
    answer = call(node, client, request)
    assert answer.success and answer.report.stable, answer.message  # Table 3: 40 km / 250 kg / c = 2 decays
    assert "longitudinal" in answer.report.kinds  # in 3-D, out-of-plane modes lie between the in-plane ones
    assert set(answer.report.planes) == {"in", "out"}
    massless = call(node, client, QueryStability.Request(use_live_config=True, variant="massless", modes=2))
    assert massless.success and len(massless.report.kinds) == 2
    for name, variant in MODEL_VARIANTS.items():
        answer = call(node, client, QueryStability.Request(use_live_config=True, variant=name, modes=2))
        assert answer.success, answer.message
        assert {k: getattr(answer.report.config, k) for k in variant.flags} == variant.flags


@pytest.mark.parametrize(
    ("request_fields", "reason"),
    [
        ({"override_names": ["subsatellite_mass_kg"], "override_values": [-1.0]}, "must be > 0"),
        ({"override_names": ["length_m"], "override_values": [math.inf]}, "must be finite"),
        ({"override_names": ["warp_factor"], "override_values": [9.0]}, "warp_factor"),
        ({"override_names": ["nodes"], "override_values": [12.5]}, "nodes: must be an integer"),
        ({"override_names": ["length_m", "nodes"], "override_values": [1.0]}, "1 values for 2 names"),
        ({"variant": "tethered_balloon"}, "variant: must be one of"),
        ({"reading": "literal"}, "reading: must be one of"),
        ({"modes": 100000}, "modes: at most"),
    ],
)
def test_bad_queries_answer_with_a_reason(suite, request_fields, reason):
    _, _, node, client = suite
    answer = call(node, client, QueryStability.Request(use_live_config=True, **request_fields))
    assert not answer.success and reason in answer.message, answer.message
    assert call(node, client, QueryStability.Request(use_live_config=True, modes=1)).success  # still serving


def test_concurrent_queries_are_all_answered_while_spectra_flow(graph, suite):
    _, analysis, _, client = suite
    spectra = []
    graph.node("spectra2").create_subscription(Spectrum, names.SPECTRUM_TOPIC, spectra.append, STREAM_QOS)
    wait_for(client.service_is_ready, what="service")
    wait_for(lambda: spectra, timeout_s=30, what="a first spectrum")
    start = time.monotonic()
    futures = [
        client.call_async(
            QueryStability.Request(use_live_config=True, override_names=["nodes"], override_values=[float(n)], modes=3)
        )
        for n in (60, 70, 80, 90, 100, 110)
    ]
    received_before = len(spectra)
    wait_for(lambda: all(f.done() for f in futures), timeout_s=120, what="six answers")
    window = time.monotonic() - start
    assert all(f.result().success for f in futures)
    # the spectra kept flowing during the queries (at 5 Hz; the window is seconds long)
    assert window > 0.5 and len(spectra) > received_before, (window, len(spectra) - received_before)
    assert analysis.states_received > 0


def test_rejects_non_finite_states(graph, suite):
    _, analysis, _, _ = suite
    publisher = graph.node("bad_sim").create_publisher(TetherState, names.STATE_TOPIC, STREAM_QOS)
    arrays = {k: np.full(12, np.nan) for k in ("s0", "x", "y", "u", "v", "tension", "strain")}
    wait_for(lambda: publisher.get_subscription_count() > 0, what="analysis subscription")
    before = analysis.states_rejected
    publisher.publish(conversions.state_to_msg(time.time(), arrays))
    wait_for(lambda: analysis.states_rejected > before, what="the rejection")
