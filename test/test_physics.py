"""Physics unit tests of the simulation core (issue: simulation core, 'what must be shown')."""
from __future__ import annotations

import numpy as np
import pytest

from tethered_net_sim import kernels as K
from tethered_net_sim.rigid_world import RigidWorld, pb
from tethered_net_sim.scenario import load_scenario
from tethered_net_sim.simulation import Simulation, energy_created_j


def _sim(name: str, **overrides) -> Simulation:
    return Simulation(load_scenario(name, {k.replace("__", "."): v
                                           for k, v in overrides.items()}))


def test_thread_projection_is_tension_only():
    """A compressed thread exerts nothing; a stretched one is pulled back to its rest length."""
    x0 = np.array([[0.0, 0.0, 0.0], [0.5, 0.0, 0.0]])
    w = np.array([1.0, 1.0])
    i = np.array([0])
    j = np.array([1])
    rest = np.array([1.0])
    args = (np.array([0.0]), np.array([0.0]), np.array([0.5]))  # rigid, undamped
    # compressed (0.5 m < 1 m): nothing moves, no multiplier
    x = x0.copy()
    lam = np.zeros(1)
    K._solve_net(x, x0.copy(), w, i, j, rest, *args, lam, False)
    assert np.array_equal(x, x0)
    assert lam[0] == 0.0
    # stretched (1.2 m): projected back to 1 m, multiplier negative (tension)
    x = np.array([[0.0, 0.0, 0.0], [1.2, 0.0, 0.0]])
    K._solve_net(x, x.copy(), w, i, j, rest, *args, lam, False)
    assert np.linalg.norm(x[1] - x[0]) == pytest.approx(1.0, abs=1e-12)
    assert lam[0] < 0.0


@pytest.mark.parametrize("name, duration_s", [("double", 3.0), ("free", 8.0)])
def test_threads_and_tethers_never_push_during_deployment(name, duration_s):
    """Every thread and every tether span, the drum's too, at every step: no compression.
    The free capture's flight (the capture tether, 4 iterations) is where a drum span that
    was exempt from the tension-only test would push (-0.01 N); 3 s of double is not."""
    sim = _sim(name, simulation__duration_s=duration_s)
    with sim:
        for _ in range(int(round(duration_s * 1000))):
            sim.step()
            assert sim.nc_tension.min() >= 0.0
            for t in range(sim.n_tethers):
                assert sim.span_tensions_n(t).min() >= 0.0


@pytest.fixture(scope="module")
def deployed_double():
    """A double-tether deployment 12 s in: net opening, tethers taut through their rings."""
    sim = _sim("double", simulation__duration_s=20.0)
    sim.run(12.0)
    yield sim
    sim.close()


@pytest.mark.parametrize("force_b_n", [1.0, 3.0])
def test_rings_hold_equal_tension_on_both_sides(force_b_n):
    """A tether over a fixed frictionless ring between two 1 kg weights pulled by 1 N and
    F_B (at rest for F_B = 1 N, sliding towards B at 1 m/s^2 for 3 N). The tension either
    side is read off each weight's own motion, T_A = F_A + M_A a_A and T_B = F_B - M_B a_B
    (a from the velocities over 0.3 s): equal within 2 %, the rope's (F_A M_B + F_B M_A) /
    (M_A + M_B). The tether's 1.8 g takes 0.1 % of the difference. (The solver's reported
    tension is one number per group of spans joined by rings, so it cannot show this.)"""
    from _ring_bench import WEIGHT_A, WEIGHT_B, RingBench

    bench = RingBench(force_a_n=1.0, force_b_n=force_b_n)
    for _ in range(300):
        bench.step()
    v_a, v_b = bench.v[WEIGHT_A, 1], bench.v[WEIGHT_B, 0]
    for _ in range(300):
        bench.step()
    t = 300 * bench.dt
    tension_a = 1.0 + 1.0 * (bench.v[WEIGHT_A, 1] - v_a) / t       # A is drawn up (+y)
    tension_b = force_b_n - 1.0 * (bench.v[WEIGHT_B, 0] - v_b) / t
    rope = (1.0 + force_b_n) / 2.0
    assert tension_a == pytest.approx(rope, rel=0.02)
    assert tension_b == pytest.approx(tension_a, rel=0.02)


@pytest.mark.parametrize("fraction", [0.0, 0.3, 1.0])
def test_partial_layout_stows_its_fraction_of_the_extra_length(fraction):
    """Each tether's route beyond the winch leg is the stowed route's length plus the given
    fraction of what the deployed net needs more; the ends are the threaded and folded layouts,
    bit for bit."""
    partial = _sim("double", tether__initial_layout="partial",
                   tether__partial_fold_fraction=fraction)
    ends = {name: _sim("double", tether__initial_layout=name) for name in ("threaded", "folded")}
    with partial, ends["threaded"], ends["folded"]:
        for t in range(partial.n_tethers):
            # the winch leg is laid the same way in every layout, so it cancels
            lengths = {name: sim.layouts[t].route_rest_length_m for name, sim in ends.items()}
            expected = lengths["threaded"] + fraction * (lengths["folded"] - lengths["threaded"])
            assert partial.layouts[t].route_rest_length_m == pytest.approx(expected, rel=1e-12)
            assert lengths["folded"] - lengths["threaded"] > 40.0  # the two ends do differ
        end = {0.0: "threaded", 1.0: "folded"}.get(fraction)
        if end is not None:
            assert partial.state_digest() == ends[end].state_digest()


def test_reeling_in_shortens_the_perimeter_part_by_the_reeled_length():
    """Centre node and chaser held, so the main segment (winch to centre ring) spans a fixed
    distance: whenever it is taut, every metre reeled in has come out of the part of each
    tether beyond the centre ring (diagonal and perimeter), through the ring. Threaded layout,
    so the tether beyond the ring is taut from the start and feeds the ring steadily."""
    sim = _sim("double", tether__initial_layout="threaded", simulation__duration_s=3.0)
    with sim:
        sim.rigid.set_station_keeping(True)
        sim.fix_particle(sim.net.center_node)
        sim.set_winch_command("velocity", 0.5 / sim.winch_radius_m)  # 0.5 m/s in

        def beyond_and_slack(t: int) -> tuple[float, float]:
            n = sim.ch_n[t]
            k = int(np.nonzero((sim.ch_pt[t, :n] == sim.net.center_node)
                               & sim.ch_ring[t, :n])[0][0])
            main_rest, diagonal, perimeter = sim.tether_parts_m()[t]
            beyond = float(diagonal + perimeter)
            main_geometric = np.linalg.norm(np.diff(sim.tether_points(t)[k:], axis=0),
                                            axis=1).sum()
            return beyond, main_rest - main_geometric

        length0 = sim.tether_lengths_m()
        beyond0 = [beyond_and_slack(t)[0] for t in range(sim.n_tethers)]
        count0 = sim.tether_particle_count()
        taut_samples = 0
        for _ in range(200):
            sim.run(0.01)
            for t in range(sim.n_tethers):
                beyond, slack = beyond_and_slack(t)
                reeled = length0[t] - sim.tether_lengths_m()[t]
                if abs(slack) < 0.002 and reeled > 0.1:
                    assert beyond0[t] - beyond == pytest.approx(reeled, rel=0.02)
                    taut_samples += 1
        assert length0 - sim.tether_lengths_m() == pytest.approx(1.0, rel=1e-9)
        assert sim.tether_particle_count() < count0  # sections really went onto the drum
        assert taut_samples >= 5


