"""The ROS 2 nodes in-process with rclpy: topics and types, sim-time stamps, the lockstep
wait, the controller timeout, bad commands, live parameters, and equality with headless."""

from __future__ import annotations

import math
import time
from pathlib import Path

import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import AccelStamped, PoseStamped
from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from visualization_msgs.msg import MarkerArray

from controllers.nodes.gain_scheduled_node import GainScheduledNode
from controllers.nodes.open_loop_node import OpenLoopNode
from controllers.nodes.pd_tension_node import PDTensionNode
from controllers.nodes.station_keeping_node import StationKeepingNode
from tethered_net_sim.capture import run_capture
from tethered_net_sim.graph import DomainLease
from tethered_net_sim.physics_node import PhysicsNode
from tethered_net_sim.ros_interface import TOPIC_WINCH_COMMAND, stamp_to_ns, status_message
from tethered_net_sim.scenario import load_scenario, scenario_to_dict

from _ros import ros_context, spinning

ROOT_CONFIG = Path(__file__).resolve().parents[1] / "config"

EXPECTED_TOPICS = {
    "/clock": "rosgraph_msgs/msg/Clock",
    "/winch/joint_states": "sensor_msgs/msg/JointState",
    "/tether/joint_states": "sensor_msgs/msg/JointState",
    "/chaser/odom": "nav_msgs/msg/Odometry",
    "/chaser/pose": "geometry_msgs/msg/PoseStamped",
    "/chaser/accel": "geometry_msgs/msg/AccelStamped",
    "/winch/joint_command": "sensor_msgs/msg/JointState",
    "/winch/controller_status": "diagnostic_msgs/msg/DiagnosticArray",
    "/truth/capture/metrics": "diagnostic_msgs/msg/DiagnosticArray",
    "/truth/capture/verdicts": "diagnostic_msgs/msg/DiagnosticArray",
    "/truth/target/odom": "nav_msgs/msg/Odometry",
    "/net/markers": "visualization_msgs/msg/MarkerArray",
}
PROBED = {"/clock": Clock, "/winch/joint_states": JointState,
          "/tether/joint_states": JointState, "/chaser/odom": Odometry,
          "/chaser/pose": PoseStamped, "/chaser/accel": AccelStamped,
          "/truth/capture/metrics": DiagnosticArray, "/truth/target/odom": Odometry,
          "/net/markers": MarkerArray}


@pytest.fixture
def ros():
    lease = DomainLease()
    rclpy.init(domain_id=lease.domain_id)
    executor = SingleThreadedExecutor()
    nodes = []

    def add(node):
        nodes.append(node)
        executor.add_node(node)
        return node

    yield executor, add
    for node in nodes:
        executor.remove_node(node)
        node.destroy_node()
    executor.shutdown()
    rclpy.shutdown()
    lease.release()


def params(**values) -> dict:
    return {"parameter_overrides": [Parameter(k, value=v) for k, v in values.items()]}


def drain(executor, seconds: float = 0.5) -> None:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.01)


def scenario_file(tmp_path, name: str, overrides: dict) -> str:
    import yaml

    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(scenario_to_dict(load_scenario(name, overrides))))
    return str(path)


def run_with_law_in_thread(executor, physics, law):
    """Run the physics node to the end with the law node spinning in a thread of its own
    (so that a slow law really is slow for the physics node)."""
    try:
        with spinning(law):
            physics.wait_for_controllers(executor)
            return physics.run_to_end(executor)
    finally:
        law.destroy_node()


