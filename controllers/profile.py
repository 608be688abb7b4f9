"""Time-scheduled winch profiles: the open-loop law and the PD law's lead-in both play one."""

from __future__ import annotations

import bisect
from collections.abc import Sequence

from .config import ProfileSegment
from .interface import SpoolLimits, WinchCommand, omega_from_spool_rate

__all__ = ["TIME_TOLERANCE_S", "segment_index", "segment_command"]

TIME_TOLERANCE_S = 1e-9
"""A sample this close before a boundary already belongs to the next segment.

The runner's clock is a sum of periods; after a 120 s run its round-off is
~1e-13 s, far below this, and this is far below any period.
"""


def segment_index(segments: Sequence[ProfileSegment], time_s: float) -> int:
    """Index of the segment active at ``time_s`` (the last one started by then)."""
    starts = [s.start_s for s in segments]
    return max(bisect.bisect_right(starts, time_s + TIME_TOLERANCE_S) - 1, 0)


def segment_command(segment: ProfileSegment, winch_radius_m: float,
                    limits: SpoolLimits) -> tuple[WinchCommand, bool]:
    """The segment's winch command, its velocity clamped to the limits, and whether it was."""
    if segment.mode != "velocity":
        return WinchCommand(segment.mode, 0.0, segment.phase, segment.closing), False
    omega = (segment.rate_rad_s if segment.rate_rad_s is not None
             else omega_from_spool_rate(segment.spool_rate_m_s, winch_radius_m))
    omega, clamped = limits.clamp_rate_rad_s(omega, winch_radius_m)
    return WinchCommand("velocity", omega, segment.phase, segment.closing), clamped
