"""Run a deployment (thesis Chapter 3) and collect its time series and quality indices."""
from __future__ import annotations

import csv
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from . import metrics
from .scenario import Scenario
from .simulation import TETHER_PARTS, Simulation, energy_created_j

# Fig 3.3: points on the first half of the perimeter, as fractions of the whole perimeter
PERIMETER_POINTS = {"A": 0.0, "B": 0.1, "C": 0.2, "D": 0.3, "E": 0.4}


@dataclass
class DeploymentResult:
    name: str
    configuration: str
    series: dict[str, np.ndarray]
    indices: dict[str, object]
    wall_time_s: float = 0.0
    perimeter_point_nodes: dict[str, int] = field(default_factory=dict)
    final_state_digest: str = ""          # Simulation.state_digest() at the end


def perimeter_point_rings(sim: Simulation) -> dict[str, int]:
    """Ring nodes of tether 0 nearest to each Fig 3.3 point (single and double only)."""
    if sim.scenario.configuration not in ("single", "double"):
        return {}
    perim = list(sim.net.perimeter_nodes)
    ring_positions = {perim.index(node): node for node in sim.routes[0].rings[1:]}
    out = {}
    for label, frac in PERIMETER_POINTS.items():
        target = frac * len(perim)
        pos = min(ring_positions, key=lambda p: abs(p - target))
        out[label] = int(ring_positions[pos])
    return out


class _Recorder:
    def __init__(self, sim: Simulation):
        self.sim = sim
        self.rows: dict[str, list[float]] = {}
        n_net = sim.net.n_net_nodes
        self.net_masses = sim.net.masses_kg[:n_net]
        self.com0 = metrics.center_of_mass(sim.x[:n_net], self.net_masses)
        self.points = perimeter_point_rings(sim)

    def _add(self, key: str, value: float) -> None:
        self.rows.setdefault(key, []).append(float(value))

    def sample(self) -> None:
        sim = self.sim
        n_net = sim.net.n_net_nodes
        x = sim.x
        com = metrics.center_of_mass(x[:n_net], self.net_masses)
        self._add("t_s", sim.time_s)
        self._add("area_ratio", metrics.mouth_area_ratio(x, sim.net.perimeter_nodes,
                                                         sim.net.side_length_m))
        self._add("distance_m", np.linalg.norm(com - self.com0))
        for d, axis in enumerate("xyz"):
            self._add(f"net_com_{axis}_m", com[d])
        self._add("corner_mass_min_z_m", x[sim.net.corner_mass_nodes, 2].min())
        reading = sim.winch_reading()
        self._add("winch_angle_rad", reading.angle_rad)
        self._add("winch_rate_rad_s", reading.rate_rad_s)
        self._add("winch_torque_n_m", reading.torque_n_m)
        for d, axis in enumerate("xyz"):
            self._add(f"chaser_{axis}_m", sim.rigid.position_m[d])
        self._add("chaser_vz_m_s", sim.rigid.velocity_m_s[2])
        lengths = sim.tether_lengths_m()
        rates = sim.tether_rates_m_s()
        tmax = sim.tether_max_tension_n()
        for t in range(sim.n_tethers):
            self._add(f"tether{t}_length_m", lengths[t])
            self._add(f"tether{t}_rate_m_s", rates[t])
            self._add(f"tether{t}_max_tension_n", tmax[t])
        # main, diagonal and perimeter part of each tether (sum L_t; NaN where none)
        for t, parts in enumerate(sim.tether_parts_m()):
            for name, value in zip(TETHER_PARTS, parts):
                self._add(f"tether{t}_{name}_m", value)
        for label, node in self.points.items():
            self._add(f"perimeter_tension_{label}_n", sim.tension_at_ring_n(0, node))
        for part, value in sim.energy_j().items():     # energy_total_j among them
            self._add(f"energy_{part}_j", value)
        self._add("winch_work_j", sim.winch_work_j)

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: np.asarray(v) for k, v in self.rows.items()}