@pytest.mark.parametrize("configuration, sides", [("double", 2), ("single", 4)])
@pytest.mark.parametrize("layout, fraction", [("folded", 1.0), ("threaded", 0.0),
                                              ("partial", 0.475)])
def test_a_tether_starts_with_its_route_in_its_parts(configuration, sides, layout, fraction):
    """At launch the diagonal part holds the centre-to-corner length and the perimeter part
    the sides the tether runs round: deployed (L / sqrt 2 and `sides` L) in the folded layout,
    the stowed net's (alpha times those) in the threaded one, and the `partial` fraction of
    the difference between; the main part is the winch leg, the same in every layout."""
    with _sim(configuration, tether__initial_layout=layout,
              tether__partial_fold_fraction=fraction) as sim:
        side_m = sim.scenario.net.side_length_m
        alpha = sim.scenario.initial_conditions.stowing_ratio
        scale = alpha + fraction * (1.0 - alpha)
        chaser_distance_m = sim.scenario.initial_conditions.chaser_distance_m
        for main, diagonal, perimeter in sim.tether_parts_m():
            assert diagonal == pytest.approx(scale * side_m / np.sqrt(2.0), rel=1e-9)
            assert perimeter == pytest.approx(scale * sides * side_m, rel=1e-9)
            # the winch leg: from where the tether leaves the drum (below the chaser's bottom
            # face by the drum's diameter and the tether's radius) straight to the stowed net
            exit_m = 2.0 * sim.scenario.winch.radius_m + sim.scenario.tether.radius_m
            assert main == pytest.approx(chaser_distance_m - exit_m, rel=1e-9)


def test_the_perimeter_tether_points_run_from_the_attachment_to_the_corner_ring():
    """What the closure evidence reads on the tether: laid unstretched along the stowed route
    (`threaded`), single's perimeter points form a polyline as long as its perimeter part, and
    `center`, with no perimeter part, has none."""
    with _sim("single", tether__initial_layout="threaded") as sim:
        points = sim.perimeter_tether_points()
        length_m = np.linalg.norm(np.diff(points, axis=0), axis=1).sum()
        assert length_m == pytest.approx(sim.tether_parts_m()[0, 2], rel=1e-9)
    with _sim("center") as sim:
        assert sim.perimeter_tether_points().shape == (0, 3)


def test_the_tether_parts_of_center_are_all_main():
    with _sim("center") as sim:
        parts = sim.tether_parts_m()
        assert parts[0, 0] == sim.tether_lengths_m()[0]
        assert np.isnan(parts[0, 1:]).all()


@pytest.mark.parametrize("particle_kg", [1e-3, 1e-4])
@pytest.mark.parametrize("active_set", [
    "remove_and_add",
    pytest.param("remove_only", marks=pytest.mark.xfail(
        strict=True, raises=AssertionError,
        reason="the old active set only drops groups: a light chain chatters and "
               "stretches (docs/capture.md: convergence)")),
])
def test_a_tether_between_two_weights_over_a_ring_moves_as_one_rope(active_set, particle_kg):
    """Two 1 kg weights, pulled by 1 N and 3 N, on a tether of light sections that turns
    through 90 deg over a fixed frictionless ring. An inextensible rope: both move at
    a t with a = (F_B - F_A) / (M_A + M_B + m_tether), the tether keeps its length (to its
    elastic stretch, < 1e-5 m here), and its sections do not chatter (odd-even part of their
    velocity along the chain < 0.2 m/s; the weights reach 0.6 m/s)."""
    from _ring_bench import FIRST_PARTICLE, WEIGHT_A, WEIGHT_B, RingBench

    bench = RingBench(reactivate=active_set == "remove_and_add", particle_kg=particle_kg)
    n_particles = int((bench.w[FIRST_PARTICLE:] > 0).sum())
    accel = 2.0 / (2.0 + n_particles * particle_kg)
    odd = []
    for step in range(600):
        bench.step()
        n = bench.ch_n[0]
        v = bench.v[bench.ch_pt[0, 1:n - 2]]
        odd.append(np.sqrt(((v[1:-1] - 0.5 * (v[:-2] + v[2:])) ** 2).sum(axis=1).mean()))
    t = 600 * bench.dt
    assert bench.v[WEIGHT_A, 1] == pytest.approx(accel * t, rel=5e-3)
    assert bench.v[WEIGHT_B, 0] == pytest.approx(accel * t, rel=5e-3)
    n = bench.ch_n[0]
    geometric = np.linalg.norm(np.diff(bench.x[bench.ch_pt[0, :n - 1]], axis=0), axis=1).sum()
    assert geometric - bench.sp_rest[0, :n - 2].sum() < 1e-4
    assert max(odd[100:]) < 0.2


