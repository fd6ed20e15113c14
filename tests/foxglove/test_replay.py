"""Recordings read by Foxglove's own decoders (tests/foxglove/check.mjs, Node.js): a real run of the
suite, a bag written in-process with known values, and a bag whose recorder was killed.

check.mjs reads MCAP with @mcap/core (indexed when there is a summary, streaming otherwise), parses
ros2msg schemas with @foxglove/rosmsg and decodes CDR with @foxglove/rosmsg2-serialization, and
protobuf with protobufjs; it also resolves the layout's message paths with Foxglove's semantics.
"""

from __future__ import annotations

import json
import shutil
import signal
import subprocess
import time
from pathlib import Path

import pytest
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from mcap.reader import make_reader
from rclpy.serialization import deserialize_message
from rosbags.rosbag2 import Reader as RosbagsReader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from tether_msgs.msg import ReelCommand, TetherState
from tether_msgs_py import names, schemas
from tether_msgs_py.qos import STREAM_QOS
from tether_sim.recording.bag import BagWriter, ProtobufTopic
from tether_sim.recording.scene import colormap, tether_scene
from tether_sim.testing import PROCESS_TIMEOUT_S, Graph, Suite, read_bag, reel_command, wait_for

from ..tether_sim.recording.support import read_streaming
from ..tether_sim.recording.test_bag import CHATTER, CONFIG, NODES, SCENE, STATE, WRENCH, make_state, write_bag

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
CHECK = HERE / "check.mjs"
LAYOUT = ROOT / "config" / "foxglove_layout.json"
SCENARIO = ROOT / "config" / "scenarios" / "paper_80km_1000kg.yaml"
REEL = "/" + names.REEL_COMMAND_TOPIC
#: Every topic a run records: the contract's nine and the scene.
RUN_TOPICS = {
    "/tether/state", "/tether/config", "/tether/markers", "/tether/shuttle_wrench", "/tether/spectrum",
    "/tether/stability", "/clock", "/diagnostics", "/tether/reel_command", "/tether/scene",
}  # fmt: skip


def node_checker(*args: str | Path, expect_ok: bool = True) -> dict:
    node = shutil.which("node")
    assert node, "node (>= 20) is not installed: scripts/setup.sh needs it"
    modules = HERE / "node_modules" / "@mcap" / "core"
    assert modules.is_dir(), "tests/foxglove/node_modules is missing: run scripts/setup.sh"
    result = subprocess.run([node, str(CHECK), *map(str, args)], capture_output=True, text=True, timeout=300)
    assert result.returncode in (0, 1), result.stderr[-3000:]
    out = json.loads(result.stdout)
    if expect_ok:
        problems = {t: v["errors"] for t, v in out.get("topics", {}).items() if v["errors"]}
        problems |= {r["path"]: r["problems"] for r in out.get("references", []) if r["problems"]}
        assert out["ok"] and result.returncode == 0, (problems, out.get("xy"))
    return out


def mcap_files(bag: Path) -> list[Path]:
    return sorted(bag.glob("*.mcap"))


def python_counts(path: Path) -> dict[str, int]:
    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
    return {summary.channels[c].topic: n for c, n in summary.statistics.channel_message_counts.items()}


def stamp_ns(stamp: dict) -> int:
    """A time as Foxglove decodes it ({sec, nanosec}), in ns."""
    return int(stamp["sec"]) * 1_000_000_000 + int(stamp["nanosec"])


