"""Replay as a regression check: a recording's measurements into a winch-law node, its
commands compared with the recorded ones.

The node runs in this process on a domain id of its own, configured from the scenario stored
in the recording (and any parameter changes given). For every control tick of the recording
its four measurement messages are published as recorded (the CDR bytes) and the node's
command for that stamp is awaited. The same law with the same parameters gives identical
commands; any change gives a report of where and by how much they differ. This is an
open-loop check: the measurements are those of the recorded run, whatever the new commands.
"""

from __future__ import annotations

import importlib
import math
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

from .bag_reader import BagError, open_bag, recorded_scenario
from .ros_interface import (MEASUREMENT_TOPICS, QOS_RELIABLE, TOPIC_WINCH_COMMAND, CommandError,
                            message_class, parse_command, stamp_ns_of_cdr)

ANSWER_TIMEOUT_S = 5.0


@dataclass
class Difference:
    time_s: float
    recorded: str
    replayed: str
    rate_difference_rad_s: float


@dataclass
class ReplayReport:
    bag: Path
    law: str
    parameters: dict
    ticks: int
    identical: int
    differences: list[Difference] = field(default_factory=list)
    missing: list[float] = field(default_factory=list)     # ticks the node did not answer

    @property
    def passed(self) -> bool:
        return not self.differences and not self.missing and self.ticks > 0

    def text(self) -> str:
        head = (f"{self.bag}: {self.law} law, {self.ticks} control ticks replayed"
                + (f" with {', '.join(f'{k}={v}' for k, v in self.parameters.items())}"
                   if self.parameters else ""))
        if self.passed:
            return head + f"\n  identical: all {self.ticks} commands equal the recorded ones"
        lines = [head, f"  DIFFERENT: {len(self.differences)} of {self.ticks} commands differ, "
                       f"{len(self.missing)} unanswered"]
        if self.differences:
            first = self.differences[0]
            worst = max(self.differences, key=lambda d: abs(d.rate_difference_rad_s)
                        if math.isfinite(d.rate_difference_rad_s) else math.inf)
            lines.append(f"  first at t = {first.time_s:.3f} s: recorded {first.recorded}, "
                         f"replayed {first.replayed}")
            lines.append(f"  largest rate difference {worst.rate_difference_rad_s:+.6g} rad/s "
                         f"at t = {worst.time_s:.3f} s")
        if self.missing:
            lines.append(f"  no answer at t = {self.missing[0]:.3f} s (and "
                         f"{len(self.missing) - 1} more)")
        return "\n".join(lines)


def _describe(parsed) -> str:
    if isinstance(parsed, CommandError):
        return f"invalid ({parsed})"
    return parsed.mode + (f" {parsed.rate_rad_s!r} rad/s" if parsed.mode == "velocity" else "")


def replay_check(bag_path: str | Path, parameters: dict[str, float] | None = None
                 ) -> ReplayReport:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState

    from .graph import LAW_MODULES, DomainLease

    bag = open_bag(bag_path)
    scenario, meta = recorded_scenario(bag)
    law = scenario.control.law if scenario.control else None
    if law not in LAW_MODULES:
        raise BagError(f"{bag.path}: the recorded scenario has no winch law")
    missing_topics = [t for t in (*MEASUREMENT_TOPICS, TOPIC_WINCH_COMMAND) if t not in bag.topics]
    if missing_topics:
        raise BagError(f"{bag.path}: does not record {', '.join(missing_topics)}")

    bundles: dict[int, dict[str, bytes]] = {}
    recorded: dict[int, bytes] = {}
    for m in bag.messages(set(MEASUREMENT_TOPICS) | {TOPIC_WINCH_COMMAND}):
        ns = stamp_ns_of_cdr(m.data)
        if m.topic == TOPIC_WINCH_COMMAND:
            recorded.setdefault(ns, m.data)          # a re-sent answer is the same answer
        else:
            bundles.setdefault(ns, {}).setdefault(m.topic, m.data)
    ticks = sorted(ns for ns in recorded if len(bundles.get(ns, {})) == len(MEASUREMENT_TOPICS))

    node_class = importlib.import_module(LAW_MODULES[law]).NODE_CLASS
    parameters = dict(parameters or {})
    with tempfile.TemporaryDirectory() as tmp:
        scenario_file = Path(tmp) / "scenario.yaml"
        scenario_file.write_text(meta["scenario_yaml"])
        lease = DomainLease()
        context = rclpy.Context()
        rclpy.init(context=context, domain_id=lease.domain_id)
        try:
            overrides = [Parameter("scenario", value=str(scenario_file))]
            overrides += [Parameter(k, value=float(v)) for k, v in parameters.items()]
            try:
                node = node_class(context=context, parameter_overrides=overrides)
            except Exception as err:
                raise BagError(f"cannot start the {law} node: {err}") from None
            feeder = rclpy.create_node("replay_feeder", context=context)
            executor = SingleThreadedExecutor(context=context)
            executor.add_node(node)
            executor.add_node(feeder)
            pubs = {t: feeder.create_publisher(message_class(k), t, QOS_RELIABLE)
                    for t, k in ((t, bag.topics[t]) for t in MEASUREMENT_TOPICS)}
            answers: dict[int, bytes] = {}
            feeder.create_subscription(JointState, TOPIC_WINCH_COMMAND,
                                       lambda d: answers.setdefault(stamp_ns_of_cdr(d), d),
                                       QOS_RELIABLE, raw=True)
            end = time.monotonic() + ANSWER_TIMEOUT_S
            while time.monotonic() < end and not all(p.get_subscription_count() for p in
                                                     pubs.values()):
                executor.spin_once(timeout_sec=0.02)
            report = ReplayReport(Path(bag_path), law, parameters, len(ticks), 0)
            for ns in ticks:
                for topic in MEASUREMENT_TOPICS:
                    pubs[topic].publish(bundles[ns][topic])
                end = time.monotonic() + ANSWER_TIMEOUT_S
                while ns not in answers and time.monotonic() < end:
                    executor.spin_once(timeout_sec=0.05)
                if ns not in answers:
                    report.missing.append(ns / 1e9)
                    continue
                a, b = (_parse(recorded[ns], deserialize_message, JointState),
                        _parse(answers[ns], deserialize_message, JointState))
                if _same(a, b):
                    report.identical += 1
                else:
                    ra = getattr(a, "rate_rad_s", math.nan)
                    rb = getattr(b, "rate_rad_s", math.nan)
                    report.differences.append(Difference(ns / 1e9, _describe(a), _describe(b),
                                                         rb - ra))
            executor.shutdown()
            node.destroy_node()
            feeder.destroy_node()
        finally:
            rclpy.shutdown(context=context)
            lease.release()
    return report


def _parse(data: bytes, deserialize, kind):
    msg = deserialize(data, kind)
    try:
        return parse_command(msg)
    except CommandError as err:
        return err


def _same(a, b) -> bool:
    if isinstance(a, CommandError) or isinstance(b, CommandError):
        return str(a) == str(b)
    return (a.mode, a.rate_rad_s) == (b.mode, b.rate_rad_s)


__all__ = ["ReplayReport", "Difference", "replay_check"]
