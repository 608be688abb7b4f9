"""Ensembles of runs whose launches differ by a tiny change of the corner speed.

Deployments and captures are sensitive to their launch: a relative change of 1e-9 in the
corner masses' speed moves a deployment's peak mouth area by 0.01-0.03 as shipped and by up
to 0.2 in a partial layout, sets off or spares a blow-up, and moves a capture's chaser drift,
tension and torque peaks and containment verdict as much as the solver settings do (README:
deployment ensembles, and convergence of the capture runs). One run is then one sample, and
what runs can be compared on is the spread of their figures and how often each verdict
passes. Member k launches at v (1 + d_k), with d = 0, +s, -s, +2s, -2s, ... for a spread s:
deterministic, and member 0 is the scenario itself, bit for bit.
"""
from __future__ import annotations

import dataclasses
import math
import statistics
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import TYPE_CHECKING

from .errors import SimulationError
from .scenario import Scenario, ScenarioError

if TYPE_CHECKING:
    from .capture import Progress

#: largest relative change a member's launch may get: beyond it the members are different
#: launches, not samples of one
MAX_SPREAD = 1e-3
MAX_MEMBERS = 2000           # launches of one ensemble (a sweep's runs in all: sweep.MAX_RUNS)

#: the deployment indices an ensemble summarises (with every tether's length, tension and
#: spool-rate index); the others are parameters, the same in every member
DEPLOYMENT_FIGURES = ("peak_area_ratio", "time_of_peak_s", "distance_at_peak_m",
                      "distance_at_end_m", "area_ratio_at_end", "effective_period_s",
                      "longest_period_above_threshold_s", "first_corner_near_plane_s")

def launch_offsets(members: int, spread: float) -> list[float]:
    """Relative launch-speed changes of the members: 0, +s, -s, +2s, -2s, ..."""
    offsets = [0.0]
    k = 1
    while len(offsets) < members:
        offsets.append(k * spread)
        if len(offsets) < members:
            offsets.append(-k * spread)
        k += 1
    return offsets


def member_scenarios(scenario: Scenario, members: int, spread: float
                     ) -> Iterator[tuple[float, Scenario]]:
    """(launch change, scenario) of each member; member 0 is ``scenario`` itself."""
    if not isinstance(members, int) or isinstance(members, bool) or members < 1:
        raise ScenarioError(f"an ensemble needs at least 1 member, got {members!r}",
                            "--ensemble")
    if not (isinstance(spread, (int, float)) and 0.0 < spread <= MAX_SPREAD):
        raise ScenarioError(f"the launch spread must be in (0, {MAX_SPREAD:g}] (a relative "
                            f"change of the corner speed), got {spread!r}", "--spread")
    if members > MAX_MEMBERS:
        raise ScenarioError(f"{members} launches is more than {MAX_MEMBERS}", "--ensemble")
    widest = max(abs(o) for o in launch_offsets(members, spread))
    if widest > MAX_SPREAD:
        raise ScenarioError(f"{members} launches {spread:g} apart change the corner speed by "
                            f"up to {widest:g}, more than {MAX_SPREAD:g}: give a smaller "
                            "--spread or fewer launches", "--spread")
    ic = scenario.initial_conditions
    for offset in launch_offsets(members, spread):
        yield offset, (scenario if offset == 0.0 else dataclasses.replace(
            scenario, initial_conditions=dataclasses.replace(
                ic, corner_mass_speed_m_s=ic.corner_mass_speed_m_s * (1.0 + offset))))


