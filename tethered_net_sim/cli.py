"""`tnet`: the project's command line (argument parsing only; the work is in the modules)."""
from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import signal
import sys
import threading
from pathlib import Path

from .errors import SimulationError
from .scenario import (CAPTURE_SCENARIOS, ScenarioError, available_scenarios, load_scenario,
                       parse_override)
from .sweep import grid_value_text, value_text
from .target_model import TargetModelError
from .workers import run_each

MAX_DOMAIN_ID = 232
"""The highest ROS_DOMAIN_ID ROS 2 allows (docs.ros.org, "The ROS_DOMAIN_ID")."""
SPREAD_DEFAULT = 1e-9
"""Relative change of the corner speed between an ensemble's launches."""
DEFAULT_SNAPSHOTS_S = (50.0, 80.0, 120.0)
"""When a capture's Fig 4.7-style snapshots are taken, unless --snapshots says."""

THESIS_CONFIGURATIONS = ("center", "single", "double")

# indices shown in the table, with their labels
TABLE_ROWS = [
    ("peak_area_ratio", "peak A/L^2 [-]"),
    ("time_of_peak_s", "time of peak [s]"),
    ("distance_at_peak_m", "distance at peak [m]"),
    ("distance_at_end_m", "distance at end [m]"),
    ("area_ratio_at_end", "A/L^2 at end [-]"),
    ("effective_period_s", "time with A/L^2 >= threshold [s]"),
    ("first_corner_near_plane_s", "corner mass within distance of plane [s]"),
    ("tether0_final_length_m", "L_t at end, tether 0 [m]"),
    ("tether0_max_spool_rate_m_s", "max spool rate, tether 0 [m/s]"),
    ("tether0_max_tension_n", "max tension, tether 0 [N]"),
    ("mass_ratio_cm_total", "M_CM / M_total [-]"),
    ("wall_time_s", "wall time [s]"),
    ("real_time_factor", "real-time factor [-]"),
]


_fmt = value_text          # one formatter for every table (sweep_plots' labels use it too)

# a verdict's `passed`, as the tables say it
YES_NO = {True: "yes", False: "no", None: "n/a"}


def _columns(head: list[str], rows: list[list[str]], indent: str = "",
             left_first: bool = False) -> list[str]:
    """A table's lines: every column as wide as its widest cell, right-aligned (the first
    left-aligned if asked)."""
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(head)]

    def line(cells: list[str]) -> str:
        return indent + "  ".join(c.ljust(w) if left_first and i == 0 else c.rjust(w)
                                  for i, (c, w) in enumerate(zip(cells, widths)))

    return [line(head), *(line(r) for r in rows)]


def _run_outcome(member: dict) -> str:
    """How one run of an ensemble or sweep ended, for the progress lines."""
    return (f"stopped: {member['stopped']}" if "stopped" in member
            else f"{member['wall_time_s']:.1f} s")


def format_table(results: list) -> str:
    names = [r.name for r in results]
    width = max(len(label) for _, label in TABLE_ROWS)
    col = max(10, *(len(n) for n in names))
    lines = [" " * width + "  " + "  ".join(n.rjust(col) for n in names)]
    for key, label in TABLE_ROWS:
        cells = [_fmt(r.indices.get(key)) for r in results]
        lines.append(label.ljust(width) + "  " + "  ".join(c.rjust(col) for c in cells))
    return "\n".join(lines)


class _Progress:
    """Progress on stderr: a rewritten line on a terminal, a line every 10 % otherwise."""

    def __init__(self, label: str, enabled: bool):
        self.label = label
        self.enabled = enabled
        self.tty = sys.stderr.isatty()
        self.last_decile = -1

    def __call__(self, t_s: float, total_s: float) -> None:
        if not self.enabled:
            return
        frac = t_s / total_s if total_s > 0 else 1.0
        if self.tty:
            sys.stderr.write(f"\r{self.label}: {t_s:7.2f} / {total_s:.2f} s ({100 * frac:3.0f} %)")
            if frac >= 1.0:
                sys.stderr.write("\n")
            sys.stderr.flush()
        else:
            decile = int(frac * 10 + 1e-9)
            if decile != self.last_decile:
                self.last_decile = decile
                print(f"{self.label}: {t_s:.2f} / {total_s:.2f} s", file=sys.stderr, flush=True)


def _check_jobs(args: argparse.Namespace, scenarios: int = 1) -> None:
    """--jobs needs something to share out: an ensemble's launches or several scenarios."""
    if args.jobs < 1:
        raise ScenarioError(f"must be at least 1, got {args.jobs}", "--jobs")
    if args.jobs != 1 and args.ensemble is None and scenarios < 2:
        raise ScenarioError("runs an ensemble's launches, or the scenarios of 'all', in "
                            "parallel: give --ensemble N or 'all' too", "--jobs")


def _each(jobs: int, work, items: list, names: list[str], quiet: bool) -> list:
    """``work(item)`` for every item, results in order (``workers.run_each``), saying on
    stderr as each one ends when they run in worker processes."""
    def said(k: int, done: int, _value: object) -> None:
        print(f"{names[k]}: done ({done}/{len(items)})", file=sys.stderr, flush=True)

    parallel = jobs > 1 and len(items) > 1
    return run_each(work, items, jobs, said if parallel and not quiet else None)


