"""Net-target contact: Kelvin-Voigt normal force, Coulomb friction, no tunnelling, the reaction
on the target, and the station-keeping chaser."""
from __future__ import annotations

import math
import types
from pathlib import Path

import numpy as np
import pytest

from _bench import ParticleBench
from tethered_net_sim import kernels as K
from tethered_net_sim.scenario import load_scenario
from tethered_net_sim.simulation import Simulation
from tethered_net_sim.target_model import (TargetModelError, load_target_geometry, rpy_matrix)

DATA = Path(__file__).parent / "data"
ZENIT = Path(__file__).parent.parent / "tethered_net_sim" / "targets" / "zenit2.urdf"
NODE_KG = 0.002      # about a net node (1.12 kg / 529)
NODE_R = 0.01


def _zenit_bench(**kw) -> tuple[ParticleBench, float]:
    g = load_target_geometry(ZENIT)
    bench = ParticleBench(g.shapes, [NODE_KG], NODE_R, bound_m=g.bounding_radius_m,
                          sweep_m=0.25 * g.min_feature_m, **kw)
    top = 1.95 + NODE_R   # top of the main body (axis along the body's y) plus the node radius
    return bench, top


def test_zenit_urdf_matches_the_thesis():
    g = load_target_geometry(ZENIT)
    assert g.mass_kg == 9000.0
    assert g.inertia_kg_m2 == (94880.0, 46295.5, 94880.0)       # Eq 4.1
    ys = []
    radii = []
    for row in g.shapes:
        axis = row[4:13].reshape(3, 3)[:, 2]
        assert abs(abs(axis[1]) - 1.0) < 1e-12                  # along the body's y
        ys += [row[2] - row[14], row[2] + row[14]]
        radii.append(row[13])
    assert max(ys) - min(ys) == pytest.approx(11.0)              # 11 m long
    assert 2 * max(radii) == pytest.approx(3.9)                  # 3.9 m across


def test_bad_urdf_is_named(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot><link name='a'><inertial><mass value='1'/>"
                   "<inertia ixx='1' iyy='1' izz='1'/></inertial>"
                   "<collision><geometry><mesh filename='x.stl'/></geometry></collision>"
                   "</link></robot>")
    with pytest.raises(TargetModelError, match="mesh"):
        load_target_geometry(bad)
    (tmp_path / "junk.urdf").write_text("not xml")
    with pytest.raises(TargetModelError, match="junk.urdf"):
        load_target_geometry(tmp_path / "junk.urdf")


def test_node_pressed_onto_target_gets_the_kelvin_voigt_force():
    """At rest under a steady push F the contact force is F and the penetration F/k."""
    for k_n, force in ((1000.0, 1.0), (5000.0, 0.2)):
        bench, top = _zenit_bench(stiffness=k_n, damping=1.0)
        bench.x[0] = [0.0, 1.5, top + 0.001]
        bench.f_ext[0] = [0.0, 0.0, -force]
        for _ in range(3000):
            out = bench.step()
        penetration = top - bench.x[0, 2]
        assert penetration == pytest.approx(force / k_n, rel=1e-6)
        assert out[K.O_NORMAL_FORCE] == pytest.approx(force, rel=1e-6)
        assert out[K.O_IMPULSE + 2] == pytest.approx(-force * bench.dt, rel=1e-6)


def test_contact_force_is_stiffness_times_depth_plus_damping_times_rate():
    """During an impact, at every step in contact: F = k d + c d', with d and d' the end-of-step
    penetration and its rate (the implicit Kelvin-Voigt law), until the force would pull."""
    k_n, c_n = 1000.0, 1.0
    bench, top = _zenit_bench(stiffness=k_n, damping=c_n, mu=0.0)
    bench.x[0] = [0.0, 1.5, top + 0.0015]
    bench.v[0] = [0.0, 0.0, -2.0]
    checked = 0
    for _ in range(40):
        out = bench.step()
        depth = top - bench.x[0, 2]
        rate = -bench.v[0, 2]
        expected = k_n * depth + c_n * rate
        if out[K.O_CONTACTS] > 0 and expected > 0:
            assert out[K.O_NORMAL_FORCE] == pytest.approx(expected, rel=1e-9)
            checked += 1
    assert checked >= 3


