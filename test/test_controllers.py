"""Control laws of thesis Chapter 4 (package `controllers`), driven with scripted measurements.

Exact float equality is asserted wherever the law and the test do the same
operations; where the test states a value by hand (e.g. 16.4 rad/s) a 1e-9
rad/s tolerance covers the round-off of the few float operations on O(10) values.
"""

from __future__ import annotations

import dataclasses
import math

import pytest
import yaml

import controllers as C
from controllers import (ControlConfig, ControllerConfigError, FreeWinch, GainScheduled,
                         GainScheduledConfig, GainStage, Measurement, OpenLoop, OpenLoopConfig,
                         PDConfig, PDTension, ProfileSegment, SpoolLimits, StationKeeping,
                         StationKeepingConfig, WinchCommand, control_config_from_dict, make_law,
                         make_station_keeping)

R_M = 0.052                 # thesis winch effective radius r_w + r_t
MAX_IN = 2.0 / R_M          # 38.46 rad/s
MAX_OUT = -5.0 / R_M        # -96.15 rad/s
HAND_TOL = 1e-9             # see module docstring


def meas(t: float, *, torque: float = 0.0, length: float = 40.0, z: float = 0.0,
         lengths: tuple[float, ...] | None = None) -> Measurement:
    lengths = (length, length) if lengths is None else lengths
    return Measurement(
        time_s=t, tether_length_m=lengths, tether_rate_m_s=(0.0,) * len(lengths),
        winch_angle_rad=0.0, winch_rate_rad_s=0.0, winch_torque_n_m=torque,
        chaser_position_m=(0.0, 0.0, z), chaser_velocity_m_s=(0.0, 0.0, 0.0),
        chaser_acceleration_m_s2=(0.0, 0.0, 0.0))


def torque_for(tension_n: float, cfg: PDConfig = PDConfig()) -> float:
    """Winch torque whose Eq 4.3 estimate is ``tension_n``."""
    return tension_n * cfg.tethers_on_drum * R_M


# --------------------------------------------------------------------------- interface

def test_spool_limits_clamp_to_thesis_speeds():
    limits = SpoolLimits()
    assert limits.clamp_rate_rad_s(10.0, R_M) == (10.0, False)
    assert limits.clamp_rate_rad_s(40.0, R_M) == (2.0 / R_M, True)
    assert limits.clamp_rate_rad_s(-200.0, R_M) == (-5.0 / R_M, True)
    assert limits.clamp_rate_rad_s(2.0 / R_M, R_M) == (2.0 / R_M, False)   # the bound itself


def test_winch_command_rejects_rate_outside_velocity_mode():
    with pytest.raises(ValueError):
        WinchCommand("free", 1.0, "free", False)
    with pytest.raises(ValueError):
        WinchCommand("velocity", math.nan, "pd", True)


# --------------------------------------------------------------------------- open loop

@pytest.mark.parametrize("t, mode, spool_rate, phase, closing", [
    (0.0, "free", None, "free_deployment", False),
    (14.9, "free", None, "free_deployment", False),
    (15.0, "velocity", 2.5, "spool_out", False),
    (17.9, "velocity", 2.5, "spool_out", False),
    (18.0, "velocity", 1.0, "spool_out", False),
    (23.9, "velocity", 1.0, "spool_out", False),
    (24.0, "velocity", -1.5, "closure", True),
    (56.9, "velocity", -1.5, "closure", True),
    (57.0, "locked", None, "locked", True),
    (120.0, "locked", None, "locked", True),
])
def test_open_loop_segments_and_boundaries(t, mode, spool_rate, phase, closing):
    law = OpenLoop(OpenLoopConfig(), R_M)
    cmd = law.update(meas(t))
    omega = 0.0 if spool_rate is None else -spool_rate / R_M     # Eq 4.2, > 0 reels in
    assert cmd == WinchCommand(mode, omega, phase, closing)
    assert law.state()["clamped"] is False


