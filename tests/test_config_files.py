"""The node parameter files in config/ name their nodes and only parameters those nodes declare."""

from pathlib import Path

import pytest
import rclpy
import yaml
from rclpy.parameter import Parameter

from tether_analysis.nodes.analysis import AnalysisNode
from tether_sim.nodes.record import RecordNode
from tether_sim.nodes.sim import SimNode

CONFIG = Path(__file__).resolve().parents[1] / "config"
NODES = {"sim.yaml": SimNode, "analysis.yaml": AnalysisNode, "record.yaml": RecordNode}


@pytest.mark.parametrize("name", sorted(NODES))
def test_parameter_file_matches_its_node(name, tmp_path):
    document = yaml.safe_load((CONFIG / name).read_text(encoding="utf-8"))
    (section,) = document
    values = document[section]["ros__parameters"]
    if name == "record.yaml":
        values = {**values, "out_dir": str(tmp_path)}
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        node = NODES[name](context=context, parameter_overrides=[Parameter(k, value=v) for k, v in values.items()])
        assert node.get_name() == section
        for key, value in values.items():
            assert node.has_parameter(key), key
            assert node.get_parameter(key).value == value
        node.destroy_node()
    finally:
        rclpy.shutdown(context=context)