def test_topics_types_and_sim_time_stamps(ros):
    executor, add = ros
    physics = add(PhysicsNode(**params(scenario="open_loop", duration_s=1.0,
                                       marker_period_s=0.5, use_sim_time=True)))
    add(OpenLoopNode(**params(scenario="open_loop", use_sim_time=True)))
    probe = add(rclpy.create_node("probe"))
    got = {t: [] for t in PROBED}
    for topic, kind in PROBED.items():
        probe.create_subscription(kind, topic, got[topic].append, QoSProfile(depth=1000))
    verdicts = []
    probe.create_subscription(DiagnosticArray, "/truth/capture/verdicts", verdicts.append,
                              QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                         durability=DurabilityPolicy.TRANSIENT_LOCAL))
    assert physics.wait_for_controllers(executor)
    result = physics.run_to_end(executor)
    drain(executor)

    names = dict((n, t[0]) for n, t in probe.get_topic_names_and_types())
    for topic, kind in EXPECTED_TOPICS.items():
        assert names.get(topic) == kind, topic
    # sensors at the output interval (0.05 s) from t = 0 to 1 s, stamped in sim time
    stamps = [stamp_to_ns(m.header.stamp) for m in got["/winch/joint_states"]]
    assert stamps == [k * 50_000_000 for k in range(21)]
    for topic in ("/tether/joint_states", "/chaser/odom", "/chaser/accel", "/chaser/pose"):
        assert [stamp_to_ns(m.header.stamp) for m in got[topic]] == stamps, topic
    clock = [stamp_to_ns(m.clock) for m in got["/clock"]]
    assert clock == sorted(clock) and clock[-1] == 1_000_000_000
    assert len(clock) >= 21                  # with every sensor sample at least
    winch = got["/winch/joint_states"][-1]
    assert list(winch.name) == ["winch"] and len(winch.effort) == 1
    assert list(got["/tether/joint_states"][-1].name) == ["tether_1", "tether_2"]
    assert got["/chaser/odom"][0].header.frame_id == "world"
    assert got["/chaser/odom"][0].child_frame_id == "chaser"
    # the pose is the odometry's, sample by sample (the node refills one set of messages)
    assert all(p.pose == o.pose.pose and p.header == o.header
               for p, o in zip(got["/chaser/pose"], got["/chaser/odom"]))
    target = got["/truth/target/odom"]
    assert [stamp_to_ns(m.header.stamp) for m in target] == stamps
    assert (target[-1].header.frame_id, target[-1].child_frame_id) == ("world", "target")
    assert len(got["/net/markers"]) == 3     # t = 0, 0.5, 1.0 (marker_period_s 0.5)
    net = got["/net/markers"][0].markers[0]
    assert net.ns == "net" and len(net.points) == 2 * len(result.thread_nodes)
    truth = {kv.key: kv.value for kv in got["/truth/capture/metrics"][-1].status[0].values}
    assert float(truth["time_s"]) == pytest.approx(1.0)
    assert float(truth["mouth_area_ratio"]) == result.series["mouth_area_ratio"][-1]
    assert verdicts and {s.name for s in verdicts[0].status} == {
        "capture/first_contact", "capture/closure", "capture/slip_off", "capture/containment"}


def test_lockstep_waits_for_a_slow_controller(ros):
    """A law that takes 20 ms of wall time per tick still sets every step's command: the
    run equals the headless one (a physics node that did not wait would lag a tick)."""
    executor, add = ros
    duration = 15.3                          # over the 15 s switch to spooling out
    physics = add(PhysicsNode(**params(scenario="open_loop", duration_s=duration,
                                       marker_period_s=0.0)))
    law = OpenLoopNode(**params(scenario="open_loop"))
    slow_tick = law.on_tick

    def on_tick(ns, m):
        time.sleep(0.02)
        slow_tick(ns, m)

    law.on_tick = on_tick
    result = run_with_law_in_thread(executor, physics, law)
    reference = run_capture(load_scenario("open_loop"), duration_s=duration)
    assert result.commands == reference.commands
    assert result.final_state_digest == reference.final_state_digest
    assert all(c.phase != "controller_timeout" for _, c, _ in result.commands)


def test_controller_timeout_brakes_the_winch_and_the_node_steps_on(ros, caplog):
    executor, add = ros
    physics = add(PhysicsNode(**params(scenario="open_loop", duration_s=0.5,
                                       controller_timeout_s=0.2, startup_timeout_s=0.0,
                                       marker_period_s=0.0)))
    t0 = time.monotonic()
    result = physics.run_to_end(executor)
    # the first tick waits 0.2 s; the lost controller is not waited for again
    assert time.monotonic() - t0 < 5.0
    assert len(result.commands) == 6
    assert all(c.mode == "locked" and c.phase == "controller_timeout"
               for _, c, _ in result.commands)
    assert result.series["winch_rate_rad_s"].max() == 0.0
    assert physics.run.sim.step_count == 500


