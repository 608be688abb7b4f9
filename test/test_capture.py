"""Capture runs (thesis Chapter 4): criteria on known geometry, and the scenarios end to end."""
from __future__ import annotations

import json

import numpy as np
import pytest

from _ensemble import check_cli_writes_the_ensemble, check_samples_of_the_launch
from tethered_net_sim.capture import run_capture
from tethered_net_sim.capture_criteria import (ENCLOSED_FRACTION, corner_sag_m,
                                               enclosure_fraction, enclosure_rays,
                                               evaluate_capture, far_side_heights_m,
                                               net_triangles, open_side_cosine)
from tethered_net_sim.cli import main
from tethered_net_sim.ensemble import member_scenarios
from tethered_net_sim.scenario import load_scenario

N = 23


def _flat_net(z_m: float, side_m: float = 22.0) -> np.ndarray:
    s = np.linspace(-side_m / 2, side_m / 2, N)
    i, j = np.meshgrid(s, s, indexing="ij")
    return np.stack([i.ravel(), j.ravel(), np.full(N * N, z_m)], axis=1)


def test_enclosure_fraction_of_known_shapes():
    tris = net_triangles(N)
    # a 22 m square 1 m above the point covers almost a half of all directions
    # (solid angle 4 atan(121 / sqrt(243)) ... = 0.486 of the sphere)
    half = enclosure_fraction(_flat_net(1.0), tris, np.zeros(3))
    assert 0.44 < half < 0.5
    assert enclosure_fraction(_flat_net(100.0), tris, np.zeros(3)) < 0.02
    # the net folded into a closed box around the point (top and bottom halves of a cube,
    # stitched by mapping the grid onto the cube's surface through the centre) encloses it
    u = np.linspace(-1, 1, N)
    a, b = np.meshgrid(u, u, indexing="ij")
    # map the square onto a sphere (an octahedral unfolding): every direction is covered
    x, y = a.ravel(), b.ravel()
    z = 1.0 - np.abs(x) - np.abs(y)
    fold = z < 0
    xs = np.where(fold, np.sign(x) * (1 - np.abs(y)), x)
    ys = np.where(fold, np.sign(y) * (1 - np.abs(x)), y)
    pts = np.stack([xs, ys, z], axis=1)
    pts /= np.linalg.norm(pts, axis=1)[:, None]
    assert enclosure_fraction(5.0 * pts, tris, np.zeros(3)) >= 0.99


def test_compiled_enclosure_fraction_is_the_numpy_one():
    """The runs sample the compiled twin; it must give the reference's value exactly (a
    count of rays over 256), on the known shapes above, 40 crumpled ones (random offsets
    of 0.2-2 m per node) and 20 flat nets 0.5-20 m away, about random centres (seeded)."""
    from tethered_net_sim.capture_criteria import (enclosure_fraction_compiled, enclosure_rays,
                                                   enclosure_rays_compiled)

    tris = net_triangles(N)
    rng = np.random.default_rng(7)
    u = np.linspace(-1, 1, N)
    a, b = np.meshgrid(u, u, indexing="ij")
    x, y = a.ravel(), b.ravel()
    z = 1.0 - np.abs(x) - np.abs(y)
    fold = z < 0
    ball = np.stack([np.where(fold, np.sign(x) * (1 - np.abs(y)), x),
                     np.where(fold, np.sign(y) * (1 - np.abs(x)), y), z], axis=1)
    ball = 5.0 * ball / np.linalg.norm(ball, axis=1)[:, None]
    shapes = [_flat_net(1.0), _flat_net(100.0), ball]
    for k in range(40):
        base = shapes[k % len(shapes)]
        shapes.append(base + rng.normal(scale=0.2 + 1.8 * rng.random(), size=base.shape))
    for height_m in rng.uniform(0.5, 20.0, size=20):   # open nets at many distances
        shapes.append(_flat_net(height_m) + rng.normal(scale=0.3, size=(N * N, 3)))
    values = []
    for pts in shapes:
        centre = rng.normal(scale=1.0, size=3)
        ref = enclosure_fraction(pts, tris, centre)
        assert enclosure_fraction_compiled(pts, tris, centre) == ref
        # and ray by ray (the open side is read from the flags)
        assert np.array_equal(enclosure_rays_compiled(pts, tris, centre),
                              enclosure_rays(pts, tris, centre))
        values.append(ref)
    # the cases are not all alike: open and closed nets, and many values between
    assert min(values) < 0.05 and max(values) > 0.95 and len(set(values)) > 20


def test_the_open_side_is_where_the_rays_miss():
    """A flat net 1 m above the point covers nearly the upper half of the directions, so the
    ones that miss are the lower half and a band near the horizon: their mean cosine with
    +z is about -0.47 (the lower hemisphere's -1/2, diluted by the band), and exactly the
    opposite with -z. A net closed round the point leaves no side open."""
    tris = net_triangles(N)
    hit = enclosure_rays(_flat_net(1.0), tris, np.zeros(3))
    up = open_side_cosine(hit, np.array([0.0, 0.0, 3.0]))     # the length does not matter
    assert -0.5 < up < -0.4
    assert open_side_cosine(hit, np.array([0.0, 0.0, -1.0])) == -up
    assert np.isnan(open_side_cosine(np.ones_like(hit), np.array([0.0, 0.0, 1.0])))


