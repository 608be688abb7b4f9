"""Deployment runs: reference check of the solver, thesis comparisons, the CLI."""
from __future__ import annotations

import json

import numpy as np
import pytest

from _ensemble import check_cli_writes_the_ensemble, check_samples_of_the_launch
from tethered_net_sim import kernels as K
from tethered_net_sim.cli import main
from tethered_net_sim.deployment import run_deployment
from tethered_net_sim.net_model import build_net
from tethered_net_sim.reference import explicit_step_numpy, run_free_net_reference
from tethered_net_sim.scenario import load_scenario
from tethered_net_sim.simulation import ENERGY_PARTS


@pytest.mark.parametrize("shift_m", [(0.0, 0.0), (40.0, -7.0)])
def test_a_flat_deployed_net_has_area_ratio_one(shift_m):
    """The mouth of a net laid out flat at its nominal mesh is L^2 exactly (1e-12: rounding),
    wherever it lies: a polygon left open by one edge is off by 1 % here and more away from
    the origin."""
    from tethered_net_sim.metrics import mouth_area_ratio
    from tethered_net_sim.net_model import nominal_node_xy, perimeter_order

    xy = nominal_node_xy(23, 1.0) + shift_m
    x = np.zeros((len(xy), 3))
    x[:, :2] = xy
    assert mouth_area_ratio(x, perimeter_order(23), 22.0) == pytest.approx(1.0, abs=1e-12)


def test_the_effective_period_holds_each_sample_to_the_next():
    """Time at or above the threshold, sample and hold: a sample counts until the next."""
    from tethered_net_sim.metrics import effective_period_s

    t = np.array([0.0, 1.0, 2.0, 3.0])
    assert effective_period_s(t, np.array([0.9, 0.9, 0.5, 0.5]), 0.8) == 2.0
    assert effective_period_s(t, np.array([0.5, 0.5, 0.5, 0.9]), 0.8) == 0.0
    assert effective_period_s(t, np.array([0.5, 0.8, 0.5, 0.9]), 0.8) == 1.0


def test_compiled_explicit_step_matches_plain_numpy():
    net = build_net(load_scenario("none", {"net.side_length_m": 6.0}))
    args = (1.0 / net.masses_kg, np.ascontiguousarray(net.thread_nodes[:, 0]),
            np.ascontiguousarray(net.thread_nodes[:, 1]), net.thread_rest_m,
            net.thread_stiffness_n_m, net.thread_damping_n_s_m)
    x_a, v_a = net.positions_m.copy(), net.velocities_m_s.copy()
    x_b, v_b = net.positions_m.copy(), net.velocities_m_s.copy()
    # 0.3 s at 20 us: long enough for the corner threads to snap taut
    K.explicit_spring_step(x_a, v_a, *args, np.zeros_like(x_a), 20e-6, 15000)
    for _ in range(15000):
        explicit_step_numpy(x_b, v_b, *args, 20e-6)
    assert np.abs(v_a).max() > 0.5
    np.testing.assert_allclose(x_a, x_b, rtol=0, atol=1e-9)
    np.testing.assert_allclose(v_a, v_b, rtol=0, atol=1e-7)


@pytest.mark.parametrize("step", ["compiled", "numpy"])
def test_the_reference_thread_never_pushes(step):
    """A thread stretched 1 mm but closing at 10 m/s: k s + c ds/dt = 1 - 10 N < 0, and a
    tension-only spring-damper gives no force at all (the damper may not push either). The
    run above never reaches this branch, so each twin is held to it here, exactly."""
    args = (np.array([1.0, 1.0]), np.array([0]), np.array([1]), np.array([1.0]),
            np.array([1000.0]), np.array([1.0]))
    x = np.array([[0.0, 0.0, 0.0], [1.001, 0.0, 0.0]])
    v = np.array([[5.0, 0.0, 0.0], [-5.0, 0.0, 0.0]])
    if step == "compiled":
        K.explicit_spring_step(x, v, *args, np.zeros_like(x), 1e-6, 1)
    else:
        explicit_step_numpy(x, v, *args, 1e-6)
    assert np.array_equal(v, [[5.0, 0.0, 0.0], [-5.0, 0.0, 0.0]])
    # and stretched while opening, it pulls: 1 + 10 N on 1 kg for 1 us
    v = np.array([[-5.0, 0.0, 0.0], [5.0, 0.0, 0.0]])
    x = np.array([[0.0, 0.0, 0.0], [1.001, 0.0, 0.0]])
    if step == "compiled":
        K.explicit_spring_step(x, v, *args, np.zeros_like(x), 1e-6, 1)
    else:
        explicit_step_numpy(x, v, *args, 1e-6)
    assert v[1, 0] == pytest.approx(5.0 - 11.0 * 1e-6, rel=1e-9)


