"""The scene as a visualization_msgs/MarkerArray, for RViz or Foxglove.

Built at its own low rate (a 2,000-point array costs milliseconds, NOTES.md section 1):
net threads as one line list, each tether as a line strip, corner masses as spheres, the
target's collision shapes as their primitives, the chaser as a cube. All in ``world``.
"""

from __future__ import annotations

import numpy as np
from geometry_msgs.msg import Point, Pose
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from .ros_interface import FRAME_WORLD, ns_to_stamp

from .rigid_world import _quat_from_matrix
from .simulation import Simulation
from .target_model import SHAPE_BOX, SHAPE_CYLINDER, SHAPE_SPHERE

_NET = ColorRGBA(r=0.9, g=0.9, b=0.2, a=1.0)
_TETHER = ColorRGBA(r=1.0, g=0.4, b=0.1, a=1.0)
_CORNER = ColorRGBA(r=0.9, g=0.1, b=0.1, a=1.0)
_TARGET = ColorRGBA(r=0.6, g=0.6, b=0.7, a=0.8)
_CHASER = ColorRGBA(r=0.2, g=0.5, b=0.9, a=1.0)


class _PointPool:
    """Point messages made once and refilled for every array: constructing a Point costs
    about twice setting its fields, and a publish copies the values out at once, so the
    objects are free again when `build` returns."""

    def __init__(self):
        self._points: list[Point] = []

    def fill(self, xyz: np.ndarray) -> list[Point]:
        rows = xyz.tolist()
        pool = self._points
        while len(pool) < len(rows):
            pool.append(Point())
        for p, (a, b, c) in zip(pool, rows):
            p.x = a
            p.y = b
            p.z = c
        return pool[:len(rows)]


def _pose(position, rotation: np.ndarray) -> Pose:
    pose = Pose()
    pose.position.x, pose.position.y, pose.position.z = (float(v) for v in position)
    q = pose.orientation
    q.x, q.y, q.z, q.w = _quat_from_matrix(rotation)
    return pose


class SceneMarkers:
    """Makes the MarkerArray of the current state; the fixed parts are built once."""

    def __init__(self, sim: Simulation):
        self.sim = sim
        net = sim.net
        self._threads = net.thread_nodes.reshape(-1)
        self._corners = net.corner_mass_nodes
        self._chaser_side_m = sim.scenario.chaser.side_length_m
        self._shapes = ([] if sim.target_geometry is None else
                        [row for row in sim.target_geometry.shapes])
        self._pools: dict[str, _PointPool] = {}

    def _points(self, key: str, xyz: np.ndarray) -> list[Point]:
        return self._pools.setdefault(key, _PointPool()).fill(xyz)

    def _marker(self, stamp, ns: str, mid: int, kind: int, color: ColorRGBA) -> Marker:
        m = Marker()
        m.header.stamp = stamp
        m.header.frame_id = FRAME_WORLD
        m.ns = ns
        m.id = mid
        m.type = kind
        m.action = Marker.ADD
        m.color = color
        m.pose.orientation.w = 1.0
        return m

    def build(self, stamp_ns: int) -> MarkerArray:
        """The array of the current state; publish it before the next `build`, which refills
        its points."""
        sim = self.sim
        stamp = ns_to_stamp(stamp_ns)
        x = sim.x
        out = MarkerArray()

        net = self._marker(stamp, "net", 0, Marker.LINE_LIST, _NET)
        net.scale.x = 0.03
        net.points = self._points("net", x[self._threads])
        out.markers.append(net)

        for t in range(sim.n_tethers):
            m = self._marker(stamp, "tether", t, Marker.LINE_STRIP, _TETHER)
            m.scale.x = 0.04
            m.points = self._points(f"tether{t}", sim.tether_points(t))
            out.markers.append(m)

        corners = self._marker(stamp, "corner_masses", 0, Marker.SPHERE_LIST, _CORNER)
        d = 2.0 * sim.scenario.contact.corner_mass_radius_m
        corners.scale.x = corners.scale.y = corners.scale.z = max(d, 0.2)  # visible
        corners.points = self._points("corners", x[self._corners])
        out.markers.append(corners)

        rigid = sim.rigid
        if self._shapes:
            r_body = rigid.target_rotation()
            c_body = rigid.target_position_m
            kinds = {SHAPE_SPHERE: Marker.SPHERE, SHAPE_CYLINDER: Marker.CYLINDER,
                     SHAPE_BOX: Marker.CUBE}
            for i, row in enumerate(self._shapes):
                m = self._marker(stamp, "target", i, kinds[row[0]], _TARGET)
                rot = r_body @ row[4:13].reshape(3, 3)
                m.pose = _pose(c_body + r_body @ row[1:4], rot)
                p = row[13:16]
                if row[0] == SHAPE_SPHERE:
                    m.scale.x = m.scale.y = m.scale.z = 2.0 * p[0]
                elif row[0] == SHAPE_CYLINDER:
                    m.scale.x = m.scale.y = 2.0 * p[0]
                    m.scale.z = 2.0 * p[1]
                else:
                    m.scale.x, m.scale.y, m.scale.z = (2.0 * float(v) for v in p)
                out.markers.append(m)

        chaser = self._marker(stamp, "chaser", 0, Marker.CUBE, _CHASER)
        q = rigid.orientation_xyzw
        chaser.pose.position.x, chaser.pose.position.y, chaser.pose.position.z = (
            float(v) for v in rigid.position_m)
        o = chaser.pose.orientation
        o.x, o.y, o.z, o.w = (float(v) for v in q)
        chaser.scale.x = chaser.scale.y = chaser.scale.z = self._chaser_side_m
        out.markers.append(chaser)
        return out
