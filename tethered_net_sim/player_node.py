"""The player node: an MCAP recording back onto its topics, like ``ros2 bag play --clock``.

Each message goes out as recorded (the CDR bytes) at its log time, with ``/clock`` published
from the recorded time just before (the recorded ``/clock`` itself is not replayed, so there is
one clock; where it is played, it paces that clock). ``rate`` scales the pace (2.0 twice as
fast; 0 as fast as it can), ``start_offset_s`` skips that much from the recording's first
message, ``topics`` picks topics, ``loop`` starts again at the end. Each topic is
offered with the reliability and durability recorded for it. Works on any rosbag2 MCAP whose
message types are installed; a topic whose type is not is skipped with a warning.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import rclpy
import yaml
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from .bag_reader import Bag, BagError, open_bag
from .node_main import run_node
from .ros_interface import QOS_CLOCK, TOPIC_CLOCK, message_class, ns_to_stamp

NODE_NAME = "player"


def _offered_qos(metadata: dict) -> QoSProfile:
    """The recorded publisher's reliability and durability (rosbag2's adaptation)."""
    reliable, latched = True, False
    try:
        profiles = yaml.safe_load(metadata.get("offered_qos_profiles", "")) or []
        if profiles:
            reliable = all(str(p.get("reliability")) in ("reliable", "1") for p in profiles)
            latched = all(str(p.get("durability")) in ("transient_local", "1")
                          for p in profiles)
    except (yaml.YAMLError, AttributeError):
        pass
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                      reliability=ReliabilityPolicy.RELIABLE if reliable
                      else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched
                      else DurabilityPolicy.VOLATILE)


class PlayerNode(Node):
    def __init__(self, **node_kwargs):
        super().__init__(NODE_NAME, **node_kwargs)

        def p(name, default, description):
            return self.declare_parameter(name, default, ParameterDescriptor(
                description=description)).value

        self.bag_path = p("bag", "", "MCAP file to play")
        self.rate = float(p("rate", 1.0, "[-] playback speed; 0: as fast as possible"))
        self.start_offset_s = float(p("start_offset_s", 0.0, "[s] skip this much of the start"))
        topics = [t for t in p("topics", [""], "topics to play; empty: all") if t]
        self.loop = bool(p("loop", False, "start again at the end"))
        self.publish_clock = bool(p("clock", True, "publish /clock from the recorded time"))
        self.wait_s = float(p("wait_s", 1.0, "[s] wall time to wait for a subscriber first"))
        if not self.bag_path:
            raise BagError("parameter 'bag' (the MCAP file to play) is required")
        for name, value in (("rate", self.rate), ("start_offset_s", self.start_offset_s),
                            ("wait_s", self.wait_s)):
            if not (math.isfinite(value) and value >= 0.0):
                raise BagError(f"parameter {name!r}: must be finite and >= 0, got {value}")
        self.bag: Bag = open_bag(self.bag_path)
        if self.bag.note:
            self.get_logger().warning(self.bag.note)
        recorded = {topic for topic, _, _ in self.bag.channels.values()}
        missing = [t for t in topics if t not in recorded]
        if missing:
            raise BagError(f"parameter 'topics': {', '.join(missing)} not in {self.bag.path} "
                           f"(it records {', '.join(sorted(recorded))})")
        self._pubs = {}
        # the recorded /clock, where it is played, only paces the player's own clock
        self._clock_ticks = self.publish_clock and TOPIC_CLOCK in recorded and (
            not topics or TOPIC_CLOCK in topics)
        for topic, kind, meta in self.bag.channels.values():
            if topics and topic not in topics or topic in self._pubs:
                continue
            if topic == TOPIC_CLOCK and self.publish_clock:
                continue
            if topic in self.bag.unreadable:
                self.get_logger().warning(f"{topic} skipped: {self.bag.unreadable[topic]}")
                continue
            try:
                cls = message_class(kind)
            except ValueError as err:
                self.get_logger().warning(f"{topic} skipped: {err}")
                continue
            self._pubs[topic] = self.create_publisher(cls, topic, _offered_qos(meta))
        if topics and not self._pubs and not self._clock_ticks:
            raise BagError(f"parameter 'topics': none of {', '.join(topics)} can be played")
        self._clock_pub = self.create_publisher(Clock, TOPIC_CLOCK, QOS_CLOCK) \
            if self.publish_clock else None
        self.played: dict[str, int] = {}

    def _first_log_ns(self) -> int | None:
        """Where the recording starts (whatever is played): `start_offset_s` counts from it."""
        for m in self.bag.messages():
            return m.log_time_ns
        return None

    def play_once(self, ok=lambda: True) -> int:
        """One pass over the recording; returns the number of messages sent."""
        first = self._first_log_ns()
        start_ns = None if first is None else first + int(self.start_offset_s * 1e9)
        wall0 = time.monotonic()
        last_clock = -1
        sent = 0
        played = set(self._pubs) | ({TOPIC_CLOCK} if self._clock_ticks else set())
        for m in self.bag.messages(played):
            if m.log_time_ns < start_ns:
                continue
            if not ok():
                break
            if self.rate > 0.0:
                due = wall0 + (m.log_time_ns - start_ns) / 1e9 / self.rate
                ahead = due - time.monotonic()
                if ahead > 0.0:
                    time.sleep(ahead)
            if self._clock_pub is not None and m.log_time_ns > last_clock:
                self._clock_pub.publish(Clock(clock=ns_to_stamp(m.log_time_ns)))
                last_clock = m.log_time_ns
            if m.topic in self._pubs:
                self._pubs[m.topic].publish(m.data)
            # (else a recorded /clock: the player's own clock went out for it above)
            self.played[m.topic] = self.played.get(m.topic, 0) + 1
            sent += 1
        return sent

    def wait_for_acks(self, timeout_s: float = 2.0) -> None:
        for pub in self._pubs.values():
            pub.wait_for_all_acked(Duration(seconds=timeout_s))

    def wait_for_subscribers(self, timeout_s: float) -> None:
        end = time.monotonic() + timeout_s
        while time.monotonic() < end and not any(p.get_subscription_count()
                                                  for p in self._pubs.values()):
            time.sleep(0.05)


def main(args=None) -> int:
    def body(node: PlayerNode) -> None:
        node.wait_for_subscribers(node.wait_s)
        while rclpy.ok():
            n = node.play_once(rclpy.ok)
            node.get_logger().info(f"played {n} messages from {Path(node.bag_path).name}")
            if n == 0 and rclpy.ok():   # (and a loop would spin on nothing)
                node.get_logger().warning(
                    "nothing to play: the topics played have no message from "
                    f"start_offset_s = {node.start_offset_s:g} s on")
                break
            if not node.loop:
                break
        node.wait_for_acks()

    return run_node(PlayerNode, body, args, errors=(BagError,))


if __name__ == "__main__":
    raise SystemExit(main())