def deployment_indices(scenario: Scenario, series: dict[str, np.ndarray],
                       sim: Simulation) -> dict[str, object]:
    m = scenario.metrics
    t = series["t_s"]
    area = series["area_ratio"]
    k_peak = int(np.argmax(area))
    plane_level = m.plane_z_m + m.plane_distance_m
    cm_total = 4 * scenario.corner_masses.mass_kg
    tether_mass = sim.tether_particle_count() * sim.tether_particle_mass_kg
    out: dict[str, object] = {
        "configuration": scenario.configuration,
        "duration_s": float(t[-1]),
        "peak_area_ratio": float(area[k_peak]),
        "time_of_peak_s": float(t[k_peak]),
        "distance_at_peak_m": float(series["distance_m"][k_peak]),
        "distance_at_end_m": float(series["distance_m"][-1]),
        # the opening at a chosen instant (--duration), e.g. the thesis' first contact
        "area_ratio_at_end": float(area[-1]),
        "area_threshold": m.area_threshold,
        "effective_period_s": metrics.effective_period_s(t, area, m.area_threshold),
        "longest_period_above_threshold_s": metrics.longest_period_above_s(
            t, area, m.area_threshold),
        "first_corner_near_plane_s": metrics.first_time_below(
            t, series["corner_mass_min_z_m"], plane_level),
        "plane_z_m": m.plane_z_m,
        "plane_distance_m": m.plane_distance_m,
        "net_proper_mass_kg": sim.net.net_proper_mass_kg,
        "corner_mass_total_kg": cm_total,
        "tether_mass_at_end_kg": tether_mass,
        # the thesis' ratio M_CM / (M_net + M_CM + M_t,perim), from the parameters (NOTES.md 2)
        "mass_ratio_cm_total": cm_total / (sim.net.net_proper_mass_kg + cm_total
                                           + perimeter_tether_mass_kg(sim)),
    }
    # mechanical energy: the launch's, the end's, what the winch did (0 for a frictionless
    # free drum) and what appeared from nowhere (the solve and the energy-safe pay-out only
    # take energy away: README, verification)
    energy = series["energy_total_j"]
    out["energy_launch_j"] = float(energy[0])
    out["energy_end_j"] = float(energy[-1])
    out["winch_work_j"] = float(series["winch_work_j"][-1])
    out["energy_created_j"] = energy_created_j(energy, series["winch_work_j"])
    for k in range(sim.n_tethers):
        out[f"tether{k}_final_length_m"] = float(series[f"tether{k}_length_m"][-1])
        out[f"tether{k}_max_tension_n"] = float(np.max(series[f"tether{k}_max_tension_n"]))
        out[f"tether{k}_max_spool_rate_m_s"] = float(np.max(series[f"tether{k}_rate_m_s"]))
    return out


def perimeter_tether_mass_kg(sim: Simulation) -> float:
    """Mass of the tether laid around the perimeter (rings onwards, not the diagonals)."""
    mesh = sim.scenario.net.mesh_length_m
    n_side = sim.net.nodes_per_side
    if sim.scenario.configuration in ("single", "double"):
        length = 4 * (n_side - 1) * mesh
    else:
        length = 0.0
    return length * sim.scenario.tether.linear_density_kg_m


def run_deployment(scenario: Scenario,
                   progress: Callable[[float, float], None] | None = None) -> DeploymentResult:
    """Run the scenario for its duration, sampling every output interval."""
    sim_p = scenario.simulation
    steps = sim_p.steps
    every = sim_p.output_every_steps
    wall0 = time.perf_counter()
    with Simulation(scenario) as sim:
        rec = _Recorder(sim)
        rec.sample()
        progress_every = max(1, steps // 100)
        for k in range(1, steps + 1):
            sim.step()
            if k % every == 0:
                rec.sample()
            if progress is not None and k % progress_every == 0:
                progress(sim.time_s, sim_p.duration_s)
        series = rec.arrays()
        indices = deployment_indices(scenario, series, sim)
        points = rec.points
        digest = sim.state_digest()
    wall = time.perf_counter() - wall0
    indices["wall_time_s"] = wall
    indices["real_time_factor"] = sim_p.duration_s / wall if wall > 0 else float("inf")
    return DeploymentResult(name=scenario.name, configuration=scenario.configuration,
                            series=series, indices=indices, wall_time_s=wall,
                            perimeter_point_nodes=points, final_state_digest=digest)


def write_series_csv(result: DeploymentResult, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    keys = list(result.series)
    with open(path, "w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(keys)
        for row in zip(*(result.series[k] for k in keys)):
            writer.writerow([f"{v:.9g}" for v in row])
    return path
