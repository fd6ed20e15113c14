"""End to end: the README's main job, checked against the offline analysis and read back from its bag."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from rosbags.highlevel import AnyReader

ROOT = Path(__file__).resolve().parents[1]
TETHER = str(Path(sys.executable).with_name("tether"))


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    """The demo started from a folder outside the repository (the scenario comes from the installed
    config), on the exported ROS_DOMAIN_ID (the test kit exports one for the session)."""
    out = tmp_path_factory.mktemp("demo")
    elsewhere = tmp_path_factory.mktemp("elsewhere")
    assert not elsewhere.is_relative_to(ROOT)
    result = subprocess.run(
        [TETHER, "demo", "--scenario", "paper_80km_1000kg", "--sim-duration-s", "8000", "--rate-factor", "1000",
         "--out", str(out), "--json"],
        capture_output=True, text=True, timeout=240, cwd=elsewhere,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr[-3000:]
    assert f"on ROS_DOMAIN_ID={os.environ['ROS_DOMAIN_ID']} " in result.stderr
    return json.loads(result.stdout)


def test_demo_verdict_matches_offline_eigen(demo):
    offline = subprocess.run(
        [TETHER, "eigen", "--length-km", "80", "--mass-kg", "1000", "--modes", "10", "--json"],
        capture_output=True,
        text=True,
        timeout=120,
    )  # the scenario's stencil and nodes (16 global Chebyshev nodes), N as --nodes auto chooses it
    expected = json.loads(offline.stdout)
    assert demo["stable"] == expected["stable"] is False
    assert demo["verdict"] == expected["verdict"] == "unstable" and demo["nodes"] == expected["nodes"]
    assert [m["kind"] for m in demo["modes"]] == [m["kind"] for m in expected["modes"]]
    for ours, theirs in zip(demo["modes"], expected["modes"], strict=True):
        assert ours["imag"] == pytest.approx(theirs["imag"], rel=1e-9)
        assert ours["real"] == pytest.approx(theirs["real"], rel=1e-6, abs=1e-12)


def test_demo_spectrum_shows_the_pendular_mode(demo):
    pendular = demo["modes"][0]["imag"]
    resolution = 2 * 3.141592653589793 / 8000
    assert min(abs(p - pendular) for p in demo["peaks_rad_s"]) < resolution


def test_demo_bag_opens_with_rosbags_and_counts_match(demo):
    bag = Path(demo["bag"])
    with AnyReader([bag]) as reader:
        counts = {}
        for connection, _, raw in reader.messages():
            reader.deserialize(raw, connection.msgtype)  # every message decodes
            counts[connection.topic] = counts.get(connection.topic, 0) + 1
    for topic in ("/tether/state", "/tether/config", "/tether/markers", "/clock", "/tether/stability"):
        assert counts.get(topic, 0) >= 1, topic
        assert counts[topic] == demo["topics"][topic]
    assert counts["/tether/state"] >= demo["states_received"]  # the sim waited for both: nothing missed


def test_demo_bag_decodes_with_foxglove_and_the_layout_resolves(demo):
    from .foxglove.test_replay import LAYOUT, RUN_TOPICS, node_checker

    files = sorted(Path(demo["bag"]).glob("*.mcap"))
    out = node_checker("decode", *files)
    assert set(out["topics"]) == RUN_TOPICS
    # a topic without messages (nothing commands the reel in the demo) has a channel, and no count
    assert all(t["decoded"] == t["messages"] == demo["topics"].get(name, 0) for name, t in out["topics"].items())
    assert node_checker("layout", LAYOUT, *files)["ok"]


def test_free_domain_ids_are_distinct_while_held():
    """Without an exported ROS_DOMAIN_ID the demo reserves one no other process holds (domain_coordinator)."""
    from tether_analysis.demo import free_domain_id

    with free_domain_id() as first, free_domain_id() as second:
        assert 1 <= first <= 100 and 1 <= second <= 100
        assert first != second
