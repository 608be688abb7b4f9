"""The recorder node: every topic of the graph (or a given list) to one MCAP file.

Messages are taken serialized (``raw=True``) and written as they arrive, never decoded and
re-encoded. Times are sim time: the publish time is the message's own stamp where its first
field is a Header or a Time (read off the CDR bytes), otherwise the latest ``/clock``; the log
time is the latest ``/clock`` at arrival, or the stamp if that is later (``/clock`` and a
sample stamped with the same instant may arrive in either order).

To lose nothing at the start, it first subscribes to the controllers' topics and waits until
each has a publisher, and only then to the physics node's topics; the physics node (parameter
``recorders``) does not step before the recorder is matched on all of them. On SIGINT or
SIGTERM it takes what is still queued, then writes the summary and closes the file.
"""

from __future__ import annotations

import signal
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

import rclpy
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from . import __version__
from .bag_schema import qos_profiles_yaml
from .bag_writer import BagWriter
from .node_main import run_node, unknown_parameters_error
from .ros_interface import (GRAPH_TOPICS, TOPIC_CLOCK, TOPIC_TRUTH_VERDICTS, message_class,
                            stamp_ns_of_cdr)

NODE_NAME = "recorder"
DRAIN_PERIOD_S = 0.01           # wall time between takes of the queued messages
_STAMPED_FIRST = ("std_msgs/Header", "builtin_interfaces/Time")


def _qos(latched: bool) -> QoSProfile:
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=(DurabilityPolicy.TRANSIENT_LOCAL if latched
                                  else DurabilityPolicy.VOLATILE))


def _first_field_is_stamp(type_name: str) -> bool:
    from .bag_schema import msg_file

    for line in msg_file(type_name).read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            return line.split()[0] in _STAMPED_FIRST
    return False


def default_bag_path(scenario_name: str) -> Path:
    """bags/<scenario>_<UTC stamp>.mcap, with _2, _3, ... if a run of the same second has it."""
    stamp = datetime.now(timezone.utc).strftime("%Y%m%d-%H%M%S")
    path = Path("bags") / f"{scenario_name}_{stamp}.mcap"
    k = 1
    while path.exists():
        k += 1
        path = Path("bags") / f"{scenario_name}_{stamp}_{k}.mcap"
    return path


