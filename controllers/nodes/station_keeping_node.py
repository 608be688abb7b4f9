"""Emulated station keeping (Section 4.3.2) as a node.

It decides, every period, whether the chaser must be held, and switches the hold through the
physics node's ``/chaser/station_keeping`` service (std_srvs/SetBool, which a person can call
too). Its status message, stamped with the measurement it answers, is published only once the
service has replied, so the physics node, which waits for that status, has applied the switch
at the same step as the headless runner does.
"""

from __future__ import annotations

import dataclasses
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, SetParametersResult
from std_srvs.srv import SetBool

from tethered_net_sim.node_main import RCLError, StartupError, run_node, spin
from tethered_net_sim.ros_interface import (KEEPER_TOPICS, QOS_RELIABLE,
                                            SERVICE_STATION_KEEPING, TOPIC_KEEPER_STATUS,
                                            chaser_measurement_from_odom, period_ns,
                                            stamp_to_ns, status_message)

from .. import make_station_keeping
from ..config import ControllerConfigError
from .law_node import MeasurementNode, load_scenario_param


class StationKeepingNode(MeasurementNode):
    # the trigger reads the chaser's position and the time only
    TOPICS = KEEPER_TOPICS

    def assemble(self, topic: str, msg):
        return stamp_to_ns(msg.header.stamp), chaser_measurement_from_odom(msg)

    def __init__(self, **node_kwargs):
        super().__init__("station_keeping_controller", **node_kwargs)
        scenario = load_scenario_param(self, "gain_scheduled_station_keeping")
        config = scenario.control.station_keeping
        if config is None:
            raise StartupError(f"scenario {scenario.name!r} has no control.station_keeping")
        self.declare_parameter("trigger_drop_m", config.trigger_drop_m, ParameterDescriptor(
            description="[m] hold the chaser once its z has dropped this much",
            floating_point_range=[FloatingPointRange(from_value=1.0e-9, to_value=100.0,
                                                     step=0.0)]))
        self.declare_parameter(
            "release_s", -1.0 if config.release_s is None else config.release_s,
            ParameterDescriptor(description="[s] sim time to let the chaser go; -1: never",
                                floating_point_range=[FloatingPointRange(
                                    from_value=-1.0, to_value=1.0e6, step=0.0)]))
        try:
            config = self._with(config, {p: self.get_parameter(p).value
                                         for p in ("trigger_drop_m", "release_s")})
        except ControllerConfigError as err:
            raise StartupError(f"parameters: {err}") from None
        self.keeper = make_station_keeping(config)
        self.period_ns = period_ns(config.period_s)
        self.add_on_set_parameters_callback(self._on_set)
        self._client = self.create_client(SetBool, SERVICE_STATION_KEEPING)
        self._status_pub = self.create_publisher(DiagnosticArray, TOPIC_KEEPER_STATUS,
                                                 QOS_RELIABLE)
        self._hold_sent = False
        self._answer = None

    @staticmethod
    def _with(config, values):
        changes = {}
        if "trigger_drop_m" in values:
            changes["trigger_drop_m"] = float(values["trigger_drop_m"])
        if "release_s" in values:
            r = float(values["release_s"])
            if r < 0.0 and r != -1.0:
                raise ControllerConfigError("release_s", f"must be -1 (never) or >= 0, got {r}")
            changes["release_s"] = None if r == -1.0 else r
        return dataclasses.replace(config, **changes)

    def _on_set(self, params) -> SetParametersResult:
        mine = {p.name: p.value for p in params if p.name in ("trigger_drop_m", "release_s")}
        if not mine:
            return SetParametersResult(successful=True)
        try:
            new = self._with(self.keeper.config, mine)
        except (ControllerConfigError, ValueError) as err:
            return SetParametersResult(successful=False, reason=str(err))
        self.keeper.set_config(new)
        return SetParametersResult(successful=True)

    def wait_for_physics(self, timeout_s: float = 60.0) -> None:
        """Listen only once the service is there: the first hold must not be lost. A SIGINT
        meanwhile (rclpy's handler shuts the context down) is a clean stop."""
        self.get_logger().info(f"waiting for the physics node's {SERVICE_STATION_KEEPING} "
                               "service")
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                if self._client.wait_for_service(timeout_sec=0.2):
                    break
            except RCLError:
                if self.context.ok():
                    raise
            if not self.context.ok():
                raise KeyboardInterrupt
            if time.monotonic() > deadline:
                raise StartupError(f"no {SERVICE_STATION_KEEPING} service after {timeout_s} s "
                                   "(is the physics node running, on this ROS_DOMAIN_ID?)")
        self.start_listening()

    def on_tick(self, ns: int, m) -> None:
        want = self.keeper.update(m)
        if want == self._hold_sent:
            self._publish_status(ns, want, "")
            return
        future = self._client.call_async(SetBool.Request(data=want))
        future.add_done_callback(lambda f, ns=ns, want=want: self._switched(f, ns, want))

    def _switched(self, future, ns: int, want: bool) -> None:
        response = future.result()
        if response is not None and response.success:
            self._hold_sent = want
            note = response.message
        else:
            note = "switch refused: " + ("no reply" if response is None else response.message)
            self.get_logger().error(note)
        self._publish_status(ns, want, note)

    def _publish_status(self, ns: int, want: bool, note: str) -> None:
        level = DiagnosticStatus.OK if want == self._hold_sent else DiagnosticStatus.ERROR
        state = self.keeper.state()
        self._answer = status_message(ns, self.get_name(), "chaser",
                                      "hold" if self._hold_sent else "free",
                                      {"hold": self._hold_sent, "wanted": want,
                                       "triggered_at_s": state["triggered_at_s"],
                                       "chaser_z_ref_m": state["chaser_z_ref_m"],
                                       "note": note}, level)
        self._status_pub.publish(self._answer)

    def on_repeat(self, ns: int) -> None:
        if self._answer is not None:
            self._status_pub.publish(self._answer)

    def on_reset(self) -> None:
        self.keeper.reset()
        self._hold_sent = False


NODE_CLASS = StationKeepingNode    # what tools that start the node in-process take


def main(args=None) -> int:
    def body(node: StationKeepingNode) -> None:
        node.wait_for_physics()
        spin(node)

    return run_node(StationKeepingNode, body, args)


if __name__ == "__main__":
    raise SystemExit(main())
