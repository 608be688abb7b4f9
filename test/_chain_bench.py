"""A straight tether between two weights pulled apart, stepped by the real `kernels.xpbd_step`
(no net, no rings, no winch action): the transverse dynamics of the tension-only solve.

Entries, attachment first: weight A at x = 0, `sections - 1` tether particles, weight B at
x = L, then the winch anchor, which rides just beyond B so that the drum's span stays slack.
A is pulled along -x and B along +x by the same force, so the tether holds that tension.
"""
from __future__ import annotations

import numpy as np

from tethered_net_sim import kernels as K

WEIGHT_A, WEIGHT_B, ANCHOR = 0, 1, 2
FIRST_PARTICLE = 3


class ChainBench:
    def __init__(self, tension_n: float, *, shape, sections=20, section_m=0.1,
                 particle_kg=1.88e-4, weight_kg=1.0, ea_n=8.8e5, damping_ratio=0.1, dt=1e-3,
                 implicit_turn=True):
        """shape(i): transverse (y) offset of tether particle i = 1 .. sections - 1."""
        cap = sections + 8
        self.x = np.zeros((cap, 3))
        self.v = np.zeros((cap, 3))
        self.w = np.zeros(cap)
        length = sections * section_m
        self.x[WEIGHT_B] = (length, 0.0, 0.0)
        self.w[[WEIGHT_A, WEIGHT_B]] = 1.0 / weight_kg
        entries = [WEIGHT_A]
        for i in range(1, sections):
            slot = FIRST_PARTICLE + i - 1
            self.x[slot] = (i * section_m, shape(i), 0.0)
            self.w[slot] = 1.0 / particle_kg
            entries.append(slot)
        entries += [WEIGHT_B, ANCHOR]
        self.particles = np.array(entries[1:-2])
        n = len(entries)
        self.slack_m = 0.5 * section_m
        self.x[ANCHOR] = self.x[WEIGHT_B] + (self.slack_m, 0.0, 0.0)
        self.x0 = self.x.copy()
        self.f_ext = np.zeros((cap, 3))
        self.f_ext[WEIGHT_A, 0] = -tension_n
        self.f_ext[WEIGHT_B, 0] = tension_n
        self.ch_pt = np.zeros((1, cap), dtype=np.int64)
        self.ch_pt[0, :n] = entries
        self.ch_ring = np.zeros((1, cap), dtype=np.bool_)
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
        self.cable[K.C_REACTIVATE] = 1.0
        self.cable[K.C_IMPLICIT_TURN] = 1.0 if implicit_turn else 0.0
        used = FIRST_PARTICLE + sections - 1
        free = np.arange(cap - 1, used - 1, -1, dtype=np.int64)
        self.pool = np.zeros(cap, dtype=np.int64)
        self.pool[: len(free)] = free
        self.pool_n = np.array([len(free), used], dtype=np.int64)
        self.dt = dt

    def transverse_m(self) -> np.ndarray:
        return self.x[self.particles, 1].copy()

    def step(self) -> None:
        cap = self.x.shape[0]
        self.anchor_pos[0] = self.x[WEIGHT_B] + (self.slack_m, 0.0, 0.0)
        self.anchor_vel[0] = self.v[WEIGHT_B]
        e_i = np.zeros(0, dtype=np.int64)
        e_f = np.zeros(0)
        status = K.xpbd_step(
            self.x, self.v, self.w, self.x0, e_i, e_i, e_f, e_f, e_f, e_f, e_f.copy(),
            e_f.copy(), self.ch_pt, self.ch_ring, self.ch_cool, self.ch_n, self.sp_rest,
            self.anchor_base, self.lam, self.ent_tension, self.anchor_pos, self.anchor_vel,
            self.impulse, self.winch, self.cable, self.pool, self.pool_n, FIRST_PARTICLE,
            self.f_ext, np.zeros(cap), np.zeros((0, 16)), np.zeros(K.TARGET_FIELDS),
            np.zeros(K.CONTACT_FIELDS), np.zeros(cap), np.zeros((cap, K.CONTACT_STATE_FIELDS)),
            np.zeros((1, cap)), np.zeros((1, cap, K.CONTACT_STATE_FIELDS)),
            np.zeros(K.CONTACT_OUT_FIELDS), self.dt, 1, 1)
        assert status == K.OK