def test_bad_commands_are_rejected_and_physics_keeps_stepping(ros):
    executor, add = ros
    physics = add(PhysicsNode(**params(scenario="open_loop", duration_s=0.3, lockstep=False,
                                       controller_timeout_s=100.0, startup_timeout_s=0.0,
                                       marker_period_s=0.0)))
    probe = add(rclpy.create_node("commander"))
    pub = probe.create_publisher(JointState, TOPIC_WINCH_COMMAND, 50)
    bad = [dict(name=["winch"], velocity=[math.nan]),
           dict(name=["winch"], velocity=[math.inf]),
           dict(name=["winch"], velocity=[1.0, 2.0]),
           dict(name=["spool"], velocity=[1.0]),
           dict(name=["winch"], effort=[3.0]),
           dict(name=["winch"], position=[0.5]),
           dict(name=["winch"], velocity=[1.0], effort=[0.0])]
    end = time.monotonic() + 5.0
    while pub.get_subscription_count() < 1 and time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)
    for fields in bad:
        pub.publish(JointState(**fields))
    pub.publish(JointState(name=["winch"], velocity=[1.0e4]))   # beyond the spool limits
    drain(executor, 0.3)                                         # let them arrive
    result = physics.run_to_end(executor)
    assert physics.rejected_commands == len(bad)
    assert physics.run.sim.step_count == 300
    assert math.isfinite(physics.run.sim.x.sum())
    # the last (valid) one is applied, clamped to 2 m/s reel-in over the drum radius
    limit = 2.0 / physics.run.sim.winch_radius_m
    mode, rate = result.commands[-1][1].mode, result.commands[-1][1].rate_rad_s
    assert (mode, rate) == ("velocity", pytest.approx(limit))


def test_gains_are_live_parameters_with_ranges(ros):
    executor, add = ros
    node = add(PDTensionNode(**params(scenario="pd", kp_rad_s_per_n=-1.5)))
    assert node.law._config.kp_rad_s_per_n == -1.5           # a startup override
    desc = node.describe_parameter("kp_rad_s_per_n")
    assert desc.description and desc.floating_point_range[0].from_value == -100.0
    ok = node.set_parameters([Parameter("kd_rad_per_n", value=0.05)])[0]
    assert ok.successful and node.law._config.kd_rad_per_n == 0.05
    refused = node.set_parameters([Parameter("t_ref_n", value=-1.0)])[0]
    assert not refused.successful and node.law._config.t_ref_n == 20.0
    refused = node.set_parameters([Parameter("pd_start_s", value=10.0)])[0]
    assert not refused.successful and "lead_in" in refused.reason   # config's own check


def test_station_keeping_through_the_service_equals_headless(ros, tmp_path):
    executor, add = ros
    duration = 3.0
    # a threaded tether pulls the chaser from the first second (a folded one is slack)
    path = scenario_file(tmp_path, "gain_scheduled_station_keeping", {
        "tether.initial_layout": "threaded",
        "control.station_keeping.trigger_drop_m": 1.0e-5,
        "control.station_keeping.release_s": 2.5})
    physics = add(PhysicsNode(**params(scenario=path, duration_s=duration,
                                       marker_period_s=0.0)))
    add(GainScheduledNode(**params(scenario=path)))
    keeper = add(StationKeepingNode(**params(scenario=path)))
    keeper.start_listening()
    physics.wait_for_controllers(executor)
    result = physics.run_to_end(executor)
    reference = run_capture(load_scenario(path), duration_s=duration)
    labels = [e for _, e in reference.events]
    assert "station_keeping:on" in labels and "station_keeping:off" in labels
    assert sorted(result.events) == sorted(reference.events)
    assert result.commands == reference.commands
    assert result.final_state_digest == reference.final_state_digest


def test_gains_come_from_a_params_file(tmp_path):
    path = tmp_path / "gains.yaml"
    path.write_text("pd_tension_controller:\n  ros__parameters:\n    scenario: pd\n"
                    "    kp_rad_s_per_n: -0.75\n    max_spool_in_m_s: 1.5\n")
    with ros_context(["--ros-args", "--params-file", str(path)]) as context:
        node = PDTensionNode(context=context)
        cfg = node.law._config
        node.destroy_node()
    assert (cfg.kp_rad_s_per_n, cfg.limits.max_spool_in_m_s) == (-0.75, 1.5)
    assert cfg.kd_rad_per_n == 0.02                      # not in the file: the scenario's


def test_the_shipped_params_file_loads_into_every_controller():
    path = ROOT_CONFIG / "controllers.params.yaml"
    nodes = []
    with ros_context(["--ros-args", "--params-file", str(path)]) as context:
        try:
            for cls in (OpenLoopNode, PDTensionNode, GainScheduledNode, StationKeepingNode):
                nodes.append(cls(context=context))
        finally:
            for node in nodes:
                node.destroy_node()
    assert len(nodes) == 4