def _overrides(args: argparse.Namespace) -> dict:
    """--set KEY=VALUE pairs, plus --duration as simulation.duration_s; a key given twice is
    refused (the last would win without a word)."""
    overrides: dict = {}
    for text in args.set:
        key, value = parse_override(text)
        if key in overrides:
            raise ScenarioError(f"given twice (--set {text!r} after "
                                f"{key}={overrides[key]!r})", key)
        overrides[key] = value
    if args.duration is not None:
        if "simulation.duration_s" in overrides:
            raise ScenarioError("given both as --duration and as --set "
                                "simulation.duration_s", "--duration")
        overrides["simulation.duration_s"] = args.duration
    return overrides          # (a key inside another given one: refused by load_scenario)


def _output_dir(text: str, flag: str = "--out") -> Path:
    """The output folder, made now: one that cannot be made is found before the run, not
    after it, when its results would be lost."""
    path = Path(text)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ScenarioError(f"cannot make the output folder {text!r}: "
                            f"{err.strerror or err}", flag) from None
    if not os.access(path, os.W_OK | os.X_OK):
        raise ScenarioError(f"cannot write in the output folder {text!r}", flag)
    return path


def _check_plain_options(args: argparse.Namespace) -> None:
    """Options that would be ignored without a word are refused."""
    if args.ensemble is None and args.spread != SPREAD_DEFAULT:
        raise ScenarioError("spreads an ensemble's launches: give --ensemble N too", "--spread")
    snapshots = getattr(args, "snapshots", None)
    if snapshots is not None and (args.no_plots or args.ensemble is not None):
        raise ScenarioError("snapshots are drawn in snapshots.png, which "
                            + ("--no-plots" if args.no_plots else "an ensemble")
                            + " does not write", "--snapshots")


def _deploy_one(job: tuple) -> object:
    """One deployment and its outputs (a worker process may call this)."""
    from .deployment import run_deployment, write_series_csv

    scenario, out_dir, plots, progress_on = job
    with _target_errors():
        result = run_deployment(scenario, progress=_Progress(scenario.name,
                                                             enabled=progress_on))
    from .capture_io import clear_run_outputs

    run_dir = clear_run_outputs(out_dir / scenario.name)
    write_series_csv(result, run_dir / "series.csv")
    (run_dir / "indices.json").write_text(json.dumps(result.indices, indent=2) + "\n")
    if plots:
        from .plots import plot_deployment, plot_perimeter_tension

        plot_deployment({scenario.name: result.series}, run_dir / "deployment.png",
                        title=f"Deployment: {scenario.name}",
                        area_threshold=scenario.metrics.area_threshold)
        if any(k.startswith("perimeter_tension_") for k in result.series):
            plot_perimeter_tension({scenario.name: result.series},
                                   run_dir / "perimeter_tension.png")
    return result


def cmd_deploy(args: argparse.Namespace) -> int:
    overrides = _overrides(args)
    names = list(THESIS_CONFIGURATIONS) if args.scenario == "all" else [args.scenario]
    _check_jobs(args, len(names))
    _check_plain_options(args)
    set_control = [k for k in overrides if k.split(".")[0] == "control"]
    if set_control:
        raise ScenarioError("a deployment runs no control law (the winch is in its "
                            "winch.mode); 'tnet capture' runs it", set_control[0])
    scenarios = [load_scenario(name, overrides) for name in names]
    _warn_sampling(scenarios)
    for scenario in scenarios:
        if scenario.control is not None and not args.quiet:
            print(f"tnet: note: {scenario.name}: a deployment runs no control law; its "
                  f"control section ({scenario.control.law}) is not used, the winch is "
                  f"{scenario.winch.mode} ('tnet capture' runs the law)", file=sys.stderr)
    out_dir = _output_dir(args.out)
    if args.ensemble is not None:
        from .ensemble import run_deployment_ensemble

        with _target_errors():
            return _ensembles(args, scenarios, out_dir, run_deployment_ensemble,
                              "deployment")
    # with several workers their progress lines would interleave: only the serial run shows it
    progress_on = not args.quiet and args.jobs == 1
    results = _each(args.jobs, _deploy_one, [(scenario, out_dir, not args.no_plots,
                                              progress_on) for scenario in scenarios],
                    [sc.name for sc in scenarios], args.quiet)
    if len(results) > 1 and not args.no_plots:
        from .plots import plot_deployment, plot_perimeter_tension

        plot_deployment({r.name: r.series for r in results}, out_dir / "deployment_all.png",
                        title="Deployment: " + ", ".join(r.name for r in results),
                        area_threshold=scenarios[0].metrics.area_threshold)
        with_points = {r.name: r.series for r in results
                       if any(k.startswith("perimeter_tension_") for k in r.series)}
        if with_points:
            plot_perimeter_tension(with_points, out_dir / "perimeter_tension_all.png")
    if args.json:
        print(json.dumps({r.name: r.indices for r in results}, indent=2))
    else:
        print(format_table(results))
        print(f"\noutputs in {out_dir}/")
    return 0


def _parse_times(text: str) -> tuple[float, ...]:
    try:
        times = tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated times in s, got {text!r}")
    if any(not math.isfinite(t) or t < 0 for t in times):
        raise argparse.ArgumentTypeError(f"snapshot times must be finite and >= 0, got {text!r}")
    return times


def format_capture(report: dict) -> str:
    """The verdicts and key figures of a capture report (capture_io.capture_report)."""
    lines = [f"{report['scenario']}: {report['duration_s']:g} s simulated in "
             f"{report['wall_time_s']:.1f} s wall"]
    for name, verdict in report["verdicts"].items():
        mark = YES_NO[verdict["passed"]]
        lines.append(f"  {name:<14} {mark:<4} {verdict['evidence']}")
    lines.append("  key figures:")
    for key, value in report["figures"].items():
        lines.append(f"    {key:<28} {_fmt(value)}")
    return "\n".join(lines)