def _reference_impact(m, k, c, v0, dt=1e-7):
    """Explicit small-step integration of m d'' = -max(0, k d + c d') from d = 0, d' = v0."""
    d, rate, d_max = 0.0, v0, 0.0
    while True:
        f = max(0.0, k * d + c * rate) if d > 0.0 else 0.0
        rate -= f / m * dt
        d += rate * dt
        d_max = max(d_max, d)
        if d < 0.0 and rate < 0.0:
            return d_max, -rate


@pytest.mark.parametrize("damping", [0.0, 1.0])
def test_impact_converges_to_the_small_step_reference(damping):
    """At small substeps the implicit contact reproduces the Kelvin-Voigt ODE: peak
    penetration and rebound speed within 3 % of a 0.1 us explicit reference (the residual is
    the contact's start falling within a substep)."""
    k_n, v0 = 1000.0, 2.0
    d_ref, v_ref = _reference_impact(NODE_KG, k_n, damping, v0)
    bench, top = _zenit_bench(stiffness=k_n, damping=damping, mu=0.0, n_sub=100)
    bench.x[0] = [0.0, 1.5, top + 1e-6]
    bench.v[0] = [0.0, 0.0, -v0]
    d_max = 0.0
    for _ in range(30):
        bench.step()
        d_max = max(d_max, top - bench.x[0, 2])
    assert d_max == pytest.approx(d_ref, rel=0.03)
    assert bench.v[0, 2] == pytest.approx(v_ref, rel=0.03)


MU = 0.3


@pytest.mark.parametrize("offset_deg", [-3.0, 3.0])
def test_friction_holds_below_the_friction_angle_and_slides_above(offset_deg):
    g = load_target_geometry(DATA / "plate.urdf")
    theta = math.atan(MU) + math.radians(offset_deg)
    rot = rpy_matrix(0.0, theta, 0.0)
    bench = ParticleBench(g.shapes, [NODE_KG], NODE_R, mu=MU, rotation=rot,
                          bound_m=g.bounding_radius_m, sweep_m=0.25 * g.min_feature_m)
    normal = rot @ np.array([0.0, 0.0, 1.0])
    downhill = rot @ np.array([1.0, 0.0, 0.0])
    weight = NODE_KG * 9.81
    bench.x[0] = normal * (0.01 + NODE_R)
    bench.f_ext[0] = [0.0, 0.0, -weight]
    track = []
    for _ in range(1000):
        bench.step()
        track.append(bench.x[0] @ downhill)
    track = np.array(track) - track[0]
    if offset_deg < 0:
        assert abs(track[-1]) < 1e-5                       # stuck (settling only)
    else:
        t = np.arange(1, 1001) * bench.dt
        accel = 2 * (track[-1] - track[499]) / (t[-1] ** 2 - t[499] ** 2)
        expected = 9.81 * (math.sin(theta) - MU * math.cos(theta))
        assert accel == pytest.approx(expected, rel=0.01)  # Coulomb: g (sin - mu cos)


def test_the_tether_takes_its_own_friction_coefficient():
    """`contact.tether_friction_coefficient`: on a plate tilted 3 deg below the net's friction
    angle, a net node (mu 0.3) holds while a tether particle beside it (its own mu 0) slides
    down at g sin(theta), and one with mu 0.3 again holds like the node."""
    g = load_target_geometry(DATA / "plate.urdf")
    theta = math.atan(MU) - math.radians(3.0)
    rot = rpy_matrix(0.0, theta, 0.0)
    normal = rot @ np.array([0.0, 0.0, 1.0])
    downhill = rot @ np.array([1.0, 0.0, 0.0])
    across = rot @ np.array([0.0, 1.0, 0.0])
    for tether_mu, tether_slides in ((0.0, True), (MU, False)):
        bench = ParticleBench(g.shapes, [NODE_KG, NODE_KG], NODE_R, mu=MU, rotation=rot,
                              bound_m=g.bounding_radius_m, sweep_m=0.25 * g.min_feature_m,
                              tether_mu=tether_mu, first_tether=1)
        for p, side in ((0, -0.1), (1, 0.1)):
            bench.x[p] = normal * (0.01 + NODE_R) + side * across
            bench.f_ext[p] = [0.0, 0.0, -NODE_KG * 9.81]
        start = bench.x @ downhill
        for _ in range(500):
            bench.step()
        moved = bench.x @ downhill - start
        assert abs(moved[0]) < 1e-5                                # the net node holds
        t = 500 * bench.dt
        if tether_slides:
            # from rest at g sin(theta), less the first steps' settling onto the plate
            assert moved[1] == pytest.approx(0.5 * 9.81 * math.sin(theta) * t * t, rel=0.02)
        else:
            assert abs(moved[1]) < 1e-5


