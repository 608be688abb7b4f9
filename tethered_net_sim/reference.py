"""Small-step explicit reference for the free net (no tether): the check on the XPBD solver.

The same lumped-parameter equations (tension-only spring-dampers, Eq. 2.1) integrated by
symplectic Euler at a step far below the threads' critical step sqrt(m/k) ~ 0.1 ms. The
compiled kernel does the stepping; `explicit_step_numpy` is its plain-numpy twin that the tests
hold it to.
"""
from __future__ import annotations

import numpy as np

from . import metrics
from .kernels import explicit_spring_step
from .net_model import build_net
from .scenario import Scenario


def explicit_step_numpy(x, v, inv_m, nc_i, nc_j, nc_rest, nc_k, nc_c, dt):
    """One symplectic-Euler step in plain numpy (reference for `explicit_spring_step`)."""
    d = x[nc_j] - x[nc_i]
    length = np.linalg.norm(d, axis=1)
    n = d / np.maximum(length, 1e-300)[:, None]
    rate = np.einsum("ij,ij->i", n, v[nc_j] - v[nc_i])
    f = nc_k * (length - nc_rest) + nc_c * rate
    f = np.where((length > nc_rest) & (length >= 1e-12), np.maximum(f, 0.0), 0.0)
    force = np.zeros_like(x)
    np.add.at(force, nc_i, f[:, None] * n)
    np.add.at(force, nc_j, -f[:, None] * n)
    v += dt * force * inv_m[:, None]
    x += dt * v


def run_free_net_reference(scenario: Scenario, dt_s: float = 20e-6,
                           sample_interval_s: float | None = None) -> dict[str, np.ndarray]:
    """Free net (no tether, no chaser) integrated explicitly; series of area, distance and
    mechanical energy."""
    net = build_net(scenario)
    sample = sample_interval_s or scenario.simulation.output_interval_s
    per_sample = int(round(sample / dt_s))
    n_samples = int(round(scenario.simulation.duration_s / sample))
    x = net.positions_m.copy()
    v = net.velocities_m_s.copy()
    inv_m = 1.0 / net.masses_kg
    nc_i = np.ascontiguousarray(net.thread_nodes[:, 0])
    nc_j = np.ascontiguousarray(net.thread_nodes[:, 1])
    force = np.zeros_like(x)
    n_net = net.n_net_nodes
    masses = net.masses_kg[:n_net]
    com0 = metrics.center_of_mass(x[:n_net], masses)

    def energy_j() -> float:
        """Kinetic energy plus the threads' strain energy k s^2 / 2 (exact for these springs)."""
        d = x[nc_j] - x[nc_i]
        stretch = np.maximum(np.sqrt(np.einsum("ij,ij->i", d, d)) - net.thread_rest_m, 0.0)
        return float(0.5 * (net.masses_kg * np.einsum("ij,ij->i", v, v)).sum()
                     + 0.5 * (net.thread_stiffness_n_m * stretch ** 2).sum())

    t, area, dist = [0.0], [metrics.mouth_area_ratio(x, net.perimeter_nodes, net.side_length_m)], [0.0]
    energy = [energy_j()]
    for k in range(1, n_samples + 1):
        explicit_spring_step(x, v, inv_m, nc_i, nc_j, net.thread_rest_m,
                             net.thread_stiffness_n_m, net.thread_damping_n_s_m, force, dt_s,
                             per_sample)
        t.append(k * per_sample * dt_s)
        area.append(metrics.mouth_area_ratio(x, net.perimeter_nodes, net.side_length_m))
        dist.append(float(np.linalg.norm(metrics.center_of_mass(x[:n_net], masses) - com0)))
        energy.append(energy_j())
    return {"t_s": np.asarray(t), "area_ratio": np.asarray(area), "distance_m": np.asarray(dist),
            "energy_j": np.asarray(energy)}
