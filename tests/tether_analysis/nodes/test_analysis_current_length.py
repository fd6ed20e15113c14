"""The stability service at the current length: live queries analyse the latest state's unstretched length."""

from dataclasses import replace

import numpy as np
import pytest

from tether_analysis.core import analyse_auto
from tether_analysis.nodes.analysis import AnalysisNode
from tether_msgs.msg import TetherConfig, TetherState
from tether_msgs.srv import QueryStability
from tether_msgs_py import conversions, names
from tether_msgs_py.qos import LATCHED_QOS, STREAM_QOS
from tether_sim.config import RunConfig
from tether_sim.core import Discretization, ModelOptions, TetherModel, TetherParameters
from tether_sim.testing import call, wait_for

NODES = 8
MODES = 4


@pytest.fixture
def fed(graph):
    """The analysis node, fed a planar 8-node configuration at the default 80 km by hand, and a state publisher."""
    analysis = graph.add(AnalysisNode(context=graph.context))
    feeder = graph.node("feeder")
    config = feeder.create_publisher(TetherConfig, names.CONFIG_TOPIC, LATCHED_QOS)
    config.publish(conversions.config_to_msg(RunConfig().with_values({"nodes": NODES, "planar": True}).to_mapping()))
    states = feeder.create_publisher(TetherState, names.STATE_TOPIC, STREAM_QOS)
    client_node = graph.node("client")
    client = client_node.create_client(QueryStability, names.STABILITY_SERVICE)
    wait_for(lambda: analysis.live_config is not None, what="the latched config")
    wait_for(lambda: states.get_subscription_count() > 0, what="the analysis subscription")
    clock = iter(range(1, 1000))

    def feed(length_m: float) -> None:
        """One state of the given unstretched length, taken by the analysis node."""
        s0 = np.linspace(0.0, max(length_m, 1.0), NODES)
        arrays = {"s0": s0, "x": s0, "y": np.zeros(NODES), "u": np.zeros(NODES), "v": np.zeros(NODES),
                  "tension": np.full(NODES, 100.0), "strain": np.full(NODES, 1e-4)}  # fmt: skip
        taken = analysis.states_received
        states.publish(conversions.state_to_msg(float(next(clock)), arrays, step_count=taken, length_m=length_m))
        wait_for(lambda: analysis.states_received > taken, what="the state taken")

    return analysis, feed, lambda request: call(client_node, client, request)


def offline(length_m: float) -> list[float]:
    parameters = replace(TetherParameters(), length_m=length_m)
    model = TetherModel(parameters, Discretization(NODES), ModelOptions(planar=True))
    return [m.imag_rad_s for m in analyse_auto(model, modes=MODES).modes]  # no nodes override: --nodes auto


def test_live_queries_analyse_the_latest_state_length(fed):
    analysis, feed, query = fed
    live = QueryStability.Request(use_live_config=True, modes=MODES)
    feed(40e3)
    first = query(live)
    assert first.success and "at l = 40.000 km (the current length)" in first.message, first.message
    assert first.report.config.length_m == 40e3 and analysis.live_config.parameters.length_m == 80e3
    np.testing.assert_allclose(first.report.imag_rad_s, offline(40e3), rtol=1e-9)
    feed(12_345.0)
    second = query(live)
    assert second.success and "computed" in second.message and "at l = 12.345 km" in second.message, second.message
    np.testing.assert_allclose(second.report.imag_rad_s, offline(12_345.0), rtol=1e-9)
    assert second.report.config.length_m == 12_345.0
    feed(0.0)  # a publisher that does not know the length: the last known one stays
    again = query(live)
    assert "cached" in again.message and "at l = 12.345 km" in again.message, again.message
    assert list(again.report.imag_rad_s) == list(second.report.imag_rad_s)


def test_a_length_override_wins_and_defaults_ignore_the_state(fed):
    _, feed, query = fed
    feed(40e3)
    override = query(QueryStability.Request(use_live_config=True, override_names=["length_m"], override_values=[20e3],
                                            modes=MODES))  # fmt: skip
    assert override.success and "at l = 20.000 km (the length override)" in override.message, override.message
    np.testing.assert_allclose(override.report.imag_rad_s, offline(20e3), rtol=1e-9)
    defaults = query(QueryStability.Request(use_live_config=False, modes=1))
    assert defaults.success and "at l = 80.000 km (the default length)" in defaults.message, defaults.message
    assert defaults.report.config.length_m == 80e3


def test_before_any_state_the_configured_length(fed):
    _, _, query = fed
    answer = query(QueryStability.Request(use_live_config=True, modes=MODES))
    assert answer.success and "at l = 80.000 km (the configured length)" in answer.message, answer.message
    np.testing.assert_allclose(answer.report.imag_rad_s, offline(80e3), rtol=1e-9)


def test_a_current_length_the_model_refuses_answers_with_the_reason(fed):
    _, feed, query = fed
    feed(500e3)  # longer than the 200 km altitude less the 80 km the tip must keep
    answer = query(QueryStability.Request(use_live_config=True, modes=MODES))
    assert not answer.success and answer.message.startswith("length_m"), answer.message
