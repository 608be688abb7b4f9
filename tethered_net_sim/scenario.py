"""Scenario parameters: YAML in, validated frozen dataclasses out.

Validation happens once, here, at the edge; everything downstream trusts a
`Scenario`. The dataclasses also validate themselves in ``__post_init__`` so a
scenario built directly in Python is held to the same rules as one read from
YAML. Defaults are the thesis values (Tables 3.1/3.2, and 4.1 / section 4.1.3 for the
capture scenarios' target), so every section and key of a scenario file is optional.

Two sections are optional as a whole: ``target`` (absent or null: no target debris) and
``control`` (absent or null: no control law; the winch follows ``winch.mode``). The ``control``
mapping is validated by `controllers.config.control_config_from_dict`, which owns its layout.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import re
import types
import typing
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar, Literal

import yaml

if TYPE_CHECKING:  # imported lazily at run time: controllers is a separate package
    from controllers.config import ControlConfig

__all__ = [
    "CONFIGURATIONS",
    "WINCH_MODES",
    "SCENARIO_DIR",
    "TARGET_DIR",
    "DEPLOYMENT_SCENARIOS",
    "CAPTURE_SCENARIOS",
    "ScenarioError",
    "NetParams",
    "CornerMassParams",
    "TetherParams",
    "ChaserParams",
    "WinchParams",
    "InitialConditions",
    "SimulationParams",
    "MetricsParams",
    "TargetParams",
    "ContactParams",
    "Scenario",
    "available_scenarios",
    "available_targets",
    "load_scenario",
    "parse_override",
    "scenario_from_dict",
    "scenario_to_dict",
]

Configuration = Literal["none", "center", "single", "double"]
WinchMode = Literal["free", "locked", "velocity"]
PayoutVelocity = Literal["tether", "chaser"]
TensionActiveSet = Literal["remove_only", "remove_and_add"]
GeometricStiffness = Literal["implicit", "explicit"]
SubstepRule = Literal["fixed", "tension"]
TetherLayoutName = Literal["threaded", "folded", "partial"]
CONFIGURATIONS: tuple[str, ...] = typing.get_args(Configuration)
WINCH_MODES: tuple[str, ...] = typing.get_args(WinchMode)

SCENARIO_DIR = Path(__file__).resolve().parent / "scenarios"
"""Packaged scenario files, looked up by name in `load_scenario`."""

TARGET_DIR = Path(__file__).resolve().parent / "targets"
"""Packaged target URDFs: a bare ``target.urdf`` name ``x`` means ``TARGET_DIR / "x.urdf"``."""

DEPLOYMENT_SCENARIOS: tuple[str, ...] = ("none", "center", "single", "double")
"""Packaged deployment scenarios (thesis Chapter 3), one per configuration."""

CAPTURE_SCENARIOS: tuple[str, ...] = (
    "free", "open_loop", "pd", "gain_scheduled", "gain_scheduled_station_keeping",
)
"""Packaged capture scenarios (thesis Chapter 4): double tether, target, a control law each."""

_DIVISIBILITY_RTOL = 1e-9
_MIN_NODES_PER_SIDE = 3


class ScenarioError(ValueError):
    """A scenario that cannot be used, with the offending key path and why.

    The message reads ``[source: ]key.path: reason`` so the user can go
    straight to the line to fix.
    """

    def __init__(self, reason: str, key_path: str | None = None, source: str | None = None):
        self.reason = reason
        self.key_path = key_path
        self.source = source
        parts = [p for p in (source, key_path) if p]
        super().__init__(": ".join([*parts, reason]))

    def with_source(self, source: str) -> ScenarioError:
        """Same error, attributed to a file (or other source) if not yet."""
        if self.source is not None:
            return self
        return ScenarioError(self.reason, self.key_path, source)


# --------------------------------------------------------------------------
# Field rules. Each parameter carries its numeric bounds in dataclass metadata
# so the rule sits next to the default it constrains.


def _param(default: Any, *, gt: float | None = None, ge: float | None = None,
           lt: float | None = None, le: float | None = None) -> Any:
    bounds = {k: v for k, v in (("gt", gt), ("ge", ge), ("lt", lt), ("le", le)) if v is not None}
    return field(default=default, metadata={"bounds": bounds})


def _positive(default: float) -> Any:
    return _param(default, gt=0.0)


def _non_negative(default: float) -> Any:
    return _param(default, ge=0.0)


def _describe(value: object) -> str:
    """`str 'abc'`, `bool True`, `null` -- type and value, for error messages."""
    if value is None:
        return "null"
    text = repr(value)
    if len(text) > 60:
        text = text[:57] + "..."
    return f"{type(value).__name__} {text}"


def _fmt(x: float) -> str:
    return repr(x) if isinstance(x, float) else str(x)


MAX_INTEGER = 2**31 - 1
"""The largest count a scenario may give (more than any count here needs; it must fit the
kernels' C ints and floats)."""


def _coerce(value: object, kind: Any, path: str) -> object:
    """Check `value` against the annotated field type, return it normalised.

    Ints are accepted for floats; bools are never numbers; floats are never
    accepted for int fields (a step count of 4.0 is almost certainly a typo for
    something else, and silently truncating 4.5 would be worse).
    """
    if (typing.get_origin(kind) in (typing.Union, types.UnionType)
            and type(None) in typing.get_args(kind)):
        if value is None:       # an optional number: null leaves it to the code's rule
            return None
        (kind,) = [k for k in typing.get_args(kind) if k is not type(None)]
    if kind is float:
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise ScenarioError(f"expected a number, got {_describe(value)}", path)
        try:
            number = float(value)
        except OverflowError:
            raise ScenarioError(f"must be finite, got {_describe(value)}", path) from None
        if not math.isfinite(number):
            raise ScenarioError(f"must be finite, got {number!r}", path)
        return number
    if kind is int:
        if isinstance(value, bool) or not isinstance(value, numbers.Integral):
            raise ScenarioError(f"expected an integer, got {_describe(value)}", path)
        if abs(value) > MAX_INTEGER:
            raise ScenarioError(f"must be <= {MAX_INTEGER}, got {_describe(value)}", path)
        return int(value)
    if typing.get_origin(kind) is tuple:
        items = typing.get_args(kind)
        if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, (list, tuple)):
            raise ScenarioError(f"expected a list of {len(items)} numbers, got {_describe(value)}", path)
        if len(value) != len(items):
            raise ScenarioError(f"expected a list of {len(items)} numbers, got {len(value)}: "
                                f"{_describe(list(value))}", path)
        return tuple(_coerce(v, k, f"{path}[{i}]") for i, (v, k) in enumerate(zip(value, items)))
    if kind is str:
        if not isinstance(value, str):
            raise ScenarioError(f"expected a string, got {_describe(value)}", path)
        return value
    if typing.get_origin(kind) is Literal:
        choices = typing.get_args(kind)
        if not isinstance(value, str) or value not in choices:
            what = path.rsplit(".", 1)[-1] if path else "value"
            shown = repr(value) if isinstance(value, str) else _describe(value)
            raise ScenarioError(f"unknown {what} {shown} (choose from {', '.join(choices)})", path)
        return value
    raise TypeError(f"unsupported field type {kind!r} for {path}")  # programming error