@pytest.mark.parametrize("side_m", [8.0, 22.0])
def test_free_net_matches_small_step_explicit_reference(side_m):
    """The 1 ms XPBD step against explicit integration at 20 us of the same equations: peak
    mouth-area ratio and distance travelled at 20 s within 3 % (issue requirement)."""
    scenario = load_scenario("none", {"net.side_length_m": side_m})
    ref = run_free_net_reference(scenario, dt_s=20e-6)
    sim = run_deployment(scenario)
    peak_ref = ref["area_ratio"].max()
    assert sim.indices["peak_area_ratio"] == pytest.approx(peak_ref, rel=0.03)
    assert sim.indices["distance_at_end_m"] == pytest.approx(ref["distance_m"][-1], rel=0.03)
    # and the net really deployed: the check is not on a net that never opened
    assert peak_ref > 0.8


@pytest.mark.parametrize("side_m, substeps", [(22.0, 1), (8.0, 4)])
def test_free_net_loses_energy_as_the_reference_does(side_m, substeps):
    """The energy the free net loses is the threads' dampers' to take: a solve that lost more
    at its snaps than the dampers do (a projection is an inelastic impact) would show here.
    At every 0.05 s sample of 20 s the mechanical energy stays within 3 % of the launch
    energy of the 20 us explicit reference's, while the net loses 35 % (22 m) or 23 % (8 m).
    Measured 1.2 % on the thesis' 22 m net at the shipped 1 substep and 1.4 % on the 8 m net
    at 4 substeps. The 8 m net at 1 substep parts by up to 8 %: at 4.3 s all its threads
    snap taut at once, where the one-iteration solve's strain energy (from the tension it
    applied) dips by 5 % for a sample, and in the rebound after (README, verification)."""
    scenario = load_scenario("none", {"net.side_length_m": side_m,
                                      "simulation.substeps": substeps})
    ref = run_free_net_reference(scenario, dt_s=20e-6)
    energy = run_deployment(scenario).series["energy_total_j"]
    assert energy.shape == ref["energy_j"].shape
    assert np.abs(energy - ref["energy_j"]).max() < 0.03 * ref["energy_j"][0]
    assert ref["energy_j"][-1] < 0.8 * ref["energy_j"][0]     # there is a loss to compare


@pytest.fixture(scope="module")
def thesis_runs():
    return {name: run_deployment(load_scenario(name)) for name in ("center", "single", "double")}


def _time_to_reach(result, level):
    area = result.series["area_ratio"]
    hits = np.nonzero(area >= level)[0]
    return float(result.series["t_s"][hits[0]]) if len(hits) else float("inf")


def test_center_opens_fastest(thesis_runs):
    t_center = _time_to_reach(thesis_runs["center"], 0.5)
    assert t_center < _time_to_reach(thesis_runs["double"], 0.5)
    assert t_center < _time_to_reach(thesis_runs["single"], 0.5)


def test_double_reaches_the_threshold_and_center_travels_as_in_the_thesis(thesis_runs):
    """Thesis: double "still reaches the threshold of A/L^2 = 0.8" within 20 s, as the
    shipped solve does (README: 0.807, 1.2 s at or above it; converged in the substeps it
    peaks at 0.775-0.789, which the README says); distances "ranging from 27 to 32 m", read
    off Fig 3.2, so the range is taken with 5 % either side."""
    double = thesis_runs["double"].indices
    assert double["peak_area_ratio"] >= 0.8
    assert double["effective_period_s"] > 0.0
    assert 27.0 * 0.95 <= thesis_runs["center"].indices["distance_at_end_m"] <= 32.0 * 1.05


