"""A rosbag2 bag writer with MCAP storage, the way ``ros2 bag record -s mcap`` lays a bag out.

Pure I/O, no ROS imports: it takes serialized CDR bytes and message definitions. The bag is a
folder ``<out_dir>/<name>/`` with

- ``<name>_0.mcap``, the bag's storage file: MCAP, profile ``ros2``; one channel per ROS topic,
  message encoding ``cdr``, schema ``pkg/msg/Type`` in ``ros2msg`` (the .msg text with its
  dependencies), channel metadata ``offered_qos_profiles`` (YAML, rosbag2's form) and
  ``topic_type_hash`` (RIHS01). Chunks are zstd-compressed; a ``rosbag2`` metadata record
  (ROS_DISTRO and the serialized bag metadata) precedes the summary.
- ``metadata.yaml``: rosbag2's bag metadata, version 9 (Jazzy), listing the ROS topics and the
  storage file. It is written when the bag opens (message counts 0) and rewritten, atomically,
  when it closes.
- ``<name>_foxglove.mcap``, only when protobuf channels are asked for (the foxglove.SceneUpdate of
  the tether): MCAP with those channels, schema encoding ``protobuf``. It is kept out of the
  storage file and of metadata.yaml because rosbag2 readers refuse what is not cdr (rosbags also
  decodes every schema of a storage file as text, and a protobuf schema is binary). Foxglove opens
  both files together on one timeline; ``ros2 bag`` and rosbags read the bag and ignore it.

Crash safety: every record the MCAP writer emits goes straight to the operating system (no
user-space buffer), and the writer emits a chunk as soon as it holds more than ``chunk_size``
bytes. A process that is killed therefore loses at most the open chunk: at most ``chunk_size``
bytes of message records per file (each record is its payload plus 31 bytes). What reached the file reads in
MCAP's non-indexed (streaming) mode, as ``mcap recover`` does; the summary and index are written
only by :meth:`BagWriter.close`.
"""

from __future__ import annotations

import os
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from types import TracebackType
from typing import Any

import yaml
from mcap.writer import LIBRARY_IDENTIFIER, CompressionType, IndexType, Writer
from mcap_protobuf.schema import build_file_descriptor_set

#: rosbag2 metadata version written (Jazzy).
METADATA_VERSION = 9
#: Default uncompressed chunk size, bytes. At the simulation's defaults (10 Hz, 20 nodes) the storage
#: file receives about 27 kB/s (state 1.2 kB, markers 1.3 kB, wrench, clock) and the Foxglove file
#: about 14 kB/s (scene 1.4 kB), so a killed recorder loses at most the last ~2.4 s of topics and
#: ~4.7 s of scenes.
DEFAULT_CHUNK_SIZE = 64 * 1024
#: Bytes an MCAP Message record adds to its payload (opcode, length, channel, sequence, two times).
MESSAGE_RECORD_OVERHEAD = 31
#: Profile of the MCAP header, as rosbag2 writes it.
PROFILE = "ros2"

try:
    _VERSION = version("tether_sim")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    _VERSION = "0.0.0"
#: Library of the MCAP header: the MCAP writer's own identifier, then this writer's.
LIBRARY = f"{LIBRARY_IDENTIFIER} tether_sim-record/{_VERSION}"


class BagError(Exception):
    """A bag cannot be written as asked."""


class BagNameError(BagError, ValueError):
    """The bag name is not a plain folder name."""


class BagExistsError(BagError, FileExistsError):
    """The bag folder already exists (a bag is never overwritten)."""


@dataclass(frozen=True)
class RosTopic:
    """A ROS topic: CDR messages of ``type_name`` (``pkg/msg/Type``)."""

    name: str
    type_name: str
    definition: str  # ros2msg schema text (the .msg text with its dependencies)
    type_hash: str = ""  # RIHS01_...
    offered_qos_profiles: tuple[Mapping[str, Any], ...] = ()  # qos_profile_dict() entries


@dataclass(frozen=True)
class ProtobufTopic:
    """A channel of protobuf messages of a generated class (e.g. foxglove SceneUpdate)."""

    name: str
    message_class: type


@dataclass
class _Channel:
    channel_id: int
    topic: RosTopic | ProtobufTopic
    file: _McapFile
    count: int = 0


@dataclass
class BagSummary:
    """What a bag holds: its folder, its MCAP file and the message count of each topic."""

    path: Path
    mcap_path: Path
    foxglove_path: Path | None = None
    counts: dict[str, int] = field(default_factory=dict)

    @property
    def message_count(self) -> int:
        return sum(self.counts.values())


def validate_bag_name(name: str) -> str:
    """The name itself when it is a plain folder name: no path separator, no '..', not empty."""
    separators = {"/", "\\", os.sep} | ({os.altsep} if os.altsep else set())
    if not name or name == "." or ".." in name or "\0" in name or any(s in name for s in separators):
        raise BagNameError(
            f"bag_name {name!r} is not a plain folder name (no path separator, no '..'): "
            "the bag must stay inside out_dir"
        )
    return name