@contextlib.contextmanager
def _target_errors():
    """A target URDF that cannot be used is a bad scenario line (target.urdf)."""
    try:
        yield
    except TargetModelError as exc:
        raise ScenarioError(str(exc), "target.urdf") from None


def _warn_tether_stability(scenarios: list) -> None:
    from .capture import tether_stability_warning

    for scenario in scenarios:
        warning = tether_stability_warning(scenario)
        if warning is not None:
            print(f"tnet: warning: {warning}", file=sys.stderr)
    _warn_sampling(scenarios)


def _warn_sampling(scenarios: list) -> None:
    said = set()
    for scenario in scenarios:
        warning = scenario.simulation.sampling_warning()
        if warning is not None and warning not in said:
            said.add(warning)
            print(f"tnet: warning: {warning}", file=sys.stderr)


def _capture_one(job: tuple) -> tuple[dict, dict]:
    """One capture and its outputs -> (report, series); a worker process may call this."""
    from .capture import run_capture
    from .capture_io import capture_report, write_capture_outputs

    from .capture import CaptureInterrupted

    scenario, out_dir, snapshots, plots, progress_on, keep_partial = job
    try:
        with _target_errors():
            result = run_capture(scenario, snapshot_times_s=snapshots,
                                 progress=_Progress(scenario.name, enabled=progress_on),
                                 keep_partial=keep_partial)
    except CaptureInterrupted as stop:     # what ran is written, then the interrupt goes on
        part = stop.result
        write_capture_outputs(part, out_dir / scenario.name, plots=False)
        print(f"tnet: {scenario.name}: interrupted at t = {part.interrupted_at_s:.3f} s of "
              f"{scenario.simulation.duration_s:g} s; the run so far (series, commands, "
              f"verdicts on it) is in {out_dir / scenario.name}/, capture.json saying "
              "interrupted_at_s", file=sys.stderr)
        raise KeyboardInterrupt from None
    write_capture_outputs(result, out_dir / scenario.name, plots=plots)
    return capture_report(result), result.series


def cmd_capture(args: argparse.Namespace) -> int:
    overrides = _overrides(args)
    names = list(CAPTURE_SCENARIOS) if args.scenario == "all" else [args.scenario]
    _check_jobs(args, len(names))
    _check_plain_options(args)
    scenarios = [load_scenario(name, overrides) for name in names]
    for name, scenario in zip(names, scenarios):
        for section in ("target", "control"):
            if getattr(scenario, section) is None:
                raise ScenarioError(f"a capture scenario needs a {section} section ('tnet "
                                    "deploy' runs deployments)", section, source=name)
    _warn_tether_stability(scenarios)
    out_dir = _output_dir(args.out)
    if args.ensemble is not None:
        from .ensemble import run_capture_ensemble

        with _target_errors():
            return _ensembles(args, scenarios, out_dir, run_capture_ensemble, "capture")
    progress_on = not args.quiet and args.jobs == 1
    snapshots = DEFAULT_SNAPSHOTS_S if args.snapshots is None else args.snapshots
    if args.snapshots is not None:      # (the default's late ones are taken at the end)
        for scenario in scenarios:
            late = [t for t in snapshots if t > scenario.simulation.duration_s]
            if late:
                print(f"tnet: warning: {scenario.name}: --snapshots "
                      f"{', '.join(f'{t:g}' for t in late)} s past the run's end "
                      f"({scenario.simulation.duration_s:g} s): taken at the end",
                      file=sys.stderr)
    done = _each(args.jobs, _capture_one, [(scenario, out_dir, snapshots,
                                            not args.no_plots, progress_on, args.jobs == 1)
                                           for scenario in scenarios],
                 [sc.name for sc in scenarios], args.quiet)
    summary, series = {}, {}
    for scenario, (report, run_series) in zip(scenarios, done):
        summary[scenario.name] = report
        series[scenario.name] = run_series
        if not args.json:
            print(format_capture(report))
            print(f"  outputs in {out_dir / scenario.name}/")
    if len(series) > 1 and not args.no_plots:
        from .capture_plots import plot_capture_comparison

        plot_capture_comparison(series, out_dir / "capture_all.png")
    if args.json:
        print(json.dumps(summary, indent=2))
    elif len(summary) > 1:
        print(format_capture_comparison(list(summary.values())))
        if not args.no_plots:
            print(f"  overlaid: {out_dir / 'capture_all.png'}")
    return 0


def format_capture_comparison(reports: list[dict]) -> str:
    """The scenarios side by side (`tnet capture all`): each verdict and the sweep's key
    figures, one row per scenario, so the control laws compare at a glance."""
    verdicts = list(reports[0]["verdicts"])
    head = ["scenario", *verdicts, *CAPTURE_SWEEP_FIGURES]
    rows = [[r["scenario"], *(YES_NO[r["verdicts"][v]["passed"]] for v in verdicts),
             *(_fmt(r["figures"].get(f)) for f in CAPTURE_SWEEP_FIGURES)] for r in reports]
    return "\n".join(["side by side:", *_columns(head, rows, indent="  ", left_first=True)])