def test_open_loop_boundary_reached_by_summed_periods():
    """The runner's clock is k additions of 0.1 s: 150 of them give 14.99999999999996 s."""
    law = OpenLoop(OpenLoopConfig(), R_M)
    t = 0.0
    for _ in range(150):
        t += law.period_s
    assert t != 15.0
    assert law.update(meas(t)).mode == "velocity"


def test_open_loop_segment_over_limits_is_refused_in_m_s():
    # a tether rate the law would clamp at every tick is a mistake in the profile
    for rate, limit in ((6.0, "max_spool_out_m_s"), (-3.0, "max_spool_in_m_s")):
        with pytest.raises(ControllerConfigError, match=r"segments\[1\]\.spool_rate_m_s: .* "
                           r"beyond limits\." + limit):
            OpenLoopConfig(segments=(ProfileSegment(0.0, "free"), ProfileSegment(
                1.0, "velocity", spool_rate_m_s=rate)))
    OpenLoopConfig(segments=(ProfileSegment(0.0, "velocity", spool_rate_m_s=5.0),
                             ProfileSegment(1.0, "velocity", spool_rate_m_s=-2.0)))


def test_open_loop_segment_over_limits_is_clamped_and_reported():
    # in rad/s the config cannot know the drum (the scenario refuses these; the law clamps)
    cfg = OpenLoopConfig(segments=(
        ProfileSegment(0.0, "velocity", rate_rad_s=-6.0 / R_M, phase="spool_out"),
        ProfileSegment(1.0, "velocity", rate_rad_s=3.0 / R_M, phase="closure", closing=True),
        ProfileSegment(2.0, "velocity", rate_rad_s=20.0, phase="closure", closing=True)))
    law = OpenLoop(cfg, R_M)
    assert law.update(meas(0.0)).rate_rad_s == -5.0 / R_M
    assert law.state()["clamped"] is True
    assert law.update(meas(1.0)).rate_rad_s == 2.0 / R_M
    assert law.state()["clamped"] is True
    assert law.update(meas(2.0)).rate_rad_s == 20.0
    assert law.state()["clamped"] is False


# --------------------------------------------------------------------------- PD

def test_pd_lead_in_follows_the_thesis_schedule():
    law = PDTension(PDConfig(), R_M)
    expected = {0.0: ("free", 0.0), 15.0: ("velocity", -2.5 / R_M),
                18.0: ("velocity", -1.0 / R_M), 24.0: ("velocity", 20.0),
                33.9: ("velocity", 20.0), 34.0: ("velocity", None)}
    for t, (mode, omega) in expected.items():
        cmd = law.update(meas(t, torque=torque_for(20.0)))
        assert cmd.mode == mode
        if omega is not None:
            assert cmd.rate_rad_s == omega
    assert cmd.phase == "pd" and cmd.closing
    assert law.update(meas(24.0)).phase == "closure_lead_in"


def test_pd_law_matches_eq_4_4_by_hand():
    law = PDTension(PDConfig(), R_M)
    # T:   10 -> 12 -> 12 -> 25 N, from pd_start on (dt = 0.1 s, Kp = -2, Kd = 0.02)
    # 1st: -2 (10 - 20) + 0                 = 20
    # 2nd: -2 (12 - 20) + 0.02 * 2 / 0.1    = 16.4
    # 3rd: -2 (12 - 20) + 0                 = 16
    # 4th: -2 (25 - 20) + 0.02 * 13 / 0.1   = -7.4
    for k, (tension, omega) in enumerate([(10.0, 20.0), (12.0, 16.4), (12.0, 16.0),
                                          (25.0, -7.4)]):
        cmd = law.update(meas(34.0 + 0.1 * k, torque=torque_for(tension)))
        assert cmd.mode == "velocity" and cmd.phase == "pd" and cmd.closing
        assert cmd.rate_rad_s == pytest.approx(omega, abs=HAND_TOL)
        assert law.state()["tension_n"] == pytest.approx(tension, abs=HAND_TOL)
        assert law.state()["clamped"] is False


