"""What a control law sees and what it commands, shared by the runner, ROS nodes and tests.

Sign conventions (fixed by the simulator): winch rate and torque > 0 reel in
(shorten the tether); a tether rate Ldot > 0 pays out. So omega = -Ldot / R with
R = r_w + r_t the winch effective radius (Eq 4.2 up to that sign).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Protocol

from ._schema import ConfigBase, real

__all__ = ["WINCH_MODES", "Measurement", "WinchCommand", "SpoolLimits", "WinchLaw",
           "omega_from_spool_rate", "check_winch_radius"]

WINCH_MODES: tuple[str, ...] = ("free", "locked", "velocity")


@dataclass(frozen=True)
class Measurement:
    """Only what Section 4.2.1 deems measurable at the winch and on the chaser.

    Net node positions and mouth area are deliberately absent: a real chaser
    cannot observe them, so no law may depend on them.
    """

    time_s: float
    tether_length_m: tuple[float, ...]      # deployed length L_t, one per tether
    tether_rate_m_s: tuple[float, ...]      # Ldot_t, > 0 paying out
    winch_angle_rad: float
    winch_rate_rad_s: float                 # > 0 reeling in
    winch_torque_n_m: float                 # > 0 reeling in
    chaser_position_m: tuple[float, float, float]
    chaser_velocity_m_s: tuple[float, float, float]
    chaser_acceleration_m_s2: tuple[float, float, float]


@dataclass(frozen=True)
class WinchCommand:
    """One winch set-point: drum free, locked, or driven at ``rate_rad_s`` (> 0 reels in)."""

    mode: str
    rate_rad_s: float       # 0.0 unless mode == "velocity"
    phase: str              # label of the law's current phase, for logs and plots
    closing: bool           # True during closure; the capture criteria key off it

    def __post_init__(self):
        if self.mode not in WINCH_MODES:
            raise ValueError(f"mode must be one of {WINCH_MODES}, got {self.mode!r}")
        if not math.isfinite(self.rate_rad_s):
            raise ValueError(f"rate_rad_s must be finite, got {self.rate_rad_s}")
        if self.mode != "velocity" and self.rate_rad_s != 0.0:
            raise ValueError(f"rate_rad_s must be 0 in mode {self.mode!r}")


@dataclass(frozen=True)
class SpoolLimits(ConfigBase):
    """Practical tether speed limits (Lanzani, via Section 4.2.2): 5 m/s out, 2 m/s in."""

    max_spool_out_m_s: float = 5.0
    max_spool_in_m_s: float = 2.0

    def __post_init__(self):
        real(self, "max_spool_out_m_s", gt=0.0)
        real(self, "max_spool_in_m_s", gt=0.0)

    def beyond(self, spool_rate_m_s: float) -> str | None:
        """Why a tether rate (> 0 pays out) is outside the limits, or None if it is not."""
        if spool_rate_m_s > self.max_spool_out_m_s:
            return (f"pays out {spool_rate_m_s:g} m/s, beyond limits.max_spool_out_m_s "
                    f"({self.max_spool_out_m_s:g} m/s), to which the law would clamp it")
        if -spool_rate_m_s > self.max_spool_in_m_s:
            return (f"reels in {-spool_rate_m_s:g} m/s, beyond limits.max_spool_in_m_s "
                    f"({self.max_spool_in_m_s:g} m/s), to which the law would clamp it")
        return None

    def clamp_rate_rad_s(self, omega_rad_s: float, winch_radius_m: float) -> tuple[float, bool]:
        """``omega`` clamped into [-max_out/R, +max_in/R], and whether it had to be."""
        low = -self.max_spool_out_m_s / winch_radius_m
        high = self.max_spool_in_m_s / winch_radius_m
        clamped = min(max(omega_rad_s, low), high)
        return clamped, clamped != omega_rad_s


def omega_from_spool_rate(spool_rate_m_s: float, winch_radius_m: float) -> float:
    """Winch rate (> 0 reels in) that spools the tether at ``spool_rate_m_s`` (> 0 pays out)."""
    return -spool_rate_m_s / winch_radius_m


def check_winch_radius(winch_radius_m: float) -> float:
    if isinstance(winch_radius_m, bool) or not (math.isfinite(winch_radius_m)
                                                and winch_radius_m > 0.0):
        raise ValueError(f"winch_radius_m must be a finite number > 0, got {winch_radius_m!r}")
    return float(winch_radius_m)


class WinchLaw(Protocol):
    """What the runner and the ROS nodes drive: one ``update`` every ``period_s``."""

    @property
    def period_s(self) -> float: ...

    def update(self, m: Measurement) -> WinchCommand: ...

    def reset(self) -> None: ...

    def set_config(self, config: Any) -> None: ...

    def state(self) -> dict[str, Any]: ...