def nanoseconds(stamp) -> int:
    """A builtin_interfaces/Time as rclpy gives it, in ns."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


# ---------------------------------------------------------------------------------- a real run


#: The reel command published during the run: recorded and decoded like every other message.
REEL_COMMAND = {"mode": "tension", "value": 350.0, "max_rate_m_s": 2.5, "max_tension_n": 800.0}


@pytest.fixture(scope="module")
def run_bag(tmp_path_factory, ros_domain_id):
    """sim + analysis + recorder as processes (the test kit's Suite, as `tether demo` starts them), a
    reel command, one stability query, a few spectra of y_l, all of them in the recorder's count (its
    status line: the analysis node's publishers may be discovered by the recorder after the client on a
    loaded machine); the recorder stopped with SIGINT. The bag folder."""
    with Graph() as graph, Suite(
        graph,
        record={"chunk_size": 16384, "status_period_s": 0.2},
        bag_dir=tmp_path_factory.mktemp("run"),
        analysis={"window_samples": 64, "sample_interval_s": 10.0, "spectrum_rate_hz": 4.0},
        sim={"rate_factor": 500.0, "publish_rate_hz": 20.0},
        sim_args=["--params-file", str(SCENARIO)],
    ) as suite:
        suite.wait_for_state()
        # its subscribers are the sim and the recorder: wait for both (with one, the sim's, the recorder could miss it)
        suite.publish_reel_command(reel_command(**REEL_COMMAND), subscribers=2)
        answer = suite.query_stability(modes=10)
        assert answer.success, answer.message
        suite.wait(
            lambda: sum(m.signal == "y_l" for m in suite.spectra) >= 3 and suite.reports, "spectra of y_l and a report"
        )
        analysed = (f"/{names.SPECTRUM_TOPIC}=", f"/{names.STABILITY_TOPIC}=")
        suite.recorder.wait_line(lambda line: all(t in line for t in analysed), "spectra and a report recorded")
        return suite.stop_recording()


def test_every_message_of_a_run_decodes_with_foxglove(run_bag, report):
    files = mcap_files(run_bag)
    assert [f.name for f in files] == ["run_0.mcap", "run_foxglove.mcap"]
    out = node_checker("decode", *files, "--dump", "/tether/state", "--dump", "/tether/scene", "--dump", REEL)
    assert [f["mode"] for f in out["files"]] == ["indexed", "indexed"]
    topics = out["topics"]
    assert set(topics) == RUN_TOPICS
    expected = python_counts(files[0]) | python_counts(files[1])
    for topic, entry in topics.items():
        assert entry["messages"] == entry["decoded"] == expected[topic] >= 1, (topic, entry)
    assert topics[SCENE]["schema"] == "foxglove.SceneUpdate" and topics[SCENE]["messageEncoding"] == "protobuf"
    assert all(t["schemaEncoding"] == "ros2msg" for name, t in topics.items() if name != SCENE)

    # the decoded values are what the Python side published: rclpy's reading of the same bytes
    with files[0].open("rb") as f:
        published = [deserialize_message(m.data, TetherState) for _, _, m in make_reader(f).iter_messages([STATE])]
    dumped = [d["message"] for d in out["dumps"][STATE]]
    assert len(dumped) == len(published) == expected[STATE]
    nodes = len(published[0].x)
    for theirs, ours in zip(dumped, published, strict=True):
        assert theirs["x"] == list(ours.x) and theirs["y"] == list(ours.y)
        # out of the orbit plane: present, one entry per node, as published
        assert len(theirs["z"]) == len(theirs["w"]) == nodes == len(ours.x)
        assert theirs["z"] == list(ours.z) and theirs["w"] == list(ours.w)
        assert theirs["tension"] == list(ours.tension) and theirs["step_count"] == ours.step_count
        assert stamp_ns(theirs["header"]["stamp"]) == nanoseconds(ours.header.stamp)
        assert theirs["header"]["frame_id"] == ours.header.frame_id
    (command,) = [d["message"] for d in out["dumps"][REEL]]
    sent = reel_command(**REEL_COMMAND)
    assert command["mode"] == ReelCommand.MODE_TENSION == sent.mode
    assert {k: command[k] for k in ("value", "max_rate_m_s", "max_acceleration_m_s2", "min_tension_n",
                                    "max_tension_n")} == {"value": 350.0, "max_rate_m_s": 2.5,
                                                          "max_acceleration_m_s2": 0.0, "min_tension_n": 0.0,
                                                          "max_tension_n": 800.0}  # fmt: skip
    assert stamp_ns(command["header"]["stamp"]) in {nanoseconds(s.header.stamp) for s in published}  # sim time
    by_stamp = {nanoseconds(s.header.stamp): s for s in published}
    scenes = [d["message"] for d in out["dumps"][SCENE]]
    assert len(scenes) == len(published)
    for scene in scenes:
        entity = scene["entities"][0]
        state = by_stamp[int(entity["timestamp"]["sec"]) * 1_000_000_000 + int(entity["timestamp"]["nsec"])]
        points = entity["lines"][0]["points"]
        assert [p["x"] for p in points] == list(state.x) and [p["y"] for p in points] == list(state.y)
        assert [p["z"] for p in points] == list(state.z)
        colors = [(c["r"], c["g"], c["b"], c["a"]) for c in entity["lines"][0]["colors"]]
        assert colors == [tuple(row) for row in colormap(state.tension)]  # coloured by tension
        assert len(set(colors)) > 1
    # rosbags, with the definitions the bag carries: the same states, z and w included
    store = get_typestore(Stores.EMPTY)
    with RosbagsReader(run_bag) as reader:
        for connection in reader.connections:
            store.register(get_types_from_msg(connection.msgdef.data, connection.msgtype))
        states = [(c, raw) for c, _, raw in reader.messages() if c.topic == STATE]
        assert {c.msgtype for c, _ in states} == {"tether_msgs/msg/TetherState"}
        assert {c.digest for c, _ in states} == {schemas.type_hash("tether_msgs/msg/TetherState")}
        decoded = [store.deserialize_cdr(raw, c.msgtype) for c, raw in states]
    assert len(decoded) == len(published)
    for theirs, ours in zip(decoded, published, strict=True):
        assert theirs.z.size == theirs.w.size == nodes
        assert list(theirs.z) == list(ours.z) and list(theirs.x) == list(ours.x)
    report(f"run: {sum(t['messages'] for t in topics.values())} messages on {len(topics)} channels, all decoded")


def test_the_kit_reads_the_run_back(run_bag):
    bag = read_bag(run_bag)
    assert bag.counts == python_counts(run_bag / "run_0.mcap")  # every topic of the storage file, none empty
    (command,) = bag.messages(REEL)
    assert (command.mode, command.value, command.max_tension_n) == (ReelCommand.MODE_TENSION, 350.0, 800.0)
    states = [deserialize_message(raw, TetherState) for raw in bag.raw(STATE)]
    assert [s.step_count for s in states] == [m.step_count for m in bag.messages(STATE)]


def test_the_layout_resolves_on_a_run(run_bag, report):
    out = node_checker("layout", LAYOUT, *mcap_files(run_bag))
    refs = {(r["panel"], r["path"]): r for r in out["references"]}
    numeric = [r for r in refs.values() if r["want"] == "numbers"]
    assert len(numeric) >= 4
    for r in numeric:
        assert r["leafType"] in ("float64", "float32") and r["matchedMessages"] >= 1 and r["values"] >= 1, r
    spectrum = [r for r in numeric if r["path"].startswith("/tether/spectrum")]
    assert spectrum and all(r["values"] > r["matchedMessages"] for r in spectrum)  # whole arrays, filtered
    scene = refs[("3D!tether", "/tether/scene")]
    assert scene["schema"] == "foxglove.SceneUpdate" and scene["visible"] and scene["frame"] == "tether_orbit"
    assert out["xy"] == []
    # the spectrum is drawn from the latest message (frequency against amplitude), not accumulated
    layout = json.loads(LAYOUT.read_text(encoding="utf-8"))
    assert layout["configById"]["Plot!spectrum"]["xAxisVal"] == "currentCustom"
    assert refs[("RawMessages!stability", "/tether/stability")]["leafType"] == "message"
    report(
        "layout: "
        + ", ".join(f"{r['path']} -> {r['values']} values in {r['matchedMessages']}/{r['messages']}" for r in numeric)
    )


def test_the_layout_check_refuses_wrong_paths(run_bag, tmp_path):
    layout = json.loads(LAYOUT.read_text(encoding="utf-8"))
    bad = {
        "/tether/state.tensions[0]": "has no field tensions",
        "/tether/state.header[0]": "not an array",
        "/tether/state.header.frame_id": "not a number",
        '/tether/spectrum{signal=="no such signal"}.amplitudes[:]': "resolves to nothing",
        "/tether/state.x[999]": "resolves to nothing",
        "/tether/nothing.x[0]": "is in no file",
        "/tether/state.x[": "not a message path",
    }
    layout["configById"] = {
        "Plot!bad": {"paths": [{"value": path} for path in bad]},
        "Plot!xbad": {
            "paths": [{"value": "/tether/state.x[:]"}],
            "xAxisVal": "timestamp",
            "xAxisPath": {"value": "/tether/state.y[0]"},
        },
        "3D!bad": {"topics": {"/tether/state": {"visible": True}}},
        "RawMessages!bad": {"topicPath": "/tether/config", "expansion": "auto"},
        "3D!elsewhere": {"followTf": "elsewhere", "topics": {"/tether/scene": {"visible": True}}},
    }
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(layout), encoding="utf-8")
    out = node_checker("layout", path, *mcap_files(run_bag), expect_ok=False)
    assert not out["ok"]
    problems = {r["path"]: " ".join(r["problems"]) for r in out["references"]}
    for bad_path, why in bad.items():
        assert why in problems[bad_path], (bad_path, problems[bad_path])
    assert "not one the 3D panel draws" in problems["/tether/state"]
    assert 'expansion auto is not "all"' in problems["/tether/config"]
    assert "drawn in frames tether_orbit, the panel follows elsewhere" in problems["/tether/scene"]
    assert out["xy"] == [
        "Plot!xbad: an xAxisPath is ignored unless xAxisVal is custom or currentCustom",
        "Plot!xbad: 1 x values but 16 y values in one message",  # the scenario has 16 nodes,
    ]


def test_message_path_semantics_follow_foxglove():
    """The evaluator against the examples of Foxglove's message path documentation (node --test)."""
    node = shutil.which("node")
    assert node, "node (>= 20) is not installed"
    result = subprocess.run(
        [node, "--test", str(HERE / "messagePath.test.mjs")], capture_output=True, text=True, timeout=120
    )
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-2000:]
    assert "# fail 0" in result.stdout


