"""`ros2 run tether_sim record`: records the suite's topics to a rosbag2 bag (MCAP storage).

Subscribes raw (the serialized CDR bytes straight from the middleware, never re-serialized) to the
selected topics and writes them with the receive time (the middleware's reception timestamp, ns) as
log time and the publisher's source timestamp as publish time. Topics of the contract are subscribed
at once with the contract's QoS (transient local for the latched ones, so a recorder that starts late
still gets the last configuration and stability report); any other topic is subscribed once it
appears in the graph, with the type the graph reports, the definition of the installed interface and
a QoS that every publisher can serve (reliable and transient local only if all of them offer it), as
``ros2 bag record`` does. Each channel, and metadata.yaml, carries the QoS that the publishers
actually offer (``get_publishers_info_by_topic``), taken when the topic's first message arrives.
From each tether state it also writes a foxglove SceneUpdate on the channel ``<namespace>/tether/scene``
(beside the state topic) for Foxglove's 3D panel, into the bag's ``<bag_name>_foxglove.mcap`` (see
``tether_sim.recording.bag``: rosbag2 readers refuse a protobuf channel in the storage file). Open
both MCAP files in Foxglove.

Run: ``ros2 run tether_sim record --ros-args -p out_dir:=bags -p bag_name:=run1``; stop with Ctrl-C.

Parameters: ``out_dir`` (default ./bags), ``bag_name`` (default tether_<UTC time>; a plain folder
name of at most 241 bytes), ``topics`` (default every topic of the contract; any topic name may be
given), ``chunk_size`` (bytes of the MCAP chunks, 1 KiB to 64 MiB: a SIGKILL loses at most one chunk),
``scene`` (default true), ``status_period_s`` (a progress line with the counts so far; 0 = none, else
0.01 s to 1 day).

SIGINT and SIGTERM finish the bag (summary, index, then metadata.yaml with the counts) and exit 0; the
executable catches them from its first line (``tether_sim.nodes.signals``), so a signal during
start-up stops it cleanly too. The node polls the stop flag between short waits, so it never hangs
on a signal. A killed recording has no metadata.yaml (never one that says 0 messages):
``tether bag reindex DIR`` finishes it. An existing bag is never overwritten; a bad parameter or a
file system fault (a full disk, a read-only folder, a name too long) exits with status 2 and one
line ``record: error: <reason>`` (an unknown parameter or one outside its bounds too: the parameters
are fixed at start-up); a bag cut by a fault is left cut, never finished as if whole.
"""

from __future__ import annotations

import functools
import importlib
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import rclpy
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock as RosClock
from rclpy.clock import ClockType
from rclpy.exceptions import ParameterException
from rclpy.executors import SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rclpy.signals import SignalHandlerOptions

from tether_msgs.msg import TetherState
from tether_msgs_py import conversions, names, schemas
from tether_msgs_py.topics import TOPICS

from ..recording.bag import (
    DEFAULT_CHUNK_SIZE,
    BagError,
    BagWriter,
    ProtobufTopic,
    RosTopic,
    default_bag_name,
    qos_profile_dict,
    validate_bag_name,
)
from ..recording.scene import tether_scene
from . import params
from .serving import exit_now
from .signals import StopRequest, install_stop_handlers

NODE_NAME = "tether_record"
#: Last name segment of the SceneUpdate channel, a sibling of the state topic.
SCENE_LEAF = "scene"
#: Longest wait of the executor between two looks at the stop flag, s.
SPIN_TIMEOUT_S = 0.1
#: After a stop, messages already received are still taken for at most this long, s.
DRAIN_S = 0.2
#: Spins in a row that wrote nothing before the drain ends (the node has a few timers besides its subscriptions).
DRAIN_IDLE_SPINS = 5
DEFAULT_STATUS_PERIOD_S = 10.0
#: chunk_size bounds, bytes: a chunk costs an index record; a SIGKILL loses up to one chunk per file.
CHUNK_SIZE_RANGE = (1024, 64 * 1024 * 1024)
#: status_period_s bounds when not 0, s: a faster progress line floods the log, a day is the longest timer.
STATUS_PERIOD_RANGE_S = (0.01, 86400.0)
DESCRIPTIONS = {
    "out_dir": "folder that receives the bag",
    "bag_name": "bag folder name (default tether_<UTC time>)",
    "topics": "topics to record (any name)",
    "chunk_size": "MCAP chunk size [bytes]",
    "scene": "write a foxglove SceneUpdate channel",
    "status_period_s": "period of the progress line [s], 0 = none",
}
#: How often the graph is looked at for topics outside the contract that have not appeared yet, s.
DISCOVERY_PERIOD_S = 0.5
#: History depth of the subscriptions to discovered topics.
DISCOVERED_DEPTH = 100


