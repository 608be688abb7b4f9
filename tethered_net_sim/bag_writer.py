"""An MCAP file as rosbag2 writes it: profile ``ros2``, ``ros2msg`` schemas, ``cdr`` messages,
zstd chunks, summary and indexes on close.

It loses nothing it was given: a chunk is closed and handed to the OS (unbuffered) once it
holds ``chunk_bytes`` or ``flush_period_s`` of wall time has passed, so after a SIGKILL every
chunk closed before it is in the file and readable; `close` writes the summary and indexes.
No ROS here: the recorder node feeds it serialized bytes.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

from mcap.writer import CompressionType, Writer

from .bag_schema import message_definition

PROFILE = "ros2"
METADATA_NAME = "tethered_net_sim"


class _UnbufferedFile:
    """Every write goes straight to the OS: a closed chunk survives the process."""

    def __init__(self, path: Path):
        try:        # a new file only: a recording is never overwritten
            self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        except FileExistsError:
            raise FileExistsError(f"{path}: a file of that name exists, and a recording is "
                                  "never written over: give a new path") from None
        self._pos = 0

    def write(self, data: bytes) -> int:
        view = memoryview(data)
        while view:
            n = os.write(self._fd, view)
            view = view[n:]
        self._pos += len(data)
        return len(data)

    def tell(self) -> int:
        return self._pos

    def flush(self) -> None:
        pass

    def close(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1


class BagWriter:
    def __init__(self, path: Path, *, chunk_bytes: int = 256 * 1024,
                 flush_period_s: float = 1.0, metadata: dict[str, str] | None = None):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = _UnbufferedFile(self.path)
        # chunks are closed here, by size or age; the writer's own limit is out of the way
        self._writer = Writer(self._file, chunk_size=1 << 40,
                              compression=CompressionType.ZSTD)
        self._writer.start(profile=PROFILE, library="tethered_net_sim")
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self.counts: dict[str, int] = {}
        self._chunk_bytes = chunk_bytes
        self._flush_period_s = flush_period_s
        self._pending = 0
        self._last_flush = time.monotonic()
        self._closed = False
        if metadata:
            self._writer.add_metadata(METADATA_NAME, {k: str(v) for k, v in metadata.items()})

    def add_channel(self, topic: str, type_name: str, qos_yaml: str) -> int:
        """Register a topic (``type_name`` like ``sensor_msgs/msg/JointState``)."""
        schema = self._schemas.get(type_name)
        if schema is None:
            schema = self._writer.register_schema(
                name=type_name, encoding="ros2msg",
                data=message_definition(type_name).encode())
            self._schemas[type_name] = schema
        channel = self._writer.register_channel(
            topic=topic, message_encoding="cdr", schema_id=schema,
            metadata={"offered_qos_profiles": qos_yaml})
        self._channels[topic] = channel
        self.counts[topic] = 0
        return channel

    def has_channel(self, topic: str) -> bool:
        return topic in self._channels

    def write(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int) -> None:
        self._writer.add_message(self._channels[topic], log_time=log_time_ns, data=data,
                                 publish_time=publish_time_ns, sequence=self.counts[topic])
        self.counts[topic] += 1
        self._pending += len(data)
        if self._pending >= self._chunk_bytes:
            self.flush()

    def flush_if_due(self) -> None:
        if self._pending and time.monotonic() - self._last_flush >= self._flush_period_s:
            self.flush()

    def flush(self) -> None:
        self._writer.flush()
        self._pending = 0
        self._last_flush = time.monotonic()

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self._writer.finish()
        self._file.close()