@pytest.mark.parametrize("compressed_m", [0.006, 0.02, 0.05])
def test_a_stretched_span_next_to_a_pushing_one_takes_tension(compressed_m):
    """A chain of four 0.1 m spans at rest, its first tether particle 4.6 mm beyond its rest
    length from weight A (span 0 stretched) and the next span compressed by ``compressed_m``;
    spans 1-3 were taut at the end of the last step (the re-activating solve's first guess).
    Solved together, span 1's push carries over to span 0, and both come out pushing. Taken out
    together, span 0 must still be tested on its own: it is stretched, so it pulls back to its
    rest length, to within the 3 um that XPBD's damping term leaves of one projection
    (c gamma / (1 + gamma), gamma = 6.5e-4; allow 1e-5 m). The solve once left it out with
    no run next to it to re-solve, so it stayed 4.6 mm long with no tension; in the double
    deployment with the capture tether that let a particle rattle between two spans, and a
    step with more substeps then turned the left-over stretch into speed (docs/model.md: the
    tension-only solve)."""
    from _chain_bench import FIRST_PARTICLE, ChainBench
    from _tether_bench import WEIGHT_A, WEIGHT_B

    bench = ChainBench(0.0, shape=lambda i: 0.0, sections=4, implicit_turn=False)
    x_m = [0.0, 0.1046, 0.2046 - compressed_m, 0.3046 - compressed_m, 0.4046 - compressed_m]
    slots = [WEIGHT_A, FIRST_PARTICLE, FIRST_PARTICLE + 1, FIRST_PARTICLE + 2, WEIGHT_B]
    for slot, x in zip(slots, x_m):
        bench.x[slot] = (x, 0.0, 0.0)
    bench.x0[:] = bench.x
    n = bench.ch_n[0]
    bench.ent_tension[0, 1:n - 2] = 1.0
    bench.step()
    spans_m = np.linalg.norm(np.diff(bench.x[bench.ch_pt[0, :n - 1]], axis=0), axis=1)
    assert spans_m[0] == pytest.approx(0.1, abs=1e-5)
    assert bench.ent_tension[0, 0] > 0.0
    assert spans_m[1] < 0.1                     # the compressed span stays slack


def test_energy_created_counts_falls_of_the_dissipated_energy():
    """D = W - (E - E0) may only grow. E jitters by +-1 mJ from sample to sample about a
    steady 10 mW of dissipation (0.5 mJ a 0.05 s sample): D then falls by 1.5 mJ on every
    other sample, and sampling every 20th (1 s) leaves that out. A real 2 J jump of E with no
    work done shows at either sampling (less the 10 mJ dissipated over the coarse interval)."""
    t = np.arange(200) * 0.05
    work = 2.0 * t
    jitter = 1e-3 * (-1.0) ** np.arange(len(t))
    energy = 1.0 + 1.99 * t + jitter
    rising_jitter = int((np.diff(jitter) > 0).sum())          # 99 of the 199 intervals
    assert energy_created_j(energy, work) == pytest.approx(rising_jitter * 1.5e-3)
    assert energy_created_j(energy, work, every=20) == 0.0
    jumped = energy + np.where(t >= 5.0, 2.0, 0.0)
    assert energy_created_j(jumped, work, every=20) == pytest.approx(2.0 - 0.01)
    assert energy_created_j(jumped, work) == pytest.approx(2.0 + rising_jitter * 1.5e-3)


class _AlternatingCount:
    """A substep rule that takes 1 and 2 substeps on alternate steps."""
    adaptive = True
    max_substeps = 2

    def __init__(self):
        self.steps = 0

    def substeps_for(self, _peak_tension_n):
        self.steps += 1
        return 1 if self.steps % 2 else 2


def test_alternating_substep_counts_make_no_energy():
    """The double deployment with the capture tether (0.19 g per 0.1 m section), 15 s, its
    substep count alternating between 1 and 2 from one step to the next. Neither count alone
    makes energy, and together they must not either: the tension-only solve's left-over
    stretch, corrected a step later in a substep half as long, turned into twice the speed and
    made 0.42 J by 15 s before the repair of the test above (the tension rule of the captures
    changes the count between steps)."""
    scenario = load_scenario("double", {"simulation.duration_s": 15.0,
                                        "simulation.substeps": 2,
                                        "tether.density_kg_m3": 149.8,
                                        "tether.section_length_m": 0.1})
    sim = Simulation(scenario, 15.0)
    sim.substep_rule = _AlternatingCount()
    energy_j, work_j = [], []
    for k in range(15_000):
        sim.step()
        if k % 50 == 0:
            energy_j.append(sim.energy_j()["total"])
            work_j.append(sim.winch_work_j)
    assert sim.substep_counts[1] == sim.substep_counts[2] == 7_500
    assert energy_created_j(np.array(energy_j), np.array(work_j)) < 1e-3 * energy_j[0]


def test_a_resumed_forward_sweep_gives_the_fresh_solve_to_the_bit():
    """The tension-only solve keeps each run's forward sweep and takes it up again after the
    rows that did not change (kernels._thomas_run). That is only allowed because it gives the
    same numbers: after a group is taken out of a run, and after it is put back with a new
    row, every re-solve must equal a solve from scratch bit for bit, and solve its rows."""
    rng = np.random.default_rng(7)
    m = 60
    diag = 2.0 + rng.random(m)
    off = -(0.5 + 0.4 * rng.random(m))
    scale = 1.0 + 0.1 * rng.random(m)
    rhs = rng.standard_normal(m)
    cp, fdl, dl = np.zeros(m), np.zeros(m), np.zeros(m)
    fstart = np.full(m, -1, dtype=np.int64)

    def solve(a, bnd):
        K._thomas_run(scale, off, diag, rhs, cp, fdl, dl, fstart, a, bnd)
        fresh = [np.zeros(m), np.zeros(m), np.zeros(m)]
        K._thomas_run(scale, off, diag, rhs, *fresh, np.full(m, -1, dtype=np.int64), a, bnd)
        assert np.array_equal(dl[a:bnd + 1], fresh[2][a:bnd + 1])
        x = dl[a:bnd + 1]
        lhs = diag[a:bnd + 1] * x
        lhs[1:] += scale[a + 1:bnd + 1] * off[a:bnd] * x[:-1]
        lhs[:-1] += scale[a:bnd] * off[a:bnd] * x[1:]
        assert np.abs(lhs - rhs[a:bnd + 1]).max() < 1e-12

    solve(0, m - 1)
    assert (fstart[:m - 1] == 0).all()          # the sweep was kept for every row but the last
    for c in (37, 52, 5):                       # take groups out: each run is solved again
        scale[c] = 0.0
        runs = np.split(np.arange(m), np.flatnonzero(scale == 0.0))
        for run in runs:
            run = run[scale[run] != 0.0]
            if run.size:
                solve(run[0], run[-1])

    def put_back(c):                            # with a new row, as the kernel does
        scale[c] = 1.05
        diag[c] = 2.5
        rhs[c] = 0.3
        fstart[c] = -1
        if c > 0:
            fstart[c - 1] = -1

    for c in (37, 52, 5):
        put_back(c)
    solve(0, m - 1)
    # the first row out and back: the run starts at it again, where its old sweep began
    scale[0] = 0.0
    solve(1, m - 1)
    put_back(0)
    solve(0, m - 1)