class RecordError(ValueError):
    """A parameter of the recorder is not usable."""


def message_class(type_name: str) -> type:
    """The generated Python class of ``pkg/msg/Type``."""
    package, _, name = schemas.normalize(type_name).split("/")
    try:
        return getattr(importlib.import_module(f"{package}.msg"), name)
    except (ImportError, AttributeError) as error:
        raise RecordError(f"message type {type_name} is not installed: {error}") from None


def scene_topic_for(state_topic: str) -> str:
    """``/ns/tether/state`` -> ``/ns/tether/scene``."""
    return f"{state_topic.rsplit('/', 1)[0]}/{SCENE_LEAF}"


def subscription_qos(offered: Sequence[QoSProfile]) -> QoSProfile:
    """A QoS every publisher can serve: reliable / transient local only where all of them offer it."""
    reliable = bool(offered) and all(q.reliability == ReliabilityPolicy.RELIABLE for q in offered)
    latched = bool(offered) and all(q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in offered)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=DISCOVERED_DEPTH,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


class RecordNode(Node):
    """Subscribes raw to the selected topics and writes a bag; :meth:`close` finishes it."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        defaults: dict[str, Any] = {
            "out_dir": "./bags",
            "bag_name": "",
            "topics": [t.name for t in TOPICS],
            "chunk_size": DEFAULT_CHUNK_SIZE,
            "scene": True,
            "status_period_s": DEFAULT_STATUS_PERIOD_S,
        }
        params.keep_doubles(self, ["status_period_s"])
        for name, default in defaults.items():
            self.declare_parameter(name, default, ParameterDescriptor(description=DESCRIPTIONS[name], read_only=True))
        params.reject_unknown(self)
        out_dir = Path(str(self.get_parameter("out_dir").value))
        bag_name = validate_bag_name(str(self.get_parameter("bag_name").value) or default_bag_name())
        chunk_size = int(params.bounded(self, "chunk_size", *CHUNK_SIZE_RANGE, "index cost, SIGKILL loss", True))
        status_period_s = 0.0
        if self.get_parameter("status_period_s").value != 0:
            status_period_s = float(params.bounded(self, "status_period_s", *STATUS_PERIOD_RANGE_S, "or 0 for none"))
        contract = {self.resolve_topic_name(t.name): t for t in TOPICS}
        self.selected = self._select(list(self.get_parameter("topics").value or []))
        #: resolved name -> (type name, definition, type hash) of every topic subscribed so far
        self._types: dict[str, tuple[str, str, str]] = {}
        self._pending = [name for name in self.selected if name not in contract]
        for name in self.selected:
            if name in contract:
                self._types[name] = self._describe(contract[name].type_name)  # a missing type stops the start

        state_topic = self.resolve_topic_name(names.STATE_TOPIC)
        self.state_topic = state_topic if state_topic in self.selected else None
        self.scene_topic = (
            scene_topic_for(self.state_topic) if self.state_topic and self.get_parameter("scene").value else None
        )
        scene = [ProtobufTopic(self.scene_topic, SceneUpdate)] if self.scene_topic is not None else []
        self.bag = BagWriter(out_dir, bag_name, scene, chunk_size=chunk_size)
        self.scene_errors = 0
        self._last_status = self.bag.counts
        self.get_logger().info(
            f"recording {len(self.selected) + len(scene)} topics to {self.bag.path.resolve()} "
            f"(chunk {chunk_size} B): {', '.join(self.selected + [t.name for t in scene])}"
        )
        for name in self.selected:
            if name in contract:
                self._subscribe(name, contract[name].qos)
        if self._pending:
            self._discover()
            self.create_timer(DISCOVERY_PERIOD_S, self._discover)
        if status_period_s > 0.0:
            steady = RosClock(clock_type=ClockType.STEADY_TIME)  # wall seconds, whatever use_sim_time says
            self.create_timer(status_period_s, self._log_status, clock=steady)

    def _select(self, requested: Sequence[str]) -> list[str]:
        """The requested names, resolved (namespace, remapping), each once, in order."""
        if not requested:
            raise RecordError("topics is empty: nothing to record")
        chosen: dict[str, None] = {}
        for name in requested:
            try:
                chosen[self.resolve_topic_name(str(name))] = None
            except Exception as error:  # rclpy raises its own name validation errors
                raise RecordError(f"topic {name!r} is not a valid topic name: {error}") from None
        return list(chosen)

    @staticmethod
    def _describe(type_name: str) -> tuple[str, str, str]:
        """(pkg/msg/Type, ros2msg definition, RIHS01 hash) of an installed type."""
        type_name = schemas.normalize(type_name)
        message_class(type_name)
        return type_name, schemas.message_definition(type_name), schemas.type_hash(type_name)

    def _subscribe(self, topic: str, qos: QoSProfile) -> None:
        self.create_subscription(
            message_class(self._types[topic][0]), topic, functools.partial(self._on_message, topic), qos, raw=True
        )

    def _discover(self) -> None:
        """Subscribes to each pending topic that has appeared in the graph with one type."""
        if not self._pending:
            return
        graph = dict(self.get_topic_names_and_types())
        for topic in list(self._pending):
            types = graph.get(topic)
            if not types:
                continue
            self._pending.remove(topic)
            if len(types) > 1:
                self.get_logger().error(f"not recording {topic}: published with several types ({', '.join(types)})")
                continue
            try:
                self._types[topic] = self._describe(types[0])
            except (RecordError, ValueError, schemas.DefinitionNotFoundError) as error:
                self.get_logger().error(f"not recording {topic}: {error}")
                continue
            offered = [info.qos_profile for info in self.get_publishers_info_by_topic(topic)]
            qos = subscription_qos(offered)
            self._subscribe(topic, qos)
            self.get_logger().info(
                f"recording {topic} ({self._types[topic][0]}; {len(offered)} publishers; subscribed "
                f"{qos.reliability.name.lower()}, {qos.durability.name.lower()})"
            )

    def _ensure_channel(self, topic: str) -> None:
        """The topic's channel, with the QoS that its publishers offer now (at its first message)."""
        if topic in self.bag.counts:
            return
        type_name, definition, type_hash = self._types[topic]
        offered = tuple(qos_profile_dict(info.qos_profile) for info in self.get_publishers_info_by_topic(topic))
        self.bag.add_topic(RosTopic(topic, type_name, definition, type_hash, offered))

    # ------------------------------------------------------------------ callbacks

    def _on_message(self, topic: str, data: bytes, info: dict[str, Any]) -> None:
        if self.bag.closed:
            return
        received = int(info.get("received_timestamp") or 0) or time.time_ns()
        published = int(info.get("source_timestamp") or 0) or received
        self._ensure_channel(topic)
        self.bag.write(topic, data, received, published)
        if topic == self.state_topic and self.scene_topic is not None:
            try:
                state = deserialize_message(data, TetherState)
                # what the contract refuses gets no scene (the state is kept); an empty z is the planar state
                _, arrays = conversions.checked_state(state)
                stamp_ns = state.header.stamp.sec * 1_000_000_000 + state.header.stamp.nanosec
                update = tether_scene(
                    arrays["x"], arrays["y"], arrays["tension"], stamp_ns, state.header.frame_id, arrays["z"]
                )
            except Exception as error:  # a malformed state must not stop the recording
                self.scene_errors += 1
                self.get_logger().warning(f"no scene for a tether state: {error}", throttle_duration_sec=10.0)
                return
            self.bag.write(self.scene_topic, update.SerializeToString(), received, published)

    def _counts_line(self) -> str:
        counts = self.bag.counts
        parts = [f"{name}={count}" for name, count in counts.items() if count]
        return f"{sum(counts.values())} messages" + (f": {' '.join(parts)}" if parts else "")

    def _log_status(self) -> None:
        counts = self.bag.counts
        if counts != self._last_status and not self.bag.closed:
            self._last_status = counts
            self.get_logger().info(f"recorded {self._counts_line()}")

    # ------------------------------------------------------------------ closing

    def close(self) -> None:
        """Finish the bag and log the message count of each topic (BagError if the disk refuses)."""
        if self.bag.closed:
            return
        for topic in self._types:  # subscribed topics without a message yet are listed too, as rosbag2 does
            self._ensure_channel(topic)
        summary = self.bag.close()
        lines = "".join(f"\n  {name}: {count}" for name, count in summary.counts.items())
        self.get_logger().info(f"closed {summary.path.resolve()}: {summary.message_count} messages{lines}")
        if self.scene_errors:
            self.get_logger().warning(f"{self.scene_errors} tether states had no scene")
        if self._pending:
            self.get_logger().warning(f"never appeared in the graph, not recorded: {', '.join(self._pending)}")


