"""Free particles against a target, stepped by the real `kernels.xpbd_step` (no threads, no
tethers): the contact law in isolation, for the contact tests."""
from __future__ import annotations

import numpy as np

from tethered_net_sim import kernels as K


class ParticleBench:
    def __init__(self, shapes, masses_kg, radius_m, *, stiffness=1000.0, damping=1.0, mu=0.3,
                 rotation=np.eye(3), position=np.zeros(3), dt=1e-3, n_sub=1, sweep_m=0.005,
                 bound_m=100.0, tether_mu=None, first_tether=None):
        """``first_tether``: the particles from this index on count as tether (their friction
        is ``tether_mu``, default ``mu``); default: none."""
        n = len(masses_kg)
        self.x = np.zeros((n, 3))
        self.v = np.zeros((n, 3))
        self.w = 1.0 / np.asarray(masses_kg, dtype=float)
        self.x0 = np.zeros((n, 3))
        self.f_ext = np.zeros((n, 3))
        self.radius = np.full(n, float(radius_m))
        self.shapes = np.ascontiguousarray(shapes, dtype=float)
        self.tgt = np.zeros(K.TARGET_FIELDS)
        self.tgt[K.T_POS:K.T_POS + 3] = position
        self.tgt[K.T_ROT:K.T_ROT + 9] = np.asarray(rotation).reshape(-1)
        self.contact = np.zeros(K.CONTACT_FIELDS)
        self.contact[K.K_STIFFNESS] = stiffness
        self.contact[K.K_DAMPING] = damping
        self.contact[K.K_FRICTION] = mu
        self.contact[K.K_TETHER_FRICTION] = mu if tether_mu is None else tether_mu
        self.contact[K.K_FIRST_TETHER] = n if first_tether is None else first_tether
        self.contact[K.K_SWEEP] = sweep_m
        self.contact[K.K_BOUND] = bound_m
        self.out = np.zeros(K.CONTACT_OUT_FIELDS)
        self.dt = dt
        self.n_sub = n_sub
        self.ct_lam = np.zeros(n)
        self.ct_state = np.zeros((n, K.CONTACT_STATE_FIELDS))
        self.winch = np.zeros(K.WINCH_FIELDS)
        self.winch[K.W_INERTIA] = 1.0
        self.winch[K.W_RADIUS] = 0.05
        self.cable = np.zeros(K.CABLE_FIELDS)
        self.cable[K.C_SECTION] = 0.1
        self.cable[K.C_MASS] = 1.0
        self.cable[K.C_EA] = 1.0
        self.pool = np.zeros(1, dtype=np.int64)
        self.pool_n = np.array([0, n], dtype=np.int64)

    def step(self) -> np.ndarray:
        """One step; returns the contact output (reaction impulses, contact count, force)."""
        e_i = np.zeros(0, dtype=np.int64)
        e_f = np.zeros(0)
        c2 = np.zeros((0, 4))
        status = K.xpbd_step(
            self.x, self.v, self.w, self.x0, e_i, e_i, e_f, e_f, e_f, e_f, e_f.copy(),
            e_f.copy(), np.zeros((0, 4), dtype=np.int64), np.zeros((0, 4), dtype=np.bool_),
            np.zeros((0, 4), dtype=np.uint8), e_i.copy(), c2, e_f.copy(), c2.copy(), c2.copy(),
            np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3)), self.winch, self.cable,
            self.pool, self.pool_n, self.x.shape[0], self.f_ext, self.radius, self.shapes,
            self.tgt, self.contact, self.ct_lam, self.ct_state, c2.copy(),
            np.zeros((0, 4, K.CONTACT_STATE_FIELDS)), self.out, self.dt, self.n_sub, 1)
        assert status == K.OK
        return self.out.copy()