def test_pd_first_call_has_no_derivative_kick_and_lead_in_updates_t_prev():
    # first call ever: dT = 0 even though T is far from 0
    law = PDTension(PDConfig(pd_start_s=0.0, lead_in=()), R_M)
    assert law.update(meas(0.0, torque=torque_for(15.0))).rate_rad_s == pytest.approx(
        10.0, abs=HAND_TOL)
    # lead-in calls carry T_prev into the first PD call: 15 -> 15 gives no D term
    law = PDTension(PDConfig(), R_M)
    law.update(meas(33.9, torque=torque_for(15.0)))
    assert law.update(meas(34.0, torque=torque_for(15.0))).rate_rad_s == pytest.approx(
        10.0, abs=HAND_TOL)


def test_pd_output_is_clamped_to_spool_limits():
    law = PDTension(PDConfig(), R_M)
    cmd = law.update(meas(34.0, torque=0.0))       # Kp (0 - 20) = 40 rad/s > 38.46
    assert cmd.rate_rad_s == MAX_IN
    assert law.state()["raw_rate_rad_s"] == 40.0
    assert law.state()["clamped"] is True
    # -2 (100 - 20) + 0.02 * 100 / 0.1 = -140 rad/s < -96.15
    cmd = law.update(meas(34.1, torque=torque_for(100.0)))
    assert cmd.rate_rad_s == MAX_OUT
    assert law.state()["clamped"] is True


def test_pd_tension_estimate_uses_tethers_on_drum():
    one = PDTension(PDConfig(tethers_on_drum=1), R_M)
    two = PDTension(PDConfig(), R_M)
    m = meas(34.0, torque=1.04)
    one.update(m)
    two.update(m)
    assert one.state()["tension_n"] == 1.04 / R_M
    assert two.state()["tension_n"] == 1.04 / (2 * R_M)


def test_pd_reset_forgets_tension_history():
    law = PDTension(PDConfig(), R_M)
    law.update(meas(34.0, torque=torque_for(10.0)))
    law.reset()
    assert law.update(meas(34.0, torque=torque_for(12.0))).rate_rad_s == pytest.approx(
        16.0, abs=HAND_TOL)


# --------------------------------------------------------------------------- gain scheduling

def gs_law(**kw) -> GainScheduled:
    law = GainScheduled(GainScheduledConfig(**kw), R_M)
    law.update(meas(0.0, z=0.0, length=2.0))   # first call: z reference 0; short tether ignored
    return law


def test_gain_schedule_not_armed_during_lead_in():
    law = gs_law()
    law.update(meas(30.0, z=-1.0, length=10.0))
    assert law.state()["stages_fired"] == []
    law.update(meas(34.0, z=-1.0, length=10.0))
    assert law.state()["stages_fired"] == [0, 1, 2]


def test_gain_schedule_chaser_drop_fires_at_exactly_0_25_m():
    law = gs_law()
    law.update(meas(34.0, z=-0.2499, torque=torque_for(10.0)))
    assert law.state()["stages_fired"] == []
    assert law.state()["kp_rad_s_per_n"] == -2.0
    cmd = law.update(meas(34.1, z=-0.25, torque=torque_for(10.0)))
    assert law.state()["stages_fired"] == [0] and law.state()["stage"] == 0
    assert cmd.rate_rad_s == pytest.approx(-1.0 * (10.0 - 20.0), abs=HAND_TOL)   # Kp = -1
    # latched: the chaser coming back does not undo it
    law.update(meas(34.2, z=0.0, torque=torque_for(10.0)))
    assert law.state()["stages_fired"] == [0]


def test_gain_schedule_drop_is_relative_to_first_call():
    law = GainScheduled(GainScheduledConfig(), R_M)
    law.update(meas(0.0, z=10.0))
    law.update(meas(34.0, z=9.7501))
    assert law.state()["stages_fired"] == []
    law.update(meas(34.1, z=9.75))
    assert law.state()["stages_fired"] == [0]


