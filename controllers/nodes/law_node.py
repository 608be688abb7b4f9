"""What every winch-law node shares: scenario loading, measurement pairing, tick schedule,
the answer (command + status) and the parameter interface.

A node answers the measurement bundles whose stamp is a multiple of its law's period, the
same steps at which the headless runner calls the law, and only those. A bundle it has
answered already (the physics node re-sends while it waits) gets the same answer again: the
law has state, so it must not be stepped twice for one tick.
"""

from __future__ import annotations

import dataclasses
import time
from typing import Any, Callable

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import AccelStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from tethered_net_sim.node_main import StartupError
from tethered_net_sim.ros_interface import (
    MEASUREMENT_TOPICS, QOS_RELIABLE, TOPIC_CHASER_ACCEL, TOPIC_CHASER_ODOM, TOPIC_LAW_STATUS,
    TOPIC_TETHER_STATE, TOPIC_WINCH_COMMAND, TOPIC_WINCH_STATE, MeasurementAssembler,
    RefilledStatus, command_message, law_status_values, period_ns, take_pending)

from .. import make_law
from ..config import ControllerConfigError

# how long a node polls for the rest of a bundle once one part is in, and how often
BURST_WAIT_S = 0.002
BURST_POLL_S = 0.00005

_MSG_TYPES = {TOPIC_WINCH_STATE: JointState, TOPIC_TETHER_STATE: JointState,
              TOPIC_CHASER_ODOM: Odometry, TOPIC_CHASER_ACCEL: AccelStamped}


@dataclasses.dataclass(frozen=True)
class Tunable:
    """A config field exposed as a ROS parameter, with its range and what it means."""
    name: str
    description: str
    low: float
    high: float
    # where the value lives in the law config: a field, or "limits.<field>"
    path: str = ""

    @property
    def field_path(self) -> str:
        return self.path or self.name


LIMIT_TUNABLES = (
    Tunable("max_spool_out_m_s", "[m/s] fastest pay-out the law may command", 0.01, 100.0,
            "limits.max_spool_out_m_s"),
    Tunable("max_spool_in_m_s", "[m/s] fastest reel-in the law may command", 0.01, 100.0,
            "limits.max_spool_in_m_s"),
)


def load_scenario_param(node: Node, default: str):
    """Declare ``scenario`` and load it (name or YAML path); raises `StartupError`."""
    from tethered_net_sim.scenario import ScenarioError, load_scenario

    name = node.declare_parameter(
        "scenario", default, ParameterDescriptor(
            description="capture scenario (packaged name or YAML path): the law's "
                        "configuration, as the physics node reads it", read_only=True)).value
    try:
        scenario = load_scenario(name)
    except (ScenarioError, OSError) as err:
        raise StartupError(str(err) if isinstance(err, ScenarioError)   # (it names its file)
                               else f"scenario {name!r}: {err}") from None
    if scenario.control is None:
        raise StartupError(f"scenario {name!r} has no control section")
    return scenario


def get_path(config: Any, path: str) -> Any:
    for part in path.split("."):
        config = getattr(config, part)
    return config


def replace_path(config: Any, path: str, value: Any) -> Any:
    head, _, rest = path.partition(".")
    if not rest:
        return dataclasses.replace(config, **{head: value})
    return dataclasses.replace(config, **{head: replace_path(getattr(config, head), rest,
                                                             value)})


class TunableConfig:
    """Declares the tunables on a node and keeps the law's config in step with them:
    a change is validated by building the new config, refused with the reason if that
    fails, and otherwise handed to ``apply`` at once, so the next cycle uses it."""

    def __init__(self, node: Node, config: Any, tunables: tuple[Tunable, ...],
                 apply: Callable[[Any], None]):
        self._node = node
        self._tunables = {t.name: t for t in tunables}
        self._apply = apply
        for t in tunables:
            node.declare_parameter(t.name, float(get_path(config, t.field_path)),
                                   ParameterDescriptor(
                                       description=t.description,
                                       floating_point_range=[FloatingPointRange(
                                           from_value=t.low, to_value=t.high, step=0.0)]))
        # values from a params file or --ros-args -p override the scenario's
        try:
            self.config = self._with({t.name: node.get_parameter(t.name).value
                                      for t in tunables}, config)
        except ControllerConfigError as err:
            raise StartupError(f"parameters: {err}") from None
        node.add_on_set_parameters_callback(self._on_set)

    def _with(self, values: dict[str, Any], config: Any) -> Any:
        for name, value in values.items():
            config = replace_path(config, self._tunables[name].field_path, float(value))
        return config

    def _on_set(self, params: list[Parameter]) -> SetParametersResult:
        mine = {p.name: p.value for p in params if p.name in self._tunables}
        if not mine:
            return SetParametersResult(successful=True)
        try:
            new = self._with(mine, self.config)
        except (ControllerConfigError, TypeError, ValueError) as err:
            return SetParametersResult(successful=False, reason=str(err))
        self.config = new
        self._apply(new)
        self._node.get_logger().info(
            "parameters changed, in effect from the next cycle: "
            + ", ".join(f"{k}={v}" for k, v in mine.items()))
        return SetParametersResult(successful=True)


