"""Capture and containment criteria of thesis section 4.1.2, made computable.

The thesis states them qualitatively; here each is a verdict with the evidence that decided it:

- first contact: the first step any net node, corner mass or tether section touches the target.
- closure: the perimeter of the net (the nodes the perimeter tether runs through) stays on the
  far side of the target for the whole closure phase. "Far side": beyond the plane through the
  target's centre of mass normal to the line from the chaser to it, i.e. height h > 0 along
  that line; the closure phase runs from the first command the law marks `closing` to the end.
  The evidence also gives the same reading on the tether's own perimeter parts, as the thesis
  words the criterion (series column `tether_perimeter_far_side_min_m`).
- slip-off: the mouth area A/L^2 grows again after closure was attempted: once it has fallen
  below its value at the start of the closure phase, a rise of more than
  `metrics.slip_area_increase` above its running minimum.
- containment: the target is inside the net when the net surrounds it: the fraction of
  directions from the target's centre of mass whose ray meets the net's surface (its mesh
  quads) is at least `ENCLOSED_FRACTION`. Contained: enclosed from some moment in the closure
  phase to the end of the run: the last unbroken enclosed stretch reaches the end, and an
  earlier loss the net closed round the target again after is named in the evidence (until
  2026-12-18 evening the code counted from the first enclosed moment, stricter than this).
  (A test on the mouth alone cannot tell a net wrapped right round the target, its perimeter
  drawn over the top by the diagonals, from one that slipped off.)
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace

import numpy as np

from .scenario import Scenario
from .target_model import TargetGeometry


ENCLOSED_FRACTION = 0.9
_N_DIRECTIONS = 256


def _directions(n: int) -> np.ndarray:
    """Nearly uniform unit vectors (Fibonacci sphere)."""
    k = np.arange(n) + 0.5
    z = 1.0 - 2.0 * k / n
    r = np.sqrt(1.0 - z * z)
    phi = np.pi * (3.0 - np.sqrt(5.0)) * k
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


_DIRS = _directions(_N_DIRECTIONS)


def net_triangles(nodes_per_side: int) -> np.ndarray:
    """(n, 3) node indices of two triangles per mesh quad of the net proper."""
    n = nodes_per_side
    i, j = np.meshgrid(np.arange(n - 1), np.arange(n - 1), indexing="ij")
    a = (i * n + j).ravel()
    b = ((i + 1) * n + j).ravel()
    c = ((i + 1) * n + j + 1).ravel()
    d = (i * n + j + 1).ravel()
    return np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])


def enclosure_fraction(positions_m: np.ndarray, triangles: np.ndarray,
                       centre_m: np.ndarray) -> float:
    """Fraction of directions from `centre_m` whose ray meets a net triangle (Moller-Trumbore)."""
    return float(enclosure_rays(positions_m, triangles, centre_m).mean())


def enclosure_rays(positions_m: np.ndarray, triangles: np.ndarray,
                   centre_m: np.ndarray) -> np.ndarray:
    """Per direction of `_DIRS`, whether its ray from `centre_m` meets a net triangle."""
    p0 = positions_m[triangles[:, 0]] - centre_m
    e1 = positions_m[triangles[:, 1]] - positions_m[triangles[:, 0]]
    e2 = positions_m[triangles[:, 2]] - positions_m[triangles[:, 0]]
    d = _DIRS[:, None, :]                                  # (rays, 1, 3)
    pvec = np.cross(d, e2[None])                           # (rays, tris, 3)
    det = np.einsum("rtk,tk->rt", pvec, e1)
    ok = np.abs(det) > 1e-12
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    tvec = -p0                                             # ray origin minus vertex 0
    u = np.einsum("rtk,tk->rt", pvec, tvec) * inv
    qvec = np.cross(tvec, e1)                              # (tris, 3)
    v = np.einsum("rk,tk->rt", _DIRS, qvec) * inv
    dist = np.einsum("tk,tk->t", qvec, e2)[None, :] * inv
    hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (dist > 0)
    return hit.any(axis=1)


def enclosure_rays_compiled(positions_m: np.ndarray, triangles: np.ndarray,
                            centre_m: np.ndarray) -> np.ndarray:
    """`enclosure_rays`, compiled (kernels.enclosure_hits): the same flags, about a tenth of
    the time; what a run samples once a simulated second."""
    from .kernels import enclosure_hits

    hit = np.zeros(_N_DIRECTIONS, dtype=np.bool_)
    enclosure_hits(np.ascontiguousarray(positions_m, dtype=np.float64),
                   np.ascontiguousarray(triangles, dtype=np.int64),
                   np.ascontiguousarray(centre_m, dtype=np.float64), _DIRS, hit)
    return hit


def enclosure_fraction_compiled(positions_m: np.ndarray, triangles: np.ndarray,
                                centre_m: np.ndarray) -> float:
    """`enclosure_fraction`, compiled: the same value (a count of rays over 256)."""
    return float(enclosure_rays_compiled(positions_m, triangles, centre_m).mean())


def open_side_cosine(hit: np.ndarray, toward: np.ndarray) -> float:
    """Where the net is open: the mean cosine between the directions whose rays miss it and
    `toward` (unit or not). Towards the chaser, -1 says the gap faces away from it (a mouth
    not closed beneath the target), +1 towards it (a net pulled off over the top); NaN
    when every ray meets the net."""
    missed = _DIRS[~np.asarray(hit, dtype=bool)]
    if len(missed) == 0:
        return math.nan
    u = np.asarray(toward, dtype=np.float64)
    return float((missed @ (u / np.linalg.norm(u))).mean())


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


def cut_short(verdicts: CaptureVerdicts, end_s: float, run_end_s: float) -> CaptureVerdicts:
    """The verdicts of a run whose samples stop at ``end_s``, before the run's own end
    (a recording cut short, a run stopped by a signal): what the samples cannot decide is
    "not known". Closure must hold for the whole closure phase and containment is judged at
    the end, so only a failed closure and a slip-off seen within the samples stand."""
    def unknown(v: Verdict, what: str) -> Verdict:
        return Verdict(None, None, f"not known: the samples end at t = {end_s:.2f} s, before "
                                   f"the run's end at {run_end_s:.2f} s, and {what} (from the "
                                   f"samples: {v.evidence})")

    closure, slip, contain = verdicts.closure, verdicts.slip_off, verdicts.containment
    if closure.passed is not False:
        closure = unknown(closure, "the perimeter must stay beyond the target to the end")
    if slip.passed is not True:
        slip = unknown(slip, "the mouth may open again later")
    contain = unknown(contain, "containment is judged at the end of the run")
    return replace(verdicts, closure=closure, slip_off=slip, containment=contain)


def far_side_heights_m(points_m: np.ndarray, target_m: np.ndarray,
                       chaser_m: np.ndarray) -> np.ndarray:
    """Height of each point beyond the target's centre, along the chaser-to-target line."""
    axis = np.asarray(target_m) - np.asarray(chaser_m)
    axis = axis / np.linalg.norm(axis)
    return (np.asarray(points_m) - target_m) @ axis