def _ensembles(args: argparse.Namespace, scenarios: list, out_dir: Path, runner,
               kind: str) -> int:
    """Run an ensemble of each scenario with ``runner`` (ensemble.run_*_ensemble), or over
    ``--jobs`` worker processes (sweep.run_sweep, the same members), print each summary and
    write it to <out>/<name>/ensemble.json."""
    summary = {}
    for scenario in scenarios:
        def progress_for(k: int, name: str = scenario.name):
            return _Progress(f"{name} [{k + 1}/{args.ensemble}]", enabled=not args.quiet)

        def on_done(done: int, total: int, point, member: dict, name: str = scenario.name):
            if not args.quiet:
                print(f"{name}: launch {member['launch_change']:+g} done ({done}/{total}): "
                      f"{_run_outcome(member)}", file=sys.stderr, flush=True)

        with _target_errors():
            if args.jobs > 1:
                from .sweep import SweepPoint, run_sweep

                (result,) = run_sweep([SweepPoint({}, scenario)], args.ensemble, args.spread,
                                      jobs=args.jobs, on_done=on_done, kind=kind)
            else:
                result = runner(scenario, args.ensemble, args.spread, progress_for=progress_for)
        report = result.summary()
        from .capture_io import clear_run_outputs

        run_dir = clear_run_outputs(out_dir / scenario.name)
        (run_dir / "ensemble.json").write_text(json.dumps(report, indent=2) + "\n")
        summary[scenario.name] = report
        if not args.json:
            print(format_ensemble(report))
            print(f"  members in {run_dir}/ensemble.json")
    if args.json:
        print(json.dumps(summary, indent=2))
    elif len(summary) > 1:
        print(format_ensemble_comparison(
            list(summary.values()),
            CAPTURE_SWEEP_FIGURES if kind == "capture" else DEPLOYMENT_SWEEP_FIGURES))
    return 0


def format_ensemble_comparison(reports: list[dict], figures: tuple[str, ...]) -> str:
    """The ensembles of `all` side by side, one row per scenario: each verdict's yes count
    and the figures' median (min to max), as `tnet sweep` tabulates its points, so the
    control laws compare by their spreads, not by one launch each."""
    verdicts = next((list(r["verdicts"]) for r in reports if r["verdicts"]), [])
    head = ["scenario", *(f"{v} yes" for v in verdicts), *figures]
    rows = [_spread_row([r["scenario"]], r, verdicts, figures) for r in reports]
    return "\n".join([f"side by side ({reports[0]['members']} launches each):",
                      *_columns(head, rows, indent="  ", left_first=True)])


def format_ensemble(report: dict) -> str:
    """Verdict counts (captures) and the spread of the key figures of an ensemble."""
    lines = [f"{report['scenario']}: {report['members']} launches, corner speed changed by "
             f"0, +-{report['spread']:g}, +-{2 * report['spread']:g}, ... (relative)"]
    if report["stopped"]:
        lines.append(f"  {len(report['stopped'])} of {report['members']} runs stopped (figures "
                     f"and verdicts are over the others): {report['stopped'][0]['reason']}")
    for name, counts in report["verdicts"].items():
        lines.append(f"  {name:<14} passed {counts['passed']}, failed {counts['failed']}"
                     + (f", undecided {counts['undecided']}" if counts["undecided"] else ""))
    width = max([28, *(len(key) for key in report["figures"])])
    lines.append(f"  {'key figures:':<{width + 2}} {'median':>10} {'min':>10} {'max':>10}")
    ran = report["members"] - len(report["stopped"])
    for key, stats in report["figures"].items():
        if stats is None:
            lines.append(f"    {key:<{width}} {'-':>10}")
            continue
        # a figure some runs do not have (an event that did not happen in them) says so
        over = f"  (in {stats['members']} of {ran})" if stats["members"] < ran else ""
        lines.append(f"    {key:<{width}} {_fmt(stats['median']):>10} {_fmt(stats['min']):>10} "
                     f"{_fmt(stats['max']):>10}{over}")
    return "\n".join(lines)


# energy_created_j: how far to trust the run's forces (docs/capture.md: convergence)
CAPTURE_SWEEP_FIGURES = ("first_contact_s", "chaser_dz_m", "tether_tension_peak_n",
                         "winch_torque_peak_n_m", "tether_length_end_m", "energy_created_j",
                         "energy_created_1s_j")
DEPLOYMENT_SWEEP_FIGURES = ("peak_area_ratio", "distance_at_end_m", "tether0_final_length_m")


def parse_vary(text: str) -> tuple[str, list]:
    """``KEY=V1,V2,...`` or ``KEY=[V1, V2, ...]`` (YAML: ``KEY=[[0,0,0],[0,0,90]]`` varies a
    list-valued key) -> (key, values)."""
    key, sep, raw = text.partition("=")
    raw = raw.strip()
    if not sep or not key.strip() or not raw:
        raise ScenarioError("expected KEY=V1,V2,..., e.g. contact.friction_coefficient=0.3,0.5",
                            source=f"--vary {text!r}")
    try:
        _, values = parse_override(f"{key}={raw if raw.startswith('[') else '[' + raw + ']'}")
    except ScenarioError as exc:
        raise ScenarioError(exc.reason, source=f"--vary {text!r}") from None
    if not isinstance(values, list):
        raise ScenarioError("expected a list of values", source=f"--vary {text!r}")
    return key.strip(), values


def _cell(stats: dict | None) -> str:
    """median (min to max) of a figure over a point's launches; one value if they agree."""
    if stats is None:
        return "-"
    low, high = _fmt(stats["min"]), _fmt(stats["max"])
    if low == high:
        return _fmt(stats["median"])
    return f"{_fmt(stats['median'])} ({low} to {high})"