def _check_bounds(value: float, bounds: Mapping[str, float], path: str) -> None:
    checks = {
        "gt": (lambda v, b: v > b, ">"),
        "ge": (lambda v, b: v >= b, ">="),
        "lt": (lambda v, b: v < b, "<"),
        "le": (lambda v, b: v <= b, "<="),
    }
    for key, bound in bounds.items():
        ok, symbol = checks[key]
        if not ok(value, bound):
            raise ScenarioError(f"must be {symbol} {bound:g}, got {_fmt(value)}", path)


class _Validated:
    """Mixin: type-check, normalise and bound-check every field on creation."""

    SECTION: ClassVar[str] = ""

    def __post_init__(self) -> None:
        hints = typing.get_type_hints(type(self))
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            path = f"{self.SECTION}.{f.name}" if self.SECTION else f.name
            value = _coerce(getattr(self, f.name), hints[f.name], path)
            object.__setattr__(self, f.name, value)
            bounds = f.metadata.get("bounds")
            if bounds and value is not None:
                _check_bounds(value, bounds, path)  # type: ignore[arg-type]
        self._check_consistency()

    def _check_consistency(self) -> None:
        """Rules that relate several fields of one section."""

    def _path(self, key: str) -> str:
        return f"{self.SECTION}.{key}"


# --------------------------------------------------------------------------
# Sections


@dataclass(frozen=True)
class NetParams(_Validated):
    """Square net of threads (thesis Table 3.1)."""

    SECTION: ClassVar[str] = "net"

    side_length_m: float = _positive(22.0)
    mesh_length_m: float = _positive(1.0)
    thread_radius_m: float = _positive(0.0005)
    youngs_modulus_pa: float = _positive(70.0e9)
    density_kg_m3: float = _positive(1390.0)
    damping_ratio: float = _non_negative(0.1)

    def _check_consistency(self) -> None:
        ratio = self.side_length_m / self.mesh_length_m
        meshes = round(ratio)
        if meshes < 1 or abs(ratio - meshes) > _DIVISIBILITY_RTOL * ratio:
            raise ScenarioError(
                f"{self.side_length_m!r} m is not divisible by {self.mesh_length_m!r} m "
                "(side/mesh must be an integer)",
                self._path("mesh_length_m"),
            )
        if meshes + 1 < _MIN_NODES_PER_SIDE:
            raise ScenarioError(
                f"{self.side_length_m!r} m / {self.mesh_length_m!r} m gives {meshes + 1} nodes "
                f"per side, need at least {_MIN_NODES_PER_SIDE}",
                self._path("mesh_length_m"),
            )

    @property
    def nodes_per_side(self) -> int:
        """N: nodes along one side; the net has N*N nodes."""
        return round(self.side_length_m / self.mesh_length_m) + 1

    @property
    def thread_area_m2(self) -> float:
        """Thread cross-section, for axial stiffness E*A and mass rho*A*l."""
        return math.pi * self.thread_radius_m**2


@dataclass(frozen=True)
class CornerMassParams(_Validated):
    """Bullets at the four net corners, each on a short thread (Table 3.1)."""

    SECTION: ClassVar[str] = "corner_masses"

    mass_kg: float = _positive(0.75)
    thread_length_m: float = _positive(1.414)
    thread_radius_m: float = _positive(0.0007)

    @property
    def thread_area_m2(self) -> float:
        """Corner-thread cross-section (same material as the net threads)."""
        return math.pi * self.thread_radius_m**2


