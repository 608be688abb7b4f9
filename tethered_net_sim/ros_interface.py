"""The graph's wire format: topic names, QoS, and messages <-> `Measurement` / `WinchCommand`.

The physics node and every controller node import this one module, so the two ends of a
topic cannot disagree on names, units, frames or encodings. Only standard message types are
used (README, "ROS 2 graph"). Floats travel as float64, so a value read back is the value
sent; stamps are integer nanoseconds of sim time, which is how the lockstep pairs an answer
with the measurements it answers.

Winch command encoding on ``/winch/joint_command`` (sensor_msgs/JointState, joint "winch"):
``velocity: [omega]`` drives the drum at omega rad/s (> 0 reels in); ``effort: [0.0]`` is
a free drum (no drive torque; other torques are refused: the winch has no torque mode);
no position, velocity or effort at all is the brake (locked).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import AccelStamped
from nav_msgs.msg import Odometry
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from controllers.interface import Measurement, WinchCommand

WINCH_JOINT = "winch"
FRAME_WORLD = "world"
FRAME_CHASER = "chaser"
FRAME_TARGET = "target"

TOPIC_CLOCK = "/clock"
TOPIC_WINCH_STATE = "/winch/joint_states"
TOPIC_TETHER_STATE = "/tether/joint_states"
TOPIC_CHASER_ODOM = "/chaser/odom"
TOPIC_CHASER_POSE = "/chaser/pose"
TOPIC_CHASER_ACCEL = "/chaser/accel"
TOPIC_WINCH_COMMAND = "/winch/joint_command"
TOPIC_LAW_STATUS = "/winch/controller_status"
TOPIC_KEEPER_STATUS = "/chaser/station_keeping/status"
SERVICE_STATION_KEEPING = "/chaser/station_keeping"
TOPIC_TRUTH_METRICS = "/truth/capture/metrics"
TOPIC_TRUTH_VERDICTS = "/truth/capture/verdicts"
TOPIC_TRUTH_TARGET_ODOM = "/truth/target/odom"
TOPIC_MARKERS = "/net/markers"
TOPIC_TF = "/tf"

# every topic of the graph with its type: what the recorder records by default
GRAPH_TOPICS = {
    TOPIC_CLOCK: "rosgraph_msgs/msg/Clock",
    TOPIC_WINCH_STATE: "sensor_msgs/msg/JointState",
    TOPIC_TETHER_STATE: "sensor_msgs/msg/JointState",
    TOPIC_CHASER_ODOM: "nav_msgs/msg/Odometry",
    TOPIC_CHASER_POSE: "geometry_msgs/msg/PoseStamped",
    TOPIC_CHASER_ACCEL: "geometry_msgs/msg/AccelStamped",
    TOPIC_WINCH_COMMAND: "sensor_msgs/msg/JointState",
    TOPIC_LAW_STATUS: "diagnostic_msgs/msg/DiagnosticArray",
    TOPIC_KEEPER_STATUS: "diagnostic_msgs/msg/DiagnosticArray",
    TOPIC_TRUTH_METRICS: "diagnostic_msgs/msg/DiagnosticArray",
    TOPIC_TRUTH_VERDICTS: "diagnostic_msgs/msg/DiagnosticArray",
    TOPIC_TRUTH_TARGET_ODOM: "nav_msgs/msg/Odometry",
    TOPIC_MARKERS: "visualization_msgs/msg/MarkerArray",
}


def message_class(type_name: str):
    """``sensor_msgs/msg/JointState`` -> the installed message class."""
    import importlib

    parts = type_name.split("/")
    if len(parts) != 3 or parts[1] != "msg":
        raise ValueError(f"not a message type name: {type_name!r}")
    try:
        return getattr(importlib.import_module(f"{parts[0]}.msg"), parts[2])
    except (ImportError, AttributeError):
        raise ValueError(f"message type {type_name} is not installed") from None


def stamp_ns_of_cdr(data: bytes) -> int:
    """The stamp of a CDR message whose first field is a Header or a Time (sec int32,
    nanosec uint32 after the 4-byte encapsulation header), read without decoding it;
    ValueError if the bytes are too few to hold one."""
    if len(data) < 12:
        raise ValueError(f"{len(data)} bytes: too short for a CDR message with a stamp")
    little = data[1] == 1
    order = "little" if little else "big"
    sec = int.from_bytes(data[4:8], order, signed=True)
    nanosec = int.from_bytes(data[8:12], order)
    return sec * 1_000_000_000 + nanosec


# every measurement a law needs, in the order the physics node publishes them
MEASUREMENT_TOPICS = (TOPIC_WINCH_STATE, TOPIC_TETHER_STATE, TOPIC_CHASER_ODOM,
                      TOPIC_CHASER_ACCEL)

# what the station-keeping node reads: the chaser's own navigation solution (its position
# and time are all the trigger uses; four topics through its executor cost each tick ~1 ms)
KEEPER_TOPICS = (TOPIC_CHASER_ODOM,)

# Lockstep needs every sample delivered: reliable, and deep enough that a controller busy
# with one bundle loses none of the next.
QOS_RELIABLE = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=50,
                          reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.VOLATILE)
# clock: the newest matters, but a reader a few samples behind still gets each one
QOS_CLOCK = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                       reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE)
# markers: only the newest matters
QOS_LATEST = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)
# end-of-run verdicts: latched for whoever joins later (a recorder, `ros2 topic echo`)
QOS_LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)


class CommandError(ValueError):
    """A winch command message that cannot be obeyed; the text says why."""


# ----------------------------------------------------------------------------- time
def take_pending(subscription):
    """The subscription's next message if one is already here (None if not), taken outside
    the executor. Lockstep traffic comes in bursts (four sensor topics, then the answers), and
    each executor cycle costs ~0.3 ms: the rest of a burst is taken at once instead. The
    executor then finds nothing left to take, which it allows."""
    with subscription.handle:
        taken = subscription.handle.take_message(subscription.msg_type, subscription.raw)
    return None if taken is None else taken[0]


def set_time(stamp: Time, stamp_ns: int) -> None:
    """`ns_to_stamp` into an existing Time (a refilled message's header or clock)."""
    stamp.sec, stamp.nanosec = divmod(stamp_ns, 1_000_000_000)


def ns_to_stamp(ns: int) -> Time:
    stamp = Time()
    set_time(stamp, ns)
    return stamp


def stamp_to_ns(stamp: Time) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def period_ns(period_s: float) -> int:
    return int(round(period_s * 1e9))


# ----------------------------------------------------------------------------- rotation
def rotate(q_xyzw: tuple[float, float, float, float], v: tuple[float, float, float],
           inverse: bool = False) -> tuple[float, float, float]:
    """v rotated by the unit quaternion q (by its inverse if asked): body <-> world."""
    x, y, z, w = q_xyzw
    if inverse:
        x, y, z = -x, -y, -z
    # v + 2 w (u x v) + 2 u x (u x v), u = (x, y, z)
    tx = 2.0 * (y * v[2] - z * v[1])
    ty = 2.0 * (z * v[0] - x * v[2])
    tz = 2.0 * (x * v[1] - y * v[0])
    return (v[0] + w * tx + (y * tz - z * ty),
            v[1] + w * ty + (z * tx - x * tz),
            v[2] + w * tz + (x * ty - y * tx))


# ----------------------------------------------------------------------------- measurements
def tether_names(n: int) -> list[str]:
    return [f"tether_{i + 1}" for i in range(n)]


def measurement_messages(m: Measurement, stamp_ns: int,
                         orientation_xyzw: tuple[float, float, float, float],
                         angular_velocity_rad_s: tuple[float, float, float]
                         ) -> tuple[JointState, JointState, Odometry, AccelStamped]:
    """The four sensor messages of one measurement, in `MEASUREMENT_TOPICS` order.

    Odometry follows REP 105: pose in ``world``, twist in the body frame ``chaser``; the
    acceleration is body-frame too, as an IMU would give it.
    """
    return SensorMessages().fill(m, stamp_ns, orientation_xyzw, angular_velocity_rad_s)


def fill_odometry(odom: Odometry, stamp_ns: int, position_m, orientation_xyzw,
                  velocity_m_s, angular_velocity_rad_s) -> Odometry:
    """Pose in the parent frame, twist (given in world) in the body frame (REP 105)."""
    set_time(odom.header.stamp, stamp_ns)
    p = odom.pose.pose.position
    p.x, p.y, p.z = position_m
    o = odom.pose.pose.orientation
    o.x, o.y, o.z, o.w = orientation_xyzw
    lin = odom.twist.twist.linear
    lin.x, lin.y, lin.z = rotate(orientation_xyzw, velocity_m_s, inverse=True)
    ang = odom.twist.twist.angular
    ang.x, ang.y, ang.z = rotate(orientation_xyzw, angular_velocity_rad_s, inverse=True)
    return odom


class SensorMessages:
    """The four sensor messages, made once and refilled for every sample: a new Odometry
    costs ~95 us (its two covariance arrays), a refill ~10. Publish them before the next
    `fill`, which overwrites them."""

    def __init__(self):
        self.winch = JointState()
        self.winch.header.frame_id = FRAME_CHASER
        self.winch.name = [WINCH_JOINT]
        self.tether = JointState()
        self.tether.header.frame_id = FRAME_CHASER
        self.odom = Odometry()
        self.odom.header.frame_id = FRAME_WORLD
        self.odom.child_frame_id = FRAME_CHASER
        self.accel = AccelStamped()
        self.accel.header.frame_id = FRAME_CHASER

    def fill(self, m: Measurement, stamp_ns: int,
             orientation_xyzw: tuple[float, float, float, float],
             angular_velocity_rad_s: tuple[float, float, float]
             ) -> tuple[JointState, JointState, Odometry, AccelStamped]:
        winch, tether, accel = self.winch, self.tether, self.accel
        set_time(winch.header.stamp, stamp_ns)
        winch.position = [m.winch_angle_rad]
        winch.velocity = [m.winch_rate_rad_s]
        winch.effort = [m.winch_torque_n_m]

        set_time(tether.header.stamp, stamp_ns)
        if len(tether.name) != len(m.tether_length_m):
            tether.name = tether_names(len(m.tether_length_m))
        tether.position = list(m.tether_length_m)
        tether.velocity = list(m.tether_rate_m_s)

        fill_odometry(self.odom, stamp_ns, m.chaser_position_m, orientation_xyzw,
                      m.chaser_velocity_m_s, angular_velocity_rad_s)

        set_time(accel.header.stamp, stamp_ns)
        a = accel.accel.linear
        a.x, a.y, a.z = rotate(orientation_xyzw, m.chaser_acceleration_m_s2, inverse=True)
        return winch, tether, self.odom, accel


def measurement_from_messages(winch: JointState, tether: JointState, odom: Odometry,
                              accel: AccelStamped) -> Measurement:
    """The inverse of `measurement_messages` (body-frame vectors rotated back to world:
    exact up to rounding, which none of the thesis' laws reads)."""
    if list(winch.name) != [WINCH_JOINT] or not (len(winch.position) == len(winch.velocity)
                                                  == len(winch.effort) == 1):
        raise ValueError(f"{TOPIC_WINCH_STATE}: expected joint {WINCH_JOINT!r} with position, "
                         f"velocity and effort, got names {list(winch.name)}")
    if not (len(tether.name) == len(tether.position) == len(tether.velocity) >= 1):
        raise ValueError(f"{TOPIC_TETHER_STATE}: expected a position and a velocity per tether")
    o = odom.pose.pose.orientation
    q = (o.x, o.y, o.z, o.w)
    p = odom.pose.pose.position
    v = odom.twist.twist.linear
    a = accel.accel.linear
    return Measurement(
        time_s=stamp_to_ns(winch.header.stamp) / 1e9,
        tether_length_m=tuple(float(x) for x in tether.position),
        tether_rate_m_s=tuple(float(x) for x in tether.velocity),
        winch_angle_rad=float(winch.position[0]),
        winch_rate_rad_s=float(winch.velocity[0]),
        winch_torque_n_m=float(winch.effort[0]),
        chaser_position_m=(p.x, p.y, p.z),
        chaser_velocity_m_s=rotate(q, (v.x, v.y, v.z)),
        chaser_acceleration_m_s2=rotate(q, (a.x, a.y, a.z)))


def chaser_measurement_from_odom(odom: Odometry) -> Measurement:
    """A `Measurement` of the chaser alone, from its odometry: time, position and velocity.
    The winch and tether fields are NaN (empty per tether) and acceleration is NaN, so that a
    consumer that read them would show it at once (the graph-vs-headless check)."""
    o = odom.pose.pose.orientation
    q = (o.x, o.y, o.z, o.w)
    p = odom.pose.pose.position
    v = odom.twist.twist.linear
    nan = math.nan
    return Measurement(
        time_s=stamp_to_ns(odom.header.stamp) / 1e9, tether_length_m=(), tether_rate_m_s=(),
        winch_angle_rad=nan, winch_rate_rad_s=nan, winch_torque_n_m=nan,
        chaser_position_m=(p.x, p.y, p.z), chaser_velocity_m_s=rotate(q, (v.x, v.y, v.z)),
        chaser_acceleration_m_s2=(nan, nan, nan))


class MeasurementAssembler:
    """Pairs the four sensor topics by stamp; yields a `Measurement` once all four of one
    stamp are in. Older incomplete bundles are dropped (a newer one supersedes them)."""

    def __init__(self):
        self._parts: dict[int, dict[str, object]] = {}

    def add(self, topic: str, msg) -> tuple[int, Measurement] | None:
        ns = stamp_to_ns(msg.header.stamp)
        parts = self._parts.setdefault(ns, {})
        parts[topic] = msg
        if len(parts) < len(MEASUREMENT_TOPICS):
            return None
        del self._parts[ns]
        for old in [k for k in self._parts if k < ns]:
            del self._parts[old]
        return ns, measurement_from_messages(*(parts[t] for t in MEASUREMENT_TOPICS))

    @property
    def incomplete(self) -> bool:
        """A bundle has some of its parts but not all."""
        return bool(self._parts)


# ----------------------------------------------------------------------------- commands
def command_message(command: WinchCommand, stamp_ns: int) -> JointState:
    msg = JointState()
    msg.header.stamp = ns_to_stamp(stamp_ns)
    msg.header.frame_id = FRAME_CHASER
    msg.name = [WINCH_JOINT]
    if command.mode == "velocity":
        msg.velocity = [command.rate_rad_s]
    elif command.mode == "free":
        msg.effort = [0.0]
    return msg


@dataclass(frozen=True)
class ParsedCommand:
    mode: str
    rate_rad_s: float


def parse_command(msg: JointState) -> ParsedCommand:
    """Mode and rate of a winch command message; `CommandError` names what is wrong."""
    if list(msg.name) != [WINCH_JOINT]:
        raise CommandError(f"name must be [{WINCH_JOINT!r}], got {list(msg.name)}")
    given = {k: list(getattr(msg, k)) for k in ("position", "velocity", "effort")
             if len(getattr(msg, k))}
    for key, values in given.items():
        if len(values) != 1:
            raise CommandError(f"{key} must have 1 entry (one joint), got {len(values)}")
        if not math.isfinite(values[0]):
            raise CommandError(f"{key}[0] must be finite, got {values[0]}")
    if "position" in given:
        raise CommandError("position commands are not supported (velocity: [omega] drives, "
                           "effort: [0.0] frees, nothing brakes)")
    if len(given) > 1:
        raise CommandError(f"give velocity or effort, not both ({', '.join(given)})")
    if "velocity" in given:
        return ParsedCommand("velocity", float(given["velocity"][0]))
    if "effort" in given:
        if given["effort"][0] != 0.0:
            raise CommandError(f"the winch has no torque mode: effort must be 0.0 (free drum), "
                               f"got {given['effort'][0]}")
        return ParsedCommand("free", 0.0)
    return ParsedCommand("locked", 0.0)


# ----------------------------------------------------------------------------- status
def _text(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)          # round-trips exactly
    if isinstance(value, (list, tuple)):
        return ",".join(_text(v) for v in value)
    return str(value)


def status_message(stamp_ns: int, node_name: str, hardware_id: str, message: str,
                   values: dict, level: bytes = DiagnosticStatus.OK) -> DiagnosticArray:
    arr = DiagnosticArray()
    arr.header.stamp = ns_to_stamp(stamp_ns)
    status = DiagnosticStatus(level=level, name=node_name, message=message,
                              hardware_id=hardware_id)
    status.values = [KeyValue(key=str(k), value=_text(v)) for k, v in values.items()]
    arr.status = [status]
    return arr


class RefilledStatus:
    """A `status_message` made once and refilled for every sample of the same keys (the
    truth row at 20 Hz): half the cost of building it anew. Publish it before the next
    `fill`, which overwrites it."""

    def __init__(self, node_name: str, hardware_id: str, message: str):
        self._args = (node_name, hardware_id, message)
        self._keys: list[str] | None = None
        self._msg: DiagnosticArray | None = None

    def fill(self, stamp_ns: int, values: dict, message: str | None = None) -> DiagnosticArray:
        """``message``: the status' message text, if it changes (else the one given first)."""
        if message is not None:
            self._args = (self._args[0], self._args[1], message)
        keys = list(values)
        if keys != self._keys:
            self._keys = keys
            self._msg = status_message(stamp_ns, *self._args, values)
            return self._msg
        msg = self._msg
        set_time(msg.header.stamp, stamp_ns)
        status = msg.status[0]
        if status.message != self._args[2]:
            status.message = self._args[2]
        for kv, value in zip(status.values, values.values()):
            kv.value = _text(value)
        return msg


def status_values(msg: DiagnosticArray) -> dict[str, str]:
    if not msg.status:
        return {}
    return {kv.key: kv.value for kv in msg.status[0].values}


def law_status_values(command: WinchCommand, law_state: dict) -> dict:
    """What a winch-law node reports with every command: the phase and closing flag the
    capture criteria key off, the gain stage, and the law's own state."""
    out = {"phase": command.phase, "closing": command.closing, "mode": command.mode,
           "rate_rad_s": command.rate_rad_s, "stage": law_state.get("stage")}
    for key, value in law_state.items():
        out.setdefault(key, value)
    return out


@dataclass(frozen=True)
class LawStatus:
    phase: str
    closing: bool
    stage: str | None


def parse_law_status(msg: DiagnosticArray) -> LawStatus:
    values = status_values(msg)
    if "phase" not in values or values.get("closing") not in ("true", "false"):
        raise ValueError(f"{TOPIC_LAW_STATUS}: needs 'phase' and 'closing' (true/false)")
    stage = values.get("stage") or None
    return LawStatus(values["phase"], values["closing"] == "true", stage)
