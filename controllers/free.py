"""No law: the drum turns freely all run (the thesis' free-tether reference, Fig 4.3)."""

from __future__ import annotations

from typing import Any

from .interface import Measurement, WinchCommand

__all__ = ["FreeWinch"]


class FreeWinch:
    """Always commands a free drum; has the law interface so runners need no special case."""

    _COMMAND = WinchCommand("free", 0.0, "free", False)

    def __init__(self, period_s: float = 0.1):
        if not period_s > 0.0:
            raise ValueError(f"period_s must be > 0, got {period_s}")
        self._period_s = float(period_s)

    @property
    def period_s(self) -> float:
        return self._period_s

    def update(self, m: Measurement) -> WinchCommand:
        return self._COMMAND

    def reset(self) -> None:
        pass

    def set_config(self, config: None = None) -> None:
        if config is not None:
            raise TypeError(f"FreeWinch takes no config, got {type(config).__name__}")

    def state(self) -> dict[str, Any]:
        return {"phase": "free"}
