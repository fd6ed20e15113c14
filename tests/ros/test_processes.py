"""The executables started the way `ros2 run` finds them, talking over DDS on loopback."""

from tether_msgs.msg import Spectrum, TetherState
from tether_msgs.srv import QueryStability
from tether_msgs_py import names
from tether_msgs_py.qos import STREAM_QOS

from .harness import Graph, call, wait_for


def test_sim_and_analysis_processes_serve_a_client(processes):
    sim = processes("tether_sim", "sim", "-p", "rate_factor:=1000.0", "-p", "nodes:=12", "-p", "publish_rate_hz:=20.0")
    analysis = processes("tether_analysis", "analysis", "-p", "window_samples:=64", "-p", "spectrum_rate_hz:=4.0")
    graph = Graph()
    try:
        node = graph.node("client")
        states, spectra = [], []
        node.create_subscription(TetherState, names.STATE_TOPIC, states.append, STREAM_QOS)
        node.create_subscription(Spectrum, names.SPECTRUM_TOPIC, spectra.append, STREAM_QOS)
        wait_for(lambda: len(states) >= 5, timeout_s=20, what="state from the sim process")
        client = node.create_client(QueryStability, names.STABILITY_SERVICE)
        answers = []

        def live_answer() -> bool:  # the analysis may be asked before the latched config reached it
            answers.append(call(node, client, QueryStability.Request(use_live_config=True, modes=3), timeout_s=30))
            assert answers[-1].success or "no configuration received" in answers[-1].message, answers[-1].message
            return answers[-1].success

        wait_for(live_answer, timeout_s=30, what="a live stability answer")
        answer = answers[-1]
        assert answer.report.config.nodes == 12, answer.message
        assert list(answer.report.kinds) == ["pendular", "transverse", "longitudinal"]
        wait_for(lambda: spectra, timeout_s=30, what="spectra from the analysis process")
    finally:
        graph.close()
    assert sim.alive() and analysis.alive()  # both still running


def test_sim_refuses_a_bad_parameter_file_at_start_up(processes, tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("tether_sim:\n  ros__parameters:\n    subsatellite_mass_kg: -3.0\n", encoding="utf-8")
    sim = processes("tether_sim", "sim", "--params-file", str(bad))
    assert sim.wait_exit(timeout_s=30) == 2
    assert "subsatellite_mass_kg: must be > 0" in sim.output
