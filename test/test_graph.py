"""The graph as separate processes over DDS (`tnet graph`), the wire format, colcon, launch."""

from __future__ import annotations

import ast
import dataclasses
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState

from controllers import Measurement, WinchCommand
from tethered_net_sim.ros_interface import (MEASUREMENT_TOPICS, CommandError,
                                            MeasurementAssembler, RefilledStatus,
                                            SensorMessages, chaser_measurement_from_odom,
                                            command_message, measurement_from_messages,
                                            measurement_messages, parse_command,
                                            parse_law_status, rotate, status_message)
from tethered_net_sim.capture import run_capture
from tethered_net_sim.capture_io import write_capture_outputs
from tethered_net_sim.graph import DomainLease, compare_runs, graph_nodes, run_graph
from tethered_net_sim.scenario import CAPTURE_SCENARIOS, load_scenario

ROOT = Path(__file__).resolve().parents[1]
NODE_EXECUTABLES = ("physics_node", "open_loop_controller", "pd_tension_controller",
                    "gain_scheduled_controller", "station_keeping_controller")


# ----------------------------------------------------------------------------- wire format
@pytest.mark.parametrize("fields, reason", [
    (dict(name=["winch"], velocity=[math.nan]), "finite"),
    (dict(name=["winch"], velocity=[-math.inf]), "finite"),
    (dict(name=["winch"], velocity=[1.0, 2.0]), "1 entry"),
    (dict(name=[], velocity=[1.0]), "name"),
    (dict(name=["winch", "other"], velocity=[1.0]), "name"),
    (dict(name=["winch"], effort=[0.5]), "no torque mode"),
    (dict(name=["winch"], position=[0.0]), "position"),
    (dict(name=["winch"], velocity=[1.0], effort=[0.0]), "not both"),
])
def test_bad_command_messages_name_what_is_wrong(fields, reason):
    with pytest.raises(CommandError, match=reason):
        parse_command(JointState(**fields))


@pytest.mark.parametrize("command", [WinchCommand("velocity", -3.25, "p", False),
                                     WinchCommand("free", 0.0, "p", False),
                                     WinchCommand("locked", 0.0, "p", True)])
def test_commands_round_trip(command):
    parsed = parse_command(command_message(command, 123))
    assert (parsed.mode, parsed.rate_rad_s) == (command.mode, command.rate_rad_s)


def _a_measurement(time_s: float) -> Measurement:
    return Measurement(time_s=time_s, tether_length_m=(40.1, 40.2), tether_rate_m_s=(0.5, 0.5),
                       winch_angle_rad=-3.0, winch_rate_rad_s=1.25, winch_torque_n_m=0.7,
                       chaser_position_m=(0.1, -0.2, 2.7),
                       chaser_velocity_m_s=(1e-3, 2e-3, -5e-3),
                       chaser_acceleration_m_s2=(1e-4, 0.0, -2e-4))


def test_measurements_round_trip_through_messages():
    m = _a_measurement(12.3)
    q = (0.1, -0.2, 0.3, math.sqrt(1 - 0.14))
    msgs = measurement_messages(m, 12_300_000_000, q, (0.0, 0.0, 0.01))
    asm = MeasurementAssembler()
    assert not asm.incomplete
    out, incomplete = [], []
    for t, msg in zip(("/winch/joint_states", "/tether/joint_states", "/chaser/odom",
                       "/chaser/accel"), msgs):
        out.append(asm.add(t, msg))
        incomplete.append(asm.incomplete)
    assert out[:3] == [None, None, None]
    # what the law node's burst read polls on: a bundle begun and not yet whole
    assert incomplete == [True, True, True, False]
    ns, back = out[3]
    assert ns == 12_300_000_000 and back.time_s == m.time_s
    # scalars and positions travel as float64: exact
    for key in ("tether_length_m", "tether_rate_m_s", "winch_angle_rad", "winch_rate_rad_s",
                "winch_torque_n_m", "chaser_position_m"):
        assert getattr(back, key) == getattr(m, key), key
    # body-frame vectors come back through a rotation and its inverse: to rounding
    assert back.chaser_velocity_m_s == pytest.approx(m.chaser_velocity_m_s, abs=1e-18)
    # the body frame is the body frame: a rotation by q of the body vector gives world
    body = msgs[2].twist.twist.linear
    assert rotate(q, (body.x, body.y, body.z)) == pytest.approx(m.chaser_velocity_m_s)


