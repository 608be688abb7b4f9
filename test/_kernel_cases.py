"""Short runs that step every branch of `kernels` the shipped scenarios reach, for the
compiled-against-uncompiled check (test_kernels_reference).

Run as ``python test/_kernel_cases.py CASE``: prints one JSON line, the state digest every
`EVERY` steps and at the end. With ``NUMBA_DISABLE_JIT=1`` in the environment the same
source runs as plain Python (numba's documented switch), which is the reference.
"""
from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))

EVERY = 50
# an 8 m net of 1 m mesh (81 nodes) instead of Table 3.1's 22 m: the same code paths at a
# tenth of the cost, which the uncompiled run needs (it is ~100 times slower)
SMALL_NET = {"net.side_length_m": 8.0, "net.mesh_length_m": 1.0}


def _capture() -> list[str]:
    """The double tether's net meets the Zenit-2 (cylinders, friction) 1.27 s in, and the
    tether's capsules do from 2.1 s, with the drum free, then paying out, reeling in (rings
    passed, sections taken onto the drum) and locked; the capture verdicts read the
    enclosure rays."""
    from controllers import make_law
    from tethered_net_sim.capture import CaptureRun
    from tethered_net_sim.scenario import load_scenario
    segments = [
        {"start_s": 0.0, "mode": "free", "phase": "free_deployment", "closing": False},
        {"start_s": 0.6, "mode": "velocity", "spool_rate_m_s": 2.5, "phase": "spool_out",
         "closing": False},
        {"start_s": 1.0, "mode": "velocity", "spool_rate_m_s": -2.0, "phase": "closure",
         "closing": True},
        {"start_s": 1.8, "mode": "locked", "phase": "locked", "closing": True},
    ]
    scenario = load_scenario("open_loop", {
        **SMALL_NET, "target.position_m": [0.3, -0.2, -4.3], "simulation.duration_s": 2.5,
        "control.open_loop.segments": segments})
    digests = []
    with CaptureRun(scenario) as run:
        law = make_law(scenario.control, run.sim.winch_radius_m)
        while True:
            if run.law_due:
                run.apply_command(law.update(run.measure()))
            if not run.advance():
                break
            if run.step_index % EVERY == 0:
                digests.append(run.sim.state_digest())
        result = run.result()
    assert result.first_contact_time_s is not None, "the case must reach the target"
    verdicts = json.dumps(result.verdicts.to_dict(), sort_keys=True, default=str)
    digests.append(hashlib.sha256(verdicts.encode()).hexdigest())
    return digests


def _drive() -> list[str]:
    """The drum driven: first against a torque limit it cannot meet (the saturated motor),
    with the implicit turn of the tether's direction, paid-out sections leaving at the
    tether's speed, the remove-only active set and 3 fixed substeps; then reeling in at its
    rate limit until a net ring jams at the drum (the ring stop), and paying out past it."""
    from tethered_net_sim.scenario import load_scenario
    from tethered_net_sim.simulation import Simulation
    digests = []
    saturated = load_scenario("double", {
        **SMALL_NET, "simulation.duration_s": 1.0, "winch.payout_velocity": "tether",
        "winch.max_torque_n_m": 0.02, "winch.max_rate_rad_s": 50.0,
        "simulation.tether_geometric_stiffness": "implicit",
        "simulation.tension_active_set": "remove_only",
        "simulation.substep_rule": "fixed", "simulation.substeps": 3})
    with Simulation(saturated) as sim:
        for k in range(1, 1001):
            if k == 300:
                sim.set_winch_command("velocity", -60.0)   # past the rate limit, paying out
            if k == 600:
                sim.set_winch_command("velocity", 60.0)    # and reeling in
            sim.step()
            if k % EVERY == 0:
                digests.append(sim.state_digest())
    stop = load_scenario("double", {
        **SMALL_NET, "simulation.duration_s": 1.0, "winch.mode": "velocity",
        "winch.max_rate_rad_s": 60.0})
    with Simulation(stop) as sim:
        sim.set_winch_command("velocity", 80.0)    # past the rate limit, reeling in
        for k in range(1, 1001):
            if k == 850:
                # paying out past the jammed ring: the material goes through it uncut, and
                # the long span it makes is split
                sim.set_winch_command("velocity", -60.0)
            sim.step()
            if k % EVERY == 0:
                digests.append(sim.state_digest())
        assert sim.ring_at_drum_time_s is not None, "the case must jam a ring at the drum"
    return digests


def _bench() -> list[str]:
    """Free particles on a box and a sphere: a node at 100 m/s swept through a 2 cm plate; a
    node on the plate tilted by 0.4 rad (tan 0.42) that slides at mu 0.2 and is held at mu
    0.6; a node sliding over a sphere."""
    from _bench import ParticleBench
    from tethered_net_sim.target_model import load_target_geometry, rpy_matrix
    plate = load_target_geometry(Path(__file__).parent / "data" / "plate.urdf")
    sphere = np.zeros_like(plate.shapes[:1])
    sphere[0, 0] = 0.0                      # SHAPE_SPHERE at the origin, radius 0.5 m
    sphere[0, 4:13] = np.eye(3).reshape(-1)
    sphere[0, 13] = 0.5
    digests = []
    runs = [
        (plate.shapes, np.eye(3), [[0.0, 0.0, 1.0]], [[0.0, 0.0, -100.0]], [0.0]),
        (plate.shapes, rpy_matrix(0.0, 0.4, 0.0), [[0.0, 0.0, 0.0]], [[0.0, 0.0, 0.0]],
         [0.2, 0.6]),
        (sphere, np.eye(3), [[0.0, 0.0, 0.52]], [[0.3, 0.0, 0.0]], [0.3]),
    ]
    for shapes, rot, x, v, mus in runs:
        for mu in mus:
            bench = ParticleBench(shapes, [0.002] * len(x), 0.01, mu=mu, rotation=rot,
                                  bound_m=1.5, sweep_m=0.005)
            normal = rot @ np.array([0.0, 0.0, 1.0])
            bench.x[:] = np.asarray(x) + (0.02 * normal if np.any(rot != np.eye(3)) else 0.0)
            bench.v[:] = v
            bench.f_ext[:] = [0.0, 0.0, -0.002 * 9.81]
            for k in range(1, 301):
                out = bench.step()
                if k % EVERY == 0:
                    h = hashlib.sha256()
                    for part in (bench.x, bench.v, bench.ct_state, out):
                        h.update(np.ascontiguousarray(part).tobytes())
                    digests.append(h.hexdigest())
    return digests


CASES = {"capture": _capture, "drive": _drive, "bench": _bench}

if __name__ == "__main__":
    print(json.dumps(CASES[sys.argv[1]]()))
