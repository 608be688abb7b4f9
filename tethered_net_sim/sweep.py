"""Parameter sweeps: a grid of scenario overrides, each point an ensemble, run on every core.

A controls engineer compares gains or contact assumptions on a grid of settings (the
sensitivity tables of docs/capture.md are such grids). Because a capture is chaotic in its
launch (`ensemble`), each point of the grid can be an ensemble of launches 1e-9 apart, and the
points are compared on their verdict counts and the spread of their figures, not on one run
each.

Every point's scenario is loaded, and so validated, before anything runs: a bad key or value
stops the sweep at once with the scenario loader's error, naming the key. The runs are
independent and deterministic, so running them in worker processes changes nothing but the
wall time: member k of a point gives the same final state as `run_capture` (or
`run_deployment`) of the same scenario in this process, bit for bit.
"""
from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

from .ensemble import (EnsembleResult, deployment_figures, member_record, member_scenarios,
                       stopped_record)
from .errors import SimulationError
from .scenario import Scenario, ScenarioError, load_scenario, nested_override
from .workers import run_each

#: most grid points x members a sweep may run (a typo in a range should not start 10,000 runs)
MAX_RUNS = 2000
#: a grid value whose text is longer than this (a list of segments) shows as [k] in tables
SWEEP_VALUE_WIDTH = 24


@dataclass(frozen=True)
class SweepPoint:
    values: dict[str, object]         # the varied keys' values at this point
    scenario: Scenario                # base scenario with the fixed and the varied overrides


def is_capture(scenario: Scenario) -> bool:
    """A capture scenario has a control section or a target; a deployment has neither."""
    return scenario.control is not None or scenario.target is not None


def grid_points(name: str, vary: Sequence[tuple[str, Sequence[object]]],
                fixed: Mapping[str, object] | None = None) -> list[SweepPoint]:
    """The cartesian product of the varied values (the first key varies slowest), each
    loaded as a scenario with ``fixed`` and its own values; raises `ScenarioError`."""
    fixed = dict(fixed or {})
    if not vary:
        raise ScenarioError("a sweep needs at least one --vary KEY=V1,V2,...", "--vary")
    keys = [key for key, _ in vary]
    for key in keys:
        if keys.count(key) > 1:
            raise ScenarioError(f"{key} is varied twice", "--vary")
        if key in fixed:
            raise ScenarioError(f"{key} is both set and varied", "--vary")
    for key, values in vary:
        if len(values) == 0:
            raise ScenarioError(f"{key}: no values to vary over", "--vary")
    nested = nested_override([*keys, *fixed])
    if nested is not None:          # named before a point is loaded, as varied or set
        raise ScenarioError(f"{nested[1]} is inside {nested[0]}, which is also given",
                            "--vary")
    n_points = math.prod(len(values) for _, values in vary)
    if n_points > MAX_RUNS:          # before loading them (a typo could take minutes)
        raise ScenarioError(f"{n_points} grid points is more than the {MAX_RUNS} runs a "
                            "sweep may take", "--vary")
    load_scenario(name, fixed)      # the scenario itself and the fixed overrides, named as such
    points = []
    for combo in itertools.product(*(values for _, values in vary)):
        values = dict(zip(keys, combo))
        try:
            scenario = load_scenario(name, {**fixed, **values})
        except ScenarioError as exc:
            at = ", ".join(f"{k}={v!r}" for k, v in values.items())
            raise ScenarioError(f"at the grid point {at}: {exc}", "--vary") from None
        points.append(SweepPoint(values, scenario))
    # each target once, now: a URDF that does not load would otherwise end the sweep at its
    # point, with the runs before it lost
    from .target_model import TargetModelError, load_target_geometry

    seen = set()
    for point in points:
        target = point.scenario.target
        if target is None or target.urdf_path() in seen:
            continue
        seen.add(target.urdf_path())
        try:
            load_target_geometry(target.urdf_path())
        except (TargetModelError, OSError) as exc:
            at = ", ".join(f"{k}={v!r}" for k, v in point.values.items())
            raise ScenarioError(f"at the grid point {at}: {exc}", "target.urdf") from None
    return points


