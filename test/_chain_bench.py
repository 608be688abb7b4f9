"""A straight tether between two weights pulled apart, stepped by the real `kernels.xpbd_step`
(no net, no rings, no winch action): the transverse dynamics of the tension-only solve.

Entries, attachment first: weight A at x = 0, `sections - 1` tether particles, weight B at
x = L, then the winch anchor, which rides just beyond B so that the drum's span stays slack.
A is pulled along -x and B along +x by the same force, so the tether holds that tension.
"""
from __future__ import annotations

import numpy as np

from _tether_bench import WEIGHT_A, WEIGHT_B, TetherBench

ANCHOR = 2
FIRST_PARTICLE = 3


class ChainBench(TetherBench):
    first_particle = FIRST_PARTICLE

    def __init__(self, tension_n: float, *, shape, sections=20, section_m=0.1,
                 particle_kg=1.88e-4, weight_kg=1.0, ea_n=8.8e5, damping_ratio=0.1, dt=1e-3,
                 implicit_turn=True):
        """shape(i): transverse (y) offset of tether particle i = 1 .. sections - 1."""
        cap = sections + 8
        self.x = np.zeros((cap, 3))
        self.v = np.zeros((cap, 3))
        self.w = np.zeros(cap)
        self.x[WEIGHT_B] = (sections * section_m, 0.0, 0.0)
        self.w[[WEIGHT_A, WEIGHT_B]] = 1.0 / weight_kg
        entries = [WEIGHT_A]
        for i in range(1, sections):
            slot = FIRST_PARTICLE + i - 1
            self.x[slot] = (i * section_m, shape(i), 0.0)
            self.w[slot] = 1.0 / particle_kg
            entries.append(slot)
        entries += [WEIGHT_B, ANCHOR]
        self.particles = np.array(entries[1:-2])
        self.f_ext = np.zeros((cap, 3))
        self.f_ext[WEIGHT_A, 0] = -tension_n
        self.f_ext[WEIGHT_B, 0] = tension_n
        self._set_chain(entries, [], FIRST_PARTICLE + sections - 1, section_m=section_m,
                        particle_kg=particle_kg, ea_n=ea_n, damping_ratio=damping_ratio, dt=dt,
                        reactivate=True, implicit_turn=implicit_turn)

    def transverse_m(self) -> np.ndarray:
        return self.x[self.particles, 1].copy()