def _verdict_cell(counts: dict) -> str:
    """yes / decided runs (as `tnet capture` says yes or no; for slip_off yes means it
    slipped off); runs where the verdict could not be judged are counted apart."""
    decided = counts["passed"] + counts["failed"]
    if not decided:
        return "n/a"
    return f"{counts['passed']}/{decided}" + (f" ({counts['undecided']} n/a)"
                                               if counts["undecided"] else "")


def _spread_row(lead: list[str], summary: dict, verdicts: list[str],
                figures: tuple[str, ...]) -> list[str]:
    """A table row for an ensemble summary (a sweep point, a scenario of `all`): the
    ``lead`` cells, each verdict's yes count and each figure's median (min to max), the
    stopped runs counted on the last cell."""
    row = list(lead)
    row += [_verdict_cell(summary["verdicts"][v]) if v in summary["verdicts"] else "-"
            for v in verdicts]
    row += [_cell(summary["figures"].get(f)) for f in figures]
    if summary["stopped"]:
        row[-1] += f"  [{len(summary['stopped'])} stopped]"
    return row


def format_sweep(report: dict, figures: tuple[str, ...]) -> str:
    """One row per grid point: its values, each verdict's yes count out of the launches that
    decided it (captures), and the figures' median (min to max)."""
    from .sweep import sweep_value_labels

    points = report["points"]
    keys = list(points[0]["values"])
    labels, legend = sweep_value_labels(points)
    verdicts = next((list(p["verdicts"]) for p in points if p["verdicts"]), [])
    head = [*keys, *(f"{v} yes" for v in verdicts), *figures]
    rows = [_spread_row([label[k] for k in keys], p, verdicts, figures)
            for p, label in zip(points, labels)]
    return "\n".join(_columns(head, rows) + legend)


def cmd_sweep(args: argparse.Namespace) -> int:
    from .sweep import grid_points, is_capture, run_sweep, sweep_report

    vary = [parse_vary(text) for text in args.vary]
    fixed = _overrides(args)
    _check_plain_options(args)
    out_root = _output_dir(args.out)
    points = grid_points(args.scenario, vary, fixed)
    capture = is_capture(points[0].scenario)
    if capture:
        _warn_tether_stability([p.scenario for p in points])
    else:
        _warn_sampling([p.scenario for p in points])
    figures = (tuple(f.strip() for f in args.figures.split(",") if f.strip()) if args.figures
               else CAPTURE_SWEEP_FIGURES if capture else DEPLOYMENT_SWEEP_FIGURES)
    members = 1 if args.ensemble is None else args.ensemble

    def on_done(done: int, total: int, point, member: dict) -> None:
        if args.quiet:
            return
        at = ", ".join(f"{k}={grid_value_text(v)}" for k, v in point.values.items())
        print(f"sweep {done}/{total}: {at}, launch {member['launch_change']:+g}: "
              f"{_run_outcome(member)}", file=sys.stderr, flush=True)

    with _target_errors():
        results = run_sweep(points, members, args.spread, jobs=args.jobs, on_done=on_done)
    report = {"scenario": points[0].scenario.name, "varied": [k for k, _ in vary],
              "fixed": fixed, "launches_per_point": members,
              "spread": args.spread, **sweep_report(points, results)}
    from .capture_io import clear_run_outputs

    run_dir = clear_run_outputs(_output_dir(str(out_root / points[0].scenario.name)))
    (run_dir / "sweep.json").write_text(json.dumps(report, indent=2) + "\n")
    unknown = [f for f in figures if all(f not in p["figures"] for p in report["points"])]
    if unknown:       # after the runs are saved: a typo here loses nothing
        known = ", ".join(next((list(p["figures"]) for p in report["points"]
                                if p["figures"]), [])) or "none"
        raise ScenarioError(f"unknown figure(s) {', '.join(unknown)} (the runs are saved in "
                            f"{run_dir}/sweep.json); this sweep has: {known}", "--figures")
    if not args.no_plots:
        from .sweep_plots import plot_sweep

        plot_sweep(report, figures, run_dir / "sweep.png")
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        print(f"{report['scenario']}: {len(points)} grid points x {members} launch"
              f"{'es' if members > 1 else ''}" + (f" (corner speed changed by 0, "
                                                  f"+-{args.spread:g}, ...)" if members > 1
                                                  else ""))
        print(format_sweep(report, figures))
        print(f"  every run's figures and verdicts in {run_dir}/sweep.json"
              + ("" if args.no_plots else f", the table as a plot in {run_dir}/sweep.png"))
    return 0


