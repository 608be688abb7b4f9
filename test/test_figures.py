"""What a run is read out as: the capture figures and the deployment indices on scripted
series (each against the value read off the series by hand: they are pure functions of it),
an ensemble's statistics and a sweep's progress. The runs' own tests read these off long
runs, where e.g. the torque peak is positive and the reel-in rate never shows; these came
from a mutation audit (README, Verification)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from tethered_net_sim import sweep
from tethered_net_sim.capture import CaptureResult
from tethered_net_sim.deployment import PERIMETER_POINTS, deployment_indices, perimeter_point_rings
from tethered_net_sim.ensemble import EnsembleResult
from tethered_net_sim.scenario import load_scenario
from tethered_net_sim.simulation import Simulation


# ----------------------------------------------------------------------- capture figures
def _scripted():
    scenario = load_scenario("free")
    sim = scenario.simulation
    assert (sim.time_step_s, sim.output_interval_s, sim.samples_per_second) == (0.001, 0.05, 20)
    n = 101
    t = np.arange(n) * 0.05                                 # 0 .. 5 s
    z = np.full(n, 2.75)
    z[-1] = 2.5
    torque = np.zeros(n)
    torque[30], torque[60] = 2.0, -3.0                      # the peak |tau| is a negative one
    az = np.zeros(n)
    az[30], az[60] = 0.001, -0.004
    tension = np.zeros(n)
    tension[20] = 50.0                                      # the tension peak ...
    stretch = np.full(n, -1e-3)
    stretch[70] = 0.01                                      # ... is not the stretch peak
    rate = np.zeros(n)
    rate[10], rate[80] = 2.0, -1.5                          # 2 m/s out, 1.5 m/s in
    energy = np.full(n, 10.0)
    energy[40:50] = 11.0            # 1 J made at t = 2.0 s and gone again by 2.5 s
    series = {
        "time_s": t, "chaser_z_m": z, "tether_length_max_m": np.linspace(40.0, 30.0, n),
        "tether_rate_m_s": rate, "mouth_area_ratio": np.linspace(0.2, 0.9, n),
        "closing": (t >= 2.5).astype(float), "winch_torque_n_m": torque,
        "chaser_az_m_s2": az, "tether_max_tension_n": tension,
        "tether_excess_stretch": stretch, "winch_work_j": np.zeros(n),
        "energy_total_j": energy, "winch_rate_rad_s": np.zeros(n), "chaser_vz_m_s": np.zeros(n),
        "target_vx_m_s": np.zeros(n), "target_vy_m_s": np.full(n, 0.3),
        "target_vz_m_s": np.full(n, 0.4)}
    return CaptureResult(scenario=scenario, series=series, events=[], verdicts=None,
                         snapshots=[], first_contact_time_s=1.23, substep_counts=(0, 6, 2))


def test_the_torque_peak_figures_take_the_largest_magnitude_of_either_sign():
    """|tau| peaks at -3 N m (t = 3 s); the drum tension there is 3 / (r_w + r_t) by Eq. 4.3
    and the chaser's a_z the sample's. Exact: each is one division or one read."""
    r = _scripted()
    f = r.figures()
    lever = r.scenario.winch.radius_m + r.scenario.tether.radius_m
    assert f["winch_torque_peak_n_m"] == 3.0
    assert f["winch_torque_peak_time_s"] == 3.0
    assert f["drum_tension_at_torque_peak_n"] == 3.0 / lever
    assert f["chaser_az_at_torque_peak_m_s2"] == -0.004


def test_spool_rate_extremes_are_the_largest_pay_out_and_the_largest_reel_in():
    f = _scripted().figures()
    assert f["spool_rate_max_out_m_s"] == 2.0
    assert f["spool_rate_max_in_m_s"] == 1.5


def test_the_excess_stretch_time_is_when_the_stretch_peaks_not_the_tension():
    f = _scripted().figures()
    assert f["tether_excess_stretch_max"] == 0.01
    assert f["tether_excess_stretch_time_s"] == 3.5
    assert f["tether_tension_peak_n"] == 50.0


def test_the_1s_energy_figure_reads_samples_one_second_apart():
    """1 J made at 2.0 s and lost again before 2.5 s: the 0.05 s samples see it, and so do
    samples 1 s apart (0, 1, 2, ... s: 2.0 s falls in it); samples 2.5 s apart (every 50th,
    the steps per sample mistaken for the samples per second) miss it. 11 - 10 is exact."""
    f = _scripted().figures()
    assert f["energy_created_j"] == 1.0
    assert f["energy_created_1s_j"] == 1.0


def test_the_target_speed_at_the_end_is_the_norm_of_all_three_components():
    """(0, 0.3, 0.4) m/s -> 0.5 m/s, to rounding of the squares (1e-15)."""
    assert _scripted().figures()["target_speed_end_m_s"] == pytest.approx(0.5, rel=1e-15)


def test_mean_substeps_chaser_drift_and_the_mouth_figures():
    """6 steps at 1 substep and 2 at 2: mean 10 / 8 = 1.25. The chaser dropped from 2.75
    to 2.5 m. The mouth at first contact (1.23 s) is the 1.25 s sample's, at closure start
    the first closing sample's (2.5 s)."""
    r = _scripted()
    f = r.figures()
    area = r.series["mouth_area_ratio"]
    assert f["substeps_mean"] == 1.25
    assert f["chaser_dz_m"] == -0.25
    assert f["mouth_area_ratio_first_contact"] == area[25]
    assert f["mouth_area_ratio_closure_start"] == area[50]