@dataclass(frozen=True)
class TetherParams(_Validated):
    """Tether(s) between winch and net, discretised in sections (Table 3.1)."""

    SECTION: ClassVar[str] = "tether"

    radius_m: float = _positive(0.002)
    youngs_modulus_pa: float = _positive(70.0e9)
    density_kg_m3: float = _positive(1390.0)
    damping_ratio: float = _non_negative(0.1)
    section_length_m: float = _positive(0.1)
    perimeter_ring_count: int = _param(16, ge=2)
    # folded: the deployed route's length is stowed with the net, slack like its threads;
    # threaded: laid unstretched along the stowed route, so opening the net draws tether from
    # the winch through the rings; partial: between the two, with `partial_fold_fraction` of
    # the extra length the deployed route needs stowed with the net (docs/deployment.md)
    initial_layout: TetherLayoutName = "folded"
    partial_fold_fraction: float = _param(0.5, ge=0.0, le=1.0)

    def _check_consistency(self) -> None:
        if self.perimeter_ring_count % 2:
            raise ScenarioError(
                "must be even (the double configuration splits the rings in two halves), "
                f"got {self.perimeter_ring_count}",
                self._path("perimeter_ring_count"),
            )

    @property
    def fold_fraction(self) -> float:
        """Share of the deployed route's extra length that is stowed with the net."""
        return {"folded": 1.0, "threaded": 0.0}.get(self.initial_layout,
                                                    self.partial_fold_fraction)

    @property
    def area_m2(self) -> float:
        """Tether cross-section, for axial stiffness E*A."""
        return math.pi * self.radius_m**2

    @property
    def linear_density_kg_m(self) -> float:
        """Mass per metre of tether, rho*pi*r^2: sets section masses and reeling inertia."""
        return self.density_kg_m3 * self.area_m2


@dataclass(frozen=True)
class ChaserParams(_Validated):
    """Cubic chaser spacecraft carrying the winch (Table 3.1)."""

    SECTION: ClassVar[str] = "chaser"

    side_length_m: float = _positive(1.5)
    mass_kg: float = _positive(1600.0)


@dataclass(frozen=True)
class WinchParams(_Validated):
    """Cylindrical winch drum and its drive limits (Table 3.1).

    `commanded_rate_rad_s` is used only in ``velocity`` mode; positive reels in.
    """

    SECTION: ClassVar[str] = "winch"

    mass_kg: float = _positive(0.1)
    radius_m: float = _positive(0.05)
    length_m: float = _positive(0.14)
    mode: WinchMode = "free"
    commanded_rate_rad_s: float = 0.0
    max_torque_n_m: float = _positive(50.0)
    max_rate_rad_s: float = _positive(200.0)
    # viscous drag of the drum's bearing while it runs free [N m s/rad]: the thesis' free drum
    # has none (I dw/dt = T (r_w + r_t)); a sensitivity parameter, not a thesis value
    free_damping_n_m_s: float = _non_negative(0.0)
    # velocity of a section as the drum pays it out. chaser: the chaser's, so that the
    # tether's tension accelerates it and paying out never adds energy, as the thesis' drum
    # (I_w excludes the coil) requires; tether: the chaser's plus the tether's speed along
    # itself, as off a turning drum whose coil had mass: its kinetic energy comes from
    # nowhere (docs/limitations.md: energy at the drum)
    payout_velocity: PayoutVelocity = "chaser"
    # tether left between the drum and a net ring reeled up to it: the ring jams at the
    # fairlead and the drum reels in no further (a ring is not wound on; docs/model.md)
    ring_stop_m: float = _non_negative(0.1)

    def _check_consistency(self) -> None:
        if abs(self.commanded_rate_rad_s) > self.max_rate_rad_s:
            raise ScenarioError(
                f"must be within +-max_rate_rad_s ({self.max_rate_rad_s!r}), to which the motor "
                f"would clamp it; got {self.commanded_rate_rad_s!r}",
                self._path("commanded_rate_rad_s"))

    @property
    def inertia_kg_m2(self) -> float:
        """Drum inertia about its axis, solid cylinder 0.5*m*r^2."""
        return 0.5 * self.mass_kg * self.radius_m**2

    def effective_radius_m(self, tether_radius_m: float) -> float:
        """Lever arm of the tether on the drum: r_w + r_t (tether axis, not drum surface)."""
        return self.radius_m + tether_radius_m


@dataclass(frozen=True)
class InitialConditions(_Validated):
    """Launch state of net and corner masses (Table 3.2)."""

    SECTION: ClassVar[str] = "initial_conditions"

    corner_mass_speed_m_s: float = _non_negative(2.5)
    shooting_angle_deg: float = _param(40.0, ge=0.0, lt=90.0)
    net_speed_m_s: float = _non_negative(0.0)
    stowing_ratio: float = _param(0.1, gt=0.0, le=1.0)
    chaser_distance_m: float = _positive(2.0)


def _whole_steps(value_s: float, step_s: float) -> bool:
    """Whether `value_s` is a whole number of steps, to rounding (0.3 / 0.1 is 2.9999...)."""
    steps = round(value_s / step_s)
    return steps >= 1 and abs(steps * step_s - value_s) <= 1e-9 * max(value_s, 1.0)