def default_bag_name(prefix: str = "tether", now_s: float | None = None) -> str:
    """``<prefix>_<UTC time>``, e.g. tether_20250101T120000Z."""
    stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime(time.time() if now_s is None else now_s))
    return f"{prefix}_{stamp}"


def _duration(value: Any) -> dict[str, int]:
    nanoseconds = int(getattr(value, "nanoseconds", value))
    return {"sec": nanoseconds // 1_000_000_000, "nsec": nanoseconds % 1_000_000_000}


def _policy(value: Any) -> str:
    return str(getattr(value, "name", value)).lower()


def qos_profile_dict(profile: Any) -> dict[str, Any]:
    """rosbag2's (v9) form of a QoS profile: anything with rclpy.qos.QoSProfile's attributes."""
    return {
        "history": _policy(profile.history),
        "depth": int(profile.depth),
        "reliability": _policy(profile.reliability),
        "durability": _policy(profile.durability),
        "deadline": _duration(profile.deadline),
        "lifespan": _duration(profile.lifespan),
        "liveliness": _policy(profile.liveliness),
        "liveliness_lease_duration": _duration(profile.liveliness_lease_duration),
        "avoid_ros_namespace_conventions": bool(profile.avoid_ros_namespace_conventions),
    }


def _dump_yaml(data: Any) -> str:
    return yaml.safe_dump(data, sort_keys=False, default_flow_style=False, allow_unicode=True)


class _WriteThrough:
    """A file that hands every write to the operating system at once (no user-space buffer)."""

    def __init__(self, path: Path) -> None:
        self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        self._position = 0

    def write(self, data: bytes | bytearray | memoryview) -> int:
        view = memoryview(data).cast("B")
        while view:
            written = os.write(self._fd, view)
            view = view[written:]
            self._position += written
        return len(data)

    def tell(self) -> int:
        return self._position

    def flush(self) -> None:
        pass

    def close(self) -> None:
        if self._fd >= 0:
            try:
                os.fsync(self._fd)
            finally:
                os.close(self._fd)
                self._fd = -1


class _McapFile:
    """One MCAP file written through to the OS: header at once, chunks as they fill, summary at close."""

    def __init__(self, path: Path, profile: str, chunk_size: int, compression: CompressionType) -> None:
        self.path = path
        self._file = _WriteThrough(path)
        self.writer = Writer(
            self._file,  # type: ignore[arg-type]  # write and tell are all the writer uses
            chunk_size=chunk_size,
            compression=compression,
            index_types=IndexType.ALL,
            repeat_channels=True,
            repeat_schemas=True,
        )
        self.writer.start(profile=profile, library=LIBRARY)
        self._schemas: dict[str, int] = {}

    def _schema(self, name: str, encoding: str, data: bytes) -> int:
        if name not in self._schemas:
            self._schemas[name] = self.writer.register_schema(name=name, encoding=encoding, data=data)
        return self._schemas[name]

    def add_ros(self, topic: RosTopic) -> int:
        qos = _dump_yaml([dict(q) for q in topic.offered_qos_profiles]) if topic.offered_qos_profiles else ""
        return self.writer.register_channel(
            topic=topic.name,
            message_encoding="cdr",
            schema_id=self._schema(topic.type_name, "ros2msg", topic.definition.encode("utf-8")),
            metadata={"offered_qos_profiles": qos, "topic_type_hash": topic.type_hash},
        )

    def add_protobuf(self, topic: ProtobufTopic) -> int:
        name = topic.message_class.DESCRIPTOR.full_name  # type: ignore[attr-defined]
        data = build_file_descriptor_set(topic.message_class).SerializeToString()
        return self.writer.register_channel(
            topic=topic.name, message_encoding="protobuf", schema_id=self._schema(name, "protobuf", data)
        )

    def close(self, metadata: Mapping[str, str] | None = None) -> None:
        try:
            if metadata is not None:
                self.writer.add_metadata("rosbag2", dict(metadata))
            self.writer.finish()
        finally:
            self._file.close()


class BagWriter:
    """Writes one rosbag2 bag (MCAP storage); see the module docstring for the layout.

    The folder, ``metadata.yaml`` and the MCAP headers, schemas and channels are written at once;
    messages with :meth:`write`; :meth:`close` (or leaving the ``with`` block) finishes the files.
    """

    def __init__(
        self,
        out_dir: str | os.PathLike[str],
        name: str,
        topics: Sequence[RosTopic | ProtobufTopic],
        *,
        chunk_size: int = DEFAULT_CHUNK_SIZE,
        compression: CompressionType = CompressionType.ZSTD,
        ros_distro: str | None = None,
    ) -> None:
        validate_bag_name(name)
        if chunk_size <= 0:
            raise BagError(f"chunk_size must be > 0 bytes, got {chunk_size}")
        names = [t.name for t in topics]
        duplicates = sorted({n for n in names if names.count(n) > 1})
        if duplicates:
            raise BagError(f"topics listed twice: {', '.join(duplicates)}")
        for topic in topics:
            if not topic.name.startswith("/"):
                raise BagError(f"topic names in a bag are fully qualified, got {topic.name!r}")
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        self.path = out / name
        if self.path.resolve().parent != out.resolve():
            raise BagNameError(f"bag {self.path} would not be inside out_dir {out}")
        try:
            self.path.mkdir()
        except FileExistsError:
            raise BagExistsError(f"refusing to overwrite the existing bag {self.path}") from None
        self.mcap_path = self.path / f"{name}_0.mcap"
        self.foxglove_path = (
            self.path / f"{name}_foxglove.mcap" if any(isinstance(t, ProtobufTopic) for t in topics) else None
        )
        self.metadata_path = self.path / "metadata.yaml"
        self.ros_distro = ros_distro or os.environ.get("ROS_DISTRO") or "jazzy"
        self.chunk_size = int(chunk_size)
        self._opened_ns = time.time_ns()
        self._start_ns: int | None = None
        self._end_ns = 0
        self._closed = False

        self._storage = _McapFile(self.mcap_path, PROFILE, self.chunk_size, compression)
        self._foxglove = _McapFile(self.foxglove_path, "", self.chunk_size, compression) if self.foxglove_path else None
        self._channels: dict[str, _Channel] = {}
        for topic in topics:
            if isinstance(topic, RosTopic):
                self._channels[topic.name] = _Channel(self._storage.add_ros(topic), topic, self._storage)
            else:
                assert self._foxglove is not None
                self._channels[topic.name] = _Channel(self._foxglove.add_protobuf(topic), topic, self._foxglove)
        self._write_metadata()

    # ------------------------------------------------------------------ writing

    @property
    def topics(self) -> list[str]:
        return list(self._channels)

    @property
    def counts(self) -> dict[str, int]:
        """Messages written so far, per topic."""
        return {name: channel.count for name, channel in self._channels.items()}

    @property
    def closed(self) -> bool:
        return self._closed

    def write(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int | None = None) -> None:
        """One serialized message (CDR for a ROS topic, protobuf bytes for a protobuf channel)."""
        if self._closed:
            raise BagError(f"bag {self.path} is closed")
        channel = self._channels.get(topic)
        if channel is None:
            raise BagError(f"topic {topic!r} is not in bag {self.path}")
        channel.count += 1
        channel.file.writer.add_message(
            channel_id=channel.channel_id,
            log_time=int(log_time_ns),
            data=bytes(data),
            publish_time=int(log_time_ns if publish_time_ns is None else publish_time_ns),
            sequence=channel.count & 0xFFFFFFFF,
        )
        if self._start_ns is None or log_time_ns < self._start_ns:
            self._start_ns = int(log_time_ns)
        self._end_ns = max(self._end_ns, int(log_time_ns))

    def close(self) -> BagSummary:
        """Finish the MCAP file (last chunk, summary, index) and rewrite metadata.yaml. Idempotent."""
        if not self._closed:
            self._closed = True
            try:
                if self._foxglove is not None:
                    self._foxglove.close()
            finally:
                try:
                    self._storage.close(
                        {"ROS_DISTRO": self.ros_distro, "serialized_metadata": _dump_yaml(self._metadata()).strip()}
                    )
                finally:
                    self._write_metadata()
        return self.summary()

    def summary(self) -> BagSummary:
        return BagSummary(self.path, self.mcap_path, self.foxglove_path, self.counts)

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()

    # ------------------------------------------------------------------ metadata.yaml

    def _metadata(self) -> dict[str, Any]:
        start = self._start_ns if self._start_ns is not None else self._opened_ns
        duration = max(0, self._end_ns - start) if self._start_ns is not None else 0
        relative = self.mcap_path.name
        topics = []
        for channel in self._channels.values():
            topic = channel.topic
            if not isinstance(topic, RosTopic):
                continue  # protobuf channels live in the MCAP file only (rosbag2 readers refuse non-cdr topics)
            topic_metadata = {
                "name": topic.name,
                "type": topic.type_name,
                "serialization_format": "cdr",
                "offered_qos_profiles": [dict(q) for q in topic.offered_qos_profiles],
                "type_description_hash": topic.type_hash,
            }
            topics.append({"topic_metadata": topic_metadata, "message_count": channel.count})
        total = sum(t["message_count"] for t in topics)
        return {
            "version": METADATA_VERSION,
            "storage_identifier": "mcap",
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": total,
            "topics_with_message_count": topics,
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [relative],
            "files": [
                {
                    "path": relative,
                    "starting_time": {"nanoseconds_since_epoch": start},
                    "duration": {"nanoseconds": duration},
                    "message_count": total,
                }
            ],
            "custom_data": None,
            "ros_distro": self.ros_distro,
        }

    def _write_metadata(self) -> None:
        text = _dump_yaml({"rosbag2_bagfile_information": self._metadata()})
        temporary = self.metadata_path.with_name(self.metadata_path.name + ".tmp")
        temporary.write_text(text, encoding="utf-8")
        os.replace(temporary, self.metadata_path)