def test_corner_sag_is_how_far_the_corners_hang_beyond_the_edge_middles():
    """A level net has none; one draped as z = -5 - c r^2 (the chaser straight above, so the
    height beyond the target is -z) hangs its corners (r^2 = 2 (L/2)^2) c (L/2)^2 beyond the
    middles of its edges (r^2 = (L/2)^2): 6.05 m for the 22 m net at c = 0.05. With an odd
    number of meshes a side the middle falls between two nodes, whose mean is taken: a 7 m
    net of 1 m mesh gives c (3.5^2 + 3.5^2 - 3.5^2 - 0.5^2) = 0.6 m."""
    from tethered_net_sim.net_model import perimeter_order

    target, chaser = np.zeros(3), np.array([0.0, 0.0, 30.0])
    for n, side_m, sag_m in ((23, 22.0, 6.05), (8, 7.0, 0.6)):
        s = np.linspace(-side_m / 2, side_m / 2, n)
        i, j = np.meshgrid(s, s, indexing="ij")
        x, y = i.ravel(), j.ravel()
        level = np.stack([x, y, np.full(n * n, -5.0)], axis=1)
        per = perimeter_order(n)
        heights = far_side_heights_m(level[per], target, chaser)
        assert corner_sag_m(heights, n) == pytest.approx(0.0, abs=1e-12)
        draped = level.copy()
        draped[:, 2] -= 0.05 * (x ** 2 + y ** 2)
        heights = far_side_heights_m(draped[per], target, chaser)
        assert corner_sag_m(heights, n) == pytest.approx(sag_m, rel=1e-12)
        # turned over (corners nearest the chaser) the sign turns
        lifted = level.copy()
        lifted[:, 2] += 0.05 * (x ** 2 + y ** 2)
        assert corner_sag_m(far_side_heights_m(lifted[per], target, chaser), n) == \
            pytest.approx(-sag_m, rel=1e-12)


def _series(area, heights, closing, cover):
    n = len(area)
    t = np.arange(n) * 1.0
    return {"time_s": t, "mouth_area_ratio": np.asarray(area, float),
            "perimeter_far_side_min_m": np.asarray(heights, float),
            "closing": np.asarray(closing, float), "enclosure_fraction": np.asarray(cover, float)}


def test_verdicts_on_scripted_series():
    scenario = load_scenario("gain_scheduled")
    geometry = object()   # only its presence matters to the verdicts
    good = _series(area=[0.9, 0.8, 0.5, 0.2, 0.05, 0.04, 0.04],
                   heights=[-1, 0.5, 1.0, 1.5, 2.0, 2.0, 2.0],
                   closing=[0, 1, 1, 1, 1, 1, 1],
                   cover=[0.3, 0.5, 0.7, 0.9, 0.95, 0.96, 0.95])
    v = evaluate_capture(good, 3.0, scenario, geometry)
    assert v.first_contact.passed and v.first_contact.time_s == 3.0
    assert v.closure.passed and not v.slip_off.passed
    assert v.containment.passed and v.containment.time_s == 3.0
    slipped = _series(area=[0.9, 0.8, 0.5, 0.3, 0.4, 0.6, 0.8],
                      heights=[-1, 0.5, 1.0, 0.5, -0.5, -2.0, -3.0],
                      closing=[0, 1, 1, 1, 1, 1, 1],
                      cover=[0.3, 0.5, 0.7, 0.91, 0.8, 0.5, 0.3])
    v = evaluate_capture(slipped, 3.0, scenario, geometry)
    assert v.closure.passed is False and v.closure.time_s == 6.0
    assert v.slip_off.passed and v.slip_off.time_s == 4.0     # 0.4 > 0.3 + 0.05
    assert v.containment.passed is False and v.containment.time_s == 4.0
    # with the share of the perimeter beyond the plane, a failed closure says how far it failed
    slipped["perimeter_far_side_fraction"] = np.array([0.0, 1.0, 1.0, 0.9, 0.6, 0.3, 0.4])
    v = evaluate_capture(slipped, 3.0, scenario, geometry)
    assert "at the least 30 % of the perimeter nodes were beyond it (t = 5.00 s)" in (
        v.closure.evidence)
    # read on the tether's own perimeter segments too (the thesis' wording), in the phase only
    assert "tether's perimeter" not in v.closure.evidence    # a run without the column
    slipped["tether_perimeter_far_side_min_m"] = np.array([-9.0, 0.4, 0.9, 0.2, -0.3, -1.5,
                                                           -1.0])
    v = evaluate_capture(slipped, 3.0, scenario, geometry)
    assert ("on the tether's perimeter segments, as the thesis words it, lowest -1.500 m at "
            "t = 5.00 s") in v.closure.evidence
    del slipped["tether_perimeter_far_side_min_m"]
    # a closure that failed and ended closed says since when
    back = dict(good, perimeter_far_side_min_m=np.array([-1, 0.5, -0.2, 1.5, 2.0, 2.0, 2.0]))
    v = evaluate_capture(back, 3.0, scenario, geometry)
    assert v.closure.passed is False and v.closure.time_s == 2.0
    assert "beyond it again from t = 3.00 s to the end" in v.closure.evidence
    assert "again" not in evaluate_capture(slipped, 3.0, scenario, geometry).closure.evidence
    # with the tether's parts, it says where the reel-in took its tether from, from the start
    # of the closure phase (t = 1 s) to the first node on the near side (t = 4 s)
    assert "perimeter parts" not in v.closure.evidence      # a recording without the columns
    parts = {"main": [30, 30, 28, 26, 25, 25, 25], "diagonal": [15, 15, 15, 14, 10, 8, 8],
             "perimeter": [44, 44, 43, 42, 42, 40, 38]}
    for k, shift in enumerate((0.0, 1.0)):
        for name, values in parts.items():
            slipped[f"tether{k}_{name}_m"] = np.asarray(values, float) + shift
    v = evaluate_capture(slipped, 3.0, scenario, geometry)
    assert ("from t = 1.00 to 4.00 s the winch took in 12.0 and 12.0 m of tether: the perimeter "
            "parts gave 2.0 and 2.0 m, the diagonals 5.0 and 5.0 m, the main segments 5.0 and "
            "5.0 m") in v.closure.evidence
    # contained means enclosed from some moment of the closure phase to the end: a net that
    # lost the target for a while and closed round it again contains it from then on, and
    # the evidence names the loss; one that is not enclosed at the end does not
    regained = dict(good, enclosure_fraction=np.array([0.3, 0.92, 0.85, 0.91, 0.95, 0.96, 0.95]))
    v = evaluate_capture(regained, 3.0, scenario, geometry)
    assert v.containment.passed and v.containment.time_s == 3.0
    assert "enclosed first at t = 1.0 s, down to 85% at t = 2.0 s" in v.containment.evidence
    lost_at_end = dict(good, enclosure_fraction=np.array([0.3, 0.92, 0.85, 0.91, 0.95, 0.96,
                                                          0.89]))
    v = evaluate_capture(lost_at_end, 3.0, scenario, geometry)
    assert v.containment.passed is False and v.containment.time_s == 6.0
    assert "mean cosine" not in v.containment.evidence     # a recording without the column
    lost_at_end["enclosure_open_toward_chaser"] = np.array([np.nan] * 6 + [-0.74])
    v = evaluate_capture(lost_at_end, 3.0, scenario, geometry)
    assert ("at t = 6.0 s the directions that miss the net make a mean cosine of -0.74 with "
            "the direction to the chaser") in v.containment.evidence
    never = evaluate_capture(_series([0.9] * 3, [1] * 3, [0] * 3, [0.1] * 3), None, scenario,
                             geometry)
    assert never.first_contact.passed is False and never.closure.passed is None
    assert ENCLOSED_FRACTION == 0.9
    # containment counts from the closure phase on, not from an enclosure before it
    early = _series([0.5] * 4, [1.0] * 4, [0, 1, 1, 1], [0.95] * 4)
    v = evaluate_capture(early, 0.5, scenario, geometry)
    assert v.containment.passed and v.containment.time_s == 1.0
    # a perimeter node on the target's centre plane is not beyond it
    on_plane = _series([0.5] * 4, [1.0, 1.0, 0.0, 1.0], [0, 1, 1, 1], [0.95] * 4)
    v = evaluate_capture(on_plane, 0.5, scenario, geometry)
    assert v.closure.passed is False and v.closure.time_s == 2.0


