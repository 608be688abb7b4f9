"""Replay as a regression check: a recording's measurements into its controller nodes, their
answers compared with the recorded ones.

Each node runs in this process on a domain id of its own, configured from the scenario stored
in the recording (and any parameter changes given). For every control tick of the recording
the node's measurement messages are published as recorded (the CDR bytes) and its answer for
that stamp is awaited: the winch law's command, or the station-keeping node's hold (this
process stands in for the physics node's switch service and grants every switch). The same
law with the same parameters gives identical answers; any change gives a report of where and
by how much they differ. This is an open-loop check: the measurements are those of the
recorded run, whatever the new answers.
"""

from __future__ import annotations

import importlib
import math
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

from .bag_reader import BagError, decode, open_bag, recorded_scenario
from .ros_interface import (KEEPER_TOPICS, MEASUREMENT_TOPICS, QOS_RELIABLE, TOPIC_KEEPER_STATUS,
                            TOPIC_WINCH_COMMAND, CommandError, message_class, parse_command,
                            stamp_ns_of_cdr, stamp_to_ns, status_values)

ANSWER_TIMEOUT_S = 5.0
# the station-keeping node's parameters (the rest of a replay's parameters are the law's)
KEEPER_PARAMETERS = ("trigger_drop_m", "release_s")


@dataclass
class Difference:
    time_s: float
    recorded: str
    replayed: str
    rate_difference_rad_s: float


@dataclass
class ReplayReport:
    bag: Path
    node: str                 # what was replayed: "pd law", "station keeping"
    answers: str              # what it answers with: "commands", "holds"
    parameters: dict
    ticks: int
    identical: int
    differences: list[Difference] = field(default_factory=list)
    missing: list[float] = field(default_factory=list)     # ticks the node did not answer

    @property
    def passed(self) -> bool:
        return not self.differences and not self.missing and self.ticks > 0

    def text(self) -> str:
        head = (f"{self.bag}: {self.node}, {self.ticks} control ticks replayed"
                + (f" with {', '.join(f'{k}={v}' for k, v in self.parameters.items())}"
                   if self.parameters else ""))
        if self.passed:
            return head + f"\n  identical: all {self.ticks} {self.answers} equal the recorded ones"
        lines = [head, f"  DIFFERENT: {len(self.differences)} of {self.ticks} {self.answers} "
                       f"differ, {len(self.missing)} unanswered"]
        if self.differences:
            first = self.differences[0]
            lines.append(f"  first at t = {first.time_s:.3f} s: recorded {first.recorded}, "
                         f"replayed {first.replayed}")
            rated = [d for d in self.differences if math.isfinite(d.rate_difference_rad_s)]
            if rated:
                worst = max(rated, key=lambda d: abs(d.rate_difference_rad_s))
                lines.append(f"  largest rate difference {worst.rate_difference_rad_s:+.6g} "
                             f"rad/s at t = {worst.time_s:.3f} s")
        if self.missing:
            lines.append(f"  no answer at t = {self.missing[0]:.3f} s (and "
                         f"{len(self.missing) - 1} more)")
        return "\n".join(lines)


def _describe(parsed) -> str:
    if isinstance(parsed, CommandError):
        return f"invalid ({parsed})"
    return parsed.mode + (f" {parsed.rate_rad_s!r} rad/s" if parsed.mode == "velocity" else "")


def _recorded_ticks(bag, feed_topics, answer_topic, answers: str):
    """(ticks, bundles, recorded answers): the stamps that have a recorded answer and every
    part of their measurement bundle. Each message is decoded first, so that a damaged one
    is named (`BagError`), not fed to the node or read as some other tick's."""
    bag.require_readable([*feed_topics, answer_topic])
    bundles: dict[int, dict[str, bytes]] = {}
    recorded: dict[int, bytes] = {}
    for m in bag.messages(set(feed_topics) | {answer_topic}):
        ns = stamp_to_ns(decode(m).header.stamp)
        if m.topic == answer_topic:
            recorded.setdefault(ns, m.data)          # a re-sent answer is the same answer
        else:
            bundles.setdefault(ns, {}).setdefault(m.topic, m.data)
    ticks = sorted(ns for ns in recorded if len(bundles.get(ns, {})) == len(feed_topics))
    if not ticks:
        raise BagError(f"{bag.path}: no recorded {answers} on {answer_topic} with the "
                       f"measurements they answered ({', '.join(feed_topics)}): nothing to "
                       "replay")
    return ticks, bundles, recorded


