"""PD tension law (Section 4.3.1): a timed lead-in, then winch rate from the estimated tension.

The tether tension cannot be measured, so it is estimated from the winch torque
(Eq 4.3): T = tau_w / (n R), the torque being shared by the n tethers on the drum.
The law (Eq 4.4) is omega = Kp (T - T_ref) + Kd (T - T_prev) / dt with dt the call
period: the thesis calls it every 0.1 s, not every physics step, to keep the
difference quotient out of the measurement noise.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from .config import PDConfig
from .interface import Measurement, WinchCommand, check_winch_radius
from .profile import TIME_TOLERANCE_S, segment_command, segment_index

__all__ = ["Gains", "PDTension"]


@dataclass(frozen=True)
class Gains:
    kp_rad_s_per_n: float
    kd_rad_per_n: float
    t_ref_n: float


class PDTension:
    """Lead-in profile until ``pd_start_s``, then Eq 4.4 clamped to the spool limits."""

    _config_type: type = PDConfig

    def __init__(self, config: PDConfig, winch_radius_m: float):
        self._radius_m = check_winch_radius(winch_radius_m)
        self.set_config(config)
        self.reset()

    @property
    def period_s(self) -> float:
        return self._config.period_s

    def set_config(self, config: PDConfig) -> None:
        """Swap gains and profile; the tension history is kept, so dT stays continuous."""
        if type(config) is not self._config_type:
            raise TypeError(f"{type(self).__name__} needs a {self._config_type.__name__}, "
                            f"got {type(config).__name__}")
        self._config = config

    def reset(self) -> None:
        self._tension_n: float | None = None
        self._d_tension_n = 0.0
        self._gains: Gains | None = None
        self._raw_rate_rad_s: float | None = None
        self._command: WinchCommand | None = None
        self._clamped = False

    def tension_n(self, m: Measurement) -> float:
        """Eq 4.3: tension in one tether, from the torque the tethers put on the drum."""
        return m.winch_torque_n_m / (self._config.tethers_on_drum * self._radius_m)

    def update(self, m: Measurement) -> WinchCommand:
        cfg = self._config
        tension = self.tension_n(m)
        # T_prev follows every call, lead-in included, so PD starts without a dT kick
        self._d_tension_n = 0.0 if self._tension_n is None else tension - self._tension_n
        self._tension_n = tension
        pd_active = m.time_s + TIME_TOLERANCE_S >= cfg.pd_start_s
        self._gains = self._select_gains(m, pd_active)
        if not pd_active:
            self._raw_rate_rad_s = None
            segment = cfg.lead_in[segment_index(cfg.lead_in, m.time_s)]
            self._command, self._clamped = segment_command(segment, self._radius_m, cfg.limits)
            return self._command
        g = self._gains
        self._raw_rate_rad_s = (g.kp_rad_s_per_n * (tension - g.t_ref_n)
                                + g.kd_rad_per_n * self._d_tension_n / cfg.period_s)
        rate, self._clamped = cfg.limits.clamp_rate_rad_s(self._raw_rate_rad_s, self._radius_m)
        self._command = WinchCommand("velocity", rate, "pd", True)
        return self._command

    def _select_gains(self, m: Measurement, pd_active: bool) -> Gains:
        """The gains for this call; the schedule of the subclass hooks in here."""
        cfg = self._config
        return Gains(cfg.kp_rad_s_per_n, cfg.kd_rad_per_n, cfg.t_ref_n)

    def state(self) -> dict[str, Any]:
        cmd, g = self._command, self._gains
        return {
            "phase": None if cmd is None else cmd.phase,
            "tension_n": self._tension_n,
            "d_tension_n": self._d_tension_n,
            "kp_rad_s_per_n": None if g is None else g.kp_rad_s_per_n,
            "kd_rad_per_n": None if g is None else g.kd_rad_per_n,
            "t_ref_n": None if g is None else g.t_ref_n,
            "raw_rate_rad_s": self._raw_rate_rad_s,
            "rate_rad_s": None if cmd is None else cmd.rate_rad_s,
            "clamped": self._clamped,
        }