class RecorderNode(Node):
    def __init__(self, **node_kwargs):
        super().__init__(NODE_NAME, **node_kwargs)

        def p(name, default, description):
            return self.declare_parameter(name, default, ParameterDescriptor(
                description=description, read_only=True)).value

        topics = p("topics", [""], "topics to record as topic or topic:pkg/msg/Type; "
                   "empty: every topic of the graph")
        output = p("output", "", "MCAP file to write; empty: bags/<scenario>_<UTC stamp>.mcap")
        scenario_path = p("scenario", "", "scenario (name or YAML path) whose resolved "
                          "parameters go into the file's metadata")
        wait_for = p("wait_for_publishers", [""], "topics that must have a publisher before "
                     "the other topics are subscribed (the controllers' outputs)")
        self.wait_timeout_s = p("wait_timeout_s", 30.0, "[s] wall time to wait for them")
        chunk_kib = p("chunk_kib", 256, "[KiB] close a chunk once it holds this much")
        flush_s = p("flush_period_s", 1.0, "[s] close a chunk at least this often (wall)")

        unknown = unknown_parameters_error(self)
        if unknown is not None:     # before the file is made: a misspelt one leaves no bag
            raise ValueError(unknown)
        self.topics = self._resolve(topics)
        metadata = {"version": __version__, "recorded_by": NODE_NAME}
        name = "recording"
        if scenario_path:
            import yaml

            from .scenario import load_scenario, scenario_to_dict

            scenario = load_scenario(scenario_path)
            name = scenario.name
            metadata.update(scenario=scenario.name,
                            scenario_yaml=yaml.safe_dump(scenario_to_dict(scenario),
                                                         sort_keys=False))
        self.path = Path(output) if output else default_bag_path(name)
        self.writer = BagWriter(self.path, chunk_bytes=int(chunk_kib) * 1024,
                                flush_period_s=float(flush_s), metadata=metadata)
        self._stamped = {t: _first_field_is_stamp(kind) for t, kind in self.topics.items()}
        self._clock_ns = 0
        self._subs = {}
        first = [t for t in wait_for if t in self.topics]
        for topic in first:
            self._subscribe(topic)
        self._waiting = list(first)
        self._wait_started = time.monotonic()
        if not self._waiting:
            self._subscribe_rest()
        self.get_logger().info(f"recording {len(self.topics)} topics to {self.path}")

    def _resolve(self, topics: list[str]) -> dict[str, str]:
        entries = [t for t in topics if t]
        if not entries:
            return dict(GRAPH_TOPICS)
        out = {}
        for entry in entries:
            topic, _, kind = entry.partition(":")
            kind = kind or GRAPH_TOPICS.get(topic, "")
            if not kind:
                raise ValueError(f"topic {topic!r}: give its type as {topic}:pkg/msg/Type")
            message_class(kind)                     # installed?
            out[topic] = kind
        return out

    def _subscribe(self, topic: str) -> None:
        kind = self.topics[topic]
        self._subs[topic] = self.create_subscription(
            message_class(kind), topic, lambda data, t=topic: self._on_message(t, data),
            _qos(topic == TOPIC_TRUTH_VERDICTS), raw=True)

    def _subscribe_rest(self) -> None:
        for topic in self.topics:
            if topic not in self._subs:
                self._subscribe(topic)
        self._waiting = []

    def drain(self) -> int:
        """Take every queued message straight off the subscriptions (much cheaper than an
        executor callback each: the recorder takes ~20,000 messages per 120 s run)."""
        n = 0
        for topic, sub in list(self._subs.items()):
            with sub.handle:
                while True:
                    taken = sub.handle.take_message(sub.msg_type, True)
                    if taken is None:
                        break
                    self._on_message(topic, taken[0])
                    n += 1
        return n

    def poll(self) -> None:
        """Housekeeping between callbacks: the start-up wait and the chunk clock."""
        if self._waiting:
            missing = [t for t in self._waiting if self._subs[t].get_publisher_count() < 1]
            if not missing or time.monotonic() - self._wait_started > self.wait_timeout_s:
                if missing:
                    self.get_logger().warning(f"no publisher on {', '.join(missing)} after "
                                              f"{self.wait_timeout_s} s; recording anyway")
                self._subscribe_rest()
        self.writer.flush_if_due()

    def _on_message(self, topic: str, data: bytes) -> None:
        if topic == TOPIC_CLOCK:
            self._clock_ns = max(self._clock_ns, stamp_ns_of_cdr(data))
        stamp = stamp_ns_of_cdr(data) if self._stamped[topic] else self._clock_ns
        if not self.writer.has_channel(topic):
            infos = self.get_publishers_info_by_topic(topic)
            self.writer.add_channel(topic, self.topics[topic],
                                    qos_profiles_yaml([i.qos_profile for i in infos]))
        self.writer.write(topic, data, log_time_ns=max(self._clock_ns, stamp),
                          publish_time_ns=stamp)

    def close(self) -> None:
        self.writer.close()


def main(args=None) -> int:
    stop = []

    def body(node: RecorderNode) -> None:
        # SIGINT and SIGTERM end the loop below, not rclpy: the file is closed properly
        signal.signal(signal.SIGINT, lambda *_: stop.append(True))
        signal.signal(signal.SIGTERM, lambda *_: stop.append(True))
        executor = rclpy.executors.SingleThreadedExecutor()
        executor.add_node(node)
        next_spin = 0.0
        while not stop:
            time.sleep(DRAIN_PERIOD_S)
            node.drain()
            node.poll()
            if time.monotonic() >= next_spin:   # services (parameters) now and then
                executor.spin_once(timeout_sec=0.0)
                next_spin = time.monotonic() + 0.5
        # take what is queued already, then close the file properly
        idle_since = time.monotonic()
        while time.monotonic() - idle_since < 0.3:
            time.sleep(DRAIN_PERIOD_S)
            if node.drain():
                idle_since = time.monotonic()
        node.close()
        counts = node.writer.counts
        print(f"recorded {sum(counts.values())} messages on {len(counts)} topics to "
              f"{node.path}", file=sys.stderr)

    return run_node(RecorderNode, body, args, errors=(ValueError, OSError),
                    signal_handler_options=SignalHandlerOptions.NO)


if __name__ == "__main__":
    raise SystemExit(main())