def _replay(bag, meta, node_class, what, parameters, feed_topics, answer_topic, answer_class,
            ticks, bundles, setup=None) -> dict[int, bytes]:
    """Run ``node_class`` from the recorded scenario, feed it each tick's bundle as recorded and
    collect its answers (CDR bytes by stamp). ``setup(node, feeder)`` runs before feeding."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    from .graph import DomainLease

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
                raise BagError(f"cannot start the {what} node: {err}") from None
            unknown = [k for k in parameters if not node.has_parameter(k)]
            if unknown:     # rclpy drops an override it has no declaration for
                known = sorted(n for n in node.get_parameters_by_prefix("")
                               if n not in ("scenario", "use_sim_time",
                                            "start_type_description_service"))
                node.destroy_node()
                raise BagError(f"the {what} node has no parameter {', '.join(unknown)} "
                               f"(its parameters: {', '.join(known)})")
            feeder = rclpy.create_node("replay_feeder", context=context)
            executor = SingleThreadedExecutor(context=context)
            executor.add_node(node)
            executor.add_node(feeder)
            pubs = {t: feeder.create_publisher(message_class(k), t, QOS_RELIABLE)
                    for t, k in ((t, bag.topics[t]) for t in feed_topics)}
            answers: dict[int, bytes] = {}
            feeder.create_subscription(answer_class, answer_topic,
                                       lambda d: answers.setdefault(stamp_ns_of_cdr(d), d),
                                       QOS_RELIABLE, raw=True)
            if setup is not None:
                setup(node, feeder)
            end = time.monotonic() + ANSWER_TIMEOUT_S
            while time.monotonic() < end and not all(p.get_subscription_count() for p in
                                                     pubs.values()):
                executor.spin_once(timeout_sec=0.02)
            for ns in ticks:
                for topic in feed_topics:
                    pubs[topic].publish(bundles[ns][topic])
                end = time.monotonic() + ANSWER_TIMEOUT_S
                while ns not in answers and time.monotonic() < end:
                    executor.spin_once(timeout_sec=0.05)
            executor.shutdown()
            node.destroy_node()
            feeder.destroy_node()
        finally:
            rclpy.shutdown(context=context)
            lease.release()
    return answers


def _require_topics(bag, topics) -> None:
    """A replay needs every one of ``topics`` in the recording."""
    missing_topics = [t for t in topics if t not in bag.topics]
    if missing_topics:
        raise BagError(f"{bag.path}: does not record {', '.join(missing_topics)}")


def _compare(report: ReplayReport, ticks, recorded: dict[int, bytes],
             answers: dict[int, bytes], difference) -> ReplayReport:
    """Fill ``report`` tick by tick: unanswered, identical, or the `Difference` that
    ``difference(ns, recorded, replayed)`` gives (None: the two answers are the same)."""
    for ns in ticks:
        if ns not in answers:
            report.missing.append(ns / 1e9)
            continue
        found = difference(ns, recorded[ns], answers[ns])
        if found is None:
            report.identical += 1
        else:
            report.differences.append(found)
    return report


def replay_check(bag_path: str | Path, parameters: dict[str, float] | None = None
                 ) -> ReplayReport:
    """The winch-law node against the recorded commands."""
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState

    from .graph import LAW_MODULES

    bag = open_bag(bag_path)
    scenario, meta = recorded_scenario(bag)
    law = scenario.control.law if scenario.control else None
    if law not in LAW_MODULES:
        raise BagError(f"{bag.path}: the recorded scenario has no winch law")
    _require_topics(bag, (*MEASUREMENT_TOPICS, TOPIC_WINCH_COMMAND))
    ticks, bundles, recorded = _recorded_ticks(bag, MEASUREMENT_TOPICS, TOPIC_WINCH_COMMAND,
                                               "commands")
    parameters = dict(parameters or {})
    answers = _replay(bag, meta, importlib.import_module(LAW_MODULES[law]).NODE_CLASS, law,
                      parameters, MEASUREMENT_TOPICS, TOPIC_WINCH_COMMAND, JointState, ticks,
                      bundles)

    def difference(ns: int, recorded_cdr: bytes, replayed_cdr: bytes) -> Difference | None:
        a, b = (_parse(recorded_cdr, deserialize_message, JointState),
                _parse(replayed_cdr, deserialize_message, JointState))
        if _same(a, b):
            return None
        ra = getattr(a, "rate_rad_s", math.nan)
        rb = getattr(b, "rate_rad_s", math.nan)
        return Difference(ns / 1e9, _describe(a), _describe(b), rb - ra)

    return _compare(ReplayReport(Path(bag_path), f"{law} law", "commands", parameters,
                                 len(ticks), 0), ticks, recorded, answers, difference)


def station_keeping_recorded(bag_path: str | Path) -> tuple[bool, bool]:
    """(whether the recording's scenario keeps station, whether its keeper's answers were
    recorded)."""
    bag = open_bag(bag_path)
    scenario, _ = recorded_scenario(bag)
    keeps = scenario.control is not None and scenario.control.station_keeping is not None
    return keeps, keeps and TOPIC_KEEPER_STATUS in bag.topics


def replay_keeper_check(bag_path: str | Path, parameters: dict[str, float] | None = None
                        ) -> ReplayReport:
    """The station-keeping node against the recorded holds (its wanted and granted hold at
    each of its ticks)."""
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.serialization import deserialize_message
    from std_srvs.srv import SetBool

    from .graph import KEEPER_MODULE
    from .ros_interface import SERVICE_STATION_KEEPING

    bag = open_bag(bag_path)
    scenario, meta = recorded_scenario(bag)
    if scenario.control is None or scenario.control.station_keeping is None:
        raise BagError(f"{bag.path}: the recorded scenario has no station keeping")
    _require_topics(bag, (*KEEPER_TOPICS, TOPIC_KEEPER_STATUS))
    ticks, bundles, recorded = _recorded_ticks(bag, KEEPER_TOPICS, TOPIC_KEEPER_STATUS, "holds")

    def grant(request, response):
        response.success = True
        response.message = "replay: granted"
        return response

    def setup(node, feeder):
        feeder.create_service(SetBool, SERVICE_STATION_KEEPING, grant)
        node.start_listening()

    parameters = dict(parameters or {})
    answers = _replay(bag, meta, importlib.import_module(KEEPER_MODULE).NODE_CLASS,
                      "station-keeping", parameters, KEEPER_TOPICS, TOPIC_KEEPER_STATUS,
                      DiagnosticArray, ticks, bundles, setup)

    def hold(data: bytes) -> str:
        values = status_values(deserialize_message(data, DiagnosticArray))
        return f"hold {values.get('hold')} (wanted {values.get('wanted')})"

    def difference(ns: int, recorded_cdr: bytes, replayed_cdr: bytes) -> Difference | None:
        a, b = hold(recorded_cdr), hold(replayed_cdr)
        return None if a == b else Difference(ns / 1e9, a, b, math.nan)

    return _compare(ReplayReport(Path(bag_path), "station keeping", "holds", parameters,
                                 len(ticks), 0), ticks, recorded, answers, difference)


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


__all__ = ["ReplayReport", "Difference", "replay_check", "replay_keeper_check",
           "station_keeping_recorded", "KEEPER_PARAMETERS"]
