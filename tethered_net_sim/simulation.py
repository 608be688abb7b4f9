"""The simulation: PyBullet's rigid world and the compiled net/tether solve, stepped together.

Each step (thesis: 1 ms) the chaser's pose and velocity from PyBullet move the winch anchor;
the XPBD kernel advances the net, tethers and reel coordinate over the step; the impulse the
tethers gave the anchor is applied to the chaser in PyBullet, which then steps. The exchange
conserves linear momentum exactly (to round-off): see test_physics.py.
"""
from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass

import numpy as np

from . import kernels as K
from .errors import SimulationError
from .net_model import NetModel, build_net
from .rigid_world import RigidWorld
from .scenario import Scenario, ScenarioError
from .substep_rule import SubstepRule
from .tether_model import (TetherLayout, lay_out_tether, tether_routes,
                           transverse_stability_limit_n)

WINCH_MODES = {"free": K.MODE_FREE, "locked": K.MODE_LOCKED, "velocity": K.MODE_VELOCITY}
WINCH_MODE_NAMES = {v: k for k, v in WINCH_MODES.items()}

# topology thresholds, as fractions of the tether section length
SWAP_FRACTION = 0.05
REMOVE_FRACTION = 0.3
INSERT_FRACTION = 1.6
# a span holding more than this many sections of rest is split in two (kernels: the layout
# gives a ring's two spans up to 2 sections together, which are left alone)
SPLIT_FRACTION = 2.5
# spool-out budget that sizes the particle pool: over twice the thesis' 5 m/s pay-out limit,
# since a free drum can run faster
POOL_SPOOL_RATE_M_S = 12.0
# particle slots this simulator allocates at most (~300 bytes each: about 3 GB); a scenario
# that needs more is refused up front rather than left to exhaust memory or hang
MAX_PARTICLES = 10_000_000


@dataclass(frozen=True)
class WinchReading:
    """What sensors at the winch report (thesis 4.2.1)."""
    angle_rad: float
    rate_rad_s: float
    torque_n_m: float
    mode: str
    saturated_fraction: float


# the parts of Simulation.energy_j that add up to the system's mechanical energy
# (net_opening is a share of corner_masses + net, not a part of its own)
ENERGY_PARTS = ("corner_masses", "net", "tethers", "drum", "chaser", "target", "net_elastic",
                "tethers_elastic", "contact_elastic")


def energy_created_j(energy_j: np.ndarray, winch_work_j: np.ndarray, every: int = 1) -> float:
    """Energy that appeared from nowhere: the sum of the falls, between samples (every
    ``every``-th one), of the dissipated energy D = W - (E - E(0)) (winch work W, mechanical
    energy E). The sum also takes in the jitter of E's strain energy (from step-averaged
    tensions) as falls: coarser samples (``every`` > 1) leave out that jitter, and any energy
    made and lost again between two of them (docs/capture.md: convergence)."""
    energy = np.asarray(energy_j)[::every]
    dissipated = np.asarray(winch_work_j)[::every] - (energy - energy[0])
    return float(np.clip(-np.diff(dissipated), 0.0, None).sum())


def _pool_sections(duration_s: float, section_m: float) -> int:
    """Particle slots a tether's pay-out may need over the run (at POOL_SPOOL_RATE_M_S)."""
    return int(np.ceil(duration_s * POOL_SPOOL_RATE_M_S / section_m)) + 16


def _check_net_size(scenario: Scenario) -> None:
    """Refuse a net whose particles would not fit MAX_PARTICLES (a mistyped side or mesh
    length would otherwise exhaust the memory or hang while the net is built)."""
    n = scenario.net.nodes_per_side
    if n * n + 4 > MAX_PARTICLES:
        raise ScenarioError(
            f"side_length_m / mesh_length_m gives {n:,} nodes per side, {n * n + 4:,} "
            f"particles, over the {MAX_PARTICLES:,} this simulator allocates", "net")