def test_fast_node_does_not_tunnel_through_a_thin_plate():
    """A node at 100 m/s crosses 5 plate thicknesses per step: the swept test catches it and the
    contact, kept in the plate's frame, pushes it back out the side it came in by."""
    g = load_target_geometry(DATA / "plate.urdf")
    bench = ParticleBench(g.shapes, [NODE_KG], NODE_R, bound_m=g.bounding_radius_m,
                          sweep_m=0.25 * g.min_feature_m)
    bench.x[0] = [0.0, 0.0, 1.0]
    bench.v[0] = [0.0, 0.0, -100.0]
    lowest = 1.0
    for _ in range(100):
        bench.step()
        lowest = min(lowest, bench.x[0, 2])
    assert bench.x[0, 2] > 0.01 + NODE_R     # back above the plate
    assert bench.v[0, 2] > 0.0               # moving away
    assert lowest > -0.01 - NODE_R           # never came out below it


@pytest.mark.parametrize("beyond_m, pushed", [(0.5, False), (0.0, True)])
def test_kept_plane_lets_go_of_a_point_that_has_left_the_target(beyond_m, pushed):
    """A contact keeps the plane its point came in by (so that a point driven through a thin
    part is pushed back out the side it entered), but a point farther outside the target
    than it is inside that plane has left the body and gets no force from it. Until
    2026-12-18 the infinite plane held such points: in the captures, tether particles up to
    a metre from the target, in 28 % of the station-keeping run's steps."""
    g = load_target_geometry(DATA / "plate.urdf")       # 2 x 2 m, 2 cm thick: top at z = 0.01
    bench = ParticleBench(g.shapes, [NODE_KG], NODE_R, mu=0.0, bound_m=g.bounding_radius_m,
                          sweep_m=0.25 * g.min_feature_m)
    depth = 0.002                                         # inside the top face's plane
    bench.x[0] = [0.9 + beyond_m, 0.0, 0.01 + NODE_R - depth]
    # the contact kept from earlier: the top face, at (0.9, 0, 0.01) (target frame = world)
    bench.ct_state[0, 6] = 1.0
    bench.ct_state[0, 7:10] = [0.0, 0.0, 1.0]
    bench.ct_state[0, 10:13] = [0.9, 0.0, 0.01]
    out = bench.step()
    if pushed:        # over the plate (the closest-point test agrees): pushed out, k * depth
        assert out[K.O_NORMAL_FORCE] > 0.25 * 1000.0 * depth
        assert bench.v[0, 2] > 0.0
    else:             # 0.5 m past the edge: free
        assert out[K.O_NORMAL_FORCE] == 0.0
        assert bench.ct_state[0, 6] == 0.0
        assert bench.v[0, 2] == 0.0


def _capture_sim(duration_s: float, **overrides) -> Simulation:
    # the target brought up to 6 m below the stowed net so that the net reaches it in ~4 s
    scenario = load_scenario("free", {"target.position_m": [1.1, -0.65, -6.5], **overrides})
    return Simulation(scenario, duration_s)