# ---------------------------------------------------------------------------------- known values


def test_known_values_round_trip_through_foxglove(tmp_path):
    writer, _ = write_bag(tmp_path, 30)
    dumps = [a for topic in (STATE, SCENE, CONFIG, WRENCH, CHATTER) for a in ("--dump", topic)]
    out = node_checker("decode", writer.mcap_path, writer.foxglove_path, *dumps)
    assert {t: v["decoded"] for t, v in out["topics"].items()} == {
        STATE: 30, SCENE: 30, CONFIG: 1, WRENCH: 15, CHATTER: 3
    }
    states = out["dumps"][STATE]
    assert len(states) == 30
    for k, entry in enumerate(states):
        expected = make_state(k)
        message = entry["message"]
        assert message["x"] == list(expected.x) and message["y"] == list(expected.y)
        assert message["z"] == list(expected.z) and message["w"] == list(expected.w) and len(message["z"]) == NODES
        assert message["tension"] == list(expected.tension) and message["s0"] == list(expected.s0)
        assert message["jacobi_integral"] == "NaN" and message["step_count"] == k
        assert message["header"]["stamp"] == {"sec": k, "nanosec": 500}
        assert message["header"]["frame_id"] == "tether_orbit"
        assert int(entry["publishTime"]) == int(entry["logTime"]) - 1000
    config = out["dumps"][CONFIG][0]["message"]
    assert (config["scenario"], config["length_m"], config["nodes"]) == ("unit", 80e3, NODES)
    assert [d["message"]["wrench"]["force"]["x"] for d in out["dumps"][WRENCH]] == [float(k) for k in range(0, 30, 2)]
    assert [d["message"]["data"] for d in out["dumps"][CHATTER]] == ["hello 0", "hello 1", "hello 2"]
    entity = out["dumps"][SCENE][7]["message"]["entities"][0]
    assert [p["x"] for p in entity["lines"][0]["points"]] == list(make_state(7).x)
    assert [p["z"] for p in entity["lines"][0]["points"]] == list(make_state(7).z)
    assert len(entity["lines"][0]["points"]) == NODES
    # google.protobuf.Timestamp read as Foxglove reads it: {sec, nsec} (the state's log time, 8 ms)
    assert entity["timestamp"] == {"sec": 1_700_000_000, "nsec": 8_000_000}


