"""One tether between bench weights, stepped by the real `kernels.xpbd_step` (no net, no
winch action): what `_ring_bench` and `_chain_bench` share. The last entry before the winch
anchor is weight B; the anchor rides just beyond it, closer than its span's rest length, so
that span stays slack and the drum neither pays out nor reels in.
"""
from __future__ import annotations

import numpy as np

from tethered_net_sim import kernels as K
from tethered_net_sim.scenario import SimulationParams

WEIGHT_A, WEIGHT_B = 0, 1


class TetherBench:
    first_particle: int

    def _set_chain(self, entries: list[int], rings: list[int], used_slots: int, *,
                   section_m: float, particle_kg: float, ea_n: float, damping_ratio: float,
                   dt: float, reactivate: bool, implicit_turn: bool) -> None:
        """Chain arrays, locked winch, cable constants and particle pool for ``entries``
        (attachment first, weight B then the anchor last); x, v, w and f_ext are set."""
        cap = self.x.shape[0]
        n = len(entries)
        anchor = entries[-1]
        self.slack_m = 0.5 * section_m                # anchor to B, under the rest below
        self.x[anchor] = self.x[WEIGHT_B] + (self.slack_m, 0.0, 0.0)
        self.x0 = self.x.copy()
        self.radius = np.zeros(cap)
        self.ch_pt = np.zeros((1, cap), dtype=np.int64)
        self.ch_pt[0, :n] = entries
        self.ch_ring = np.zeros((1, cap), dtype=np.bool_)
        for ring in rings:
            self.ch_ring[0, entries.index(ring)] = True
        self.ch_cool = np.zeros((1, cap), dtype=np.uint8)
        self.ch_n = np.array([n], dtype=np.int64)
        self.sp_rest = np.zeros((1, cap))
        self.sp_rest[0, : n - 2] = section_m
        self.anchor_base = np.array([1.5 * section_m])   # between removal and insertion
        self.lam = np.zeros((1, cap))
        self.ent_tension = np.zeros((1, cap))
        self.anchor_pos = np.zeros((1, 3))
        self.anchor_vel = np.zeros((1, 3))
        self.impulse = np.zeros((1, 3))
        self.winch = np.zeros(K.WINCH_FIELDS)
        self.winch[K.W_MODE] = K.MODE_LOCKED
        self.winch[K.W_INERTIA] = 1e-4
        self.winch[K.W_RADIUS] = 0.05
        self.cable = np.zeros(K.CABLE_FIELDS)
        self.cable[K.C_EA] = ea_n
        # damped like the simulation's sections (simulation.py)
        self.cable[K.C_DAMPING] = 2.0 * damping_ratio * np.sqrt(ea_n / section_m * particle_kg / 2)
        self.cable[K.C_SECTION] = section_m
        self.cable[K.C_MASS] = particle_kg
        self.cable[K.C_SWAP] = 0.05
        self.cable[K.C_REMOVE] = 0.3
        self.cable[K.C_INSERT] = 1.6
        self.cable[K.C_PAYOUT_ALONG] = 1.0
        self.cable[K.C_REACTIVATE] = 1.0 if reactivate else 0.0
        self.cable[K.C_IMPLICIT_TURN] = 1.0 if implicit_turn else 0.0
        # the scenarios' default passes that may add groups (SimulationParams.tension_add_rounds)
        self.cable[K.C_ADD_ROUNDS] = SimulationParams().tension_add_rounds
        free = np.arange(cap - 1, used_slots - 1, -1, dtype=np.int64)
        self.pool = np.zeros(cap, dtype=np.int64)
        self.pool[: len(free)] = free
        self.pool_n = np.array([len(free), used_slots], dtype=np.int64)
        self.dt = dt
        self.n_sub = 1          # substeps of the next step

    def step(self) -> None:
        cap = self.x.shape[0]
        # the anchor rides just beyond B, so the drum's span stays slack
        self.anchor_pos[0] = self.x[WEIGHT_B] + (self.slack_m, 0.0, 0.0)
        self.anchor_vel[0] = self.v[WEIGHT_B]
        e_i = np.zeros(0, dtype=np.int64)
        e_f = np.zeros(0)
        status = K.xpbd_step(
            self.x, self.v, self.w, self.x0, e_i, e_i, e_f, e_f, e_f, e_f, e_f.copy(),
            e_f.copy(), self.ch_pt, self.ch_ring, self.ch_cool, self.ch_n, self.sp_rest,
            self.anchor_base, self.lam, self.ent_tension, self.anchor_pos, self.anchor_vel,
            self.impulse, self.winch, self.cable, self.pool, self.pool_n, self.first_particle,
            self.f_ext, self.radius, np.zeros((0, 16)), np.zeros(K.TARGET_FIELDS),
            np.zeros(K.CONTACT_FIELDS), np.zeros(cap), np.zeros((cap, K.CONTACT_STATE_FIELDS)),
            np.zeros((1, cap)), np.zeros((1, cap, K.CONTACT_STATE_FIELDS)),
            np.zeros(K.CONTACT_OUT_FIELDS), self.dt, self.n_sub, 1)
        assert status == K.OK