def test_free_running_applies_the_newest_command(ros):
    executor, add = ros
    physics = add(PhysicsNode(**params(scenario="open_loop", duration_s=1.0, lockstep=False,
                                       marker_period_s=0.0)))
    add(OpenLoopNode(**params(scenario="open_loop")))
    physics.wait_for_controllers(executor)
    result = physics.run_to_end(executor)
    assert physics.run.sim.step_count == 1000
    # commands arrive a tick or so late, but they are the law's
    assert {c.phase for _, c, _ in result.commands} <= {"initial", "free_deployment"}
    assert result.commands[-1][1].phase == "free_deployment"


def test_a_lost_controller_rejoins_the_lockstep_when_it_answers_again(ros):
    executor, add = ros
    physics = add(PhysicsNode(**params(scenario="open_loop", duration_s=2.0,
                                       controller_timeout_s=0.3, startup_timeout_s=0.0,
                                       marker_period_s=0.0)))
    law = OpenLoopNode(**params(scenario="open_loop"))
    late = {"ticks": 0}
    tick = law.on_tick

    def on_tick(ns, m):
        """The first answer comes only after the physics node has given up on it (so late
        however fast this machine is), then every answer is on time."""
        if late["ticks"] == 0:
            deadline = time.monotonic() + 10.0
            while not physics._roles["law"].lost and time.monotonic() < deadline:
                time.sleep(0.01)
        late["ticks"] += 1
        tick(ns, m)

    law.on_tick = on_tick
    result = run_with_law_in_thread(executor, physics, law)
    phases = [c.phase for _, c, _ in result.commands]
    assert phases[0] == "controller_timeout"           # braked while it was late
    assert phases[-1] == "free_deployment"             # and back in step afterwards
    assert not physics._roles["law"].lost


def test_real_time_factor_paces_sim_time(ros):
    """At real_time_factor 2, 1 s of sim time cannot take less than 0.5 s of wall time (the
    unpaced run takes about 0.2 s here)."""
    executor, add = ros
    physics = add(PhysicsNode(**params(scenario="open_loop", duration_s=1.0, lockstep=False,
                                       real_time_factor=2.0, startup_timeout_s=0.0,
                                       controller_timeout_s=100.0, marker_period_s=0.0)))
    t0 = time.monotonic()
    physics.run_to_end(executor)
    assert time.monotonic() - t0 >= 0.5 - 0.06      # paced at each 0.05 s sensor sample


def test_a_stray_command_does_not_displace_the_answer_of_the_tick(ros):
    """In lockstep, once the answer to the awaited tick is in, a command with another stamp
    (a `ros2 topic pub`, a late answer) does not replace it; free-running takes the newest."""
    executor, add = ros
    physics = add(PhysicsNode(**params(scenario="open_loop", duration_s=0.3,
                                       marker_period_s=0.0)))
    tick = 100_000_000

    def command(sec: int, nanosec: int, rate: float) -> JointState:
        msg = JointState(name=["winch"], velocity=[rate])
        msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
        return msg

    for _ in range(200):                                 # sim time 0.2 s
        physics.run.step_physics()
    physics._awaiting_ns = tick
    physics._on_command(command(0, tick, 1.0))           # the answer to the tick
    physics._on_command(command(0, 150_000_000, 5.0))    # a stray one after it
    assert physics._command[0] == tick and physics._command[1].rate_rad_s == 1.0
    physics.lockstep = False
    physics._on_command(command(0, 150_000_000, 5.0))
    assert physics._command[1].rate_rad_s == 5.0


def test_a_rejected_command_does_not_displace_the_answer_of_the_tick(ros):
    """A bad message with the awaited tick's stamp (a foreign echo of the law's command,
    `ros2 topic pub` at stamp 0 for the first tick) is rejected and changes nothing: the
    law's answer stands. A good status is not displaced by a bad one either."""
    executor, add = ros
    physics = add(PhysicsNode(**params(scenario="open_loop", duration_s=0.1,
                                       marker_period_s=0.0)))
    physics._awaiting_ns = 0
    physics._on_command(JointState(name=["winch"], velocity=[1.0]))
    physics._on_command(JointState(name=["winch"], velocity=[math.nan]))
    assert physics.rejected_commands == 1
    assert physics._command[0] == 0 and physics._command[1].rate_rad_s == 1.0
    good = status_message(0, "open_loop", "winch law", "ok",
                          {"phase": "free_deployment", "closing": False})
    physics._on_law_status(good)
    physics._on_law_status(DiagnosticArray())             # no status in it: refused
    assert physics._law_status[0] == 0 and not isinstance(physics._law_status[1], ValueError)