def test_gain_schedule_tether_length_fires_below_36_m_and_latches():
    law = gs_law()
    law.update(meas(34.0, length=36.0))
    assert law.state()["stages_fired"] == []
    law.update(meas(34.1, lengths=(35.99, 36.5)))        # the longest tether counts
    assert law.state()["stages_fired"] == []
    # stage 1 alone (no chaser drop): its gains apply regardless of stage 0
    cmd = law.update(meas(34.2, length=35.99, torque=torque_for(12.0)))
    assert cmd.mode == "velocity" and cmd.closing
    assert law.state()["stages_fired"] == [1]
    assert (law.state()["kp_rad_s_per_n"], law.state()["kd_rad_per_n"]) == (-0.5, 0.01)
    assert law.state()["t_ref_n"] == 20.0
    # T 12 -> 12 N: -0.5 (12 - 20) = 4
    law.update(meas(34.3, length=35.99, torque=torque_for(12.0)))
    assert law.state()["rate_rad_s"] == pytest.approx(4.0, abs=HAND_TOL)
    law.update(meas(34.4, length=40.0))
    assert law.state()["stages_fired"] == [1]


def test_gain_schedule_full_thesis_sequence_and_resulting_rate():
    law = gs_law()
    law.update(meas(34.0, z=-0.25, length=37.0, torque=torque_for(20.0)))
    law.update(meas(34.1, z=-0.25, length=35.0, torque=torque_for(20.0)))
    assert law.state()["stages_fired"] == [0, 1]
    # T_ref 5 N from L_t < 33 m, Kp/Kd kept from stage 1: -0.5 (8 - 5) + 0.01 * (8 - 20) / 0.1
    cmd = law.update(meas(34.2, z=-0.25, length=32.9, torque=torque_for(8.0)))
    assert law.state()["stages_fired"] == [0, 1, 2] and law.state()["stage"] == 2
    assert (law.state()["kp_rad_s_per_n"], law.state()["kd_rad_per_n"],
            law.state()["t_ref_n"]) == (-0.5, 0.01, 5.0)
    assert cmd.rate_rad_s == pytest.approx(-1.5 - 1.2, abs=HAND_TOL)


def test_gain_schedule_later_stage_overrides_earlier_one():
    schedule = (GainStage(chaser_drop_m=0.1, kp_rad_s_per_n=-1.0, t_ref_n=10.0),
                GainStage(chaser_drop_m=0.1, kp_rad_s_per_n=-0.25))
    law = gs_law(schedule=schedule)
    law.update(meas(34.0, z=-0.1))
    assert law.state()["stages_fired"] == [0, 1]
    assert (law.state()["kp_rad_s_per_n"], law.state()["t_ref_n"]) == (-0.25, 10.0)
    schedule = (schedule[1], schedule[0])              # reversed: the other one wins
    law = gs_law(schedule=schedule)
    law.update(meas(34.0, z=-0.1))
    assert law.state()["kp_rad_s_per_n"] == -1.0


# --------------------------------------------------------------------------- station keeping

def test_station_keeping_triggers_latches_and_releases():
    sk = StationKeeping(StationKeepingConfig(release_s=60.0))
    assert sk.update(meas(0.0, z=0.0)) is False
    assert sk.update(meas(50.0, z=-0.2499)) is False
    assert sk.update(meas(50.1, z=-0.25)) is True
    assert sk.state()["triggered_at_s"] == 50.1
    assert sk.update(meas(50.2, z=0.0)) is True        # held chaser stops dropping: latched
    assert sk.update(meas(59.9, z=0.0)) is True
    assert sk.update(meas(60.0, z=-1.0)) is False
    assert sk.update(meas(70.0, z=-1.0)) is False