def test_target_momentum_change_equals_the_impulse_the_net_gave_it():
    with _capture_sim(7.0) as sim:
        rigid = sim.rigid
        m_t = rigid.target_geometry.mass_kg
        p0 = sim.linear_momentum_n_s() + m_t * rigid.target_velocity_m_s
        h0 = rigid.target_angular_momentum_n_m_s()
        total0 = sim.angular_momentum_n_m_s()
        sim.run(7.0)
        assert sim.first_contact_time_s is not None
        impulse = sim.target_impulse_total_n_s
        assert np.linalg.norm(impulse) > 0.005                   # the net really hit it
        dp = m_t * rigid.target_velocity_m_s
        assert dp == pytest.approx(impulse, rel=1e-9, abs=1e-12)
        # total momentum of net, tethers, chaser and target: conserved
        p1 = sim.linear_momentum_n_s() + dp
        assert np.abs(p1 - p0).max() < 1e-8
        # angular impulse about the centre of mass changes the target's angular momentum
        dh = rigid.target_angular_momentum_n_m_s() - h0
        ang = sim.target_angular_impulse_total_n_m_s
        assert np.linalg.norm(ang) > 1e-3
        assert np.abs(dh - ang).max() < 1e-6 * max(1.0, np.linalg.norm(ang)) + 1e-9
        # and that angular impulse is what the net lost: the total angular momentum about
        # the origin (net, tether, chaser, target's orbit and spin) holds to the first-order
        # method's drift, 1e-3 of the target's spin-up (measured 1.3e-4 of its 6.1 N m s);
        # a contact torque left off the target, or taken about another point, would not
        total1 = sim.angular_momentum_n_m_s()
        assert np.linalg.norm(dh) > 1.0
        assert np.linalg.norm(total1 - total0) < 1e-3 * np.linalg.norm(dh)


def test_no_point_is_pushed_from_afar_while_the_net_wraps_the_target():
    """Every point the contact pushes is at the target: at its last distance query it is no
    farther outside than it is inside its kept plane (the contact's depth, F/k: millimetres
    here), so 5 cm is a generous bound. Before the kept plane let go of points that had left
    the body (2026-12-18), this run pushed points up to 0.53 m from the target, in 1,072
    contact-steps beyond 5 cm."""
    with _capture_sim(12.0) as sim:
        worst = -1.0
        for _ in range(12_000):
            sim.step()
            used = int(sim.pool_n[1])
            pushed = (sim.ct_lam[:used] > 0.0) & (sim.w[:used] > 0.0)
            if pushed.any():
                gap = sim.ct_state[:used, K.S_DIST][pushed] - sim.radius[:used][pushed]
                worst = max(worst, float(gap.max()))
        assert sim.first_contact_time_s is not None
        assert worst < 0.05, f"a point {worst:.3f} m outside the target was pushed"


def test_fixed_chaser_does_not_move_while_the_winch_pulls():
    with _capture_sim(3.0) as sim:
        sim.run(1.0)
        sim.set_station_keeping(True)
        held = sim.rigid.position_m
        sim.set_winch_command("velocity", 1.0 / sim.winch_radius_m)   # reel in at 1 m/s
        pulled = 0.0
        for _ in range(1500):
            sim.step()
            pulled = max(pulled, np.linalg.norm(sim.last_force_n))
            assert np.abs(sim.rigid.position_m - held).max() < 1e-9
        assert pulled > 0.01                                  # the tether did pull on it
        # released, free again: the tethers' pull is the only force on it, so its momentum
        # (chaser and drum, which the hinge carries along) grows by their impulse (measured:
        # within 1e-4; 1e-3 allows for the base's velocity not being quite its centre of
        # mass's while it turns)
        sim.set_station_keeping(False)
        mass_kg = sim.scenario.chaser.mass_kg + sim.scenario.winch.mass_kg
        v0 = sim.rigid.velocity_m_s.copy()
        impulse = np.zeros(3)
        for _ in range(500):
            sim.step()
            impulse += np.asarray(sim.last_force_n) * sim.dt_s
        assert np.linalg.norm(impulse) > 1e-3
        np.testing.assert_allclose(mass_kg * (sim.rigid.velocity_m_s - v0), impulse,
                                   rtol=1e-3, atol=1e-3 * np.linalg.norm(impulse))
        assert np.linalg.norm(sim.rigid.position_m - held) > 0.0