@pytest.fixture(scope="module")
def free_run():
    return run_capture(load_scenario("free"), duration_s=21.0, snapshot_times_s=(16.0, 21.0))


@pytest.mark.parametrize("layout", [
    "folded", pytest.param("shipped", marks=pytest.mark.xfail(
        strict=True, raises=AssertionError,
        reason="with the captures' partial layout the opening net draws one "
                            "tether's perimeter through its rings, and the contact moves that "
                            "load to the other tether: x0.98-1.24 (folded: x1.60-1.76; README: "
                            "capture, thesis comparison)"))])
def test_free_tether_capture_shows_the_impact(free_run, layout):
    """The thesis (Fig 4.3): the net reaches the target at t = 16.3 s, seen as a jump in the
    tether tension and a drop in the spooling rate. Here: first contact within 1 s of that, and
    the tension jumps, in at least two of three launches 1e-9 apart (one launch is one sample
    of a chaotic arrival: docs/capture.md, convergence). The tension level is the median
    over 3 s: the sampled maximum along a 100 m tether has isolated snap spikes (1-6 N, before
    and after contact), and one of them decides a mean. The pay-out cannot drop: tension only
    ever speeds a frictionless free drum up, so its rate never falls (to round-off) over the
    whole run, contact included (README, capture: the impact shows no tension jump). The jump
    shows with the deployments' folded layout, not with the partial one the captures ship.
    What must hold in either layout fails the test outright (`pytest.fail`), so that the
    shipped layout's expected failure can only be the jump's assertion."""
    base = load_scenario("free", {"tether.initial_layout": "folded"} if layout == "folded"
                         else None)
    jumps = []
    for change, member in member_scenarios(base, 3, 1e-9):
        r = (free_run if layout == "shipped" and change == 0.0
             else run_capture(member, duration_s=21.0))
        tc = r.first_contact_time_s
        s = r.series
        t = s["time_s"]
        rate = s["tether_rate_m_s"]
        if not (tc is not None and abs(tc - 16.3) < 1.0 and r.verdicts.first_contact.passed):
            pytest.fail(f"launch {change:g}: first contact at {tc} s, not within 1 s of 16.3 s")
        if not rate.max() > 2.0:
            pytest.fail(f"launch {change:g}: the free drum paid out at most {rate.max()} m/s")
        if not np.diff(rate).min() > -1e-9 * rate.max():    # a frictionless drum never slows
            pytest.fail(f"launch {change:g}: the free drum's rate fell by "
                        f"{-np.diff(rate).min()} m/s between samples")
        before = (t > tc - 3) & (t <= tc)
        after = (t > tc) & (t <= tc + 3)
        tension = s["tether_max_tension_n"]
        jumps.append(np.median(tension[after]) / np.median(tension[before]))
    assert sum(j > 1.5 for j in jumps) >= 2, f"tension after / before contact: {jumps}"


def test_the_free_capture_takes_its_snapshots(free_run):
    assert [snap.time_s for snap in free_run.snapshots] == [16.0, 21.0]


def test_contact_with_the_target_only_takes_energy_away(free_run):
    """The net strikes the free target at about 16 s and wraps round it, with Kelvin-Voigt
    contact and Coulomb friction, while the frictionless free drum does no work. Contact
    damping and friction dissipate and the compliant normal force gives back at most what it
    stored, so the system's mechanical energy (every part's kinetic energy, the target's
    included, and the strain energy of threads, tether spans and contacts) must never rise: the sum of its
    rises between 0.05 s samples stays under 0.1 % of the 9.39 J launch (measured: none at
    all), over the contact as well, and the target does take some of it."""
    s = free_run.series
    energy, t = s["energy_total_j"], s["time_s"]
    assert energy[0] == pytest.approx(9.39, abs=0.01)
    assert np.clip(np.diff(energy), 0.0, None).sum() < 1e-3 * energy[0]
    assert np.all(s["winch_work_j"] == 0.0)
    assert free_run.figures()["energy_created_j"] < 1e-3 * energy[0]
    contact = t >= free_run.first_contact_time_s
    assert energy[contact][-1] < energy[contact][0]          # the contact phase is tested
    # the target does take some of it: more than a microjoule of its own kinetic energy
    m_t = free_run.target_geometry.mass_kg
    v_t = np.stack([s[f"target_v{a}_m_s"][-1] for a in "xyz"])
    assert 0.5 * m_t * (v_t @ v_t) > 1e-6