def _run_one(scenario: Scenario, kind: str | None = None) -> tuple:
    """One run -> (figures, verdicts, digest, wall time); a worker process calls this.
    ``kind``: "capture" or "deployment" (None: from the scenario, `is_capture`)."""
    if kind == "capture" or (kind is None and is_capture(scenario)):
        from .capture import run_capture

        result = run_capture(scenario)
        return (result.figures(), result.verdicts.to_dict(), result.final_state_digest,
                result.wall_time_s)
    from .deployment import run_deployment

    result = run_deployment(scenario)
    return (deployment_figures(result.indices), {}, result.final_state_digest,
            result.wall_time_s)


def _run_or_stop(job: tuple[int, Scenario, str | None]) -> tuple[int, str, object]:
    """(index, "ran", figures...) or (index, "stopped", reason): a run that stops is one
    sample of the launch all the same, so it is kept (the reason as text: it is pickled)."""
    k, scenario, kind = job
    try:
        return k, "ran", _run_one(scenario, kind)
    except SimulationError as exc:
        return k, "stopped", str(exc)


def run_sweep(points: Sequence[SweepPoint], members: int = 1, spread: float = 1e-9, *,
              jobs: int = 1, on_done: Callable[[int, int, SweepPoint, dict], None] | None = None,
              kind: str | None = None) -> list[EnsembleResult]:
    """Each point as an ensemble of ``members`` launches (member 0: the point itself), the
    runs spread over ``jobs`` worker processes (1: in this process). ``on_done(done, total,
    point, member)`` is called as each run ends, in the order they end. ``kind``: run every
    point as a "capture" or a "deployment" (None: each as its scenario says)."""
    runs = [(i, offset, member) for i, p in enumerate(points)
            for offset, member in member_scenarios(p.scenario, members, spread)]
    if len(runs) > MAX_RUNS:
        raise ScenarioError(f"{len(runs)} runs ({len(points)} grid points x {members} "
                            f"launches) is more than {MAX_RUNS}", "--vary")
    if not isinstance(jobs, int) or isinstance(jobs, bool) or jobs < 1:
        raise ScenarioError(f"jobs must be a whole number of at least 1, got {jobs!r}", "--jobs")
    out: list[dict | None] = [None] * len(runs)

    def record(k: int, status: str, value: object) -> None:
        i, offset, member = runs[k]
        out[k] = (member_record(offset, member, *value) if status == "ran"
                  else stopped_record(offset, member, value))
        if on_done is not None:
            on_done(sum(m is not None for m in out), len(runs), points[i], out[k])

    run_each(_run_or_stop, [(k, member, kind) for k, (_, _, member) in enumerate(runs)], jobs,
             lambda _k, _done, ended: record(*ended))
    results = []
    for i, p in enumerate(points):
        mine = [out[k] for k, run in enumerate(runs) if run[0] == i]
        results.append(EnsembleResult(p.scenario.name, spread, mine))
    return results


def sweep_report(points: Sequence[SweepPoint], results: Sequence[EnsembleResult]) -> dict:
    """What `tnet sweep` prints as JSON and writes to sweep.json."""
    return {"points": [{"values": p.values, **r.summary()} for p, r in zip(points, results)]}


def value_text(value: object) -> str:
    """A value as `tnet`'s tables show it: floats to 3 decimals (nan as "nan"), None as "-"."""
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.3f}"
    return str(value)


def grid_value_text(value: object) -> str:
    """A grid axis' value as the user gave it: no rounding, so 1e-4 and 3e-4 stay apart (the
    figures' 3 decimals would show both as 0.000)."""
    return "-" if value is None else str(value)


def sweep_value_labels(points: list[dict]) -> tuple[list[dict], list[str]]:
    """Each point's values as table text, and a legend for the long ones: a value whose text
    is longer than SWEEP_VALUE_WIDTH shows as [k], k its place among that axis' values."""
    keys = list(points[0]["values"])
    seen: dict[str, list[str]] = {k: [] for k in keys}
    labels = []
    for p in points:
        row = {}
        for k in keys:
            text = grid_value_text(p["values"][k])
            if len(text) > SWEEP_VALUE_WIDTH:
                if text not in seen[k]:
                    seen[k].append(text)
                text = f"[{seen[k].index(text) + 1}]"
            row[k] = text
        labels.append(row)
    legend = [f"  {k} [{i + 1}] = {text}" for k in keys for i, text in enumerate(seen[k])]
    return labels, legend