def test_distance_lower_bound_never_exceeds_the_distance():
    """The skip of points clear of the target rests on d(q) >= d(q_ref) - |q - q_ref| in the
    target's frame, whatever the target did meanwhile: checked on 20,000 random pairs, with
    the target moved and turned between the reference and the query."""
    g = load_target_geometry(ZENIT)
    rng = np.random.default_rng(7)
    state = np.zeros(K.CONTACT_STATE_FIELDS)
    worst = -np.inf
    for _ in range(20_000):
        tgt = np.zeros(K.TARGET_FIELDS)
        tgt[K.T_POS:K.T_POS + 3] = rng.normal(0.0, 2.0, 3)
        tgt[K.T_ROT:K.T_ROT + 9] = rpy_matrix(*rng.uniform(-math.pi, math.pi, 3)).reshape(-1)
        o = tgt[K.T_POS:K.T_POS + 3]
        p_ref = o + rng.normal(0.0, 4.0, 3)
        d_ref = K._target_distance(g.shapes, tgt, *o, *p_ref)[0]
        K._set_reference(state, tgt, d_ref, *(p_ref - o))
        tgt[K.T_POS:K.T_POS + 3] += rng.normal(0.0, 0.5, 3)          # the target moves
        tgt[K.T_ROT:K.T_ROT + 9] = (rpy_matrix(*rng.normal(0.0, 0.2, 3))
                                    @ tgt[K.T_ROT:K.T_ROT + 9].reshape(3, 3)).reshape(-1)
        o = tgt[K.T_POS:K.T_POS + 3]
        p = p_ref + rng.normal(0.0, 1.0, 3)                           # and the point
        d = K._target_distance(g.shapes, tgt, *o, *p)[0]
        worst = max(worst, K._distance_lower_bound(state, tgt, *(p - o)) - d)
    assert worst <= 1e-12


def test_skipping_points_clear_of_the_target_changes_nothing():
    """The same run with every point's reference forgotten before each step (so every point
    near the target gets its exact shape query, as before the skip existed) ends bit-identical."""
    digests = []
    for forget in (False, True):
        with _capture_sim(7.0) as sim:
            for _ in range(7000):
                if forget:
                    sim.ct_state[:, K.S_REF_DIST] = K.NO_REFERENCE
                    sim.span_state[:, :, K.S_REF_DIST] = K.NO_REFERENCE
                sim.step()
            assert sim.first_contact_time_s is not None
            digests.append(sim.state_digest())
    assert digests[0] == digests[1]


def test_chaser_drawn_onto_the_target_stops_at_it():
    """Chaser and target collide in PyBullet: a chaser sent at the target's side at 0.5 m/s
    meets it when the gap has closed, does not pass into it (PyBullet's contact lets a few mm
    through), keeps the total momentum and loses energy in the impact. Without the collision
    the chaser would be 0.7 m deep in the target by 2 s."""
    probe = load_scenario("free")
    with Simulation(probe, 0.01) as sim:
        chaser0 = sim.rigid.position_m
        half = sim.rigid.chaser_half_side_m
    gap0 = 0.3
    # the target's main body (radius 1.95 m, axis along x: yaw 90 deg) beside the chaser's +y face
    target = [chaser0[0], chaser0[1] + half + 1.95 + gap0, chaser0[2]]
    with Simulation(load_scenario("free", {"target.position_m": target,
                                           "target.orientation_rpy_deg": [0.0, 0.0, 90.0]}),
                    2.5) as sim:
        rigid = sim.rigid
        assert rigid.chaser_target_gap_m() == pytest.approx(gap0, abs=1e-3)
        from tethered_net_sim.rigid_world import pb
        pb.resetBaseVelocity(rigid.body, [0.0, 0.5, 0.0], [0.0, 0.0, 0.0],
                             physicsClientId=rigid._client)
        rigid._read()
        m_t = rigid.target_geometry.mass_kg
        p0 = sim.linear_momentum_n_s() + m_t * rigid.target_velocity_m_s
        e0 = sim.energy_j()["total"]
        least = math.inf
        for _ in range(2000):
            sim.step()
            least = min(least, rigid.chaser_target_gap_m())
        assert sim.chaser_target_contact_time_s == pytest.approx(gap0 / 0.5, abs=0.01)
        assert least > -0.01                                   # stopped at the surface
        p1 = sim.linear_momentum_n_s() + m_t * rigid.target_velocity_m_s
        assert np.abs(p1 - p0).max() < 1e-6 * np.linalg.norm(p0)
        assert rigid.target_velocity_m_s[1] > 0.05             # the impact pushed the target
        # the chaser no longer closes on the target
        assert rigid.velocity_m_s[1] - rigid.target_velocity_m_s[1] < 1e-3
        assert sim.energy_j()["total"] < e0