# -------------------------------------------------------------------- deployment indices
@pytest.fixture(scope="module")
def double():
    scenario = load_scenario("double")
    with Simulation(scenario, 1.0) as sim:
        yield scenario, sim


def _series(n_tethers):
    n = 11
    t = np.arange(n) * 1.0
    area = np.array([0.1, 0.5, 0.9, 0.7, 0.6, 0.85, 0.4, 0.3, 0.3, 0.3, 0.2])
    s = {"t_s": t, "area_ratio": area,
         "distance_m": np.arange(n) * 3.0,                    # peak at 2 s: 6 m; end 30 m
         # plane at z = -22, capture distance 1 m: within it at or below -21 m, first at
         # exactly -21.0 (t = 4 s), then beyond the plane itself (t = 6 s)
         "corner_mass_min_z_m": np.array([0, -5, -10, -15, -21.0, -21.5, -23, -25, -25,
                                          -25, -25], float),
         "energy_total_j": np.linspace(9.4, 5.0, n), "winch_work_j": np.zeros(n)}
    for k in range(n_tethers):
        s[f"tether{k}_length_m"] = np.linspace(2.0, 40.0, n)
        tension = np.zeros(n)
        tension[3] = 12.0 + k                                  # the peak is mid-run
        tension[-1] = 1.0
        s[f"tether{k}_max_tension_n"] = tension
        s[f"tether{k}_rate_m_s"] = np.array([0, 1, 4, 2, 1, 1, 1, 0.5, 0.2, 0.1, 0.0])
    return s


def test_the_indices_read_the_series_where_they_say(double):
    """Peak 0.9 at 2 s, 6 m travelled then, 30 m at the end; a corner first within 1 m of
    the plane z = -22 m at 4 s (at -21.0 exactly: "within" includes the boundary; -23, beyond
    the plane itself, is not the first); each tether's tension index is its peak (12, 13 N),
    not its last value. Exact: each is a read or a sum of whole numbers."""
    scenario, sim = double
    i = deployment_indices(scenario, _series(sim.n_tethers), sim)
    assert (i["peak_area_ratio"], i["time_of_peak_s"]) == (0.9, 2.0)
    assert i["distance_at_peak_m"] == 6.0 and i["distance_at_end_m"] == 30.0
    assert i["first_corner_near_plane_s"] == 4.0
    assert [i[f"tether{k}_max_tension_n"] for k in range(sim.n_tethers)] == [12.0, 13.0]
    assert [i[f"tether{k}_max_spool_rate_m_s"] for k in range(sim.n_tethers)] == [4.0, 4.0]
    assert i["effective_period_s"] == 2.0          # 0.9 and 0.85 each held a second


def test_the_mass_ratio_is_the_readme_table(double):
    """M_CM / (M_net + M_CM + M_t,perim), README's table: 0.53 for single/double (the
    perimeter tether, 88 m at 17.5 g/m, counted), 0.73 for center (none). The table has two
    decimals: 0.005."""
    scenario, sim = double
    i = deployment_indices(scenario, _series(sim.n_tethers), sim)
    assert i["mass_ratio_cm_total"] == pytest.approx(0.53, abs=0.005)
    perimeter_kg = 88 * 1.0 * scenario.tether.linear_density_kg_m
    assert i["mass_ratio_cm_total"] == pytest.approx(
        3.0 / (sim.net.net_proper_mass_kg + 3.0 + perimeter_kg), rel=1e-12)
    center = load_scenario("center")
    with Simulation(center, 1.0) as csim:
        ci = deployment_indices(center, _series(csim.n_tethers), csim)
    assert ci["mass_ratio_cm_total"] == pytest.approx(0.73, abs=0.005)