def test_heavier_tethered_nets_travel_less_as_momentum_requires(thesis_runs):
    """The perimeter tether (17.5 g/m, 1.5 kg around the perimeter) shares the corner masses'
    momentum: single and double travel less than center. README: why this differs from the
    thesis' 27-32 m for all three."""
    d = {k: r.indices["distance_at_end_m"] for k, r in thesis_runs.items()}
    assert d["single"] < d["center"] and d["double"] < d["center"]


def test_the_free_drum_is_spun_by_the_net_not_by_the_solver(thesis_runs):
    """The free drum turns only under the tension the launched net puts on its tether, so its
    kinetic energy I w^2 / 2 stays below the corner masses' launch energy (9.4 J; the default
    pay-out adds none of its own, docs/limitations.md: energy at the drum). A tether solve
    that let slack spans pull through their damping once ran center's drum to 1,974 rad/s
    (240 J) with 1,000 N in the tether."""
    for name, result in thesis_runs.items():
        scenario = load_scenario(name)
        inertia = 0.5 * scenario.winch.mass_kg * scenario.winch.radius_m ** 2
        launch_j = 4 * 0.5 * scenario.corner_masses.mass_kg * (
            scenario.initial_conditions.corner_mass_speed_m_s ** 2)
        drum_j = 0.5 * inertia * float(np.max(result.series["winch_rate_rad_s"] ** 2))
        assert drum_j < launch_j, name


def test_a_deployment_never_gains_energy_with_the_energy_safe_pay_out(thesis_runs):
    """Nothing in the deployment adds energy: the net's and tethers' dampers and the snaps
    taken as inelastic impacts only remove it, and the default pay-out starts each new
    section at the chaser's velocity, and the free drum does no work. So the mechanical energy
    (kinetic energy of every part plus the threads' and tether spans' strain energy,
    `Simulation.energy_j`) must start at the corner masses' launch energy and never rise:
    the sum of all its rises between 0.05 s samples (`energy_created_j`, the winch's work
    being 0) stays under 0.1 % of the launch energy. (That allowance is for the one-iteration net
    solve, whose strain-energy estimate returns up to 3 mJ in one step at a snap: measured
    in `none` and `center` at every step; the shipped runs gain 0-1.3 mJ at 0.05 s.) A free
    net (`none`) gets the same check."""
    runs = dict(thesis_runs, none=run_deployment(load_scenario("none")))
    for name, result in runs.items():
        net = build_net(load_scenario(name))      # corner masses carry half a corner thread
        launch_j = 0.5 * float((net.masses_kg * (net.velocities_m_s ** 2).sum(axis=1)).sum())
        assert launch_j == pytest.approx(9.39, abs=0.01)
        i = result.indices
        assert i["energy_launch_j"] == pytest.approx(launch_j, rel=1e-9), name
        assert i["energy_created_j"] < 1e-3 * launch_j, name
        assert i["winch_work_j"] == 0.0, name
        assert i["energy_end_j"] < i["energy_launch_j"], name
        parts = sum(result.series[f"energy_{p}_j"][-1] for p in ENERGY_PARTS)
        assert parts == pytest.approx(i["energy_end_j"], rel=1e-12), name


def test_the_tether_pay_out_rule_creates_energy():
    """Why `winch.payout_velocity: tether` is not the default: a section paid out with the
    tether's speed along it gets kinetic energy that no force gave it. Center gains 6.1 J on
    the way and ends with 12.2 J, more than the 9.4 J it was launched with (README,
    limitations: energy at the drum); the same check on the shipped rule passes (above)."""
    result = run_deployment(load_scenario("center", {"winch.payout_velocity": "tether"}))
    i = result.indices
    assert i["energy_created_j"] > 0.1 * i["energy_launch_j"]
    assert i["energy_end_j"] > i["energy_launch_j"]