def test_figures_read_the_mouth_where_the_net_meets_the_target_and_where_closure_starts(
        free_run):
    """The thesis chose d_target so that the net is about 60 % open at first contact; the
    figure is A/L^2 at the first sample at or after that instant, and the closure-start figure
    the same at the first sample the law marks closing (none for the free drum)."""
    import dataclasses

    r = free_run
    s = r.series
    t = s["time_s"]
    f = r.figures()
    k = int(np.argmax(t >= r.first_contact_time_s))
    assert t[k - 1] < r.first_contact_time_s <= t[k]
    assert f["mouth_area_ratio_first_contact"] == s["mouth_area_ratio"][k]
    assert 0.5 < f["mouth_area_ratio_first_contact"] <= 1.0     # it arrives open
    assert f["mouth_area_ratio_closure_start"] is None
    closing = dict(s, closing=(t >= 18.0).astype(float))
    f = dataclasses.replace(r, series=closing).figures()
    assert f["mouth_area_ratio_closure_start"] == s["mouth_area_ratio"][int(np.argmax(t >= 18.0))]


def test_the_chaser_contact_figure_is_the_step_it_touched(free_run):
    """`chaser_target_contact_s` is the step the chaser touched the target (the event), even
    when the touch falls between two 0.05 s samples of the gap and no sample shows it; with
    no event, the step the series carries (a recording's); without either, the first sample
    with a gap <= 0, and None when there is none."""
    import dataclasses

    r = free_run
    t = r.series["time_s"]
    assert r.figures()["chaser_target_contact_s"] is None         # 30 s free: far apart
    clear = dict(r.series, chaser_target_gap_m=np.full(len(t), 0.5))
    touched = dataclasses.replace(r, series=clear,
                                  events=r.events + [(12.3456, "chaser_hits_target")])
    assert touched.figures()["chaser_target_contact_s"] == 12.3456
    carried = dict(clear, chaser_target_contact_s=np.where(t >= 12.35, 12.3456, np.nan))
    assert dataclasses.replace(r, series=carried).figures()["chaser_target_contact_s"] == 12.3456
    sampled = dict(clear, chaser_target_gap_m=np.where(t >= 20.0, -0.001, 0.5))
    assert dataclasses.replace(r, series=sampled).figures()["chaser_target_contact_s"] == \
        t[int(np.argmax(t >= 20.0))]


def test_the_capture_reports_the_tether_stability_limit_and_warns_above_it(capsys, tmp_path):
    """T* = m l / (3 h^2) (the closed form test_physics checks on a chain): 6.27 N for the
    capture tether's 0.188 g, 0.1 m sections at 1 ms, four times that at 2 substeps. A law
    whose T_ref (20 N for pd and gain_scheduled) is above it gets a warning naming both and
    the remedy; open loop (no T_ref), 2 substeps (25 N) and the implicit turn get none."""
    from tethered_net_sim.capture import tether_stability_warning as stability_warning
    from tethered_net_sim.tether_model import transverse_stability_limit_n

    gs = load_scenario("gain_scheduled", {"simulation.substeps": 1})
    m = 149.8 * np.pi * 0.002 ** 2 * 0.1
    assert transverse_stability_limit_n(gs) == pytest.approx(m * 0.1 / (3 * 1e-3 ** 2), rel=1e-12)
    assert transverse_stability_limit_n(gs) == pytest.approx(6.275, abs=1e-3)
    two = load_scenario("gain_scheduled", {"simulation.substeps": 2})
    assert transverse_stability_limit_n(two) == pytest.approx(4 * transverse_stability_limit_n(gs))
    assert transverse_stability_limit_n(load_scenario("none")) is None
    one = {"simulation.substeps": 1}
    for name in ("pd", "gain_scheduled", "gain_scheduled_station_keeping"):
        text = stability_warning(load_scenario(name, one))
        assert "T_ref = 20 N" in text and "6.3 N" in text and "simulation.substeps" in text
        assert stability_warning(load_scenario(name)) is None     # shipped: 2 substeps
    assert stability_warning(load_scenario("open_loop", one)) is None
    assert stability_warning(load_scenario(
        "pd", {**one, "simulation.tether_geometric_stiffness": "implicit"})) is None
    assert main(["capture", "pd", "--duration", "0.01", "--no-plots", "--quiet", "--out",
                 str(tmp_path), "--set", "simulation.substeps=1"]) == 0
    assert "tnet: warning: pd: the control law holds up to T_ref = 20 N" in capsys.readouterr().err


def test_excess_stretch_measures_a_tether_longer_than_its_elastic_length():
    """The convergence figure: geometric length over L_t (1 + T/EA), minus one. Stretching
    the whole scene by 5 % (every distance, so every tether's polyline, grows by that factor)
    moves it by exactly that factor; a slack stowed tether reads below zero."""
    from tethered_net_sim.simulation import Simulation

    sim = Simulation(load_scenario("free"), 1.0)
    with sim:
        sim.run(0.2)
        before = sim.tether_excess_stretch()
        assert (before < 0.0).all()                   # folded: stowed slack
        sim.x *= 1.05
        after = sim.tether_excess_stretch()
        np.testing.assert_allclose(after + 1.0, 1.05 * (before + 1.0), rtol=1e-12)


@pytest.mark.parametrize("substeps, rule, limit", [
    (8, "tension", 0.002),
    (2, "tension", 0.03),
    (2, "fixed", 0.03),
])
def test_tether_holds_its_length_while_wrapped_on_the_target(substeps, rule, limit):
    """During closure the tether is reeled in against the net wrapped on the target, at up to
    hundreds of newtons: its elastic stretch is under 1e-4. The controlled captures take up to
    8 substeps (limit 400 N) by the tension rule, as shipped: over five 120 s launches 1e-9
    apart of each controlled capture the excess stays under 0.13 % (at the substep fraction
    0.5 too; 0.02-0.08 % with the old target orientation), so 0.2 % is allowed (README:
    Model, which fraction; this launch, 0.05 %).
    At up to 2 substeps (limit 25 N), by the rule or on every step, the tension snaps past the
    limit (to 80-220 N), and over six launches the excess reaches 0.1-2.5 % with a fixed 2 and
    0.2-1.5 % with the rule (measured before the contact fix of 2026-12-18; this launch now
    0.30 % and 0.23 %), against 1.4-4.2 % at 1 substep (next test): 3 % is allowed there."""
    scenario = load_scenario("gain_scheduled", {"simulation.substeps": substeps,
                                                "simulation.substep_rule": rule})
    r = run_capture(scenario, duration_s=70.0)
    assert r.figures()["tether_excess_stretch_max"] < limit
    counts = r.substep_counts
    assert sum(counts) == 70_000
    if rule == "tension" and substeps == 2:
        # both counts in use: 1 before the tension rises (58,000 steps as shipped), 2 while
        # it is high (12,000)
        assert counts[1] > 1_000 and counts[2] > 1_000
        assert 1.0 < r.figures()["substeps_mean"] < 2.0
    elif substeps == 2:
        assert counts[2] == 70_000


