"""The rigid-body world in PyBullet: the chaser with its winch hinge, and the target debris.

PyBullet integrates the chaser (pose, velocity, the tether forces on it). The winch drum is a
link on a revolute joint at the bottom face, carrying the drum's mass and collision shape; its
angle is integrated inside the stiff tether solve (its inertia is far too small for a force
exchange once per step), so the winch readings come from there. Writing that angle back onto
the PyBullet joint every step was tried and dropped: a joint-state reset is a kinematic
override that broke the exact momentum balance of the exchange (test_physics.py).

The target is loaded from its URDF with the file's inertia, free (no gravity, no damping),
and moved only by the reaction of the net's contacts, applied once per step as a force and a
torque at its centre of mass.
"""
from __future__ import annotations

import math
import os
import sys

import numpy as np


def _import_pybullet():
    """Import pybullet with its build-time banner sent to stderr: the banner is printed from C
    straight to file descriptor 1, where it would corrupt `--json` output."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        os.dup2(2, 1)
        import pybullet
    finally:
        os.dup2(saved, 1)
        os.close(saved)
    return pybullet


pb = _import_pybullet()

from .scenario import Scenario
from .target_model import TargetGeometry, load_target_geometry, rpy_matrix


class RigidWorld:
    def __init__(self, scenario: Scenario):
        ch = scenario.chaser
        wi = scenario.winch
        self._dt = scenario.simulation.time_step_s
        self._client = pb.connect(pb.DIRECT)
        c = self._client
        pb.resetSimulation(physicsClientId=c)
        pb.setGravity(0.0, 0.0, 0.0, physicsClientId=c)
        pb.setTimeStep(self._dt, physicsClientId=c)
        pb.setPhysicsEngineParameter(numSubSteps=0, deterministicOverlappingPairs=1,
                                     physicsClientId=c)
        half = ch.side_length_m / 2.0
        self.chaser_half_side_m = half
        box = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=[half] * 3, physicsClientId=c)
        drum = pb.createCollisionShape(pb.GEOM_CYLINDER, radius=wi.radius_m, height=wi.length_m,
                                       physicsClientId=c)
        # chaser centre: bottom face at d_ch above the stowed net (Fig 2.7)
        self.initial_position_m = np.array(
            [0.0, 0.0, scenario.initial_conditions.chaser_distance_m + half])
        # drum axis along x, just below the bottom face; cylinder's own axis is z, so rotate it
        drum_offset = [0.0, 0.0, -half - wi.radius_m]
        drum_orn = pb.getQuaternionFromEuler([0.0, np.pi / 2.0, 0.0])
        self.body = pb.createMultiBody(
            baseMass=ch.mass_kg, baseCollisionShapeIndex=box,
            basePosition=self.initial_position_m.tolist(),
            linkMasses=[wi.mass_kg], linkCollisionShapeIndices=[drum],
            linkVisualShapeIndices=[-1], linkPositions=[drum_offset],
            linkOrientations=[drum_orn], linkInertialFramePositions=[[0.0, 0.0, 0.0]],
            linkInertialFrameOrientations=[[0.0, 0.0, 0.0, 1.0]], linkParentIndices=[0],
            linkJointTypes=[pb.JOINT_REVOLUTE], linkJointAxis=[[0.0, 0.0, 1.0]],
            physicsClientId=c)
        self.winch_joint = 0
        pb.setJointMotorControl2(self.body, self.winch_joint, pb.VELOCITY_CONTROL, force=0.0,
                                 physicsClientId=c)
        pb.changeDynamics(self.body, -1, linearDamping=0.0, angularDamping=0.0,
                          physicsClientId=c)
        pb.changeDynamics(self.body, 0, linearDamping=0.0, angularDamping=0.0,
                          physicsClientId=c)
        # where the tether leaves the drum, in the chaser's frame
        self.anchor_local_m = np.array(
            [0.0, 0.0, -half - 2.0 * wi.radius_m - scenario.tether.radius_m])
        self._anchor_local = tuple(float(v) for v in self.anchor_local_m)
        # a sphere about the chaser's centre that holds the box and the drum
        self._chaser_bound_m = math.sqrt(3.0) * half + 2.0 * wi.radius_m + wi.length_m / 2.0
        self._station_constraint = None
        self.target = None
        self.target_geometry: TargetGeometry | None = None
        if scenario.target is not None:
            self._load_target(scenario)
        self._read()

    def _load_target(self, scenario: Scenario) -> None:
        c = self._client
        tp = scenario.target
        geometry = load_target_geometry(tp.urdf_path())
        link_rot = rpy_matrix(*(math.radians(a) for a in tp.orientation_rpy_deg))
        self.target = pb.loadURDF(str(tp.urdf_path()), flags=pb.URDF_USE_INERTIA_FROM_FILE,
                                  physicsClientId=c)
        # the scenario places the centre of mass; PyBullet's base pose is the inertial frame
        orn = _quat_from_matrix(link_rot @ geometry.inertial_rotation)
        pb.resetBasePositionAndOrientation(self.target, list(tp.position_m), orn,
                                           physicsClientId=c)
        pb.resetBaseVelocity(self.target, list(tp.velocity_m_s), list(tp.angular_velocity_rad_s),
                             physicsClientId=c)
        pb.changeDynamics(self.target, -1, linearDamping=0.0, angularDamping=0.0,
                          physicsClientId=c)
        # the net's contacts are the kernel's. The chaser (box and drum) and the target collide
        # in PyBullet: a law that holds tension for a minute draws a free chaser onto the
        # debris (gain_scheduled, in some launches), and it must stop there, not pass through
        # with its drum paying tether out inside the target (docs/capture.md: convergence)
        mass = pb.getDynamicsInfo(self.target, -1, physicsClientId=c)[0]
        if abs(mass - geometry.mass_kg) > 1e-9 * geometry.mass_kg:
            raise RuntimeError(f"PyBullet read mass {mass} from {tp.urdf_path()}, "
                               f"expected {geometry.mass_kg}")
        self.target_geometry = geometry
        # centre distance beyond which chaser and target cannot touch (bounding spheres)
        self._reach_m = self._chaser_bound_m + geometry.bounding_radius_m
        self.target_state = np.zeros(18)
        self._read_target()

    def _read_target(self) -> None:
        c = self._client
        pos, orn = pb.getBasePositionAndOrientation(self.target, physicsClientId=c)
        lin, ang = pb.getBaseVelocity(self.target, physicsClientId=c)
        st = self.target_state
        st[0:3] = pos
        st[3:6] = lin
        st[6:9] = ang
        st[9:18] = pb.getMatrixFromQuaternion(orn)
        self._target_orn = orn

    @property
    def target_position_m(self) -> np.ndarray:
        return self.target_state[0:3].copy()

    @property
    def target_orientation_xyzw(self) -> np.ndarray:
        return np.array(self._target_orn)

    @property
    def target_velocity_m_s(self) -> np.ndarray:
        return self.target_state[3:6].copy()

    @property
    def target_angular_velocity_rad_s(self) -> np.ndarray:
        return self.target_state[6:9].copy()

    def target_rotation(self) -> np.ndarray:
        return self.target_state[9:18].reshape(3, 3).copy()

    def target_angular_momentum_n_m_s(self) -> np.ndarray:
        """World-frame angular momentum of the target about its centre of mass."""
        rot = self.target_rotation()
        inertia = np.diag(self.target_geometry.inertia_kg_m2)
        return rot @ inertia @ rot.T @ self.target_state[6:9]

    def _read(self) -> None:
        c = self._client
        pos, orn = pb.getBasePositionAndOrientation(self.body, physicsClientId=c)
        lin, ang = pb.getBaseVelocity(self.body, physicsClientId=c)
        self._pos, self._orn, self._lin, self._ang = pos, orn, lin, ang
        # anchor in world: rotate the local offset by the quaternion (plain floats: this runs
        # every step, and small numpy calls cost more than the arithmetic)
        qx, qy, qz, qw = orn
        vx, vy, vz = self._anchor_local
        tx = 2.0 * (qy * vz - qz * vy)
        ty = 2.0 * (qz * vx - qx * vz)
        tz = 2.0 * (qx * vy - qy * vx)
        rx = vx + qw * tx + (qy * tz - qz * ty)
        ry = vy + qw * ty + (qz * tx - qx * tz)
        rz = vz + qw * tz + (qx * ty - qy * tx)
        wx, wy, wz = ang
        self._anchor_pos = (pos[0] + rx, pos[1] + ry, pos[2] + rz)
        self._anchor_vel = (lin[0] + wy * rz - wz * ry, lin[1] + wz * rx - wx * rz,
                            lin[2] + wx * ry - wy * rx)

    @property
    def position_m(self) -> np.ndarray:
        return np.array(self._pos)

    @property
    def orientation_xyzw(self) -> np.ndarray:
        return np.array(self._orn)

    @property
    def velocity_m_s(self) -> np.ndarray:
        return np.array(self._lin)

    @property
    def angular_velocity_rad_s(self) -> np.ndarray:
        return np.array(self._ang)

    def anchor_state(self) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        """World position and velocity of the tether's exit point on the drum."""
        return self._anchor_pos, self._anchor_vel

    def step(self, force_n, at_m, target_force_n=None, target_torque_n_m=None) -> None:
        """Apply the tether force at the drum (and the contact force and torque at the target's
        centre of mass) for one step, then advance the world."""
        c = self._client
        pb.applyExternalForce(self.body, -1, force_n, at_m, pb.WORLD_FRAME, physicsClientId=c)
        if self.target is not None and target_force_n is not None:
            pb.applyExternalForce(self.target, -1, target_force_n, self.target_state[0:3].tolist(),
                                  pb.WORLD_FRAME, physicsClientId=c)
            pb.applyExternalTorque(self.target, -1, target_torque_n_m, pb.WORLD_FRAME,
                                   physicsClientId=c)
        pb.stepSimulation(physicsClientId=c)
        self._read()
        if self.target is not None:
            self._read_target()

    def chaser_target_gap_m(self, within_m: float = math.inf) -> float:
        """Least distance between the chaser (box and drum) and the target's collision shapes:
        negative while they overlap, inf with no target or when they are further apart than
        ``within_m`` (checked first on bounding spheres, so a far target costs no query)."""
        if self.target is None:
            return math.inf
        p, t = self._pos, self.target_state
        centres = math.sqrt((p[0] - t[0]) ** 2 + (p[1] - t[1]) ** 2 + (p[2] - t[2]) ** 2)
        if centres - self._reach_m > within_m:
            return math.inf
        # the shapes lie within their bounding spheres, so no gap exceeds `centres + reach`
        query = centres + self._reach_m if math.isinf(within_m) else within_m
        points = pb.getClosestPoints(self.body, self.target, distance=query,
                                     physicsClientId=self._client)
        return min((pt[8] for pt in points), default=math.inf)

    def linear_momentum_n_s(self) -> np.ndarray:
        """Momentum of chaser and drum, each with its own centre-of-mass velocity."""
        c = self._client
        link = pb.getLinkState(self.body, self.winch_joint, computeLinkVelocity=1,
                               physicsClientId=c)
        base_mass = pb.getDynamicsInfo(self.body, -1, physicsClientId=c)[0]
        link_mass = pb.getDynamicsInfo(self.body, self.winch_joint, physicsClientId=c)[0]
        return base_mass * np.array(self._lin) + link_mass * np.array(link[6])

    def angular_momentum_n_m_s(self) -> np.ndarray:
        """World-frame angular momentum about the world origin of chaser, drum and target:
        each part's r x m v at its centre of mass plus its spin about it. The drum's spin is
        PyBullet's (its hinge is not driven from the reel coordinate); the reel's own,
        I_w omega_w, lives in the tether solve and is not in this sum."""
        c = self._client
        out = np.zeros(3)
        mass, _, inertia, _, inertial_orn = pb.getDynamicsInfo(self.body, -1,
                                                               physicsClientId=c)[:5]
        _, frame = pb.multiplyTransforms((0.0, 0.0, 0.0), self._orn, (0.0, 0.0, 0.0),
                                         inertial_orn)
        out += _body_angular_momentum(mass, inertia, frame, self._pos, self._lin, self._ang)
        link = pb.getLinkState(self.body, self.winch_joint, computeLinkVelocity=1,
                               physicsClientId=c)
        mass, _, inertia = pb.getDynamicsInfo(self.body, self.winch_joint,
                                              physicsClientId=c)[:3]
        out += _body_angular_momentum(mass, inertia, link[1], link[0], link[6], link[7])
        if self.target is not None:
            mass = pb.getDynamicsInfo(self.target, -1, physicsClientId=c)[0]
            st = self.target_state
            out += mass * np.cross(st[0:3], st[3:6]) + self.target_angular_momentum_n_m_s()
        return out

    def set_station_keeping(self, enabled: bool) -> None:
        """Fix the chaser where it is (the thesis' emulated thruster control), or release it."""
        c = self._client
        if enabled and self._station_constraint is None:
            pb.resetBaseVelocity(self.body, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], physicsClientId=c)
            self._station_constraint = pb.createConstraint(
                self.body, -1, -1, -1, pb.JOINT_FIXED, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0],
                self._pos, childFrameOrientation=self._orn, physicsClientId=c)
            pb.changeConstraint(self._station_constraint, maxForce=1e9, physicsClientId=c)
            self._read()
        elif not enabled and self._station_constraint is not None:
            pb.removeConstraint(self._station_constraint, physicsClientId=c)
            self._station_constraint = None

    @property
    def station_keeping(self) -> bool:
        return self._station_constraint is not None

    def close(self) -> None:
        if self._client is not None and pb.isConnected(self._client):
            pb.disconnect(self._client)
        self._client = None


