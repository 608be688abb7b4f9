"""Benchmark: wall time and real-time factor of deployments and capture runs.

Prints the median of several runs (the machines are shared and noisy), after one short untimed
warm-up run that compiles the kernels. Deployment scenarios (none, center, single, double) run
through `run_deployment`; capture scenarios (free, open_loop, pd, gain_scheduled,
gain_scheduled_station_keeping) through `run_capture`, control law and criteria included.
Usage: python scripts/benchmark.py [--repeats N] [--scenarios NAME ...]
"""
from __future__ import annotations

import argparse
import statistics
import time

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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--scenarios", nargs="+",
                        default=["double", "gain_scheduled_station_keeping"],
                        help="scenario names (default: double gain_scheduled_station_keeping)")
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


if __name__ == "__main__":
    main()
