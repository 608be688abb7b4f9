"""A scenario's whole ROS 2 graph as separate processes, for machines without `ros2 launch`.

`run_graph` writes the resolved scenario next to the outputs (every node reads that one
file, so `--set` overrides reach them all), starts the scenario's controller nodes and the
physics node on a ROS domain id of their own, waits for the physics node to finish, stops
the rest with SIGINT (SIGTERM, then SIGKILL, if they hang) and reads back the capture report.
Ctrl-C does the same at once. Node logs go to ``<out>/logs/<node>.log``.

Domain ids: a run holds an exclusive lock on ``<tmp>/tethered_net_sim-domain-<id>.lock`` for
the id it uses, so two runs on one machine never share one; discovery is kept to localhost.
"""

from __future__ import annotations

import fcntl
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from .ros_interface import TOPIC_KEEPER_STATUS, TOPIC_LAW_STATUS, TOPIC_WINCH_COMMAND
from .scenario import Scenario, scenario_to_dict

PHYSICS_MODULE = "tethered_net_sim.physics_node"
LAW_MODULES = {
    "free": "controllers.nodes.open_loop_node",
    "open_loop": "controllers.nodes.open_loop_node",
    "pd": "controllers.nodes.pd_tension_node",
    "gain_scheduled": "controllers.nodes.gain_scheduled_node",
}
KEEPER_MODULE = "controllers.nodes.station_keeping_node"
RECORDER_MODULE = "tethered_net_sim.recorder_node"
# the writers' heartbeat every 50 ms instead of 3 s: the last samples are acknowledged at
# once, so the physics node's wait for that at the end takes ms, not seconds
FASTDDS_PROFILES = Path(__file__).parent / "config" / "fastdds_profiles.xml"
DOMAIN_IDS = range(1, 101)     # 0 is everyone's default; ids above ~101 clash with ports
# [s] how long a node gets after each stop signal: more than a node needs to stop on SIGINT
# (node_main: SPIN_WAKE_S to see it, at most SHUTDOWN_TIMEOUT_S + SHUTDOWN_BACKSTOP_S to shut
# down), so only a hung one is sent SIGTERM; 10 s until 2026-12-25
STOP_GRACE_S = 5.0
# [s] time a hung node gets to write its stacks (SIGUSR1) before SIGTERM
STACK_DUMP_WAIT_S = 0.5


class GraphError(RuntimeError):
    """The graph could not run to the end; the text says which node and why."""


def graph_nodes(scenario: Scenario, record: bool = False) -> list[tuple[str, str]]:
    """(label, module) of every node the scenario's graph runs, physics last."""
    nodes = [("recorder", RECORDER_MODULE)] if record else []
    nodes.append(("winch_law", LAW_MODULES[scenario.control.law]))
    if scenario.control.station_keeping is not None:
        nodes.append(("station_keeping", KEEPER_MODULE))
    nodes.append(("physics", PHYSICS_MODULE))
    return nodes


def controller_topics(scenario: Scenario) -> list[str]:
    """The topics the scenario's controller nodes publish."""
    topics = [TOPIC_WINCH_COMMAND, TOPIC_LAW_STATUS]
    if scenario.control.station_keeping is not None:
        topics.append(TOPIC_KEEPER_STATUS)
    return topics


class DomainLease:
    """An exclusive ROS_DOMAIN_ID for this process, held until `release`."""

    def __init__(self, wanted: int | None = None):
        self._fh = None
        ids = [wanted] if wanted is not None else list(DOMAIN_IDS)
        start = os.getpid() % len(ids)
        for domain in ids[start:] + ids[:start]:
            path = Path(tempfile.gettempdir()) / f"tethered_net_sim-domain-{domain}.lock"
            fh = open(path, "a")
            try:
                fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                fh.close()
                continue
            self._fh = fh
            self.domain_id = domain
            return
        raise GraphError(f"ROS domain id {wanted} is in use by another run" if wanted
                         is not None else "every ROS domain id 1-100 is in use")

    def release(self) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None


