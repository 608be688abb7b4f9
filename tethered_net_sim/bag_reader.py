"""Reading an MCAP recording back: its channels, metadata and messages, with clear errors.

A file that is not MCAP, is damaged, or was cut short gets a `BagError` that says which. A
file whose writer was killed (no summary at the end) is still read, chunk by chunk, up to the
last complete record: `Bag.complete` is False and `Bag.note` says how much was recovered.
Messages come back as (topic, type name, log time [ns], publish time [ns], CDR bytes); they
are decoded with the installed types only where asked (`decode`).
"""

from __future__ import annotations

import io
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator

from mcap.exceptions import McapError
from mcap.reader import SeekingReader
from mcap.records import Channel, Message, Metadata, Schema
from mcap.stream_reader import StreamReader

from .bag_writer import METADATA_NAME

MCAP_MAGIC = b"\x89MCAP0\r\n"


class BagError(ValueError):
    """A recording that cannot be read; the text names the file and what is wrong."""


@dataclass
class BagMessage:
    topic: str
    type_name: str
    log_time_ns: int
    publish_time_ns: int
    data: bytes


@dataclass
class Bag:
    path: Path
    profile: str
    complete: bool                                      # summary present: closed properly
    channels: dict[int, tuple[str, str, dict]]          # id -> (topic, type, metadata)
    schemas: dict[str, str]                             # type -> ros2msg text
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    counts: dict[str, int] = field(default_factory=dict)
    note: str = ""

    @property
    def topics(self) -> dict[str, str]:
        return {topic: kind for topic, kind, _ in self.channels.values()}

    def messages(self, topics: set[str] | None = None) -> Iterator[BagMessage]:
        """Every message in log-time order (file order for a recovered file)."""
        yield from _messages(self, topics)


def _check_magic(path: Path) -> None:
    try:
        with path.open("rb") as fh:
            head = fh.read(len(MCAP_MAGIC))
    except OSError as err:
        raise BagError(f"{path}: cannot open ({err.strerror})") from None
    if head != MCAP_MAGIC:
        raise BagError(f"{path}: not an MCAP file (it does not start with the MCAP magic)")


def open_bag(path: str | Path) -> Bag:
    path = Path(path)
    _check_magic(path)
    try:
        with path.open("rb") as fh:
            reader = SeekingReader(fh, validate_crcs=True)
            header = reader.get_header()
            summary = reader.get_summary()
            if summary is None:
                raise McapError("no summary")
            schemas = {s.name: s.data.decode() for s in summary.schemas.values()}
            channels = {cid: (c.topic, summary.schemas[c.schema_id].name, dict(c.metadata))
                        for cid, c in summary.channels.items()}
            counts = {channels[cid][0]: n
                      for cid, n in summary.statistics.channel_message_counts.items()}
            metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        return Bag(path, header.profile, True, channels, schemas, metadata, counts)
    except Exception as err:     # any failure of a damaged file: recover what is whole
        first_error = err
    return _recover(path, first_error)


def _recover(path: Path, why: Exception) -> Bag:
    """Read a file without (usable) summary record by record, to its last whole record."""
    schemas: dict[int, Schema] = {}
    channels: dict[int, tuple[str, str, dict]] = {}
    counts: dict[str, int] = {}
    metadata: dict[str, dict[str, str]] = {}
    profile = ""
    data = path.read_bytes()
    n = 0
    try:
        for record in StreamReader(io.BytesIO(data), skip_magic=False,
                                   emit_chunks=False).records:
            n += 1
            if hasattr(record, "profile"):
                profile = record.profile
            if isinstance(record, Schema):
                schemas[record.id] = record
            elif isinstance(record, Channel):
                kind = schemas[record.schema_id].name if record.schema_id in schemas else ""
                channels[record.id] = (record.topic, kind, dict(record.metadata))
            elif isinstance(record, Metadata):
                metadata[record.name] = dict(record.metadata)
            elif isinstance(record, Message):
                topic = channels[record.channel_id][0]
                counts[topic] = counts.get(topic, 0) + 1
        raise BagError(f"{path}: damaged MCAP ({why})")
    except BagError:
        raise
    except Exception as err:     # the first broken record ends what can be recovered
        if n == 0 or not channels and not counts:
            raise BagError(f"{path}: damaged or truncated MCAP with nothing readable "
                           f"({type(err).__name__}: {err})") from None
    total = sum(counts.values())
    return Bag(path, profile, False, channels,
               {s.name: s.data.decode(errors="replace") for s in schemas.values()},
               metadata, counts,
               note=f"{path} was not closed properly (no summary: its writer was killed or "
                    f"it was cut short); {total} messages in complete chunks recovered")


def _records(path: Path):
    """Every record of a file in file order (chunks opened), to the last whole one."""
    stream = StreamReader(io.BytesIO(path.read_bytes()), skip_magic=False, emit_chunks=False)
    try:
        yield from stream.records
    except Exception:            # the cut-off end of a killed file: what came before stands
        return


def _messages(bag: Bag, topics: set[str] | None) -> Iterator[BagMessage]:
    try:
        if bag.complete:
            with bag.path.open("rb") as fh:
                reader = SeekingReader(fh, validate_crcs=True)
                for schema, channel, msg in reader.iter_messages(
                        topics=None if topics is None else list(topics), log_time_order=True):
                    yield BagMessage(channel.topic, schema.name if schema else "",
                                     msg.log_time, msg.publish_time, msg.data)
            return
        for record in _records(bag.path):
            if isinstance(record, Message) and record.channel_id in bag.channels:
                topic, kind, _ = bag.channels[record.channel_id]
                if topics is None or topic in topics:
                    yield BagMessage(topic, kind, record.log_time, record.publish_time,
                                     record.data)
    except BagError:
        raise
    except Exception as err:          # zstd, CRC and record errors of a damaged file
        raise BagError(f"{bag.path}: damaged MCAP while reading messages "
                       f"({type(err).__name__}: {err})") from None


def recorded_scenario(bag: Bag):
    """The scenario stored in a recording by the recorder (metadata ``tethered_net_sim``)
    and that metadata; `BagError` if the file has none."""
    import yaml

    from .scenario import scenario_from_dict

    meta = bag.metadata.get(METADATA_NAME, {})
    if "scenario_yaml" not in meta:
        raise BagError(f"{bag.path}: no scenario in its metadata (not made by this recorder)")
    return scenario_from_dict(yaml.safe_load(meta["scenario_yaml"])), meta


def decode(message: BagMessage):
    """The message as an installed rclpy type."""
    from rclpy.serialization import deserialize_message

    from .ros_interface import message_class

    return deserialize_message(message.data, message_class(message.type_name))