def test_the_free_flight_takes_at_least_its_own_substeps_until_first_contact():
    """`simulation.substeps_before_contact` is a floor on the substeps until the step of first
    contact; from the next step on the scenario's own count decides (`free`: 1 substep); and
    the floor is a real change to the physics."""
    with _capture_sim(6.0, **{"simulation.substeps_before_contact": 3}) as sim:
        while sim.first_contact_time_s is None:
            sim.step()
            assert sim.n_substeps == 3
            assert sim.time_s < 6.0, "the net never reached the target"
        contact_s = sim.first_contact_time_s
        sim.step()
        assert sim.n_substeps == sim.substep_rule.substeps_for(
            K.peak_tension(sim.ent_tension, sim.ch_n))
        assert sim.n_substeps < 3
        steps = int(round(contact_s / sim.dt_s))
        assert sim.substep_counts[3] == steps
    with _capture_sim(6.0) as plain:
        plain.run(contact_s)
        assert plain.substep_counts[1] == steps          # every step at the scenario's 1
        assert plain.state_digest() != sim.state_digest()
    # a floor above the most the rule may take still holds before contact (no target: the
    # whole run), and the counts have room for it
    with Simulation(load_scenario("double", {"simulation.substeps_before_contact": 2}),
                    0.01) as free:
        free.run(0.01)
        assert free.substep_counts[2] == 10


def test_the_free_flight_takes_its_own_iterations_until_first_contact():
    """`simulation.iterations_before_contact` sets the solve until the step of first contact
    and `iterations` from the next step on; and it is a real change to the physics."""
    with _capture_sim(6.0, **{"simulation.iterations_before_contact": 3}) as sim:
        assert sim.n_iterations == 3
        while sim.first_contact_time_s is None:
            sim.step()
            assert sim.time_s < 6.0, "the net never reached the target"
        assert sim.n_iterations == 1
        contact_s = sim.first_contact_time_s
    with _capture_sim(6.0, **{"simulation.iterations_before_contact": 1}) as plain:
        assert plain.n_iterations == 1
        plain.run(contact_s)
        assert plain.state_digest() != sim.state_digest()
    # iterations larger than the free flight's keep applying before contact too
    with _capture_sim(1.0, **{"simulation.iterations": 2,
                              "simulation.iterations_before_contact": 1}) as both:
        assert both.n_iterations == 2


def _ridges() -> np.ndarray:
    """Two boxes 20 mm wide (x) whose centres are 0.1 m apart, tops at z = 0: a gap of
    80 mm between them."""
    shapes = np.zeros((2, 16))
    for s, cx in enumerate((-0.05, 0.05)):
        shapes[s, 0] = 2.0                              # box
        shapes[s, 1:4] = (cx, 0.0, -0.1)
        shapes[s, 4:13] = np.eye(3).reshape(-1)
        shapes[s, 13:16] = (0.01, 0.5, 0.1)
    return shapes


@pytest.mark.parametrize("spacing_m, touches", [(0.1, True), (1.0, False)])
def test_a_section_over_a_gap_rests_on_the_ridges_either_side(spacing_m, touches):
    """A 0.4 m tether section lies across two ridges with its middle over the gap between
    them and its ends far from both, 5 mm into the ridges' tops. Tested at points 0.1 m
    apart (the default `contact.capsule_test_spacing_m`), the deepest, over a ridge, takes
    the contact and pushes the section up. Tested at its middle alone (a spacing longer than
    the section, as every section was until 2026-12-24) it passes through them unseen."""
    r = 0.002
    z = r - 0.005
    x = np.array([[-0.2, 0.0, z], [0.2, 0.0, z]])
    x0 = x.copy()
    w = np.array([1.0 / 7e-4, 1.0 / 7e-4])                # 0.4 m of the capture tether
    tgt = np.zeros(K.TARGET_FIELDS)
    tgt[K.T_ROT:K.T_ROT + 9] = np.eye(3).reshape(-1)
    contact = np.zeros(K.CONTACT_FIELDS)
    contact[K.K_STIFFNESS] = 1000.0
    contact[K.K_SWEEP] = 0.005
    contact[K.K_BOUND] = 1.0
    contact[K.K_SPAN_SPACING] = spacing_m
    ct_state = np.zeros((2, K.CONTACT_STATE_FIELDS))
    ct_state[:, K.S_REF_DIST] = K.NO_REFERENCE
    span_state = np.zeros((1, 2, K.CONTACT_STATE_FIELDS))
    span_state[:, :, K.S_REF_DIST] = K.NO_REFERENCE
    span_lam = np.zeros((1, 2))
    out = np.zeros(K.CONTACT_OUT_FIELDS)
    K._solve_contacts(x, x0, w, np.full(2, r), _ridges(), tgt, contact, np.zeros(2), ct_state,
                      np.array([[0, 1]]), np.array([2]), span_lam, span_state, r, out, 2,
                      1e-3, 1e-3, False)
    assert ct_state[0, K.S_DIST] > 0.1 and ct_state[1, K.S_DIST] > 0.1   # ends far clear
    if touches:
        assert span_lam[0, 0] > 0.0
        assert span_state[0, 0, K.S_SPAN_AT] in (0.375, 0.625)          # over a ridge
        assert (x[:, 2] > z).all()                                        # pushed up
        assert -out[K.O_IMPULSE + 2] > 0.0                                # and the ridges down
    else:
        assert span_lam[0, 0] == 0.0
        assert (x[:, 2] == z).all()


