"""Recording to MCAP, reading it with independent readers, killing the recorder, playing back,
the replay regression check and the report from a recording."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import re
import sys
import time
from pathlib import Path

import pytest
import rclpy
import yaml
from mcap.reader import make_reader
from rclpy.duration import Duration
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState

from tethered_net_sim.bag_reader import BagError, decode, open_bag
from tethered_net_sim.bag_report import OutputError, bag_report
from tethered_net_sim.bag_schema import SEPARATOR, msg_file
from tethered_net_sim.graph import run_graph
from tethered_net_sim.player_node import PlayerNode
from tethered_net_sim.replay_check import replay_check, replay_keeper_check
from tethered_net_sim.ros_interface import GRAPH_TOPICS, message_class, stamp_ns_of_cdr
from tethered_net_sim.scenario import load_scenario, scenario_from_dict, scenario_to_dict

from _ros import ros_context, spinning

ROOT = Path(__file__).resolve().parents[1]
DURATION_S = 3.0


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    """A 3 s PD run recorded through the graph; PD from 1 s so that gains matter."""
    tmp = tmp_path_factory.mktemp("rec")
    data = scenario_to_dict(load_scenario("pd"))
    data["simulation"]["duration_s"] = DURATION_S
    data["control"]["pd"]["lead_in"] = [{"start_s": 0.0, "mode": "free",
                                         "phase": "free_deployment", "closing": False}]
    data["control"]["pd"]["pd_start_s"] = 1.0
    data["name"] = "pd_early"
    scenario = scenario_from_dict(data)
    bag = tmp / "pd_early.mcap"
    run = run_graph(scenario, tmp / "graph", bag_path=bag)
    published = json.loads((tmp / "graph" / "published.json").read_text())
    return run, bag, published, scenario


def test_counts_equal_what_was_published(recording):
    run, bag_path, published, _ = recording
    bag = open_bag(bag_path)
    assert bag.complete and bag.profile == "ros2"
    assert published["tick_resends"] == 0                   # so one command per tick
    for topic, n in published["topics"].items():
        assert bag.counts[topic] == n, topic
    ticks = run.report["control_ticks"]
    assert bag.counts["/winch/joint_command"] == ticks
    assert bag.counts["/winch/controller_status"] == ticks
    assert set(bag.topics) == set(GRAPH_TOPICS) - {"/chaser/station_keeping/status"}


def test_the_physics_node_says_where_its_wall_time_went(recording):
    """published.json splits the stepping loop's wall time into its parts (the benchmark
    prints them): each is positive, and together they are the loop, all but its
    bookkeeping (a few percent at most)."""
    _, _, published, _ = recording
    w = published["wall_s"]
    parts = ("physics_steps", "awaiting_controllers", "sampling", "messages")
    assert all(w[p] > 0.0 for p in parts), w
    assert 0.9 * w["loop"] < sum(w[p] for p in parts) <= w["loop"], w


def test_rosbags_reads_and_deserializes_every_message(recording):
    from rosbags.highlevel import AnyReader

    _, bag_path, _, _ = recording
    counts = {}
    with AnyReader([bag_path]) as reader:           # types built from the embedded schemas
        for conn, _, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            assert msg is not None
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
    assert counts == open_bag(bag_path).counts


def test_mcap_ros2_decoder_decodes_every_message(recording):
    from mcap_ros2.decoder import DecoderFactory

    _, bag_path, _, _ = recording
    counts = {}
    with bag_path.open("rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        for _, channel, _, decoded in reader.iter_decoded_messages():
            assert decoded is not None
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    assert counts == open_bag(bag_path).counts


def test_schemas_are_the_installed_msg_text_in_rosbag2_layout(recording):
    _, bag_path, _, _ = recording
    bag = open_bag(bag_path)
    for type_name, text in bag.schemas.items():
        sections = text.split(SEPARATOR + "\n")
        assert sections[0].rstrip("\n") == msg_file(type_name).read_text().rstrip("\n")
        for section in sections[1:]:
            head, _, body = section.partition("\n")
            assert head.startswith("MSG: ")
            assert body.rstrip("\n") == msg_file(head[5:]).read_text().rstrip("\n"), head
    odom = bag.schemas["nav_msgs/msg/Odometry"]
    for dep in ("std_msgs/Header", "builtin_interfaces/Time", "geometry_msgs/Pose",
                "geometry_msgs/TwistWithCovariance", "geometry_msgs/Vector3"):
        assert f"MSG: {dep}\n" in odom


def test_qos_metadata_parses_and_is_what_was_offered(recording):
    _, bag_path, _, _ = recording
    for topic, _, meta in open_bag(bag_path).channels.values():
        profiles = yaml.safe_load(meta["offered_qos_profiles"])
        assert len(profiles) == 1, topic                     # one publisher each
        p = profiles[0]
        assert p["reliability"] == "reliable"
        assert p["durability"] == ("transient_local" if topic == "/truth/capture/verdicts"
                                   else "volatile")
        assert set(p["deadline"]) == {"sec", "nsec"}


def test_metadata_explains_the_recording(recording):
    _, bag_path, _, scenario = recording
    meta = open_bag(bag_path).metadata["tethered_net_sim"]
    assert meta["scenario"] == "pd_early" and meta["version"]
    assert scenario_from_dict(yaml.safe_load(meta["scenario_yaml"])) == scenario


def test_times_are_sim_time(recording):
    _, bag_path, _, _ = recording
    bag = open_bag(bag_path)
    for m in bag.messages():
        assert 0 <= m.publish_time_ns <= m.log_time_ns <= DURATION_S * 1e9
        if m.topic in ("/winch/joint_states", "/chaser/odom", "/clock"):
            assert m.publish_time_ns == stamp_ns_of_cdr(m.data)


def test_replay_check_passes_fresh_and_fails_with_a_changed_gain(recording):
    _, bag_path, _, _ = recording
    same = replay_check(bag_path)
    assert same.passed and same.ticks == 31 and same.identical == 31
    changed = replay_check(bag_path, {"kp_rad_s_per_n": -1.0})
    assert not changed.passed
    assert changed.differences[0].time_s == pytest.approx(1.0)   # PD starts at 1 s
    text = changed.text()
    assert "DIFFERENT" in text and "kp_rad_s_per_n=-1.0" in text and "t = 1.000 s" in text


@pytest.fixture(scope="module")
def keeper_recording(tmp_path_factory):
    """A 3 s gain-scheduled run with station keeping, recorded through the graph: PD from
    0.5 s draws the chaser down by micrometres, so a 2 um trigger holds it from 1.5 s, and
    the release lets it go at 2.5 s."""
    tmp = tmp_path_factory.mktemp("keeper")
    data = scenario_to_dict(load_scenario("gain_scheduled_station_keeping"))
    data["simulation"]["duration_s"] = DURATION_S
    law = data["control"]["gain_scheduled"]
    law["lead_in"] = [{"start_s": 0.0, "mode": "free", "phase": "free_deployment",
                       "closing": False}]
    law["pd_start_s"] = 0.5
    data["control"]["station_keeping"]["trigger_drop_m"] = 2e-6
    data["control"]["station_keeping"]["release_s"] = 2.5
    data["name"] = "keeper_early"
    bag = tmp / "keeper_early.mcap"
    run = run_graph(scenario_from_dict(data), tmp / "graph", bag_path=bag)
    return run, bag


def test_replay_check_of_the_station_keeping_node(keeper_recording):
    """Its holds replayed as recorded; a trigger it never reaches differs from the recorded
    hold at 1.5 s to the release; the law's check of the same recording passes as well."""
    run, bag = keeper_recording
    events = [label for _, label in run.report["events"]]
    assert "station_keeping:on" in events and "station_keeping:off" in events
    same = replay_keeper_check(bag)
    assert same.passed and same.ticks == 31 and same.identical == 31, same.text()
    assert "station keeping, 31 control ticks" in same.text()
    never = replay_keeper_check(bag, {"trigger_drop_m": 1.0})
    assert not never.passed and len(never.differences) == 10, never.text()
    first = never.differences[0]
    assert first.time_s == pytest.approx(1.5)
    assert first.recorded.startswith("hold true") and first.replayed.startswith("hold false")
    assert replay_check(bag).passed
    out = subprocess.run([sys.executable, "-m", "tethered_net_sim.cli", "replay-check",
                          str(bag), "--set", "trigger_drop_m=1"],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 1, out.stderr
    assert "identical: all 31 commands" in out.stdout and "DIFFERENT: 10 of 31 holds" in out.stdout


def test_a_parameter_the_node_does_not_have_is_refused(recording):
    # rclpy drops an override it has no declaration for: the check would pass unchanged
    _, bag_path, _, _ = recording
    with pytest.raises(BagError, match=r"the pd node has no parameter kp_rad_per_n "
                       r"\(its parameters: .*kp_rad_s_per_n"):
        replay_check(bag_path, {"kp_rad_per_n": -1.0})


def test_a_keeper_parameter_for_a_recording_without_station_keeping_is_refused(recording):
    _, bag_path, _, _ = recording
    out = subprocess.run([sys.executable, "-m", "tethered_net_sim.cli", "replay-check",
                          str(bag_path), "--set", "trigger_drop_m=1"],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 2 and "no station keeping" in out.stderr, out.stderr


def test_report_from_the_recording_equals_the_run(recording, tmp_path):
    run, bag_path, _, _ = recording
    summary = bag_report(bag_path, tmp_path / "report")
    # the series is the physics node's own, byte for byte
    assert ((tmp_path / "report" / "series.csv").read_bytes()
            == (run.out_dir / "series.csv").read_bytes())
    assert summary["verdicts_agree_with_recorded"] is True
    assert summary["verdicts"] == run.report["verdicts"]
    for name in ("capture.png", "deployment.png", "summary.md", "summary.json",
                 "winch_joint_states.csv", "tether_joint_states.csv", "chaser_odom.csv",
                 "winch_command.csv"):
        assert (tmp_path / "report" / name).is_file(), name
    assert "## Verdicts" in (tmp_path / "report" / "summary.md").read_text()
    events = [label for _, label in summary["events"]]
    assert events[:2] == ["phase:free_deployment", "phase:pd"]


def test_player_plays_topics_from_an_offset_with_clock(recording):
    _, bag_path, _, _ = recording
    bag = open_bag(bag_path)
    with ros_context() as context:
        player = PlayerNode(context=context, parameter_overrides=[
            Parameter("bag", value=str(bag_path)), Parameter("rate", value=0.0),
            Parameter("start_offset_s", value=1.0),
            Parameter("topics", value=["/winch/joint_states", "/winch/joint_command"])])
        sink = rclpy.create_node("sink", context=context)
        got = {"/winch/joint_states": [], "/winch/joint_command": [], "/clock": []}
        for topic in got:
            kind = message_class(GRAPH_TOPICS[topic])
            sink.create_subscription(kind, topic, got[topic].append, QoSProfile(depth=10000))
        with spinning(sink):
            player.wait_for_subscribers(5.0)
            time.sleep(0.5)
            sent = player.play_once()
            player.wait_for_acks()
            time.sleep(0.5)
        player.destroy_node()
        sink.destroy_node()
    first = min(m.log_time_ns for m in bag.messages())
    expected = {t: sum(1 for m in bag.messages({t}) if m.log_time_ns >= first + 1_000_000_000)
                for t in ("/winch/joint_states", "/winch/joint_command")}
    assert sent == sum(expected.values())
    assert {t: len(got[t]) for t in expected} == expected
    # the recorded ones, in order: those logged (received, in sim time) from the offset on.
    # Their header stamps may be a sample earlier than the log time, if /clock overtook them.
    def stamps(messages):
        return [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in messages]

    assert stamps(got["/winch/joint_states"]) == stamps(
        decode(m) for m in bag.messages({"/winch/joint_states"})
        if m.log_time_ns >= first + 1_000_000_000)
    clock = [m.clock.sec * 10**9 + m.clock.nanosec for m in got["/clock"]]
    assert clock == sorted(clock) and clock[0] >= first + 1_000_000_000


# ----------------------------------------------------------------------------- kill tests
def _record_and_signal(tmp_path: Path, sig: int, n: int = 400) -> Path:
    bag = tmp_path / f"killed_{sig}.mcap"
    with ros_context() as context:
        env = {**os.environ, "ROS_DOMAIN_ID": str(context.get_domain_id()),
               "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
        proc = subprocess.Popen([sys.executable, "-m", "tethered_net_sim.recorder_node",
                                 "--ros-args", "-p",
                                 "topics:=['/test/js:sensor_msgs/msg/JointState']",
                                 "-p", f"output:={bag}", "-p", "flush_period_s:=0.2"],
                                env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
        try:
            node = rclpy.create_node("talker", context=context)
            pub = node.create_publisher(JointState, "/test/js", QoSProfile(depth=1000))
            end = time.monotonic() + 30.0
            while pub.get_subscription_count() < 1 and time.monotonic() < end:
                time.sleep(0.05)
            assert pub.get_subscription_count() == 1, "recorder did not subscribe"
            for i in range(n):
                msg = JointState(name=["winch"], position=[float(i)])
                msg.header.stamp.sec = i
                pub.publish(msg)
            assert pub.wait_for_all_acked(Duration(seconds=10.0))
            time.sleep(1.0)                      # past the 0.2 s chunk clock: all flushed
            proc.send_signal(sig)
            proc.wait(timeout=30)
            node.destroy_node()
        finally:
            if proc.poll() is None:
                proc.kill()
    return bag


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_sigint_and_sigterm_finish_the_file_properly(tmp_path, sig):
    bag = open_bag(_record_and_signal(tmp_path, sig))
    assert bag.complete and bag.counts == {"/test/js": 400}
    values = [stamp_ns_of_cdr(m.data) // 10**9 for m in bag.messages()]
    assert values == list(range(400))


def test_after_sigkill_every_flushed_chunk_is_still_readable(tmp_path):
    path = _record_and_signal(tmp_path, signal.SIGKILL)
    bag = open_bag(path)
    assert not bag.complete and "not closed properly" in bag.note
    values = [stamp_ns_of_cdr(m.data) // 10**9 for m in bag.messages()]
    assert values == list(range(400))              # nothing flushed was lost


# ----------------------------------------------------------------------------- bad files
@pytest.mark.parametrize("content, reason", [
    (b"", "not an MCAP file"),
    (b"this is not a recording", "not an MCAP file"),
    (b"\x89MCAP0\r\n\x01\x02", "nothing readable"),
])
def test_bad_files_get_a_clear_error(tmp_path, content, reason):
    path = tmp_path / "bad.mcap"
    path.write_bytes(content)
    with pytest.raises(BagError, match=reason):
        open_bag(path)
    for verb in ("report", "replay-check", "bag-info"):
        out = subprocess.run([sys.executable, "-m", "tethered_net_sim.cli", verb, str(path)],
                             capture_output=True, text=True, timeout=120)
        assert out.returncode == 2 and reason in out.stderr and "Traceback" not in out.stderr


def test_a_damaged_chunk_is_named_not_a_traceback(recording, tmp_path):
    _, bag_path, _, _ = recording
    data = bytearray(bag_path.read_bytes())
    data[4000:4100] = b"x" * 100                 # inside the first chunk
    path = tmp_path / "damaged.mcap"
    path.write_bytes(bytes(data))
    with pytest.raises(BagError, match="damaged"):
        list(open_bag(path).messages())


def test_foxglove_layout_shows_recorded_topics(recording):
    _, bag_path, _, _ = recording
    layout = json.loads((ROOT / "foxglove" / "tethered_net_sim.layout.json").read_text())
    recorded = set(open_bag(bag_path).topics)
    panels = layout["configById"]
    assert "/net/markers" in panels["3D!scene"]["topics"] and "/net/markers" in recorded
    paths = [p["value"] for c in panels.values() for p in c.get("paths", [])]
    assert paths
    for value in paths:
        assert value.split(".", 1)[0] in recorded, value


@pytest.mark.parametrize("params, reason", [
    ({"rate": float("nan")}, "parameter 'rate': must be finite and >= 0, got nan"),
    ({"rate": -1.0}, "parameter 'rate': must be finite and >= 0"),
    ({"start_offset_s": -5.0}, "parameter 'start_offset_s': must be finite and >= 0"),
    ({"topics": ["/nosuch"]}, "parameter 'topics': /nosuch not in"),
])
def test_the_player_refuses_settings_it_cannot_play(recording, params, reason):
    _, bag_path, _, _ = recording
    with ros_context() as context:
        with pytest.raises(BagError, match=re.escape(reason)):
            PlayerNode(context=context, parameter_overrides=[
                Parameter("bag", value=str(bag_path)),
                *(Parameter(k, value=v) for k, v in params.items())])


def test_tnet_play_says_when_there_is_nothing_to_play(recording):
    _, bag_path, _, _ = recording
    out = subprocess.run([sys.executable, "-m", "tethered_net_sim.cli", "play", str(bag_path),
                          "--rate", "0", "--start", "1e6", "--loop"],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr      # and --loop does not spin on nothing
    assert "nothing to play" in out.stdout + out.stderr


def test_tnet_play_plays_a_recording_to_the_end(recording):
    _, bag_path, _, _ = recording
    out = subprocess.run([sys.executable, "-m", "tethered_net_sim.cli", "play", str(bag_path),
                          "--rate", "0", "--topics", "/winch/joint_states"],
                         capture_output=True, text=True, timeout=120)
    n = open_bag(bag_path).counts["/winch/joint_states"]
    assert out.returncode == 0, out.stderr
    assert f"played {n} messages" in out.stdout + out.stderr


def test_a_foreign_rosbag2_mcap_plays_and_reports_say_what_is_missing(tmp_path):
    """An MCAP from another writer (mcap-ros2-support's, UNIX-time stamps, no metadata of
    ours): it opens and plays; the report and the replay check say why they cannot run."""
    from mcap_ros2.writer import Writer

    path = tmp_path / "foreign.mcap"
    t0 = 1_700_000_000_000_000_000
    with path.open("wb") as fh:
        writer = Writer(fh)
        schema = writer.register_msgdef("std_msgs/msg/String",
                                        msg_file("std_msgs/msg/String").read_text())
        for i in range(20):
            writer.write_message("/chatter", schema, {"data": f"hello {i}"},
                                 log_time=t0 + i * 10_000_000)
        writer.finish()
    bag = open_bag(path)
    assert bag.complete and bag.counts == {"/chatter": 20} and not bag.metadata
    for verb in ("report", "replay-check"):
        out = subprocess.run([sys.executable, "-m", "tethered_net_sim.cli", verb, str(path)],
                             capture_output=True, text=True, timeout=120)
        assert out.returncode == 2 and "no scenario in its metadata" in out.stderr
    from std_msgs.msg import String

    with ros_context() as context:
        player = PlayerNode(context=context, parameter_overrides=[
            Parameter("bag", value=str(path)), Parameter("rate", value=0.0)])
        sink = rclpy.create_node("sink", context=context)
        got = []
        sink.create_subscription(String, "/chatter", got.append, QoSProfile(depth=100))
        with spinning(sink):
            player.wait_for_subscribers(5.0)
            time.sleep(0.3)
            assert player.play_once() == 20
            player.wait_for_acks()
            time.sleep(0.3)
        player.destroy_node()
        sink.destroy_node()
    assert [m.data for m in got] == [f"hello {i}" for i in range(20)]


def _free_chaser_start():
    """Where the `free` scenario's chaser starts, and its half side: where tests put a
    target relative to it."""
    from tethered_net_sim.simulation import Simulation
    with Simulation(load_scenario("free"), 0.01) as sim:
        return sim.rigid.position_m, sim.rigid.chaser_half_side_m


def test_the_report_has_the_step_the_chaser_touched_the_target(tmp_path):
    """The touch is carried in the recording (the truth row's `chaser_target_contact_s`), so
    the report gives the step of the event, as the live run does, not the first 0.05 s sample
    that shows the gap closed: with the target overlapping the chaser by 5 mm from the start,
    the sample at t = 0 already shows it, the event is the first step's end, 0.001 s."""
    chaser0, half = _free_chaser_start()
    target = [chaser0[0], chaser0[1] + half + 1.95 - 0.005, chaser0[2]]
    scenario = load_scenario("free", {"target.position_m": target,
                                      "target.orientation_rpy_deg": [0.0, 0.0, 90.0],
                                      "simulation.duration_s": 0.5, "name": "touch"})
    bag = tmp_path / "touch.mcap"
    run = run_graph(scenario, tmp_path / "graph", bag_path=bag)
    assert run.report["figures"]["chaser_target_contact_s"] == pytest.approx(0.001)
    summary = bag_report(bag, tmp_path / "report", plots=False)
    assert summary["figures"]["chaser_target_contact_s"] == pytest.approx(0.001)
    assert [t for t, label in summary["events"] if label == "chaser_hits_target"] == \
        [pytest.approx(0.001)]


def _copy_without(src: Path, dst: Path, topic: str) -> None:
    """The recording with one topic left out (as `ros2 bag record` of the others would give,
    or a recording cut before the end leaves the verdicts out), metadata kept."""
    _rewrite(src, dst, keep=lambda t, _: t != topic)


def test_a_recording_without_the_verdicts_takes_first_contact_from_its_samples(tmp_path):
    """The published first contact comes at the end of a run; a recording without it (cut
    short, or recorded without /truth/capture/verdicts) must not report that the net never
    touched the target. The report takes the first 0.05 s sample that holds a contact and
    says so. Here the net strikes a target whose surface is 1.75 m in front of the stowed net
    head-on and stays on it, so that sample is the first one after the run's own first
    contact (at most 0.05 s later)."""
    chaser0, _ = _free_chaser_start()
    scenario = load_scenario("free", {
        "target.position_m": [chaser0[0], chaser0[1], chaser0[2] - 4.5 - 1.95],
        "simulation.duration_s": 1.5, "name": "strike"})
    bag = tmp_path / "strike.mcap"
    run = run_graph(scenario, tmp_path / "graph", bag_path=bag)
    true_s = run.report["verdicts"]["first_contact"]["time_s"]
    assert 0.5 < true_s < 1.4
    full = bag_report(bag, tmp_path / "full", plots=False)
    assert full["verdicts"]["first_contact"]["time_s"] == true_s
    cut = tmp_path / "cut.mcap"
    _copy_without(bag, cut, "/truth/capture/verdicts")
    summary = bag_report(cut, tmp_path / "cut", plots=False)
    assert summary["recorded_verdicts"] == {}
    contact = summary["verdicts"]["first_contact"]
    assert contact["passed"] is True
    assert true_s <= contact["time_s"] <= true_s + 0.05 + 1e-9
    assert "no published verdicts" in contact["evidence"]
    assert [t for t, label in summary["events"] if label == "first_contact"] == \
        [contact["time_s"]]


# ------------------------------------------------------------ damaged and odd recordings
def _rewrite(src: Path, dst: Path, *, data=None, metadata=None, extra_channels=(),
             statistics: bool = True, keep=None, schema=None) -> None:
    """``src`` written again record by record, as another writer or a damaged disk might
    leave it: ``data(topic, i, bytes)`` gives the i-th message's new bytes of a topic,
    ``keep(topic, log_ns)`` drops what it refuses, ``metadata`` replaces the records'
    dicts by name, ``schema(name, encoding, data)`` each schema's, ``extra_channels`` adds
    (topic, schema name, encoding, schema text, [(log_ns, bytes)])."""
    from mcap.writer import Writer

    with src.open("rb") as fin, dst.open("wb") as fout:
        reader = make_reader(fin)
        header = reader.get_header()
        writer = Writer(fout, use_statistics=statistics)
        writer.start(profile=header.profile, library=header.library)
        for record in reader.iter_metadata():
            writer.add_metadata(record.name, (metadata or {}).get(record.name, record.metadata))
        schemas, channels, index = {}, {}, {}
        for record_schema, channel, message in reader.iter_messages(log_time_order=True):
            if keep is not None and not keep(channel.topic, message.log_time):
                continue
            if record_schema.id not in schemas:
                fields = (record_schema.name, record_schema.encoding, record_schema.data)
                schemas[record_schema.id] = writer.register_schema(
                    *(fields if schema is None else schema(*fields)))
            if channel.id not in channels:
                channels[channel.id] = writer.register_channel(
                    channel.topic, channel.message_encoding, schemas[record_schema.id],
                    channel.metadata)
            i = index[channel.topic] = index.get(channel.topic, -1) + 1
            payload = message.data if data is None else data(channel.topic, i, message.data)
            writer.add_message(channels[channel.id], message.log_time, payload,
                               message.publish_time, message.sequence)
        for topic, kind, encoding, text, messages in extra_channels:
            sid = writer.register_schema(kind, "ros2msg", text.encode()) if kind else 0
            cid = writer.register_channel(topic, encoding, sid, {})
            for log_ns, payload in messages:
                writer.add_message(cid, log_ns, payload, log_ns)
        writer.finish()


def _damage(topic: str, k: int, how):
    return lambda t, i, d: how(d) if (t, i) == (topic, k) else d


@pytest.mark.parametrize("topic, how", [
    ("/truth/capture/metrics", lambda d: d[:len(d) // 2]),
    ("/winch/joint_states", lambda d: d[:10]),
    ("/winch/joint_command", lambda d: d[:3]),
    ("/chaser/odom", lambda d: b""),
])
def test_a_damaged_message_is_named_not_fed_or_skipped(recording, tmp_path, topic, how):
    """A message whose bytes are not a whole message of its type stops the report and the
    replay check with its topic and time (before, a traceback; a short command was read as
    the tick at t = 0 and the check passed without it)."""
    _, bag_path, _, _ = recording
    bad = tmp_path / "bad.mcap"
    _rewrite(bag_path, bad, data=_damage(topic, 5, how))
    with pytest.raises(BagError, match=re.escape(topic) + r" at log time [\d.]+ s: "
                       r"undecodable message"):
        bag_report(bad, tmp_path / "report", plots=False)
    assert not (tmp_path / "report").exists()         # nothing half written
    if topic != "/truth/capture/metrics":
        with pytest.raises(BagError, match="undecodable message"):
            replay_check(bad)


def _edit_metrics(edit):
    """A `data` function that decodes each metrics row, lets ``edit(i, values)`` change its
    key-value list and encodes it again."""
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.serialization import deserialize_message, serialize_message

    def data(topic, i, raw):
        if topic != "/truth/capture/metrics":
            return raw
        msg = deserialize_message(raw, DiagnosticArray)
        msg.status[0].values = edit(i, list(msg.status[0].values))
        return serialize_message(msg)
    return data


def _set_value(key, value, row=None):
    def edit(i, values):
        for kv in values:
            if kv.key == key and (row is None or i == row):
                kv.value = value
        return values
    return edit


@pytest.mark.parametrize("edit, reason", [
    (_set_value("mouth_area_ratio", "abc", row=7),
     r"at log time [\d.]+ s: mouth_area_ratio = 'abc' is not a number"),
    (lambda i, v: [] if i == 0 else v, r"at log time 0.000 s has no time_s"),
    (lambda i, v: [kv for kv in v if kv.key != "mouth_area_ratio"],
     r"holds no mouth_area_ratio, which the report needs"),
    (_set_value("time_s", "0.0"), r"two samples at time_s = 0"),
])
def test_bad_values_in_the_recorded_series_are_named(recording, tmp_path, edit, reason):
    _, bag_path, _, _ = recording
    bad = tmp_path / "bad.mcap"
    _rewrite(bag_path, bad, data=_edit_metrics(edit))
    with pytest.raises(BagError, match=reason):
        bag_report(bad, tmp_path / "report", plots=False)


@pytest.mark.parametrize("text, reason", [
    ("name: [unclosed\n  : :: {", "the recorded scenario is not valid YAML"),
    ("", "the recorded scenario is not a mapping of settings"),
    ("simulation: {time_step_s: -1.0}", r"the recorded scenario: simulation.time_step_s: "
                                        r"must be > 0"),
])
def test_a_bad_recorded_scenario_is_named(recording, tmp_path, text, reason):
    """Before: a YAML traceback, a report of the default scenario for an empty one, and a
    validation error that did not name the file."""
    _, bag_path, _, _ = recording
    meta = dict(open_bag(bag_path).metadata["tethered_net_sim"], scenario_yaml=text)
    bad = tmp_path / "bad.mcap"
    _rewrite(bag_path, bad, metadata={"tethered_net_sim": meta})
    for call in (lambda: bag_report(bad, tmp_path / "report", plots=False),
                 lambda: replay_check(bad)):
        with pytest.raises(BagError, match=re.escape(str(bad)) + ": " + reason):
            call()


def test_one_topic_with_two_types_is_refused_two_channels_of_one_are_summed(recording,
                                                                           tmp_path):
    _, bag_path, _, _ = recording
    counts = open_bag(bag_path).counts
    string = msg_file("std_msgs/msg/String").read_text()
    two_types = tmp_path / "two_types.mcap"
    _rewrite(bag_path, two_types, extra_channels=[
        ("/winch/joint_states", "std_msgs/msg/String", "cdr", string,
         [(10**9, b"\x00\x01\x00\x00\x02\x00\x00\x00x\x00")])])
    with pytest.raises(BagError, match=r"topic /winch/joint_states is recorded with more "
                       r"than one type \(sensor_msgs/msg/JointState, std_msgs/msg/String\)"):
        open_bag(two_types)
    first = next(m for m in open_bag(bag_path).messages({"/winch/joint_states"}))
    two_channels = tmp_path / "two_channels.mcap"
    _rewrite(bag_path, two_channels, extra_channels=[
        ("/winch/joint_states", "sensor_msgs/msg/JointState", "cdr",
         first_schema(bag_path, first.type_name),
         [(first.log_time_ns, first.data)])])
    bag = open_bag(two_channels)
    assert bag.counts["/winch/joint_states"] == counts["/winch/joint_states"] + 1
    assert sum(1 for _ in bag.messages({"/winch/joint_states"})) == \
        counts["/winch/joint_states"] + 1


def first_schema(bag_path: Path, type_name: str) -> str:
    return open_bag(bag_path).schemas[type_name]


def test_valid_mcap_without_statistics_summary_or_schema_is_read(recording, tmp_path):
    """All are valid MCAP; they were called damaged."""
    _, bag_path, _, _ = recording
    counts = open_bag(bag_path).counts
    no_stats = tmp_path / "no_stats.mcap"
    _rewrite(bag_path, no_stats, statistics=False)
    bag = open_bag(no_stats)
    assert bag.complete and not bag.note and bag.counts == counts
    schemaless = tmp_path / "schemaless.mcap"
    _rewrite(bag_path, schemaless, extra_channels=[("/raw", "", "cdr", "", [(1, b"x")])])
    bag = open_bag(schemaless)
    assert bag.complete and bag.counts == {**counts, "/raw": 1}
    assert bag.unreadable == {"/raw": "no schema"}
    assert bag_report(schemaless, tmp_path / "report", plots=False)["verdicts"]
    # no summary section at all (nothing indexed, no statistics): read whole, in file order
    from mcap.writer import IndexType, Writer

    bare = tmp_path / "no_summary.mcap"
    with bare.open("wb") as fh:
        writer = Writer(fh, index_types=IndexType.NONE, repeat_channels=False,
                        repeat_schemas=False, use_statistics=False, use_summary_offsets=False)
        writer.start(profile="ros2", library="test")
        sid = writer.register_schema("std_msgs/msg/String", "ros2msg",
                                     msg_file("std_msgs/msg/String").read_bytes())
        cid = writer.register_channel("/chatter", "cdr", sid)
        for i in (3, 1, 2):
            writer.add_message(cid, i, b"\x00\x01\x00\x00\x02\x00\x00\x00x\x00", i)
        writer.finish()
    with bare.open("rb") as fh:
        assert make_reader(fh).get_summary() is None
    bag = open_bag(bare)
    assert bag.complete and not bag.indexed and not bag.note and bag.counts == {"/chatter": 3}
    assert [m.log_time_ns for m in bag.messages()] == [1, 2, 3]     # in log-time order


def test_a_definition_or_encoding_unlike_the_installed_type_is_not_decoded(recording,
                                                                          tmp_path):
    """CDR read with another definition is garbage: the report refuses such a topic, the
    player skips it, bag-info marks it. A foreign writer's own text of the same definition
    (comments, package spelling) is accepted: it is compared field by field."""
    from tethered_net_sim.bag_schema import schema_difference

    _, bag_path, _, _ = recording
    text = first_schema(bag_path, "sensor_msgs/msg/JointState")
    assert schema_difference("sensor_msgs/msg/JointState", text) is None
    respelt = "# a comment\n" + text.replace("Header header", "std_msgs/Header header  # h")
    assert schema_difference("sensor_msgs/msg/JointState", respelt) is None
    assert "top-level fields" in schema_difference("sensor_msgs/msg/JointState", "int32 foo")

    def rewrite_schema(name, encoding, data):
        return ("sensor_msgs/msg/JointState", "ros2msg", b"int32 foo\n") \
            if name == "sensor_msgs/msg/JointState" else (name, encoding, data)

    bad = tmp_path / "bad_schema.mcap"
    _rewrite(bag_path, bad, schema=rewrite_schema)
    bag = open_bag(bad)
    assert set(bag.unreadable) == {"/winch/joint_states", "/tether/joint_states",
                                   "/winch/joint_command"}
    with pytest.raises(BagError, match="cannot read /winch/joint_states: the recorded "
                       "definition of sensor_msgs/msg/JointState differs"):
        bag_report(bad, tmp_path / "report", plots=False)
    with ros_context() as context:
        with pytest.raises(BagError, match="none of /winch/joint_states can be played"):
            PlayerNode(context=context, parameter_overrides=[
                Parameter("bag", value=str(bad)),
                Parameter("topics", value=["/winch/joint_states"])])
    out = subprocess.run([sys.executable, "-m", "tethered_net_sim.cli", "bag-info", str(bad)],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and out.stdout.count("UNREADABLE") == 3, out.stdout


def test_a_recording_that_stops_early_says_what_it_cannot_decide(recording, tmp_path):
    """The run's samples stop at about 1.5 s of its 3 s (as a cut file, or a run stopped by a
    signal, leaves them): the report says what it covers, and containment, a closure that
    has not failed and a slip-off not seen are "not known", not verdicts of the whole run.
    Before, it reported "the law never entered a closure phase" for a run cut before it."""
    _, bag_path, _, _ = recording
    early = tmp_path / "early.mcap"
    _rewrite(bag_path, early, keep=lambda topic, log_ns: log_ns <= 1_500_000_000
             and topic != "/truth/capture/verdicts")
    summary = bag_report(early, tmp_path / "report", plots=False)
    # (kept by log time, the recorder's clock on arrival, which may be a sample late)
    start_s, end_s = summary["samples_s"]
    assert start_s == 0.0 and 1.4 <= end_s <= 1.5
    assert summary["run_duration_s"] == DURATION_S and summary["covers_whole_run"] is False
    v = summary["verdicts"]
    assert v["containment"]["passed"] is None
    assert v["containment"]["evidence"].startswith(f"not known: the samples end at t = "
                                                   f"{end_s:.2f} s, before the run's end at "
                                                   "3.00 s")
    assert v["closure"]["passed"] in (None, False) and v["slip_off"]["passed"] in (None, True)
    assert summary["verdicts_agree_with_recorded"] is None
    assert f"**The recording covers t = 0.00 to {end_s:.2f} s of the run's 3 s.**" in \
        (tmp_path / "report" / "summary.md").read_text()
    whole = bag_report(bag_path, tmp_path / "whole", plots=False)
    assert whole["covers_whole_run"] is True
    assert "recording covers" not in (tmp_path / "whole" / "summary.md").read_text()
    assert whole["verdicts"]["containment"]["evidence"] != v["containment"]["evidence"]


def test_a_report_folder_is_replaced_whole_or_not_touched(recording, tmp_path, monkeypatch):
    """A failing report leaves the earlier report as it was (before, it wrote some of its
    files over it and stopped); a folder of other files is refused, not written into; a
    failing report to a new folder leaves none."""
    _, bag_path, _, _ = recording
    out = tmp_path / "report"
    bag_report(bag_path, out, plots=False)
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    bad = tmp_path / "bad.mcap"
    _rewrite(bag_path, bad, data=_damage("/winch/joint_command", 2, lambda d: d[:3]))
    with pytest.raises(BagError):
        bag_report(bad, out, plots=False)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    bag_report(bag_path, out, plots=True)        # an earlier report is replaced whole
    assert (out / "capture.png").is_file()
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "series.csv").write_text("my own data\n")
    with pytest.raises(OutputError, match="holds no earlier report"):
        bag_report(bag_path, mine, plots=False)
    assert (mine / "series.csv").read_text() == "my own data\n"
    (mine / "notes.txt").write_text("x")
    with pytest.raises(OutputError, match=r"files that are not part of a report \(notes.txt"):
        bag_report(bag_path, mine, plots=False)
    with pytest.raises(BagError):
        bag_report(bad, tmp_path / "new" / "report", plots=False)
    assert not (tmp_path / "new" / "report").exists()
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []
    # the working folder (or one above it) is not renamed away under the process
    empty = tmp_path / "empty"
    empty.mkdir()
    monkeypatch.chdir(empty)
    for out in (Path("."), tmp_path):
        with pytest.raises(OutputError, match="the working folder or one above it"):
            bag_report(bag_path, out, plots=False)


def test_a_file_name_that_is_not_utf8_is_reported_on(recording, tmp_path):
    """A cut recording (its note names the file) under a name that is not UTF-8: the report
    is written, the name shown with the odd byte escaped (before: UnicodeEncodeError after a
    complete-looking summary.json)."""
    _, bag_path, _, _ = recording
    odd = Path(os.fsdecode(bytes(tmp_path) + b"/cut\xff.mcap"))
    odd.write_bytes(bag_path.read_bytes()[:-200])
    summary = bag_report(odd, tmp_path / "report", plots=False)
    text = (tmp_path / "report" / "summary.md").read_text()
    assert "cut\\xff.mcap" in text and "was not closed properly" in text
    assert summary["bag"].endswith("cut\\xff.mcap")


def test_replay_check_says_what_it_did_not_check(keeper_recording, tmp_path):
    _, bag = keeper_recording
    no_keeper = tmp_path / "no_keeper.mcap"
    _rewrite(bag, no_keeper, keep=lambda topic, _: topic != "/chaser/station_keeping/status")
    out = subprocess.run([sys.executable, "-m", "tethered_net_sim.cli", "replay-check",
                          str(no_keeper)], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert "identical: all 31 commands" in out.stdout
    assert "station keeping NOT checked: the scenario has it, but " \
           "/chaser/station_keeping/status was not recorded" in out.stdout
    no_commands = tmp_path / "no_commands.mcap"
    _rewrite(bag, no_commands, keep=lambda topic, _: topic != "/winch/joint_command")
    with pytest.raises(BagError, match="does not record /winch/joint_command"):
        replay_check(no_commands)


def test_tnet_play_takes_any_file_name_and_counts_start_from_the_recording(recording,
                                                                           tmp_path):
    """A '#' in the name cut it short as a YAML comment (another file, 'a', was played);
    --start was counted from the first message of the topics played, not the recording's;
    --topics /clock played nothing."""
    _, bag_path, _, _ = recording
    named = tmp_path / "a #1: b.mcap"
    named.write_bytes(bag_path.read_bytes())
    bag = open_bag(bag_path)

    def play(*options):
        out = subprocess.run([sys.executable, "-m", "tethered_net_sim.cli", "play", str(named),
                              "--rate", "0", *options], capture_output=True, text=True,
                             timeout=120)
        assert out.returncode == 0, out.stderr
        return out.stdout + out.stderr

    n = bag.counts["/winch/joint_states"]
    assert f"played {n} messages from a #1: b.mcap" in play("--topics", "/winch/joint_states")
    assert "played 1 messages" in play("--start", "1", "--topics", "/truth/capture/verdicts")
    assert f"played {bag.counts['/clock']} messages" in play("--topics", "/clock")


def test_a_named_pipe_is_refused_not_waited_on(tmp_path):
    fifo = tmp_path / "pipe.mcap"
    os.mkfifo(fifo)
    with pytest.raises(BagError, match="not a regular file"):
        open_bag(fifo)


def test_a_recovered_file_gives_back_only_messages_as_recorded(recording, tmp_path):
    """A file without its summary is read chunk by chunk with each chunk's CRC checked: a
    damaged chunk ends what is recovered. Before, CRCs were not checked there and a flipped
    byte came back as an altered message."""
    _, bag_path, _, _ = recording
    original = [(m.topic, m.log_time_ns, m.data) for m in open_bag(bag_path).messages()]
    with bag_path.open("rb") as fh:
        last = make_reader(fh).get_summary().chunk_indexes[-1]
    data = bytearray(bag_path.read_bytes())
    data = data[:len(data) - 200]                    # no footer: read record by record
    data[last.chunk_start_offset + last.chunk_length // 2] ^= 0xFF   # in the last chunk
    path = tmp_path / "flipped.mcap"
    path.write_bytes(bytes(data))
    bag = open_bag(path)
    assert not bag.complete and "recovered" in bag.note
    got = [(m.topic, m.log_time_ns, m.data) for m in bag.messages()]
    assert got and len(got) < len(original)
    assert set(got) <= set(original)                  # nothing altered
