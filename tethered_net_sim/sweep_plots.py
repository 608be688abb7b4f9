"""The picture of a sweep: each figure over the grid points, with its spread over launches.

One panel per tabulated figure (median, and the min-max bar of the point's launches) and,
for captures, one of the verdicts' yes shares. The grid points run along x in the order
`tnet sweep` prints them, labelled with their values, so a grid of several axes and
non-numeric values (a layout name) plot the same way. Agg canvas, no pyplot (plots.py).
"""
from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from .sweep import sweep_value_labels

DPI = 120


def _label(values: dict) -> str:
    return "\n".join(f"{key.rsplit('.', 1)[-1]}={value}" for key, value in values.items())


def _labels(points: list[dict]) -> list[str]:
    """The x tick labels: the table's value texts (long ones as [k], as `tnet sweep` prints
    them with their legend)."""
    return [_label(row) for row in sweep_value_labels(points)[0]]


def _yes_share(point: dict, verdict: str) -> float:
    """Share of a point's launches that decided the verdict and said yes (NaN: none did)."""
    counts = point["verdicts"].get(verdict)
    if counts is None:
        return np.nan
    decided = counts["passed"] + counts["failed"]
    return counts["passed"] / decided if decided else np.nan


def plot_sweep(report: dict, figures: Sequence[str], path: Path) -> Path:
    """Write the sweep's PNG to ``path``; ``report`` is what sweep.json holds."""
    points = report["points"]
    verdicts = next((list(p["verdicts"]) for p in points if p["verdicts"]), [])
    panels = list(figures) + (["verdicts"] if verdicts else [])
    x = np.arange(len(points))
    labels = _labels(points)
    longest = max(len(line) for label in labels for line in label.splitlines())
    per_point = max(1.1, 0.075 * longest)     # inches: a label's widest line fits its slot
    fig = Figure(figsize=(max(6.0, per_point * len(points) + 2.0), 2.4 * len(panels) + 0.8),
                 dpi=DPI)
    FigureCanvasAgg(fig)
    axes = fig.subplots(len(panels), 1, sharex=True, squeeze=False)[:, 0]
    for ax, name in zip(axes, panels):
        if name == "verdicts":
            for k, verdict in enumerate(verdicts):
                share = [_yes_share(p, verdict) for p in points]
                ax.plot(x + 0.06 * (k - len(verdicts) / 2), share, "o", label=verdict)
            ax.set_ylim(-0.05, 1.4)         # headroom for the legend above the 1.0 line
            ax.set_yticks([0.0, 0.25, 0.5, 0.75, 1.0])
            ax.set_ylabel("share of launches\nwith yes")
            ax.legend(fontsize=7, ncol=len(verdicts), loc="upper center")
        else:
            stats = [p["figures"].get(name) for p in points]
            med = np.array([np.nan if s is None else s["median"] for s in stats])
            low = np.array([np.nan if s is None else s["min"] for s in stats])
            high = np.array([np.nan if s is None else s["max"] for s in stats])
            ax.errorbar(x, med, yerr=[med - low, high - med], fmt="o", capsize=3)
            ax.set_ylabel(name, fontsize=8)
        ax.grid(True, alpha=0.3)
    axes[-1].set_xticks(x)
    axes[-1].set_xticklabels(labels, fontsize=7)
    launches = report.get("launches_per_point", 1)
    fig.suptitle(f"{report['scenario']}: {len(points)} grid points x {launches} launch"
                 f"{'es' if launches > 1 else ''} (median, bar: min to max)", fontsize=9)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    return path