def cmd_graph(args: argparse.Namespace) -> int:
    from .graph import STOP_GRACE_S, GraphError, compare_runs, run_graph
    from .node_main import SHUTDOWN_TIMEOUT_S

    overrides = _overrides(args)
    # checked here, before any node starts, as the nodes would check them
    if args.domain_id is not None and not 0 <= args.domain_id <= MAX_DOMAIN_ID:
        raise ScenarioError(f"must be 0-{MAX_DOMAIN_ID} (ROS 2's domain ids; 0-101 on every "
                            f"platform), got {args.domain_id}", "--domain-id")
    if not (math.isfinite(args.real_time_factor) and 0.0 <= args.real_time_factor <= 1000.0):
        raise ScenarioError(f"must be 0-1000 (0: as fast as possible), got "
                            f"{args.real_time_factor}", "--real-time-factor")
    names = list(CAPTURE_SCENARIOS) if args.scenario == "all" else [args.scenario]
    scenarios = [load_scenario(name, overrides) for name in names]
    for scenario in scenarios:
        if scenario.target is None or scenario.control is None:
            raise ScenarioError("the ROS graph runs capture scenarios (a target and a control "
                                "section); use 'tnet deploy' for deployments", "control")
    if args.bag and not args.no_record:
        bags = ([Path(args.bag)] if len(scenarios) == 1 else
                [Path(args.bag) / f"{sc.name}.mcap" for sc in scenarios])
        taken = [str(b) for b in bags if b.exists()]
        if taken:
            raise ScenarioError(f"{', '.join(taken)} exists, and a recording is never written "
                                "over: give a new path", "--bag")
    out_dir = _output_dir(args.out)
    summary, status = {}, 0
    _warn_tether_stability(scenarios)
    for scenario in scenarios:
        run_dir = out_dir / scenario.name
        if not args.quiet:
            print(f"{scenario.name}: starting the graph (logs in {run_dir}/logs/)",
                  file=sys.stderr)
        bag = None
        if not args.no_record:
            from .recorder_node import default_bag_path

            if not args.bag:
                bag = default_bag_path(scenario.name)
            elif len(scenarios) == 1:
                bag = Path(args.bag)                             # a file
            else:
                bag = Path(args.bag) / f"{scenario.name}.mcap"   # a folder for 'all'
        try:
            run = run_graph(scenario, run_dir, domain_id=args.domain_id,
                            lockstep=not args.free_running,
                            real_time_factor=args.real_time_factor, plots=args.plots,
                            bag_path=bag)
        except GraphError as exc:
            print(f"tnet: error: {scenario.name}: {exc}", file=sys.stderr)
            return 1
        report = {**run.report, "graph_wall_time_s": run.wall_time_s,
                  "ros_domain_id": run.domain_id,
                  "bag": None if run.bag_path is None else str(run.bag_path),
                  "forced_stops": run.forced_stops, "cut_shutdowns": run.cut_shutdowns}
        for label, sig in run.forced_stops.items():
            print(f"tnet: warning: {scenario.name}: node {label} did not stop on SIGINT "
                  f"within {STOP_GRACE_S:g} s and was ended with {sig} (its log, with the "
                  f"stacks it wrote on SIGUSR1: {run_dir}/logs/{label}.log)", file=sys.stderr)
        for label in run.cut_shutdowns:
            print(f"tnet: note: {scenario.name}: node {label}'s shutdown hung in DDS and was "
                  f"cut off after {SHUTDOWN_TIMEOUT_S:g} s (outputs were already written)",
                  file=sys.stderr)
        if args.check_headless:
            from .capture import run_capture
            from .capture_io import write_capture_outputs

            headless = run_capture(scenario)
            write_capture_outputs(headless, run_dir / "headless", plots=False)
            diffs = compare_runs(run_dir, run_dir / "headless")
            report["headless_wall_time_s"] = headless.wall_time_s
            report["identical_to_headless"] = not diffs
            report["differences"] = diffs
            status = status or (1 if diffs else 0)
        summary[scenario.name] = report
        if not args.json:
            print(format_capture(report))
            print(f"  graph wall time {run.wall_time_s:.1f} s on ROS_DOMAIN_ID "
                  f"{run.domain_id}; outputs in {run_dir}/")
            if run.bag_path is not None:
                print(f"  recorded to {run.bag_path} ({run.bag_path.stat().st_size / 1e6:.1f} MB)")
            if args.check_headless:
                print("  headless run: " + ("identical (commands and final state)" if not
                                             report["differences"] else
                                             "DIFFERENT: " + "; ".join(report["differences"])))
    if args.json:
        print(json.dumps(summary, indent=2))
    return status


def _bag_error(err) -> int:
    print(f"tnet: error: {err}", file=sys.stderr)
    return 2


def cmd_report(args: argparse.Namespace) -> int:
    from .bag_reader import BagError
    from .bag_report import OutputError, bag_report, shown

    out = Path(args.out) if args.out else Path("out/report") / Path(args.bag).stem
    try:
        summary = bag_report(args.bag, out, plots=not args.no_plots)
    except (BagError, OutputError) as err:
        return _bag_error(err)
    except OSError as err:      # the folder could not be written: nothing was put in place
        return _bag_error(f"--out {shown(out)}: cannot write the report "
                          f"({err.strerror or err})")
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print((out / "summary.md").read_text())
        print(f"report in {shown(out)}/")
    return 0