@pytest.mark.parametrize("add_rounds, payout", [
    (8, "chaser"), (8, "tether"),
    pytest.param(2, "tether", marks=pytest.mark.xfail(
        strict=True, reason="2 passes leave a snap half-solved, and nearby launches blow up"))])
def test_center_snaps_taut_without_a_tension_blow_up(add_rounds, payout):
    """When center's paid-out main leg goes taut again (about 19 s, as the net outruns the
    drum) a wave makes many tether groups taut within one step. The tension-only solve must
    take them all in (the default: 8 passes that may add groups), or alternate spans are left
    over-stretched and slack and that grows. Five launches 1e-9 apart (one run is one sample):
    with 8 passes each stays under the stability limit T* = m l / (3 h^2) (58 N at 1 substep)
    and the drum under 10 m/s (a healthy run pays out at most 4.3 m/s), with the shipped
    energy-safe pay-out and with the tether rule, whose snap is the harder one (it adds
    energy); with 2 passes and the tether rule launches reach 330-945 N and 40-90 m/s (README:
    deployment, ensembles)."""
    from tethered_net_sim.ensemble import run_deployment_ensemble
    from tethered_net_sim.tether_model import transverse_stability_limit_n

    scenario = load_scenario("center", {"simulation.tension_add_rounds": add_rounds,
                                        "winch.payout_velocity": payout})
    assert scenario.simulation.substeps == 1
    limit_n = transverse_stability_limit_n(scenario)
    for member in run_deployment_ensemble(scenario, 5, 1e-9).members:
        figures = member["figures"]
        assert figures["tether0_max_tension_n"] < limit_n, member["launch_change"]
        assert figures["tether0_max_spool_rate_m_s"] < 10.0, member["launch_change"]


@pytest.mark.xfail(strict=True, reason="thesis: single stays below 0.2; with the folded "
                   "layout and frictionless rings it opens like double (README, issue note)")
def test_single_stays_far_below_double(thesis_runs):
    assert thesis_runs["single"].indices["peak_area_ratio"] < 0.25
    assert (thesis_runs["single"].indices["peak_area_ratio"]
            < 0.5 * thesis_runs["double"].indices["peak_area_ratio"])


def test_threaded_through_its_rings_neither_net_opens():
    """With the tether laid unstretched along the stowed route, every metre the opening net
    needs is drawn from the winch through the rings against the tether's tension, and with
    Table 3.1's tether neither net opens: single and double peak at 0.010-0.022 at every
    substep count from 1 to 256 (docs/deployment.md: the threaded openings are not converged
    in the substeps). The bound 0.1 is half of the thesis' "below 0.2" for a net that failed
    to open. So the threaded layout does not give the thesis' double at 0.8 either. (With
    lighter tethers double opened to 0.3-0.7 at 1-8 substeps, single staying shut, which
    looked like the thesis' direction; at 64 substeps double stays under 0.1 as well, so that
    opening was the solver's, and this test no longer asserts it.)"""
    for name in ("single", "double"):
        peak = run_deployment(load_scenario(name, {"tether.initial_layout": "threaded"}))
        assert peak.indices["peak_area_ratio"] < 0.1, name


def test_cli_deploy_prints_json_and_writes_outputs(tmp_path, capsys):
    rc = main(["deploy", "double", "--duration", "0.5", "--json", "--quiet",
               "--out", str(tmp_path)])
    assert rc == 0
    data = json.loads(capsys.readouterr().out)
    assert data["double"]["configuration"] == "double"
    assert data["double"]["duration_s"] == pytest.approx(0.5)
    for name in ("series.csv", "indices.json", "deployment.png", "perimeter_tension.png"):
        assert (tmp_path / "double" / name).stat().st_size > 0
    header = (tmp_path / "double" / "series.csv").read_text().splitlines()[0].split(",")
    assert {"t_s", "area_ratio", "distance_m", "tether0_length_m", "tether1_rate_m_s",
            "tether0_max_tension_n", "perimeter_tension_C_n"} <= set(header)