@dataclass
class EnsembleResult:
    scenario_name: str
    spread: float
    members: list[dict]   # per member: launch change, figures, verdicts, digest, wall time;
    #                       a member whose run stopped has "stopped" (the reason) instead

    def summary(self) -> dict:
        """Median, min and max of each figure over the members that ran to the end (those
        where it is defined), each verdict's counts over them, and the members that stopped."""
        ran = [m for m in self.members if "stopped" not in m]
        figures = {}
        for key in (ran[0]["figures"] if ran else ()):
            values = [m["figures"].get(key) for m in ran]
            values = [v for v in values if v is not None and not math.isnan(v)]
            figures[key] = ({"median": statistics.median(values), "min": min(values),
                             "max": max(values), "members": len(values)} if values else None)
        verdicts = {}
        for key in (ran[0]["verdicts"] if ran else ()):
            passed = [m["verdicts"][key]["passed"] for m in ran]
            verdicts[key] = {"passed": passed.count(True), "failed": passed.count(False),
                             "undecided": passed.count(None)}
        stopped = [{"launch_change": m["launch_change"], "reason": m["stopped"]}
                   for m in self.members if "stopped" in m]
        return {"scenario": self.scenario_name, "members": len(self.members),
                "spread": self.spread, "figures": figures, "verdicts": verdicts,
                "stopped": stopped, "runs": self.members}


def _launch(offset: float, scenario: Scenario) -> dict:
    return {"launch_change": offset,
            "corner_mass_speed_m_s": scenario.initial_conditions.corner_mass_speed_m_s}


def member_record(offset: float, scenario: Scenario, figures: dict, verdicts: dict,
                  digest: str, wall_time_s: float) -> dict:
    """A member that ran to the end: its launch, figures, verdicts, digest and wall time."""
    return {**_launch(offset, scenario), "figures": figures, "verdicts": verdicts,
            "final_state_digest": digest, "wall_time_s": wall_time_s}


def stopped_record(offset: float, scenario: Scenario, exc: SimulationError | str) -> dict:
    """A member whose run stopped: one sample of the launch all the same, so it is kept."""
    return {**_launch(offset, scenario), "stopped": str(exc)}


def deployment_figures(indices: dict) -> dict:
    """The indices of a deployment that vary between launches (DEPLOYMENT_FIGURES and the
    per-tether ones), as floats or None."""
    keys = [k for k in indices if k in DEPLOYMENT_FIGURES
            or (k.startswith("tether") and k[6:7].isdigit())]
    return {k: (None if indices[k] is None else float(indices[k])) for k in keys}


def _run_members(scenario: Scenario, members: int, spread: float,
                 progress_for: Callable[[int], Progress | None] | None,
                 run_one: Callable[[Scenario, Progress | None], tuple]) -> EnsembleResult:
    """Each member through ``run_one(member, progress)`` -> (figures, verdicts, digest, wall
    time); a member whose run stops is kept as stopped."""
    out = []
    for k, (offset, member) in enumerate(member_scenarios(scenario, members, spread)):
        try:
            ran = run_one(member, progress_for(k) if progress_for else None)
        except SimulationError as exc:
            out.append(stopped_record(offset, member, exc))
            continue
        out.append(member_record(offset, member, *ran))
    return EnsembleResult(scenario.name, spread, out)


def run_capture_ensemble(scenario: Scenario, members: int, spread: float = 1e-9, *,
                         progress_for: Callable[[int], Progress | None] | None = None
                         ) -> EnsembleResult:
    """Run ``members`` launches of a capture scenario (see the module docstring);
    deterministic. ``progress_for(k)`` gives member k's progress callback."""
    from .capture import run_capture

    def run_one(member: Scenario, progress: Progress | None) -> tuple:
        result = run_capture(member, progress=progress)
        return (result.figures(), result.verdicts.to_dict(), result.final_state_digest,
                result.wall_time_s)

    return _run_members(scenario, members, spread, progress_for, run_one)


def run_deployment_ensemble(scenario: Scenario, members: int, spread: float = 1e-9, *,
                            progress_for: Callable[[int], Progress | None] | None = None
                            ) -> EnsembleResult:
    """Run ``members`` launches of a deployment (see the module docstring); deterministic.
    A deployment has no verdicts: its members carry the varying indices as figures."""
    from .deployment import run_deployment

    def run_one(member: Scenario, progress: Progress | None) -> tuple:
        result = run_deployment(member, progress=progress)
        return (deployment_figures(result.indices), {}, result.final_state_digest,
                result.wall_time_s)

    return _run_members(scenario, members, spread, progress_for, run_one)