def cmd_replay_check(args: argparse.Namespace) -> int:
    from .bag_reader import BagError, open_bag
    from .replay_check import (KEEPER_PARAMETERS, replay_check, replay_keeper_check,
                               station_keeping_recorded)
    from .ros_interface import TOPIC_KEEPER_STATUS

    params = {}
    for text in args.set:
        key, sep, value = text.partition("=")
        try:
            params[key.strip()] = float(value)
        except ValueError:
            sep = ""
        if not sep:
            return _bag_error(f"--set {text!r}: expected NAME=NUMBER (a parameter of the "
                              "controller node, e.g. kp_rad_s_per_n=-1.5)")
    keeper_params = {k: v for k, v in params.items() if k in KEEPER_PARAMETERS}
    law_params = {k: v for k, v in params.items() if k not in KEEPER_PARAMETERS}
    try:
        bag = open_bag(args.bag)
        in_scenario, keeps = station_keeping_recorded(args.bag)
        if keeper_params and not keeps:
            return _bag_error(f"--set {', '.join(keeper_params)}: "
                              + ("the recording has no station keeping to replay"
                                 if not in_scenario else
                                 f"the recording lacks {TOPIC_KEEPER_STATUS}, the "
                                 "station-keeping node's answers to replay against"))
        reports = [replay_check(args.bag, law_params)]
        if keeps:       # the station-keeping node too, where the run had one
            reports.append(replay_keeper_check(args.bag, keeper_params))
    except BagError as err:
        return _bag_error(err)
    lines = [bag.note] if bag.note else []      # a file cut short: what it holds is replayed
    lines += [report.text() for report in reports]
    if in_scenario and not keeps:
        lines.append(f"{bag.path}: station keeping NOT checked: the scenario has it, but "
                     f"{TOPIC_KEEPER_STATUS} was not recorded")
    print("\n".join(lines))
    return 0 if all(report.passed for report in reports) else 1


def cmd_play(args: argparse.Namespace) -> int:
    from .player_node import main as play

    bag = str(Path(args.bag).absolute())
    try:
        bag.encode("utf-8")
    except UnicodeEncodeError:
        return _bag_error(f"{os.fsencode(bag).decode('utf-8', 'backslashreplace')}: the file "
                          "name is not UTF-8, which a ROS parameter must be; rename the file")
    # as a YAML string: rcl reads a parameter's value as YAML, where '#' starts a comment
    ros_args = ["--ros-args", "-p", f"bag:={json.dumps(bag)}",
                "-p", f"rate:={float(args.rate)}", "-p", f"start_offset_s:={float(args.start)}",
                "-p", f"loop:={'true' if args.loop else 'false'}",
                "-p", f"clock:={'false' if args.no_clock else 'true'}"]
    if args.topics:
        ros_args += ["-p", "topics:=[" + ",".join(f"'{t}'" for t in args.topics) + "]"]
    return play(ros_args)


def cmd_bag_info(args: argparse.Namespace) -> int:
    from .bag_reader import BagError, open_bag

    try:
        bag = open_bag(args.bag)
    except BagError as err:
        return _bag_error(err)
    size = Path(args.bag).stat().st_size
    print(f"{bag.path}: profile {bag.profile!r}, {size / 1e6:.2f} MB, "
          f"{'complete' if bag.complete else 'NOT closed properly'}")
    if bag.note:
        print(f"  {bag.note}")
    meta = bag.metadata.get("tethered_net_sim", {})
    if meta:
        print(f"  scenario {meta.get('scenario')!r}, recorded by tethered_net_sim "
              f"{meta.get('version')}")
    for topic, kind in sorted(bag.topics.items()):
        print(f"  {topic:<36} {kind or '(no schema)':<40} {bag.counts.get(topic, 0):>7}"
              + (f"  UNREADABLE: {bag.unreadable[topic]}" if topic in bag.unreadable else ""))
    return 0