@dataclass
class GraphRun:
    report: dict
    wall_time_s: float
    domain_id: int
    out_dir: Path
    exit_codes: dict[str, int | None] = field(default_factory=dict)
    bag_path: Path | None = None
    # nodes that did not stop on SIGINT within STOP_GRACE_S: the signal that ended them
    forced_stops: dict[str, str] = field(default_factory=dict)
    # nodes whose shutdown hung and was cut off by node_main (they left on their own)
    cut_shutdowns: list[str] = field(default_factory=list)


def _stop(procs: dict[str, subprocess.Popen], grace_s: float = STOP_GRACE_S,
          dump_stacks: bool = False) -> dict[str, str]:
    """SIGINT to every node still running, then SIGTERM and SIGKILL to those that hang;
    returns {label: signal name} for the nodes that needed more than SIGINT.

    With ``dump_stacks`` a node still running after SIGINT is first sent SIGUSR1, on which the
    project's nodes write their threads' stacks to their log (node_main), so that a hang says
    where it hung. Only for processes that register that handler: SIGUSR1 ends any other."""
    forced: dict[str, str] = {}
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
        alive = {label: p for label, p in procs.items() if p.poll() is None}
        if not alive:
            break
        if sig == signal.SIGTERM and dump_stacks:
            for p in alive.values():
                p.send_signal(signal.SIGUSR1)
            time.sleep(STACK_DUMP_WAIT_S)
        for label, p in alive.items():
            if p.poll() is not None:
                continue
            p.send_signal(sig)
            if sig != signal.SIGINT:
                forced[label] = sig.name
        deadline = time.monotonic() + grace_s
        while time.monotonic() < deadline and any(p.poll() is None for p in alive.values()):
            time.sleep(0.01)
    return forced


def cut_shutdowns(logs: Path, labels) -> list[str]:
    """The nodes whose log has node_main's warning of a shutdown cut off (the DDS hang), or
    its backstop's stack dump (the same hang with the GIL held)."""
    found = []
    for label in labels:
        try:
            if _shutdown_was_cut((logs / f"{label}.log").read_text(errors="replace")):
                found.append(label)
        except OSError:
            pass
    return found


def _shutdown_was_cut(log_text: str) -> bool:
    from .node_main import SHUTDOWN_CUT_MARK

    return SHUTDOWN_CUT_MARK in log_text or _backstop_dumped(log_text)


def _backstop_dumped(log_text: str) -> bool:
    """node_main's shutdown backstop (faulthandler's timeout dump) ended the node."""
    from .node_main import SHUTDOWN_BACKSTOP_MARK

    return any(line.startswith(SHUTDOWN_BACKSTOP_MARK) for line in log_text.splitlines())


def _failed(proc, log: Path) -> bool:
    """A non-zero exit, except node_main's shutdown backstop (exit 1 with its stack dump in
    the log): that comes after the node has written everything it owes."""
    if proc.returncode == 0:
        return False
    try:
        text = log.read_text(errors="replace")
    except OSError:
        return True
    return not (proc.returncode == 1 and _backstop_dumped(text))


def _log_tail(path: Path, lines: int = 15) -> str:
    try:
        return "\n".join(path.read_text(errors="replace").splitlines()[-lines:])
    except OSError:
        return "(no log)"