def test_station_keeping_without_release_holds_to_the_end():
    sk = StationKeeping(StationKeepingConfig())
    sk.update(meas(0.0, z=5.0))
    assert sk.update(meas(40.0, z=4.75)) is True
    assert sk.update(meas(1e4, z=5.0)) is True
    sk.reset()
    assert sk.update(meas(0.0, z=4.75)) is False       # new reference after reset


# --------------------------------------------------------------------------- set_config at run time

def test_pd_set_config_takes_effect_on_next_update_and_keeps_t_prev():
    law = PDTension(PDConfig(), R_M)
    law.update(meas(34.0, torque=torque_for(10.0)))
    law.set_config(dataclasses.replace(PDConfig(), kp_rad_s_per_n=-1.0, kd_rad_per_n=0.0))
    cmd = law.update(meas(34.1, torque=torque_for(12.0)))
    assert cmd.rate_rad_s == pytest.approx(8.0, abs=HAND_TOL)
    law.set_config(dataclasses.replace(PDConfig(), kp_rad_s_per_n=0.0, kd_rad_per_n=0.01))
    cmd = law.update(meas(34.2, torque=torque_for(14.0)))   # dT from the kept T_prev = 12
    assert cmd.rate_rad_s == pytest.approx(0.2, abs=HAND_TOL)


def test_gain_scheduled_set_config_keeps_latches():
    law = gs_law()
    law.update(meas(34.0, z=-0.25, torque=torque_for(10.0)))
    schedule = (GainStage(chaser_drop_m=0.25, kp_rad_s_per_n=-0.1),)
    law.set_config(GainScheduledConfig(schedule=schedule))
    law.update(meas(34.1, z=0.0, torque=torque_for(10.0)))
    assert law.state()["stages_fired"] == [0]
    assert law.state()["kp_rad_s_per_n"] == -0.1


def test_open_loop_and_station_keeping_set_config():
    law = OpenLoop(OpenLoopConfig(), R_M)
    assert law.update(meas(10.0)).mode == "free"
    law.set_config(OpenLoopConfig(segments=(ProfileSegment(0.0, "locked"),)))
    assert law.update(meas(10.1)).mode == "locked"
    with pytest.raises(TypeError):
        law.set_config(PDConfig())
    sk = StationKeeping(StationKeepingConfig())
    sk.update(meas(0.0, z=0.0))
    sk.update(meas(1.0, z=-0.25))
    sk.set_config(StationKeepingConfig(release_s=2.0))
    assert sk.update(meas(1.9)) is True and sk.update(meas(2.0)) is False


# --------------------------------------------------------------------------- config

def test_defaults_are_the_thesis_values():
    ol = OpenLoopConfig()
    assert ol.period_s == 0.1
    assert ol.limits == SpoolLimits(max_spool_out_m_s=5.0, max_spool_in_m_s=2.0)
    assert [(s.start_s, s.mode, s.spool_rate_m_s, s.phase, s.closing) for s in ol.segments] == [
        (0.0, "free", None, "free_deployment", False),
        (15.0, "velocity", 2.5, "spool_out", False),
        (18.0, "velocity", 1.0, "spool_out", False),
        (24.0, "velocity", -1.5, "closure", True),
        (57.0, "locked", None, "locked", True)]
    pd = PDConfig()
    assert (pd.t_ref_n, pd.kp_rad_s_per_n, pd.kd_rad_per_n) == (20.0, -2.0, 0.02)   # Table 4.2
    assert (pd.period_s, pd.pd_start_s, pd.tethers_on_drum) == (0.1, 34.0, 2)
    assert pd.lead_in[:3] == ol.segments[:3]
    assert pd.lead_in[3] == ProfileSegment(24.0, "velocity", rate_rad_s=20.0,
                                           phase="closure_lead_in", closing=True)
    gs = GainScheduledConfig()
    assert [(s.chaser_drop_m, s.tether_length_below_m, s.kp_rad_s_per_n, s.kd_rad_per_n,
             s.t_ref_n) for s in gs.schedule] == [(0.25, None, -1.0, 0.02, None),
                                                  (None, 36.0, -0.5, 0.01, None),
                                                  (None, 33.0, None, None, 5.0)]
    sk = StationKeepingConfig()
    assert (sk.period_s, sk.trigger_drop_m, sk.release_s) == (0.1, 0.25, None)