@dataclass(frozen=True)
class SimulationParams(_Validated):
    """Integrator settings (simulator choice, not from the thesis tables)."""

    SECTION: ClassVar[str] = "simulation"

    time_step_s: float = _positive(0.001)
    duration_s: float = _positive(20.0)
    substeps: int = _param(1, ge=1)
    # fixed: every step takes `substeps`. tension: a step takes the fewest substeps n (at most
    # `substeps`) that keep the last step's peak tether tension within
    # substep_tension_fraction of the tether solve's stability limit T*(n) = n^2 m l / (3 dt^2)
    # (docs/model.md: stability limit)
    substep_rule: SubstepRule = "fixed"
    substep_tension_fraction: float = _param(0.5, gt=0.0, le=1.0)
    iterations: int = _param(1, ge=1)
    # solver iterations per substep until the net first touches the target, if more than
    # `iterations`: the opening net drawing tether through the rings from the free drum
    # needs 4 to converge (docs/capture.md: the opening converges at 4 iterations); the
    # contact phase keeps `iterations` (no target: the whole run is before contact)
    iterations_before_contact: int = _param(1, ge=1)
    # the least substeps a step takes until the net first touches the target (1: no floor);
    # the free drum's pay-out and the opening it allows move with the substeps while the
    # tension rule would step that phase at 1 (docs/capture.md: the opening in the substeps)
    substeps_before_contact: int = _param(1, ge=1)
    output_interval_s: float = _positive(0.05)
    # how the tension-only tether solve picks its taut groups within an iteration.
    # remove_and_add: those that would push are taken out, and slack ones that the others'
    # corrections would stretch are taken back in; remove_only: groups are only taken out
    # (the solve before the repair: light tethers chatter; docs/capture.md: convergence)
    tension_active_set: TensionActiveSet = "remove_and_add"
    # passes of remove_and_add in which slack groups may be taken back in (later passes only
    # take groups out, so the solve ends). 2 or 3 leave a snap half-solved: a wave that makes
    # many groups taut in one step needed 4 or more (docs/deployment.md: ensembles)
    tension_add_rounds: int = _param(8, ge=0)
    # how a tether correction takes the turn of the tension's direction (its geometric
    # stiffness). explicit: about the predicted positions, as one XPBD projection does; it
    # diverges above m l / (3 h^2) (6.3 N for the capture tether at 1 ms). implicit: about
    # the corrected positions, stable at any tension along a straight tether; experimental
    # (docs/model.md: stability limit)
    tether_geometric_stiffness: GeometricStiffness = "explicit"

    def _check_consistency(self) -> None:
        if self.output_interval_s < self.time_step_s:
            raise ScenarioError(
                f"must be >= time_step_s ({self.time_step_s!r}), got {self.output_interval_s!r}",
                self._path("output_interval_s"),
            )
        if self.duration_s < self.time_step_s:
            raise ScenarioError(
                f"must be >= time_step_s ({self.time_step_s!r}), got {self.duration_s!r}",
                self._path("duration_s"),
            )
        # the run and its samples fall on steps: a value between two would be rounded to one
        for key in ("duration_s", "output_interval_s"):
            value = getattr(self, key)
            if not _whole_steps(value, self.time_step_s):
                raise ScenarioError(
                    f"must be a whole number of time steps (time_step_s = "
                    f"{self.time_step_s!r}), got {value!r}", self._path(key))

    def sampling_warning(self) -> str | None:
        """What a user should be told when the samples miss the run's end (a short trial run
        keeps the default interval): the figures "at the end" are then read off the last
        sample, not the last step."""
        every = self.output_every_steps
        if self.steps % every == 0:
            return None
        last_s = (self.steps // every) * every * self.time_step_s
        return (f"simulation.output_interval_s ({self.output_interval_s:g} s) does not divide "
                f"the run ({self.duration_s:g} s): the last sample, which the figures at the "
                f"end read, is at t = {last_s:g} s")

    @property
    def steps(self) -> int:
        """Number of outer time steps to cover `duration_s`."""
        return round(self.duration_s / self.time_step_s)

    @property
    def substep_s(self) -> float:
        """Time step of one substep (the shortest, under the tension rule)."""
        return self.time_step_s / self.substeps

    @property
    def samples_per_second(self) -> int:
        """Output samples in one second of simulated time (at least 1): the once-a-second
        figures (the enclosure test, `energy_created_1s_j`) take every this-many-th sample."""
        return max(1, round(1.0 / self.output_interval_s))

    @property
    def output_every_steps(self) -> int:
        """Record a sample every this many outer steps (nearest to `output_interval_s`)."""
        return max(1, round(self.output_interval_s / self.time_step_s))


@dataclass(frozen=True)
class MetricsParams(_Validated):
    """Deployment metrics: area-ratio threshold and the capture plane."""

    SECTION: ClassVar[str] = "metrics"

    area_threshold: float = _param(0.8, gt=0.0, le=1.0)
    plane_z_m: float = -22.0
    plane_distance_m: float = _non_negative(1.0)
    # capture criteria (thesis section 4.1.2): once closure has started, a rise of the area
    # ratio A/L^2 by this much above its running minimum counts as slip-off
    slip_area_increase: float = _positive(0.05)


Vector3 = tuple[float, float, float]
_PACKAGED_TARGET = re.compile(r"[\w-]+")


@dataclass(frozen=True)
class TargetParams(_Validated):
    """Target debris: its URDF and initial state (thesis Table 4.1, section 4.1.3).

    `urdf` is either a bare name (``zenit2``), meaning the packaged
    ``tethered_net_sim/targets/<name>.urdf``, or a path to a URDF file. A relative path is
    taken from the scenario file's directory when loaded from a file (from the working
    directory otherwise) and stored made absolute, so `urdf_path` does not depend on where it
    is called from. The file must exist.

    Pose and velocities are in the frame of Fig 2.7 (origin at the stowed net, z towards the
    chaser); ``orientation_rpy_deg`` is URDF's fixed-axis roll, pitch, yaw.
    """

    SECTION: ClassVar[str] = "target"

    urdf: str = "zenit2"
    position_m: Vector3 = (1.1, -0.65, -23.95)
    # the axis through r_G crosses the deployment axis (x = y = 0): yaw = atan2(1.1, 0.65), with
    # the URDF's +y (the stage body's side) towards it (thesis section 4.1.3)
    orientation_rpy_deg: Vector3 = (0.0, 0.0, 59.4208)
    velocity_m_s: Vector3 = (0.0, 0.0, 0.0)
    angular_velocity_rad_s: Vector3 = (0.0, 0.0, 0.0)

    def _check_consistency(self) -> None:
        if not self.urdf.strip():
            raise ScenarioError("must name a packaged target or a URDF file, got ''", self._path("urdf"))
        if not self.is_packaged:
            absolute = str(Path(self.urdf).expanduser().absolute())
            object.__setattr__(self, "urdf", absolute)
        path = self.urdf_path()
        if path.is_file():
            return
        if self.is_packaged:
            known = ", ".join(available_targets()) or "none"
            raise ScenarioError(
                f"unknown packaged target {self.urdf!r}: no {path} (available: {known}; "
                "or give a path to a .urdf file)",
                self._path("urdf"),
            )
        raise ScenarioError(f"no such URDF file: {path}", self._path("urdf"))

    @property
    def is_packaged(self) -> bool:
        """True if `urdf` is a bare name of a packaged target rather than a path."""
        return _PACKAGED_TARGET.fullmatch(self.urdf) is not None

    def urdf_path(self) -> Path:
        """The URDF file: ``TARGET_DIR/<name>.urdf`` for a bare name, else the path itself."""
        if self.is_packaged:
            return TARGET_DIR / f"{self.urdf}.urdf"
        return Path(self.urdf)


def available_targets() -> list[str]:
    """Names of the packaged target URDFs, sorted."""
    return sorted(p.stem for p in TARGET_DIR.glob("*.urdf"))


@dataclass(frozen=True)
class ContactParams(_Validated):
    """Net/tether/corner-mass contact with the target (compliant normal force, Coulomb friction).

    The thesis (Vortex) lists no contact parameters: these are assumptions. The tether's
    capsule radius is `TetherParams.radius_m`.
    """

    SECTION: ClassVar[str] = "contact"

    stiffness_n_m: float = _positive(1000.0)
    damping_n_s_m: float = _non_negative(1.0)
    friction_coefficient: float = _non_negative(0.3)
    # the tether's own (its particles and sections); null: friction_coefficient, as for the
    # net. The thesis' tether and net are both Technora (section 3.3), so the captures keep
    # null; a sensitivity parameter (docs/capture.md: why closure fails)
    tether_friction_coefficient: float | None = _non_negative(None)
    net_node_radius_m: float = _positive(0.01)
    # an aluminium sphere of 0.75 kg (the corner mass): (3 m / (4 pi 2700 kg/m^3))^(1/3)
    corner_mass_radius_m: float = _positive(0.0405)
    # a tether section's capsule is tested at points about this far apart, the deepest taking
    # the contact (only the middle on a section up to 1.5 times as long: Table 3.1's 0.1 m)
    capsule_test_spacing_m: float = _positive(0.1)


_SECTIONS: dict[str, type[_Validated]] = {
    "net": NetParams,
    "corner_masses": CornerMassParams,
    "tether": TetherParams,
    "chaser": ChaserParams,
    "winch": WinchParams,
    "initial_conditions": InitialConditions,
    "simulation": SimulationParams,
    "metrics": MetricsParams,
    "contact": ContactParams,
}
"""Sections always present (absent or empty in YAML: all defaults)."""
_OPTIONAL_SECTIONS: dict[str, type[_Validated]] = {"target": TargetParams}
"""Sections that may be absent or null (no such part); a mapping gives its defaults."""
_CONTROL = "control"
_TOP_LEVEL_SCALARS = ("name", "configuration")


@dataclass(frozen=True)
class Scenario(_Validated):
    """One complete, validated simulation set-up."""

    SECTION: ClassVar[str] = ""

    name: str = "double"
    configuration: Configuration = "double"
    net: NetParams = field(default_factory=NetParams)
    corner_masses: CornerMassParams = field(default_factory=CornerMassParams)
    tether: TetherParams = field(default_factory=TetherParams)
    chaser: ChaserParams = field(default_factory=ChaserParams)
    winch: WinchParams = field(default_factory=WinchParams)
    initial_conditions: InitialConditions = field(default_factory=InitialConditions)
    simulation: SimulationParams = field(default_factory=SimulationParams)
    metrics: MetricsParams = field(default_factory=MetricsParams)
    contact: ContactParams = field(default_factory=ContactParams)
    target: TargetParams | None = None
    control: ControlConfig | None = None

    def __post_init__(self) -> None:
        # ControlConfig is only imported for type checkers; it is not needed to read these hints
        hints = typing.get_type_hints(Scenario, localns={"ControlConfig": object})
        for key in _TOP_LEVEL_SCALARS:
            object.__setattr__(self, key, _coerce(getattr(self, key), hints[key], key))
        if (not self.name.strip() or self.name in (".", "..") or not self.name.isprintable()
                or any(c in self.name for c in "/\\")):
            raise ScenarioError("must be a plain file name: it names the run's output folder "
                                "and recording (no '/' or '\\', not '.' or '..', not empty), "
                                f"got {self.name!r}", "name")
        for key, cls in _SECTIONS.items():
            if not isinstance(getattr(self, key), cls):
                raise ScenarioError(f"expected {cls.__name__}, got {_describe(getattr(self, key))}", key)
        for key, cls in _OPTIONAL_SECTIONS.items():
            value = getattr(self, key)
            if value is not None and not isinstance(value, cls):
                raise ScenarioError(f"expected {cls.__name__} or None, got {_describe(value)}", key)
        if self.control is not None:
            from controllers.config import ControlConfig  # present: something built a control config

            if not isinstance(self.control, ControlConfig):
                raise ScenarioError(f"expected ControlConfig or None, got {_describe(self.control)}",
                                    _CONTROL)
            self._check_control_periods()
            self._check_profile_rates()

    def _check_profile_rates(self) -> None:
        """A profile's winch rates (rad/s) against the law's tether limits (m/s), which need
        the drum's radius: the law would clamp a rate beyond them at every tick."""
        law = self.control.law_config
        radius_m = self.winch_effective_radius_m
        for key in ("segments", "lead_in"):
            for i, segment in enumerate(getattr(law, key, ())):
                if segment.rate_rad_s is None:
                    continue
                beyond = law.limits.beyond(-segment.rate_rad_s * radius_m)
                if beyond is not None:
                    raise ScenarioError(
                        f"{segment.rate_rad_s:g} rad/s on the drum (r_w + r_t = {radius_m:g} m) "
                        + beyond, f"{_CONTROL}.{self.control.law}.{key}[{i}].rate_rad_s")

    def _check_control_periods(self) -> None:
        """A law runs on physics steps: its period must be a whole number of time steps, so
        the headless runner and the ROS graph (which keys ticks off the stamp) agree."""
        dt = self.simulation.time_step_s
        periods = {}
        if self.control.law_config is not None:
            periods[f"{_CONTROL}.{self.control.law}.period_s"] = self.control.law_config.period_s
        if self.control.station_keeping is not None:
            periods[f"{_CONTROL}.station_keeping.period_s"] = self.control.station_keeping.period_s
        for path, period in periods.items():
            if not _whole_steps(period, dt):
                raise ScenarioError(
                    f"must be a whole number of time steps (simulation.time_step_s = "
                    f"{_fmt(dt)}), got {_fmt(period)}", path)

    @property
    def winch_effective_radius_m(self) -> float:
        """Tether lever arm on the winch, r_w + r_t."""
        return self.winch.effective_radius_m(self.tether.radius_m)


# --------------------------------------------------------------------------
# Dict conversion


def _known(keys: typing.Iterable[str]) -> str:
    return ", ".join(keys)


def _section_keys(cls: type[_Validated]) -> list[str]:
    return [f.name for f in dataclasses.fields(cls)]  # type: ignore[arg-type]


_DICT_SOURCE = "<dict>"


def scenario_from_dict(data: Mapping[str, Any] | None, source: str = _DICT_SOURCE) -> Scenario:
    """Validate a parsed scenario mapping; missing keys take the defaults.

    `source` prefixes error messages (unless it is the default ``"<dict>"``)
    and, when it is a YAML file path, its stem is the default scenario name.
    """
    try:
        return _from_dict(data, source)
    except ScenarioError as err:
        raise (err if source == _DICT_SOURCE else err.with_source(source)) from None


def _from_dict(data: Mapping[str, Any] | None, source: str) -> Scenario:
    if data is None:  # empty YAML document: all defaults
        data = {}
    if not isinstance(data, Mapping):
        raise ScenarioError(f"top level must be a mapping of sections, got {_describe(data)}")
    allowed = [*_TOP_LEVEL_SCALARS, *_SECTIONS, *_OPTIONAL_SECTIONS, _CONTROL]
    for key in data:
        if key not in allowed:
            raise ScenarioError(f"unknown key (known: {_known(allowed)})", str(key))

    from_file = source != _DICT_SOURCE
    kwargs: dict[str, Any] = {}
    for key, cls in {**_SECTIONS, **_OPTIONAL_SECTIONS}.items():
        raw = data.get(key)
        if raw is None:
            if key in _OPTIONAL_SECTIONS:  # absent or null: no such part
                kwargs[key] = None
                continue
            raw = {}  # absent, or a section left empty in YAML
        if not isinstance(raw, Mapping):
            raise ScenarioError(f"expected a mapping, got {_describe(raw)}", key)
        names = _section_keys(cls)
        for sub in raw:
            if sub not in names:
                raise ScenarioError(f"unknown key (known: {_known(names)})", f"{key}.{sub}")
        if cls is TargetParams and from_file:
            raw = _urdf_relative_to(raw, Path(source).parent)
        kwargs[key] = cls(**raw)
    kwargs[_CONTROL] = _control_from_dict(data.get(_CONTROL))

    configuration = data.get("configuration", Scenario.configuration)
    kwargs["configuration"] = configuration
    if "name" in data:
        kwargs["name"] = data["name"]
    elif from_file:
        kwargs["name"] = Path(source).stem
    else:
        kwargs["name"] = configuration if isinstance(configuration, str) else Scenario.name
    return Scenario(**kwargs)


def _urdf_relative_to(raw: Mapping[str, Any], base: Path) -> Mapping[str, Any]:
    """A relative `target.urdf` path written in a scenario file means relative to that file."""
    urdf = raw.get("urdf")
    if not isinstance(urdf, str) or not urdf.strip() or _PACKAGED_TARGET.fullmatch(urdf):
        return raw  # packaged name, absent, or bad (TargetParams reports it)
    path = Path(urdf).expanduser()
    if path.is_absolute():
        return raw
    return {**raw, "urdf": str((base / path).absolute())}


def _control_from_dict(raw: Any) -> ControlConfig | None:
    """Validate the ``control`` section with the controllers package, which owns its layout."""
    if raw is None:  # absent or null: no control law
        return None
    if not isinstance(raw, Mapping):
        raise ScenarioError(f"expected a mapping, got {_describe(raw)}", _CONTROL)
    try:
        from controllers.config import ControllerConfigError, control_config_from_dict
    except ImportError as err:
        raise ScenarioError(f"control laws are not available: {err}", _CONTROL) from None
    try:
        return control_config_from_dict(raw, path=_CONTROL)
    except ControllerConfigError as err:
        key_path = err.key_path or _CONTROL
        if key_path != _CONTROL and not key_path.startswith((f"{_CONTROL}.", f"{_CONTROL}[")):
            key_path = f"{_CONTROL}.{key_path}"  # a check that did not know its section
        raise ScenarioError(err.reason, key_path) from None


def _plain(value: Any) -> Any:
    """Tuples as lists, recursively: YAML- and JSON-ready, and read back the same."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def scenario_to_dict(scenario: Scenario) -> dict[str, Any]:
    """Every resolved parameter as plain Python types (YAML/JSON ready).

    ``scenario_from_dict(scenario_to_dict(s)) == s``. ``target`` and ``control`` are None
    when the scenario has none; ``control`` is the control configuration's own ``to_dict()``.
    """
    out: dict[str, Any] = {key: getattr(scenario, key) for key in _TOP_LEVEL_SCALARS}
    for key in _SECTIONS:
        out[key] = _plain(dataclasses.asdict(getattr(scenario, key)))
    for key in _OPTIONAL_SECTIONS:
        value = getattr(scenario, key)
        out[key] = None if value is None else _plain(dataclasses.asdict(value))
    out[_CONTROL] = None if scenario.control is None else scenario.control.to_dict()
    return out


# --------------------------------------------------------------------------
# YAML loading


class _Loader(yaml.SafeLoader):
    """SafeLoader that reads ``1e-3`` and ``70.0e9`` as floats and rejects duplicate keys.

    PyYAML follows YAML 1.1, where a float needs a dot and a signed exponent
    (``1e-3`` and ``70.0e9`` are strings); users write both all the time. A duplicate key would
    otherwise silently keep the last value.
    """


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    # 1e-3, 70.0e9, .5E3: exponents without a dot or without a sign, which 1.1 reads as strings
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."),
)


def _construct_mapping(loader: _Loader, node: yaml.MappingNode, deep: bool = False) -> dict:
    seen: dict[object, int] = {}
    for key_node, _ in node.value:
        if key_node.tag == "tag:yaml.org,2002:merge":   # <<: a merge, which may be overridden
            continue
        key = loader.construct_object(key_node, deep=deep)
        if not isinstance(key, typing.Hashable):
            raise yaml.constructor.ConstructorError(
                None, None, f"a key must be a name, got a {key_node.id}", key_node.start_mark)
        if key in seen:
            raise yaml.constructor.ConstructorError(
                None, None, f"duplicate key {key!r} (first on line {seen[key] + 1})",
                key_node.start_mark,
            )
        seen[key] = key_node.start_mark.line
    return loader.construct_mapping(node, deep=deep)


_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


def _parse_yaml(text: str, source: str) -> Any:
    try:
        return yaml.load(text, Loader=_Loader)  # noqa: S506 -- _Loader is a SafeLoader
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f"{source}:{mark.line + 1}" if mark is not None else source
        problem = getattr(err, "problem", None) or str(err)
        context = getattr(err, "context", None)
        reason = f"invalid YAML: {problem}" + (f" ({context})" if context else "")
        raise ScenarioError(reason, source=where) from None


def available_scenarios() -> list[str]:
    """Names of the packaged scenario files, sorted."""
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.yaml"))


def _resolve_path(name_or_path: str | Path) -> Path:
    path = Path(name_or_path)
    if path.is_file():
        return path
    if path.is_dir():
        raise ScenarioError("is a directory, not a scenario file (available scenarios: "
                            f"{', '.join(available_scenarios())})", source=str(name_or_path))
    name = str(name_or_path)
    packaged = SCENARIO_DIR / f"{name}.yaml"
    if re.fullmatch(r"[\w.-]+", name) and not name.endswith((".yaml", ".yml")) and packaged.is_file():
        return packaged
    raise ScenarioError(
        f"no such scenario file and no packaged scenario of that name "
        f"(available: {', '.join(available_scenarios())})",
        source=f"scenario {name!r}",
    )


def nested_override(keys) -> tuple[str, str] | None:
    """(parent, child) of two dotted keys one of which lies inside the other
    (``net`` and ``net.damping_ratio``), or None: given together, the parent's value would
    drop the child's without a word."""
    keys = [str(k) for k in keys]
    for parent in keys:
        for child in keys:
            if child.startswith(parent + "."):
                return parent, child
    return None


def _apply_overrides(data: Any, overrides: Mapping[str, object], source: str) -> dict[str, Any]:
    nested = nested_override(overrides)
    if nested is not None:
        raise ScenarioError(f"given inside {nested[0]}, which is also given", nested[1])
    if data is None:
        data = {}
    if not isinstance(data, Mapping):
        raise ScenarioError(f"top level must be a mapping of sections, got {_describe(data)}", source=source)
    merged: dict[str, Any] = {k: (dict(v) if isinstance(v, Mapping) else v) for k, v in data.items()}
    sections = {**_SECTIONS, **_OPTIONAL_SECTIONS}
    for dotted, value in overrides.items():
        parts = str(dotted).split(".")
        if parts[0] == "target" and isinstance(value, Mapping if len(parts) == 1 else str):
            # a relative URDF path typed on the command line means from where it was typed
            if len(parts) == 1:
                value = _urdf_relative_to(value, Path.cwd())
            elif parts[1] == "urdf":
                value = _urdf_relative_to({"urdf": value}, Path.cwd())["urdf"]
        if len(parts) == 1 and parts[0] in (*_TOP_LEVEL_SCALARS, *_OPTIONAL_SECTIONS, _CONTROL):
            merged[parts[0]] = value  # a scalar, or a whole optional section (null: none)
            continue
        if parts[0] == _CONTROL and len(parts) >= 2 and all(parts):
            # any depth; the controllers package validates the keys and names the bad one
            merged[_CONTROL] = _set_nested(merged.get(_CONTROL), parts, 1, value, str(dotted))
            continue
        if len(parts) != 2 or parts[0] not in sections:
            known = [*_TOP_LEVEL_SCALARS, *(f"{s}.<key>" for s in sections), *_OPTIONAL_SECTIONS,
                     _CONTROL, f"{_CONTROL}.<key>[.<key>...]"]
            raise ScenarioError(f"unknown override key (known: {_known(known)})", str(dotted))
        section, key = parts
        names = _section_keys(sections[section])
        if key not in names:
            raise ScenarioError(f"unknown key (known: {_known(names)})", str(dotted))
        current = merged.get(section)
        if current is None:  # an absent optional section is created by setting one of its keys
            current = {}
        if not isinstance(current, dict):  # let validation report the bad section
            continue
        merged[section] = {**current, key: value}
    return merged


def _set_nested(current: Any, parts: list[str], depth: int, value: object, dotted: str) -> Any:
    """`current` with the value at ``parts[depth:]`` set, copying the mappings and lists on
    the way; a list takes a 0-based index (``control.open_loop.segments.2.start_s``).

    A path through a value that is neither is refused here: validation would see only the
    file's value and the override would be lost without a word.
    """
    head, rest = parts[depth], depth + 1 < len(parts)
    here = ".".join(parts[:depth])
    if current is None:
        current = {}
    if isinstance(current, list):
        if not head.isdigit() or int(head) >= len(current):
            raise ScenarioError(f"{here} is a list of {len(current)}: expected an index "
                                f"0-{len(current) - 1}, got {head!r}", dotted)
        out = list(current)
        i = int(head)
        out[i] = _set_nested(current[i], parts, depth + 1, value, dotted) if rest else value
        return out
    if not isinstance(current, Mapping):
        if depth == 1:  # the section itself is bad: let validation say so, as for any file
            return current
        raise ScenarioError(f"{here} is {_describe(current)}, not a section: it has no key "
                            f"{head!r}", dotted)
    return {**current,
            head: _set_nested(current.get(head), parts, depth + 1, value, dotted) if rest else value}


def load_scenario(name_or_path: str | Path, overrides: Mapping[str, object] | None = None) -> Scenario:
    """Load a scenario file (a path, or the name of a packaged scenario).

    `overrides` maps dotted keys such as ``"simulation.duration_s"`` to values;
    they replace the file's values before validation, so they obey the same rules.
    Setting a key of an absent ``target`` section adds a target with defaults for the rest;
    ``target``/``control`` alone replace the whole section (``None`` removes it);
    ``control.`` keys go to any depth (``control.pd.kp_rad_s_per_n``).
    """
    path = _resolve_path(name_or_path)
    source = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise ScenarioError(f"cannot read file: {err}", source=source) from None
    data = _parse_yaml(text, source)
    if overrides:
        data = _apply_overrides(data, overrides, source)
    return scenario_from_dict(data, source=source)


def parse_override(text: str) -> tuple[str, object]:
    """Split a CLI override ``key.path=value``; the value is parsed as YAML.

    So ``simulation.duration_s=5`` gives ``("simulation.duration_s", 5)`` and
    ``winch.mode=locked`` gives ``("winch.mode", "locked")``.
    """
    key, sep, raw = text.partition("=")
    key = key.strip()
    if not sep or not key:
        raise ScenarioError("expected KEY=VALUE, e.g. simulation.duration_s=5", source=f"override {text!r}")
    value = _parse_yaml(raw.strip(), f"override {text!r}")
    return key, value
