"""A recording turned into the capture report, without running the simulation again.

Everything comes out of the MCAP: the scenario (its metadata), the sampled series (the ground
truth on ``/truth/capture/metrics``, one row per sample, exactly as ``series.csv``), the law's
phases and gain stages (``/winch/controller_status``), the station-keeping switches
(``/chaser/station_keeping/status``) and the first contact (``/truth/capture/verdicts``).
The verdicts are evaluated again from those series by the same criteria code and compared with
the ones the physics node published at the end of the run.
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import json
import math
import os
import shutil
from pathlib import Path

import numpy as np

from . import __version__
from .bag_reader import BagError, decode, open_bag, recorded_scenario
from .capture import CaptureResult, first_finite
from .capture_criteria import Verdict, cut_short, evaluate_capture
from .metrics import effective_period_s
from .ros_interface import (TOPIC_CHASER_ODOM, TOPIC_KEEPER_STATUS, TOPIC_LAW_STATUS,
                            TOPIC_TETHER_STATE, TOPIC_TRUTH_METRICS, TOPIC_TRUTH_VERDICTS,
                            TOPIC_WINCH_COMMAND, TOPIC_WINCH_STATE, CommandError,
                            parse_command, stamp_to_ns, status_values)
from .target_model import load_target_geometry


# what a report folder holds: a folder with anything else in it is not written into
REPORT_FILES = ("series.csv", "winch_joint_states.csv", "tether_joint_states.csv",
                "chaser_odom.csv", "winch_command.csv", "capture.png", "deployment.png",
                "summary.json", "summary.md")
# every topic the report decodes
DECODED_TOPICS = (TOPIC_TRUTH_METRICS, TOPIC_LAW_STATUS, TOPIC_KEEPER_STATUS,
                  TOPIC_TRUTH_VERDICTS, TOPIC_WINCH_STATE, TOPIC_TETHER_STATE,
                  TOPIC_CHASER_ODOM, TOPIC_WINCH_COMMAND)


class OutputError(ValueError):
    """A report folder that cannot be written without losing or mixing files."""


def shown(path: Path | str) -> str:
    """A path as text that can be printed and written whatever bytes its name holds."""
    return os.fsencode(str(path)).decode("utf-8", "backslashreplace")


def _float(text: str) -> float:
    if text in ("true", "false"):
        return 1.0 if text == "true" else 0.0
    return float(text) if text else math.nan


def _series(bag) -> dict[str, np.ndarray]:
    rows = []
    for m in bag.messages({TOPIC_TRUTH_METRICS}):
        rows.append((m.log_time_ns, status_values(decode(m))))
    if not rows:
        raise BagError(f"{shown(bag.path)}: no {TOPIC_TRUTH_METRICS} messages to report on")
    keys = list(dict.fromkeys(k for _, r in rows for k in r))    # every column, in order
    if "time_s" not in keys:
        raise BagError(f"{shown(bag.path)}: {TOPIC_TRUTH_METRICS} holds no time_s")
    columns = {k: np.empty(len(rows)) for k in keys}
    for i, (log_ns, row) in enumerate(rows):
        for k in keys:
            if k not in row:
                raise BagError(f"{shown(bag.path)}: {TOPIC_TRUTH_METRICS} at log time "
                               f"{log_ns / 1e9:.3f} s has no {k} (other samples have it)")
            try:
                columns[k][i] = _float(row[k])
            except ValueError:
                raise BagError(f"{shown(bag.path)}: {TOPIC_TRUTH_METRICS} at log time "
                               f"{log_ns / 1e9:.3f} s: {k} = {row[k]!r} is not a number"
                               ) from None
    # in the order of their own time (the log time is the recorder's clock on arrival,
    # which several samples can share)
    order = np.argsort(columns["time_s"], kind="stable")
    columns = {k: v[order] for k, v in columns.items()}
    same = np.flatnonzero(np.diff(columns["time_s"]) <= 0)
    if same.size:
        raise BagError(f"{shown(bag.path)}: {TOPIC_TRUTH_METRICS} has two samples at time_s = "
                       f"{columns['time_s'][same[0]]:g}")
    return columns


def _events_and_first_contact(bag) -> tuple[list[tuple[float, str]], float | None, dict]:
    events: list[tuple[float, str]] = []
    last_phase = last_stage = None
    hold = False
    seen = set()
    for m in bag.messages({TOPIC_LAW_STATUS, TOPIC_KEEPER_STATUS}):
        msg = decode(m)
        ns = stamp_to_ns(msg.header.stamp)
        if (m.topic, ns) in seen:                 # a re-sent answer
            continue
        seen.add((m.topic, ns))
        values = status_values(msg)
        t = ns / 1e9
        if m.topic == TOPIC_LAW_STATUS:
            if values.get("phase") != last_phase:
                events.append((t, f"phase:{values.get('phase')}"))
                last_phase = values.get("phase")
            stage = values.get("stage") or None
            if stage != last_stage and stage is not None:
                events.append((t, f"gain_stage:{stage}"))
            last_stage = stage
        else:
            now = values.get("hold") == "true"
            if now != hold:
                events.append((t, "station_keeping:on" if now else "station_keeping:off"))
                hold = now
    recorded = {}
    first_contact = None
    for m in bag.messages({TOPIC_TRUTH_VERDICTS}):
        for status in decode(m).status:
            values = {kv.key: kv.value for kv in status.values}
            name = status.name.split("/", 1)[-1]
            recorded[name] = {"true": True, "false": False}.get(values.get("passed", ""))
            if name == "first_contact" and values.get("time_s"):
                try:
                    first_contact = float(values["time_s"])
                except ValueError:
                    raise BagError(f"{shown(bag.path)}: {TOPIC_TRUTH_VERDICTS}: first_contact "
                                   f"time_s = {values['time_s']!r} is not a number") from None
    if first_contact is not None:
        events.append((first_contact, "first_contact"))
    events.sort(key=lambda e: e[0])
    return events, first_contact, recorded


def _topic_rows(bag, topic: str) -> tuple[list[str], list[list]] | None:
    """The CSV header and rows of one recorded topic, or None if it has no message."""
    rows, header = [], None
    for m in bag.messages({topic}):
        msg = decode(m)
        t = stamp_to_ns(msg.header.stamp) / 1e9
        if topic == TOPIC_WINCH_STATE:
            header = ["time_s", "angle_rad", "rate_rad_s", "torque_n_m"]
            if not (len(msg.position) and len(msg.velocity) and len(msg.effort)):
                raise BagError(f"{shown(bag.path)}: {topic} at t = {t:.3f} s holds no winch "
                               "angle, rate and torque")
            rows.append([t, msg.position[0], msg.velocity[0], msg.effort[0]])
        elif topic == TOPIC_TETHER_STATE:
            names = [f"{n}_length_m" for n in msg.name] + [f"{n}_rate_m_s" for n in msg.name]
            if header is not None and ["time_s"] + names != header \
                    or len(msg.position) != len(msg.name) or len(msg.velocity) != len(msg.name):
                raise BagError(f"{shown(bag.path)}: {topic} at t = {t:.3f} s: its tethers "
                               "and values do not match those of the other messages")
            header = ["time_s"] + names
            rows.append([t, *msg.position, *msg.velocity])
        elif topic == TOPIC_CHASER_ODOM:
            p = msg.pose.pose.position
            header = ["time_s", "x_m", "y_m", "z_m"]
            rows.append([t, p.x, p.y, p.z])
        elif topic == TOPIC_WINCH_COMMAND:
            header = ["time_s", "mode", "rate_rad_s"]
            try:
                c = parse_command(msg)
                rows.append([t, c.mode, c.rate_rad_s])
            except CommandError as err:
                rows.append([t, f"invalid: {err}", math.nan])
    rows.sort(key=lambda r: r[0])          # by stamp, whatever order the file holds them in
    return None if header is None else (header, rows)


def _write_csv(path: Path, header: list[str], rows: list[list]) -> Path:
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows([[repr(v) if isinstance(v, float) else v for v in r] for r in rows])
    return path


def check_report_dir(out: Path) -> None:
    """`OutputError` unless ``out`` is new, empty, or holds an earlier report only (which
    the new one replaces whole)."""
    here = Path.cwd()
    if out.resolve() == here or out.resolve() in here.parents:
        raise OutputError(f"--out {shown(out)}: the working folder or one above it, which a "
                          "report (written beside it, then renamed into place) cannot replace")
    if not out.exists():
        return
    if not out.is_dir():
        raise OutputError(f"--out {shown(out)}: not a folder")
    names = sorted(p.name for p in out.iterdir())
    if not names:
        return
    others = [n for n in names if n not in REPORT_FILES]
    earlier = False
    try:
        earlier = "bag" in json.loads((out / "summary.json").read_text())
    except (OSError, ValueError, TypeError):
        pass
    if others or not earlier:
        raise OutputError(f"--out {shown(out)}: holds "
                          + (f"files that are not part of a report ({', '.join(others[:5])})"
                             if others else "no earlier report (no summary.json of one)")
                          + "; give a new or empty folder, or one with an earlier report")


@contextlib.contextmanager
def _columns_of(bag):
    """A column the recorded series lacks, asked for inside: `BagError` naming it."""
    try:
        yield
    except KeyError as err:
        raise BagError(f"{shown(bag.path)}: {TOPIC_TRUTH_METRICS} holds no {err.args[0]}, "
                       "which the report needs") from None


def _put_in_place(tmp: Path, out: Path) -> None:
    """The finished report folder ``tmp`` becomes ``out``, replacing an earlier report."""
    if out.exists():
        old = out.with_name(f".{out.name}.old-{os.getpid()}")
        out.rename(old)
        try:
            tmp.rename(out)
        except OSError:
            old.rename(out)          # the earlier report back where it was
            raise
        shutil.rmtree(old, ignore_errors=True)
    else:
        tmp.rename(out)


def deployment_indices(series: dict, scenario) -> dict[str, float | None]:
    """The section 3.2 quality indices that the recorded series carry."""
    t = series["time_s"]
    area = series["mouth_area_ratio"]
    i = int(np.nanargmax(area))
    centre = np.stack([series[f"net_center_{a}_m"] for a in "xyz"], axis=1)
    travelled = np.linalg.norm(centre - centre[0], axis=1)
    return {
        "peak_area_ratio": float(area[i]),
        "time_of_peak_s": float(t[i]),
        "distance_at_peak_m": float(travelled[i]),
        "distance_at_end_m": float(travelled[-1]),
        "effective_period_s": effective_period_s(t, area, scenario.metrics.area_threshold),
        "tether_length_end_m": float(series["tether_length_max_m"][-1]),
        "tether_max_tension_n": float(np.nanmax(series["tether_max_tension_n"])),
    }


def _plot_deployment(series: dict, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = series["time_s"]
    centre = np.stack([series[f"net_center_{a}_m"] for a in "xyz"], axis=1)
    fig, (a, b) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    a.plot(t, series["mouth_area_ratio"])
    a.set_ylabel("A / L^2 [-]")
    a.grid(alpha=0.3)
    b.plot(t, np.linalg.norm(centre - centre[0], axis=1))
    b.set_ylabel("net centre travelled [m]")
    b.set_xlabel("t [s]")
    b.grid(alpha=0.3)
    fig.suptitle("Deployment (Fig 3.2 style), from the recording")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _first_sampled_contact_s(series: dict[str, np.ndarray]) -> float | None:
    contacts = series.get("contacts")
    if contacts is None:
        return None
    touching = np.flatnonzero(np.nan_to_num(contacts) > 0)
    return float(series["time_s"][touching[0]]) if touching.size else None


def _sampled_contact_verdict(first_s: float | None, series: dict[str, np.ndarray]) -> Verdict:
    """The first-contact verdict of a recording without the published verdicts, from the
    samples' contact counts: it says so, and how coarse it is."""
    t = series["time_s"]
    step = float(np.median(np.diff(t))) if t.size > 1 else float("nan")
    why = "the recording has no published verdicts"
    if "contacts" not in series:
        return Verdict(None, None, f"not known: {why}, and its samples hold no contact count")
    if first_s is None:
        return Verdict(False, None, f"no sample up to t = {t[-1]:.2f} s holds a contact ({why}; "
                                    f"a contact shorter than the {step:.3g} s between samples "
                                    "would not show)")
    return Verdict(True, first_s, f"first sample with a contact at t = {first_s:.2f} s ({why}; "
                                  f"the samples are {step:.3g} s apart, so a shorter touch may "
                                  "have come earlier)")


