"""A tether over one fixed ring between two weights, stepped by the real `kernels.xpbd_step`
(no net, no winch action): the tension-only tether solve in isolation, for its tests.

Entries, attachment first: weight A (entry 0), tether particles up to the ring, the ring,
tether particles along to weight B, then the winch anchor. A hangs from the ring along -y
under a force F_A; B lies along +x and is pulled by F_B, so the tether turns through 90 degrees
at the ring and, with F_B large enough, slides over it towards B. The anchor follows B at a
distance shorter than its span's rest length, so that span stays slack and the winch takes no
part (nor does the drum pay out or reel in).
"""
from __future__ import annotations

import numpy as np

from _tether_bench import WEIGHT_A, WEIGHT_B, TetherBench

RING, ANCHOR = 2, 3
FIRST_PARTICLE = 4


class RingBench(TetherBench):
    first_particle = FIRST_PARTICLE

    def __init__(self, *, reactivate=True, weight_kg=1.0, force_a_n=1.0, force_b_n=3.0,
                 leg_m=1.0, section_m=0.1, particle_kg=1e-4, ea_n=8.8e5, damping_ratio=0.1,
                 dt=1e-3, capacity=200):
        n_leg = int(round(leg_m / section_m))
        cap = capacity
        self.x = np.zeros((cap, 3))
        self.v = np.zeros((cap, 3))
        self.w = np.zeros(cap)
        self.x[WEIGHT_A] = (0.0, -leg_m, 0.0)
        self.x[WEIGHT_B] = (leg_m, 0.0, 0.0)
        self.w[[WEIGHT_A, WEIGHT_B]] = 1.0 / weight_kg
        entries = [WEIGHT_A]
        slot = FIRST_PARTICLE
        for i in range(1, n_leg):                     # up to the ring
            self.x[slot] = (0.0, -leg_m + i * section_m, 0.0)
            entries.append(slot)
            slot += 1
        entries.append(RING)
        for i in range(1, n_leg):                     # along to weight B
            self.x[slot] = (i * section_m, 0.0, 0.0)
            entries.append(slot)
            slot += 1
        entries += [WEIGHT_B, ANCHOR]
        self.w[FIRST_PARTICLE:slot] = 1.0 / particle_kg
        self.f_ext = np.zeros((cap, 3))
        self.f_ext[WEIGHT_A, 1] = -force_a_n
        self.f_ext[WEIGHT_B, 0] = force_b_n
        self._set_chain(entries, [RING], slot, section_m=section_m, particle_kg=particle_kg,
                        ea_n=ea_n, damping_ratio=damping_ratio, dt=dt, reactivate=reactivate,
                        implicit_turn=False)