def test_points_a_to_e_are_the_rings_nearest_their_places_on_the_perimeter(double):
    """Fig 3.3: A-E at 0, 0.1, ..., 0.4 of the perimeter from the corner (0, 0). Each is a
    perimeter ring of tether 0, and no other of its perimeter rings is nearer that place
    (counted in perimeter nodes)."""
    _, sim = double
    perim = list(sim.net.perimeter_nodes)
    ring_places = {perim.index(r): r for r in sim.routes[0].rings if r in perim}
    assert len(ring_places) >= 5
    points = perimeter_point_rings(sim)
    assert list(points) == list(PERIMETER_POINTS)
    for label, frac in PERIMETER_POINTS.items():
        place = frac * len(perim)
        node = points[label]
        assert node in ring_places.values(), label
        best = min(abs(p - place) for p in ring_places)
        assert abs(perim.index(node) - place) == best, label


# ------------------------------------------------------------------ ensembles and sweeps
def _member(change, figures, closure):
    return {"launch_change": change, "corner_mass_speed_m_s": 2.5, "figures": figures,
            "verdicts": {"closure": {"passed": closure}}, "final_state_digest": str(change),
            "wall_time_s": 0.0}


def test_summary_is_the_median_min_max_over_the_members_a_figure_is_defined_in():
    """Four members ran, one stopped. `dz` in all four: 1, 2, 10, 3 -> median 2.5 (the mean,
    4.0, is not it); `stage_s` defined (not None, not NaN) in two: 5 and 7 -> median 6 over
    2 members, not 4; verdict counts 1 passed, 2 failed, 1 undecided. Exact: the median of
    four floats is the mean of the middle two, no rounding."""
    members = [_member(0.0, {"dz": 1.0, "stage_s": 5.0}, True),
               _member(1e-9, {"dz": 2.0, "stage_s": None}, False),
               _member(-1e-9, {"dz": 10.0, "stage_s": math.nan}, False),
               _member(2e-9, {"dz": 3.0, "stage_s": 7.0}, None),
               {"launch_change": -2e-9, "corner_mass_speed_m_s": 2.5, "stopped": "pool"}]
    s = EnsembleResult("x", 1e-9, members).summary()
    assert s["figures"]["dz"] == {"median": 2.5, "min": 1.0, "max": 10.0, "members": 4}
    assert s["figures"]["stage_s"] == {"median": 6.0, "min": 5.0, "max": 7.0, "members": 2}
    assert s["verdicts"]["closure"] == {"passed": 1, "failed": 2, "undecided": 1}
    assert s["stopped"] == [{"launch_change": -2e-9, "reason": "pool"}]
    assert s["members"] == 5


SHORT = {"simulation.duration_s": 0.3}


def test_on_done_counts_the_runs_ended_so_far_whatever_order_they_end_in(monkeypatch):
    """`on_done(done, total, point, member)`: done is how many runs have ended when it is
    called. Worker processes end runs in any order; here the last run ends first (a
    stand-in for `run_each` that ends them in reverse, as imap_unordered may), and the
    counts must still read 1, 2, 3, 4 in call order, each with the member that ended."""
    def fake_run_one(scenario, kind=None):
        return ({"damping": scenario.net.damping_ratio}, {}, f"d{scenario.net.damping_ratio}",
                0.0)

    def reversed_run_each(work, items, jobs=1, on_done=None):
        out = [work(item) for item in items]
        for done, k in enumerate(reversed(range(len(items))), start=1):
            on_done(k, done, out[k])
        return out

    monkeypatch.setattr(sweep, "_run_one", fake_run_one)
    monkeypatch.setattr(sweep, "run_each", reversed_run_each)
    points = sweep.grid_points("double", [("net.damping_ratio", [0.05, 0.2])], SHORT)
    heard = []
    results = sweep.run_sweep(points, members=2, jobs=2,
                              on_done=lambda n, total, p, m: heard.append((n, total, p, m)))
    assert [n for n, *_ in heard] == [1, 2, 3, 4]
    assert all(total == 4 for _, total, *_ in heard)
    # the last run (point 1, member 1) ended first, and it is the one reported first
    assert heard[0][2] is points[1] and heard[0][3]["launch_change"] == 1e-9
    assert [m["figures"]["damping"] for r in results for m in r.members] == [0.05, 0.05, 0.2,
                                                                              0.2]
