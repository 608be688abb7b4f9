"""Controller configs: frozen dataclasses read strictly from plain dicts; defaults are the thesis'.

Layout of the ``control`` section (every key optional except where noted)::

    law: open_loop | pd | gain_scheduled | free      # default free (no law)
    open_loop: {period_s, limits: {max_spool_out_m_s, max_spool_in_m_s}, segments: [...]}
    pd: {period_s, limits, t_ref_n, kp_rad_s_per_n, kd_rad_per_n, lead_in: [...],
         pd_start_s, tethers_on_drum}
    gain_scheduled: {<pd keys>, schedule: [...]}
    station_keeping: {period_s, trigger_drop_m, release_s}   # absent/null: none

Only the chosen law's section may appear. A segment is
``{start_s, mode, spool_rate_m_s | rate_rad_s, phase, closing}``; a schedule stage is
``{chaser_drop_m | tether_length_below_m, kp_rad_s_per_n, kd_rad_per_n, t_ref_n}``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from ._schema import (ConfigBase, ControllerConfigError, boolean, instances, integer, join,
                      list_of, mapping, real, string)
from .interface import WINCH_MODES, SpoolLimits

__all__ = ["LAWS", "ControllerConfigError", "ProfileSegment", "OpenLoopConfig", "PDConfig",
           "GainStage", "GainScheduledConfig", "StationKeepingConfig", "ControlConfig",
           "control_config_from_dict"]


@dataclass(frozen=True)
class ProfileSegment(ConfigBase):
    """One piece of a time-scheduled winch profile, active from ``start_s`` to the next one.

    A velocity segment gives either the tether rate ``spool_rate_m_s`` (> 0 pays out,
    as the thesis states its profile) or the winch rate ``rate_rad_s`` (> 0 reels in,
    as the thesis states its 20 rad/s lead-in); never both.
    """

    start_s: float
    mode: str
    spool_rate_m_s: float | None = None
    rate_rad_s: float | None = None
    phase: str | None = None          # None: the mode's name
    closing: bool = False

    def __post_init__(self):
        real(self, "start_s", ge=0.0)
        string(self, "mode", WINCH_MODES)
        real(self, "spool_rate_m_s", optional=True)
        real(self, "rate_rad_s", optional=True)
        given = [k for k in ("spool_rate_m_s", "rate_rad_s") if getattr(self, k) is not None]
        if self.mode == "velocity" and len(given) != 1:
            raise ControllerConfigError(
                "spool_rate_m_s" if given else "mode",
                "a velocity segment needs exactly one of spool_rate_m_s, rate_rad_s"
                + ("; got both" if given else "; got neither"))
        if self.mode != "velocity" and given:
            raise ControllerConfigError(given[0], f"not allowed in mode {self.mode!r}")
        if self.phase is None:
            object.__setattr__(self, "phase", self.mode)
        string(self, "phase")
        boolean(self, "closing")


def _check_profile(obj: Any, name: str, *, allow_empty: bool = False) -> None:
    """Segments cover the run from t = 0 with strictly increasing start times."""
    instances(obj, name, ProfileSegment)
    segments = getattr(obj, name)
    if not segments:
        if allow_empty:
            return
        raise ControllerConfigError(name, "needs at least one segment (the first at start_s 0)")
    if segments[0].start_s != 0.0:
        raise ControllerConfigError(
            f"{name}[0].start_s", f"the first segment must start at 0, got {segments[0].start_s}")
    for i in range(1, len(segments)):
        if not segments[i].start_s > segments[i - 1].start_s:
            raise ControllerConfigError(
                f"{name}[{i}].start_s",
                f"must be greater than {name}[{i - 1}].start_s ({segments[i - 1].start_s}), "
                f"got {segments[i].start_s}")
    for i, segment in enumerate(segments):
        # the law would clamp it at every tick: a profile that asks for it is a mistake
        beyond = (None if segment.spool_rate_m_s is None
                  else obj.limits.beyond(segment.spool_rate_m_s))
        if beyond is not None:
            raise ControllerConfigError(f"{name}[{i}].spool_rate_m_s", beyond)


def _check_period_and_limits(obj: Any) -> None:
    real(obj, "period_s", gt=0.0)
    if not isinstance(obj.limits, SpoolLimits):
        raise ControllerConfigError("limits", f"expected SpoolLimits, got {obj.limits!r}")


_LIMITS_PARSER = {"limits": SpoolLimits.from_dict}

_FREE_DEPLOYMENT = ProfileSegment(0.0, "free", phase="free_deployment")
_SPOOL_OUT = (ProfileSegment(15.0, "velocity", spool_rate_m_s=2.5, phase="spool_out"),
              ProfileSegment(18.0, "velocity", spool_rate_m_s=1.0, phase="spool_out"))


@dataclass(frozen=True)
class OpenLoopConfig(ConfigBase):
    """Fig 4.4: free until 15 s, spool out 2.5 then 1 m/s, close from 24 s, lock at 57 s.

    The thesis gives no number for the closure rate; -1.5 m/s (reel in) is our
    assumption, inside the 2 m/s retrieval limit and below the 3 m/s at which the
    thesis saw slip-off (Section 4.4).
    """

    period_s: float = 0.1
    limits: SpoolLimits = SpoolLimits()
    segments: tuple[ProfileSegment, ...] = (
        _FREE_DEPLOYMENT, *_SPOOL_OUT,
        ProfileSegment(24.0, "velocity", spool_rate_m_s=-1.5, phase="closure", closing=True),
        ProfileSegment(57.0, "locked", phase="locked", closing=True),
    )

    _NESTED = {**_LIMITS_PARSER, "segments": list_of(ProfileSegment)}

    def __post_init__(self):
        _check_period_and_limits(self)
        _check_profile(self, "segments")


@dataclass(frozen=True)
class PDConfig(ConfigBase):
    """Section 4.3.1: a timed lead-in, then PD tension control (Eqs 4.3-4.4, Table 4.2) from 34 s.

    ``tethers_on_drum`` is the 2 of Eq 4.3: the winch torque is shared by the tethers,
    so the tension of one is tau_w / (tethers_on_drum * R).
    """

    period_s: float = 0.1
    limits: SpoolLimits = SpoolLimits()
    t_ref_n: float = 20.0
    kp_rad_s_per_n: float = -2.0
    kd_rad_per_n: float = 0.02
    lead_in: tuple[ProfileSegment, ...] = (
        _FREE_DEPLOYMENT, *_SPOOL_OUT,
        ProfileSegment(24.0, "velocity", rate_rad_s=20.0, phase="closure_lead_in", closing=True),
    )
    pd_start_s: float = 34.0
    tethers_on_drum: int = 2

    _NESTED = {**_LIMITS_PARSER, "lead_in": list_of(ProfileSegment)}

    def __post_init__(self):
        _check_period_and_limits(self)
        real(self, "t_ref_n", ge=0.0)
        real(self, "kp_rad_s_per_n")
        real(self, "kd_rad_per_n")
        real(self, "pd_start_s", ge=0.0)
        integer(self, "tethers_on_drum", ge=1)
        _check_profile(self, "lead_in", allow_empty=self.pd_start_s == 0.0)
        for i, segment in enumerate(self.lead_in):
            if not segment.start_s < self.pd_start_s:
                raise ControllerConfigError(
                    f"lead_in[{i}].start_s",
                    f"must be < pd_start_s ({self.pd_start_s}), got {segment.start_s}")


_GAINS = ("kp_rad_s_per_n", "kd_rad_per_n", "t_ref_n")
_CONDITIONS = ("chaser_drop_m", "tether_length_below_m")


@dataclass(frozen=True)
class GainStage(ConfigBase):
    """One rule of Section 4.3.2: once its condition holds, its gains replace the earlier ones.

    ``chaser_drop_m``: the chaser z has dropped by at least this much since the
    law's first call. ``tether_length_below_m``: the longest tether is shorter than
    this. A gain left None keeps the value it had.
    """

    chaser_drop_m: float | None = None
    tether_length_below_m: float | None = None
    kp_rad_s_per_n: float | None = None
    kd_rad_per_n: float | None = None
    t_ref_n: float | None = None

    def __post_init__(self):
        for name in _CONDITIONS:
            real(self, name, gt=0.0, optional=True)
        given = [k for k in _CONDITIONS if getattr(self, k) is not None]
        if len(given) != 1:
            raise ControllerConfigError(
                given[-1] if given else _CONDITIONS[0],
                f"exactly one of {', '.join(_CONDITIONS)} is needed, got {len(given)}")
        real(self, "kp_rad_s_per_n", optional=True)
        real(self, "kd_rad_per_n", optional=True)
        real(self, "t_ref_n", ge=0.0, optional=True)
        if all(getattr(self, k) is None for k in _GAINS):
            raise ControllerConfigError(_GAINS[0],
                                        f"a stage must set at least one of {', '.join(_GAINS)}")


@dataclass(frozen=True)
class GainScheduledConfig(PDConfig):
    """PD tension control with the three gain switches of Section 4.3.2."""

    schedule: tuple[GainStage, ...] = (
        GainStage(chaser_drop_m=0.25, kp_rad_s_per_n=-1.0, kd_rad_per_n=0.02),
        GainStage(tether_length_below_m=36.0, kp_rad_s_per_n=-0.5, kd_rad_per_n=0.01),
        GainStage(tether_length_below_m=33.0, t_ref_n=5.0),
    )

    _NESTED = {**PDConfig._NESTED, "schedule": list_of(GainStage)}

    def __post_init__(self):
        super().__post_init__()
        instances(self, "schedule", GainStage)


@dataclass(frozen=True)
class StationKeepingConfig(ConfigBase):
    """Section 4.3.2: hold the chaser once it dropped ``trigger_drop_m`` (emulated thrusters)."""

    period_s: float = 0.1
    trigger_drop_m: float = 0.25
    release_s: float | None = None     # None: hold until the end of the run

    def __post_init__(self):
        real(self, "period_s", gt=0.0)
        real(self, "trigger_drop_m", gt=0.0)
        real(self, "release_s", ge=0.0, optional=True)


_LAW_CONFIGS: dict[str, type] = {"open_loop": OpenLoopConfig, "pd": PDConfig,
                                 "gain_scheduled": GainScheduledConfig}
LAWS: tuple[str, ...] = ("free", *_LAW_CONFIGS)


@dataclass(frozen=True)
class ControlConfig:
    """The chosen law ("free": none, drum free all run), its config, optional station keeping."""

    law: str = "free"
    law_config: Any = None             # None: the law's defaults (always None for "free")
    station_keeping: StationKeepingConfig | None = None

    def __post_init__(self):
        string(self, "law", LAWS)
        expected = _LAW_CONFIGS.get(self.law)
        if expected is not None and self.law_config is None:
            object.__setattr__(self, "law_config", expected())
        if type(self.law_config) is not (expected or type(None)):
            wanted = expected.__name__ if expected else "None"
            raise ControllerConfigError(
                "law_config",
                f"law {self.law!r} needs {wanted}, got {type(self.law_config).__name__}")
        if not isinstance(self.station_keeping, (StationKeepingConfig, type(None))):
            raise ControllerConfigError("station_keeping", "expected StationKeepingConfig or None")

    @classmethod
    def from_dict(cls, d: Mapping | None, path: str = "control") -> ControlConfig:
        d = mapping(d, path)
        allowed = ("law", *_LAW_CONFIGS, "station_keeping")
        for key in d:
            if key not in allowed:
                raise ControllerConfigError(join(path, str(key)),
                                            f"unknown key (expected one of: {', '.join(allowed)})")
        law = d.get("law", "free")
        if not isinstance(law, str) or law not in LAWS:
            raise ControllerConfigError(
                join(path, "law"), f"unknown law {law!r} (expected one of: {', '.join(LAWS)})")
        for section in _LAW_CONFIGS:
            if section in d and section != law:
                raise ControllerConfigError(join(path, section),
                                            f"section given but law is {law!r}")
        law_config = (_LAW_CONFIGS[law].from_dict(d.get(law), join(path, law))
                      if law in _LAW_CONFIGS else None)
        station = d.get("station_keeping")
        if station is not None:
            station = StationKeepingConfig.from_dict(station, join(path, "station_keeping"))
        return cls(law, law_config, station)

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"law": self.law}
        if self.law_config is not None:
            out[self.law] = self.law_config.to_dict()
        if self.station_keeping is not None:
            out["station_keeping"] = self.station_keeping.to_dict()
        return out


def control_config_from_dict(d: Mapping | None, path: str = "control") -> ControlConfig:
    """The ``control`` section of a scenario, validated (see the module docstring)."""
    return ControlConfig.from_dict(d, path)
