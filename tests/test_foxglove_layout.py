"""The Foxglove layout in config/ references only topics and fields that the suite publishes."""

import json
import re
from pathlib import Path

from tether_msgs.msg import Spectrum, TetherState
from tether_msgs_py import names
from tether_msgs_py.topics import TOPICS

LAYOUT = Path(__file__).resolve().parents[1] / "config" / "foxglove_layout.json"
FIELDS = {
    names.STATE_TOPIC: TetherState,
    names.SPECTRUM_TOPIC: Spectrum,
}


def _topic_paths(node):
    if isinstance(node, dict):
        for key, value in node.items():
            if isinstance(key, str) and key.startswith("/"):
                yield key
            yield from _topic_paths(value)
    elif isinstance(node, list):
        for value in node:
            yield from _topic_paths(value)
    elif isinstance(node, str) and node.startswith("/"):
        yield node


def test_layout_topics_are_published_by_the_suite():
    layout = json.loads(LAYOUT.read_text(encoding="utf-8"))
    published = {"/" + t.name.lstrip("/") for t in TOPICS} | {"/" + names.SCENE_TOPIC.lstrip("/")}
    paths = list(_topic_paths(layout["configById"]))
    assert paths, "the layout references no topic"
    for path in paths:
        topic = re.match(r"(/[A-Za-z0-9_/]+?)(?=[.{]|$)", path).group(1)
        assert topic in published, path
        field = re.search(r"\}?\.([a-z_]+)", path[len(topic) :])
        if field and topic.lstrip("/") in FIELDS:
            assert field.group(1) in FIELDS[topic.lstrip("/")].get_fields_and_field_types(), path


def test_layout_panels_are_all_placed():
    layout = json.loads(LAYOUT.read_text(encoding="utf-8"))
    placed = set(re.findall(r'"([A-Za-z0-9]+![a-z]+)"', json.dumps(layout["layout"])))
    assert placed == set(layout["configById"])