def test_control_config_from_yaml_and_round_trip():
    cc = control_config_from_dict(yaml.safe_load("""
        law: gain_scheduled
        gain_scheduled:
          t_ref_n: 15
          schedule:
            - {tether_length_below_m: 30, t_ref_n: 2}
        station_keeping: {release_s: 100}
    """))
    assert cc.law == "gain_scheduled"
    assert cc.law_config == GainScheduledConfig(
        t_ref_n=15.0, schedule=(GainStage(tether_length_below_m=30.0, t_ref_n=2.0),))
    assert cc.station_keeping == StationKeepingConfig(release_s=100.0)
    assert isinstance(cc.law_config.t_ref_n, float)
    for c in (cc, ControlConfig("open_loop"), ControlConfig("pd"), ControlConfig("free")):
        assert control_config_from_dict(yaml.safe_load(yaml.safe_dump(c.to_dict()))) == c


def test_control_config_defaults_and_factory():
    assert control_config_from_dict(None) == ControlConfig("free", None, None)
    assert control_config_from_dict({"law": "pd", "station_keeping": None}).station_keeping is None
    assert control_config_from_dict({"law": "pd"}).law_config == PDConfig()
    for law, cls in [("free", FreeWinch), ("open_loop", OpenLoop), ("pd", PDTension),
                     ("gain_scheduled", GainScheduled)]:
        obj = make_law(ControlConfig(law), R_M)
        assert type(obj) is cls and obj.period_s == 0.1
    assert FreeWinch().update(meas(30.0)) == WinchCommand("free", 0.0, "free", False)
    assert make_station_keeping(ControlConfig("pd")) is None
    sk = ControlConfig("pd", station_keeping=StationKeepingConfig())
    assert isinstance(make_station_keeping(sk), StationKeeping)