def run_graph(scenario: Scenario, out_dir: Path, *, duration_s: float | None = None,
              domain_id: int | None = None, lockstep: bool = True,
              real_time_factor: float = 0.0, plots: bool = False,
              physics_params: dict | None = None, progress=None,
              bag_path: Path | None = None) -> GraphRun:
    """Run the scenario's graph to the end; raises `GraphError` if a node fails.

    With ``bag_path`` a recorder node writes everything the graph publishes there.
    """
    out_dir = Path(out_dir).absolute()
    logs = out_dir / "logs"
    logs.mkdir(parents=True, exist_ok=True)
    scenario_file = out_dir / "scenario.yaml"
    scenario_file.write_text(yaml.safe_dump(scenario_to_dict(scenario), sort_keys=False))
    (out_dir / "capture.json").unlink(missing_ok=True)
    lease = DomainLease(domain_id)
    env = {**os.environ, "ROS_DOMAIN_ID": str(lease.domain_id),
           "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
           "RMW_IMPLEMENTATION": os.environ.get("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp"),
           "PYTHONUNBUFFERED": "1"}
    env.pop("ROS_LOCALHOST_ONLY", None)
    if not (env.get("FASTRTPS_DEFAULT_PROFILES_FILE") or env.get("FASTDDS_DEFAULT_PROFILES_FILE")):
        env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(FASTDDS_PROFILES)
    params = {"scenario": str(scenario_file), "use_sim_time": True}
    physics = {**params, "output_dir": str(out_dir), "lockstep": lockstep,
               "real_time_factor": float(real_time_factor), "plots": plots,
               **(physics_params or {})}
    if duration_s is not None:
        physics["duration_s"] = float(duration_s)
    record = bag_path is not None
    recorder = {}
    if record:
        bag_path = Path(bag_path).absolute()
        physics["recorders"] = 1
        recorder = {**params, "output": str(bag_path),
                    "wait_for_publishers": controller_topics(scenario)}
    node_params = {"physics": physics, "recorder": recorder}
    procs: dict[str, subprocess.Popen] = {}
    files = []
    wall0 = time.perf_counter()
    try:
        for label, module in graph_nodes(scenario, record):
            args = [sys.executable, "-m", module, "--ros-args"]
            for key, value in node_params.get(label, params).items():
                if isinstance(value, bool):
                    text = "true" if value else "false"
                elif isinstance(value, list):
                    text = "[" + ",".join(f"'{v}'" for v in value) + "]"
                else:
                    text = value
                args += ["-p", f"{key}:={text}"]
            log = open(logs / f"{label}.log", "w")
            files.append(log)
            procs[label] = subprocess.Popen(args, env=env, stdout=log,
                                            stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                            start_new_session=True)
        physics_proc = procs["physics"]
        while physics_proc.poll() is None:
            for label, p in procs.items():
                if label != "physics" and p.poll() is not None and p.returncode != 0:
                    raise GraphError(f"node {label} exited with {p.returncode}:\n"
                                     + _log_tail(logs / f"{label}.log"))
            if progress is not None:
                progress()
            time.sleep(0.02)
        if _failed(physics_proc, logs / "physics.log"):
            raise GraphError(f"physics node exited with {physics_proc.returncode}:\n"
                             + _log_tail(logs / "physics.log"))
    finally:
        forced = _stop(procs, dump_stacks=True)
        for f in files:
            f.close()
        lease.release()
    wall = time.perf_counter() - wall0
    report_path = out_dir / "capture.json"
    if not report_path.exists():
        raise GraphError(f"physics node wrote no {report_path}:\n"
                         + _log_tail(logs / "physics.log"))
    if record and _failed(procs["recorder"], logs / "recorder.log"):
        raise GraphError(f"recorder exited with {procs['recorder'].returncode}:\n"
                         + _log_tail(logs / "recorder.log"))
    return GraphRun(report=json.loads(report_path.read_text()), wall_time_s=wall,
                    domain_id=lease.domain_id, out_dir=out_dir,
                    exit_codes={k: p.returncode for k, p in procs.items()},
                    bag_path=bag_path, forced_stops=forced,
                    cut_shutdowns=cut_shutdowns(logs, procs))


def compare_runs(a_dir: Path, b_dir: Path) -> list[str]:
    """Differences between two runs' command logs and final states (empty: identical)."""
    diffs = []
    a_cmd = (Path(a_dir) / "commands.csv").read_text().splitlines()
    b_cmd = (Path(b_dir) / "commands.csv").read_text().splitlines()
    if a_cmd != b_cmd:
        n = next((i for i, (x, y) in enumerate(zip(a_cmd, b_cmd)) if x != y),
                 min(len(a_cmd), len(b_cmd)))
        diffs.append(f"commands differ from row {n} ({len(a_cmd) - 1} vs {len(b_cmd) - 1} "
                     f"ticks): {a_cmd[n] if n < len(a_cmd) else '-'} | "
                     f"{b_cmd[n] if n < len(b_cmd) else '-'}")
    a = json.loads((Path(a_dir) / "capture.json").read_text())
    b = json.loads((Path(b_dir) / "capture.json").read_text())
    if a["final_state_digest"] != b["final_state_digest"]:
        diffs.append("final states differ (state digests "
                     f"{a['final_state_digest'][:12]} vs {b['final_state_digest'][:12]})")
    if a["verdicts"] != b["verdicts"]:
        diffs.append("verdicts differ")
    return diffs