def test_one_substep_does_not_hold_the_tether():
    """Why the captures take more than one substep: at 1 substep the PD law's 20 N is above
    the tether solve's stability limit m l / (3 h^2) = 6.3 N, so the tether chatters and
    stretches past the 0.2 % that the tension rule's up to 8 substeps hold it to (the shipped
    captures' 20 launches: 0.03-0.12 %). This launch: 0.35 % (since the contact fixes of
    2026-12-24; 1.2 % before them; over five launches with the old target orientation
    1.4-4.2 %, and 3-25 % before the contact fix of 2026-12-18, README)."""
    scenario = load_scenario("gain_scheduled", {"simulation.substeps": 1})
    r = run_capture(scenario, duration_s=70.0)
    assert r.figures()["tether_excess_stretch_max"] > 0.002
    assert r.substep_counts[1] == 70_000


def test_capture_cli_writes_outputs_and_json(tmp_path, capsys):
    rc = main(["capture", "free", "--duration", "2", "--snapshots", "1,2", "--out",
               str(tmp_path), "--json", "--quiet"])
    assert rc == 0
    report = json.loads(capsys.readouterr().out)
    assert report["free"]["verdicts"]["first_contact"]["passed"] is False
    assert report["free"]["figures"]["tether_excess_stretch_max"] < 1e-3
    for name in ("series.csv", "capture.json", "capture.png", "snapshots.png",
                 "snapshot_sections.png"):
        assert (tmp_path / "free" / name).stat().st_size > 0


def test_capture_cli_bad_input(tmp_path, capsys):
    assert main(["capture", "nope", "--out", str(tmp_path), "--quiet"]) == 2
    assert "nope" in capsys.readouterr().err
    assert main(["capture", "free", "--set", "contact.stiffness_n_m=-1", "--out",
                 str(tmp_path), "--quiet"]) == 2
    assert "contact.stiffness_n_m" in capsys.readouterr().err
    assert main(["capture", "double", "--out", str(tmp_path), "--quiet"]) == 2
    assert "tnet: error: double: target: a capture scenario needs a target section" in \
        capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["capture", "free", "--snapshots", "a,b"])


@pytest.mark.parametrize("argv, key", [
    (["capture", "pd", "--set", "simulation.duration_s=0.05", "--set",
      "simulation.duration_s=0.1"], "simulation.duration_s: given twice"),
    (["capture", "pd", "--set", "simulation.duration_s=0.05", "--duration", "0.1"],
     "--duration: given both"),
    (["capture", "pd", "--duration", "0.05", "--spread", "0.5"], "--spread: spreads an ensemble"),
    (["capture", "pd", "--duration", "0.05", "--snapshots", "1", "--no-plots"],
     "--snapshots: snapshots are drawn in snapshots.png"),
    (["deploy", "pd", "--duration", "0.05", "--set", "control.pd.t_ref_n=3"],
     "control.pd.t_ref_n: a deployment runs no control law"),
    (["graph", "pd", "--duration", "0.1", "--domain-id", "500"], "--domain-id: must be 0-232"),
    (["graph", "pd", "--duration", "0.1", "--real-time-factor", "nan"],
     "--real-time-factor: must be 0-1000"),
])
def test_cli_refuses_options_it_would_ignore_or_let_override(tmp_path, capsys, argv, key):
    assert main(argv + ["--quiet", "--out", str(tmp_path / "out")]) == 2
    assert f"tnet: error: {key}" in capsys.readouterr().err


@pytest.mark.parametrize("argv", [
    ["deploy", "center", "--duration", "0.05"],
    ["capture", "pd", "--duration", "0.05"],
    ["sweep", "pd", "--vary", "contact.friction_coefficient=0.3,0.5", "--duration", "0.05"],
    ["graph", "pd", "--duration", "0.1"],
])
def test_an_output_folder_that_cannot_be_made_is_refused_before_the_run(tmp_path, capsys, argv):
    blocker = tmp_path / "afile"
    blocker.write_text("not a folder")
    assert main(argv + ["--quiet", "--out", str(blocker / "out")]) == 2
    err = capsys.readouterr().err
    assert "tnet: error: --out: cannot make the output folder" in err
    assert "Not a directory" in err and "Traceback" not in err
    assert blocker.read_text() == "not a folder"


def test_an_existing_recording_is_not_written_over(tmp_path, capsys):
    bag = tmp_path / "kept.mcap"
    bag.write_bytes(b"a recording")
    assert main(["graph", "pd", "--duration", "0.1", "--quiet", "--bag", str(bag), "--out",
                 str(tmp_path / "out")]) == 2
    assert "--bag: " + str(bag) + " exists" in capsys.readouterr().err
    assert bag.read_bytes() == b"a recording"
    from tethered_net_sim.bag_writer import BagWriter

    with pytest.raises(FileExistsError, match="never written over"):
        BagWriter(bag)
    assert bag.read_bytes() == b"a recording"


@pytest.mark.parametrize("payout, add_rounds", [
    ("chaser", 8), pytest.param("tether", 2, marks=pytest.mark.xfail(
        strict=True, reason="the tether pay-out rule adds energy and 2 add passes leave snaps "
                            "half-solved (docs/limitations.md)"))])