def test_a_deployment_ensemble_samples_the_launch_and_keeps_member_zero_bit_for_bit():
    """Member 0 is the scenario itself (the final state digest of a plain run); members 1 and
    2 launch at v (1 +- 1e-9) and end in other states; the summary brackets every index it
    keeps (min <= median <= max), leaves out the parameters, and has no verdicts."""
    from tethered_net_sim.ensemble import run_deployment_ensemble

    scenario = load_scenario("single", {"simulation.duration_s": 2.0})
    ensemble = run_deployment_ensemble(scenario, 3, 1e-9)
    plain = run_deployment(scenario)
    summary = check_samples_of_the_launch(ensemble, plain.final_state_digest, scenario)
    assert ensemble.members[0]["figures"]["peak_area_ratio"] == plain.indices["peak_area_ratio"]
    assert summary["verdicts"] == {}
    assert "peak_area_ratio" in summary["figures"] and "tether0_max_tension_n" in summary["figures"]
    assert "plane_z_m" not in summary["figures"] and "wall_time_s" not in summary["figures"]
    # the opening at the end of the run: the last sample's, never over the peak
    assert plain.indices["area_ratio_at_end"] == plain.series["area_ratio"][-1]
    assert plain.indices["area_ratio_at_end"] <= plain.indices["peak_area_ratio"]
    assert "area_ratio_at_end" in summary["figures"]


def test_cli_deploy_ensemble_writes_json_and_rejects_a_bad_spread(tmp_path, capsys):
    check_cli_writes_the_ensemble(main, "deploy", "double", 0.5, tmp_path, capsys)
    assert main(["deploy", "double", "--ensemble", "2", "--spread", "0", "--quiet"]) == 2
    assert "--spread" in capsys.readouterr().err


def test_a_run_that_stops_says_when_and_why_and_an_ensemble_keeps_it_as_a_sample(tmp_path,
                                                                                 capsys):
    """A drum paying out at 52 m/s exhausts the tether particle pool (sized for 12 m/s) at
    about 0.5 s: the CLI says when and why in one line and exits with 1; an ensemble records
    each stopped member and summarises the others (here none)."""
    argv = ["deploy", "double", "--duration", "2", "--quiet", "--no-plots", "--out",
            str(tmp_path), "--set", "winch.mode=velocity", "--set", "winch.max_rate_rad_s=1000",
            "--set", "winch.commanded_rate_rad_s=-1000"]
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert "tnet: error: the run stopped: t = 0." in err and "pool is exhausted" in err
    assert "Traceback" not in err
    assert main(argv + ["--ensemble", "2", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)["double"]
    assert [s["launch_change"] for s in report["stopped"]] == [0.0, 1e-9]
    assert report["figures"] == {} and "pool is exhausted" in report["runs"][1]["stopped"]


@pytest.mark.parametrize("argv, message", [
    (["deploy", "triple"], "no such scenario"),
    (["deploy", "double", "--set", "net.mesh_length_m=0.7"], "net.mesh_length_m"),
    (["deploy", "double", "--set", "winch.mass_kg=-1"], "winch.mass_kg"),
    (["deploy", "double", "--set", "tether.colour=red"], "tether.colour"),
    (["deploy", "double", "--set", "configuration=triple"], "configuration"),
    (["deploy", "double", "--set", "net.damping_ratio=0.2", "--set", "net={side_length_m: 8}"],
     "net.damping_ratio: given inside net, which is also given"),
    (["deploy", "double", "--ensemble", "2001"], "2001 launches is more than 2000"),
    (["deploy", "double", "--ensemble", "21", "--spread", "1e-3"],
     "21 launches 0.001 apart change the corner speed by up to 0.01, more than 0.001"),
])
def test_cli_bad_input_names_the_key(argv, message, capsys):
    assert main(argv + ["--quiet", "--no-plots"]) == 2
    err = capsys.readouterr().err
    assert message in err
    assert "Traceback" not in err
