"""Target debris geometry read from its URDF, for the compiled contact solve.

PyBullet loads the same URDF for the target's mass and inertia and integrates it; the net's
contacts are computed in the compiled kernel (PyBullet per-node queries cost milliseconds per
step, NOTES.md section 3), so the kernel needs the collision shapes as plain arrays. They are
read here from the URDF's <collision> elements and expressed in the inertial (centre of mass)
frame, which is the frame PyBullet reports the base pose in.
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

# shape row layout (float64): type, centre (3), rotation body<-shape (9, row-major), p1, p2, p3
SHAPE_SPHERE = 0.0
SHAPE_CYLINDER = 1.0
SHAPE_BOX = 2.0
SHAPE_FIELDS = 16


class TargetModelError(ValueError):
    """A target URDF that cannot be used, naming the file and the element."""


@dataclass(frozen=True)
class TargetGeometry:
    name: str
    mass_kg: float
    inertia_kg_m2: tuple[float, float, float]   # principal moments in the inertial frame
    inertial_origin_m: np.ndarray               # link frame -> inertial frame offset
    inertial_rotation: np.ndarray               # link frame <- inertial frame rotation
    shapes: np.ndarray                          # (n, SHAPE_FIELDS) in the inertial frame
    shape_names: tuple[str, ...]
    bounding_radius_m: float                    # all shapes lie within this of the CoM
    min_feature_m: float                        # smallest shape dimension (sweep step)


def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """URDF's fixed-axis roll-pitch-yaw: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr]])


def _floats(text: str | None, n: int, what: str, path: Path) -> list[float]:
    parts = (text or "").split()
    try:
        vals = [float(p) for p in parts]
    except ValueError:
        vals = []
    if len(vals) != n or not all(math.isfinite(v) for v in vals):
        raise TargetModelError(f"{path}: {what} must be {n} finite numbers, got {text!r}")
    return vals


def _origin(elem: ET.Element | None, path: Path, what: str) -> tuple[np.ndarray, np.ndarray]:
    if elem is None:
        return np.zeros(3), np.eye(3)
    xyz = _floats(elem.get("xyz", "0 0 0"), 3, f"{what} origin xyz", path)
    rpy = _floats(elem.get("rpy", "0 0 0"), 3, f"{what} origin rpy", path)
    return np.array(xyz), rpy_matrix(*rpy)


def _positive_attr(elem: ET.Element, attr: str, path: Path, what: str) -> float:
    val = _floats(elem.get(attr), 1, f"{what} {attr}", path)[0]
    if val <= 0.0:
        raise TargetModelError(f"{path}: {what} {attr} must be > 0, got {val}")
    return val


def load_target_geometry(urdf_path: str | Path) -> TargetGeometry:
    """Read a single-link URDF: its inertial block and its sphere/cylinder/box collisions."""
    path = Path(urdf_path)
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as exc:
        raise TargetModelError(f"{path}: cannot read the target URDF ({exc})") from None
    links = root.findall("link")
    if len(links) != 1:
        raise TargetModelError(f"{path}: a target URDF must have exactly one <link>, "
                               f"found {len(links)}")
    link = links[0]
    inertial = link.find("inertial")
    if inertial is None or inertial.find("mass") is None or inertial.find("inertia") is None:
        raise TargetModelError(f"{path}: the link needs an <inertial> with <mass> and <inertia>")
    mass = _positive_attr(inertial.find("mass"), "value", path, "mass")
    inertia_el = inertial.find("inertia")
    moments = tuple(_positive_attr(inertia_el, a, path, "inertia") for a in ("ixx", "iyy", "izz"))
    for a in ("ixy", "ixz", "iyz"):
        if abs(_floats(inertia_el.get(a, "0"), 1, f"inertia {a}", path)[0]) > 0.0:
            raise TargetModelError(f"{path}: give the inertia in principal axes ({a} must be 0; "
                                   "rotate the <inertial> origin instead)")
    i_xyz, i_rot = _origin(inertial.find("origin"), path, "inertial")

    rows: list[np.ndarray] = []
    names: list[str] = []
    features: list[float] = []
    bound = 0.0
    for k, col in enumerate(link.findall("collision")):
        label = col.get("name") or f"collision[{k}]"
        c_xyz, c_rot = _origin(col.find("origin"), path, label)
        geom = col.find("geometry")
        shape = None if geom is None or len(geom) == 0 else geom[0]
        if shape is None:
            raise TargetModelError(f"{path}: {label} has no geometry")
        # shape pose in the inertial frame: T_inertial^-1 * T_collision
        centre = i_rot.T @ (c_xyz - i_xyz)
        rot = i_rot.T @ c_rot
        p = [0.0, 0.0, 0.0]
        if shape.tag == "sphere":
            kind = SHAPE_SPHERE
            p[0] = _positive_attr(shape, "radius", path, f"{label} sphere")
            extent = p[0]
            features.append(2.0 * p[0])
        elif shape.tag == "cylinder":
            kind = SHAPE_CYLINDER
            p[0] = _positive_attr(shape, "radius", path, f"{label} cylinder")
            p[1] = 0.5 * _positive_attr(shape, "length", path, f"{label} cylinder")
            extent = math.hypot(p[0], p[1])
            features.extend([2.0 * p[0], 2.0 * p[1]])
        elif shape.tag == "box":
            kind = SHAPE_BOX
            size = _floats(shape.get("size"), 3, f"{label} box size", path)
            if min(size) <= 0.0:
                raise TargetModelError(f"{path}: {label} box size must be > 0, got {size}")
            p = [0.5 * s for s in size]
            extent = math.sqrt(sum(s * s for s in p))
            features.extend(size)
        else:
            raise TargetModelError(f"{path}: {label} is a <{shape.tag}>; the contact solve "
                                   "supports sphere, cylinder and box")
        row = np.zeros(SHAPE_FIELDS)
        row[0] = kind
        row[1:4] = centre
        row[4:13] = rot.reshape(-1)
        row[13:16] = p
        rows.append(row)
        names.append(label)
        bound = max(bound, float(np.linalg.norm(centre)) + extent)
    if not rows:
        raise TargetModelError(f"{path}: the target has no <collision> geometry")
    return TargetGeometry(
        name=root.get("name", path.stem), mass_kg=mass, inertia_kg_m2=moments,
        inertial_origin_m=i_xyz, inertial_rotation=i_rot, shapes=np.array(rows), shape_names=tuple(names),
        bounding_radius_m=bound, min_feature_m=min(features))