def _drain(executor: SingleThreadedExecutor, node: RecordNode) -> None:
    """Take what has already arrived (bounded by DRAIN_S), so a stop loses no received message: spins until
    DRAIN_IDLE_SPINS spins in a row wrote nothing (a spin may run a timer instead of a subscription)."""
    deadline = time.monotonic() + DRAIN_S
    idle = 0
    while time.monotonic() < deadline and idle < DRAIN_IDLE_SPINS:
        before = sum(node.bag.counts.values())
        executor.spin_once(timeout_sec=0.0)
        idle = idle + 1 if sum(node.bag.counts.values()) == before else 0


ERRORS = (
    BagError,
    RecordError,
    schemas.DefinitionNotFoundError,
    ParameterException,
    params.UnknownParameterError,
    params.ParameterRangeError,
    ValueError,
)


def main(args: list[str] | None = None, stop: StopRequest | None = None) -> None:
    """Entry point: record until SIGINT or SIGTERM, then finish the bag. ``stop``: the request the
    executable installed before its imports (else installed here)."""
    if params.wants_help(args):
        print(params.usage("tether_sim record", __doc__.split("\n\n")[0].split(": ", 1)[1], DESCRIPTIONS))
        return
    if stop is None:
        stop = install_stop_handlers()
    if stop.requested:
        return  # stopped while starting: nothing was recorded, nothing is left behind
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except _rclpy.RCLError as error:  # a parameter file that is missing or does not parse
        print(f"record: error: {error}", file=sys.stderr, flush=True)
        raise SystemExit(2) from None
    node: RecordNode | None = None
    executor = SingleThreadedExecutor()
    error: Exception | None = None
    try:
        node = RecordNode()
        executor.add_node(node)
        while not stop.requested and rclpy.ok():
            executor.spin_once(timeout_sec=SPIN_TIMEOUT_S)
        if rclpy.ok():
            _drain(executor, node)
    except ERRORS as caught:
        error = caught
    finally:
        if node is not None and node.bag.broken is None:
            try:
                node.close()
            except BagError as caught:
                error = error or caught
        executor.shutdown(timeout_sec=0.0)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    if error is not None:
        print(f"record: error: {error}", file=sys.stderr, flush=True)
        # everything is written or was never opened: exit without finalizing the interpreter, which would
        # tear down what a refused start left half-built (its DDS participant among it) and once, under
        # a loaded machine, hung there with the error line printed
        exit_now(2)


if __name__ == "__main__":
    main()
