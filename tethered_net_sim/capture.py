"""Headless capture runs (thesis Chapter 4): the simulation driven by a winch control law.

The loop here is what the ROS graph does over topics: at every control period the law reads a
`Measurement` (only what section 4.2.1 calls measurable) and returns a `WinchCommand`; the
station-keeping law may fix the chaser. Commands take effect from the next physics step.
Everything the capture criteria and the Figs 4.4-4.8 plots need is sampled at the scenario's
output interval, plus full snapshots of the system at chosen times (Fig 4.7).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from controllers import Measurement, WinchCommand, make_law, make_station_keeping

from .capture_criteria import (CaptureVerdicts, enclosure_fraction, evaluate_capture,
                               far_side_heights_m, net_triangles)
from .metrics import mouth_area_ratio
from .scenario import Scenario, ScenarioError
from .simulation import Simulation
from .target_model import TargetGeometry

Progress = Callable[[float, float], None]


def measure(sim: Simulation) -> Measurement:
    """The sensor readings of section 4.2.1, from the simulation's state."""
    reading = sim.winch_reading()
    rigid = sim.rigid
    return Measurement(
        time_s=sim.time_s,
        tether_length_m=tuple(float(v) for v in sim.tether_lengths_m()),
        tether_rate_m_s=tuple(float(v) for v in sim.tether_rates_m_s()),
        winch_angle_rad=reading.angle_rad,
        winch_rate_rad_s=reading.rate_rad_s,
        winch_torque_n_m=reading.torque_n_m,
        chaser_position_m=tuple(float(v) for v in rigid.position_m),
        chaser_velocity_m_s=tuple(float(v) for v in rigid.velocity_m_s),
        chaser_acceleration_m_s2=tuple(float(v) for v in sim.chaser_acceleration_m_s2))


def apply_command(sim: Simulation, command: WinchCommand) -> None:
    sim.set_winch_command(command.mode, command.rate_rad_s)


@dataclass
class Snapshot:
    """The whole system at one instant, for Fig 4.7-style pictures."""
    time_s: float
    net_positions_m: np.ndarray
    tether_points_m: list[np.ndarray]
    target_position_m: np.ndarray
    target_rotation: np.ndarray
    chaser_position_m: np.ndarray


@dataclass
class CaptureResult:
    scenario: Scenario
    series: dict[str, np.ndarray]
    events: list[tuple[float, str]]
    verdicts: CaptureVerdicts
    snapshots: list[Snapshot]
    commands: list[tuple[float, WinchCommand, bool]] = field(default_factory=list)
    first_contact_time_s: float | None = None
    wall_time_s: float = 0.0
    target_geometry: TargetGeometry | None = None   # for the snapshot pictures
    thread_nodes: np.ndarray | None = None

    def figures(self) -> dict[str, float | None]:
        """Key figures a controls engineer compares with the thesis."""
        s = self.series
        t = s["time_s"]
        z0 = float(s["chaser_z_m"][0])
        lt = s["tether_length_max_m"]
        rate = s["tether_rate_m_s"]
        return {
            "first_contact_s": self.first_contact_time_s,
            "chaser_dz_m": float(s["chaser_z_m"][-1] - z0),
            "tether_length_end_m": float(lt[-1]),
            "tether_length_min_m": float(lt.min()),
            "spool_rate_max_out_m_s": float(max(rate.max(), 0.0)),
            "spool_rate_max_in_m_s": float(max(-rate.min(), 0.0)),
            "winch_torque_peak_n_m": float(np.abs(s["winch_torque_n_m"]).max()),
            "winch_torque_peak_time_s": float(t[int(np.argmax(np.abs(s["winch_torque_n_m"])))]),
            "tether_tension_peak_n": float(s["tether_max_tension_n"].max()),
            "mouth_area_ratio_end": float(s["mouth_area_ratio"][-1]),
            "target_speed_end_m_s": float(np.linalg.norm(
                [s["target_vx_m_s"][-1], s["target_vy_m_s"][-1], s["target_vz_m_s"][-1]])),
        }


