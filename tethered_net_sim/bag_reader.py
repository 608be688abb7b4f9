"""Reading an MCAP recording back: its channels, metadata and messages, with clear errors.

A file that is not MCAP, is damaged, or was cut short gets a `BagError` that says which. A
file whose writer was killed (no summary at the end) is still read, chunk by chunk (each
chunk's CRC checked), up to the last complete record: `Bag.complete` is False and `Bag.note`
says how much was recovered. A topic recorded with two types is refused; one whose messages
are not CDR of the installed definition is listed in `Bag.unreadable`.
Messages come back as (topic, type name, log time [ns], publish time [ns], CDR bytes); they
are decoded with the installed types only where asked (`decode`).
"""

from __future__ import annotations

import io
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator

from mcap.exceptions import McapError
from mcap.reader import SeekingReader
from mcap.records import Channel, Footer, Message, Metadata, Schema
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
    source: Path | None = None          # the file it came from (named in errors)


@dataclass
class Bag:
    path: Path
    profile: str
    complete: bool                                      # ended properly (summary or footer)
    channels: dict[int, tuple[str, str, dict]]          # id -> (topic, type, metadata)
    schemas: dict[str, str]                             # type -> ros2msg text
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    counts: dict[str, int] = field(default_factory=dict)
    note: str = ""
    indexed: bool = True                                # has a summary to seek messages by
    # topic -> why its messages cannot be read as the installed ROS 2 type (an encoding
    # other than cdr / ros2msg, or a recorded definition unlike the installed one)
    unreadable: dict[str, str] = field(default_factory=dict)

    @property
    def topics(self) -> dict[str, str]:
        return {topic: kind for topic, kind, _ in self.channels.values()}

    def messages(self, topics: set[str] | None = None) -> Iterator[BagMessage]:
        """Every message in log-time order."""
        yield from _messages(self, topics)

    def require_readable(self, topics) -> None:
        """`BagError` if any of ``topics`` cannot be decoded as the installed type."""
        bad = [f"{t}: {self.unreadable[t]}" for t in topics if t in self.unreadable]
        if bad:
            raise BagError(f"{self.path}: cannot read {'; '.join(bad)}")


def _what(err: BaseException) -> str:
    text = " ".join(str(err).split())
    if type(err).__name__ == "EndOfFile" and not text or isinstance(err, struct.error):
        return "the file ends inside a record"
    return f"{type(err).__name__}: {text}" if text else type(err).__name__


def _check_magic(path: Path) -> None:
    if path.exists() and not path.is_file() and not path.is_dir():
        raise BagError(f"{path}: not a regular file")    # a pipe would block the read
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
            if summary is None:          # valid MCAP, but nothing to seek by
                return _recover(path, None)
            kinds = {sid: s.name for sid, s in summary.schemas.items()}
            channels = {cid: (c.topic, kinds.get(c.schema_id, ""), dict(c.metadata))
                        for cid, c in summary.channels.items()}
            if summary.statistics is not None:
                per_channel = summary.statistics.channel_message_counts
            else:                        # a writer that keeps no statistics: count them
                per_channel: dict[int, int] = {}
                for _, channel, _ in reader.iter_messages(log_time_order=False):
                    per_channel[channel.id] = per_channel.get(channel.id, 0) + 1
            metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    except Exception as err:     # any failure of a damaged file: recover what is whole
        return _recover(path, err)
    counts: dict[str, int] = {}
    for cid, n in per_channel.items():
        if cid in channels:
            counts[channels[cid][0]] = counts.get(channels[cid][0], 0) + n
    bag = Bag(path, header.profile, True, channels,
              {s.name: s.data.decode(errors="replace") for s in summary.schemas.values()},
              metadata, counts)
    _check_channels(bag, {cid: (c.message_encoding,
                                summary.schemas[c.schema_id].encoding
                                if c.schema_id in summary.schemas else "")
                          for cid, c in summary.channels.items()})
    return bag


def _check_channels(bag: Bag, encodings: dict[int, tuple[str, str]]) -> None:
    """One type per topic (else `BagError`), and which topics cannot be read as ROS 2."""
    from .bag_schema import SchemaError, schema_difference

    kinds: dict[str, set[str]] = {}
    for topic, kind, _ in bag.channels.values():
        kinds.setdefault(topic, set()).add(kind)
    for topic, found in sorted(kinds.items()):
        if len(found) > 1:
            raise BagError(f"{bag.path}: topic {topic} is recorded with more than one type "
                           f"({', '.join(sorted(k or 'no schema' for k in found))})")
    for cid, (message_encoding, schema_encoding) in encodings.items():
        if cid not in bag.channels:
            continue
        topic, kind, _ = bag.channels[cid]
        why = None
        if message_encoding != "cdr":
            why = f"message encoding {message_encoding!r}, not 'cdr'"
        elif not kind:
            why = "no schema"
        elif schema_encoding != "ros2msg":
            why = f"schema encoding {schema_encoding!r}, not 'ros2msg'"
        else:
            try:
                why = schema_difference(kind, bag.schemas.get(kind, ""))
            except SchemaError:
                pass                     # not installed: the tools that need it say so
        if why is not None:
            bag.unreadable.setdefault(topic, why)


