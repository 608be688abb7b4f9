"""Capture figures in the layout of thesis Figs 4.4-4.8 and Fig 4.7-style snapshots."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .capture import CaptureResult, Snapshot  # noqa: E402
from .capture_criteria import (ENCLOSED_FRACTION, far_side_heights_m,  # noqa: E402
                               tether_part_columns)
from .net_model import perimeter_order  # noqa: E402
from .plots import _arrays, _require  # noqa: E402  (the deployment plots' series checks)
from .target_model import SHAPE_CYLINDER, TargetGeometry  # noqa: E402

# how each event is drawn: the thesis marks spool-out with a black and closure with a red
# dashed line
_EVENT_STYLE = {
    "first_contact": ("tab:purple", ":", "first contact"),
    "chaser_hits_target": ("tab:brown", "-", "chaser hits target"),
    "ring_at_drum": ("tab:olive", "-", "ring at the drum"),
    "station_keeping:on": ("tab:green", "--", "station-keeping on"),
    "station_keeping:off": ("tab:green", ":", "station-keeping off"),
}


def _event_style(label: str) -> tuple[str, str, str]:
    if label in _EVENT_STYLE:
        return _EVENT_STYLE[label]
    if label.startswith("phase:"):
        phase = label.split(":", 1)[1]
        if "closure" in phase or phase == "pd":
            return "tab:red", "--", phase
        if phase == "locked":
            return "tab:blue", "--", phase
        return "black", "--", phase
    if label.startswith("gain_stage:"):
        return "tab:orange", "-.", "gain stage " + label.split(":", 1)[1]
    return "grey", ":", label


def _mark_events(ax, events) -> None:
    for t, label in events:
        if label in ("phase:initial", "phase:free_deployment") or t <= 0.0:
            continue
        colour, style, _ = _event_style(label)
        ax.axvline(t, color=colour, linestyle=style, linewidth=0.9)


def plot_capture(result: CaptureResult, path: Path) -> Path:
    """Winch rate, tether length, winch torque and chaser position against time."""
    s = result.series
    t = s["time_s"]
    fig, axes = plt.subplots(5, 1, figsize=(8.5, 13.0), sharex=True)
    ax = axes[0]
    ax.plot(t, s["winch_rate_rad_s"], label="measured", linewidth=1.0)
    ax.plot(t, s["winch_rate_cmd_rad_s"], "k--", label="commanded", linewidth=0.9)
    ax.set_ylabel(r"$\omega_w$ (rad/s), >0 reels in")
    ax.set_title(f"(a) winch angular velocity: {result.scenario.name}")
    ax.legend(loc="best", fontsize=8)
    ax = axes[1]
    ax.plot(t, s["tether_length_max_m"], label="L_t (longest tether)")
    # the part of L_t around the perimeter: what closes the net (absent from old recordings)
    for k, column in enumerate(tether_part_columns(s, "perimeter")):
        if np.isfinite(column).any():
            ax.plot(t, column, linewidth=0.8, label=f"perimeter part, tether {k}")
    for level, style in ((36.0, "--"), (33.0, ":")):
        ax.axhline(level, color="grey", linestyle=style, linewidth=0.8)
    ax.legend(loc="best", fontsize=8)
    ax.set_ylabel(r"$L_t$ (m)")
    ax.set_title("(b) tether length (dashed 36 m, dotted 33 m: gain-scheduling thresholds)")
    ax = axes[2]
    ax.plot(t, s["winch_torque_n_m"], color="tab:brown", linewidth=1.0)
    ax.set_ylabel(r"$\tau_w$ (N m), >0 reels in")
    ax.set_title("(c) winch torque")
    ax = axes[3]
    ax.plot(t, s["chaser_z_m"] - s["chaser_z_m"][0], color="tab:green")
    ax.set_ylabel(r"$\Delta z_{ch}$ (m)")
    ax.set_title("(d) chaser vertical position change")
    ax2 = ax.twinx()
    ax2.plot(t, s["chaser_az_m_s2"], color="tab:grey", linewidth=0.5, alpha=0.6)
    ax2.set_ylabel(r"$a_z$ (m/s$^2$)", color="tab:grey")
    _plot_closure(axes[4], s)
    handles = []
    seen = set()
    for a in axes:
        _mark_events(a, result.events)
        a.grid(True, alpha=0.3)
    for _, label in result.events:
        colour, style, text = _event_style(label)
        if text in seen or label in ("phase:initial", "phase:free_deployment"):
            continue
        seen.add(text)
        handles.append(plt.Line2D([], [], color=colour, linestyle=style, label=text))
    if handles:
        fig.legend(handles=handles, loc="lower center", ncol=4, fontsize=8)
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _closure_floor_m(curves: list[tuple[np.ndarray, np.ndarray]]) -> float | None:
    """Bottom of a closure panel's y range: 1 m under the lowest of the (values, mask)
    curves where the mask holds (the closure phase), and never above -1 m; None when no
    curve has a finite value there. The approach from far below would flatten the range."""
    phases = [values[mask] for values, mask in curves]
    phases = [p for p in phases if np.isfinite(p).any()]
    if not phases:
        return None
    return min(0.0, min(float(np.nanmin(p)) for p in phases)) - 1.0


def _plot_closure(ax, s: dict) -> None:
    """What the closure and containment verdicts read: the perimeter's lowest point beyond
    the target's centre plane (closure wants it above 0 all through the closure phase), on the
    net's perimeter nodes and on the tether's own perimeter segments, and the share of
    directions from the target that meet the net (containment wants 0.9 to the end). Columns
    missing from an older recording are left out."""
    t = s["time_s"]
    closing = np.asarray(s.get("closing", np.zeros(len(t)))) > 0.5
    phase = closing if closing.any() else np.ones(len(t), dtype=bool)   # free: the whole run
    curves = []
    for column, label in (("perimeter_far_side_min_m", "net perimeter nodes"),
                          ("tether_perimeter_far_side_min_m", "tether perimeter segments")):
        values = s.get(column)
        if values is not None and np.isfinite(values).any():
            ax.plot(t, values, linewidth=0.9, label=f"lowest of the {label}")
            curves.append((values, phase))
    bottom = _closure_floor_m(curves)
    if bottom is not None:
        ax.set_ylim(bottom=bottom)
    ax.axhline(0.0, color="k", linewidth=0.8)
    ax.set_ylabel("beyond the target's\ncentre plane (m)")
    ax.set_xlabel("time (s)")
    ax.set_title("(e) closure: the perimeter's lowest point (> 0: beyond the target); "
                 "containment: enclosure")
    cover = s.get("enclosure_fraction")
    if cover is not None and np.isfinite(cover).any():
        twin = ax.twinx()
        ok = np.isfinite(cover)
        twin.plot(t[ok], cover[ok], color="tab:purple", linewidth=0.8, label="enclosed fraction")
        twin.axhline(ENCLOSED_FRACTION, color="tab:purple", linestyle=":", linewidth=0.8)
        twin.set_ylim(0.0, 1.05)
        twin.set_ylabel("enclosed fraction", color="tab:purple")
    if curves:
        ax.legend(loc="lower left", fontsize=8)


# panels of the comparison figure: (column, y label, title); "chaser_dz" is chaser_z_m less
# its first value
_COMPARE_PANELS = (
    ("winch_rate_rad_s", r"$\omega_w$ (rad/s), >0 reels in", "(a) winch angular velocity"),
    ("tether_length_max_m", r"$L_t$ (m)", "(b) tether length (longest tether)"),
    ("winch_torque_n_m", r"$\tau_w$ (N m), >0 reels in", "(c) winch torque"),
    ("chaser_dz", r"$\Delta z_{ch}$ (m)", "(d) chaser vertical position change"),
    ("mouth_area_ratio", r"$A_{net}/L_{net}^2$", "(e) mouth-area ratio"),
    ("perimeter_far_side_min_m", "lowest perimeter node\nbeyond the target (m)",
     "(f) closure: the perimeter's lowest point beyond the target's centre plane (> 0)"),
)


def plot_capture_comparison(series: dict[str, dict], path: Path) -> Path:
    """The scenarios' winch rate, L_t, torque, chaser z, mouth area and the closure
    criterion's reading overlaid, one line per scenario (`tnet capture all`): the control
    laws compared on one page."""
    keys = ["time_s", "chaser_z_m", "closing",
            *(p[0] for p in _COMPARE_PANELS if p[0] != "chaser_dz")]
    checked = {}
    for name, s in series.items():
        checked[name] = arrays = _arrays(name, s, keys)
        _require(name, arrays, keys)
        arrays["chaser_dz"] = arrays["chaser_z_m"] - arrays["chaser_z_m"][0]
    fig, axes = plt.subplots(len(_COMPARE_PANELS), 1, figsize=(8.5, 14.5), sharex=True)
    for ax, (column, ylabel, title) in zip(axes, _COMPARE_PANELS):
        for name, arrays in checked.items():
            ax.plot(arrays["time_s"], arrays[column], linewidth=0.9, label=name)
        ax.set_ylabel(ylabel)
        ax.set_title(title)
        ax.grid(True, alpha=0.3)
    for level, style in ((36.0, "--"), (33.0, ":")):
        axes[1].axhline(level, color="grey", linestyle=style, linewidth=0.8)
    axes[-1].axhline(0.0, color="k", linewidth=0.8)
    bottom = _closure_floor_m([(a["perimeter_far_side_min_m"], a["closing"] > 0.5)
                               for a in checked.values()])
    if bottom is not None:
        axes[-1].set_ylim(bottom=bottom)
    axes[0].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle("Capture: " + ", ".join(series))
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main_cylinder(geometry: TargetGeometry) -> tuple[np.ndarray, float, float] | None:
    """(axis in the target's body frame, radius, half-length) of its longest cylinder: the
    stage body of the Zenit-2, whose axis the section views are taken across."""
    rows = [row for row in geometry.shapes if row[0] == SHAPE_CYLINDER]
    if not rows:
        return None
    row = max(rows, key=lambda r: r[14])
    return row[4:13].reshape(3, 3)[:, 2], float(row[13]), float(row[14])


def section_coordinates(points_m: np.ndarray, target_m: np.ndarray, target_rotation: np.ndarray,
                        chaser_m: np.ndarray, body_axis: np.ndarray
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(across, along, up) of each point from the target's centre: up along the target-to-
    chaser line (so -up is `capture_criteria.far_side_heights_m`), along the main axis
    (``body_axis``, body frame) made square to that line, across square to both."""
    down = np.asarray(target_m) - np.asarray(chaser_m)
    down = down / np.linalg.norm(down)
    along = np.asarray(target_rotation) @ body_axis
    along = along - (along @ down) * down
    along = along / np.linalg.norm(along)
    across = np.cross(down, along)
    p = np.asarray(points_m) - target_m
    return p @ across, p @ along, -far_side_heights_m(points_m, target_m, chaser_m)


def plot_snapshot_sections(result: CaptureResult, path: Path) -> Path | None:
    """Each snapshot as two sections through the target's centre: across its main cylinder's
    axis and along it. Up is towards the chaser, along the chaser-target line, and the
    horizontal line is the target's centre plane, which the closure criterion has every
    perimeter node stay beyond (below). The 3D snapshots hide how far round the target the
    net has gone; these show it (docs/capture.md: why closure fails)."""
    snaps: list[Snapshot] = result.snapshots
    geometry = result.target_geometry
    cylinder = None if geometry is None else main_cylinder(geometry)
    if not snaps or cylinder is None:
        return None
    body_axis, radius, half = cylinder
    n = result.scenario.net.nodes_per_side
    n_nodes = n * n
    loop = perimeter_order(n)
    perimeter = np.append(loop, loop[0])   # a closed loop
    views = [section_coordinates(snap.net_positions_m, snap.target_position_m,
                                 snap.target_rotation, snap.chaser_position_m, body_axis)
             for snap in snaps]
    fig, axes = plt.subplots(2, len(snaps), figsize=(3.3 * len(snaps), 6.6), squeeze=False)
    for k, (snap, (across, along, up)) in enumerate(zip(snaps, views)):
        reach = float(np.abs(np.concatenate((across, along, up))).max()) + 1.0  # per column
        for row, (x, view) in enumerate(((across, "across the axis"), (along, "along the axis"))):
            ax = axes[row, k]
            ax.plot(x[:n_nodes], up[:n_nodes], ".", ms=1.2, color="tab:blue")
            ax.plot(x[perimeter], up[perimeter], "-", lw=0.8, color="tab:red")
            ax.plot(x[n_nodes:n_nodes + 4], up[n_nodes:n_nodes + 4], "ko", ms=3.5)
            if row == 0:
                ang = np.linspace(0.0, 2.0 * np.pi, 97)
                ax.plot(radius * np.cos(ang), radius * np.sin(ang), "k-", lw=1.0)
            else:
                ax.plot([-half, half, half, -half, -half],
                        [-radius, -radius, radius, radius, -radius], "k-", lw=1.0)
            ax.axhline(0.0, color="grey", lw=0.6)
            ax.set_xlim(-reach, reach)
            ax.set_ylim(-reach, reach)
            ax.set_aspect("equal")
            ax.set_title(f"t = {snap.time_s:.1f} s, {view}", fontsize=8)
            ax.tick_params(labelsize=7)
        axes[1, k].set_xlabel("m", fontsize=7)
    axes[0, 0].set_ylabel("towards the chaser (m)", fontsize=8)
    axes[1, 0].set_ylabel("towards the chaser (m)", fontsize=8)
    fig.suptitle(f"{result.scenario.name}: net nodes (blue), perimeter (red), corner masses "
                 "(black), target's main cylinder; grey: its centre plane", fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _cylinder_lines(row: np.ndarray, rot: np.ndarray, centre: np.ndarray, n: int = 24):
    """Wireframe of a URDF cylinder shape row placed by the target's pose."""
    shape_rot = rot @ row[4:13].reshape(3, 3)
    c = centre + rot @ row[1:4]
    r, half = row[13], row[14]
    ang = np.linspace(0, 2 * np.pi, n + 1)
    lines = []
    for z in (-half, half):
        ring = np.stack([r * np.cos(ang), r * np.sin(ang), np.full_like(ang, z)], axis=1)
        lines.append(c + ring @ shape_rot.T)
    for a in ang[:-1:3]:
        seg = np.array([[r * np.cos(a), r * np.sin(a), -half], [r * np.cos(a), r * np.sin(a), half]])
        lines.append(c + seg @ shape_rot.T)
    return lines


def plot_snapshots(result: CaptureResult, geometry: TargetGeometry | None, threads: np.ndarray,
                   path: Path) -> Path | None:
    """Side views of net, tethers, target and chaser at the recorded snapshot times."""
    snaps: list[Snapshot] = result.snapshots
    if not snaps:
        return None
    fig = plt.figure(figsize=(4.2 * len(snaps), 5.2))
    for k, snap in enumerate(snaps):
        ax = fig.add_subplot(1, len(snaps), k + 1, projection="3d")
        x = snap.net_positions_m
        seg = x[threads]
        for a, b in seg:
            ax.plot([a[0], b[0]], [a[1], b[1]], [a[2], b[2]], color="tab:blue", linewidth=0.3)
        for pts in snap.tether_points_m:
            ax.plot(pts[:, 0], pts[:, 1], pts[:, 2], color="tab:red", linewidth=0.8)
        if geometry is not None:
            for row in geometry.shapes:
                if row[0] == 1.0:
                    for line in _cylinder_lines(row, snap.target_rotation, snap.target_position_m):
                        ax.plot(line[:, 0], line[:, 1], line[:, 2], color="dimgray",
                                linewidth=0.6)
        ch = snap.chaser_position_m
        ax.scatter([ch[0]], [ch[1]], [ch[2]], color="black", marker="s", s=40)
        ax.set_title(f"t = {snap.time_s:.1f} s")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_zlabel("z (m)")
        ax.view_init(elev=8, azim=-60)
        lo = np.minimum(x.min(axis=0), ch) - 1.0
        hi = np.maximum(x.max(axis=0), ch) + 1.0
        span = (hi - lo).max() / 2.0
        mid = (hi + lo) / 2.0
        ax.set_xlim(mid[0] - span, mid[0] + span)
        ax.set_ylim(mid[1] - span, mid[1] + span)
        ax.set_zlim(mid[2] - span, mid[2] + span)
    fig.suptitle(f"{result.scenario.name}: net (blue), tethers (red), target, chaser (square)")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