class MeasurementNode(Node):
    """Subscribes to the sensor topics (``TOPICS``) and calls `on_tick` on each bundle whose
    stamp is a multiple of ``self.period_ns``; re-sent bundles go to `on_repeat`."""

    period_ns: int = 0
    TOPICS: tuple[str, ...] = MEASUREMENT_TOPICS

    def __init__(self, name: str, **node_kwargs):
        super().__init__(name, **node_kwargs)
        self._assembler = MeasurementAssembler()
        self._last_tick_ns: int | None = None

    def start_listening(self) -> None:
        self._subs = {topic: self.create_subscription(
            _MSG_TYPES[topic], topic, lambda msg, t=topic: self._on_part(t, msg), QOS_RELIABLE)
            for topic in self.TOPICS}

    def _on_part(self, topic: str, msg) -> None:
        self._take(topic, msg)
        # The physics node sends a bundle's parts back to back: the rest is microseconds
        # behind the first, and an executor cycle per part would cost ~0.3 ms each.
        deadline = None
        while True:
            for other, sub in self._subs.items():
                pending = take_pending(sub)
                if pending is not None:
                    self._take(other, pending)
            if not self.bundle_incomplete():
                return
            now = time.monotonic()
            if deadline is None:
                deadline = now + BURST_WAIT_S
            elif now > deadline:    # a part lost or late: the executor will bring it
                return
            time.sleep(BURST_POLL_S)

    def assemble(self, topic: str, msg):
        """(stamp ns, Measurement) once a bundle is complete, else None."""
        return self._assembler.add(topic, msg)

    def bundle_incomplete(self) -> bool:
        return self._assembler.incomplete

    def _take(self, topic: str, msg) -> None:
        try:
            got = self.assemble(topic, msg)
        except ValueError as err:
            self.get_logger().warning(f"measurement ignored: {err}")
            return
        if got is None:
            return
        ns, m = got
        if ns % self.period_ns:
            return
        last = self._last_tick_ns
        if last is not None and ns == last:
            self.on_repeat(ns)
            return
        if last is not None and ns < last:
            self.get_logger().warning(
                f"sim time went back ({last} ns -> {ns} ns): physics restarted, law reset")
            self.on_reset()
        self._last_tick_ns = ns
        self.on_tick(ns, m)

    def on_tick(self, ns: int, m) -> None:
        raise NotImplementedError

    def on_repeat(self, ns: int) -> None:
        raise NotImplementedError

    def on_reset(self) -> None:
        raise NotImplementedError


class WinchLawNode(MeasurementNode):
    """One winch law of `controllers` as a node: measurements in, ``/winch/joint_command``
    and ``/winch/controller_status`` out, both stamped with the measurement's stamp."""

    LAW: str = ""                       # the control.law this node runs
    ALSO: tuple[str, ...] = ()          # other laws it accepts (open loop: free)
    TUNABLES: tuple[Tunable, ...] = ()
    DEFAULT_SCENARIO = ""

    def __init__(self, name: str, **node_kwargs):
        super().__init__(name, **node_kwargs)
        scenario = load_scenario_param(self, self.DEFAULT_SCENARIO)
        control = scenario.control
        if control.law not in (self.LAW, *self.ALSO):
            raise StartupError(f"scenario {scenario.name!r} uses law {control.law!r}; this "
                               f"node runs {' or '.join((self.LAW, *self.ALSO))}")
        self.law_name = control.law
        self.law = make_law(control, scenario.winch_effective_radius_m)
        self.period_ns = period_ns(self.law.period_s)
        self.tunables = None
        if control.law_config is not None and self.TUNABLES:
            self.tunables = TunableConfig(self, control.law_config, self.TUNABLES,
                                          self.law.set_config)
            self.law.set_config(self.tunables.config)
        self._command_pub = self.create_publisher(JointState, TOPIC_WINCH_COMMAND, QOS_RELIABLE)
        self._status_pub = self.create_publisher(DiagnosticArray, TOPIC_LAW_STATUS,
                                                 QOS_RELIABLE)
        self._answer: tuple | None = None
        self._status = RefilledStatus(self.get_name(), "winch", "")
        self.start_listening()
        self.get_logger().info(f"law {self.law_name!r} of scenario {scenario.name!r}, every "
                               f"{self.law.period_s} s of sim time")

    def on_tick(self, ns: int, m) -> None:
        command = self.law.update(m)
        state = self.law.state()
        self._answer = (command_message(command, ns),
                        self._status.fill(ns, law_status_values(command, state),
                                          message=command.phase))
        self._publish_answer()

    def on_repeat(self, ns: int) -> None:
        if self._answer is not None:
            self._publish_answer()

    def on_reset(self) -> None:
        self.law.reset()

    def _publish_answer(self) -> None:
        command, status = self._answer
        self._command_pub.publish(command)
        self._status_pub.publish(status)