def _recover(path: Path, why: Exception | None) -> Bag:
    """Read a file without (usable) summary record by record, to its last whole record."""
    schemas: dict[int, Schema] = {}
    channels: dict[int, tuple[str, str, dict]] = {}
    encodings: dict[int, tuple[str, str]] = {}
    counts: dict[str, int] = {}
    metadata: dict[str, dict[str, str]] = {}
    profile = ""
    data = path.read_bytes()
    n = 0
    ended = None
    footer = False
    try:
        for record in StreamReader(io.BytesIO(data), skip_magic=False, emit_chunks=False,
                                   validate_crcs=True).records:
            n += 1
            if hasattr(record, "profile"):
                profile = record.profile
            footer = isinstance(record, Footer)
            if isinstance(record, Schema):
                schemas[record.id] = record
            elif isinstance(record, Channel):
                schema = schemas.get(record.schema_id)
                channels[record.id] = (record.topic, schema.name if schema else "",
                                       dict(record.metadata))
                encodings[record.id] = (record.message_encoding,
                                        schema.encoding if schema else "")
            elif isinstance(record, Metadata):
                metadata[record.name] = dict(record.metadata)
            elif isinstance(record, Message):
                if record.channel_id not in channels:
                    raise McapError(f"message on unknown channel {record.channel_id}")
                topic = channels[record.channel_id][0]
                counts[topic] = counts.get(topic, 0) + 1
    except Exception as err:     # the first broken record ends what can be recovered
        if n == 0 or not channels and not counts:
            raise BagError(f"{path}: damaged or truncated MCAP with nothing readable "
                           f"({_what(err)})") from None
        ended = err
    if ended is None and not footer:
        ended = McapError("the file ends before its footer")
    schema_texts = {s.name: s.data.decode(errors="replace") for s in schemas.values()}
    if ended is None:            # read cleanly to its end: whole, only not indexed
        why_text = f" ({_what(why)})" if why is not None else ""
        bag = Bag(path, profile, True, channels, schema_texts, metadata, counts,
                  indexed=False,
                  note=(f"{path} has no usable summary{why_text}; read in file order"
                        if why is not None else ""))
    else:
        total = sum(counts.values())
        bag = Bag(path, profile, False, channels, schema_texts, metadata, counts,
                  indexed=False,
                  note=f"{path} was not closed properly or is damaged (no usable summary; "
                       f"reading stopped at {_what(ended)}); {total} "
                       "messages in the whole chunks before that recovered")
    _check_channels(bag, encodings)
    return bag


def _records(path: Path):
    """Every record of a file in file order (chunks opened), to the last whole one."""
    stream = StreamReader(io.BytesIO(path.read_bytes()), skip_magic=False, emit_chunks=False,
                          validate_crcs=True)
    try:
        yield from stream.records
    except Exception:            # the cut-off or damaged end: what came before stands
        return


def _messages(bag: Bag, topics: set[str] | None) -> Iterator[BagMessage]:
    try:
        if bag.indexed:
            with bag.path.open("rb") as fh:
                reader = SeekingReader(fh, validate_crcs=True)
                for schema, channel, msg in reader.iter_messages(
                        topics=None if topics is None else list(topics), log_time_order=True):
                    yield BagMessage(channel.topic, schema.name if schema else "",
                                     msg.log_time, msg.publish_time, msg.data, bag.path)
            return
        found = []
        for record in _records(bag.path):
            if isinstance(record, Message) and record.channel_id in bag.channels:
                topic, kind, _ = bag.channels[record.channel_id]
                if topics is None or topic in topics:
                    found.append(BagMessage(topic, kind, record.log_time,
                                            record.publish_time, record.data, bag.path))
        found.sort(key=lambda m: m.log_time_ns)      # (stable: file order within a time)
        yield from found
    except BagError:
        raise
    except Exception as err:          # zstd, CRC and record errors of a damaged file
        raise BagError(f"{bag.path}: damaged MCAP while reading messages "
                       f"({_what(err)})") from None


def recorded_scenario(bag: Bag):
    """The scenario stored in a recording by the recorder (metadata ``tethered_net_sim``)
    and that metadata; `BagError` if the file has none or it is not a valid scenario."""
    import yaml

    from .scenario import ScenarioError, scenario_from_dict

    meta = bag.metadata.get(METADATA_NAME, {})
    if "scenario_yaml" not in meta:
        raise BagError(f"{bag.path}: no scenario in its metadata (not made by this recorder)")
    try:
        data = yaml.safe_load(meta["scenario_yaml"])
    except yaml.YAMLError as err:
        raise BagError(f"{bag.path}: the recorded scenario is not valid YAML "
                       f"({' '.join(str(err).split())})") from None
    if not isinstance(data, dict) or not data:
        raise BagError(f"{bag.path}: the recorded scenario is not a mapping of settings "
                       f"(got {type(data).__name__})")
    try:
        return scenario_from_dict(data), meta
    except ScenarioError as err:
        raise BagError(f"{bag.path}: the recorded scenario: {err}") from None


def decode(message: BagMessage):
    """The message as an installed rclpy type; `BagError` naming the topic and time if its
    bytes are not a whole message of that type."""
    from rclpy.serialization import deserialize_message

    from .ros_interface import message_class

    try:
        cls = message_class(message.type_name)
    except ValueError as err:
        raise BagError(f"{message.source}: {message.topic}: {err}") from None
    try:
        return deserialize_message(message.data, cls)
    except Exception as err:
        raise BagError(f"{message.source}: {message.topic} at log time "
                       f"{message.log_time_ns / 1e9:.3f} s: undecodable message "
                       f"({' '.join(str(err).split())[:120]})") from None