def test_a_long_span_takes_its_deepest_test_point_as_a_full_scan_does():
    """The test points of a long span that the distance rules out are skipped (from a point
    at distance d, the next d - radius of the span cannot touch). Across 200 random 1-9 m
    spans crossing the Zenit-2, the point taken is the one a scan of every test point picks
    as deepest, whenever any touches, and no contact is made when none does."""
    g = load_target_geometry(ZENIT)
    tgt = np.zeros(K.TARGET_FIELDS)
    tgt[K.T_ROT:K.T_ROT + 9] = np.eye(3).reshape(-1)
    contact = np.zeros(K.CONTACT_FIELDS)
    contact[K.K_STIFFNESS] = 1000.0
    contact[K.K_SWEEP] = 0.25 * g.min_feature_m
    contact[K.K_BOUND] = g.bounding_radius_m
    contact[K.K_SPAN_SPACING] = 0.1
    r = 0.002
    rng = np.random.default_rng(7)
    touched = 0
    for _ in range(200):
        mid = rng.uniform(-1.0, 1.0, 3) * (3.0, 1.0, 1.0) + (0.0, 0.0, 1.9)   # near the top
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        half = 0.5 * rng.uniform(1.0, 9.0)
        x = np.array([mid - half * u, mid + half * u])
        span = 2.0 * half
        n_at = int(span / 0.1 + 0.5)
        fractions = (np.arange(n_at) + 0.5) / n_at
        dists = [K._target_distance(g.shapes, tgt, 0.0, 0.0, 0.0, *(x[0] + f * (x[1] - x[0])))[0]
                 for f in fractions]
        ct_state = np.zeros((2, K.CONTACT_STATE_FIELDS))
        ct_state[:, K.S_REF_DIST] = K.NO_REFERENCE
        span_state = np.zeros((1, 2, K.CONTACT_STATE_FIELDS))
        span_state[:, :, K.S_REF_DIST] = K.NO_REFERENCE
        span_lam = np.zeros((1, 2))
        x_before = x.copy()
        K._solve_contacts(x, x_before.copy(), np.full(2, 1.0 / 7e-4), np.full(2, r), g.shapes,
                          tgt, contact, np.zeros(2), ct_state, np.array([[0, 1]]),
                          np.array([2]), span_lam, span_state, r, np.zeros(K.CONTACT_OUT_FIELDS),
                          2, 1e-3, 1e-3, False)
        ends_clear = min(ct_state[0, K.S_DIST], ct_state[1, K.S_DIST]) >= r
        if min(dists) < r and ends_clear:
            touched += 1
            assert span_state[0, 0, K.S_SPAN_AT] == fractions[int(np.argmin(dists))]
            assert span_lam[0, 0] > 0.0
        elif min(dists) >= r:
            assert span_lam[0, 0] == 0.0
    assert touched >= 20


# --------------------------- target frames and contact energy (a mutation audit found untested)

