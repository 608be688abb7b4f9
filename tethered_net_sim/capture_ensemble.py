"""An ensemble of capture runs whose launches differ by a tiny change of the corner speed.

The capture is sensitive to its launch: a relative change of 1e-9 in the corner masses' speed
moves the chaser's drift, the tension and torque peaks and the containment verdict as much as
the solver settings do (README: convergence of the capture runs). One run is then one sample,
and what a run can be compared on is the spread of its figures and how often each verdict
passes. Member k launches at v (1 + d_k), with d = 0, +s, -s, +2s, -2s, ... for a spread s:
deterministic, and member 0 is the scenario itself, bit for bit.
"""
from __future__ import annotations

import dataclasses
import statistics
from collections.abc import Callable
from dataclasses import dataclass

from .capture import Progress, run_capture
from .scenario import Scenario, ScenarioError

#: largest relative change a member's launch may get: beyond it the members are different
#: launches, not samples of one
MAX_SPREAD = 1e-3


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


@dataclass
class EnsembleResult:
    scenario_name: str
    spread: float
    members: list[dict]        # per member: launch change, figures, verdicts, digest, wall time

    def summary(self) -> dict:
        """Median, min and max of each figure over the members, and each verdict's counts."""
        figures = {}
        for key in self.members[0]["figures"]:
            values = [m["figures"][key] for m in self.members if m["figures"][key] is not None]
            figures[key] = ({"median": statistics.median(values), "min": min(values),
                             "max": max(values), "members": len(values)} if values else None)
        verdicts = {}
        for key in self.members[0]["verdicts"]:
            passed = [m["verdicts"][key]["passed"] for m in self.members]
            verdicts[key] = {"passed": passed.count(True), "failed": passed.count(False),
                             "undecided": passed.count(None)}
        return {"scenario": self.scenario_name, "members": len(self.members),
                "spread": self.spread, "figures": figures, "verdicts": verdicts,
                "runs": self.members}


def run_ensemble(scenario: Scenario, members: int, spread: float = 1e-9, *,
                 progress_for: Callable[[int], Progress | None] | None = None
                 ) -> EnsembleResult:
    """Run ``members`` launches of ``scenario`` (see the module docstring); deterministic.
    ``progress_for(k)`` gives member k's progress callback."""
    if not isinstance(members, int) or isinstance(members, bool) or members < 1:
        raise ScenarioError(f"an ensemble needs at least 1 member, got {members!r}",
                            "--ensemble")
    if not 0.0 < spread <= MAX_SPREAD:
        raise ScenarioError(f"the launch spread must be in (0, {MAX_SPREAD:g}] (a relative "
                            f"change of the corner speed), got {spread!r}", "--spread")
    ic = scenario.initial_conditions
    out = []
    for k, offset in enumerate(launch_offsets(members, spread)):
        member = scenario if offset == 0.0 else dataclasses.replace(
            scenario, initial_conditions=dataclasses.replace(
                ic, corner_mass_speed_m_s=ic.corner_mass_speed_m_s * (1.0 + offset)))
        result = run_capture(member, progress=progress_for(k) if progress_for else None)
        out.append({"launch_change": offset,
                    "corner_mass_speed_m_s": member.initial_conditions.corner_mass_speed_m_s,
                    "figures": result.figures(),
                    "verdicts": result.verdicts.to_dict(),
                    "final_state_digest": result.final_state_digest,
                    "wall_time_s": result.wall_time_s})
    return EnsembleResult(scenario.name, spread, out)