def test_the_keepers_measurement_is_the_chaser_and_nothing_else():
    """The station-keeping node reads /chaser/odom alone: time, position and velocity as the
    full bundle gives them, every other field NaN (so a trigger that read one would show)."""
    q = (0.1, -0.2, 0.3, math.sqrt(1 - 0.14))
    msgs = measurement_messages(_a_measurement(7.5), 7_500_000_000, q, (0.0, 0.0, 0.01))
    full = measurement_from_messages(*msgs)
    chaser = chaser_measurement_from_odom(msgs[2])
    assert (chaser.time_s, chaser.chaser_position_m, chaser.chaser_velocity_m_s) == (
        full.time_s, full.chaser_position_m, full.chaser_velocity_m_s)
    assert chaser.tether_length_m == () and chaser.tether_rate_m_s == ()
    assert all(math.isnan(v) for v in (chaser.winch_angle_rad, chaser.winch_rate_rad_s,
                                       chaser.winch_torque_n_m, *chaser.chaser_acceleration_m_s2))


def test_refilled_messages_equal_freshly_made_ones():
    """The physics node and the law node refill one set of messages per topic; a refill must
    leave nothing of the previous sample (other stamp, values, tether count, keys, text)."""
    q1 = (0.1, -0.2, 0.3, math.sqrt(1 - 0.14))
    q2 = (0.0, 0.0, math.sin(0.2), math.cos(0.2))
    m2 = dataclasses.replace(_a_measurement(7.5), tether_length_m=(33.0,),
                             tether_rate_m_s=(-0.25,), winch_torque_n_m=-1.5,
                             chaser_acceleration_m_s2=(3e-4, 1e-4, 0.0))
    refilled = SensorMessages()
    refilled.fill(_a_measurement(12.3), 12_300_000_000, q1, (0.0, 0.0, 0.01))
    again = refilled.fill(m2, 7_500_000_000, q2, (0.01, 0.0, 0.0))
    fresh = SensorMessages().fill(m2, 7_500_000_000, q2, (0.01, 0.0, 0.0))
    assert all(a == b for a, b in zip(again, fresh))
    assert list(again[1].name) == ["tether_1"]

    status = RefilledStatus("node", "winch", "first")
    status.fill(1_000, {"phase": "deploy", "rate_rad_s": 1.0}, message="deploy")
    assert status.fill(2_000, {"phase": "close", "rate_rad_s": 0.1 + 0.2},
                       message="close") == status_message(
        2_000, "node", "winch", "close", {"phase": "close", "rate_rad_s": 0.1 + 0.2})
    # other keys (a law's state grows a field): made anew, still equal
    assert status.fill(3_000, {"phase": "close", "stage": "b"}) == status_message(
        3_000, "node", "winch", "close", {"phase": "close", "stage": "b"})


# ----------------------------------------------------------------------------- processes
def _headless_dir(tmp_path: Path, name: str, duration_s: float) -> Path:
    result = run_capture(load_scenario(name), duration_s=duration_s)
    out = tmp_path / f"{name}-headless"
    write_capture_outputs(result, out, plots=False)
    return out