def test_the_free_drum_does_not_run_away_after_the_impact(payout, add_rounds):
    """In `free` the drum is free for all 30 s. Three launches 1e-9 apart: as shipped
    (energy-safe pay-out: a section starts at the chaser's velocity; 8 add passes) each runs to
    the end, and after the impact the drum pays out no faster than it did before it (+1 %): the
    opening net spins the frictionless drum up to its coasting rate (3.0-3.4 m/s with the folded
    layout, 4.9-5.5 m/s with the captures' partial one, which draws more of the tether through
    the rings), and the impact can only slow the tether. With the tether rule, which gives each
    paid-out section the tether's speed and so adds its kinetic energy, and the 2 add passes of
    before, launches ran away after the impact (to 17-43 m/s from about 26 s; docs/capture.md
    section)."""
    from tethered_net_sim.ensemble import member_scenarios

    scenario = load_scenario("free", {"winch.payout_velocity": payout,
                                      "simulation.tension_add_rounds": add_rounds})
    for change, launched in member_scenarios(scenario, 3, 1e-9):
        r = run_capture(launched)          # a run that exhausts the particle pool raises
        t, rate = r.series["time_s"], r.series["tether_rate_m_s"]
        assert t[-1] == pytest.approx(30.0)
        tc = r.first_contact_time_s
        assert tc is not None
        before, after = rate[t <= tc].max(), rate[t > tc].max()
        assert before > 2.0, change                               # it did pay out
        assert after <= 1.01 * before, (change, before, after)


def test_an_ensemble_samples_the_launch_and_keeps_member_zero_bit_for_bit():
    """Member 0 is the scenario itself (same final state digest as a plain run); members 1
    and 2 launch at v (1 +- 1e-9) and end in other states; the summary brackets every figure
    (min <= median <= max) and counts every member's verdicts."""
    from tethered_net_sim.ensemble import launch_offsets, run_capture_ensemble

    assert launch_offsets(5, 1e-9) == [0.0, 1e-9, -1e-9, 2e-9, -2e-9]
    scenario = load_scenario("free", {"simulation.duration_s": 3.0})
    ensemble = run_capture_ensemble(scenario, 3, 1e-9)
    plain = run_capture(scenario)
    summary = check_samples_of_the_launch(ensemble, plain.final_state_digest, scenario)
    for counts in summary["verdicts"].values():
        assert counts["passed"] + counts["failed"] + counts["undecided"] == 3


def test_capture_cli_ensemble_writes_json_and_rejects_bad_options(tmp_path, capsys):
    check_cli_writes_the_ensemble(main, "capture", "free", 1, tmp_path, capsys)
    assert main(["capture", "free", "--ensemble", "0", "--out", str(tmp_path), "--quiet"]) == 2
    assert "--ensemble" in capsys.readouterr().err
    assert main(["capture", "free", "--ensemble", "2", "--spread", "0.1", "--out",
                 str(tmp_path), "--quiet"]) == 2
    assert "--spread" in capsys.readouterr().err


def test_capture_all_ends_with_the_scenarios_side_by_side(tmp_path, capsys):
    from tethered_net_sim.cli import CAPTURE_SWEEP_FIGURES, main
    from tethered_net_sim.scenario import CAPTURE_SCENARIOS

    assert main(["capture", "all", "--duration", "0.2", "--quiet", "--no-plots", "--out",
                 str(tmp_path)]) == 0
    out = capsys.readouterr().out.splitlines()
    start = out.index("side by side:")
    head, rows = out[start + 1].split(), [line.split() for line in out[start + 2:]]
    assert head == ["scenario", "first_contact", "closure", "slip_off", "containment",
                    *CAPTURE_SWEEP_FIGURES]
    assert [row[0] for row in rows] == list(CAPTURE_SCENARIOS)
    assert all(row[1] == "no" and row[2] == "n/a" for row in rows)   # 0.2 s: no contact yet


# ------------------------------------------------------------- the thesis' 120 s captures
@pytest.fixture(scope="module")
def station_keeping_run():
    return run_capture(load_scenario("gain_scheduled_station_keeping"))


def test_station_keeping_holds_the_spooling_limits_and_the_chaser(station_keeping_run):
    """Thesis 4.3.2 (Fig 4.8): with the chaser held, the gain-scheduled law keeps the spooling
    rate inside section 4.2.2's limits (5 m/s out, 2 m/s in; the law clamps its command, and
    the measured rate takes the tether's stretch too, hence 1 %), switches through its three
    rules, and ends with L_t near the thesis' 33 m (28-38 m; shipped 30.3 m). And the chaser
    is held once it has dropped 0.25 m: it moves no further."""
    r = station_keeping_run
    f = r.figures()
    assert f["spool_rate_max_out_m_s"] <= 5.0 * 1.01
    assert f["spool_rate_max_in_m_s"] <= 2.0 * 1.01
    # and the law does use them: the spool-out at 2.5 m/s, and the PD law's reel-in at its
    # clamp (shipped: 5.00 and 2.00 m/s), so a figure stuck at 0 cannot pass the bounds
    assert f["spool_rate_max_out_m_s"] >= 2.5 * 0.99
    assert f["spool_rate_max_in_m_s"] >= 2.0 * 0.99
    stages = [t for t, label in r.events if label.startswith("gain_stage:")]
    held = [t for t, label in r.events if label == "station_keeping:on"]
    assert len(stages) == 3 and held
    assert 28.0 < r.series["tether_length_max_m"][-1] < 38.0   # about the thesis' 33 m
    s = r.series
    z = s["chaser_z_m"][s["time_s"] >= held[0] + 0.1]
    assert -0.30 < f["chaser_dz_m"] < -0.25 and np.ptp(z) < 1e-6
    # the closing mechanism closes: the winch takes in about 58 m of each tether, and the
    # tether round the mouth (the perimeter parts) ends at under half of its length when
    # closing began (shipped: 81.4 to 11.6 m); the figure is the columns' sum
    k0 = int(np.argmax(s["closing"] > 0.5))
    assert f["mouth_tether_closure_start_m"] == pytest.approx(
        s["tether0_perimeter_m"][k0] + s["tether1_perimeter_m"][k0], rel=1e-12)
    assert f["mouth_tether_end_m"] < 0.5 * f["mouth_tether_closure_start_m"]
    # the motion the closure starts against is the kinetic columns' sum there: a part of the
    # system's energy (chaser, drum, target and strain hold the rest), which is below the
    # launch's 9.39 J since the free drum does no work and the spool-out takes some back
    # (shipped: 3.36 J of 3.38 J)
    kinetic = sum(s[f"energy_{p}_j"][k0] for p in ("corner_masses", "net", "tethers"))
    assert f["net_kinetic_energy_closure_start_j"] == pytest.approx(kinetic, rel=1e-12)
    assert 0.0 < kinetic <= s["energy_total_j"][k0] < s["energy_total_j"][0]


