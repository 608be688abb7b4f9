"""Scenario loading and validation: defaults are the thesis tables, bad input names its key.

The capture scenarios name the packaged target ``zenit2``. Where that URDF is not (yet) in the
package, `packaged_target` points the lookup at a placeholder in a temporary folder, so only
the tests of the packaged file itself need the real one.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import pytest
import yaml

import tethered_net_sim.scenario as scenario_module
from tethered_net_sim.scenario import (
    CAPTURE_SCENARIOS,
    DEPLOYMENT_SCENARIOS,
    SCENARIO_DIR,
    ContactParams,
    InitialConditions,
    MetricsParams,
    NetParams,
    Scenario,
    ScenarioError,
    TargetParams,
    available_scenarios,
    load_scenario,
    parse_override,
    scenario_from_dict,
    scenario_to_dict,
)
from controllers.config import (ControllerConfigError, GainStage, PDConfig, ProfileSegment,
                                control_config_from_dict)

PACKAGED_TARGET_DIR = scenario_module.TARGET_DIR  # before any test points it elsewhere
PLACEHOLDER_URDF = '<?xml version="1.0"?>\n<robot name="placeholder"><link name="base"/></robot>\n'

THESIS_DEFAULTS = {
    "net": {
        "side_length_m": 22.0,
        "mesh_length_m": 1.0,
        "thread_radius_m": 0.0005,
        "youngs_modulus_pa": 70.0e9,
        "density_kg_m3": 1390.0,
        "damping_ratio": 0.1,
    },
    "corner_masses": {"mass_kg": 0.75, "thread_length_m": 1.414, "thread_radius_m": 0.0007},
    "tether": {
        "radius_m": 0.002,
        "youngs_modulus_pa": 70.0e9,
        "density_kg_m3": 1390.0,
        "damping_ratio": 0.1,
        "section_length_m": 0.1,
        "perimeter_ring_count": 16,
        "initial_layout": "folded",
        "partial_fold_fraction": 0.5,
    },
    "chaser": {"side_length_m": 1.5, "mass_kg": 1600.0},
    "winch": {
        "mass_kg": 0.1,
        "radius_m": 0.05,
        "length_m": 0.14,
        "mode": "free",
        "commanded_rate_rad_s": 0.0,
        "max_torque_n_m": 50.0,
        "max_rate_rad_s": 200.0,
        "free_damping_n_m_s": 0.0,      # the thesis' free drum has no bearing drag
        "payout_velocity": "chaser",    # paying out never adds energy (docs/limitations.md)
        "ring_stop_m": 0.1,             # a ring reeled up to the drum stops it (docs/model.md)
    },
    "initial_conditions": {
        "corner_mass_speed_m_s": 2.5,
        "shooting_angle_deg": 40.0,
        "net_speed_m_s": 0.0,
        "stowing_ratio": 0.1,
        "chaser_distance_m": 2.0,
    },
    "simulation": {
        "time_step_s": 0.001,
        "duration_s": 20.0,
        "substeps": 1,
        "substep_rule": "fixed",
        "substep_tension_fraction": 0.5,
        "iterations": 1,
        "iterations_before_contact": 1,
        "substeps_before_contact": 1,
        "tension_active_set": "remove_and_add",
        "tension_add_rounds": 8,
        "tether_geometric_stiffness": "explicit",
        "output_interval_s": 0.05,
    },
    "metrics": {"area_threshold": 0.8, "plane_z_m": -22.0, "plane_distance_m": 1.0},
}
"""The deployment keys: Tables 3.1/3.2 and the simulator settings, all written out in double.yaml."""

CAPTURE_DEFAULTS = {
    # capture criteria (section 4.1.2) and contact (assumptions: the thesis lists none)
    "metrics": {"slip_area_increase": 0.05},
    "contact": {
        "stiffness_n_m": 1000.0,
        "damping_n_s_m": 1.0,
        "friction_coefficient": 0.3,
        "tether_friction_coefficient": None,
        "net_node_radius_m": 0.01,
        "corner_mass_radius_m": 0.0405,
        "capsule_test_spacing_m": 0.1,  # Table 3.1's sections are tested at their middle
    },
}
ALL_DEFAULTS = {
    section: {**THESIS_DEFAULTS.get(section, {}), **CAPTURE_DEFAULTS.get(section, {})}
    for section in [*THESIS_DEFAULTS, *CAPTURE_DEFAULTS]
}
TARGET_DEFAULTS = {  # thesis Table 4.1 / section 4.1.3
    "urdf": "zenit2",
    "position_m": [1.1, -0.65, -23.95],
    "orientation_rpy_deg": [0.0, 0.0, 59.4208],
    "velocity_m_s": [0.0, 0.0, 0.0],
    "angular_velocity_rad_s": [0.0, 0.0, 0.0],
}
CAPTURE_DURATIONS_S = {"free": 30.0, "open_loop": 70.0, "pd": 60.0, "gain_scheduled": 120.0,
                       "gain_scheduled_station_keeping": 120.0}
CAPTURE_LAWS = {"free": "free", "open_loop": "open_loop", "pd": "pd", "gain_scheduled": "gain_scheduled",
                "gain_scheduled_station_keeping": "gain_scheduled"}


@pytest.fixture(autouse=True)
def packaged_target(tmp_path_factory, monkeypatch):
    """A placeholder ``zenit2.urdf`` if the package has none yet (never written into the package)."""
    if (PACKAGED_TARGET_DIR / "zenit2.urdf").is_file():
        return
    folder = tmp_path_factory.mktemp("targets")
    (folder / "zenit2.urdf").write_text(PLACEHOLDER_URDF, encoding="utf-8")
    monkeypatch.setattr(scenario_module, "TARGET_DIR", folder)


def write(tmp_path: Path, text: str, name: str = "case.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_defaults_are_thesis_tables():
    data = scenario_to_dict(scenario_from_dict({}))
    assert data["configuration"] == "double"
    for section, values in ALL_DEFAULTS.items():
        assert data[section] == values, section
    assert data["target"] is None and data["control"] is None
    assert set(data) == {"name", "configuration", *ALL_DEFAULTS, "target", "control"}


def test_empty_dict_and_empty_file_give_defaults(tmp_path):
    from_file = load_scenario(write(tmp_path, "", "blank.yaml"))
    assert from_file == dataclasses.replace(Scenario(), name="blank")


def test_derived_quantities():
    s = scenario_from_dict({})
    assert s.net.nodes_per_side == 23
    assert NetParams(side_length_m=12.0, mesh_length_m=2.0).nodes_per_side == 7
    assert s.net.thread_area_m2 == pytest.approx(math.pi * 0.0005**2)
    assert s.tether.area_m2 == pytest.approx(math.pi * 0.002**2)
    assert s.tether.linear_density_kg_m == pytest.approx(1390.0 * math.pi * 0.002**2)
    assert s.winch.inertia_kg_m2 == pytest.approx(0.5 * 0.1 * 0.05**2)
    assert s.winch_effective_radius_m == pytest.approx(0.052)
    assert s.simulation.steps == 20000
    assert s.simulation.output_every_steps == 50


def test_mesh_tolerates_float_rounding():
    # 2.2 / 0.1 is 22.000000000000004 in floating point
    assert NetParams(side_length_m=2.2, mesh_length_m=0.1).nodes_per_side == 23


def test_ints_accepted_for_floats():
    s = scenario_from_dict({"net": {"side_length_m": 12, "mesh_length_m": 2}})
    assert isinstance(s.net.side_length_m, float)
    assert s.net.nodes_per_side == 7


@pytest.mark.parametrize(
    ("data", "key_path", "reason"),
    [
        ({"net": {"mesh_length_m": 0.7}}, "net.mesh_length_m", "22.0 m is not divisible by 0.7 m"),
        ({"net": {"mesh_length_m": 22.0}}, "net.mesh_length_m", "at least 3"),
        ({"winch": {"mass_kg": -1.0}}, "winch.mass_kg", "must be > 0, got -1.0"),
        ({"tether": {"colour": "red"}}, "tether.colour", "unknown key (known: radius_m,"),
        ({"colour": "red"}, "colour", "unknown key"),
        ({"configuration": "triple"}, "configuration",
         "unknown configuration 'triple' (choose from none, center, single, double)"),
        ({"winch": {"mode": "spin"}}, "winch.mode", "unknown mode 'spin'"),
        ({"net": {"side_length_m": "abc"}}, "net.side_length_m", "expected a number, got str 'abc'"),
        ({"net": {"side_length_m": True}}, "net.side_length_m", "expected a number, got bool True"),
        ({"net": {"side_length_m": None}}, "net.side_length_m", "expected a number, got null"),
        ({"net": {"side_length_m": float("nan")}}, "net.side_length_m", "must be finite"),
        ({"chaser": {"mass_kg": float("inf")}}, "chaser.mass_kg", "must be finite"),
        ({"simulation": {"substeps": 4.0}}, "simulation.substeps", "expected an integer, got float 4.0"),
        ({"simulation": {"substeps": 0}}, "simulation.substeps", "must be >= 1"),
        ({"tether": {"perimeter_ring_count": 15}}, "tether.perimeter_ring_count", "must be even"),
        ({"tether": {"perimeter_ring_count": 0}}, "tether.perimeter_ring_count", "must be >= 2"),
        ({"tether": {"partial_fold_fraction": 1.2}}, "tether.partial_fold_fraction", "must be <= 1"),
        ({"tether": {"partial_fold_fraction": -0.1}}, "tether.partial_fold_fraction", "must be >= 0"),
        ({"tether": {"initial_layout": "coiled"}}, "tether.initial_layout", "coiled"),
        ({"winch": {"payout_velocity": "drum"}}, "winch.payout_velocity", "drum"),
        ({"simulation": {"tension_active_set": "add"}}, "simulation.tension_active_set", "add"),
        ({"simulation": {"substep_rule": "auto"}}, "simulation.substep_rule", "auto"),
        ({"simulation": {"substep_tension_fraction": 0}}, "simulation.substep_tension_fraction",
         "must be > 0"),
        ({"simulation": {"substep_tension_fraction": 1.5}}, "simulation.substep_tension_fraction",
         "must be <= 1"),
        ({"simulation": {"tether_geometric_stiffness": "semi"}},
         "simulation.tether_geometric_stiffness", "semi"),
        ({"initial_conditions": {"shooting_angle_deg": 90}}, "initial_conditions.shooting_angle_deg",
         "must be < 90"),
        ({"initial_conditions": {"stowing_ratio": 0}}, "initial_conditions.stowing_ratio", "must be > 0"),
        ({"initial_conditions": {"stowing_ratio": 1.5}}, "initial_conditions.stowing_ratio", "must be <= 1"),
        ({"net": {"damping_ratio": -0.1}}, "net.damping_ratio", "must be >= 0"),
        ({"simulation": {"output_interval_s": 0.0001}}, "simulation.output_interval_s", "time_step_s"),
        ({"metrics": {"area_threshold": 0}}, "metrics.area_threshold", "must be > 0"),
        ({"metrics": {"plane_distance_m": -1}}, "metrics.plane_distance_m", "must be >= 0"),
        ({"winch": {"max_torque_n_m": 0}}, "winch.max_torque_n_m", "must be > 0"),
        ({"net": [1, 2]}, "net", "expected a mapping"),
        ({"name": 3}, "name", "expected a string"),
    ],
)
def test_invalid_values_name_key_and_reason(data, key_path, reason):
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(data)
    message = str(info.value)
    assert f"{key_path}: " in message
    assert reason in message
    assert info.value.key_path == key_path


@pytest.mark.parametrize(
    ("data", "key_path", "reason"),
    [
        ({"net": {"side_length_m": 1e9}}, "net", "1,000,000,001 nodes per side"),
        ({"tether": {"section_length_m": 1e-6}}, "tether.section_length_m",
         "tether particles for 20 s, over the 10,000,000"),
    ],
)
def test_a_scenario_too_big_to_allocate_is_refused_up_front(data, key_path, reason):
    """A mistyped size (a 1e9 m net, 1 um sections) would take the run's memory or hang it
    building the net; the simulation refuses it first and names the key."""
    from tethered_net_sim.simulation import Simulation

    with pytest.raises(ScenarioError) as info:
        Simulation(scenario_from_dict(data))
    assert info.value.key_path == key_path
    assert reason in str(info.value)


def test_error_from_file_names_file(tmp_path):
    path = write(tmp_path, "winch:\n  mass_kg: -1.0\n")
    with pytest.raises(ScenarioError, match=r"case\.yaml: winch\.mass_kg: must be > 0, got -1\.0"):
        load_scenario(path)


def test_direct_construction_is_validated_too():
    with pytest.raises(ScenarioError, match=r"^winch\.mass_kg: must be > 0"):
        dataclasses.replace(Scenario().winch, mass_kg=-1.0)


def test_yaml_syntax_error_names_file_and_line(tmp_path):
    path = write(tmp_path, "net:\n  side_length_m: 22.0\n  mesh_length_m: [1.0\n")
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    message = str(info.value)
    assert "case.yaml:" in message and "invalid YAML" in message
    line = int(message.split("case.yaml:")[1].split(":")[0])
    assert 3 <= line <= 4


def test_duplicate_yaml_key_rejected(tmp_path):
    path = write(tmp_path, "net:\n  side_length_m: 22.0\n  side_length_m: 12.0\n")
    with pytest.raises(ScenarioError, match=r"case\.yaml:3: invalid YAML: duplicate key 'side_length_m'"):
        load_scenario(path)


def test_exponent_without_dot_is_a_number(tmp_path):
    # plain PyYAML (YAML 1.1) would read all three as strings
    path = write(tmp_path, "net:\n  youngs_modulus_pa: 7e10\ntether:\n  youngs_modulus_pa: 70.0e9\n"
                 "simulation:\n  time_step_s: 1e-3\n")
    s = load_scenario(path)
    assert s.net.youngs_modulus_pa == 7e10
    assert s.tether.youngs_modulus_pa == 70.0e9
    assert s.simulation.time_step_s == 1e-3


@pytest.mark.parametrize("text", ["- a\n- b\n", "42\n", "just text\n"])
def test_top_level_must_be_mapping(tmp_path, text):
    with pytest.raises(ScenarioError, match="top level must be a mapping"):
        load_scenario(write(tmp_path, text))


def test_unknown_scenario_lists_available():
    with pytest.raises(ScenarioError) as info:
        load_scenario("triple")
    for name in ("none", "center", "single", "double"):
        assert name in str(info.value)


def test_name_defaults_to_file_stem(tmp_path):
    assert load_scenario(write(tmp_path, "configuration: single\n", "my_run.yaml")).name == "my_run"
    assert scenario_from_dict({"configuration": "center"}).name == "center"


def test_overrides_replace_values_before_validation():
    s = load_scenario("double", {"simulation.duration_s": 5.0, "winch.mode": "locked", "name": "short"})
    assert s.simulation.duration_s == 5.0
    assert s.winch.mode == "locked"
    assert s.name == "short"
    assert s.net == NetParams()
    with pytest.raises(ScenarioError, match=r"simulation\.duration_s: must be > 0"):
        load_scenario("double", {"simulation.duration_s": -5})


@pytest.mark.parametrize("key", ["simulation.foo", "nosuch.duration_s", "simulation", "a.b.c"])
def test_unknown_override_key(key):
    with pytest.raises(ScenarioError) as info:
        load_scenario("double", {key: 1})
    assert f"{key}: unknown" in str(info.value)


def test_parse_override():
    assert parse_override("simulation.duration_s=5") == ("simulation.duration_s", 5)
    assert parse_override(" winch.mode = locked ") == ("winch.mode", "locked")
    assert parse_override("simulation.time_step_s=1e-4") == ("simulation.time_step_s", 1e-4)
    assert parse_override("name=a=b") == ("name", "a=b")
    with pytest.raises(ScenarioError, match="KEY=VALUE"):
        parse_override("simulation.duration_s")
    with pytest.raises(ScenarioError, match="invalid YAML"):
        parse_override("net.side_length_m=[1")


def test_round_trip():
    s = load_scenario("double", {"net.side_length_m": 12, "net.mesh_length_m": 2, "winch.mode": "velocity"})
    data = scenario_to_dict(s)
    assert scenario_from_dict(data) == s
    # plain types only: survives a YAML dump with the safe dumper
    assert scenario_from_dict(yaml.safe_load(yaml.safe_dump(data))) == s


def test_shipped_scenarios_load():
    names = available_scenarios()
    assert names == sorted([*DEPLOYMENT_SCENARIOS, *CAPTURE_SCENARIOS])
    for name in DEPLOYMENT_SCENARIOS:
        s = load_scenario(name)
        assert s.configuration == name and s.name == name
        assert s.target is None and s.control is None
        assert load_scenario(SCENARIO_DIR / f"{name}.yaml") == s


def test_double_yaml_is_complete_and_default():
    """double.yaml documents every deployment key, so it must list them all, at their defaults.

    (The capture keys -- target, contact, control, metrics.slip_area_increase -- are written
    out in the capture scenarios, see test_capture_yaml_is_complete.)
    """
    raw = yaml.safe_load((SCENARIO_DIR / "double.yaml").read_text(encoding="utf-8"))
    assert {k: v for k, v in raw.items() if k in THESIS_DEFAULTS} == THESIS_DEFAULTS
    assert load_scenario("double") == Scenario()


# --------------------------------------------------------------------------
# Capture scenarios (thesis Chapter 4): target, contact, control


def _without_none(value):
    """Mapping entries whose value is None dropped, recursively (a YAML ``null`` = key left out)."""
    if isinstance(value, dict):
        return {k: _without_none(v) for k, v in value.items() if v is not None}
    if isinstance(value, list):
        return [_without_none(v) for v in value]
    return value


def test_scenario_constants():
    assert DEPLOYMENT_SCENARIOS == ("none", "center", "single", "double")
    assert CAPTURE_SCENARIOS == (
        "free", "open_loop", "pd", "gain_scheduled", "gain_scheduled_station_keeping",
    )


@pytest.mark.parametrize("name", sorted(CAPTURE_DURATIONS_S))
def test_target_axis_crosses_the_deployment_axis(name):
    """Section 4.1.3: the main cylinder's axis is parallel to the xy-plane and intersects the
    net's deployment axis (x = y = 0), with r_G off it; so the axis through r_G must meet the
    z-axis, on the stage body's side (the URDF's +y; the nozzle is at -y). With the axis
    along x (yaw 90 deg, until 2026-12-18) it passed 0.65 m beside it."""
    from tethered_net_sim.target_model import rpy_matrix

    target = load_scenario(name).target
    rot = rpy_matrix(*(math.radians(a) for a in target.orientation_rpy_deg))
    axis = rot @ [0.0, 1.0, 0.0]
    p = target.position_m
    assert abs(axis[2]) < 1e-12                              # parallel to the xy-plane
    miss_m = abs(p[0] * axis[1] - p[1] * axis[0])            # its distance from the z-axis
    assert miss_m < 1e-4
    along_m = -(p[0] * axis[0] + p[1] * axis[1])             # where it meets it, from r_G
    assert along_m == pytest.approx(math.hypot(p[0], p[1]), rel=1e-6)


def test_target_defaults_are_thesis_values():
    target = TargetParams()
    assert target.urdf == "zenit2"
    assert target.position_m == (1.1, -0.65, -23.95)
    assert target.orientation_rpy_deg == (0.0, 0.0, 59.4208)
    assert target.velocity_m_s == (0.0, 0.0, 0.0)
    assert target.angular_velocity_rad_s == (0.0, 0.0, 0.0)
    # an empty mapping means a target with all defaults; absent or null means none
    assert scenario_from_dict({"target": {}}).target == target
    assert scenario_to_dict(scenario_from_dict({"target": {}}))["target"] == TARGET_DEFAULTS
    assert scenario_from_dict({}).target is None
    assert scenario_from_dict({"target": None}).target is None
    # the target's top is the capture plane of the metrics (d_target = 22 m, radius 1.95 m)
    assert target.position_m[2] + 1.95 == pytest.approx(MetricsParams().plane_z_m)


def test_contact_defaults():
    contact = scenario_from_dict({}).contact
    assert contact == ContactParams()
    assert dataclasses.asdict(contact) == CAPTURE_DEFAULTS["contact"]
    # the corner mass contact sphere is a 0.75 kg aluminium ball
    volume = 0.75 / 2700.0
    radius = (3.0 * volume / (4.0 * math.pi)) ** (1.0 / 3.0)
    assert radius == pytest.approx(contact.corner_mass_radius_m, abs=5e-5)
    assert MetricsParams().slip_area_increase == 0.05


def test_target_vectors_are_normalised():
    target = TargetParams(position_m=[0, 0, -30], velocity_m_s=(1, 2, 3.5))
    assert target.position_m == (0.0, 0.0, -30.0)
    assert all(isinstance(x, float) for x in (*target.position_m, *target.velocity_m_s))


@pytest.mark.parametrize(
    ("data", "key_path", "reason"),
    [
        ({"target": {"urdf": "nosuch"}}, "target.urdf", "unknown packaged target 'nosuch'"),
        ({"target": {"urdf": "no/such/file.urdf"}}, "target.urdf", "no such URDF file"),
        ({"target": {"urdf": ""}}, "target.urdf", "must name a packaged target or a URDF file"),
        ({"target": {"urdf": 3}}, "target.urdf", "expected a string, got int 3"),
        ({"target": {"position_m": [1.0, 2.0]}}, "target.position_m", "expected a list of 3 numbers, got 2"),
        ({"target": {"position_m": [1.0, 2.0, float("nan")]}}, "target.position_m[2]", "must be finite"),
        ({"target": {"orientation_rpy_deg": ["a", 0, 0]}}, "target.orientation_rpy_deg[0]",
         "expected a number, got str 'a'"),
        ({"target": {"velocity_m_s": 1.0}}, "target.velocity_m_s",
         "expected a list of 3 numbers, got float 1.0"),
        ({"target": {"angular_velocity_rad_s": "0 0 0"}}, "target.angular_velocity_rad_s",
         "expected a list of 3 numbers"),
        ({"target": {"angular_velocity_rad_s": [0, True, 0]}}, "target.angular_velocity_rad_s[1]",
         "expected a number, got bool True"),
        ({"target": {"position_m": [0, 0, 0, 0]}}, "target.position_m", "got 4"),
        ({"target": {"colour": "red"}}, "target.colour", "unknown key (known: urdf,"),
        ({"target": [1, 2]}, "target", "expected a mapping"),
        ({"contact": {"stiffness_n_m": 0}}, "contact.stiffness_n_m", "must be > 0"),
        ({"contact": {"damping_n_s_m": -1}}, "contact.damping_n_s_m", "must be >= 0"),
        ({"contact": {"friction_coefficient": -0.1}}, "contact.friction_coefficient", "must be >= 0"),
        ({"contact": {"net_node_radius_m": 0.0}}, "contact.net_node_radius_m", "must be > 0"),
        ({"contact": {"corner_mass_radius_m": "big"}}, "contact.corner_mass_radius_m", "expected a number"),
        ({"contact": {"tether_radius_m": 0.002}}, "contact.tether_radius_m",
         "unknown key (known: stiffness_n_m,"),
        ({"contact": 5}, "contact", "expected a mapping"),
        ({"metrics": {"slip_area_increase": 0}}, "metrics.slip_area_increase", "must be > 0"),
        ({"control": [1]}, "control", "expected a mapping"),
    ],
)
def test_invalid_capture_values_name_key_and_reason(data, key_path, reason):
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(data)
    assert f"{key_path}: " in str(info.value)
    assert reason in str(info.value)
    assert info.value.key_path == key_path


@pytest.mark.parametrize(
    ("control", "key_path"),
    [
        ({"law": "bang_bang"}, "control.law"),
        ({"law": "pd", "open_loop": {}}, "control.open_loop"),
        ({"colour": "red"}, "control.colour"),
        ({"law": "pd", "pd": {"kp_rad_s_per_n": "x"}}, "control.pd.kp_rad_s_per_n"),
        ({"law": "pd", "pd": {"period_s": 0}}, "control.pd.period_s"),
        ({"law": "pd", "pd": {"nosuch": 1}}, "control.pd.nosuch"),
        ({"law": "open_loop", "open_loop": {"segments": [{"start_s": 5.0, "mode": "free"}]}},
         "control.open_loop.segments[0].start_s"),
        ({"law": "open_loop", "open_loop": {"segments": [{"start_s": 0.0, "mode": "spin"}]}},
         "control.open_loop.segments[0].mode"),
        ({"law": "gain_scheduled", "gain_scheduled": {"schedule": [{"t_ref_n": 5.0}]}},
         "control.gain_scheduled.schedule[0].chaser_drop_m"),
        ({"station_keeping": {"trigger_drop_m": -1}}, "control.station_keeping.trigger_drop_m"),
    ],
)
def test_invalid_control_names_key_and_reason(control, key_path):
    """The controllers package validates the section; its errors become ScenarioErrors."""
    from controllers.config import ControllerConfigError, control_config_from_dict

    with pytest.raises(ControllerConfigError) as expected:
        control_config_from_dict(control, path="control")
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict({"control": control})
    assert info.value.key_path == key_path == expected.value.key_path
    assert info.value.reason == expected.value.reason
    assert str(info.value) == f"{key_path}: {expected.value.reason}"


def test_capture_error_from_file_names_file(tmp_path):
    path = write(tmp_path, "target:\n  urdf: nosuch\n")
    with pytest.raises(ScenarioError, match=r"case\.yaml: target\.urdf: unknown packaged target 'nosuch'"):
        load_scenario(path)
    path = write(tmp_path, "control:\n  law: pd\n  pd:\n    t_ref_n: -1\n")
    with pytest.raises(ScenarioError, match=r"case\.yaml: control\.pd\.t_ref_n: "):
        load_scenario(path)


def test_direct_construction_checks_optional_sections():
    with pytest.raises(ScenarioError, match=r"^target: expected TargetParams or None"):
        Scenario(target={"urdf": "zenit2"})
    with pytest.raises(ScenarioError, match=r"^control: expected ControlConfig or None"):
        Scenario(control={"law": "pd"})
    with pytest.raises(ScenarioError, match=r"^contact: expected ContactParams"):
        Scenario(contact=None)
    with pytest.raises(ScenarioError, match=r"^target\.position_m\[2\]: must be finite"):
        TargetParams(position_m=(0.0, 0.0, float("inf")))


# urdf resolution


@pytest.mark.skipif(not (PACKAGED_TARGET_DIR / "zenit2.urdf").is_file(),
                    reason="zenit2.urdf not packaged yet")
def test_default_target_is_packaged_zenit2():
    assert TargetParams().urdf_path() == PACKAGED_TARGET_DIR / "zenit2.urdf"
    assert PACKAGED_TARGET_DIR == Path(scenario_module.__file__).resolve().parent / "targets"
    assert "zenit2" in scenario_module.available_targets()


def test_bare_urdf_name_resolves_in_target_dir_lazily(tmp_path, monkeypatch):
    (tmp_path / "mytarget.urdf").write_text(PLACEHOLDER_URDF, encoding="utf-8")
    monkeypatch.setattr(scenario_module, "TARGET_DIR", tmp_path)
    target = scenario_from_dict({"target": {"urdf": "mytarget"}}).target
    assert target.urdf == "mytarget"  # stored as the name, portable
    assert target.urdf_path() == tmp_path / "mytarget.urdf"
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict({"target": {"urdf": "zenit3"}})
    assert info.value.key_path == "target.urdf"
    assert "available: mytarget" in info.value.reason


def test_relative_urdf_is_from_the_scenario_file(tmp_path, monkeypatch):
    (tmp_path / "models").mkdir()
    urdf = tmp_path / "models" / "debris.urdf"
    urdf.write_text(PLACEHOLDER_URDF, encoding="utf-8")
    (tmp_path / "runs").mkdir()
    path = write(tmp_path / "runs", "target:\n  urdf: ../models/debris.urdf\n")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    s = load_scenario(path)
    assert s.target.urdf_path().resolve() == urdf.resolve()
    assert Path(s.target.urdf).is_absolute()
    # stored absolute: the round trip and a later change of directory keep the file
    monkeypatch.chdir(tmp_path)
    assert scenario_from_dict(scenario_to_dict(s)) == s
    assert s.target.urdf_path().is_file()
    # a relative path that is missing next to the scenario file names the key and the file
    path = write(tmp_path / "runs", "target:\n  urdf: debris.urdf\n", "bad.yaml")
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert info.value.key_path == "target.urdf"
    assert str(tmp_path / "runs" / "debris.urdf") in info.value.reason
    assert "bad.yaml" in str(info.value)


def test_absolute_and_cwd_relative_urdf(tmp_path, monkeypatch):
    urdf = tmp_path / "debris.urdf"
    urdf.write_text(PLACEHOLDER_URDF, encoding="utf-8")
    assert scenario_from_dict({"target": {"urdf": str(urdf)}}).target.urdf_path() == urdf
    monkeypatch.chdir(tmp_path)  # not from a file: relative to the working directory
    target = scenario_from_dict({"target": {"urdf": "debris.urdf"}}).target
    assert target.urdf_path().resolve() == urdf.resolve()


# the shipped capture scenarios


@pytest.mark.parametrize("name", CAPTURE_SCENARIOS)
def test_capture_scenario_loads(name):
    s = load_scenario(name)
    assert s.name == name and s.configuration == "double"
    assert s.target == TargetParams()
    assert s.contact == ContactParams()
    assert s.metrics == MetricsParams()
    assert s.initial_conditions == InitialConditions()  # Table 4.1 = Table 3.2
    assert s.net == NetParams()
    assert s.winch == Scenario().winch
    # the tether's density follows the thesis' mass ratio 0.7, not Table 3.1 (the YAML says why)
    # the thesis' mass ratio (1.88 g/m), and the layout that opens the net to the thesis'
    # A/L^2 of about 0.6 at first contact (the deployments keep folded)
    assert s.tether == dataclasses.replace(Scenario().tether, density_kg_m3=149.8,
                                           initial_layout="partial",
                                           partial_fold_fraction=0.475)
    # the free flight converged: 4 iterations until first contact (docs/capture.md)
    assert s.simulation.iterations == 1 and s.simulation.iterations_before_contact == 4
    assert s.simulation.duration_s == CAPTURE_DURATIONS_S[name]
    assert s.simulation.output_interval_s == 0.05
    # up to 8 substeps where a law pulls: the tether solve's stability limit (docs/model.md)
    assert s.simulation.substeps == (1 if name == "free" else 8)
    # as many as the tension needs, within 0.7 of the limit (docs/model.md: which fraction)
    if name != "free":
        assert s.simulation.substep_rule == "tension"
        assert s.simulation.substep_tension_fraction == 0.7
    assert s.control is not None and s.control.law == CAPTURE_LAWS[name]
    if name == "gain_scheduled_station_keeping":
        assert s.control.station_keeping.trigger_drop_m == 0.25
    else:
        assert s.control.station_keeping is None
    assert load_scenario(SCENARIO_DIR / f"{name}.yaml") == s


@pytest.mark.parametrize("name", CAPTURE_SCENARIOS)
def test_capture_yaml_is_complete(name):
    """Each capture scenario writes every key out, and the law's keys at the law's defaults."""
    from controllers.config import ControlConfig

    raw = yaml.safe_load((SCENARIO_DIR / f"{name}.yaml").read_text(encoding="utf-8"))
    s = load_scenario(name)
    data = scenario_to_dict(s)
    assert set(raw) == set(data)
    for section in data:
        if section == "control":
            assert _without_none(raw[section]) == data[section]
        elif isinstance(data[section], dict):
            assert raw[section] == data[section], section
    defaults = ControlConfig(law=s.control.law, station_keeping=s.control.station_keeping)
    assert s.control == defaults


@pytest.mark.parametrize("name", available_scenarios())
def test_round_trip_every_scenario(name):
    s = load_scenario(name)
    data = scenario_to_dict(s)
    assert scenario_from_dict(data) == s
    assert scenario_from_dict(yaml.safe_load(yaml.safe_dump(data))) == s
    assert scenario_from_dict(json.loads(json.dumps(data))) == s


def test_contact_override():
    key, value = parse_override("contact.friction_coefficient=0.5")
    s = load_scenario("pd", {key: value})
    assert s.contact.friction_coefficient == 0.5
    assert s.contact.stiffness_n_m == 1000.0
    assert load_scenario("double", {key: value}).contact.friction_coefficient == 0.5
    with pytest.raises(ScenarioError, match=r"contact\.friction_coefficient: must be >= 0"):
        load_scenario("pd", {"contact.friction_coefficient": -1})
    # the tether's own: null (the default) is the net's; a number is checked as one
    assert load_scenario("pd").contact.tether_friction_coefficient is None
    assert load_scenario("pd", {"contact.tether_friction_coefficient": 0}
                         ).contact.tether_friction_coefficient == 0.0
    with pytest.raises(ScenarioError, match=r"contact\.tether_friction_coefficient: must be >= 0"):
        load_scenario("pd", {"contact.tether_friction_coefficient": -0.1})
    with pytest.raises(ScenarioError, match=r"contact\.tether_friction_coefficient: expected a "
                       r"number, got str"):
        load_scenario("pd", {"contact.tether_friction_coefficient": "low"})


def test_target_overrides():
    key, value = parse_override("target.position_m=[0,0,-30]")
    assert (key, value) == ("target.position_m", [0, 0, -30])
    s = load_scenario("free", {key: value})
    assert s.target.position_m == (0.0, 0.0, -30.0)
    assert s.target.orientation_rpy_deg == (0.0, 0.0, 59.4208)
    # setting a key of an absent target adds one, the other keys at their defaults
    added = load_scenario("double", {key: value}).target
    assert added == TargetParams(position_m=(0.0, 0.0, -30.0))
    # the whole section: null removes the target
    assert load_scenario("free", dict([parse_override("target=null")])).target is None
    with pytest.raises(ScenarioError, match=r"target\.position_m: expected a list of 3 numbers, got 2"):
        load_scenario("free", dict([parse_override("target.position_m=[0,0]")]))
    with pytest.raises(ScenarioError, match=r"target\.mass_kg: unknown key"):
        load_scenario("free", {"target.mass_kg": 9000})


def test_control_overrides():
    s = load_scenario("pd", dict([parse_override("control.pd.kp_rad_s_per_n=-1.0")]))
    assert s.control.law_config.kp_rad_s_per_n == -1.0
    assert s.control.law_config.t_ref_n == 20.0  # the rest of the file's section is kept
    s = load_scenario("double", {"control.law": "gain_scheduled",
                                 "control.station_keeping.trigger_drop_m": 0.5})
    assert s.control.law == "gain_scheduled" and s.control.station_keeping.trigger_drop_m == 0.5
    assert load_scenario("pd", {"control": None}).control is None
    with pytest.raises(ScenarioError) as info:
        load_scenario("pd", {"control.pd.nosuch": 1})
    assert info.value.key_path == "control.pd.nosuch"
    assert info.value.source.endswith("pd.yaml")
    with pytest.raises(ScenarioError, match=r"control\.\.law: unknown override key"):
        load_scenario("pd", {"control..law": "pd"})


def test_a_control_override_through_a_value_is_refused_not_lost():
    # control.law is a name in the file: a key below it cannot be set, and must not vanish
    with pytest.raises(ScenarioError, match=r"control\.law\.kp: control\.law is str 'pd', "
                       r"not a section: it has no key 'kp'"):
        load_scenario("pd", {"control.law.kp": "abc"})
    # a list takes a 0-based index, and the rest of the list is the file's
    s = load_scenario("open_loop", {"control.open_loop.segments.3.start_s": 22.0})
    segments = load_scenario("open_loop").control.law_config.segments
    assert s.control.law_config.segments[3].start_s == 22.0
    assert s.control.law_config.segments[:3] == segments[:3]
    assert s.control.law_config.segments[4:] == segments[4:]
    for index in ("5", "x", "-1"):
        with pytest.raises(ScenarioError, match=r"control\.open_loop\.segments is a list of 5: "
                           r"expected an index 0-4, got '" + index + "'"):
            load_scenario("open_loop", {f"control.open_loop.segments.{index}.start_s": 1.0})
    # the value set is validated as a value of the file would be
    with pytest.raises(ScenarioError, match=r"control\.open_loop\.segments\[3\]\.start_s: "
                       r"must be >= 0"):
        load_scenario("open_loop", {"control.open_loop.segments.3.start_s": -1.0})


@pytest.mark.parametrize("name", ["../d1/center", "/tmp/abs", "", " ", "..", ".", "a\\b"])
def test_a_name_that_is_not_a_plain_file_name_is_refused(name):
    # the name is the run's output folder: a path in it would write outside --out
    with pytest.raises(ScenarioError, match=r"name: must be a plain file name"):
        load_scenario("center", {"name": name})
    assert load_scenario("center", {"name": "my run-2.b"}).name == "my run-2.b"


def test_durations_and_samples_fall_on_whole_time_steps():
    with pytest.raises(ScenarioError, match=r"simulation\.output_interval_s: must be a whole "
                       r"number of time steps"):
        load_scenario("double", {"simulation.output_interval_s": 0.0015})
    with pytest.raises(ScenarioError, match=r"simulation\.duration_s: must be a whole number"):
        load_scenario("double", {"simulation.time_step_s": 0.15, "simulation.duration_s": 0.2,
                                 "simulation.output_interval_s": 0.15})
    # samples that miss the end are allowed (a short trial run), and said
    short = load_scenario("double", {"simulation.duration_s": 0.01})
    assert short.simulation.sampling_warning() == (
        "simulation.output_interval_s (0.05 s) does not divide the run (0.01 s): the last "
        "sample, which the figures at the end read, is at t = 0 s")
    assert load_scenario("double", {"simulation.duration_s": 0.12}).simulation \
        .sampling_warning().endswith("is at t = 0.1 s")
    assert load_scenario("double").simulation.sampling_warning() is None
    # what rounding leaves of a whole number (0.3 / 0.1 = 2.9999999999999996) is one
    s = load_scenario("double", {"simulation.time_step_s": 0.1, "simulation.duration_s": 0.3,
                                 "simulation.output_interval_s": 0.1})
    assert s.simulation.steps == 3


def test_counts_past_any_use_are_refused_not_a_traceback():
    big = 10**400
    with pytest.raises(ScenarioError, match=r"simulation\.substeps: must be <= 2147483647"):
        load_scenario("double", {"simulation.substeps": big})
    with pytest.raises(ScenarioError, match=r"control\.pd\.tethers_on_drum: must be <= "):
        load_scenario("pd", {"control.pd.tethers_on_drum": big})
    with pytest.raises(ScenarioError, match=r"control\.pd\.kp_rad_s_per_n: must be finite"):
        load_scenario("pd", {"control.pd.kp_rad_s_per_n": big})


def test_rates_the_motor_or_law_would_clamp_are_refused():
    with pytest.raises(ScenarioError, match=r"winch\.commanded_rate_rad_s: must be within "
                       r"\+-max_rate_rad_s \(200\.0\)"):
        load_scenario("center", {"winch.mode": "velocity", "winch.commanded_rate_rad_s": -1000})
    # the pd lead-in's 20 rad/s is 1.04 m/s on the drum; 50 rad/s would be 2.6 m/s in
    with pytest.raises(ScenarioError, match=r"control\.pd\.lead_in\[3\]\.rate_rad_s: 50 rad/s "
                       r"on the drum \(r_w \+ r_t = 0\.052 m\) reels in 2\.6 m/s, beyond "
                       r"limits\.max_spool_in_m_s"):
        load_scenario("pd", {"control.pd.lead_in.3.rate_rad_s": 50})
    with pytest.raises(ScenarioError, match=r"control\.open_loop\.segments\[1\]\.spool_rate_m_s: "
                       r"pays out 6 m/s"):
        load_scenario("open_loop", {"control.open_loop.segments.1.spool_rate_m_s": 6})
    # raising the limit lets the same rate through
    assert load_scenario("pd", {"control.pd.lead_in.3.rate_rad_s": 50,
                                "control.pd.limits.max_spool_in_m_s": 3.0})


@pytest.mark.parametrize("text, reason", [
    ("[1, 2]: 3", "a key must be a name, got a sequence"),
    ("net: {side_length_m: 22, {a: 1}: 1}", "a key must be a name, got a mapping"),
])
def test_a_key_that_is_not_a_name_is_invalid_yaml(tmp_path, text, reason):
    with pytest.raises(ScenarioError, match=r":1: invalid YAML: " + reason):
        load_scenario(write(tmp_path, text + "\n"))


def test_yaml_merge_keys_merge_and_may_be_overridden(tmp_path):
    text = "base: &b {side_length_m: 12, mesh_length_m: 2}\n"
    s = load_scenario(write(tmp_path, "net: {<<: {side_length_m: 12, mesh_length_m: 2}}\n"))
    assert (s.net.side_length_m, s.net.mesh_length_m) == (12.0, 2.0)
    s = load_scenario(write(tmp_path, "net: {<<: {side_length_m: 12, mesh_length_m: 2}, "
                                      "side_length_m: 10}\n"))
    assert (s.net.side_length_m, s.net.mesh_length_m) == (10.0, 2.0)
    with pytest.raises(ScenarioError, match=r"base: unknown key"):
        load_scenario(write(tmp_path, text + "net: *b\n"))


def test_a_urdf_override_is_relative_to_where_it_was_typed(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    urdf = tmp_path / "my.urdf"
    urdf.write_text((Path(__file__).parents[1] / "tethered_net_sim" / "targets"
                     / "zenit2.urdf").read_text())
    assert load_scenario("free", {"target.urdf": "my.urdf"}).target.urdf == str(urdf)
    assert load_scenario("free", {"target": {"urdf": "./my.urdf"}}).target.urdf == str(urdf)
    assert load_scenario("free", {"target.urdf": "zenit2"}).target.urdf == "zenit2"


def test_a_scenario_file_of_any_extension_reads_as_a_yaml_one(tmp_path):
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "my.urdf").write_text("x")
    for name in ("run.yaml", "run.txt"):
        s = load_scenario(write(tmp_path, "target: {urdf: sub/my.urdf}\n", name))
        assert s.name == "run"
        assert s.target.urdf == str(tmp_path / "sub" / "my.urdf")


def test_a_directory_is_not_a_scenario(tmp_path):
    with pytest.raises(ScenarioError, match=r"is a directory, not a scenario file"):
        load_scenario(tmp_path)


# ---------------------------------------------- refusals a mutation audit found untested

def test_a_negative_release_time_is_refused():
    """release_s: None holds to the end, a time >= 0 releases then; -0.5 s is neither (the
    ROS node has its own check, which is not this one)."""
    with pytest.raises(ControllerConfigError) as err:
        control_config_from_dict({"law": "pd", "station_keeping": {"release_s": -0.5}})
    assert err.value.key_path == "control.station_keeping.release_s"
    assert "must be >= 0" in err.value.reason
    assert control_config_from_dict(
        {"law": "pd", "station_keeping": {"release_s": 0.0}}).station_keeping.release_s == 0.0


def test_a_gain_stage_that_changes_no_gain_is_refused():
    """A stage with a condition but no gain would fire and change nothing: refused."""
    with pytest.raises(ControllerConfigError) as err:
        GainStage(chaser_drop_m=0.25)
    assert err.value.key_path == "kp_rad_s_per_n"
    assert "at least one of" in err.value.reason


def test_a_lead_in_segment_may_not_start_at_the_pd_start():
    """The lead-in runs before the PD law takes over: a segment starting at pd_start_s
    itself would never run; refused (strictly before)."""
    lead_in = (ProfileSegment(0.0, "free"), ProfileSegment(10.0, "locked"))
    assert PDConfig(lead_in=lead_in, pd_start_s=10.001).pd_start_s == 10.001
    with pytest.raises(ControllerConfigError) as err:
        PDConfig(lead_in=lead_in, pd_start_s=10.0)
    assert err.value.key_path == "lead_in[1].start_s"
    assert "must be < pd_start_s" in err.value.reason


def test_a_station_keeping_period_off_the_time_step_is_refused():
    """Both control periods must be whole time steps (the ROS graph keys ticks off stamps);
    the law's period is tested elsewhere, the keeper's here: 0.1005 s at dt = 1 ms."""
    with pytest.raises(ScenarioError) as err:
        load_scenario("gain_scheduled_station_keeping",
                      {"control.station_keeping.period_s": 0.1005})
    assert err.value.key_path == "control.station_keeping.period_s"
    assert "whole number of time steps" in str(err.value)
