"""Benchmark: wall time and real-time factor of deployments and capture runs.

Prints the median of several runs (the machines are shared and noisy), after one short untimed
warm-up run that compiles the kernels. Deployment scenarios (none, center, single, double) run
through `run_deployment`; capture scenarios (free, open_loop, pd, gain_scheduled,
gain_scheduled_station_keeping) through `run_capture`, control law and criteria included.
With --graph, each capture scenario also runs through the ROS 2 graph (`run_graph`: physics
and controller nodes as processes, lockstep), alternating with the headless runs so both see
the same machine load, and the ratio of the medians is printed (whole graph wall time:
process start-up and shut-down included); then once more with the recorder node, to give
the cost of recording, the file size and the per-topic message counts.
Usage: python scripts/benchmark.py [--repeats N] [--scenarios NAME ...] [--graph]
"""
from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path

from tethered_net_sim.capture import run_capture
from tethered_net_sim.deployment import run_deployment
from tethered_net_sim.scenario import CAPTURE_SCENARIOS, load_scenario


def _run(name: str, overrides: dict) -> None:
    scenario = load_scenario(name, overrides)
    if name in CAPTURE_SCENARIOS:
        run_capture(scenario)
    else:
        run_deployment(scenario)


def time_scenario(name: str, repeats: int) -> list[float]:
    _run(name, {"simulation.duration_s": 0.2})
    walls = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        _run(name, {})
        walls.append(time.perf_counter() - t0)
    return walls


def _report_forced_stops(what: str, run) -> None:
    """Name the nodes that needed more than SIGINT, with the end of their logs: the stacks
    they wrote on SIGUSR1 say where they hung (the logs go with the temporary folder)."""
    from tethered_net_sim.graph import _log_tail

    for label in run.cut_shutdowns:
        print(f"  {what}: {label}'s shutdown hung in DDS and was cut off by node_main",
              flush=True)
    if not run.forced_stops:
        return
    print(f"  {what}: nodes that needed more than SIGINT to stop: {run.forced_stops}",
          flush=True)
    for label in run.forced_stops:
        print(f"  --- end of {label}.log ---\n"
              + _log_tail(run.out_dir / "logs" / f"{label}.log", lines=40), flush=True)


def _report_loop(what: str, run) -> None:
    """Where the physics node's stepping loop spent its wall time (its published.json)."""
    path = run.out_dir / "published.json"
    if not path.exists():
        return
    from tethered_net_sim.physics_node import loop_wall_text

    w = json.loads(path.read_text()).get("wall_s")
    if w:
        print(f"  {what}: {loop_wall_text(w)} (and the rest)", flush=True)


def time_graph(name: str, repeats: int) -> tuple[list[float], list[float], list[float],
                                                 list[float], list[Path]]:
    """(headless, graph, physics-node, graph-with-recorder walls, bags), runs interleaved."""
    from tethered_net_sim.graph import compare_runs, run_graph
    from tethered_net_sim.capture_io import write_capture_outputs

    _run(name, {"simulation.duration_s": 0.2})
    scenario = load_scenario(name)
    headless, graph, physics, recorded, bags = [], [], [], [], []
    bag_dir = Path(tempfile.mkdtemp(prefix="tnet-bench-"))
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(repeats):
            t0 = time.perf_counter()
            result = run_capture(scenario)
            headless.append(time.perf_counter() - t0)
            run = run_graph(scenario, Path(tmp) / f"graph{i}")
            _report_forced_stops(f"graph run {i}", run)
            graph.append(run.wall_time_s)
            physics.append(run.report["wall_time_s"])
            _report_loop(f"graph run {i}", run)
            write_capture_outputs(result, Path(tmp) / f"headless{i}", plots=False)
            rec = run_graph(scenario, Path(tmp) / f"recorded{i}",
                            bag_path=bag_dir / f"{name}_{i}.mcap")
            _report_forced_stops(f"recorded run {i}", rec)
            print(f"  recorded run {i}: {rec.wall_time_s:.2f} s, physics node "
                  f"{rec.report['wall_time_s']:.2f} s", flush=True)
            _report_loop(f"recorded run {i}", rec)
            recorded.append(rec.wall_time_s)
            bags.append(rec.bag_path)
            for out in (run.out_dir, rec.out_dir):
                diffs = compare_runs(out, Path(tmp) / f"headless{i}")
                if diffs:
                    raise SystemExit(f"{name}: graph run differs from headless: {diffs}")
    return headless, graph, physics, recorded, bags


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--scenarios", nargs="+",
                        default=["double", "gain_scheduled_station_keeping"],
                        help="scenario names (default: double gain_scheduled_station_keeping)")
    parser.add_argument("--graph", action="store_true",
                        help="also time capture scenarios through the ROS 2 graph")
    args = parser.parse_args()
    width = max(10, *(len(n) for n in args.scenarios))
    print(f"{'scenario':<{width}} {'sim [s]':>8} {'median wall [s]':>16} {'min':>7} {'max':>7} "
          f"{'real-time factor':>17}")
    for name in args.scenarios:
        duration = load_scenario(name).simulation.duration_s
        walls = time_scenario(name, args.repeats)
        med = statistics.median(walls)
        print(f"{name:<{width}} {duration:>8.1f} {med:>16.2f} {min(walls):>7.2f} "
              f"{max(walls):>7.2f} {duration / med:>17.2f}", flush=True)
    if args.graph:
        print(f"\n{'scenario':<{width}} {'headless [s]':>13} {'graph [s]':>10} "
              f"{'physics node [s]':>17} {'graph / headless':>17} {'+ recorder [s]':>15} "
              f"{'recorded / graph':>17}   (medians; all runs identical)")
        for name in args.scenarios:
            if name not in CAPTURE_SCENARIOS:
                continue
            headless, graph, physics, recorded, bags = time_graph(name, args.repeats)
            h, g = statistics.median(headless), statistics.median(graph)
            r = statistics.median(recorded)
            print(f"{name:<{width}} {h:>13.2f} {g:>10.2f} {statistics.median(physics):>17.2f} "
                  f"{g / h:>17.3f} {r:>15.2f} {r / g:>17.3f}", flush=True)
            print(f"  headless {', '.join(f'{w:.2f}' for w in headless)}; graph "
                  f"{', '.join(f'{w:.2f}' for w in graph)} (physics node "
                  f"{', '.join(f'{w:.2f}' for w in physics)}); recorded "
                  f"{', '.join(f'{w:.2f}' for w in recorded)}", flush=True)
            from tethered_net_sim.bag_reader import open_bag

            bag = open_bag(bags[-1])
            print(f"  recording {bags[-1]}: {bags[-1].stat().st_size / 1e6:.2f} MB, "
                  f"{sum(bag.counts.values())} messages", flush=True)
            for topic, n in sorted(bag.counts.items()):
                print(f"    {topic:<34} {n:>7}", flush=True)


if __name__ == "__main__":
    main()