def test_station_keeping_then_holds_the_tether_length(station_keeping_run):
    """Thesis 4.3.2 (Fig 4.8): once the last rule (L_t < 33 m) drops T_ref, L_t is held
    roughly constant (thesis: about 33 m). Roughly: it moves at under 0.1 m/s on average from
    then to the end, a twentieth of the reel-in limit (shipped: 32.9 to 30.3 m from 70.4 s,
    0.05 m/s; from 14:00 to 15:00 UTC on 2026-12-24, with a particle-free span in the tether,
    0.11 m/s)."""
    r = station_keeping_run
    stages = [t for t, label in r.events if label.startswith("gain_stage:")]
    t = r.series["time_s"]
    after = t >= stages[-1]
    lt = r.series["tether_length_max_m"][after]
    assert abs(lt[-1] - lt[0]) / (t[after][-1] - t[after][0]) < 0.1


def test_station_keeping_meets_the_target(station_keeping_run):
    """Issue #3 / thesis Fig 4.8: the net reaches the target before closure starts."""
    v = station_keeping_run.verdicts
    assert v.first_contact.passed and v.first_contact.time_s < 24.0


@pytest.mark.xfail(strict=True, raises=AssertionError,
                   reason="closure is not reproduced: the reel-in lifts the mouth up round the "
                   "target before it has closed (docs/capture.md, issue #3)")
def test_station_keeping_ends_in_closure(station_keeping_run):
    """Issue #3 / thesis Fig 4.8: the gain-scheduled law with station keeping closes the net
    round the target: the perimeter stays beyond it for the whole closure phase. One
    verdict per test, so that each expected failure is that verdict's and no other's."""
    assert station_keeping_run.verdicts.closure.passed


@pytest.mark.xfail(strict=True, raises=AssertionError,
                   reason="the mouth opens again once the perimeter has come over the target "
                   "(slip-off by the thesis' criterion; docs/capture.md, issue #3)")
def test_station_keeping_does_not_slip_off(station_keeping_run):
    assert station_keeping_run.verdicts.slip_off.passed is False


@pytest.mark.xfail(strict=True, raises=AssertionError,
                   reason="containment is not reproduced with station keeping: 81-87 % "
                   "enclosed at the end, 90 % needed (README, issue #3)")
def test_station_keeping_contains_the_target_to_the_end(station_keeping_run):
    assert station_keeping_run.verdicts.containment.passed


@pytest.fixture(scope="module")
def gain_scheduled_run():
    return run_capture(load_scenario("gain_scheduled"))


def test_without_station_keeping_the_chaser_is_drawn_towards_the_target(gain_scheduled_run):
    """Thesis 4.3.2: without station keeping the gain-scheduled law's tension draws the free
    chaser towards the target, by 7.74 m over 120 s in the thesis (ours: -7.40 m as shipped,
    -4.1 to -11.7 m over five launches 1e-9 apart). The claim tested is the direction and the
    order of magnitude, which every launch shows: more than 2 m and less than 20 m towards the
    target (the drift is not robust to the launch; docs/capture.md, convergence)."""
    assert -20.0 < gain_scheduled_run.figures()["chaser_dz_m"] < -2.0


def test_the_torque_peak_figures_are_what_the_thesis_reads_off_it(gain_scheduled_run,
                                                                  station_keeping_run):
    """Section 4.3.2 turns the torque peak into the tethers' total tension by Eq. 4.3,
    tau / (r_w + r_t), and that into the chaser's acceleration, T / m_ch. The figures are
    those readings at the peak's sample. The tethers are the free chaser's only force and
    pull along themselves, so |a_z| m_ch is at most T (1 % for the drum's inertia and for
    tension that varies within the sample's step) and, with the main segments within 18 deg
    of the chaser-target line, at least cos 18 deg = 0.95 of it (shipped: 0.992; five
    launches 0.992-1.000). A held chaser is not accelerated at all."""
    r = gain_scheduled_run
    f = r.figures()
    s = r.series
    k = int(np.argmax(np.abs(s["winch_torque_n_m"])))
    lever_m = r.scenario.winch.radius_m + r.scenario.tether.radius_m
    assert f["winch_torque_peak_time_s"] == s["time_s"][k]
    assert f["drum_tension_at_torque_peak_n"] == abs(s["winch_torque_n_m"][k]) / lever_m
    assert f["chaser_az_at_torque_peak_m_s2"] == s["chaser_az_m_s2"][k] < 0.0   # towards it
    pull_n = -f["chaser_az_at_torque_peak_m_s2"] * r.scenario.chaser.mass_kg
    assert 0.95 < pull_n / f["drum_tension_at_torque_peak_n"] <= 1.01
    held = station_keeping_run.figures()
    assert held["winch_torque_peak_time_s"] > held["station_keeping_on_s"]
    assert abs(held["chaser_az_at_torque_peak_m_s2"]) < 1e-9