class _Sampler:
    def __init__(self, sim: Simulation):
        self.sim = sim
        self.perimeter = sim.net.perimeter_nodes
        self.triangles = net_triangles(sim.net.nodes_per_side)
        # the enclosure test costs ~10 ms: once a second of simulated time
        self.enclosure_every = max(1, round(1.0 / sim.scenario.simulation.output_interval_s))
        self.n_samples = 0
        self.columns: dict[str, list[float]] = {}
        self.lengths: list[np.ndarray] = []

    def add(self, key: str, value: float) -> None:
        self.columns.setdefault(key, []).append(float(value))

    def sample(self, command: WinchCommand, hold: bool) -> None:
        sim = self.sim
        rigid = sim.rigid
        reading = sim.winch_reading()
        lengths = sim.tether_lengths_m()
        pos = rigid.position_m
        acc = sim.chaser_acceleration_m_s2
        tgt = rigid.target_position_m
        tvel = rigid.target_velocity_m_s
        x = sim.x[: sim.net.n_particles]
        heights = far_side_heights_m(x[self.perimeter], tgt, pos)
        self.add("time_s", sim.time_s)
        self.add("winch_rate_rad_s", reading.rate_rad_s)
        self.add("winch_rate_cmd_rad_s", command.rate_rad_s if command.mode == "velocity"
                 else (0.0 if command.mode == "locked" else math.nan))
        self.add("winch_torque_n_m", reading.torque_n_m)
        self.add("winch_locked", command.mode == "locked")
        self.add("tether_length_max_m", lengths.max())
        self.add("tether_length_min_m", lengths.min())
        self.add("tether_rate_m_s", float(sim.tether_rates_m_s()[0]))
        self.add("tether_max_tension_n", sim.tether_max_tension_n().max())
        self.add("chaser_x_m", pos[0])
        self.add("chaser_y_m", pos[1])
        self.add("chaser_z_m", pos[2])
        self.add("chaser_vz_m_s", rigid.velocity_m_s[2])
        self.add("chaser_az_m_s2", acc[2])
        self.add("station_keeping", hold)
        self.add("closing", command.closing)
        self.add("mouth_area_ratio", mouth_area_ratio(x, self.perimeter,
                                                      sim.scenario.net.side_length_m))
        self.add("perimeter_far_side_min_m", heights.min())
        cover = math.nan
        if self.n_samples % self.enclosure_every == 0:
            cover = enclosure_fraction(x, self.triangles, tgt)
        self.n_samples += 1
        self.add("enclosure_fraction", cover)
        self.add("contacts", sim.ct_out[6])
        self.add("contact_normal_force_n", sim.ct_out[7])
        for k, axis in enumerate("xyz"):
            self.add(f"target_{axis}_m", tgt[k])
            self.add(f"target_v{axis}_m_s", tvel[k])

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: np.asarray(v) for k, v in self.columns.items()}


def snapshot(sim: Simulation) -> Snapshot:
    rigid = sim.rigid
    return Snapshot(
        time_s=sim.time_s,
        net_positions_m=sim.x[: sim.net.n_particles].copy(),
        tether_points_m=[sim.tether_points(t) for t in range(sim.n_tethers)],
        target_position_m=rigid.target_position_m,
        target_rotation=rigid.target_rotation(),
        chaser_position_m=rigid.position_m)


def run_capture(scenario: Scenario, *, duration_s: float | None = None,
                snapshot_times_s: tuple[float, ...] = (), progress: Progress | None = None
                ) -> CaptureResult:
    """Run a capture scenario headless with its control law; deterministic."""
    if scenario.target is None:
        raise ScenarioError("a capture scenario needs a target section", "target")
    if scenario.control is None:
        raise ScenarioError("a capture scenario needs a control section (law: free for none)",
                            "control")
    duration = scenario.simulation.duration_s if duration_s is None else duration_s
    wall0 = time.perf_counter()
    with Simulation(scenario, duration) as sim:
        law = make_law(scenario.control, sim.winch_radius_m)
        keeper = make_station_keeping(scenario.control)
        dt = sim.dt_s
        law_every = max(1, int(round(law.period_s / dt)))
        keep_every = max(1, int(round(keeper.period_s / dt))) if keeper is not None else 0
        out_every = scenario.simulation.output_every_steps
        n_steps = int(round(duration / dt))
        snap_steps = sorted({min(n_steps, int(round(t / dt))) for t in snapshot_times_s})
        sampler = _Sampler(sim)
        events: list[tuple[float, str]] = []
        commands: list[tuple[float, WinchCommand, bool]] = []
        snapshots: list[Snapshot] = []
        command = WinchCommand(mode=scenario.winch.mode,
                               rate_rad_s=scenario.winch.commanded_rate_rad_s
                               if scenario.winch.mode == "velocity" else 0.0,
                               phase="initial", closing=False)
        hold = False
        last_phase = None
        last_stage = None
        progress_every = max(1, n_steps // 100)
        for k in range(n_steps + 1):
            if k % law_every == 0 or (keep_every and k % keep_every == 0):
                m = measure(sim)
                if k % law_every == 0:
                    command = law.update(m)
                    apply_command(sim, command)
                    if command.phase != last_phase:
                        events.append((sim.time_s, f"phase:{command.phase}"))
                        last_phase = command.phase
                    stage = law.state().get("stage")
                    if stage != last_stage and stage is not None:
                        events.append((sim.time_s, f"gain_stage:{stage}"))
                    last_stage = stage
                if keep_every and k % keep_every == 0:
                    want = keeper.update(m)
                    if want != hold:
                        sim.set_station_keeping(want)
                        events.append((sim.time_s, "station_keeping:on" if want
                                       else "station_keeping:off"))
                        hold = want
                commands.append((sim.time_s, command, hold))
            if k % out_every == 0:
                sampler.sample(command, hold)
            if snap_steps and k == snap_steps[0]:
                snapshots.append(snapshot(sim))
                snap_steps.pop(0)
            if k == n_steps:
                break
            sim.step()
            if progress is not None and (k + 1) % progress_every == 0:
                progress(sim.time_s, duration)
        series = sampler.arrays()
        first_contact = sim.first_contact_time_s
        if first_contact is not None:
            events.append((first_contact, "first_contact"))
        events.sort(key=lambda e: e[0])
        verdicts = evaluate_capture(series, first_contact, scenario, sim.target_geometry)
    return CaptureResult(scenario=scenario, series=series, events=events, verdicts=verdicts,
                         snapshots=snapshots, commands=commands,
                         first_contact_time_s=first_contact,
                         wall_time_s=time.perf_counter() - wall0,
                         target_geometry=sim.target_geometry,
                         thread_nodes=sim.net.thread_nodes)
