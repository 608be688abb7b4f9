"""Capture and containment criteria of thesis section 4.1.2, made computable.

The thesis states them qualitatively; here each is a verdict with the evidence that decided it:

- first contact: the first step any net node, corner mass or tether section touches the target.
- closure: the perimeter of the net (the nodes the perimeter tether runs through) stays on the
  far side of the target for the whole closure phase. "Far side": beyond the plane through the
  target's centre of mass normal to the line from the chaser to it, i.e. height h > 0 along
  that line; the closure phase runs from the first command the law marks `closing` to the end.
- slip-off: the mouth area A/L^2 grows again after closure was attempted: once it has fallen
  below its value at the start of the closure phase, a rise of more than
  `metrics.slip_area_increase` above its running minimum.
- containment: from the first moment the mouth is closed around the target (every perimeter
  node on the far side and the mouth's area smaller than the target's silhouette seen from the
  chaser, so the target cannot pass through it) to the end of the run, it stays so.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from .scenario import Scenario
from .target_model import SHAPE_BOX, SHAPE_CYLINDER, SHAPE_SPHERE, TargetGeometry


@dataclass(frozen=True)
class Verdict:
    passed: bool | None      # None: could not be judged (e.g. no closure phase)
    time_s: float | None     # the instant that decided it
    evidence: str

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class CaptureVerdicts:
    first_contact: Verdict
    closure: Verdict
    slip_off: Verdict
    containment: Verdict

    def to_dict(self) -> dict:
        return {k: getattr(self, k).to_dict() for k in
                ("first_contact", "closure", "slip_off", "containment")}


def far_side_heights_m(points_m: np.ndarray, target_m: np.ndarray,
                       chaser_m: np.ndarray) -> np.ndarray:
    """Height of each point beyond the target's centre, along the chaser-to-target line."""
    axis = np.asarray(target_m) - np.asarray(chaser_m)
    axis = axis / np.linalg.norm(axis)
    return (np.asarray(points_m) - target_m) @ axis


def silhouette_area_m2(geometry: TargetGeometry, rotation: np.ndarray,
                       view_axis: np.ndarray) -> float:
    """Projected area of the target's largest part seen along `view_axis` (a lower bound of
    the whole silhouette: overlapping parts are not added)."""
    u = np.asarray(view_axis, dtype=float)
    u = u / np.linalg.norm(u)
    best = 0.0
    for row in geometry.shapes:
        rot = rotation @ row[4:13].reshape(3, 3)
        kind = row[0]
        if kind == SHAPE_SPHERE:
            area = math.pi * row[13] ** 2
        elif kind == SHAPE_CYLINDER:
            cos_a = abs(float(rot[:, 2] @ u))
            sin_a = math.sqrt(max(0.0, 1.0 - cos_a * cos_a))
            area = 4.0 * row[13] * row[14] * sin_a + math.pi * row[13] ** 2 * cos_a
        elif kind == SHAPE_BOX:
            h = row[13:16]
            area = sum(4.0 * h[(i + 1) % 3] * h[(i + 2) % 3] * abs(float(rot[:, i] @ u))
                       for i in range(3))
        else:
            continue
        best = max(best, area)
    return best


def evaluate_capture(series: dict[str, np.ndarray], first_contact_s: float | None,
                     scenario: Scenario, geometry: TargetGeometry | None) -> CaptureVerdicts:
    t = series["time_s"]
    if first_contact_s is None:
        contact = Verdict(False, None, "the net never touched the target")
    else:
        contact = Verdict(True, first_contact_s, f"first contact at t = {first_contact_s:.3f} s")

    closing = series["closing"] > 0.5
    if not closing.any():
        none = Verdict(None, None, "the law never entered a closure phase")
        return CaptureVerdicts(contact, none, none, none)
    k0 = int(np.argmax(closing))
    t0 = float(t[k0])
    heights = series["perimeter_far_side_min_m"]
    area = series["mouth_area_ratio"]

    # closure: the perimeter stays beyond the target's centre plane all through the phase
    h_phase = heights[k0:]
    k_worst = k0 + int(np.argmin(h_phase))
    h_worst = float(heights[k_worst])
    closure = Verdict(
        h_worst > 0.0, float(t[k_worst]),
        f"closure phase from t = {t0:.2f} s; lowest perimeter node {h_worst:+.3f} m beyond the "
        f"target's centre plane at t = {t[k_worst]:.2f} s"
        + (" (on the near side: the perimeter came back over the target)" if h_worst <= 0
           else ""))

    # slip-off: the area grows again after it started to close
    rise = scenario.metrics.slip_area_increase
    a_start = float(area[k0])
    below = np.nonzero(area[k0:] < a_start)[0]
    slip = Verdict(False, None, f"mouth area never rose by more than {rise:g} (A/L^2) above "
                                f"its running minimum after t = {t0:.2f} s")
    if len(below) == 0:
        slip = Verdict(None, None, f"the mouth never started to close after t = {t0:.2f} s "
                                   f"(A/L^2 stayed at or above {a_start:.3f})")
    else:
        k1 = k0 + int(below[0])
        running = np.minimum.accumulate(area[k1:])
        excess = area[k1:] - running
        hits = np.nonzero(excess > rise)[0]
        if len(hits):
            k = k1 + int(hits[0])
            slip = Verdict(True, float(t[k]),
                           f"A/L^2 rose to {area[k]:.3f} at t = {t[k]:.2f} s from a minimum of "
                           f"{running[hits[0]]:.3f} (threshold {rise:g})")

    # containment: closed around the target from some moment to the end
    if geometry is None:
        contain = Verdict(None, None, "no target")
    else:
        view = np.array([series["target_x_m"][-1] - series["chaser_x_m"][-1],
                         series["target_y_m"][-1] - series["chaser_y_m"][-1],
                         series["target_z_m"][-1] - series["chaser_z_m"][-1]])
        from .target_model import rpy_matrix
        tp = scenario.target
        rot = rpy_matrix(*(math.radians(a) for a in tp.orientation_rpy_deg)) \
            @ geometry.inertial_rotation
        sil = silhouette_area_m2(geometry, rot, view) / scenario.net.side_length_m ** 2
        closed = (heights > 0.0) & (area < sil) & closing
        if not closed.any():
            contain = Verdict(False, None,
                              f"the mouth never closed around the target: smallest A/L^2 in the "
                              f"closure phase {area[k0:].min():.3f}, target silhouette "
                              f"{sil:.3f}, lowest perimeter node {h_worst:+.2f} m")
        else:
            kc = int(np.argmax(closed))
            held = closed[kc:].all() and bool((heights[kc:] > 0).all())
            if held:
                contain = Verdict(True, float(t[kc]),
                                  f"closed around the target from t = {t[kc]:.2f} s to the end "
                                  f"(t = {t[-1]:.1f} s): A/L^2 at most {area[kc:].max():.3f} < "
                                  f"silhouette {sil:.3f}, perimeter at least "
                                  f"{heights[kc:].min():+.2f} m beyond the centre plane")
            else:
                k_lost = kc + int(np.argmin(closed[kc:]))
                contain = Verdict(False, float(t[k_lost]),
                                  f"closed at t = {t[kc]:.2f} s but open again at "
                                  f"t = {t[k_lost]:.2f} s (A/L^2 {area[k_lost]:.3f} vs "
                                  f"silhouette {sil:.3f}, perimeter {heights[k_lost]:+.2f} m)")
    return CaptureVerdicts(contact, closure, slip, contain)
