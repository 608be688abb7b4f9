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

from controllers import FreeWinch, Measurement, WinchCommand, make_law, make_station_keeping

from .capture_criteria import (CaptureVerdicts, corner_sag_m, cut_short,
                               enclosure_rays_compiled, evaluate_capture, far_side_heights_m,
                               net_triangles, open_side_cosine, tether_part_columns)
from .metrics import mouth_area_ratio
from .scenario import Scenario, ScenarioError
from .simulation import TETHER_PARTS, Simulation, energy_created_j
from .target_model import TargetGeometry
from .tether_model import transverse_stability_limit_n

Progress = Callable[[float, float], None]
# the kinetic-energy parts (Simulation.energy_j) sampled on their own: what moves round the
# target and has to be brought to rest by the closure
NET_KINETIC_PARTS = ("corner_masses", "net", "tethers")


def measure(sim: Simulation) -> Measurement:
    """The sensor readings of section 4.2.1, from the simulation's state."""
    reading = sim.winch_reading()
    rigid = sim.rigid
    return Measurement(
        time_s=sim.time_ns / 1e9,   # as a ROS stamp gives it back, so both paths see one value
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
    final_state_digest: str = ""                    # Simulation.state_digest() at the end
    substep_counts: tuple[int, ...] = ()            # steps taken at 0, 1, 2, ... substeps
    interrupted_at_s: float | None = None           # sim time of a Ctrl-C: a partial run

    def figures(self) -> dict[str, float | None]:
        """Key figures a controls engineer compares with the thesis."""
        s = self.series
        t = s["time_s"]
        z0 = float(s["chaser_z_m"][0])
        lt = s["tether_length_max_m"]
        rate = s["tether_rate_m_s"]
        area = s["mouth_area_ratio"]
        closing = s["closing"] > 0.5
        k_close = int(np.argmax(closing)) if closing.any() else None   # closure phase starts
        k_torque = int(np.argmax(np.abs(s["winch_torque_n_m"])))
        return {
            "first_contact_s": self.first_contact_time_s,
            # how open the net meets the target (the thesis chose d_target for about 0.6,
            # section 4.1.3) and how open it still is when the winch starts closing it
            "mouth_area_ratio_first_contact": _value_from(t, area, self.first_contact_time_s),
            "mouth_area_ratio_closure_start": _value_from(
                t, area, float(t[k_close]) if k_close is not None else None),
            "chaser_dz_m": float(s["chaser_z_m"][-1] - z0),
            "tether_length_end_m": float(lt[-1]),
            "tether_length_min_m": float(lt.min()),
            "spool_rate_max_out_m_s": float(max(rate.max(), 0.0)),
            "spool_rate_max_in_m_s": float(max(-rate.min(), 0.0)),
            "winch_torque_peak_n_m": float(np.abs(s["winch_torque_n_m"]).max()),
            "winch_torque_peak_time_s": float(t[k_torque]),
            # what the thesis reads off its torque peak (section 4.3.2): the tethers' total
            # tension at the drum by Eq. 4.3, tau / (r_w + r_t), and the chaser's pull then
            "drum_tension_at_torque_peak_n": float(
                abs(s["winch_torque_n_m"][k_torque])
                / (self.scenario.winch.radius_m + self.scenario.tether.radius_m)),
            "chaser_az_at_torque_peak_m_s2": float(s["chaser_az_m_s2"][k_torque]),
            "tether_tension_peak_n": float(s["tether_max_tension_n"].max()),
            # how far the solver let the tether exceed its elastic length (docs/capture.md:
            # convergence): a few 1e-5 is the tether; percent is the numerics
            "tether_excess_stretch_max": float(s["tether_excess_stretch"].max()),
            "tether_excess_stretch_time_s": float(t[int(np.argmax(s["tether_excess_stretch"]))]),
            # above this tension the tether solve chatters at one iteration (docs/model.md)
            "tether_stability_limit_n": transverse_stability_limit_n(self.scenario),
            # what the steps cost: 1 to simulation.substeps under the tension rule
            "substeps_mean": (sum(n * c for n, c in enumerate(self.substep_counts))
                              / sum(self.substep_counts)) if sum(self.substep_counts) else None,
            # the energy balance (docs/capture.md: convergence): E(t) - E(0) = W(t) - D(t)
            # with the winch's work W and a dissipated D that can only grow; the sum of D's
            # falls between samples is energy the solver made, 0 in a sound run
            "winch_work_j": float(s["winch_work_j"][-1]),
            "energy_end_j": float(s["energy_total_j"][-1]),
            "energy_created_j": energy_created_j(s["energy_total_j"], s["winch_work_j"]),
            # the same from samples 1 s apart: without the strain energy's jitter
            "energy_created_1s_j": energy_created_j(
                s["energy_total_j"], s["winch_work_j"],
                every=self.scenario.simulation.samples_per_second),
            # closest approach of chaser and debris (sampled), and when they first touched
            # (a chaser drawn onto the target: the capture has failed, whatever the verdicts):
            # the step it happened (the event), not the first 0.05 s sample that shows it, as
            # a touch can begin and end between two samples
            "chaser_target_gap_min_m": _min_or_none(s.get("chaser_target_gap_m")),
            "chaser_target_contact_s": chaser_target_contact_s(t, s, self.events),
            # when a net ring was reeled up to the drum, which then stopped (None: never)
            "ring_at_drum_s": first_finite(s.get("ring_at_drum_s")),
            "mouth_area_ratio_end": float(area[-1]),
            # the tether round the mouth (all perimeter parts): what the reel-in has left to
            # close, when closing starts and at the end (the target's girth is its least)
            "mouth_tether_closure_start_m": _mouth_tether_m(s, k_close),
            "mouth_tether_end_m": _mouth_tether_m(s, len(t) - 1),
            # the motion the closure starts against (the target is near rest then)
            "net_kinetic_energy_closure_start_j": _net_kinetic_j(s, k_close),
            "target_speed_end_m_s": float(np.linalg.norm(
                [s["target_vx_m_s"][-1], s["target_vy_m_s"][-1], s["target_vz_m_s"][-1]])),
            "station_keeping_on_s": first_event_s(self.events, "station_keeping:on"),
            **self._stage_figures(),
        }

    def _stage_figures(self) -> dict[str, float | None]:
        """For a gain-scheduled law: when its stage (the last rule, in list order, that has
        fired) first became k (`gain_stage_<k>_s`, None if never), and how the run went on
        once the last rule had fired (the thesis' T_ref drop), to the end: L_t then, and the
        medians of the winch rate and of the chaser's vertical speed (section 4.3.2 reads
        both off Fig 4.6). Empty for the other laws."""
        control = self.scenario.control
        if control is None or control.law != "gain_scheduled":
            return {}
        n = len(control.law_config.schedule)
        out: dict[str, float | None] = {
            f"gain_stage_{k}_s": first_event_s(self.events, f"gain_stage:{k}") for k in range(n)}
        last = out.get(f"gain_stage_{n - 1}_s")
        s = self.series
        after = (np.flatnonzero(s["time_s"] >= last - 1e-9) if last is not None
                 else np.empty(0, dtype=int))
        some = after.size > 0
        out["final_stage_tether_length_start_m"] = (
            float(s["tether_length_max_m"][after[0]]) if some else None)
        out["final_stage_winch_rate_median_rad_s"] = (
            float(np.median(s["winch_rate_rad_s"][after])) if some else None)
        out["final_stage_chaser_vz_median_m_s"] = (
            float(np.median(s["chaser_vz_m_s"][after])) if some else None)
        return out


def tether_stability_warning(scenario: Scenario) -> str | None:
    """A warning when the control law asks for more tension than the tether solve carries
    without chattering (docs/model.md: stability limit), else None."""
    sim = scenario.simulation
    control = scenario.control
    limit_n = transverse_stability_limit_n(scenario)
    if (limit_n is None or control is None or control.law_config is None
            or sim.iterations > 1 or sim.tether_geometric_stiffness == "implicit"):
        return None
    config = control.law_config
    refs = [getattr(config, "t_ref_n", None)]
    refs += [getattr(stage, "t_ref_n", None) for stage in getattr(config, "schedule", ())]
    refs = [r for r in refs if r is not None]
    if not refs or max(refs) <= limit_n:
        return None
    return (f"{scenario.name}: the control law holds up to T_ref = {max(refs):g} N, above the "
            f"tether solve's stability limit m l / (3 h^2) = {limit_n:.1f} N (one section's "
            f"mass and length, the substep): the tether will chatter and stretch while it "
            f"does. Each doubling of simulation.substeps raises the limit 4 times (README: "
            f"Model, stability limit)")


def _min_or_none(values: np.ndarray | None) -> float | None:
    """The least finite value (None without any: no target, or a recording without it)."""
    if values is None:
        return None
    finite = values[np.isfinite(values)]
    return float(finite.min()) if finite.size else None


def first_event_s(events: list[tuple[float, str]], label: str) -> float | None:
    """When the run's first event ``label`` happened (None if it never did)."""
    return next((time_s for time_s, what in events if what == label), None)


def chaser_target_contact_s(t: np.ndarray, series: dict[str, np.ndarray],
                            events: list[tuple[float, str]]) -> float | None:
    """When the chaser first touched the target: the step event; else the step the series
    carries (`chaser_target_contact_s`, what a recording holds); else, for a series without
    that column, the first 0.05 s sample with a gap <= 0 (a touch between samples is missed)."""
    event = first_event_s(events, "chaser_hits_target")
    if event is not None:
        return event
    carried = first_finite(series.get("chaser_target_contact_s"))
    if carried is not None:
        return carried
    return _first_time(t, series.get("chaser_target_gap_m"), lambda g: g <= 0.0)


def _net_kinetic_j(series: dict[str, np.ndarray], k: int | None) -> float | None:
    """Kinetic energy of net, corner masses and tethers at sample k; None without the
    columns (a recording made before 2026-12-24)."""
    columns = [series.get(f"energy_{part}_j") for part in NET_KINETIC_PARTS]
    if k is None or any(c is None for c in columns):
        return None
    return float(sum(c[k] for c in columns))


def _mouth_tether_m(series: dict[str, np.ndarray], k: int | None) -> float | None:
    """Sum of the tethers' perimeter parts at sample k; None without them (a configuration
    without rings, a recording made before 2026-12-24)."""
    parts = tether_part_columns(series, "perimeter")
    if k is None or not parts or not all(np.isfinite(v[k]) for v in parts):
        return None
    return float(sum(v[k] for v in parts))


def first_finite(values: np.ndarray | None) -> float | None:
    """The first finite value of a series that is NaN until something happens, else None."""
    if values is None:
        return None
    finite = values[np.isfinite(values)]
    return float(finite[0]) if len(finite) else None


def _first_time(t: np.ndarray, values: np.ndarray | None, condition) -> float | None:
    """The first sample time at which ``condition(values)`` holds (None if never)."""
    if values is None:
        return None
    hits = np.flatnonzero(condition(values))
    return float(t[hits[0]]) if hits.size else None


def _value_from(t: np.ndarray, values: np.ndarray, time_s: float | None) -> float | None:
    """The first sample at or after ``time_s`` (None if there is no such time or sample)."""
    if time_s is None:
        return None
    k = int(np.searchsorted(t, time_s - 1e-9))
    return float(values[k]) if k < len(t) else None


class _Sampler:
    def __init__(self, sim: Simulation):
        self.sim = sim
        self.perimeter = sim.net.perimeter_nodes
        self.triangles = net_triangles(sim.net.nodes_per_side)
        m = sim.net.masses_kg[: sim.net.n_net_nodes]
        self.net_weights = m / m.sum()          # centre of mass of the net proper
        # the enclosure test costs ~10 ms: once a second of simulated time
        self.enclosure_every = sim.scenario.simulation.samples_per_second
        self.n_samples = 0
        self._cover_ahead: tuple[int, tuple[float, float]] | None = None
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
        centre = self.net_weights @ x[: len(self.net_weights)]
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
        # where the tether is: main, diagonal and perimeter part of each (they sum to L_t);
        # what the reel-in takes out of the perimeter is what closes the net
        for t, parts in enumerate(sim.tether_parts_m()):
            for name, value in zip(TETHER_PARTS, parts):
                self.add(f"tether{t}_{name}_m", value)
        self.add("tether_max_tension_n", sim.tether_max_tension_n().max())
        self.add("tether_excess_stretch", sim.tether_excess_stretch().max())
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
        # the same read on the tether itself, as the thesis words closure (NaN without one)
        tether = sim.perimeter_tether_points()
        self.add("tether_perimeter_far_side_min_m",
                 far_side_heights_m(tether, tgt, pos).min() if len(tether) else math.nan)
        # how much of the perimeter is beyond the plane: says how far a failed closure failed
        self.add("perimeter_far_side_fraction", float((heights > 0.0).mean()))
        # the mouth's crown: corners hanging beyond the edge middles (they swing on round the
        # target after the net's centre has stopped on it)
        self.add("mouth_corner_sag_m", corner_sag_m(heights, sim.net.nodes_per_side))
        cover, open_side = math.nan, math.nan
        if self.n_samples % self.enclosure_every == 0:
            ahead = self._cover_ahead
            cover, open_side = (ahead[1] if ahead is not None and ahead[0] == sim.step_count
                                else self._enclosure())
        self._cover_ahead = None
        self.n_samples += 1
        self.add("enclosure_fraction", cover)
        # where the net is open, seen from the target (capture_criteria.open_side_cosine): the
        # mean cosine of the missed directions with the direction to the chaser
        self.add("enclosure_open_toward_chaser", open_side)
        # how near the chaser is to the debris (negative: PyBullet has them in contact)
        self.add("chaser_target_gap_m", rigid.chaser_target_gap_m())
        # the step they first touched (NaN before): carries the event, which can fall between
        # two samples, into the series, the truth topic and so a recording's report
        touched_s = sim.chaser_target_contact_time_s
        self.add("chaser_target_contact_s", math.nan if touched_s is None else touched_s)
        # the step a net ring first reached the drum and stopped its reel-in (NaN before): the
        # net has been drawn in to the chaser (docs/model.md: the ring stop)
        at_drum_s = sim.ring_at_drum_time_s
        self.add("ring_at_drum_s", math.nan if at_drum_s is None else at_drum_s)
        self.add("contacts", sim.ct_out[6])
        self.add("contact_normal_force_n", sim.ct_out[7])
        for k, axis in enumerate("xyz"):
            self.add(f"net_center_{axis}_m", centre[k])
        for k, axis in enumerate("xyz"):
            self.add(f"target_{axis}_m", tgt[k])
            self.add(f"target_v{axis}_m_s", tvel[k])
        # the energy budget: what the system holds, and what the winch has put in
        energy = sim.energy_j()
        self.add("energy_total_j", energy["total"])
        # the motion of what the reel-in has to close: the net, its corner masses and the
        # tethers still swing on round the target when closing starts (docs/capture.md)
        for part in NET_KINETIC_PARTS:
            self.add(f"energy_{part}_j", energy[part])
        self.add("winch_work_j", sim.winch_work_j)

    def prepare(self) -> None:
        """Compute now what the next sample will need of the state alone (the enclosure test,
        ~10 ms, if it is due), for a caller with time to spare before it: the state does not
        change until the step, so the value is the one `sample` would compute."""
        if self.n_samples % self.enclosure_every == 0:
            self._cover_ahead = (self.sim.step_count, self._enclosure())

    def _enclosure(self) -> tuple[float, float]:
        """Enclosure fraction and open side (the values of the two columns)."""
        sim = self.sim
        centre = sim.rigid.target_position_m
        hit = enclosure_rays_compiled(sim.x[: sim.net.n_particles], self.triangles, centre)
        return float(hit.mean()), open_side_cosine(hit, sim.rigid.position_m - centre)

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


class CaptureRun:
    """One capture run, stepped by whoever owns the control loop.

    The headless runner and the ROS physics node both drive this, so the schedule
    (which steps are control ticks), the sampling, the event log and the verdicts are
    one piece of code: the graph can only differ from headless in what its messages
    carry. At each step: if a tick is due, read `measure()` and hand back what the
    laws answered (`apply_command`, `set_hold`), then `advance()`.
    """

    def __init__(self, scenario: Scenario, *, duration_s: float | None = None,
                 snapshot_times_s: tuple[float, ...] = ()):
        if scenario.target is None:
            raise ScenarioError("a capture scenario needs a target section", "target")
        if scenario.control is None:
            raise ScenarioError("a capture scenario needs a control section (law: free for "
                                "none)", "control")
        self.scenario = scenario
        self.duration_s = scenario.simulation.duration_s if duration_s is None else duration_s
        self._wall0 = time.perf_counter()
        self.sim = sim = Simulation(scenario, self.duration_s)
        dt = sim.dt_s
        control = scenario.control
        law_period_s = (control.law_config.period_s if control.law_config is not None
                        else FreeWinch().period_s)
        self.law_every = max(1, int(round(law_period_s / dt)))
        keeper = control.station_keeping
        self.keep_every = max(1, int(round(keeper.period_s / dt))) if keeper is not None else 0
        self.out_every = scenario.simulation.output_every_steps
        self.n_steps = int(round(self.duration_s / dt))
        self._snap_steps = sorted({min(self.n_steps, int(round(t / dt)))
                                   for t in snapshot_times_s})
        self._sampler = _Sampler(sim)
        self.events: list[tuple[float, str]] = []
        self.commands: list[tuple[float, WinchCommand, bool]] = []
        self.snapshots: list[Snapshot] = []
        self.command = WinchCommand(mode=scenario.winch.mode,
                                    rate_rad_s=scenario.winch.commanded_rate_rad_s
                                    if scenario.winch.mode == "velocity" else 0.0,
                                    phase="initial", closing=False)
        self.hold = False
        self._last_phase: str | None = None
        self._last_stage = None

    # -- schedule
    @property
    def step_index(self) -> int:
        return self.sim.step_count

    @property
    def law_due(self) -> bool:
        return self.sim.step_count % self.law_every == 0

    @property
    def keeper_due(self) -> bool:
        return bool(self.keep_every) and self.sim.step_count % self.keep_every == 0

    @property
    def output_due(self) -> bool:
        return self.sim.step_count % self.out_every == 0

    @property
    def finished(self) -> bool:
        return self.sim.step_count >= self.n_steps

    # -- what the laws see and answer
    def measure(self) -> Measurement:
        return measure(self.sim)

    def apply_command(self, command: WinchCommand, stage=None) -> None:
        """The law's answer for this step; ``stage`` is its gain stage, if it has one."""
        self.command = command
        apply_command(self.sim, command)
        t = self.sim.time_s
        if command.phase != self._last_phase:
            self.events.append((t, f"phase:{command.phase}"))
            self._last_phase = command.phase
        if stage != self._last_stage and stage is not None:
            self.events.append((t, f"gain_stage:{stage}"))
        self._last_stage = stage

    def set_hold(self, want: bool) -> None:
        """Station keeping on or off from this step."""
        if want != self.hold:
            self.sim.set_station_keeping(want)
            self.events.append((self.sim.time_s, "station_keeping:on" if want
                                else "station_keeping:off"))
            self.hold = want

    def record_tick(self) -> None:
        """Log the commands in force after this step's control tick."""
        self.commands.append((self.sim.time_s, self.command, self.hold))

    def record_outputs(self) -> bool:
        """Sample this step's outputs (and snapshot) if due; True if a sample was taken."""
        sim = self.sim
        k = sim.step_count
        sampled = k % self.out_every == 0
        if sampled:
            self._sampler.sample(self.command, self.hold)
        if self._snap_steps and k == self._snap_steps[0]:
            self.snapshots.append(snapshot(sim))
            self._snap_steps.pop(0)
        return sampled

    def prepare_outputs(self) -> None:
        """Do ahead of `record_outputs` the part of this step's sample that the laws' answers
        cannot change (for the ROS node, while it waits for them)."""
        if self.sim.step_count % self.out_every == 0:
            self._sampler.prepare()

    def last_sample(self) -> dict[str, float]:
        return {k: v[-1] for k, v in self._sampler.columns.items()}

    def step_physics(self) -> bool:
        """One physics step; False (and no step) once the run is over."""
        if self.sim.step_count >= self.n_steps:
            return False
        self.sim.step()
        return True

    def advance(self) -> bool:
        """Sample this step's outputs, then step the physics; False once the run is over."""
        self.record_outputs()
        return self.step_physics()

    def result(self) -> CaptureResult:
        """The verdicts and series; call once, after the last `advance()`."""
        sim = self.sim
        series = self._sampler.arrays()
        events = list(self.events)
        first_contact = sim.first_contact_time_s
        if first_contact is not None:
            events.append((first_contact, "first_contact"))
        if sim.chaser_target_contact_time_s is not None:
            events.append((sim.chaser_target_contact_time_s, "chaser_hits_target"))
        if sim.ring_at_drum_time_s is not None:
            events.append((sim.ring_at_drum_time_s, "ring_at_drum"))
        events.sort(key=lambda e: e[0])
        verdicts = evaluate_capture(series, first_contact, self.scenario, sim.target_geometry)
        return CaptureResult(scenario=self.scenario, series=series, events=events,
                             verdicts=verdicts, snapshots=self.snapshots,
                             commands=self.commands, first_contact_time_s=first_contact,
                             wall_time_s=time.perf_counter() - self._wall0,
                             target_geometry=sim.target_geometry,
                             thread_nodes=sim.net.thread_nodes,
                             final_state_digest=sim.state_digest(),
                             substep_counts=tuple(int(c) for c in sim.substep_counts))

    def partial_result(self) -> CaptureResult:
        """The result of a run stopped before its end (a signal): `result()` with
        ``interrupted_at_s`` set and what its samples cannot decide marked not known."""
        result = self.result()
        result.interrupted_at_s = self.sim.time_s
        result.verdicts = cut_short(result.verdicts, float(result.series["time_s"][-1]),
                                    self.duration_s)
        return result

    def close(self) -> None:
        self.sim.close()

    def __enter__(self) -> "CaptureRun":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class CaptureInterrupted(KeyboardInterrupt):
    """Ctrl-C during `run_capture(..., keep_partial=True)`: ``result`` is the run so far,
    its verdicts and figures read off the samples up to ``result.interrupted_at_s``."""

    def __init__(self, result: CaptureResult):
        super().__init__(f"interrupted at t = {result.interrupted_at_s:.3f} s")
        self.result = result


def run_capture(scenario: Scenario, *, duration_s: float | None = None,
                snapshot_times_s: tuple[float, ...] = (), progress: Progress | None = None,
                keep_partial: bool = False) -> CaptureResult:
    """Run a capture scenario headless with its control law; deterministic. With
    ``keep_partial`` a Ctrl-C raises `CaptureInterrupted` with the run so far, so that a
    long run stopped early is not lost."""
    with CaptureRun(scenario, duration_s=duration_s, snapshot_times_s=snapshot_times_s) as run:
        law = make_law(scenario.control, run.sim.winch_radius_m)
        keeper = make_station_keeping(scenario.control)
        progress_every = max(1, run.n_steps // 100)
        try:
            while True:
                law_due, keeper_due = run.law_due, run.keeper_due
                if law_due or keeper_due:
                    m = run.measure()
                    if law_due:
                        command = law.update(m)
                        run.apply_command(command, law.state().get("stage"))
                    if keeper_due:
                        run.set_hold(keeper.update(m))
                    run.record_tick()
                if not run.advance():
                    break
                if progress is not None and run.step_index % progress_every == 0:
                    progress(run.sim.time_s, run.duration_s)
        except KeyboardInterrupt:
            if not keep_partial:
                raise
            raise CaptureInterrupted(run.partial_result()) from None
        return run.result()


def warm_kernels(scenario: Scenario, steps: int = 2) -> None:
    """Load the compiled kernels (numba's on-disk cache, ~0.35 s) by stepping a throwaway
    run of ``scenario``, so that the first real step does not pay it. The physics node calls
    it while DDS discovery, which needs no Python, runs in the background."""
    with CaptureRun(scenario, duration_s=steps * scenario.simulation.time_step_s) as run:
        while run.advance():
            pass
