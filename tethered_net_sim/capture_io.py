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


def write_capture_outputs(result: CaptureResult, run_dir: Path, plots: bool = True) -> list[Path]:
    run_dir.mkdir(parents=True, exist_ok=True)
    written = [write_series_csv(result.series, run_dir / "series.csv")]
    report = {"scenario": result.scenario.name,
              "verdicts": result.verdicts.to_dict(),
              "figures": result.figures(),
              "events": [[t, label] for t, label in result.events],
              "wall_time_s": result.wall_time_s}
    path = run_dir / "capture.json"
    path.write_text(json.dumps(report, indent=2) + "\n")
    written.append(path)
    if plots:
        from .capture_plots import plot_capture, plot_snapshots

        written.append(plot_capture(result, run_dir / "capture.png"))
        snap = plot_snapshots(result, result.target_geometry, result.thread_nodes,
                              run_dir / "snapshots.png")
        if snap is not None:
            written.append(snap)
    return written
