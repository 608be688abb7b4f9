"""Winch control laws of thesis Chapter 4, free of ROS and of the simulator.

Every law maps a `Measurement` (only what a real chaser could sense) to a
`WinchCommand` once per ``period_s``, so the headless runner, the ROS nodes and
the tests drive them alike.
"""

from __future__ import annotations

from .config import (LAWS, ControlConfig, ControllerConfigError, GainScheduledConfig, GainStage,
                     OpenLoopConfig, PDConfig, ProfileSegment, StationKeepingConfig,
                     control_config_from_dict)
from .free import FreeWinch
from .gain_scheduled import GainScheduled
from .interface import (WINCH_MODES, Measurement, SpoolLimits, WinchCommand, WinchLaw,
                        omega_from_spool_rate)
from .open_loop import OpenLoop
from .pd_tension import PDTension
from .station_keeping import StationKeeping

__all__ = [
    "LAWS", "WINCH_MODES", "Measurement", "WinchCommand", "SpoolLimits", "WinchLaw",
    "omega_from_spool_rate", "ControllerConfigError", "ProfileSegment", "OpenLoopConfig",
    "PDConfig", "GainStage", "GainScheduledConfig", "StationKeepingConfig", "ControlConfig",
    "control_config_from_dict", "OpenLoop", "PDTension", "GainScheduled", "StationKeeping",
    "FreeWinch", "make_law", "make_station_keeping",
]

_LAW_CLASSES = {"open_loop": OpenLoop, "pd": PDTension, "gain_scheduled": GainScheduled}


def make_law(control_config: ControlConfig, winch_radius_m: float) -> WinchLaw:
    """The law object that ``control_config.law`` names, set up with its config."""
    if control_config.law == "free":
        return FreeWinch()
    return _LAW_CLASSES[control_config.law](control_config.law_config, winch_radius_m)


def make_station_keeping(
        config: ControlConfig | StationKeepingConfig | None) -> StationKeeping | None:
    """A `StationKeeping` if the config asks for one, else None."""
    if isinstance(config, ControlConfig):
        config = config.station_keeping
    return None if config is None else StationKeeping(config)