def test_a_command_stamped_ahead_of_sim_time_is_ignored(ros):
    """Taken, a command stamped 1000 s would outrank every answer of the law up to then in a
    free-running run; it answers no measurement sent yet, so it is ignored."""
    executor, add = ros
    physics = add(PhysicsNode(**params(scenario="open_loop", duration_s=0.1, lockstep=False,
                                       marker_period_s=0.0)))
    ahead = JointState(name=["winch"], velocity=[1.0])
    ahead.header.stamp.sec = 1000
    physics._on_command(ahead)
    assert physics._command is None
    physics._on_command(JointState(name=["winch"], velocity=[2.0]))   # stamp 0: now
    assert physics._command[1].rate_rad_s == 2.0


def test_the_live_parameters_of_the_physics_node_can_be_set(ros):
    """rclpy stamps a parameter event with the node's own clock: an attribute of ours must
    not take its place (a `rosgraph_msgs/Clock` there made every accepted change crash)."""
    executor, add = ros
    physics = add(PhysicsNode(**params(scenario="open_loop", duration_s=0.1,
                                       marker_period_s=0.0)))
    results = physics.set_parameters([Parameter("real_time_factor", value=0.5),
                                      Parameter("controller_timeout_s", value=2.5),
                                      Parameter("lockstep", value=False)])
    assert all(r.successful for r in results)
    assert (physics.real_time_factor, physics.controller_timeout_s, physics.lockstep) == (
        0.5, 2.5, False)
    refused = physics.set_parameters([Parameter("real_time_factor", value=math.nan)])
    assert not refused[0].successful and physics.real_time_factor == 0.5


def test_services_are_answered_during_a_lockstep_run(ros):
    """A law that answers within a millisecond leaves the physics node no wait in which to
    serve requests: it serves them between ticks too, here a parameter read while 3 s of
    sim time run at real time."""
    from rcl_interfaces.srv import GetParameters

    executor, add = ros
    physics = add(PhysicsNode(**params(scenario="open_loop", duration_s=3.0,
                                       real_time_factor=1.0, marker_period_s=0.0)))
    law = OpenLoopNode(**params(scenario="open_loop"))
    asker = rclpy.create_node("asker")
    client = asker.create_client(GetParameters, "/tethered_net_physics/get_parameters")
    replies = []

    def ask():
        time.sleep(1.0)                                  # into the run
        t0 = time.monotonic()
        future = client.call_async(GetParameters.Request(names=["real_time_factor"]))
        while not future.done() and time.monotonic() - t0 < 1.5:
            time.sleep(0.01)
        replies.append((future.result(), time.monotonic() - t0))

    import threading
    with spinning(asker):
        thread = threading.Thread(target=ask)
        thread.start()
        run_with_law_in_thread(executor, physics, law)
        thread.join()
    asker.destroy_node()
    reply, wait_s = replies[0]
    assert reply is not None, "no reply within 1.5 s"
    assert reply.values[0].double_value == 1.0
    assert wait_s < 0.5


def test_the_law_is_not_held_up_once_the_keeper_is_lost(ros):
    """With the station keeper gone (never started here), the law's answers to each tick are
    taken as they come: no tick waits for its measurements to be sent again."""
    executor, add = ros
    physics = add(PhysicsNode(**params(scenario="gain_scheduled_station_keeping",
                                       duration_s=1.0, controller_timeout_s=0.3,
                                       startup_timeout_s=0.0, marker_period_s=0.0)))
    law = GainScheduledNode(**params(scenario="gain_scheduled_station_keeping"))
    t0 = time.monotonic()
    result = run_with_law_in_thread(executor, physics, law)
    assert physics._roles["keeper"].lost and not physics._roles["law"].lost
    assert physics.tick_resends == 0
    assert all(c.phase != "controller_timeout" for _, c, _ in result.commands)
    assert time.monotonic() - t0 < 0.3 + 4.0       # the first tick's timeout, and the run


def test_a_release_time_between_never_and_zero_is_refused(ros):
    executor, add = ros
    with pytest.raises(Exception, match=r"release_s: must be -1 \(never\) or >= 0, got -0.5"):
        StationKeepingNode(**params(scenario="gain_scheduled_station_keeping",
                                    release_s=-0.5))
    keeper = add(StationKeepingNode(**params(scenario="gain_scheduled_station_keeping")))
    refused = keeper.set_parameters([Parameter("release_s", value=-0.5)])
    assert not refused[0].successful and "-1 (never)" in refused[0].reason
    assert keeper.set_parameters([Parameter("release_s", value=-1.0)])[0].successful
    assert keeper.keeper.config.release_s is None