def test_a_rope_sliding_fast_over_a_ring_loses_nothing_to_it():
    """The same rope pulled by 30 N against 1 N over 6 m legs, so that it slides over the ring
    at up to 8 m/s: faster than any deployment draws tether through its rings. Each section
    that reaches the ring is passed through it; if that passage lost momentum, the rope would
    fall behind a = (F_B - F_A) / (M_A + M_B + m_tether). A ring with a capstan friction
    coefficient of only 0.013 would take 1 % of the pull at this tension; the test allows 1 %.
    (Sections of 1 g, so that the ~15 N tension stays under the solve's T* of 33 N.)"""
    from _ring_bench import FIRST_PARTICLE, WEIGHT_A, WEIGHT_B, RingBench

    bench = RingBench(force_b_n=30.0, leg_m=6.0, particle_kg=1e-3, capacity=400)
    n_particles = int((bench.w[FIRST_PARTICLE:] > 0).sum())
    accel = (30.0 - 1.0) / (2.0 + n_particles * 1e-3)
    for _ in range(600):
        bench.step()
    t = 600 * bench.dt
    assert accel * t > 8.0                      # it really slid fast
    assert bench.v[WEIGHT_B, 0] == pytest.approx(accel * t, rel=1e-2)
    assert bench.v[WEIGHT_A, 1] == pytest.approx(accel * t, rel=1e-2)


def _odd_even_growth(tension_n, implicit_turn, steps=3000, rule=None, counts=None,
                     final=None):
    """The mode's amplitude at the end and its largest on the way, over the initial one. An
    unstable mode grows 15-fold within 50 steps, then leaves the linear regime (spans go
    slack) and its amplitude wanders, so the largest value is the one that says it grew.
    rule: a SubstepRule that picks each step's substeps, as Simulation.step does (counts:
    a list that gets each step's count; final: a dict that gets the end state)."""
    from _chain_bench import ChainBench

    bench = ChainBench(tension_n, shape=lambda i: 1e-4 * (-1) ** i,
                       implicit_turn=implicit_turn)
    y0 = np.abs(bench.transverse_m()).max()
    largest = 0.0
    for _ in range(steps):
        if rule is not None:
            bench.n_sub = rule.substeps_for(K.peak_tension(bench.ent_tension, bench.ch_n))
        if counts is not None:
            counts.append(bench.n_sub)
        bench.step()
        largest = max(largest, np.abs(bench.transverse_m()).max())
    if final is not None:
        final.update(x=bench.x.copy(), v=bench.v.copy())
    return np.abs(bench.transverse_m()).max() / y0, largest / y0


def test_the_odd_even_transverse_mode_is_stable_at_any_tension():
    """A 2 m tether of 0.1 m, 0.188 g sections (the capture tether) at 1 ms, held taut between
    two weights, with its particles set off the line alternately by +-0.1 mm. Taking the
    tension's direction at the predicted positions, as one XPBD projection does, is for that
    mode the map y' = (1 - a)(y + h v) with a = 4 T h^2 / (m l): it diverges once a > 4/3,
    i.e. above T = m l / (3 h^2) = 6.27 N. So with the explicit turn (the default) the mode
    decays at 0.8 of that tension and grows at 1.25 of it; with the experimental implicit turn
    it decays up to 1000 N, 160 times the limit (the drive's torque limit allows 480 N per
    tether)."""
    limit_n = 1.88e-4 * 0.1 / (3 * 1e-3 ** 2)
    assert _odd_even_growth(0.8 * limit_n, implicit_turn=False)[0] < 1.0
    assert _odd_even_growth(1.25 * limit_n, implicit_turn=False)[1] > 10.0
    for tension_n in (0.8 * limit_n, 1.25 * limit_n, 20.0, 1000.0):
        assert _odd_even_growth(tension_n, implicit_turn=True)[0] < 1.0


def test_the_tension_rule_takes_the_substeps_the_stability_limit_needs():
    """`simulation.substep_rule: tension` on the same chain (explicit turn, at most 2
    substeps, fraction 0.5): at 1.25 times the 1-substep limit, where a fixed single substep
    lets the mode grow (previous test), every step after the first takes 2 substeps
    (T*(2) = 4 T*(1)) and the mode decays; at 0.3 times the limit every step takes 1 and the
    run is the fixed 1-substep run to the bit; at 3.5 times it (22 N, past the fraction of
    T*(2) but under T*(2)) the rule stays at its cap of 2 and the mode still decays."""
    from tethered_net_sim.substep_rule import SubstepRule

    limit_n = 1.88e-4 * 0.1 / (3 * 1e-3 ** 2)
    rule = SubstepRule(2, adaptive=True, limit_one_substep_n=limit_n, tension_fraction=0.5)
    counts = []
    assert _odd_even_growth(1.25 * limit_n, False, rule=rule, counts=counts)[0] < 1.0
    assert counts[0] == 1 and set(counts[1:]) == {2}
    counts, ruled, fixed = [], {}, {}
    _odd_even_growth(0.3 * limit_n, False, rule=rule, counts=counts, final=ruled)
    _odd_even_growth(0.3 * limit_n, False, final=fixed)
    assert set(counts) == {1}
    assert np.array_equal(ruled["x"], fixed["x"]) and np.array_equal(ruled["v"], fixed["v"])
    counts = []
    assert _odd_even_growth(3.5 * limit_n, False, rule=rule, counts=counts)[0] < 1.0
    assert set(counts[1:]) == {2}


def test_the_substep_rule_picks_the_fewest_substeps_within_the_fraction():
    """n substeps for a peak tension T when T <= f T*(1) n^2 and not for n - 1; the cap
    otherwise (a NaN tension too); `fixed` always takes the cap; bad settings are refused."""
    from tethered_net_sim.substep_rule import SubstepRule

    rule = SubstepRule(4, adaptive=True, limit_one_substep_n=6.0, tension_fraction=0.5)
    cases = [(0.0, 1), (3.0, 1), (3.0001, 2), (12.0, 2), (12.5, 3), (27.0, 3), (27.1, 4),
             (1e6, 4), (float("nan"), 4)]
    for tension_n, n in cases:
        assert rule.substeps_for(tension_n) == n, tension_n
    fixed = SubstepRule(4, adaptive=False, limit_one_substep_n=6.0)
    assert {fixed.substeps_for(t) for t, _ in cases} == {4}
    assert SubstepRule(1, adaptive=True, limit_one_substep_n=6.0).substeps_for(1e6) == 1
    for kwargs in ({"tension_fraction": 0.0}, {"tension_fraction": 1.5},
                   {"limit_one_substep_n": 0.0}):
        with pytest.raises(ValueError, match=next(iter(kwargs))):
            SubstepRule(2, adaptive=True, **{"limit_one_substep_n": 6.0, **kwargs})
    with pytest.raises(ValueError, match="max_substeps"):
        SubstepRule(0)


