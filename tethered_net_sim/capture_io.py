"""Files a capture run leaves behind: series CSV, verdicts/figures/events JSON, PNG plots."""
from __future__ import annotations

import csv
import json
from pathlib import Path

from .capture import CaptureResult


def write_series_csv(series: dict, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    keys = list(series)
    with path.open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(keys)
        for row in zip(*(series[k] for k in keys)):
            writer.writerow([f"{v:.9g}" for v in row])
    return path


COMMAND_COLUMNS = ("time_s", "mode", "rate_rad_s", "phase", "closing", "station_keeping")


def write_commands_csv(commands, path: Path) -> Path:
    """Every control tick's commands, exactly (floats as repr): what two runs compare."""
    with path.open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(COMMAND_COLUMNS)
        for t, c, hold in commands:
            writer.writerow([repr(t), c.mode, repr(c.rate_rad_s), c.phase, c.closing, hold])
    return path


def capture_report(result: CaptureResult) -> dict:
    """What capture.json holds (and `tnet capture --json` prints per scenario)."""
    report = {"scenario": result.scenario.name,
              "duration_s": result.series["time_s"][-1].item(),
              "verdicts": result.verdicts.to_dict(),
              "figures": result.figures(),
              "events": [[t, label] for t, label in result.events],
              "control_ticks": len(result.commands),
              "final_state_digest": result.final_state_digest,
              "wall_time_s": result.wall_time_s}
    if result.interrupted_at_s is not None:     # a partial run says so, and where it stopped
        report["interrupted_at_s"] = result.interrupted_at_s
    return report


# every file `tnet` writes into a run's folder <out>/<name>/: a new run into the folder
# takes out all of them first, so that no earlier run's file is left beside its own
RUN_OUTPUTS = ("series.csv", "commands.csv", "capture.json", "capture.png", "snapshots.png",
               "snapshot_sections.png", "indices.json", "deployment.png",
               "perimeter_tension.png", "ensemble.json", "sweep.json", "sweep.png")


def clear_run_outputs(run_dir: Path) -> Path:
    """Make ``run_dir`` and take out what an earlier run wrote there (`RUN_OUTPUTS` only)."""
    run_dir.mkdir(parents=True, exist_ok=True)
    for name in RUN_OUTPUTS:
        (run_dir / name).unlink(missing_ok=True)
    return run_dir


def write_capture_outputs(result: CaptureResult, run_dir: Path, plots: bool = True) -> list[Path]:
    clear_run_outputs(run_dir)
    written = [write_series_csv(result.series, run_dir / "series.csv"),
               write_commands_csv(result.commands, run_dir / "commands.csv")]
    report = capture_report(result)
    path = run_dir / "capture.json"
    path.write_text(json.dumps(report, indent=2) + "\n")
    written.append(path)
    if plots:
        from .capture_plots import plot_capture, plot_snapshot_sections, plot_snapshots

        written.append(plot_capture(result, run_dir / "capture.png"))
        for snap in (plot_snapshots(result, result.target_geometry, result.thread_nodes,
                                    run_dir / "snapshots.png"),
                     plot_snapshot_sections(result, run_dir / "snapshot_sections.png")):
            if snap is not None:
                written.append(snap)
    return written