def bag_report(bag_path: str | Path, out_dir: str | Path, plots: bool = True) -> dict:
    """Write the report of a recording to ``out_dir``; returns what summary.json holds.

    Everything is read and checked before anything is written, and the files are written
    to a folder beside ``out_dir`` that is renamed into place at the end: a recording that
    cannot be reported on leaves no folder or a half report behind."""
    out = Path(out_dir)
    check_report_dir(out)
    bag = open_bag(bag_path)
    scenario, meta = recorded_scenario(bag)
    bag.require_readable([t for t in DECODED_TOPICS if t in bag.topics])
    series = _series(bag)
    events, first_contact, recorded = _events_and_first_contact(bag)
    tables = {name: _topic_rows(bag, topic) for topic, name in (
        (TOPIC_WINCH_STATE, "winch_joint_states.csv"),
        (TOPIC_TETHER_STATE, "tether_joint_states.csv"),
        (TOPIC_CHASER_ODOM, "chaser_odom.csv"),
        (TOPIC_WINCH_COMMAND, "winch_command.csv"))}
    touched_s = first_finite(series.get("chaser_target_contact_s"))  # absent from older recordings
    if touched_s is not None:
        events.append((touched_s, "chaser_hits_target"))
    at_drum_s = first_finite(series.get("ring_at_drum_s"))      # absent from older recordings
    if at_drum_s is not None:
        events.append((at_drum_s, "ring_at_drum"))
    sampled_contact = first_contact is None and not recorded
    if sampled_contact:
        # no verdicts message (a recording cut short before the end): the first sample that
        # holds a contact is the best the series can say (a touch between samples is missed)
        first_contact = _first_sampled_contact_s(series)
        if first_contact is not None:
            events.append((first_contact, "first_contact"))
    events.sort(key=lambda e: e[0])
    geometry = load_target_geometry(scenario.target.urdf_path()) \
        if scenario.target is not None else None
    with _columns_of(bag):
        verdicts = evaluate_capture(series, first_contact, scenario, geometry)
        indices = deployment_indices(series, scenario)
    if sampled_contact:
        verdicts = dataclasses.replace(verdicts, first_contact=_sampled_contact_verdict(
            first_contact, series))
    # a recording that stops before the run's end (cut short, or a run stopped by a signal)
    end_s = float(series["time_s"][-1])
    run_end_s = scenario.simulation.duration_s
    # (a run that does not end on a sample has its last one within an interval of its end)
    covers_whole_run = end_s > run_end_s - scenario.simulation.output_interval_s + 1e-9
    if not covers_whole_run:
        verdicts = cut_short(verdicts, end_s, run_end_s)
    result = CaptureResult(scenario=scenario, series=series, events=events, verdicts=verdicts,
                           snapshots=[], first_contact_time_s=first_contact,
                           target_geometry=geometry)
    with _columns_of(bag):
        figures = result.figures()
    evaluated = {k: v["passed"] for k, v in verdicts.to_dict().items()}
    summary = {
        "bag": shown(bag.path), "complete": bag.complete, "note": shown(bag.note),
        "scenario": scenario.name, "version": meta.get("version"),
        "samples_s": [float(series["time_s"][0]), end_s], "run_duration_s": run_end_s,
        "covers_whole_run": covers_whole_run,
        "messages": bag.counts,
        "deployment_indices": indices,
        "verdicts": verdicts.to_dict(), "figures": figures,
        "events": [[t, label] for t, label in events],
        "recorded_verdicts": recorded,
        "verdicts_agree_with_recorded": (evaluated == recorded)
        if recorded and covers_whole_run else None,
    }

    from .capture_io import write_series_csv

    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.partial-{os.getpid()}")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir()
    try:
        written = [write_series_csv(series, tmp / "series.csv")]
        for name, table in tables.items():
            if table is not None:
                written.append(_write_csv(tmp / name, *table))
        if plots:
            from .capture_plots import plot_capture

            written.append(plot_capture(result, tmp / "capture.png"))
            written.append(_plot_deployment(series, tmp / "deployment.png"))
        (tmp / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
        (tmp / "summary.md").write_text(_markdown(summary, written))
        _put_in_place(tmp, out)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return summary


def _markdown(s: dict, written: list[Path]) -> str:
    lines = [f"# Capture report: {s['scenario']}", "",
             f"From `{s['bag']}` (recorded by tethered_net_sim {s['version']}), without "
             "re-running the simulation." + ("" if s["complete"] else f" {s['note']}."), ""]
    if s["version"] != __version__:
        lines += [f"Recorded by version {s['version']}; this is {__version__}: its series "
                  "may lack columns or mean other things.", ""]
    start_s, end_s = s["samples_s"]
    if not s["covers_whole_run"]:
        lines += [f"**The recording covers t = {start_s:.2f} to {end_s:.2f} s of the run's "
                  f"{s['run_duration_s']:g} s.** What needs the rest of the run is not known, "
                  "and every figure and index named for the end is at its last sample, "
                  f"t = {end_s:.2f} s.", ""]
    lines += ["## Verdicts", "", "| criterion | result | evidence |", "|---|---|---|"]
    for name, v in s["verdicts"].items():
        mark = {True: "yes", False: "no", None: "n/a"}[v["passed"]]
        lines.append(f"| {name} | {mark} | {v['evidence']} |")
    agree = s["verdicts_agree_with_recorded"]
    lines += ["", "Evaluated again from the recorded series: "
              + {True: "the same as the verdicts the physics node published.",
                 False: "DIFFERENT from the verdicts the physics node published.",
                 None: "(not compared: the recording has no published verdicts, or it stops "
                      "before the end of the run)."}[agree],
              "", "## Deployment indices", "", "| index | value |", "|---|---|"]
    lines += [f"| {k} | {v:.4g} |" if isinstance(v, float) else f"| {k} | {v} |"
              for k, v in s["deployment_indices"].items()]
    lines += ["", "## Key figures", "", "| figure | value |", "|---|---|"]
    lines += [f"| {k} | {v:.4g} |" if isinstance(v, float) else f"| {k} | {v} |"
              for k, v in s["figures"].items()]
    lines += ["", "## Events", ""] + [f"- {t:.2f} s: {label}" for t, label in s["events"]]
    lines += ["", "## Messages", "", "| topic | messages |", "|---|---|"]
    lines += [f"| `{k}` | {v} |" for k, v in sorted(s["messages"].items())]
    lines += ["", "## Files", ""] + [f"- `{p.name}`" for p in written]
    return "\n".join(lines) + "\n"