@pytest.mark.parametrize("control, key_path, reason", [
    ({"law": "pd", "pd": {"kp": -2.0}}, "control.pd.kp", "unknown key"),
    ({"law": "pd", "pd": {"limits": {"max_in": 1}}}, "control.pd.limits.max_in", "unknown key"),
    ({"law": "pd", "bogus": 1}, "control.bogus", "unknown key"),
    ({"law": "pd", "pd": {"t_ref_n": math.nan}}, "control.pd.t_ref_n", "finite"),
    ({"law": "pd", "pd": {"kd_rad_per_n": math.inf}}, "control.pd.kd_rad_per_n", "finite"),
    ({"law": "pd", "pd": {"kp_rad_s_per_n": True}}, "control.pd.kp_rad_s_per_n",
     "expected a number, got bool"),
    ({"law": "pd", "pd": {"t_ref_n": "20"}}, "control.pd.t_ref_n", "expected a number, got str"),
    ({"law": "pd", "pd": {"period_s": 0.0}}, "control.pd.period_s", "must be > 0"),
    ({"law": "pd", "pd": {"tethers_on_drum": 0}}, "control.pd.tethers_on_drum", "must be >= 1"),
    ({"law": "pd", "pd": {"pd_start_s": 20.0}}, "control.pd.lead_in[3].start_s",
     "must be < pd_start_s"),
    ({"law": "gain_scheduled", "gain_scheduled": {"schedule": [
        {"chaser_drop_m": 0.25, "kp_rad_s_per_n": -1.0},
        {"tether_length_below_m": 36.0, "kp_rad_s_per_n": math.nan}]}},
     "control.gain_scheduled.schedule[1].kp_rad_s_per_n", "finite"),
    ({"law": "gain_scheduled", "gain_scheduled": {"schedule": [
        {"chaser_drop_m": 0.25, "tether_length_below_m": 36.0, "t_ref_n": 1.0}]}},
     "control.gain_scheduled.schedule[0].tether_length_below_m", "exactly one of"),
    ({"law": "gain_scheduled", "gain_scheduled": {"schedule": [{"chaser_drop_m": -0.25,
                                                                "t_ref_n": 1.0}]}},
     "control.gain_scheduled.schedule[0].chaser_drop_m", "must be > 0"),
    ({"law": "open_loop", "open_loop": {"segments": [
        {"start_s": 0, "mode": "free"}, {"start_s": 10, "mode": "locked"},
        {"start_s": 10, "mode": "free"}]}},
     "control.open_loop.segments[2].start_s", "must be greater than"),
    ({"law": "open_loop", "open_loop": {"segments": [{"start_s": 1, "mode": "free"}]}},
     "control.open_loop.segments[0].start_s", "must start at 0"),
    ({"law": "open_loop", "open_loop": {"segments": [
        {"start_s": 0, "mode": "velocity", "spool_rate_m_s": 1.0, "rate_rad_s": 20.0}]}},
     "control.open_loop.segments[0].spool_rate_m_s", "exactly one of"),
    ({"law": "open_loop", "open_loop": {"segments": [{"start_s": 0, "mode": "velocity"}]}},
     "control.open_loop.segments[0].mode", "exactly one of"),
    ({"law": "open_loop", "open_loop": {"segments": [
        {"start_s": 0, "mode": "locked", "rate_rad_s": 20.0}]}},
     "control.open_loop.segments[0].rate_rad_s", "not allowed"),
    ({"law": "open_loop", "open_loop": {"segments": [{"start_s": 0, "mode": "spin"}]}},
     "control.open_loop.segments[0].mode", "must be one of"),
    ({"law": "open_loop", "open_loop": {"segments": [{"start_s": 0, "mode": "free",
                                                      "closing": 1}]}},
     "control.open_loop.segments[0].closing", "expected true or false"),
    ({"law": "open_loop", "open_loop": {"segments": {"start_s": 0}}},
     "control.open_loop.segments", "expected a list"),
    ({"law": "pid"}, "control.law", "unknown law"),
    ({"law": "open_loop", "pd": {}}, "control.pd", "law is 'open_loop'"),
    ({"station_keeping": {"trigger_drop_m": 0.0}}, "control.station_keeping.trigger_drop_m",
     "must be > 0"),
    ([1, 2], "control", "expected a mapping"),
])
def test_config_errors_name_the_key(control, key_path, reason):
    with pytest.raises(ControllerConfigError) as err:
        control_config_from_dict(control)
    assert err.value.key_path == key_path
    assert reason in err.value.reason
    assert str(err.value) == f"{key_path}: {err.value.reason}"
    assert isinstance(err.value, ValueError)


def test_configs_built_in_python_are_validated_too():
    with pytest.raises(ControllerConfigError, match="kp_rad_s_per_n: must be finite"):
        PDConfig(kp_rad_s_per_n=math.nan)
    with pytest.raises(ControllerConfigError, match="max_spool_out_m_s: must be > 0"):
        SpoolLimits(max_spool_out_m_s=-5.0)
    with pytest.raises(ControllerConfigError, match="law_config"):
        ControlConfig("pd", OpenLoopConfig())


def test_no_ros_or_simulator_imports():
    import pathlib
    import re
    src = pathlib.Path(C.__file__).parent
    for path in src.glob("*.py"):
        imports = re.findall(r"^\s*(?:from|import)\s+([\w.]+)", path.read_text(), re.M)
        roots = {name.split(".")[0] for name in imports if not name.startswith(".")}
        assert roots <= {"__future__", "bisect", "collections", "dataclasses", "math",
                         "numbers", "typing"}, (path.name, roots)