def test_the_gain_stage_figures_are_its_events_and_what_follows_the_last(station_keeping_run):
    """`gain_stage_<k>_s` is when the law's stage first became k (its events), and the
    final-stage figures read the series from the last rule's firing (the thesis' T_ref drop)
    to the end: L_t then, and the medians of the winch rate and the chaser's vertical speed
    (zero: the chaser is held by then). `station_keeping_on_s` is the hold's event. A law
    without a schedule has none of them."""
    import dataclasses

    r = station_keeping_run
    f = r.figures()
    stages = {label: t for t, label in reversed(r.events) if label.startswith("gain_stage:")}
    assert [f[f"gain_stage_{k}_s"] for k in range(3)] == [stages[f"gain_stage:{k}"]
                                                          for k in range(3)]
    assert f["station_keeping_on_s"] == next(t for t, label in r.events
                                             if label == "station_keeping:on")
    s = r.series
    after = s["time_s"] >= f["gain_stage_2_s"] - 1e-9
    assert f["final_stage_tether_length_start_m"] == s["tether_length_max_m"][after][0] < 33.0
    assert f["final_stage_winch_rate_median_rad_s"] == np.median(s["winch_rate_rad_s"][after])
    assert f["final_stage_chaser_vz_median_m_s"] == pytest.approx(0.0, abs=1e-9)
    pd_only = dataclasses.replace(r, scenario=load_scenario("pd")).figures()
    assert "gain_stage_0_s" not in pd_only and "final_stage_tether_length_start_m" not in pd_only


def test_a_ring_reeled_up_to_the_drum_is_an_event_and_a_figure():
    """A capture that draws the net's centre ring up to the drum says when: the event
    `ring_at_drum` (drawn on the plots), the figure `ring_at_drum_s` and the series column a
    recording carries. The net of `free`, at rest, reeled in at 1 m/s with the chaser held
    (as test_physics' ring-stop test): the ring arrives at 2.95 s, 2.95 m reeled in; None
    before."""
    from controllers import WinchCommand
    from tethered_net_sim.capture import CaptureRun

    scenario = load_scenario("free", {"tether.initial_layout": "threaded",
                                      "initial_conditions.corner_mass_speed_m_s": 0.0})
    with CaptureRun(scenario, duration_s=4.0) as run:
        run.set_hold(True)
        run.apply_command(WinchCommand("velocity", 1.0 / run.sim.winch_radius_m, "reel_in",
                                       True))
        early = None
        while run.advance():
            if early is None and run.sim.time_s >= 0.5:
                early = run.last_sample()["ring_at_drum_s"]
        r = run.result()
    assert np.isnan(early)
    at = [t for t, label in r.events if label == "ring_at_drum"]
    assert len(at) == 1 and 2.0 < at[0] < 4.0
    assert r.figures()["ring_at_drum_s"] == at[0]
    assert np.nanmin(r.series["ring_at_drum_s"]) == at[0]


def test_a_run_into_the_same_folder_leaves_no_earlier_file_beside_its_own(tmp_path, capsys):
    """A run with plots, then one without, then an ensemble, into the same --out: each leaves
    only its own files (before, the first run's plots stayed beside the second's series,
    and the single run's files beside the ensemble's)."""
    run = ["capture", "pd", "--duration", "0.2", "--quiet", "--out", str(tmp_path)]
    assert main(run) == 0
    assert (tmp_path / "pd" / "capture.png").exists()
    assert main(run + ["--no-plots"]) == 0
    assert sorted(p.name for p in (tmp_path / "pd").iterdir()) == [
        "capture.json", "commands.csv", "series.csv"]
    assert main(run + ["--ensemble", "2", "--no-plots"]) == 0
    assert [p.name for p in (tmp_path / "pd").iterdir()] == ["ensemble.json"]
    capsys.readouterr()


def test_snapshot_times_past_the_end_are_warned_of(tmp_path, capsys):
    """They are taken at the end (one panel), which --snapshots 30,45 on a 0.2 s run did
    without a word."""
    assert main(["capture", "pd", "--duration", "0.2", "--snapshots", "0.1,30,45", "--quiet",
                 "--out", str(tmp_path)]) == 0
    err = capsys.readouterr().err
    assert "warning: pd: --snapshots 30, 45 s past the run's end (0.2 s): taken at the end" in err


def test_a_capture_stopped_with_ctrl_c_keeps_the_run_so_far(tmp_path, capsys, monkeypatch):
    """A long run stopped early is not lost: `tnet capture` writes the series, commands and
    a capture.json (with `interrupted_at_s`) of what ran, then exits as interrupted (130).
    The partial series equals the same run's first part."""
    import tethered_net_sim.cli as cli

    def stop_at_half_a_second(self, t_s, total_s):
        if t_s >= 0.5:
            raise KeyboardInterrupt
    monkeypatch.setattr(cli._Progress, "__call__", stop_at_half_a_second)
    assert main(["capture", "pd", "--duration", "2", "--out", str(tmp_path)]) == 130
    err = capsys.readouterr().err
    assert "tnet: pd: interrupted at t = 0.5" in err and "Traceback" not in err
    report = json.loads((tmp_path / "pd" / "capture.json").read_text())
    assert 0.5 <= report["interrupted_at_s"] < 0.6
    series = np.genfromtxt(tmp_path / "pd" / "series.csv", delimiter=",", names=True)
    full = run_capture(load_scenario("pd"), duration_s=0.5)
    n = len(series["time_s"])
    assert report["interrupted_at_s"] - 0.05 <= series["time_s"][-1] <= report["interrupted_at_s"]
    assert report["duration_s"] == series["time_s"][-1]
    # what the first half second cannot decide is not given as the run's verdict
    assert report["verdicts"]["containment"]["passed"] is None
    assert report["verdicts"]["containment"]["evidence"].startswith(
        f"not known: the samples end at t = {series['time_s'][-1]:.2f} s, before the run's "
        "end at 2.00 s")
    for key in ("time_s", "mouth_area_ratio", "tether_length_max_m"):   # (as the CSV writes them)
        np.testing.assert_allclose(series[key], full.series[key][:n], rtol=1e-9, atol=1e-12)
    assert (tmp_path / "pd" / "commands.csv").stat().st_size > 0
    # without keep_partial (a worker, a library call) Ctrl-C is Ctrl-C
    with pytest.raises(KeyboardInterrupt) as info:
        run_capture(load_scenario("pd"), duration_s=1.0,
                    progress=lambda t, total: stop_at_half_a_second(None, t, total))
    assert type(info.value) is KeyboardInterrupt
