"""PD tension law with gain scheduling (Section 4.3.2).

Each stage latches the first time its condition holds, because what it reacts to
(the chaser pulled toward the target, the tether reeled in past a length) is an
event of the capture, not a state to track back and forth. The gains are the
PD gains overridden by every fired stage in list order, so a later stage wins
whether or not the earlier ones have fired.

Conditions are armed only while the PD law runs: during deployment the tether
is short (it starts on the drum), which would fire the tether-length rules at
t = 0. The chaser-drop reference is still the chaser z at the law's first call.
"""

from __future__ import annotations

import math
from typing import Any

from .config import GainScheduledConfig, GainStage
from .interface import Measurement
from .pd_tension import Gains, PDTension

__all__ = ["GainScheduled"]


class GainScheduled(PDTension):
    _config_type = GainScheduledConfig

    def set_config(self, config: GainScheduledConfig) -> None:
        """Swap gains and schedule; fired stages stay fired, matched by position."""
        super().set_config(config)
        if hasattr(self, "_fired"):
            n = len(config.schedule)
            self._fired = (self._fired + [False] * n)[:n]

    def reset(self) -> None:
        super().reset()
        self._fired = [False] * len(self._config.schedule)
        self._z_ref_m: float | None = None

    def _select_gains(self, m: Measurement, pd_active: bool) -> Gains:
        if self._z_ref_m is None:
            self._z_ref_m = m.chaser_position_m[2]
        cfg = self._config
        kp, kd, t_ref = cfg.kp_rad_s_per_n, cfg.kd_rad_per_n, cfg.t_ref_n
        for i, stage in enumerate(cfg.schedule):
            if pd_active and not self._fired[i]:
                self._fired[i] = self._holds(stage, m)
            if self._fired[i]:
                kp = kp if stage.kp_rad_s_per_n is None else stage.kp_rad_s_per_n
                kd = kd if stage.kd_rad_per_n is None else stage.kd_rad_per_n
                t_ref = t_ref if stage.t_ref_n is None else stage.t_ref_n
        return Gains(kp, kd, t_ref)

    def _holds(self, stage: GainStage, m: Measurement) -> bool:
        if stage.chaser_drop_m is not None:
            return self._z_ref_m - m.chaser_position_m[2] >= stage.chaser_drop_m
        return max(m.tether_length_m, default=math.inf) < stage.tether_length_below_m

    def state(self) -> dict[str, Any]:
        fired = [i for i, f in enumerate(self._fired) if f]
        return {**super().state(), "stages_fired": fired,
                "stage": fired[-1] if fired else None, "chaser_z_ref_m": self._z_ref_m}