def _quat_from_matrix(m: np.ndarray) -> tuple[float, float, float, float]:
    """Rotation matrix -> quaternion (x, y, z, w), Shepperd's method."""
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0.0:
        s = math.sqrt(tr + 1.0) * 2.0
        return ((m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, 0.25 * s)
    if m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2]) * 2.0
        return (0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s, (m[2, 1] - m[1, 2]) / s)
    if m[1, 1] > m[2, 2]:
        s = math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2]) * 2.0
        return ((m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s, (m[0, 2] - m[2, 0]) / s)
    s = math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1]) * 2.0
    return ((m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s, (m[1, 0] - m[0, 1]) / s)


def _body_angular_momentum(mass_kg, inertia_diag_kg_m2, frame_xyzw, position_m, velocity_m_s,
                           angular_velocity_rad_s) -> np.ndarray:
    """r x m v + R I R^T omega of a rigid body whose principal inertia frame is
    ``frame_xyzw`` (world) at its centre of mass ``position_m``."""
    rot = np.array(pb.getMatrixFromQuaternion(frame_xyzw)).reshape(3, 3)
    spin = rot @ (np.asarray(inertia_diag_kg_m2) * (rot.T @ np.asarray(angular_velocity_rad_s)))
    return mass_kg * np.cross(position_m, velocity_m_s) + spin