@pytest.mark.parametrize("implicit_turn", [True, False])
@pytest.mark.parametrize("tension_n", [2.0, 5.0])
def test_a_resolved_transverse_wave_keeps_its_frequency(tension_n, implicit_turn):
    """The implicit turn must only tame the modes the chain cannot resolve. The fundamental
    mode of the same tether (20 sections, ends on 1 kg weights), below the explicit limit, has
    the discrete string's angular frequency w = 2 sqrt(T / (m l)) sin(pi / (2 N)) (2 N, 5 N:
    51.1, 80.8 rad/s). Its period, from the middle particle's zero crossings over 4 periods, is
    within 1 % of that with and without the turn. The projection damps it as backward Euler
    does, by (1 + (w h)^2)^(-pi / (w h)) a period (0.85 and 0.77 here; the tether's own
    damping is axial and does not enter), and the turn does not add to that: the measured
    ratio is within 2 % of it."""
    from _chain_bench import ChainBench

    n, m, l, h = 20, 1.88e-4, 0.1, 1e-3
    omega = 2.0 * np.sqrt(tension_n / (m * l)) * np.sin(np.pi / (2 * n))
    bench = ChainBench(tension_n, shape=lambda i: 1e-3 * np.sin(np.pi * i / n), sections=n,
                       implicit_turn=implicit_turn)
    mid = n // 2 - 1
    y = [bench.transverse_m()[mid]]
    period_steps = int(round(2 * np.pi / omega / h))
    for _ in range(4 * period_steps + 10):
        bench.step()
        y.append(bench.transverse_m()[mid])
    y = np.array(y)
    crossings = [k - y[k] / (y[k + 1] - y[k]) for k in range(len(y) - 1)
                 if y[k] > 0 >= y[k + 1] or y[k] < 0 <= y[k + 1]]
    assert 2 * np.mean(np.diff(crossings)) * h == pytest.approx(2 * np.pi / omega, rel=0.01)
    peaks = [np.abs(y[k * period_steps:(k + 1) * period_steps]).max() for k in range(4)]
    ratio = (peaks[3] / peaks[1]) ** 0.5
    wh = omega * h
    assert ratio == pytest.approx((1 + wh ** 2) ** (-np.pi / wh), rel=0.02)


def _pay_out_one_section(payout, along_m_s):
    """The double deployment at 2 s; the drum turned to give 1.7 sections of rest in the
    anchor span, the tether's end section moving at `along_m_s` along the tether (away from
    the drum when positive) plus a sideways 0.3 m/s. Returns what the topology update made."""
    sim = _sim("double", winch__payout_velocity=payout, simulation__duration_s=3.0)
    sim.run(2.0)
    t = 0
    n = sim.ch_n[t]
    anchor, q = sim.ch_pt[t, n - 1], sim.ch_pt[t, n - 2]
    section = sim.cable[K.C_SECTION]
    span_rest = sim.anchor_base[t] - sim.winch_radius_m * sim.winch[K.W_THETA]
    sim.winch[K.W_THETA] -= (1.7 * section - span_rest) / sim.winch_radius_m
    a_vel = np.array([[0.01, -0.02, 0.03]] * sim.n_tethers)
    u = sim.x[q] - sim.x[anchor]
    u /= np.linalg.norm(u)
    side = np.array([0.3, 0.0, 0.0]) - 0.3 * u[0] * u
    sim.v[q] = a_vel[0] + along_m_s * u + side
    xa, xq = sim.x[anchor].copy(), sim.x[q].copy()
    impulse = np.zeros((sim.n_tethers, 3))
    status = K.update_topology(sim.x, sim.v, sim.w, sim.ch_pt, sim.ch_ring, sim.ch_cool,
                               sim.ch_n, sim.sp_rest, sim.anchor_base, a_vel, impulse,
                               sim.winch, sim.cable, sim.pool, sim.pool_n,
                               sim.first_tether_particle)
    if status != K.OK or sim.ch_n[t] != n + 1:
        sim.close()
        pytest.fail(f"no section paid out (status {status})")
    return dict(sim=sim, r=sim.ch_pt[t, n - 1], xa=xa, xq=xq, u=u, a_vel=a_vel[0],
                section=section, impulse=impulse[t])


@pytest.mark.parametrize("payout", ["tether", "chaser"])
def test_a_paid_out_section_starts_as_the_payout_rule_says(payout):
    """`tether`: the new section moves with the anchor plus the tether's speed along itself
    (material off a turning drum); `chaser`: with the anchor alone, so paying out adds no
    kinetic energy relative to the chaser. Either way the chaser gives the momentum."""
    p = _pay_out_one_section(payout, 1.5)
    with p["sim"] as sim:
        expected = p["a_vel"] + (1.5 * p["u"] if payout == "tether" else 0.0)
        np.testing.assert_allclose(sim.v[p["r"]], expected, atol=1e-12)
        np.testing.assert_allclose(p["impulse"], -sim.cable[K.C_MASS] * sim.v[p["r"]],
                                   atol=1e-15)


@pytest.mark.parametrize("winch", ["free", "spool_out", "reel_in", "spool_out_tether_rule"])
def test_linear_momentum_of_the_isolated_system_is_conserved(winch):
    payout = "tether" if winch.endswith("_tether_rule") else "chaser"
    winch = winch.removesuffix("_tether_rule")
    sim = _sim("double", simulation__duration_s=10.0, winch__payout_velocity=payout)
    with sim:
        sim.run(6.0)
        p0 = sim.linear_momentum_n_s()
        count0 = sim.tether_particle_count()
        if winch == "spool_out":
            sim.set_winch_command("velocity", -60.0)  # 3.1 m/s out: particles paid out
        elif winch == "reel_in":
            sim.set_winch_command("velocity", 40.0)   # 2.1 m/s in: particles reeled on
        sim.run(1.5)
        p1 = sim.linear_momentum_n_s()
        if winch == "spool_out":
            assert sim.tether_particle_count() > count0
        elif winch == "reel_in":
            assert sim.tether_particle_count() < count0
    # p0 is about 5.7 kg m/s along -z; round-off over 1,500 steps stays far below 1e-8
    assert np.linalg.norm(p0) > 1.0
    assert np.abs(p1 - p0).max() < 1e-8