URDF = """<robot name="t"><link name="a">
  <inertial><origin xyz="0.5 0 0" rpy="0 0 {yaw}"/><mass value="10"/>
    <inertia ixx="1" iyy="2" izz="3"/></inertial>
  <collision name="box"><origin xyz="1.5 0.25 0" rpy="0 0 0"/>
    <geometry><box size="0.2 0.4 0.6"/></geometry></collision>
  <collision name="ball"><origin xyz="0.5 0 0"/>
    <geometry><sphere radius="0.1"/></geometry></collision>
</link></robot>"""


def test_collision_shapes_are_in_the_inertial_frame(tmp_path):
    """The inertial frame sits at (0.5, 0, 0), turned 90 deg about z. The box's centre,
    (1.5, 0.25, 0) in the link frame, is (1, 0.25, 0) from the CoM, which the inertial frame
    sees as (0.25, -1, 0); taken back to the link frame it is the URDF's point again. Its
    axes are the link's turned back by the yaw. Tolerance 1e-12: cos(pi/2) is 6e-17, not 0."""
    path = tmp_path / "t.urdf"
    path.write_text(URDF.format(yaw=math.pi / 2))
    g = load_target_geometry(path)
    box = g.shapes[0]
    np.testing.assert_allclose(box[1:4], [0.25, -1.0, 0.0], atol=1e-12)
    back = g.inertial_rotation @ box[1:4] + g.inertial_origin_m
    np.testing.assert_allclose(back, [1.5, 0.25, 0.0], atol=1e-12)
    np.testing.assert_allclose(box[4:13].reshape(3, 3), rpy_matrix(0, 0, -math.pi / 2),
                               atol=1e-12)
    np.testing.assert_allclose(g.shapes[1][1:4], 0.0, atol=1e-12)   # the ball at the CoM
    # every shape lies within the bounding radius of the CoM (the contact solve skips points
    # beyond it): each of the box's 8 corners, and no looser than centre + half-diagonal
    rot, half = box[4:13].reshape(3, 3), box[13:16]
    corners = [box[1:4] + rot @ (half * np.array(s)) for s in np.ndindex(2, 2, 2)
               for s in [np.array(s) * 2 - 1]]
    farthest = max(float(np.linalg.norm(c)) for c in corners)
    assert farthest == pytest.approx(math.sqrt(1.1 ** 2 + 0.45 ** 2 + 0.3 ** 2), rel=1e-12)
    assert farthest <= g.bounding_radius_m
    assert g.bounding_radius_m <= math.hypot(1.0, 0.25) + math.sqrt(0.14) + 1e-12
    assert g.min_feature_m == pytest.approx(0.2, rel=1e-12)


@pytest.mark.parametrize("n_sub", [1, 4])
def test_a_resting_contact_stores_half_k_d_squared_at_any_substep_count(n_sub):
    """A 2 g node pushed onto the Zenit's main body by 1 N comes to rest at the depth
    d = F / k (test_contact); the spring then holds 1/2 k d^2. energy_j's contact part reads
    it from the last substep's multiplier, lambda = F h^2 with h = dt / substeps: the same
    energy at 1 and at 4 substeps. rel 1e-6: the rest state after 3000 steps, as
    test_contact's own depth check."""
    g = load_target_geometry(ZENIT)
    k_n, force = 1000.0, 1.0
    bench = ParticleBench(g.shapes, [0.002], 0.01, bound_m=g.bounding_radius_m,
                          sweep_m=0.25 * g.min_feature_m, stiffness=k_n, damping=1.0,
                          n_sub=n_sub)
    top = 1.95 + 0.01
    bench.x[0] = [0.0, 1.5, top + 0.001]
    bench.f_ext[0] = [0.0, 0.0, -force]
    for _ in range(3000):
        bench.step()
    depth = top - bench.x[0, 2]
    assert depth == pytest.approx(force / k_n, rel=1e-6)
    sim_like = types.SimpleNamespace(target_geometry=g, n_substeps=n_sub, dt_s=bench.dt,
                                     pool_n=bench.pool_n, ct_lam=bench.ct_lam,
                                     span_lam=np.zeros((0, 4)), contact=bench.contact)
    energy = Simulation._contact_strain_energy_j(sim_like)
    assert energy == pytest.approx(0.5 * k_n * depth ** 2, rel=1e-6)