def corner_sag_m(heights_m: np.ndarray, nodes_per_side: int) -> float:
    """How far the net's corners hang beyond the middles of its edges: the mean of the four
    corners' `far_side_heights_m` less that of the four edge middles (perimeter heights in
    `net_model.perimeter_order`; an edge with no middle node takes the mean of the two
    nearest). 0 for a level mouth; positive for the crown of a net wrapped over the target
    with its corners furthest beyond it. A reel-in lifts such corners before it can draw
    the mouth in (docs/capture.md: why closure fails)."""
    e = nodes_per_side - 1
    h = np.asarray(heights_m)
    corners = h[0:4 * e:e]
    lo, hi = e // 2, (e + 1) // 2
    middles = 0.5 * (h[lo:4 * e:e] + h[hi:4 * e:e])
    return float(corners.mean() - middles.mean())


def tether_part_columns(series: dict[str, np.ndarray], part: str) -> list[np.ndarray]:
    """The series columns `tether<k>_<part>_m` (part: main, diagonal, perimeter), tether 0
    first; empty for a recording made before they existed (2026-12-24)."""
    columns = []
    while f"tether{len(columns)}_{part}_m" in series:
        columns.append(series[f"tether{len(columns)}_{part}_m"])
    return columns


def _reel_in_sources(series: dict[str, np.ndarray], k0: int, k1: int) -> str:
    """Evidence: how much tether each part (main, diagonal, perimeter) of each tether gave up
    between samples k0 and k1. Empty for a recording without the part columns or a
    configuration without a perimeter part."""
    given = {part: [float(c[k0] - c[k1]) for c in tether_part_columns(series, part)]
             for part in ("main", "diagonal", "perimeter")}
    if not given["perimeter"] or any(math.isnan(v) for v in given["perimeter"]):
        return ""
    total = [sum(values) for values in zip(*given.values())]

    def each(values: list[float]) -> str:
        return " and ".join(f"{v:.1f}" for v in values) + " m"

    return (f"; from t = {series['time_s'][k0]:.2f} to {series['time_s'][k1]:.2f} s the winch "
            f"took in {each(total)} of tether: the perimeter parts gave {each(given['perimeter'])}, "
            f"the diagonals {each(given['diagonal'])}, the main segments {each(given['main'])} "
            f"(the thesis' mechanism closes the net by what the perimeter gives)")