def _spun_reel_in_drift(name: str, substeps: int) -> tuple[float, float, float]:
    """|L(0)|, |L(1.5 s) - L(0)| of the whole system and the change of the chaser's own
    angular momentum, about the world origin, for a net set spinning at 0.2 rad/s about z
    (its centre's vertical) 6 s into its deployment and then reeled in at 40 rad/s."""
    sim = _sim(name, simulation__duration_s=10.0, simulation__substeps=substeps)
    with sim:
        sim.run(6.0)
        used = int(sim.pool_n[1])
        live = sim.w[:used] > 0
        x, v = sim.x[:used], sim.v[:used]
        v[live] += np.cross([0.0, 0.0, 0.2], x[live] - x[live].mean(axis=0))
        total0, chaser0 = sim.angular_momentum_n_m_s(), sim.rigid.angular_momentum_n_m_s()
        sim.set_winch_command("velocity", 40.0)
        sim.run(1.5)
        total1, chaser1 = sim.angular_momentum_n_m_s(), sim.rigid.angular_momentum_n_m_s()
    return (float(np.linalg.norm(total0)), float(np.linalg.norm(total1 - total0)),
            float(np.linalg.norm(chaser1 - chaser0)))


@pytest.mark.parametrize("name", ["center", "double"])
def test_angular_momentum_of_the_isolated_system_is_conserved_to_first_order(name):
    """Nothing outside acts on net, tethers, chaser and drum, so their angular momentum is
    constant. The threads, tether spans and rings act along lines through the particles they
    join, and the chaser takes the tethers' impulse where they leave the drum, so none of
    them makes any; what remains is the first-order method's own error, which falls as the
    step: a spinning net (about 58-70 N m s) reeled in for 1.5 s keeps it within 1e-4 of
    itself at 1 substep (measured 2.1e-5 in both) and 4 substeps take the drift to under a
    third (measured a quarter, 1/4 being first order). In `center` the reel-in's snap takes
    the chaser's own angular momentum through 0.2-0.6 N m s: that exchange is in balance.
    A tether impulse put on the chaser at its centre of mass instead would leave it out and
    not fall with the substeps, which do not change the rigid step. The reel's spin,
    I_w omega_w = 1.25e-4 x 40 = 0.005 N m s, is left out of the sum and of the chaser alike
    (the chaser takes the drum's tension where it leaves the drum, as a drum fixed to it
    would pass it on)."""
    size, drift_1, chaser_1 = _spun_reel_in_drift(name, 1)
    _, drift_4, _ = _spun_reel_in_drift(name, 4)
    assert size > 50.0
    assert drift_1 < 1e-4 * size
    assert drift_4 < drift_1 / 3.0
    if name == "center":
        assert chaser_1 > 0.1            # the coupling to the chaser is exercised


def test_locked_winch_keeps_the_tether_length_up_to_elastic_stretch():
    sim = _sim("center", winch__mode="locked", simulation__duration_s=8.0)
    ea = sim.cable[K.C_EA]
    with sim:
        length0 = sim.tether_lengths_m()[0]
        taut_seen = False
        for _ in range(80):
            sim.run(0.1)
            assert sim.tether_lengths_m()[0] == pytest.approx(length0, abs=1e-12)
            geometric = sim.tether_geometric_lengths_m()[0]
            stretch = sim.tether_max_tension_n()[0] / ea
            # elastic stretch, plus 0.1 % for the solver's residual in one step
            assert geometric <= length0 * (1.0 + stretch + 1e-3)
            taut_seen |= geometric > 0.999 * length0
        assert taut_seen


def test_same_inputs_give_bit_identical_outputs():
    runs = []
    for _ in range(2):
        with _sim("double", simulation__duration_s=1.0) as sim:
            sim.run(1.0)
            runs.append((sim.x.copy(), sim.v.copy(), sim.winch.copy(),
                         sim.rigid.position_m.copy()))
    for a, b in zip(*runs):
        assert np.array_equal(a, b)


def test_net_size_comes_from_the_parameters():
    """A 12 m net of 2 m mesh (issue #2): 7 x 7 nodes, 84 threads and 4 corner threads (of
    the net's material), the threads' mass lumped into the nodes, and it deploys unchanged:
    stowed at the stowing ratio's 0.1^2 of its area, it opens to over half of it in 6 s
    (0.55 measured; the 22 m net takes about 13 s), with its tethers through their rings."""
    from tethered_net_sim.metrics import mouth_area_ratio

    sim = _sim("double", net__side_length_m=12.0, net__mesh_length_m=2.0,
               simulation__duration_s=6.0)
    with sim:
        net = sim.net
        assert net.nodes_per_side == 7
        assert net.n_net_nodes == 49
        assert len(sim.nc_i) == 2 * 7 * 6 + 4
        # the 84 threads of 2 m, and half of each corner thread at its net corner
        sc = sim.scenario
        mass_kg = sc.net.density_kg_m3 * np.pi * (
            sc.net.thread_radius_m ** 2 * (2 * 7 * 6 * 2.0)
            + 4 * 0.5 * sc.corner_masses.thread_radius_m ** 2 * sc.corner_masses.thread_length_m)
        assert net.net_proper_mass_kg == pytest.approx(mass_kg, rel=1e-12)
        assert net.masses_kg[:49].sum() == pytest.approx(mass_kg, rel=1e-12)
        assert mouth_area_ratio(sim.x, net.perimeter_nodes, 12.0) == pytest.approx(0.01)
        sim.run(6.0)
        assert np.isfinite(sim.x).all()
        assert mouth_area_ratio(sim.x, net.perimeter_nodes, 12.0) > 0.5
        assert sim.tether_lengths_m().min() > 0.0


def test_winch_torque_balances_tension_when_reeling_in(deployed_double):
    """Velocity mode at steady rate: torque = sum of drum tensions x (r_w + r_t) (Eq. 2.4)."""
    sim = deployed_double
    sim.set_winch_command("velocity", 20.0)  # 1 m/s in: takes up the free winch's slack
    sim.run(0.01)
    for _ in range(20000):
        tension = sum(sim.span_tensions_n(t)[-1] for t in range(sim.n_tethers))
        if tension > 0.1:
            break
        sim.step()
    torque = sim.winch_reading().torque_n_m
    assert tension > 0.1
    assert torque > 0.0
    assert torque == pytest.approx(tension * sim.winch_radius_m, rel=1e-6)