def test_a_scene_off_foxglove_schema_is_reported(tmp_path):
    """The scene must conform to foxglove.SceneUpdate as @foxglove/schemas defines it."""
    writer = BagWriter(tmp_path, "bad", [ProtobufTopic(SCENE, SceneUpdate)])
    good = tether_scene([0.0, 1.0], [0.0, 1.0], [1.0, 2.0], 0, "f")
    bad = tether_scene([0.0, 1.0], [0.0, 1.0], [1.0, 2.0], 1, "f")
    bad.entities[0].lines[0].type = 7  # proto3 enums are open: it serializes, Foxglove has no line type 7
    writer.write(SCENE, good.SerializeToString(), 1)
    writer.write(SCENE, bad.SerializeToString(), 2)
    writer.close()
    out = node_checker("decode", writer.foxglove_path, expect_ok=False)
    entry = out["topics"][SCENE]
    assert not out["ok"] and entry["messages"] == 2 and entry["decoded"] == 1
    assert entry["errors"] == [
        "message 2 of /tether/scene: foxglove.SceneUpdate.entities[0].lines[0].type = 7 is not one of "
        "LINE_STRIP, LINE_LOOP, LINE_LIST"
    ]


# ---------------------------------------------------------------------------------- a killed recorder


def test_a_bag_cut_by_sigkill_decodes_in_streaming_mode(graph, processes, tmp_path, report):
    node = graph.node("killed_feeder")
    publisher = node.create_publisher(TetherState, names.STATE_TOPIC, STREAM_QOS)
    recorder = processes(
        "tether_sim", "record", "-p", f"out_dir:={tmp_path}", "-p", "bag_name:=cut", "-p", "chunk_size:=4096",
        "-p", "topics:=['tether/state']", "-p", "status_period_s:=0.05",
    )  # fmt: skip
    recorder.wait_line(lambda line: "recording" in line, "the start line")
    wait_for(lambda: publisher.get_subscription_count() > 0, PROCESS_TIMEOUT_S, "the recorder's subscription")
    sent = 120
    for k in range(sent):
        publisher.publish(make_state(k))
        if k % 20 == 19:
            wait_for(lambda k=k: f"{STATE}={k + 1}" in recorder.output, PROCESS_TIMEOUT_S, f"{k + 1} states recorded")
    time.sleep(0.2)
    assert recorder.stop(signal.SIGKILL) == -signal.SIGKILL
    bag = tmp_path / "cut"
    files = mcap_files(bag)
    out = node_checker("decode", *files, "--dump", STATE, "--dump", SCENE)
    assert [f["mode"] for f in out["files"]] == ["streaming", "streaming"]
    assert not any(f["complete"] for f in out["files"])
    assert all("Expected MCAP magic" in f["why"] for f in out["files"])  # no footer: the indexed reader refuses
    recovered = out["dumps"][STATE]
    assert len(recovered) == sum(1 for topic, _ in read_streaming(files[0]) if topic == STATE)
    assert 0 < len(recovered) < sent  # the open chunk is lost, the rest reads
    for entry in recovered:
        message = entry["message"]
        expected = make_state(message["step_count"])
        assert message["x"] == list(expected.x) and message["tension"] == list(expected.tension)
        assert stamp_ns(message["header"]["stamp"]) == nanoseconds(expected.header.stamp)
    assert [e["message"]["step_count"] for e in recovered] == list(range(len(recovered)))
    assert len(out["dumps"].get(SCENE, [])) == out["topics"][SCENE]["decoded"] >= 1
    scenes = out["topics"][SCENE]["decoded"]
    report(f"SIGKILL after {sent} states: {len(recovered)} states and {scenes} scenes decode in streaming mode")
