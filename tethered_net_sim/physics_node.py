"""The physics node: a capture scenario (`CaptureRun`) in sim time, over ROS 2 topics.

It publishes what the chaser's sensors give (winch and tether joint states, chaser odometry,
pose and acceleration), ground truth under ``/truth``, ``/clock`` and scene markers, and
takes the winch command and the station-keeping switch from the controller nodes.

Lockstep (the default): at each control tick the node publishes the measurements and waits
until every controller due at that tick has answered with messages stamped with that tick,
so a run is the headless run, command for command. Free-running (``lockstep: false``) steps
on, paced at ``real_time_factor`` (0: as fast as it can), and applies the newest command
when it arrives. A controller that does not answer within ``controller_timeout_s`` (wall
time) gets a warning; the winch is then braked (locked) and station keeping left as it is,
until that controller answers again.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import AccelStamped, PoseStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, SetParametersResult
from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool
from visualization_msgs.msg import MarkerArray

from controllers import SpoolLimits, WinchCommand

from .capture import CaptureResult, CaptureRun, tether_stability_warning, warm_kernels
from .errors import SimulationError
from .node_main import StartupError, run_node
from .ros_interface import (
    FRAME_CHASER, FRAME_TARGET, FRAME_WORLD, KEEPER_TOPICS, MEASUREMENT_TOPICS, QOS_CLOCK,
    QOS_LATCHED, QOS_LATEST, QOS_RELIABLE, SERVICE_STATION_KEEPING, TOPIC_CHASER_ACCEL,
    TOPIC_CHASER_ODOM, TOPIC_CHASER_POSE, TOPIC_CLOCK, TOPIC_KEEPER_STATUS, TOPIC_LAW_STATUS,
    TOPIC_MARKERS, TOPIC_TETHER_STATE, TOPIC_TF, TOPIC_TRUTH_METRICS, TOPIC_TRUTH_TARGET_ODOM,
    TOPIC_TRUTH_VERDICTS, TOPIC_WINCH_COMMAND, TOPIC_WINCH_STATE, CommandError, RefilledStatus,
    SensorMessages, fill_odometry, ns_to_stamp, parse_command, parse_law_status,
    set_time, stamp_to_ns, status_message, status_values, take_pending)
from .scenario import ScenarioError, load_scenario
from .target_model import TargetModelError

try:  # not among the PyPI wheels; present on a ROS 2 install
    from geometry_msgs.msg import TransformStamped
    from tf2_msgs.msg import TFMessage
except ImportError:  # pragma: no cover - depends on the install
    TFMessage = None

RESEND_S = 0.5          # re-publish a tick's measurements this often while waiting (wall)
# While awaiting a tick's answers the node polls their subscriptions (an answer is seen within
# POLL_S; a wait through the executor costs ~0.3 ms of wait-set building per message) and
# gives the executor a turn every SPIN_EVERY_S for everything else.
POLL_S = 0.0001
SPIN_EVERY_S = 0.005
# ... and, between ticks too, at least this often (wall): a law that answers within a
# millisecond would otherwise leave parameter and service requests unserved all run
SERVE_EVERY_S = 0.05
ACK_TIMEOUT_S = 5.0     # wall time the node waits at the end for its readers' acknowledgements
NODE_NAME = "tethered_net_physics"
_LIVE = ("lockstep", "real_time_factor", "controller_timeout_s")


def loop_wall_text(wall_s: dict[str, float]) -> str:
    """The stepping loop's wall time by part (`PhysicsNode.wall_s`), for its log and the
    benchmark."""
    return (f"stepping loop {wall_s['loop']:.2f} s wall: physics steps "
            f"{wall_s['physics_steps']:.2f} s, awaiting the controllers "
            f"{wall_s['awaiting_controllers']:.2f} s, sampling {wall_s['sampling']:.2f} s, "
            f"messages {wall_s['messages']:.2f} s")


def _range(low: float, high: float) -> list[FloatingPointRange]:
    return [FloatingPointRange(from_value=low, to_value=high, step=0.0)]


class _Role:
    """One controller the lockstep waits for: the winch law or station keeping."""

    def __init__(self, name: str):
        self.name = name
        self.lost = False
        self.last_answer_wall = time.monotonic()


class PhysicsNode(Node):
    def __init__(self, **node_kwargs):
        super().__init__(NODE_NAME, **node_kwargs)
        p = self._declare
        scenario_name = p("scenario", "gain_scheduled_station_keeping",
                          "capture scenario: packaged name or YAML path", read_only=True)
        duration = p("duration_s", 0.0, "[s] sim time to run; 0: the scenario's duration",
                     _range(0.0, 1.0e6), read_only=True)
        self.lockstep = p("lockstep", True, "wait at each control tick for the controllers' "
                          "answer (deterministic); false: free-running")
        self.real_time_factor = p("real_time_factor", 0.0, "[-] pace sim time at this "
                                  "multiple of wall time; 0: as fast as possible",
                                  _range(0.0, 1000.0))
        self.controller_timeout_s = p("controller_timeout_s", 5.0, "[s] wall time a "
                                      "controller may take to answer before the winch is "
                                      "braked", _range(0.01, 3600.0))
        self.startup_timeout_s = p("startup_timeout_s", 30.0, "[s] wall time to wait for "
                                   "the controllers to appear before starting anyway",
                                   _range(0.0, 3600.0), read_only=True)
        sensor_period = p("sensor_period_s", 0.0, "[s] sim-time period of the sensor and "
                          "truth topics; 0: the scenario's output interval",
                          _range(0.0, 10.0), read_only=True)
        clock_period = p("clock_period_s", 0.0, "[s] sim-time period of /clock between "
                         "sensor samples (it is always sent with them); 0: only with them",
                         _range(0.0, 10.0), read_only=True)
        marker_period = p("marker_period_s", 2.0, "[s] sim-time period of /net/markers; 0: "
                          "none", _range(0.0, 100.0), read_only=True)
        self.output_dir = p("output_dir", "", "directory for series.csv, capture.json and "
                            "commands.csv at the end; empty: none", read_only=True)
        self.plots = p("plots", False, "also write the capture PNGs to output_dir",
                       read_only=True)
        self.recorders = p("recorders", 0, "subscribers besides the controllers (a recorder) "
                           "that must be matched on every topic before the first step",
                           read_only=True)
        try:
            scenario = load_scenario(scenario_name)
            self.run = CaptureRun(scenario, duration_s=duration or None)
        except (ScenarioError, TargetModelError, OSError) as err:
            raise StartupError(str(err) if isinstance(err, ScenarioError)   # (it names its file)
                               else f"scenario {scenario_name!r}: {err}") from None
        self.scenario = scenario
        sim = self.run.sim
        self._every = {
            "sensor": max(1, round((sensor_period or scenario.simulation.output_interval_s)
                                   / sim.dt_s)),
            "clock": max(1, round(clock_period / sim.dt_s)) if clock_period else 0,
            "marker": max(1, round(marker_period / sim.dt_s)) if marker_period else 0,
        }
        law_cfg = scenario.control.law_config
        self._limits = law_cfg.limits if law_cfg is not None else SpoolLimits()
        self._max_rate = scenario.winch.max_rate_rad_s
        self._roles = {"law": _Role("winch law")}
        if self.run.keep_every:
            self._roles["keeper"] = _Role("station keeping")

        self._pubs = {
            TOPIC_CLOCK: self.create_publisher(Clock, TOPIC_CLOCK, QOS_CLOCK),
            TOPIC_WINCH_STATE: self.create_publisher(JointState, TOPIC_WINCH_STATE,
                                                     QOS_RELIABLE),
            TOPIC_TETHER_STATE: self.create_publisher(JointState, TOPIC_TETHER_STATE,
                                                      QOS_RELIABLE),
            TOPIC_CHASER_ODOM: self.create_publisher(Odometry, TOPIC_CHASER_ODOM,
                                                     QOS_RELIABLE),
            TOPIC_CHASER_ACCEL: self.create_publisher(AccelStamped, TOPIC_CHASER_ACCEL,
                                                      QOS_RELIABLE),
            TOPIC_CHASER_POSE: self.create_publisher(PoseStamped, TOPIC_CHASER_POSE,
                                                     QOS_RELIABLE),
            TOPIC_TRUTH_METRICS: self.create_publisher(DiagnosticArray, TOPIC_TRUTH_METRICS,
                                                       QOS_RELIABLE),
            TOPIC_TRUTH_TARGET_ODOM: self.create_publisher(Odometry, TOPIC_TRUTH_TARGET_ODOM,
                                                           QOS_RELIABLE),
            TOPIC_TRUTH_VERDICTS: self.create_publisher(DiagnosticArray, TOPIC_TRUTH_VERDICTS,
                                                        QOS_LATCHED),
            TOPIC_MARKERS: self.create_publisher(MarkerArray, TOPIC_MARKERS, QOS_LATEST),
        }
        if TFMessage is not None:
            self._pubs[TOPIC_TF] = self.create_publisher(TFMessage, TOPIC_TF, QOS_RELIABLE)
        self._markers = None
        if self._every["marker"]:
            from .markers import SceneMarkers

            self._markers = SceneMarkers(sim)

        self._command: tuple[int, object] | None = None       # (stamp, parsed | error)
        self._law_status: tuple[int, object] | None = None    # (stamp, LawStatus | error)
        self._keeper_status: tuple[int, dict] | None = None
        self._awaiting_ns: int | None = None                  # the tick being waited for
        self._applied_ns = -1
        self._truth_status = RefilledStatus("capture", "truth",
                                            "ground truth: no sensor gives these")
        # messages made once and refilled for every sample (making one costs more)
        self._sensor_msgs = SensorMessages()
        self._pose = PoseStamped(header=self._sensor_msgs.odom.header,
                                 pose=self._sensor_msgs.odom.pose.pose)
        self._clock_msg = Clock()   # (not _clock: rclpy's Node keeps its clock there)
        self._target_odom = Odometry()
        self._target_odom.header.frame_id = FRAME_WORLD
        self._target_odom.child_frame_id = FRAME_TARGET
        self._command_sub = self.create_subscription(JointState, TOPIC_WINCH_COMMAND,
                                                     self._on_command, QOS_RELIABLE)
        self._law_status_sub = self.create_subscription(
            DiagnosticArray, TOPIC_LAW_STATUS, self._on_law_status, QOS_RELIABLE)
        self._keeper_status_sub = self.create_subscription(
            DiagnosticArray, TOPIC_KEEPER_STATUS, self._on_keeper_status, QOS_RELIABLE)
        self.create_service(SetBool, SERVICE_STATION_KEEPING, self._on_station_keeping)
        self.result: CaptureResult | None = None
        self.rejected_commands = 0
        self._served_wall = time.monotonic()     # the executor's last turn
        self._clock_checked_wall = 0.0
        self.other_clock_sources = 0             # other /clock publishers seen (warned once)
        self.published: dict[str, int] = {}      # messages sent, per topic
        self.tick_resends = 0
        # where the stepping loop's wall time went (published.json, the log, the benchmark):
        # physics steps, lockstep waits for the controllers' answers, sampling the outputs,
        # sending messages; the loop's remainder is the control bookkeeping and any pacing
        self.wall_s: dict[str, float] = {}
        self.add_on_set_parameters_callback(self._on_set)
        self.get_logger().info(
            f"scenario {scenario.name!r}: {self.run.duration_s} s of sim time in steps of "
            f"{sim.dt_s} s, {'lockstep' if self.lockstep else 'free-running'}")
        warning = tether_stability_warning(scenario)
        if warning is not None:
            self.get_logger().warning(warning)

    def _publish(self, topic: str, msg) -> None:
        self._pubs[topic].publish(msg)
        self.published[topic] = self.published.get(topic, 0) + 1

    def _declare(self, name, default, description, ranges=None, read_only=False):
        desc = ParameterDescriptor(description=description, read_only=read_only)
        if ranges:
            desc.floating_point_range = ranges
        self.declare_parameter(name, default, desc)
        return self.get_parameter(name).value

    def _on_set(self, params) -> SetParametersResult:
        """The live parameters (not read_only) take effect at the next step."""
        for param in params:
            if param.name in _LIVE:
                setattr(self, param.name, param.value)
        return SetParametersResult(successful=True)

    # ------------------------------------------------------------------ incoming
    def _keeps(self, held: tuple | None, ns: int) -> bool:
        """In lockstep, an answer to the awaited tick is not displaced by a message with
        another stamp (a stray `ros2 topic pub`, a late answer)."""
        return (self.lockstep and held is not None and held[0] == self._awaiting_ns
                and ns != self._awaiting_ns)

    @staticmethod
    def _stands(held: tuple | None, ns: int, error: type[Exception]) -> bool:
        """Whether ``held`` is a good answer (not an ``error``) stamped ``ns``, which a bad
        message of the same stamp must not displace."""
        return held is not None and held[0] == ns and not isinstance(held[1], error)

    def _ahead(self, topic: str, ns: int) -> bool:
        """A message stamped after the present sim time answers no measurement yet sent:
        taken, it would hold the place of every answer up to that time."""
        now_ns = self.run.sim.time_ns
        if ns <= now_ns:
            return False
        self.get_logger().warning(f"{topic} stamped {ns / 1e9:.3f} s, ahead of sim time "
                                  f"{now_ns / 1e9:.3f} s: ignored", throttle_duration_sec=1.0)
        return True

    def _on_command(self, msg: JointState) -> None:
        ns = stamp_to_ns(msg.header.stamp)
        if self._keeps(self._command, ns):
            self.get_logger().warning(f"{TOPIC_WINCH_COMMAND} stamped {ns / 1e9:.3f} s while "
                                      "waiting for another tick: ignored",
                                      throttle_duration_sec=1.0)
            return
        if self._ahead(TOPIC_WINCH_COMMAND, ns):
            return
        try:
            parsed = parse_command(msg)
        except CommandError as err:
            self.rejected_commands += 1
            self.get_logger().warning(f"{TOPIC_WINCH_COMMAND} rejected: {err}",
                                      throttle_duration_sec=1.0)
            if self._stands(self._command, ns, CommandError):
                return      # a rejected message changes nothing: the tick's answer stands
            parsed = err
        self._command = (ns, parsed)
        self._answered("law", ns)

    def _on_law_status(self, msg: DiagnosticArray) -> None:
        ns = stamp_to_ns(msg.header.stamp)
        if self._keeps(self._law_status, ns) or self._ahead(TOPIC_LAW_STATUS, ns):
            return
        try:
            status = parse_law_status(msg)
        except ValueError as err:
            self.get_logger().warning(str(err), throttle_duration_sec=1.0)
            if self._stands(self._law_status, ns, ValueError):
                return      # as for a command: the tick's good status stands
            status = err
        self._law_status = (ns, status)
        self._answered("law", ns)

    def _on_keeper_status(self, msg: DiagnosticArray) -> None:
        ns = stamp_to_ns(msg.header.stamp)
        if self._keeps(self._keeper_status, ns) or self._ahead(TOPIC_KEEPER_STATUS, ns):
            return
        self._keeper_status = (ns, status_values(msg))
        self._answered("keeper", ns)

    def _answered(self, role: str, ns: int) -> None:
        r = self._roles.get(role)
        if r is None:
            return
        r.last_answer_wall = time.monotonic()
        if r.lost:
            r.lost = False
            self.get_logger().info(f"{r.name} controller answers again; it is waited for "
                                   "from the next tick")

    def _on_station_keeping(self, request: SetBool.Request, response: SetBool.Response):
        self.run.set_hold(bool(request.data))
        response.success = True
        response.message = (f"station keeping {'on' if request.data else 'off'} at "
                            f"t = {self.run.sim.time_s:.3f} s")
        return response

    # ------------------------------------------------------------------ outgoing
    def _publish_sensors(self, ns: int) -> None:
        run = self.run
        rigid = run.sim.rigid
        m = run.measure()
        q = tuple(float(v) for v in rigid.orientation_xyzw)
        msgs = self._sensor_msgs.fill(m, ns, q, tuple(float(v) for v in
                                                      rigid.angular_velocity_rad_s))
        for topic, msg in zip(MEASUREMENT_TOPICS, msgs):
            self._publish(topic, msg)
        self._publish(TOPIC_CHASER_POSE, self._pose)     # shares the odometry's header, pose
        if TOPIC_TF in self._pubs:
            self._publish_tf(ns, msgs[2])

    def _publish_tf(self, ns: int, odom: Odometry) -> None:
        rigid = self.run.sim.rigid
        chaser = TransformStamped()
        chaser.header = odom.header
        chaser.child_frame_id = FRAME_CHASER
        p = odom.pose.pose.position
        chaser.transform.translation.x, chaser.transform.translation.y = p.x, p.y
        chaser.transform.translation.z = p.z
        chaser.transform.rotation = odom.pose.pose.orientation
        target = TransformStamped()
        target.header = odom.header
        target.child_frame_id = FRAME_TARGET
        t = target.transform
        t.translation.x, t.translation.y, t.translation.z = (
            float(v) for v in rigid.target_position_m)
        t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w = (
            float(v) for v in rigid.target_orientation_xyzw)
        self._publish(TOPIC_TF, TFMessage(transforms=[chaser, target]))

    def _publish_clock(self, ns: int) -> None:
        set_time(self._clock_msg.clock, ns)
        self._publish(TOPIC_CLOCK, self._clock_msg)

    def _publish_truth(self, ns: int) -> None:
        self._publish(TOPIC_TRUTH_METRICS, self._truth_status.fill(ns, self.run.last_sample()))
        rigid = self.run.sim.rigid
        self._publish(TOPIC_TRUTH_TARGET_ODOM, fill_odometry(
            self._target_odom, ns, tuple(float(v) for v in rigid.target_position_m),
            tuple(float(v) for v in rigid.target_orientation_xyzw),
            tuple(float(v) for v in rigid.target_velocity_m_s),
            tuple(float(v) for v in rigid.target_angular_velocity_rad_s)))

    def _publish_verdicts(self, result: CaptureResult) -> None:
        arr = DiagnosticArray()
        arr.header.stamp = ns_to_stamp(self.run.sim.time_ns)
        for name, verdict in result.verdicts.to_dict().items():
            passed = verdict.get("passed")
            level = DiagnosticStatus.OK if passed else DiagnosticStatus.WARN
            values = {k: v for k, v in verdict.items()}
            arr.status.append(status_message(0, f"capture/{name}", "truth",
                                             {True: "yes", False: "no"}.get(passed, "n/a"),
                                             values, level).status[0])
        self._publish(TOPIC_TRUTH_VERDICTS, arr)

    # ------------------------------------------------------------------ the loop
    def wait_for_controllers(self, executor) -> bool:
        """Wait (wall time) until the controllers are matched on every topic of the tick."""
        readers = {"law": MEASUREMENT_TOPICS, "keeper": KEEPER_TOPICS}
        needs = [(pub, self.recorders + sum(topic in readers[r] for r in self._roles))
                 for topic, pub in self._pubs.items()]
        wants = [self._law_status_sub]
        if "keeper" in self._roles:
            wants.append(self._keeper_status_sub)
        start = time.monotonic()
        deadline = start + self.startup_timeout_s
        while self.context.ok():
            ready = (all(pub.get_subscription_count() >= n for pub, n in needs)
                     and all(sub.get_publisher_count() >= 1 for sub in wants))
            if ready:
                self.get_logger().info(f"controllers matched after "
                                       f"{time.monotonic() - start:.2f} s: stepping")
                return True
            if time.monotonic() > deadline:
                self.get_logger().warning(
                    f"controllers not all up after {self.startup_timeout_s} s; starting anyway "
                    "(they will time out)")
                return False
            executor.spin_once(timeout_sec=0.05)
        return False

    def run_to_end(self, executor) -> CaptureResult | None:
        """Step the whole scenario; returns the result (None if ROS shut down first)."""
        run = self.run
        sim = run.sim
        every = self._every
        wall0 = time.monotonic()
        clock = time.perf_counter
        loop0 = clock()
        # wall time spent on: physics steps, awaiting answers, sampling, sending messages
        steps_s = awaiting_s = sampling_s = messages_s = 0.0
        interrupted = False
        try:
            while True:
                k = sim.step_count
                ns = sim.time_ns
                law_due, keeper_due = run.law_due, run.keeper_due
                tick = law_due or keeper_due
                t0 = clock()
                if tick or k % every["sensor"] == 0:
                    if not self.context.ok():   # (asked here, not every step: it costs 8 us)
                        break
                    self._publish_sensors(ns)
                    self._publish_clock(ns)
                elif every["clock"] and k % every["clock"] == 0:
                    self._publish_clock(ns)
                markers_due = self._markers is not None and k % every["marker"] == 0
                t1 = clock()
                messages_s += t1 - t0
                if tick:
                    if self.lockstep:
                        # what does not depend on the answers, done while the controllers work
                        if markers_due:
                            self._publish(TOPIC_MARKERS, self._markers.build(ns))
                            markers_due = False
                        t2 = clock()
                        run.prepare_outputs()
                        t3 = clock()
                        self._await_answers(executor, ns, law_due, keeper_due)
                        t4 = clock()
                        messages_s += t2 - t1
                        sampling_s += t3 - t2
                        awaiting_s += t4 - t3
                    else:
                        for _ in range(8):
                            executor.spin_once(timeout_sec=0.0)
                        self.check_clock_sources()
                    self._apply_answers(ns, law_due, keeper_due)
                    run.record_tick()
                t0 = clock()
                sampled = run.record_outputs()
                t1 = clock()
                sampling_s += t1 - t0
                if sampled:
                    self._publish_truth(ns)
                if markers_due:
                    self._publish(TOPIC_MARKERS, self._markers.build(ns))
                t0 = clock()
                messages_s += t0 - t1
                if self.real_time_factor > 0.0 and k % every["sensor"] == 0:
                    ahead = wall0 + sim.time_s / self.real_time_factor - time.monotonic()
                    if ahead > 0.0:
                        time.sleep(ahead)
                    t0 = clock()
                stepped = run.step_physics()
                steps_s += clock() - t0
                if not stepped:
                    break
        except KeyboardInterrupt:     # a signal raised in a sleep (pacing) or a wait
            interrupted = True
        self.wall_s = {"loop": clock() - loop0, "physics_steps": steps_s,
                       "awaiting_controllers": awaiting_s, "sampling": sampling_s,
                       "messages": messages_s}
        if interrupted or not self.context.ok():
            if self.output_dir:     # stopped by a signal: what ran is kept, as tnet capture does
                from .capture_io import write_capture_outputs

                write_capture_outputs(run.partial_result(), Path(self.output_dir), plots=False)
            return None
        self.result = run.result()
        self._publish_verdicts(self.result)
        self._publish_clock(sim.time_ns)
        # nothing sent may be lost when the process ends: wait for the readers' acks
        for topic, pub in self._pubs.items():
            if not pub.wait_for_all_acked(Duration(seconds=ACK_TIMEOUT_S)):
                self.get_logger().warning(f"{topic}: not every reader acknowledged the last "
                                          f"messages within {ACK_TIMEOUT_S} s")
        if self.output_dir:
            from .capture_io import write_capture_outputs

            write_capture_outputs(self.result, Path(self.output_dir), plots=self.plots)
            (Path(self.output_dir) / "published.json").write_text(json.dumps(
                {"topics": self.published, "tick_resends": self.tick_resends,
                 "wall_s": self.wall_s}, indent=2) + "\n")
        self.get_logger().info(loop_wall_text(self.wall_s))
        v = self.result.verdicts.to_dict()
        self.get_logger().info("done: " + ", ".join(
            f"{k} {({True: 'yes', False: 'no'}).get(d.get('passed'), 'n/a')}"
            for k, d in v.items()))
        return self.result

    def _due_roles(self, ns: int, law_due: bool, keeper_due: bool) -> list[str]:
        return [r for r, due in (("law", law_due), ("keeper", keeper_due))
                if due and r in self._roles]

    def _has_answer(self, role: str, ns: int) -> bool:
        if role == "law":
            return (self._command is not None and self._command[0] == ns
                    and self._law_status is not None and self._law_status[0] == ns)
        return self._keeper_status is not None and self._keeper_status[0] == ns

    def _await_answers(self, executor, ns: int, law_due: bool, keeper_due: bool) -> None:
        waiting = [r for r in self._due_roles(ns, law_due, keeper_due)
                   if not self._roles[r].lost]
        # set first: what comes in from here on is measured against this tick (an answer to
        # it is kept, a stray or late one does not displace it)
        self._awaiting_ns = ns
        if any(r.lost for r in self._roles.values()):
            # take what a lost controller sent meanwhile: an answer makes it rejoin
            for _ in range(8):
                executor.spin_once(timeout_sec=0.0)
            self._served_wall = time.monotonic()
        elif time.monotonic() - self._served_wall >= SERVE_EVERY_S:
            executor.spin_once(timeout_sec=0.0)     # parameters, the service, between ticks
            self._served_wall = time.monotonic()
            self.check_clock_sources()
        start = time.monotonic()
        resend = start + RESEND_S
        spun = start
        while waiting and self.context.ok():
            waiting = [r for r in waiting if not self._has_answer(r, ns)]
            if not waiting:
                break
            now = time.monotonic()
            if now - start > self.controller_timeout_s:
                for r in waiting:
                    role = self._roles[r]
                    role.lost = True
                    what = ("winch braked (locked)" if r == "law"
                            else "station keeping left as it is")
                    self.get_logger().warning(
                        f"{role.name} controller did not answer the tick at t = "
                        f"{ns / 1e9:.3f} s within {self.controller_timeout_s} s: {what} until "
                        "it answers again; not waited for meanwhile")
                break
            if now > resend:  # a sample lost at startup: send the tick again
                self._publish_sensors(ns)
                self.tick_resends += 1
                resend = now + RESEND_S
            if self._take_answers():
                continue
            if now - spun >= SPIN_EVERY_S:
                # the executor for the rest (parameters, the station-keeping service)
                executor.spin_once(timeout_sec=0.0)
                spun = self._served_wall = now
            else:
                time.sleep(POLL_S)

    def check_clock_sources(self) -> int:
        """Warn (once) when another node publishes /clock on this domain: a second physics
        node or a player. The controllers would then see sim time jump back and forth, and a
        law resets on each jump. Looked at once a second (wall)."""
        now = time.monotonic()
        if now - self._clock_checked_wall < 1.0:
            return self.other_clock_sources
        self._clock_checked_wall = now
        others = self.count_publishers(TOPIC_CLOCK) - 1
        if others > self.other_clock_sources:
            self.get_logger().warning(
                f"{others} other node(s) publish {TOPIC_CLOCK} on this ROS domain (a second "
                "physics node, a player?): the controllers see both sim times; give each "
                "graph its own ROS_DOMAIN_ID")
        self.other_clock_sources = max(others, self.other_clock_sources)
        return self.other_clock_sources

    def _take_answers(self) -> bool:
        """Take the answers already here, without an executor cycle (~0.3 ms) each; True if
        any came."""
        took = False
        for sub, callback in ((self._command_sub, self._on_command),
                              (self._law_status_sub, self._on_law_status),
                              (self._keeper_status_sub, self._on_keeper_status)):
            pending = take_pending(sub)
            while pending is not None:
                took = True
                callback(pending)
                pending = take_pending(sub)
        return took

    def _apply_answers(self, ns: int, law_due: bool, keeper_due: bool) -> None:
        run = self.run
        if law_due:
            law = self._roles["law"]
            if self.lockstep and law.lost:
                self._brake()
            elif not self.lockstep and (time.monotonic() - law.last_answer_wall
                                        > self.controller_timeout_s):
                if not law.lost:
                    law.lost = True
                    self.get_logger().warning(
                        f"no winch command for {self.controller_timeout_s} s: winch braked")
                self._brake()
            elif self._command is not None and (self._command[0] == ns or not self.lockstep):
                cmd_ns, parsed = self._command
                if self.lockstep or cmd_ns > self._applied_ns:
                    self._applied_ns = cmd_ns
                    self._apply_parsed(parsed, cmd_ns)
                else:
                    run.apply_command(run.command, self._stage())
        if keeper_due and "keeper" in self._roles:
            status = self._keeper_status
            if status is not None and status[0] == ns:
                hold = status[1].get("hold") == "true"
                if hold != run.hold:
                    self.get_logger().warning(
                        f"station keeping reports hold={hold} but the chaser is "
                        f"{'held' if run.hold else 'free'}")

    def _stage(self):
        st = self._law_status
        return None if st is None or isinstance(st[1], ValueError) else st[1].stage

    def _apply_parsed(self, parsed, cmd_ns: int) -> None:
        run = self.run
        if isinstance(parsed, CommandError):
            run.apply_command(run.command, self._stage())   # previous command stays
            return
        st = self._law_status
        if st is not None and st[0] == cmd_ns and not isinstance(st[1], ValueError):
            phase, closing, stage = st[1].phase, st[1].closing, st[1].stage
        else:
            phase, closing, stage = "external", run.command.closing, self._stage()
        rate = parsed.rate_rad_s
        if parsed.mode == "velocity":
            r = run.sim.winch_radius_m
            low = max(-self._limits.max_spool_out_m_s / r, -self._max_rate)
            high = min(self._limits.max_spool_in_m_s / r, self._max_rate)
            clamped = min(max(rate, low), high)
            if clamped != rate:
                self.get_logger().warning(
                    f"{TOPIC_WINCH_COMMAND}: {rate} rad/s is outside the spooling limits "
                    f"[{low:.4g}, {high:.4g}] rad/s; clamped", throttle_duration_sec=1.0)
                rate = clamped
        run.apply_command(WinchCommand(parsed.mode, rate, phase, closing), stage)

    def _brake(self) -> None:
        self.run.apply_command(WinchCommand("locked", 0.0, "controller_timeout",
                                            self.run.command.closing), None)

    def destroy_node(self):
        self.run.close()
        return super().destroy_node()


def run_physics(node: PhysicsNode, executor) -> int:
    """Warm the kernels, wait for the controllers, step to the end. A run the model cannot
    continue (SimulationError: the tether particle pool exhausted) is logged in one line, as
    `tnet` reports it, and gives exit code 1 instead of a traceback."""
    warm_kernels(node.scenario)     # while discovery matches the controllers
    node.wait_for_controllers(executor)
    try:
        result = node.run_to_end(executor)
    except SimulationError as err:
        node.get_logger().error(f"the run stopped: {err}")
        return 1
    if result is None:      # SIGINT or SIGTERM: say so, a wrapper sees only the exit code
        kept = (f"the run so far is in {node.output_dir}/ (series.csv, commands.csv, "
                "capture.json with interrupted_at_s)" if node.output_dir else "no outputs")
        node.get_logger().warning(
            f"interrupted at t = {node.run.sim.time_s:.3f} s of {node.run.duration_s:g} s: "
            f"the run is not complete; {kept}")
    return 0


def main(args=None) -> int:
    def body(node: PhysicsNode) -> int:
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        return run_physics(node, executor)

    return run_node(PhysicsNode, body, args)


if __name__ == "__main__":
    raise SystemExit(main())