def test_free_drum_bearing_drag_decays_the_rate_and_is_reported_as_torque():
    """winch.free_damping_n_m_s (0 for the thesis' drum) is a viscous bearing drag, I dw/dt =
    -c w with no tether pulling: the rate decays as exp(-c t / I) (implicit Euler at 1 ms:
    0.2 % slow after two time constants) and the step's torque is -c w."""
    from _bench import ParticleBench

    bench = ParticleBench(np.zeros((0, 16)), [1.0], 0.01)
    bench.winch[K.W_INERTIA] = 1.25e-4
    c = 2.5e-4                                      # c / I = 2 /s
    bench.winch[K.W_MODE] = K.MODE_FREE
    bench.winch[K.W_FREE_DAMPING] = c
    bench.winch[K.W_OMEGA] = -10.0                   # paying out at 10 rad/s
    for _ in range(1000):
        bench.step()
        assert bench.winch[K.W_TORQUE_OUT] == pytest.approx(-c * bench.winch[K.W_OMEGA],
                                                            rel=1e-9)
    assert bench.winch[K.W_OMEGA] == pytest.approx(-10.0 * np.exp(-2.0), rel=5e-3)
    assert bench.winch[K.W_TORQUE_OUT] > 0.0        # drag opposes paying out: reel-in sense


DRUM_INERTIA = 1.25e-4                # kg m^2: the thesis drum, 0.5 m_w r_w^2


def _motor(command_rad_s: float, *, torque_max_n_m: float = 50.0,
           rate_max_rad_s: float = 200.0):
    """The drum alone (no tether) in velocity mode, from rest."""
    from _bench import ParticleBench

    bench = ParticleBench(np.zeros((0, 16)), [1.0], 0.01)
    bench.winch[K.W_INERTIA] = DRUM_INERTIA
    bench.winch[K.W_MODE] = K.MODE_VELOCITY
    bench.winch[K.W_TORQUE_MAX] = torque_max_n_m
    bench.winch[K.W_OMEGA_MAX] = rate_max_rad_s
    bench.winch[K.W_OMEGA_CMD] = command_rad_s
    return bench


def test_the_motor_torque_includes_the_drum_inertia():
    """With no tether the motor's whole torque is the drum's inertia: I (w1 - w0) / h to
    reach the commanded rate in one step (2.5 N m for 20 rad/s), then none to hold it. The
    reeling-in balance below only sees the tension part."""
    bench = _motor(20.0)
    bench.step()
    assert bench.winch[K.W_OMEGA] == 20.0
    assert bench.winch[K.W_TORQUE_OUT] == pytest.approx(DRUM_INERTIA * 20.0 / bench.dt,
                                                        rel=1e-12)
    bench.step()
    assert bench.winch[K.W_TORQUE_OUT] == 0.0


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_a_torque_limited_motor_accelerates_the_drum_at_its_limit(sign):
    """A motor limited to 0.02 N m cannot reach 50 rad/s in a step, in either sense: it is
    saturated, gives exactly its limit, and the drum's rate grows as tau t / I (16 rad/s
    after 0.1 s; exact arithmetic, so 1e-9 only covers rounding)."""
    bench = _motor(sign * 50.0, torque_max_n_m=0.02)
    for _ in range(100):
        bench.step()
        assert bench.winch[K.W_SATURATED] == 1.0
        assert bench.winch[K.W_TORQUE_OUT] == sign * 0.02
    assert bench.winch[K.W_OMEGA] == pytest.approx(sign * 100 * bench.dt * 0.02 / DRUM_INERTIA,
                                                   rel=1e-9)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_the_drum_rate_is_held_to_its_limit_both_ways(sign):
    """A command of 300 rad/s reeling in or paying out, with a 200 rad/s drum: 200."""
    bench = _motor(sign * 300.0, torque_max_n_m=1e6)
    bench.step()
    assert bench.winch[K.W_OMEGA] == sign * 200.0


def test_a_ring_reeled_up_to_the_drum_stops_it_and_makes_no_energy():
    """Reeling in a net at rest (chaser held) draws its centre ring up to the drum, and a
    ring cannot be wound on: from then on the drum stands still although the motor is still
    commanded to reel in, the tether keeps its length, and no energy is made. Before the stop
    the winch went on shortening the group through the ring below zero rest length: 900 N in
    the tether and the energy balance off by hundreds of joules within 5 s."""
    sim = _sim("double", tether__initial_layout="threaded", simulation__duration_s=6.0,
               initial_conditions__corner_mass_speed_m_s=0.0)
    with sim:
        sim.rigid.set_station_keeping(True)
        sim.set_winch_command("velocity", 1.0 / sim.winch_radius_m)   # 1 m/s in
        e0 = sim.energy_j()["total"]
        energy, work = [], []
        while sim.ring_at_drum_time_s is None and sim.time_s < 5.0:
            sim.step()
        assert sim.ring_at_drum_time_s is not None
        sim.run(0.01)   # the drum's last substeps of motion
        length_stop = sim.tether_lengths_m()
        for _ in range(400):
            sim.run(0.01)
            energy.append(sim.energy_j()["total"] - e0)
            work.append(sim.winch_work_j)
            assert abs(sim.winch_reading().rate_rad_s) < 1e-9   # rounding of the shares
        # the stop keeps W_RING_STOP of rest between the drum and the ring
        assert sim.tether_lengths_m() == pytest.approx(length_stop, abs=1e-9)
        assert sim.tether_max_tension_n().max() < 5.0
        # 0.1 s apart, past the strain energy's step-to-step jitter (1.2 mJ at 10 ms): a
        # thousandth of a joule, under 1 % of what the winch put in
        assert energy_created_j(np.array(energy), np.array(work), every=10) < 1e-3
        assert work[-1] > 0.1