def _add_ensemble_arguments(p: argparse.ArgumentParser,
                            writes: str = "writes ensemble.json, no plots",
                            shared: str = "an ensemble's launches or the scenarios of 'all'"
                            ) -> None:
    p.add_argument("--ensemble", type=int, default=None, metavar="N",
                   help="run N launches that differ by a tiny change of the corner speed and "
                   "print the spread of the figures (and the verdict counts of a capture; "
                   f"docs/capture.md: convergence); {writes}")
    p.add_argument("--spread", type=float, default=SPREAD_DEFAULT, metavar="S",
                   help="relative change of the corner speed between ensemble members "
                   "(default 1e-9)")
    p.add_argument("--jobs", type=int, default=1, metavar="J",
                   help=f"worker processes for {shared} (default 1; the runs are "
                        "independent, so J cores take about 1/J of the time, with the same "
                        "results)")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="tnet", description="Tethered-net debris capture simulator (thesis reproduction).")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("deploy", help="run a deployment (thesis Chapter 3) and print its indices")
    p.add_argument("scenario",
                   help="scenario name (" + ", ".join(available_scenarios())
                   + "), 'all' for center+single+double overlaid, or a YAML path")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a parameter, e.g. --set simulation.duration_s=5")
    p.add_argument("--duration", type=float, default=None, metavar="S",
                   help="simulated time [s] (same as --set simulation.duration_s=S)")
    p.add_argument("--out", default="out/deploy", help="output folder (default out/deploy)")
    _add_ensemble_arguments(p)
    p.add_argument("--json", action="store_true", help="print the indices as JSON")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.set_defaults(func=cmd_deploy)

    p = sub.add_parser("capture", help="run a capture scenario (thesis Chapter 4) headless and "
                                       "print its verdicts")
    p.add_argument("scenario", help="capture scenario (" + ", ".join(CAPTURE_SCENARIOS)
                   + "), 'all', or a YAML path")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a parameter, e.g. --set control.pd.kp_rad_s_per_n=-1")
    p.add_argument("--duration", type=float, default=None, metavar="S",
                   help="simulated time [s] (same as --set simulation.duration_s=S)")
    p.add_argument("--snapshots", type=_parse_times, default=None,
                   metavar="T1,T2,..", help="times [s] of the Fig 4.7-style snapshots "
                   "(default 50,80,120; those past the end are taken at the end)")
    p.add_argument("--out", default="out/capture", help="output folder (default out/capture)")
    _add_ensemble_arguments(p)
    p.add_argument("--json", action="store_true", help="print verdicts and figures as JSON")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.set_defaults(func=cmd_capture)

    p = sub.add_parser("sweep", help="run a scenario over a grid of parameter values (each "
                                     "point optionally an ensemble) and tabulate verdicts "
                                     "and figures")
    p.add_argument("scenario", help="scenario name (capture or deployment) or a YAML path")
    p.add_argument("--vary", action="append", default=[], metavar="KEY=V1,V2,..",
                   help="a grid axis, e.g. --vary control.pd.kp_rad_s_per_n=-1,-2,-4 (YAML "
                        "values; a list-valued key as KEY=[[0,0,0],[0,0,90]]); repeat for "
                        "more axes")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a parameter at every point")
    p.add_argument("--duration", type=float, default=None, metavar="S",
                   help="simulated time [s] (same as --set simulation.duration_s=S)")
    p.add_argument("--figures", default=None, metavar="F1,F2,..",
                   help="figures to tabulate (default: " + ", ".join(CAPTURE_SWEEP_FIGURES)
                   + " for captures; " + ", ".join(DEPLOYMENT_SWEEP_FIGURES)
                   + " for deployments); sweep.json has them all")
    p.add_argument("--out", default="out/sweep", help="output folder (default out/sweep)")
    _add_ensemble_arguments(p, writes="at every grid point",
                            shared="the grid's runs (every point, every launch)")
    p.add_argument("--json", action="store_true", help="print the sweep as JSON")
    p.add_argument("--no-plots", action="store_true", help="skip sweep.png")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("graph", help="run a capture scenario through the ROS 2 node graph "
                                     "(physics and controller nodes as processes)")
    p.add_argument("scenario", help="capture scenario (" + ", ".join(CAPTURE_SCENARIOS)
                   + "), 'all', or a YAML path")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a parameter (every node reads the resolved scenario)")
    p.add_argument("--duration", type=float, default=None, metavar="S",
                   help="simulated time [s] (same as --set simulation.duration_s=S)")
    p.add_argument("--out", default="out/graph", help="output folder (default out/graph)")
    p.add_argument("--domain-id", type=int, default=None, metavar="N",
                   help="ROS_DOMAIN_ID to use (default: a free one, locked for the run)")
    p.add_argument("--free-running", action="store_true",
                   help="do not wait for the controllers at each tick (not deterministic)")
    p.add_argument("--real-time-factor", type=float, default=0.0, metavar="X",
                   help="pace sim time at X times wall time (default 0: as fast as possible)")
    p.add_argument("--check-headless", action="store_true",
                   help="also run headless and compare commands and final state (exit 1 if "
                        "they differ)")
    p.add_argument("--plots", action="store_true", help="write the capture PNGs")
    p.add_argument("--bag", default=None, metavar="PATH",
                   help="record to this MCAP file (a folder for 'all'; default "
                        "bags/<scenario>_<UTC stamp>.mcap)")
    p.add_argument("--no-record", action="store_true", help="do not start the recorder")
    p.add_argument("--json", action="store_true", help="print the reports as JSON")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.set_defaults(func=cmd_graph)

    p = sub.add_parser("report", help="turn a recording into verdicts, plots, CSVs and a "
                                      "markdown summary (no re-run)")
    p.add_argument("bag", help="MCAP recording")
    p.add_argument("--out", default=None,
                   help="output folder (default out/report/<bag stem>): new, empty, or an "
                        "earlier report, which the new one replaces whole")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.set_defaults(func=cmd_report)

    p = sub.add_parser("replay-check", help="replay a recording's measurements into its "
                                            "controller nodes and compare their answers")
    p.add_argument("bag", help="MCAP recording")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="change a parameter of a controller node, e.g. kp_rad_s_per_n=-1 "
                        "(the law's) or trigger_drop_m=0.5 (station keeping's)")
    p.set_defaults(func=cmd_replay_check)

    p = sub.add_parser("play", help="play a recording back onto its topics, with /clock")
    p.add_argument("bag", help="MCAP recording (any rosbag2 MCAP whose types are installed)")
    p.add_argument("--rate", type=float, default=1.0, help="speed factor (0: as fast as "
                                                           "possible; default 1)")
    p.add_argument("--start", type=float, default=0.0, metavar="S",
                   help="start this many seconds into the recording")
    p.add_argument("--topics", nargs="+", default=[], help="only these topics")
    p.add_argument("--loop", action="store_true", help="start again at the end")
    p.add_argument("--no-clock", action="store_true", help="do not publish /clock")
    p.set_defaults(func=cmd_play)

    p = sub.add_parser("bag-info", help="topics, types and message counts of a recording")
    p.add_argument("bag", help="MCAP recording")
    p.set_defaults(func=cmd_bag_info)
    return parser


class _Terminated(Exception):
    """SIGTERM, raised in the main thread so that cleanup (a graph's nodes) runs."""


def _on_sigterm(signum, frame):
    raise _Terminated()


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    in_main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _on_sigterm) if in_main else None
    try:
        return args.func(args)
    except ScenarioError as exc:
        print(f"tnet: error: {exc}", file=sys.stderr)
        return 2
    except SimulationError as exc:
        print(f"tnet: error: the run stopped: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("tnet: interrupted", file=sys.stderr)
        return 130
    except _Terminated:
        print("tnet: terminated", file=sys.stderr)
        return 143
    finally:
        if in_main:
            signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":
    sys.exit(main())