def test_a_bundle_with_a_part_missing_waits_for_it_without_blocking_the_node(ros):
    """The law node polls briefly for the rest of a sensor bundle. A part that does not come
    gets no answer and must not hold the node (it returns to its executor after
    BURST_WAIT_S); the part arriving later completes the bundle, which is then answered."""
    from controllers.nodes.law_node import BURST_WAIT_S
    from tethered_net_sim.ros_interface import (MEASUREMENT_TOPICS, QOS_RELIABLE,
                                                SensorMessages)

    executor, add = ros
    law = add(OpenLoopNode(**params(scenario="open_loop")))
    source = add(rclpy.create_node("sensor_source"))
    answers = []
    source.create_subscription(JointState, TOPIC_WINCH_COMMAND,
                               lambda msg: answers.append(stamp_to_ns(msg.header.stamp)),
                               QOS_RELIABLE)
    kinds = (JointState, JointState, Odometry, AccelStamped)
    pubs = [source.create_publisher(k, t, QOS_RELIABLE)
            for k, t in zip(kinds, MEASUREMENT_TOPICS)]
    deadline = time.monotonic() + 10.0
    while (any(p.get_subscription_count() < 1 for p in pubs)
           or law._command_pub.get_subscription_count() < 1) and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    from controllers import Measurement
    measurement = Measurement(time_s=0.0, tether_length_m=(2.0, 2.0), tether_rate_m_s=(0.0, 0.0),
                              winch_angle_rad=0.0, winch_rate_rad_s=0.0, winch_torque_n_m=0.0,
                              chaser_position_m=(0.0, 0.0, 0.0),
                              chaser_velocity_m_s=(0.0, 0.0, 0.0),
                              chaser_acceleration_m_s2=(0.0, 0.0, 0.0))
    msgs = SensorMessages().fill(measurement, 0, (0.0, 0.0, 0.0, 1.0), (0.0, 0.0, 0.0))
    for pub, msg in zip(pubs[:3], msgs[:3]):        # the acceleration part never comes (yet)
        pub.publish(msg)
    start = time.monotonic()
    longest = 0.0
    while time.monotonic() - start < 0.5:
        t0 = time.monotonic()
        executor.spin_once(timeout_sec=0.01)
        longest = max(longest, time.monotonic() - t0)
    assert answers == []
    # the executor got control back after the brief poll, cycle after cycle
    assert longest < BURST_WAIT_S + 0.1
    pubs[3].publish(msgs[3])
    drain(executor, 0.5)
    assert answers == [0]


def test_a_run_that_stops_is_logged_in_one_line_and_exits_with_1(ros, capfd):
    """When the model cannot go on (here: a SimulationError raised at step 100, as an
    exhausted particle pool raises it) the physics node logs when and why and its run gives
    exit code 1, with no traceback."""
    from tethered_net_sim.errors import SimulationError
    from tethered_net_sim.physics_node import run_physics

    executor, add = ros
    physics = add(PhysicsNode(**params(scenario="open_loop", duration_s=0.5,
                                       controller_timeout_s=0.05, startup_timeout_s=0.0,
                                       marker_period_s=0.0)))
    sim = physics.run.sim
    step = sim.step

    def failing_step():
        if sim.step_count == 100:
            raise SimulationError("t = 0.100 s: the tether particle pool is exhausted")
        step()

    sim.step = failing_step
    assert run_physics(physics, executor) == 1
    assert sim.step_count == 100
    err = capfd.readouterr().err
    assert "the run stopped: t = 0.100 s: the tether particle pool is exhausted" in err
    assert "Traceback" not in err



def test_a_second_clock_source_on_the_domain_is_warned_of(ros):
    """Two physics nodes on one domain: each sees the other's /clock and says so."""
    executor, add = ros
    first = add(PhysicsNode(**params(scenario="open_loop", duration_s=0.1,
                                     marker_period_s=0.0)))
    assert first.check_clock_sources() == 0
    second = rclpy.create_node("second_clock")
    second.create_publisher(Clock, "/clock", 10)
    first._clock_checked_wall = 0.0
    end = time.monotonic() + 5.0
    while first.check_clock_sources() == 0 and time.monotonic() < end:
        first._clock_checked_wall = 0.0
        drain(executor, 0.05)
    assert first.other_clock_sources == 1
    second.destroy_node()