def test_a_long_span_is_split_until_each_holds_at_most_the_split_limit():
    """A plain span holding ten sections of rest (1 m at 0.1 m sections) is split at its
    middle, one split per span per call, until each span holds at most 2.5 sections: four
    spans of 0.25 m, three new particles on the line between its ends, the rest conserved,
    and each new particle starting at the chaser's velocity with its momentum taken from
    the chaser (as a paid-out section)."""
    cap = 16
    x = np.zeros((cap, 3))
    v = np.zeros((cap, 3))
    w = np.zeros(cap)
    x[1] = (1.0, 0.0, 0.0)
    x[2] = (1.0, 0.0, 0.5)                                   # the anchor
    w[:2] = 1.0 / 1.88e-4
    ch_pt = np.zeros((1, cap), dtype=np.int64)
    ch_pt[0, :3] = (0, 1, 2)
    ch_ring = np.zeros((1, cap), dtype=np.bool_)
    ch_cool = np.zeros((1, cap), dtype=np.uint8)
    ch_n = np.array([3])
    sp_rest = np.zeros((1, cap))
    sp_rest[0, 0] = 1.0
    a_vel = np.array([[0.3, -0.2, 0.1]])
    impulse = np.zeros((1, 3))
    cable = np.zeros(K.CABLE_FIELDS)
    cable[K.C_SECTION] = 0.1
    cable[K.C_MASS] = 1.88e-4
    cable[K.C_SPLIT] = 2.5
    pool = np.zeros(cap, dtype=np.int64)
    pool[: cap - 3] = np.arange(cap - 1, 2, -1)
    pool_n = np.array([cap - 3, 3])
    for _ in range(4):
        assert K._split_long_spans(x, v, w, ch_pt, ch_ring, ch_cool, ch_n, sp_rest, a_vel,
                                   impulse, cable, pool, pool_n, 0) == K.OK
    n = int(ch_n[0])
    assert n == 6 and ch_pt[0, 0] == 0 and ch_pt[0, n - 2] == 1 and ch_pt[0, n - 1] == 2
    assert sp_rest[0, : n - 2] == pytest.approx([0.25] * 4, abs=1e-15)
    new = ch_pt[0, 1: n - 2]
    assert x[new, 0] == pytest.approx([0.25, 0.5, 0.75]) and not x[new, 1:].any()
    assert v[new] == pytest.approx(np.repeat(a_vel, 3, axis=0))
    assert impulse[0] == pytest.approx(-3 * 1.88e-4 * a_vel[0])
    assert (w[new] == 1.0 / 1.88e-4).all()


def test_the_tether_keeps_a_particle_per_section_while_a_ring_sits_at_the_drum():
    """In the coarse capture free flight (`free` as shipped) the centre ring is drawn up to
    the drum at 3.8-6.2 s, and the drum pays out through it (docs/capture.md: the coarse free
    flight). No section was cut at the anchor then, and up to 8.7 m of tether went into one
    particle-free span: about a tenth of the tether's mass was missing, and the span could
    not wrap the target. Now no span but the anchor's holds more than 2.5 sections, and the
    tether keeps a particle for every 0.11 m of its length or less."""
    sim = _sim("free", simulation__duration_s=8.0)
    with sim:
        for _ in range(80):
            sim.run(0.1)
            for t in range(sim.n_tethers):
                n = sim.ch_n[t]
                assert sim.sp_rest[t, : n - 2].max() <= 0.25 + 1e-12
                particles = int((sim.ch_pt[t, :n] >= sim.first_tether_particle).sum())
                assert sim.tether_lengths_m()[t] / particles < 0.11


# ---------------------- winch work, pay-out and holding a moving chaser (from a mutation audit)

def test_the_motors_work_on_a_drum_without_tether_is_its_kinetic_energy():
    """`none` (no tether): a motor limited to 1 mN m spins the drum up at a constant
    torque, so its rate grows linearly and the work, torque times the step's mean rate, is
    I w^2 / 2 to rounding (1e-9 relative over 1000 steps). A work summed with each step's end
    rate is a step's worth too large: 1/1000."""
    scenario = load_scenario("none", {"winch.mode": "velocity",
                                      "winch.commanded_rate_rad_s": 100.0,
                                      "winch.max_torque_n_m": 0.001,
                                      "simulation.duration_s": 1.0})
    with Simulation(scenario) as sim:
        assert sim.n_tethers == 0
        drum0 = sim.energy_j()["drum"]
        sim.run(1.0)
        reading = sim.winch_reading()
        assert reading.saturated_fraction == 1.0 and reading.torque_n_m == 0.001
        assert reading.rate_rad_s == pytest.approx(0.001 / scenario.winch.inertia_kg_m2,
                                                   rel=1e-9)      # 8 rad/s after 1 s
        assert sim.winch_work_j == pytest.approx(sim.energy_j()["drum"] - drum0, rel=1e-9)


def test_a_section_moving_back_towards_the_drum_is_paid_out_at_the_anchors_speed():
    """`tether` rule, the tether's end moving 1.5 m/s towards the drum: material does not come
    off a drum backwards, so the new section moves with the anchor alone (the clamp at 0),
    not at -1.5 m/s along the tether. Exact to rounding (1e-12 m/s)."""
    p = _pay_out_one_section("tether", -1.5)
    with p["sim"] as sim:
        np.testing.assert_allclose(sim.v[p["r"]], p["a_vel"], rtol=0, atol=1e-12)


@pytest.mark.parametrize("payout", ["chaser", "tether"])
def test_the_new_section_is_placed_one_section_of_rest_from_the_old_end(payout):
    """The new particle goes on the straight line from the anchor to the old end particle q,
    with the new span r-q holding `section` of rest: it sits at the fraction section /
    s_anchor of the way from q, so the new span is stretched as much as the anchor span
    was, and the anchor span keeps s_anchor - section. 1e-12 m: rounding of one lerp."""
    p = _pay_out_one_section(payout, 1.5)
    with p["sim"] as sim:
        t = 0
        n = sim.ch_n[t]
        xa, xq, s = p["xa"], p["xq"], p["section"]
        s_anchor = 1.7 * s
        expected = xq + (xa - xq) * (s / s_anchor)
        np.testing.assert_allclose(sim.x[p["r"]], expected, rtol=0, atol=1e-12)
        assert sim.sp_rest[t, n - 3] == s
        assert sim.anchor_base[t] - sim.winch_radius_m * sim.winch[K.W_THETA] == \
            pytest.approx(s_anchor - s, rel=1e-9)


def test_a_moving_chaser_held_is_at_rest_where_it_was():
    """A chaser drifting at 0.2 m/s, held: its velocity reads 0 at once and it stays put over
    1 s of steps with no force. 1e-9 m: PyBullet's fixed constraint at maxForce 1e9 holds a
    body at rest to round-off; a chaser still moving at 0.2 m/s would be 2e-4 m off after
    one 1 ms step before the constraint caught it."""
    world = RigidWorld(load_scenario("free"))
    try:
        pb.resetBaseVelocity(world.body, [0.1, 0.0, -0.2], [0.0, 0.0, 0.0],
                             physicsClientId=world._client)
        world.step((0.0, 0.0, 0.0), world.anchor_state()[0])
        held_at = world.position_m
        world.set_station_keeping(True)
        assert world.station_keeping
        np.testing.assert_array_equal(world.velocity_m_s, 0.0)
        for _ in range(1000):
            world.step((0.0, 0.0, 0.0), world.anchor_state()[0])
        np.testing.assert_allclose(world.position_m, held_at, rtol=0, atol=1e-9)
        np.testing.assert_allclose(world.velocity_m_s, 0.0, rtol=0, atol=1e-9)
        world.set_station_keeping(False)
        assert not world.station_keeping
    finally:
        world.close()