def _check_tether_size(scenario: Scenario, n_net: int, n_tethers: int,
                       duration_s: float) -> None:
    """The same for the tethers' sections: each tether's stowed route (at most the perimeter,
    the diagonal and the drop to the net) and the pool it may pay out into."""
    side = scenario.net.side_length_m
    route_m = (4.0 + math.sqrt(2.0)) * side + scenario.initial_conditions.chaser_distance_m
    section_m = scenario.tether.section_length_m
    per_tether = route_m / section_m + _pool_sections(duration_s, section_m)
    if n_net + n_tethers * per_tether > MAX_PARTICLES:
        raise ScenarioError(
            f"{section_m!r} m sections make about "
            f"{n_tethers * per_tether:,.0f} tether particles for {duration_s:g} s, over the "
            f"{MAX_PARTICLES:,} this simulator allocates", "tether.section_length_m")


# the parts of a closing-mechanism tether, from the drum out (Simulation.tether_parts_m)
TETHER_PARTS = ("main", "diagonal", "perimeter")


class Simulation:
    """One tethered-net system, stepped at a fixed time step; deterministic."""

    def __init__(self, scenario: Scenario, duration_hint_s: float | None = None):
        self.scenario = scenario
        sim = scenario.simulation
        self.dt_s = sim.time_step_s
        self.n_substeps = sim.substeps      # this step's count (the tension rule changes it)
        # iterations per substep: the free flight's until the net first touches the target
        self.n_iterations = max(sim.iterations, sim.iterations_before_contact)
        limit_n = transverse_stability_limit_n(scenario, substeps=1)
        self.substep_rule = SubstepRule(
            sim.substeps, adaptive=sim.substep_rule == "tension" and limit_n is not None,
            limit_one_substep_n=limit_n if limit_n is not None else np.inf,
            tension_fraction=sim.substep_tension_fraction)
        # the free flight's least count, until the net first touches the target
        self.substeps_before_contact = sim.substeps_before_contact
        # steps taken at each substep count (index: count)
        self.substep_counts = np.zeros(max(sim.substeps, sim.substeps_before_contact) + 1,
                                       dtype=np.int64)
        self.winch_work_j = 0.0             # work the winch has done on the system so far
        duration = duration_hint_s if duration_hint_s is not None else sim.duration_s
        _check_net_size(scenario)
        self.net: NetModel = build_net(scenario)
        try:
            self.routes = tether_routes(scenario.configuration, self.net,
                                        scenario.tether.perimeter_ring_count)
        except ValueError as exc:
            raise ScenarioError(str(exc), "tether.perimeter_ring_count") from None
        _check_tether_size(scenario, self.net.n_particles, len(self.routes), duration)
        self.rigid = RigidWorld(scenario)
        anchor = np.array(self.rigid.anchor_state()[0])

        tp = scenario.tether
        section = tp.section_length_m
        m_sec = tp.linear_density_kg_m * section
        self.tether_particle_mass_kg = m_sec
        n_net = self.net.n_particles
        # particle slots: net nodes and corner masses, one anchor per tether, tether particles
        self.anchor_slots = np.arange(n_net, n_net + len(self.routes), dtype=np.int64)
        layouts: list[TetherLayout] = []
        firsts: list[int] = []
        next_index = n_net + len(self.routes)
        for route in self.routes:
            firsts.append(next_index)
            lay = lay_out_tether(route, self.net, scenario.net.mesh_length_m,
                                 tp.fold_fraction, anchor, section, next_index)
            layouts.append(lay)
            next_index += lay.particle_positions_m.shape[0]
        self.layouts = layouts
        n_tethers = len(layouts)
        self.n_tethers = n_tethers
        spare = _pool_sections(duration, section)
        capacity = next_index + spare * n_tethers
        self.first_tether_particle = n_net + n_tethers

        self.x = np.zeros((capacity, 3))
        self.v = np.zeros((capacity, 3))
        self.w = np.zeros(capacity)
        self.x0 = np.zeros((capacity, 3))
        self.x[:n_net] = self.net.positions_m
        self.v[:n_net] = self.net.velocities_m_s
        self.w[:n_net] = 1.0 / self.net.masses_kg
        for lay, first in zip(layouts, firsts):
            k = lay.particle_positions_m.shape[0]
            self.x[first:first + k] = lay.particle_positions_m
            self.w[first:first + k] = 1.0 / m_sec
        # free particle slots, popped from the end: lowest unused index first
        # (sized for every slot: sections reeled onto the drum are pushed back onto it)
        free = np.arange(capacity - 1, next_index - 1, -1, dtype=np.int64)
        self.pool = np.zeros(capacity, dtype=np.int64)
        self.pool[: len(free)] = free
        self.pool_n = np.array([len(free), next_index], dtype=np.int64)

        thr = self.net.thread_nodes
        self.nc_i = np.ascontiguousarray(thr[:, 0])
        self.nc_j = np.ascontiguousarray(thr[:, 1])
        self.nc_rest = self.net.thread_rest_m.copy()
        self._net_constants: dict[int, tuple] = {}
        self._update_net_constants()
        self.nc_lam = np.zeros(len(self.nc_i))
        self.nc_tension = np.zeros(len(self.nc_i))

        chain_cap = max([len(l.entries) for l in layouts], default=2) + spare + 8
        t_rows = max(n_tethers, 1)
        self.ch_pt = np.zeros((t_rows, chain_cap), dtype=np.int64)
        self.ch_ring = np.zeros((t_rows, chain_cap), dtype=np.bool_)
        self.ch_cool = np.zeros((t_rows, chain_cap), dtype=np.uint8)
        self.ch_n = np.zeros(t_rows, dtype=np.int64)
        self.sp_rest = np.zeros((t_rows, chain_cap))
        self.anchor_base = np.zeros(t_rows)
        self.lam = np.zeros((t_rows, chain_cap))
        self.ent_tension = np.zeros((t_rows, chain_cap))
        for t, lay in enumerate(layouts):
            n = len(lay.entries)
            self.ch_pt[t, :n] = lay.entries
            self.ch_pt[t, n - 1] = self.anchor_slots[t]
            self.x[self.anchor_slots[t]] = anchor
            self.ch_ring[t, :n] = lay.is_ring
            self.ch_n[t] = n
            self.sp_rest[t, : n - 2] = lay.span_rest_m[:-1]
            self.anchor_base[t] = lay.span_rest_m[-1]
        self.ch_pt = self.ch_pt[:n_tethers] if n_tethers else self.ch_pt[:0]
        for name in ("ch_ring", "ch_cool", "ch_n", "sp_rest", "anchor_base", "lam",
                     "ent_tension"):
            setattr(self, name, getattr(self, name)[:n_tethers])
        self.impulse = np.zeros((n_tethers, 3))
        self.anchor_pos = np.zeros((n_tethers, 3))
        self.anchor_vel = np.zeros((n_tethers, 3))

        wp = scenario.winch
        self.winch_radius_m = scenario.winch_effective_radius_m
        self.winch = np.zeros(K.WINCH_FIELDS)
        self.winch[K.W_MODE] = WINCH_MODES[wp.mode]
        self.winch[K.W_OMEGA_CMD] = wp.commanded_rate_rad_s
        self.winch[K.W_TORQUE_MAX] = wp.max_torque_n_m
        self.winch[K.W_OMEGA_MAX] = wp.max_rate_rad_s
        self.winch[K.W_INERTIA] = wp.inertia_kg_m2
        self.winch[K.W_FREE_DAMPING] = wp.free_damping_n_m_s
        self.winch[K.W_RADIUS] = self.winch_radius_m
        self.winch[K.W_RING_STOP] = wp.ring_stop_m

        k_sec = tp.youngs_modulus_pa * tp.area_m2 / section
        self.cable = np.zeros(K.CABLE_FIELDS)
        self.cable[K.C_EA] = tp.youngs_modulus_pa * tp.area_m2
        self.cable[K.C_DAMPING] = 2.0 * tp.damping_ratio * np.sqrt(k_sec * m_sec / 2.0)
        self.cable[K.C_SECTION] = section
        self.cable[K.C_MASS] = m_sec
        self.cable[K.C_SWAP] = SWAP_FRACTION
        self.cable[K.C_REMOVE] = REMOVE_FRACTION
        self.cable[K.C_INSERT] = INSERT_FRACTION
        self.cable[K.C_SPLIT] = SPLIT_FRACTION

        self.cable[K.C_RADIUS] = tp.radius_m
        self.cable[K.C_PAYOUT_ALONG] = 1.0 if wp.payout_velocity == "tether" else 0.0
        self.cable[K.C_REACTIVATE] = (1.0 if scenario.simulation.tension_active_set
                                      == "remove_and_add" else 0.0)
        self.cable[K.C_IMPLICIT_TURN] = (1.0 if scenario.simulation.tether_geometric_stiffness
                                         == "implicit" else 0.0)
        self.cable[K.C_ADD_ROUNDS] = scenario.simulation.tension_add_rounds

        # contact with the target (none: zero shapes, and the kernel skips it)
        cp = scenario.contact
        self.f_ext = np.zeros((capacity, 3))
        self.radius = np.full(capacity, tp.radius_m)
        self.radius[:n_net] = cp.net_node_radius_m
        self.radius[self.net.corner_mass_nodes] = cp.corner_mass_radius_m
        self.radius[self.anchor_slots] = 0.0
        geometry = self.rigid.target_geometry
        self.target_geometry = geometry
        self.shapes = geometry.shapes.copy() if geometry is not None else np.zeros((0, 16))
        self.contact = np.zeros(K.CONTACT_FIELDS)
        self.contact[K.K_STIFFNESS] = cp.stiffness_n_m
        self.contact[K.K_DAMPING] = cp.damping_n_s_m
        self.contact[K.K_FRICTION] = cp.friction_coefficient
        self.contact[K.K_TETHER_FRICTION] = (cp.friction_coefficient
                                             if cp.tether_friction_coefficient is None
                                             else cp.tether_friction_coefficient)
        self.contact[K.K_FIRST_TETHER] = self.first_tether_particle
        self.contact[K.K_SPAN_SPACING] = cp.capsule_test_spacing_m
        if geometry is not None:
            # sample spacing a quarter of the thinnest part: the first sample inside a part is
            # then nearer the face it entered by than the one opposite
            self.contact[K.K_SWEEP] = 0.25 * geometry.min_feature_m
            self.contact[K.K_BOUND] = geometry.bounding_radius_m
        self.tgt = self.rigid.target_state if geometry is not None else np.zeros(K.TARGET_FIELDS)
        self.ct_lam = np.zeros(capacity)
        self.ct_state = np.zeros((capacity, K.CONTACT_STATE_FIELDS))
        self.span_lam = np.zeros((n_tethers, chain_cap))
        self.span_state = np.zeros((n_tethers, chain_cap, K.CONTACT_STATE_FIELDS))
        self.ct_state[:, K.S_REF_DIST] = K.NO_REFERENCE
        self.span_state[:, :, K.S_REF_DIST] = K.NO_REFERENCE
        self.ct_out = np.zeros(K.CONTACT_OUT_FIELDS)
        self.target_impulse_total_n_s = np.zeros(3)
        self.target_angular_impulse_total_n_m_s = np.zeros(3)
        self.first_contact_time_s: float | None = None
        # first step at whose end the chaser touches the target (PyBullet collides them)
        self.chaser_target_contact_time_s: float | None = None
        # first step in which a ring reached the drum and stopped it reeling in
        self.ring_at_drum_time_s: float | None = None

        self.step_count = 0
        self._accel = (0.0, 0.0, 0.0)
        self.last_force_n = (0.0, 0.0, 0.0)

    # ----------------------------------------------------------------------------- stepping
    @property
    def time_s(self) -> float:
        return self.step_count * self.dt_s

    @property
    def time_ns(self) -> int:
        """Sim time as an integer count of nanoseconds: what ROS stamps carry, exactly."""
        return self.step_count * round(self.dt_s * 1e9)

    def state_digest(self) -> str:
        """SHA-256 of the full dynamic state (net, tethers, winch, chaser, target), to tell
        bit-identical runs from merely close ones."""
        h = hashlib.sha256()
        rigid = self.rigid
        for part in (self.x, self.v, self.winch, self.sp_rest, self.anchor_base,
                     rigid.position_m, rigid.velocity_m_s, rigid.orientation_xyzw,
                     rigid.angular_velocity_rad_s, self.tgt):
            h.update(np.ascontiguousarray(part, dtype=np.float64).tobytes())
        h.update(self.ch_pt.tobytes())
        h.update(self.ch_n.tobytes())
        return h.hexdigest()

    def fix_particle(self, index: int) -> None:
        """Hold a net node or corner mass where it is (infinite mass), e.g. for bench tests."""
        self.w[index] = 0.0
        self.v[index] = 0.0
        self._net_constants.clear()
        self._update_net_constants()

    def _update_net_constants(self) -> None:
        """The net threads' XPBD constants for this step's substep (kept per count, for the
        tension rule; fix_particle changes the masses and clears them)."""
        n = self.n_substeps
        if n not in self._net_constants:
            self._net_constants[n] = K.net_constraint_constants(
                1.0 / self.net.thread_stiffness_n_m, self.net.thread_damping_n_s_m,
                self.w[self.nc_i], self.w[self.nc_j], self.dt_s / n)
        self.nc_alpha_t, self.nc_gamma, self.nc_denom_inv = self._net_constants[n]

    def set_winch_command(self, mode: str, rate_rad_s: float = 0.0) -> None:
        """Winch mode and commanded rate (positive reels in), applied from the next step."""
        if mode not in WINCH_MODES:
            raise ValueError(f"unknown winch mode {mode!r} (choose from {', '.join(WINCH_MODES)})")
        if not np.isfinite(rate_rad_s):
            raise ValueError(f"winch rate must be finite, got {rate_rad_s!r}")
        self.winch[K.W_MODE] = WINCH_MODES[mode]
        self.winch[K.W_OMEGA_CMD] = float(rate_rad_s)
        if mode == "locked":
            self.winch[K.W_OMEGA] = 0.0

    def set_station_keeping(self, enabled: bool) -> None:
        """Fix the chaser where it is from now on (the thesis' emulated thruster control), or
        release it."""
        self.rigid.set_station_keeping(enabled)

    def step(self) -> None:
        rule = self.substep_rule
        n = (rule.substeps_for(K.peak_tension(self.ent_tension, self.ch_n)) if rule.adaptive
             else rule.max_substeps)
        if self.first_contact_time_s is None:
            n = max(n, self.substeps_before_contact)
        if n != self.n_substeps:
            self.n_substeps = n
            self._update_net_constants()
        self.substep_counts[self.n_substeps] += 1
        rigid = self.rigid
        pos, vel = rigid.anchor_state()
        self.anchor_pos[:] = pos
        self.anchor_vel[:] = vel
        v_before = rigid._lin
        omega_before = self.winch[K.W_OMEGA]
        status = K.xpbd_step(
            self.x, self.v, self.w, self.x0,
            self.nc_i, self.nc_j, self.nc_rest, self.nc_alpha_t, self.nc_gamma,
            self.nc_denom_inv, self.nc_lam,
            self.nc_tension, self.ch_pt, self.ch_ring, self.ch_cool, self.ch_n,
            self.sp_rest, self.anchor_base, self.lam, self.ent_tension,
            self.anchor_pos, self.anchor_vel, self.impulse, self.winch, self.cable,
            self.pool, self.pool_n, self.first_tether_particle,
            self.f_ext, self.radius, self.shapes, self.tgt, self.contact, self.ct_lam,
            self.ct_state, self.span_lam, self.span_state, self.ct_out,
            self.dt_s, self.n_substeps, self.n_iterations)
        if status != K.OK:
            raise SimulationError(
                f"t = {self.time_s:.3f} s: the tether particle pool is exhausted (status "
                f"{status}): the drum has paid out faster than {POOL_SPOOL_RATE_M_S:g} m/s "
                "on average over the run, the budget that sizes the pool (a free drum that "
                "runs away does this: docs/limitations.md; so does running a "
                "Simulation() for longer than the duration it was made for)")
        # work of the winch's motor or bearing on drum and tethers: the step's torque times
        # the drum's mean rate (torque and rate are both positive reeling in)
        self.winch_work_j += (self.winch[K.W_TORQUE_OUT] * 0.5
                              * (omega_before + self.winch[K.W_OMEGA]) * self.dt_s)
        inv_dt = 1.0 / self.dt_s
        # the tethers' impulses summed in plain floats (a numpy reduction costs more than the
        # arithmetic; row by row, as numpy sums along axis 0, so the sum is the same)
        rows = self.impulse.tolist()
        if rows:
            jx, jy, jz = rows[0]
            for r in rows[1:]:
                jx += r[0]
                jy += r[1]
                jz += r[2]
        else:
            jx = jy = jz = 0.0
        force = (jx * inv_dt, jy * inv_dt, jz * inv_dt)
        self.last_force_n = force
        if self.target_geometry is not None:
            out = self.ct_out
            t_force = (out[0] * inv_dt, out[1] * inv_dt, out[2] * inv_dt)
            t_torque = (out[3] * inv_dt, out[4] * inv_dt, out[5] * inv_dt)
            self.target_impulse_total_n_s += out[0:3]
            self.target_angular_impulse_total_n_m_s += out[3:6]
            if self.first_contact_time_s is None and out[K.O_CONTACTS] > 0:
                self.first_contact_time_s = (self.step_count + 1) * self.dt_s
                self.n_iterations = self.scenario.simulation.iterations
            rigid.step(force, pos, t_force, t_torque)
            if (self.chaser_target_contact_time_s is None
                    and rigid.chaser_target_gap_m(within_m=0.0) <= 0.0):
                self.chaser_target_contact_time_s = (self.step_count + 1) * self.dt_s
        else:
            rigid.step(force, pos)
        if self.ring_at_drum_time_s is None and self.winch[K.W_STOPPED] > 0.0:
            self.ring_at_drum_time_s = (self.step_count + 1) * self.dt_s
        v_after = rigid._lin
        self._accel = ((v_after[0] - v_before[0]) * inv_dt, (v_after[1] - v_before[1]) * inv_dt,
                       (v_after[2] - v_before[2]) * inv_dt)
        self.step_count += 1

    @property
    def chaser_acceleration_m_s2(self) -> np.ndarray:
        return np.array(self._accel)

    def run(self, duration_s: float, callback=None) -> None:
        steps = int(round(duration_s / self.dt_s))
        for _ in range(steps):
            self.step()
            if callback is not None:
                callback(self)

    # ----------------------------------------------------------------------------- readings
    def winch_reading(self) -> WinchReading:
        return WinchReading(
            angle_rad=float(self.winch[K.W_THETA]),
            rate_rad_s=float(self.winch[K.W_OMEGA]),
            torque_n_m=float(self.winch[K.W_TORQUE_OUT]),
            mode=WINCH_MODE_NAMES[int(self.winch[K.W_MODE])],
            saturated_fraction=float(self.winch[K.W_SATURATED]))

    def tether_lengths_m(self) -> np.ndarray:
        """Deployed (unspooled, unstretched) length L_t of each tether."""
        theta = self.winch[K.W_THETA]
        out = np.empty(self.n_tethers)
        for t in range(self.n_tethers):
            n = self.ch_n[t]
            out[t] = self.sp_rest[t, : n - 2].sum() + self.anchor_base[t] - \
                self.winch_radius_m * theta
        return out

    def _centre_and_corner_rings(self, t: int) -> tuple[int, int] | None:
        """Chain indices of tether t's centre ring and corner ring (the chain runs from the
        attachment to the drum, so they are its last two rings), or None without two rings."""
        rings = np.nonzero(self.ch_ring[t, : int(self.ch_n[t])])[0]
        return (int(rings[-1]), int(rings[-2])) if len(rings) >= 2 else None

    def tether_parts_m(self) -> np.ndarray:
        """(n_tethers, 3): the unstretched tether in each part of the closing mechanism,
        main (drum to the centre ring), diagonal (centre ring to the next ring: a corner)
        and perimeter (from there to the attachment); the three sum to L_t. They say where
        a reel-in takes its tether from: the thesis' mechanism (section 2.2) closes the net
        only by what comes out of the perimeter. A tether with fewer than two rings
        (`center`) has all of it in `main` and NaN in the others."""
        out = np.full((self.n_tethers, 3), np.nan)
        lengths = self.tether_lengths_m()
        for t in range(self.n_tethers):
            rings = self._centre_and_corner_rings(t)
            if rings is None:
                out[t, 0] = lengths[t]
                continue
            rest = self.sp_rest[t]
            centre, corner = rings
            out[t, 2] = rest[:corner].sum()
            out[t, 1] = rest[corner:centre].sum()
            out[t, 0] = lengths[t] - out[t, 1] - out[t, 2]
        return out

    def perimeter_tether_points(self) -> np.ndarray:
        """(n, 3): the particles of every tether's perimeter part, from its attachment to its
        corner ring (the part that `tether_parts_m` calls perimeter): what the thesis' closure
        criterion watches ("the perimeter segments of the tether", section 4.1.2). Empty for
        a configuration without a perimeter part."""
        parts = []
        for t in range(self.n_tethers):
            rings = self._centre_and_corner_rings(t)
            if rings is not None:
                parts.append(self.x[self.ch_pt[t, : rings[1] + 1]])
        return np.concatenate(parts) if parts else np.empty((0, 3))

    def tether_rates_m_s(self) -> np.ndarray:
        """Spooling rate dL_t/dt of each tether (positive paying out)."""
        return np.full(self.n_tethers, -self.winch_radius_m * self.winch[K.W_OMEGA])

    def tether_points(self, t: int) -> np.ndarray:
        """Current polyline of tether t from the attachment to the anchor."""
        n = self.ch_n[t]
        return self.x[self.ch_pt[t, :n]].copy()

    def tether_geometric_lengths_m(self) -> np.ndarray:
        return np.array([np.linalg.norm(np.diff(self.tether_points(t), axis=0), axis=1).sum()
                         for t in range(self.n_tethers)])

    def tether_excess_stretch(self) -> np.ndarray:
        """Per tether: how much longer it is than its elastic stretch allows, as a fraction,
        geometric length / (L_t (1 + T_max / EA)) - 1. Zero or less when the solver holds
        the tether to its axial stiffness; positive when it does not (docs/capture.md
        convergence)."""
        ea = self.cable[K.C_EA]
        allowed = self.tether_lengths_m() * (1.0 + self.tether_max_tension_n() / ea)
        return self.tether_geometric_lengths_m() / allowed - 1.0

    def span_tensions_n(self, t: int) -> np.ndarray:
        """Step-averaged tension of each span of tether t (attachment first)."""
        return self.ent_tension[t, : self.ch_n[t] - 1].copy()

    def tether_max_tension_n(self) -> np.ndarray:
        return np.array([self.ent_tension[t, : self.ch_n[t] - 1].max(initial=0.0)
                         for t in range(self.n_tethers)])

    def tension_at_ring_n(self, t: int, node: int) -> float:
        """Tension where tether t passes through the ring at net node `node`."""
        n = self.ch_n[t]
        hits = np.nonzero((self.ch_pt[t, :n] == node) & self.ch_ring[t, :n])[0]
        if len(hits) == 0:
            return float("nan")
        k = int(hits[0])
        return float(self.ent_tension[t, k])  # span k starts at the ring: same group

    def tether_particle_count(self) -> int:
        return int(sum(int((self.ch_pt[t, : self.ch_n[t]] >= self.first_tether_particle).sum())
                       for t in range(self.n_tethers)))

    def linear_momentum_n_s(self) -> np.ndarray:
        """Total linear momentum of net, tethers, chaser and drum."""
        m = np.zeros_like(self.w)
        live = self.w > 0
        m[live] = 1.0 / self.w[live]
        return (m[:, None] * self.v).sum(axis=0) + self.rigid.linear_momentum_n_s()

    def angular_momentum_n_m_s(self) -> np.ndarray:
        """Total angular momentum about the world origin of net, tethers, chaser, drum and
        target (`RigidWorld.angular_momentum_n_m_s`: without the reel's own spin)."""
        used = int(self.pool_n[1])          # slots beyond it have never held a particle
        w = self.w[:used]
        live = w > 0
        m = 1.0 / w[live]
        orbital = (m[:, None] * np.cross(self.x[:used][live], self.v[:used][live])).sum(axis=0)
        return orbital + self.rigid.angular_momentum_n_m_s()

    def energy_j(self) -> dict[str, float]:
        """Mechanical energy by part: where the corner masses' launch energy goes (README,
        deployment). Kinetic energy of the corner masses, the net proper, the tether sections
        in the chains, the drum, the chaser (translation) and the target (translation and
        rotation; 0 without one), and the strain energy F^2 / (2 k) of the net threads, the
        tether spans and the contacts with the target at the force the last step applied (the
        geometric stretch overstates it while a snap is not yet solved). `net_opening` is the
        kinetic energy of net and corner masses relative to their own centre of mass, what
        opens the net: a share of theirs, not a part of its own. `total` is the sum of the
        `ENERGY_PARTS`. Energy comes in only through the winch (`winch_work_j`); a held
        chaser's kinetic energy goes when it is fixed."""
        used = int(self.pool_n[1])          # slots beyond it have never held a particle
        w, v = self.w[:used], self.v[:used]
        m = np.zeros_like(w)
        live = w > 0
        m[live] = 1.0 / w[live]
        ke = 0.5 * m * np.einsum("ij,ij->i", v, v)
        net = self.net
        n_net, n_all = net.n_net_nodes, net.n_particles
        sections = np.concatenate([self.ch_pt[t, : self.ch_n[t]] for t in range(self.n_tethers)]
                                  or [np.zeros(0, dtype=np.int64)])
        sections = sections[sections >= self.first_tether_particle]
        mass = m[:n_all]
        v_com = (mass[:, None] * self.v[:n_all]).sum(axis=0) / mass.sum()
        rel = self.v[:n_all] - v_com
        rigid = self.rigid
        v_chaser = rigid.velocity_m_s
        target_j = 0.0
        if rigid.target_geometry is not None:
            v_t = rigid.target_velocity_m_s
            target_j = 0.5 * (rigid.target_geometry.mass_kg * float(v_t @ v_t)
                              + float(rigid.target_angular_velocity_rad_s
                                      @ rigid.target_angular_momentum_n_m_s()))
        parts = {
            "corner_masses": float(ke[net.corner_mass_nodes].sum()),
            "net": float(ke[:n_net].sum()),
            "tethers": float(ke[sections].sum()),
            "drum": float(0.5 * self.winch[K.W_INERTIA] * self.winch[K.W_OMEGA] ** 2),
            "chaser": float(0.5 * self.scenario.chaser.mass_kg * float(v_chaser @ v_chaser)),
            "target": float(target_j),
            "net_opening": float(0.5 * (mass * np.einsum("ij,ij->i", rel, rel)).sum()),
            "net_elastic": float((0.5 * self.nc_tension ** 2 / net.thread_stiffness_n_m).sum()),
            "tethers_elastic": self._tether_strain_energy_j(),
            "contact_elastic": self._contact_strain_energy_j(),
        }
        parts["total"] = sum(parts[p] for p in ENERGY_PARTS)
        return parts

    def _contact_strain_energy_j(self) -> float:
        """F^2 / (2 k) of each contact with the target, F its last substep's normal force
        (the damper's share included, which is zero where a bounce turns)."""
        if self.target_geometry is None:
            return 0.0
        inv_h2 = (self.n_substeps / self.dt_s) ** 2
        used = int(self.pool_n[1])
        lam = np.concatenate([self.ct_lam[:used][self.ct_lam[:used] > 0.0],
                              self.span_lam[self.span_lam > 0.0]])
        return float(((lam * inv_h2) ** 2).sum() / (2.0 * self.contact[K.K_STIFFNESS]))

    def _tether_strain_energy_j(self) -> float:
        """T^2 l / (2 EA) over the tether spans, T their group's tension in the last step."""
        ea = self.cable[K.C_EA]
        total = 0.0
        for t in range(self.n_tethers):
            n = int(self.ch_n[t])
            tension = self.ent_tension[t, : n - 1]
            if not tension.any():
                continue
            d = np.diff(self.x[self.ch_pt[t, :n]], axis=0)
            total += float((tension ** 2 * np.sqrt(np.einsum("ij,ij->i", d, d))).sum()) / (2 * ea)
        return total

    def close(self) -> None:
        self.rigid.close()

    def __enter__(self) -> "Simulation":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