def _open_side_note(series: dict[str, np.ndarray], k: int) -> str:
    """Evidence: which way the net is open at sample k (absent from older recordings)."""
    side = series.get("enclosure_open_toward_chaser")
    if side is None or not np.isfinite(side[k]):
        return ""
    return (f"; at t = {series['time_s'][k]:.1f} s the directions that miss the net make a mean "
            f"cosine of {side[k]:+.2f} with the direction to the chaser (-1: it is open away "
            f"from the chaser, beneath the target; +1: towards it)")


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
    share = ""
    fraction = series.get("perimeter_far_side_fraction")   # absent from older recordings
    if fraction is not None and h_worst <= 0.0:
        k_least = k0 + int(np.argmin(fraction[k0:]))
        share = (f"; at the least {100 * float(fraction[k_least]):.0f} % of the perimeter "
                 f"nodes were beyond it (t = {t[k_least]:.2f} s)")
    # the thesis words closure on the tether: the same reading on its perimeter parts
    on_tether = ""
    tether_heights = series.get("tether_perimeter_far_side_min_m")   # absent from older runs
    if tether_heights is not None and not np.isnan(tether_heights[k0:]).all():
        k_tether = k0 + int(np.nanargmin(tether_heights[k0:]))
        on_tether = (f"; on the tether's perimeter segments, as the thesis words it, lowest "
                     f"{float(tether_heights[k_tether]):+.3f} m at t = {t[k_tether]:.2f} s")
    # a failed closure may still end closed: since when the whole perimeter is beyond again
    again = ""
    near = np.nonzero(h_phase <= 0.0)[0]
    if len(near) and near[-1] + 1 < len(h_phase):
        k_again = k0 + int(near[-1]) + 1
        again = (f"; the whole perimeter is beyond it again from t = {t[k_again]:.2f} s to the "
                 f"end")
    # where the reel-in took its tether from, up to the first node on the near side (or the end)
    k_judge = k0 + int(near[0]) if len(near) else len(t) - 1
    closure = Verdict(
        h_worst > 0.0, float(t[k_worst]),
        f"closure phase from t = {t0:.2f} s; lowest perimeter node {h_worst:+.3f} m beyond the "
        f"target's centre plane at t = {t[k_worst]:.2f} s"
        + (" (on the near side: the perimeter came back over the target)" if h_worst <= 0
           else "") + share + on_tether + again + _reel_in_sources(series, k0, k_judge))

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

    # containment: the net surrounds the target from some moment of the closure phase on
    cover = series["enclosure_fraction"]
    judged = ~np.isnan(cover) & closing
    if geometry is None:
        contain = Verdict(None, None, "no target")
    elif not judged.any():
        contain = Verdict(None, None, "no enclosure sample in the closure phase")
    else:
        idx = np.nonzero(judged)[0]
        enclosed = cover[idx] >= ENCLOSED_FRACTION
        if not enclosed.any():
            contain = Verdict(False, None,
                              f"the net never surrounded the target: at most "
                              f"{cover[idx].max():.0%} of directions from its centre meet the "
                              f"net (needs {ENCLOSED_FRACTION:.0%})"
                              + _open_side_note(series, int(idx[-1])))
        else:
            # the last unbroken stretch of enclosed samples; contained if it runs to the end
            first = int(np.argmax(enclosed))
            breaks = np.nonzero(~enclosed)[0]
            last_start = int(breaks[-1]) + 1 if len(breaks) else 0
            if last_start < len(enclosed):
                kc = idx[last_start]
                earlier = ""
                if last_start > first:       # enclosed before, lost it, and closed round it again
                    k_dip = idx[first + int(np.argmin(cover[idx[first:last_start]]))]
                    earlier = (f"; enclosed first at t = {t[idx[first]]:.1f} s, down to "
                               f"{cover[k_dip]:.0%} at t = {t[k_dip]:.1f} s before that")
                contain = Verdict(True, float(t[kc]),
                                  f"enclosed from t = {t[kc]:.1f} s to the end "
                                  f"(t = {t[-1]:.1f} s): {cover[idx[last_start:]].min():.0%} of "
                                  f"directions from the target's centre meet the net at the "
                                  f"least (needs {ENCLOSED_FRACTION:.0%})" + earlier)
            else:
                # not enclosed at the end: the loss it did not recover from
                k_lost = idx[int(np.nonzero(enclosed)[0][-1]) + 1]
                contain = Verdict(False, float(t[k_lost]),
                                  f"enclosed at t = {t[idx[first]]:.1f} s but only "
                                  f"{cover[k_lost]:.0%} of directions meet the net at "
                                  f"t = {t[k_lost]:.1f} s, and {cover[idx[-1]]:.0%} at the "
                                  f"end (needs {ENCLOSED_FRACTION:.0%})"
                                  + _open_side_note(series, int(idx[-1])))
    return CaptureVerdicts(contact, closure, slip, contain)
