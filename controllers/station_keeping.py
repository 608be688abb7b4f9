"""Emulated station keeping (Section 4.3.2): hold the chaser once the tethers pull it in.

The thesis fixes the chaser in space once its z has dropped 0.25 m, standing in for
thruster control. Holding it stops the drop itself, so the decision latches.
"""

from __future__ import annotations

from typing import Any

from .config import StationKeepingConfig
from .interface import Measurement
from .profile import TIME_TOLERANCE_S

__all__ = ["StationKeeping"]


class StationKeeping:
    """``update`` is True while the chaser must be held: from the trigger until ``release_s``."""

    def __init__(self, config: StationKeepingConfig):
        self.set_config(config)
        self.reset()

    @property
    def period_s(self) -> float:
        return self._config.period_s

    @property
    def config(self) -> StationKeepingConfig:
        return self._config

    def set_config(self, config: StationKeepingConfig) -> None:
        if type(config) is not StationKeepingConfig:
            raise TypeError(f"StationKeeping needs a StationKeepingConfig, "
                            f"got {type(config).__name__}")
        self._config = config

    def reset(self) -> None:
        self._z_ref_m: float | None = None
        self._triggered_at_s: float | None = None
        self._hold = False

    def update(self, m: Measurement) -> bool:
        z = m.chaser_position_m[2]
        if self._z_ref_m is None:
            self._z_ref_m = z
        cfg = self._config
        if cfg.release_s is not None and m.time_s + TIME_TOLERANCE_S >= cfg.release_s:
            self._hold = False
            return False
        if self._triggered_at_s is None and self._z_ref_m - z >= cfg.trigger_drop_m:
            self._triggered_at_s = m.time_s
        self._hold = self._triggered_at_s is not None
        return self._hold

    def state(self) -> dict[str, Any]:
        return {"hold": self._hold, "triggered_at_s": self._triggered_at_s,
                "chaser_z_ref_m": self._z_ref_m}