def test_two_graphs_side_by_side_equal_their_headless_runs(tmp_path):
    """Separate processes over DDS, two graphs at once: each gets its own domain id and each
    run is bit-identical to its headless run (a crossed command would change it)."""
    runs, errors = {}, []
    cases = {"open_loop": 15.5, "gain_scheduled_station_keeping": 15.5}

    def go(name, duration):
        try:
            scenario = load_scenario(name, {"simulation.duration_s": duration})
            runs[name] = run_graph(scenario, tmp_path / name)
        except Exception as err:                      # reported below, with its node log
            errors.append(f"{name}: {err}")

    threads = [threading.Thread(target=go, args=item) for item in cases.items()]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors, errors
    assert runs["open_loop"].domain_id != runs["gain_scheduled_station_keeping"].domain_id
    for name, duration in cases.items():
        run = runs[name]
        assert set(run.exit_codes) == {label for label, _ in graph_nodes(load_scenario(name))}
        assert all(code is not None for code in run.exit_codes.values())
        assert compare_runs(run.out_dir, _headless_dir(tmp_path, name, duration)) == []
        assert run.report["verdicts"]["first_contact"]["passed"] is False  # 15.7 s


def test_tnet_graph_cli_prints_verdicts_and_bad_input_exits_2(tmp_path):
    bag = tmp_path / "free.mcap"
    out = subprocess.run([sys.executable, "-m", "tethered_net_sim.cli", "graph", "free",
                          "--duration", "1", "--out", str(tmp_path), "--json", "--quiet",
                          "--bag", str(bag)],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout)["free"]
    assert report["duration_s"] == 1.0 and report["control_ticks"] == 11
    assert report["bag"] == str(bag) and bag.stat().st_size > 0      # recorded by default
    assert (tmp_path / "free" / "commands.csv").exists()
    assert (tmp_path / "free" / "logs" / "physics.log").exists()
    bad = subprocess.run([sys.executable, "-m", "tethered_net_sim.cli", "graph", "double",
                          "--out", str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "capture scenarios" in bad.stderr
    assert "Traceback" not in bad.stderr


def test_a_node_with_a_bad_scenario_says_why_and_exits_2(tmp_path):
    out = subprocess.run([sys.executable, "-m", "controllers.nodes.pd_tension_node",
                          "--ros-args", "-p", "scenario:=no_such_scenario"],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and "no_such_scenario" in out.stderr
    assert "Traceback" not in out.stderr


def test_a_parameter_of_the_wrong_type_is_named_and_exits_2():
    out = subprocess.run([sys.executable, "-m", "tethered_net_sim.physics_node",
                          "--ros-args", "-p", "scenario:=pd", "-p", "duration_s:=40"],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and "duration_s" in out.stderr and "DOUBLE" in out.stderr
    assert "Traceback" not in out.stderr


def test_domain_leases_are_exclusive():
    a = DomainLease()
    try:
        b = DomainLease()
        try:
            assert a.domain_id != b.domain_id
        finally:
            b.release()
        with pytest.raises(RuntimeError, match="in use"):
            DomainLease(a.domain_id)
    finally:
        a.release()


# ----------------------------------------------------------------------------- packaging
def test_colcon_build_installs_every_node_and_the_ament_index(tmp_path):
    colcon = shutil.which("colcon", path=os.path.dirname(sys.executable))
    assert colcon, "colcon (colcon-common-extensions) is in requirements.txt"
    src = tmp_path / "src" / "tethered_net_sim"
    shutil.copytree(ROOT, src, ignore=shutil.ignore_patterns(
        ".git", ".venv", "out", "build", "install", "log", "__pycache__", "*.egg-info",
        "bags"))
    out = subprocess.run([colcon, "build", "--base-paths", "src"], cwd=tmp_path,
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stdout + out.stderr
    prefix = tmp_path / "install" / "tethered_net_sim"
    for exe in NODE_EXECUTABLES:
        assert (prefix / "lib" / "tethered_net_sim" / exe).is_file(), exe
    assert (prefix / "share" / "ament_index" / "resource_index" / "packages"
            / "tethered_net_sim").is_file()
    assert (prefix / "share" / "tethered_net_sim" / "package.xml").is_file()
    for name in CAPTURE_SCENARIOS:
        assert (prefix / "share" / "tethered_net_sim" / "launch" / f"{name}.launch.py").is_file()


def test_setup_py_entry_points_are_the_node_mains():
    tree = ast.parse((ROOT / "setup.py").read_text())
    text = ast.unparse(tree)
    for exe in NODE_EXECUTABLES:
        assert f"'{exe} = " in text or f'"{exe} = ' in text, exe


def test_launch_files_start_the_graph_of_their_scenario(monkeypatch):
    """`launch`/`launch_ros` are not on PyPI: stand-ins record what the launch files ask
    for, which must be the same nodes `tnet graph` starts."""
    import types

    made = []

    class Action:
        def __init__(self, *args, **kwargs):
            self.args, self.kwargs = args, kwargs
            made.append(self)

    launch = types.ModuleType("launch")
    launch.LaunchDescription = lambda actions: list(actions)
    actions = types.ModuleType("launch.actions")
    actions.DeclareLaunchArgument = Action
    subs = types.ModuleType("launch.substitutions")
    subs.LaunchConfiguration = lambda name: f"$({name})"
    launch_ros = types.ModuleType("launch_ros")
    ros_actions = types.ModuleType("launch_ros.actions")
    ros_actions.Node = Action
    for name, mod in {"launch": launch, "launch.actions": actions,
                      "launch.substitutions": subs, "launch_ros": launch_ros,
                      "launch_ros.actions": ros_actions}.items():
        monkeypatch.setitem(sys.modules, name, mod)
    from tethered_net_sim.launch_graph import EXECUTABLES

    for name in CAPTURE_SCENARIOS:
        made.clear()
        code = (ROOT / "launch" / f"{name}.launch.py").read_text()
        namespace: dict = {}
        exec(compile(code, f"{name}.launch.py", "exec"), namespace)
        description = namespace["generate_launch_description"]()
        nodes = [a for a in description if "executable" in a.kwargs]
        wanted = [EXECUTABLES[module] for _, module in graph_nodes(load_scenario(name))]
        assert [n.kwargs["executable"] for n in nodes] == wanted
        assert all(n.kwargs["parameters"][0]["use_sim_time"] is True for n in nodes)


@pytest.mark.parametrize("sig, code, word", [(signal.SIGINT, 130, "interrupted"),
                                             (signal.SIGTERM, 143, "terminated")])
def test_ctrl_c_or_sigterm_stops_every_node_of_the_graph(tmp_path, sig, code, word):
    """SIGINT to `tnet graph` (what Ctrl-C sends) or SIGTERM (what `timeout` and service
    managers send) stops every node and closes the recording; none is left."""
    import time

    proc = subprocess.Popen([sys.executable, "-m", "tethered_net_sim.cli", "graph", "pd",
                             "--out", str(tmp_path), "--bag", str(tmp_path / "pd.mcap"),
                             "--quiet"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True,
                            # as from a terminal: a shell that started these tests in the
                            # background (`pytest &`) left SIGINT ignored for its children
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    physics_log = tmp_path / "pd" / "logs" / "physics.log"
    end = time.monotonic() + 120.0
    while time.monotonic() < end and "lockstep" not in (
            physics_log.read_text() if physics_log.exists() else ""):
        time.sleep(0.2)
    assert "lockstep" in physics_log.read_text(), "the physics node did not start"
    time.sleep(1.0)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == code and word in err, (proc.returncode, err[-3000:])
    left = subprocess.run(["pgrep", "-f", str(tmp_path / "pd" / "scenario.yaml")],
                          capture_output=True, text=True)
    assert left.stdout.strip() == "", "nodes left running"
    from tethered_net_sim.bag_reader import open_bag

    assert open_bag(tmp_path / "pd.mcap").complete     # the recorder closed its file


def test_nodes_that_hang_on_sigint_are_ended_and_named():
    """`run_graph` stops its nodes with SIGINT, then SIGTERM, then SIGKILL; a node that needed
    more than SIGINT is reported by label with the signal that ended it (`tnet graph` warns)."""
    from tethered_net_sim.graph import _stop

    # "clean" sets Python's own SIGINT handler: a process started from a background job
    # inherits SIGINT ignored (POSIX), and so would need SIGTERM too
    ignore = {"clean": "signal.signal(signal.SIGINT, signal.default_int_handler)",
              "ignores_int": "signal.signal(signal.SIGINT, signal.SIG_IGN)",
              "ignores_both": "signal.signal(signal.SIGINT, signal.SIG_IGN); "
                              "signal.signal(signal.SIGTERM, signal.SIG_IGN)"}
    procs = {label: subprocess.Popen(
        [sys.executable, "-c", f"import signal, sys, time; {code}; print('ready', flush=True);"
                               " time.sleep(60)"], stdout=subprocess.PIPE, text=True)
        for label, code in ignore.items()}
    for p in procs.values():
        assert p.stdout.readline().strip() == "ready"
    forced = _stop(procs, grace_s=0.5)
    assert forced == {"ignores_int": "SIGTERM", "ignores_both": "SIGKILL"}
    assert procs["clean"].returncode != 0 and procs["ignores_int"].returncode == -signal.SIGTERM
    assert procs["ignores_both"].returncode == -signal.SIGKILL
    for p in procs.values():
        p.stdout.close()


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_spinning_node_stops_on_the_signal_itself(sig, tmp_path):
    """A node run by node_main's `spin` (every controller node) takes SIGINT and SIGTERM with
    Python's own handlers and wakes its wait every SPIN_WAKE_S, so it stops within that of
    the signal and leaves with 0 after its shutdown, whatever rclpy's signal handler does
    (its wake-up of the wait was once lost: node_main.spin). Here rclpy installs none, and
    the node starts with SIGINT ignored, as a background job's children do; it has no
    callback of its own, so nothing else wakes it. Under `rclpy.spin` the same node is
    still in its wait 6 s after SIGINT, and SIGTERM kills it (-15)."""
    from tethered_net_sim.node_main import SHUTDOWN_TIMEOUT_S, SPIN_WAKE_S

    code = ("from rclpy.node import Node\n"
            "from rclpy.signals import SignalHandlerOptions\n"
            "from tethered_net_sim.node_main import run_node\n"
            "def make():\n"
            "    node = Node('spin_probe')\n"
            "    print('ready', flush=True)\n"
            "    return node\n"
            "raise SystemExit(run_node(make, signal_handler_options=SignalHandlerOptions.NO))\n")
    env = dict(os.environ, ROS_DOMAIN_ID="99", ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True,
                            env=env, cwd=tmp_path,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    try:
        assert proc.stdout.readline().strip() == "ready"
        time.sleep(0.5)                     # in its wait by now
        sent = time.monotonic()
        proc.send_signal(sig)
        code_back = proc.wait(timeout=SPIN_WAKE_S + SHUTDOWN_TIMEOUT_S + 2.0)
        took = time.monotonic() - sent
    finally:
        proc.kill()
        proc.stdout.close()
    assert code_back == 0
    assert took < SPIN_WAKE_S + SHUTDOWN_TIMEOUT_S


def test_a_node_that_hangs_on_sigint_writes_its_stacks_before_it_is_ended(tmp_path):
    """`run_graph` stops with ``dump_stacks``: a node still running after SIGINT gets SIGUSR1,
    on which the project's nodes (node_main) write every thread's stack to their log, and then
    SIGTERM. So the log of a node that hung names the function it hung in."""
    from tethered_net_sim.graph import _stop

    log = tmp_path / "hangs.log"
    code = ("import faulthandler, signal, time\n"
            "faulthandler.register(signal.SIGUSR1, all_threads=True)\n"
            "signal.signal(signal.SIGINT, signal.SIG_IGN)\n"
            "def hang_here():\n"
            "    print('ready', flush=True)\n"
            "    time.sleep(60)\n"
            "hang_here()\n")
    with open(log, "w") as out:
        proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                                stderr=out, text=True)
        assert proc.stdout.readline().strip() == "ready"
        forced = _stop({"hangs": proc}, grace_s=0.5, dump_stacks=True)
        proc.stdout.close()
    assert forced == {"hangs": "SIGTERM"} and proc.returncode == -signal.SIGTERM
    assert "in hang_here" in log.read_text()


def test_every_node_writes_its_stacks_on_sigusr1_and_runs_on():
    """node_main registers the stack dump for every node: SIGUSR1 neither ends nor disturbs it."""
    code = ("import os, signal, sys\n"
            "from tethered_net_sim.node_main import run_node\n"
            "from rclpy.node import Node\n"
            "def body(node):\n"
            "    os.kill(os.getpid(), signal.SIGUSR1)\n"
            "    print('still running', flush=True)\n"
            "sys.exit(run_node(lambda: Node('dump_check'), body))\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 0, done.stderr
    assert "still running" in done.stdout
    assert "in body" in done.stderr


def test_a_node_whose_shutdown_hangs_leaves_with_its_exit_code():
    """node_main bounds the shutdown: a ``destroy_node`` that never returns (the DDS hang) is
    cut off after the timeout, with a warning and the body's exit code; a node whose shutdown
    does not hang leaves at once, without the warning."""
    code = ("import sys, time\n"
            "from rclpy.node import Node\n"
            "from tethered_net_sim import node_main\n"
            "node_main.SHUTDOWN_TIMEOUT_S = 0.5\n"
            "class Hangs(Node):\n"
            "    def destroy_node(self):\n"
            "        if sys.argv[1] == 'hang':\n"
            "            time.sleep(60)\n"
            "        if sys.argv[1] == 'hang_holding_the_gil':\n"
            "            sys.setswitchinterval(1000.0)\n"
            "            t = time.monotonic()\n"
            "            while time.monotonic() - t < 60: pass\n"
            "        return super().destroy_node()\n"
            "sys.exit(node_main.run_node(lambda: Hangs('hangs_on_destroy'), lambda node: 3))\n")
    import time as _time

    for mode, warned in (("hang", True), ("clean", False)):
        t0 = _time.monotonic()
        done = subprocess.run([sys.executable, "-c", code, mode], capture_output=True,
                              text=True, timeout=30)
        took = _time.monotonic() - t0
        assert done.returncode == 3, done.stderr
        assert ("shutting down took more than 0.5 s" in done.stderr) == warned, done.stderr
        assert took < 20.0, took      # far from the 60 s of the hang
    # a hang that holds the GIL starves the Python watchdog: the C backstop ends it, with
    # every thread's stack and exit 1, and `tnet graph` counts it as a cut shutdown
    t0 = _time.monotonic()
    done = subprocess.run([sys.executable, "-c", code, "hang_holding_the_gil"],
                          capture_output=True, text=True, timeout=30)
    took = _time.monotonic() - t0
    assert done.returncode == 1, done.stderr
    assert "shutting down took more than" not in done.stderr    # the Python timer never ran
    assert "Timeout (0:00:01.500000)!" in done.stderr and "destroy_node" in done.stderr
    assert took < 20.0, took
    from tethered_net_sim.graph import _shutdown_was_cut
    assert _shutdown_was_cut(done.stderr)


def test_the_graph_takes_the_shutdown_backstops_exit_and_no_other(tmp_path):
    """Exit 1 with the backstop's dump in the log is a cut shutdown, not a failed node; exit 1
    without it, or any other code, is a failure."""
    from types import SimpleNamespace

    from tethered_net_sim.graph import _failed

    log = tmp_path / "physics.log"
    log.write_text("[INFO] done\nTimeout (0:00:04)!\nThread 0x1 (most recent call first):\n")
    assert not _failed(SimpleNamespace(returncode=1), log)
    assert _failed(SimpleNamespace(returncode=2), log)
    assert not _failed(SimpleNamespace(returncode=0), log)
    log.write_text("[INFO] done\nTraceback (most recent call last):\n")
    assert _failed(SimpleNamespace(returncode=1), log)
    assert _failed(SimpleNamespace(returncode=1), tmp_path / "missing.log")


def test_run_graph_names_the_nodes_whose_shutdown_was_cut_off(tmp_path):
    """`cut_shutdowns` finds node_main's warning in a node's log, and only there."""
    from tethered_net_sim.graph import cut_shutdowns
    from tethered_net_sim.node_main import SHUTDOWN_CUT_MARK

    (tmp_path / "winch_law.log").write_text(f"[INFO] law\nwarning: {SHUTDOWN_CUT_MARK} 3.0 s\n")
    (tmp_path / "physics.log").write_text("[INFO] done: closure no\n")
    assert cut_shutdowns(tmp_path, ["physics", "winch_law", "no_log"]) == ["winch_law"]


@pytest.mark.parametrize("module, args, said", [
    ("physics_node", ["-p", "duraton_s:=3.0"], "error: no parameter duraton_s (this node's: "),
    ("physics_node", ["-p", "scenario:="], "error: bad arguments: "),
    ("recorder_node", ["-p", "outptu:=x.mcap"], "error: no parameter outptu (this node's: "),
])
def test_a_node_refuses_arguments_it_would_drop_or_cannot_parse(tmp_path, module, args, said):
    """rclpy drops a parameter the node does not declare: a misspelt one would run the
    default scenario without a word. rcl cannot parse an override without a value. Both end
    with one line and exit 2, before any stepping, and the recorder leaves no file."""
    env = dict(os.environ, ROS_DOMAIN_ID="98", ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    out = subprocess.run([sys.executable, "-m", f"tethered_net_sim.{module}", "--ros-args",
                          *args], capture_output=True, text=True, env=env, cwd=tmp_path,
                         timeout=120)
    assert out.returncode == 2, out.stderr
    assert said in out.stderr and "Traceback" not in out.stderr
    assert list(tmp_path.iterdir()) == []


def _sigint_after(argv: list[str], said: str, after_s: float, domain_id: str,
                  cwd: Path) -> tuple[int, str]:
    """Start ``argv``, wait until its output has ``said``, then ``after_s`` more, send SIGINT;
    its exit code and whole output."""
    env = dict(os.environ, ROS_DOMAIN_ID=domain_id, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    proc = subprocess.Popen([sys.executable, *argv], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, env=env, cwd=cwd)
    try:
        lines = []
        while not any(said in line for line in lines):
            lines.append(proc.stdout.readline())
            assert lines[-1], "".join(lines)       # not ended before it says so
        time.sleep(after_s)
        proc.send_signal(signal.SIGINT)
        output, _ = proc.communicate(timeout=30)
    finally:
        proc.kill()
    return proc.returncode, "".join(lines) + output


def test_the_keeper_stops_cleanly_while_it_waits_for_the_physics_node(tmp_path):
    """SIGINT while the station keeper waits for the physics node's service (rclpy's handler
    shuts the context down under the wait): exit 0 and no traceback."""
    code, output = _sigint_after(["-m", "controllers.nodes.station_keeping_node"],
                                 "waiting for the physics node", 0.5, "97", tmp_path)
    assert code == 0, output
    assert "Traceback" not in output


def test_a_physics_node_stopped_by_sigint_keeps_the_run_so_far(tmp_path):
    """SIGINT mid-run (free-running, paced at real time, no controllers): exit 0, and the
    output folder has the run so far, its capture.json saying where it stopped."""
    out = tmp_path / "out"
    code, output = _sigint_after(
        ["-m", "tethered_net_sim.physics_node", "--ros-args",
         "-p", "scenario:=pd", "-p", "duration_s:=30.0", "-p", "lockstep:=false",
         "-p", "real_time_factor:=1.0", "-p", "startup_timeout_s:=0.0",
         "-p", "controller_timeout_s:=100.0", "-p", f"output_dir:={out}"],
        "starting anyway", 1.5, "96", tmp_path)    # then about 1.5 s of sim time
    assert code == 0, output
    assert "interrupted at t = " in output and "the run so far is in" in output
    report = json.loads((out / "capture.json").read_text())
    assert 0.5 < report["interrupted_at_s"] < 30.0
    assert report["duration_s"] <= report["interrupted_at_s"]
    assert report["verdicts"]["containment"]["passed"] is None   # not the run's verdict
    assert "not known" in report["verdicts"]["containment"]["evidence"]
    assert (out / "series.csv").stat().st_size > 0 and (out / "commands.csv").exists()


# ------------------------------------------- wire parsing a mutation audit found untested

Q = (0.1, -0.2, 0.3, math.sqrt(1 - 0.14))     # a rotation of about 0.9 rad


def _m(time_s=12.3):
    return Measurement(time_s=time_s, tether_length_m=(40.1, 40.2), tether_rate_m_s=(0.5, 0.5),
                       winch_angle_rad=-3.0, winch_rate_rad_s=1.25, winch_torque_n_m=0.7,
                       chaser_position_m=(0.1, -0.2, 2.7),
                       chaser_velocity_m_s=(1e-3, 2e-3, -5e-3),
                       chaser_acceleration_m_s2=(1e-4, 3e-5, -2e-4))


def test_the_acceleration_comes_back_in_the_world_frame():
    """The accel topic carries a body-frame vector; the measurement a law gets is world-frame,
    as headless. Two rotations by a unit quaternion in float64 cost a few ulps: 1e-12 of the
    vector's size; a vector left in the body frame is off by ~|a| (0.9 rad here)."""
    m = _m()
    back = measurement_from_messages(*measurement_messages(m, 12_300_000_000, Q,
                                                           (0.0, 0.0, 0.01)))
    size = math.sqrt(sum(a * a for a in m.chaser_acceleration_m_s2))
    assert back.chaser_acceleration_m_s2 == pytest.approx(m.chaser_acceleration_m_s2, rel=0,
                                                          abs=1e-12 * size)


def _status(values):
    return status_message(1_000, "law", "winch", "", values)


def test_a_law_status_without_a_true_or_false_closing_is_refused():
    """The capture criteria key off `closing`: a status whose closing flag is missing or not
    'true'/'false' is refused, not read as 'not closing'."""
    assert parse_law_status(_status({"phase": "closure", "closing": True})).closing is True
    assert parse_law_status(_status({"phase": "deploy", "closing": False})).closing is False
    for values in ({"phase": "closure"}, {"phase": "closure", "closing": "yes"},
                   {"phase": "closure", "closing": "True"}, {"closing": True}):
        with pytest.raises(ValueError, match="closing"):
            parse_law_status(_status(values))
    with pytest.raises(ValueError, match="closing"):
        parse_law_status(DiagnosticArray())                       # no status at all


def test_a_newer_incomplete_bundle_survives_an_older_one_completing():
    """Only bundles older than the one completed are dropped: the parts of a newer stamp that
    arrived first are kept, so it completes with its remaining parts."""
    asm = MeasurementAssembler()
    # each call fills a fresh SensorMessages: three independent bundles
    old = measurement_messages(_m(1.0), 1_000_000_000, Q, (0.0, 0.0, 0.0))
    new = measurement_messages(_m(2.0), 2_000_000_000, Q, (0.0, 0.0, 0.0))
    stale = measurement_messages(_m(0.5), 500_000_000, Q, (0.0, 0.0, 0.0))
    assert asm.add(MEASUREMENT_TOPICS[0], stale[0]) is None
    assert asm.add(MEASUREMENT_TOPICS[0], new[0]) is None          # newer, begun early
    for topic, msg in zip(MEASUREMENT_TOPICS[:3], old[:3]):
        assert asm.add(topic, msg) is None
    ns, m = asm.add(MEASUREMENT_TOPICS[3], old[3])
    assert ns == 1_000_000_000 and m.time_s == 1.0
    assert asm.incomplete                                          # the newer one is kept
    for topic, msg in zip(MEASUREMENT_TOPICS[1:3], new[1:3]):
        assert asm.add(topic, msg) is None
    ns, m = asm.add(MEASUREMENT_TOPICS[3], new[3])
    assert ns == 2_000_000_000 and m.time_s == 2.0
    assert not asm.incomplete                                      # the stale one went
