"""Open-loop law (Section 4.2.2): a winch profile in time; of the measurements it reads only t."""

from __future__ import annotations

from typing import Any

from .config import OpenLoopConfig
from .interface import Measurement, WinchCommand, check_winch_radius
from .profile import segment_command, segment_index

__all__ = ["OpenLoop"]


class OpenLoop:
    """Plays ``config.segments``: free deployment, controlled spool-out, closure, lock."""

    def __init__(self, config: OpenLoopConfig, winch_radius_m: float):
        self._radius_m = check_winch_radius(winch_radius_m)
        self.set_config(config)
        self.reset()

    @property
    def period_s(self) -> float:
        return self._config.period_s

    def set_config(self, config: OpenLoopConfig) -> None:
        if type(config) is not OpenLoopConfig:
            raise TypeError(f"OpenLoop needs an OpenLoopConfig, got {type(config).__name__}")
        self._config = config

    def reset(self) -> None:
        self._index: int | None = None
        self._command: WinchCommand | None = None
        self._clamped = False

    def update(self, m: Measurement) -> WinchCommand:
        self._index = segment_index(self._config.segments, m.time_s)
        self._command, self._clamped = segment_command(
            self._config.segments[self._index], self._radius_m, self._config.limits)
        return self._command

    def state(self) -> dict[str, Any]:
        cmd = self._command
        return {"segment_index": self._index,
                "phase": None if cmd is None else cmd.phase,
                "rate_rad_s": None if cmd is None else cmd.rate_rad_s,
                "clamped": self._clamped}
