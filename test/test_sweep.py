"""Parameter sweeps (`tethered_net_sim.sweep`, `tnet sweep`): the grid, its validation, and
that running the points in worker processes gives each point's own run, bit for bit."""
import json
import math

import pytest

from tethered_net_sim import cli, sweep, workers
from tethered_net_sim.deployment import run_deployment
from tethered_net_sim.errors import SimulationError
from tethered_net_sim.scenario import ScenarioError, load_scenario

SHORT = {"simulation.duration_s": 0.3}


def test_the_grid_is_the_product_of_the_axes_with_the_fixed_overrides_everywhere():
    points = sweep.grid_points("double", [("net.damping_ratio", [0.05, 0.2]),
                                          ("tether.density_kg_m3", [149.8, 400.0, 1390.0])],
                               SHORT)
    assert [p.values for p in points] == [
        {"net.damping_ratio": d, "tether.density_kg_m3": rho}
        for d in (0.05, 0.2) for rho in (149.8, 400.0, 1390.0)]
    for p in points:
        assert p.scenario.net.damping_ratio == p.values["net.damping_ratio"]
        assert p.scenario.tether.density_kg_m3 == p.values["tether.density_kg_m3"]
        assert p.scenario.simulation.duration_s == 0.3


@pytest.mark.parametrize("vary, fixed, words", [
    ([], {}, "at least one --vary"),
    ([("net.damping_ratio", [0.1]), ("net.damping_ratio", [0.2])], {}, "varied twice"),
    ([("net.damping_ratio", [0.1])], {"net.damping_ratio": 0.2}, "both set and varied"),
    ([("net.damping_ratio", [])], {}, "no values"),
    ([("net.damping_ratio", [0.1, -1.0])], {}, "net.damping_ratio=-1.0"),
    ([("net.dampin_ratio", [0.1])], {}, "unknown key"),
    # a parent's value would drop a child's without a word
    ([("net.damping_ratio", [0.1])], {"net": {"damping_ratio": 0.2}},
     "net.damping_ratio is inside net"),
    # counted before a point is loaded: a 10,000-point typo is refused at once
    ([("net.damping_ratio", [0.1] * 100), ("tether.damping_ratio", [0.1] * 100)], {},
     "10000 grid points is more than"),
])
def test_a_bad_grid_is_refused_before_anything_runs_naming_what_is_wrong(vary, fixed, words):
    with pytest.raises(ScenarioError, match=words.replace(".", r"\.")):
        sweep.grid_points("double", vary, fixed)


@pytest.mark.parametrize("jobs", [1, 2])
def test_run_each_keeps_the_items_order_and_reports_every_run_once(jobs):
    """Results come back in the items' order whichever worker ends first, and on_done hears of
    each item once, with the count of runs ended so far."""
    items = [9.0, 4.0, 1.0, 16.0, 25.0]
    heard = []
    out = workers.run_each(math.sqrt, items, jobs, lambda k, n, v: heard.append((k, n, v)))
    assert out == [3.0, 2.0, 1.0, 4.0, 5.0]
    assert sorted(k for k, _, _ in heard) == list(range(len(items)))
    assert [n for _, n, _ in heard] == list(range(1, len(items) + 1))
    assert all(v == out[k] for k, _, v in heard)


def test_worker_processes_give_each_points_own_run_bit_for_bit():
    """Two workers, two points of two launches each: member 0 of a point is the point's own
    scenario run in this process (same final state digest), and the second launch differs."""
    points = sweep.grid_points("double", [("net.damping_ratio", [0.05, 0.2])], SHORT)
    done = []
    results = sweep.run_sweep(points, members=2, jobs=2,
                              on_done=lambda n, total, p, m: done.append((n, total)))
    assert sorted(done) == [(1, 4), (2, 4), (3, 4), (4, 4)]
    for p, r in zip(points, results):
        own = run_deployment(p.scenario).final_state_digest
        assert r.members[0]["final_state_digest"] == own
        assert r.members[0]["launch_change"] == 0.0 and r.members[1]["launch_change"] == 1e-9
        assert r.members[1]["final_state_digest"] != own
    serial = sweep.run_sweep(points, members=2, jobs=1)
    assert [[m["final_state_digest"] for m in r.members] for r in serial] == \
        [[m["final_state_digest"] for m in r.members] for r in results]


def test_a_run_that_stops_is_kept_as_a_stopped_sample(monkeypatch):
    real = sweep._run_one

    def stops_at_high_damping(scenario, kind=None):
        if scenario.net.damping_ratio > 0.1:
            raise SimulationError("the tether particle pool is exhausted at t = 0.2 s")
        return real(scenario, kind)

    monkeypatch.setattr(sweep, "_run_one", stops_at_high_damping)
    points = sweep.grid_points("double", [("net.damping_ratio", [0.05, 0.2])], SHORT)
    report = sweep.sweep_report(points, sweep.run_sweep(points, members=1, jobs=1))
    first, second = report["points"]
    assert first["stopped"] == [] and first["figures"]["peak_area_ratio"]["members"] == 1
    assert second["stopped"] == [{"launch_change": 0.0,
                                  "reason": "the tether particle pool is exhausted at t = 0.2 s"}]


def test_a_target_that_does_not_load_is_refused_before_anything_runs(tmp_path):
    """A malformed URDF at the last grid point: named now, not after the points before it
    have run (and been lost with the sweep)."""
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot><link name='a'>")
    with pytest.raises(ScenarioError, match=r"at the grid point target\.urdf=.*bad\.urdf.*"
                       r"cannot read the target URDF"):
        sweep.grid_points("pd", [("target.urdf", ["zenit2", str(bad)])], SHORT)


def test_run_counts_and_jobs_are_checked():
    points = sweep.grid_points("double", [("net.damping_ratio", [0.1])], SHORT)
    with pytest.raises(ScenarioError, match="more than"):
        sweep.run_sweep(points, members=sweep.MAX_RUNS + 1)
    with pytest.raises(ScenarioError, match="jobs"):
        sweep.run_sweep(points, jobs=0)


@pytest.mark.parametrize("text, key, values", [
    ("contact.friction_coefficient=0.3,0.5", "contact.friction_coefficient", [0.3, 0.5]),
    ("winch.payout_velocity=chaser,tether", "winch.payout_velocity", ["chaser", "tether"]),
    ("target.orientation_rpy_deg=[[0,0,0],[0,0,90]]", "target.orientation_rpy_deg",
     [[0, 0, 0], [0, 0, 90]]),
    ("simulation.substeps=[1, 2]", "simulation.substeps", [1, 2]),
])
def test_vary_takes_comma_lists_and_yaml_lists(text, key, values):
    assert cli.parse_vary(text) == (key, values)


@pytest.mark.parametrize("text", ["contact.friction_coefficient", "=0.3", "k=", "k=[0.3"])
def test_a_malformed_vary_is_refused(text):
    with pytest.raises(ScenarioError):
        cli.parse_vary(text)


def test_tnet_sweep_prints_a_row_per_point_and_saves_every_run(tmp_path, capsys):
    code = cli.main(["sweep", "pd", "--vary", "contact.friction_coefficient=0.3,0.5",
                     "--duration", "0.3", "--out", str(tmp_path), "--quiet"])
    out = capsys.readouterr().out
    assert code == 0
    lines = out.splitlines()
    assert lines[0].startswith("pd: 2 grid points x 1 launch")
    assert "closure yes" in lines[1] and "first_contact_s" in lines[1]
    assert lines[2].split()[0] == "0.3" and lines[3].split()[0] == "0.5"
    assert (tmp_path / "pd" / "sweep.png").stat().st_size > 10_000
    report = json.loads((tmp_path / "pd" / "sweep.json").read_text())
    assert [p["values"] for p in report["points"]] == [
        {"contact.friction_coefficient": 0.3}, {"contact.friction_coefficient": 0.5}]
    assert report["fixed"] == {"simulation.duration_s": 0.3}
    assert report["points"][0]["verdicts"]["closure"] == {"passed": 0, "failed": 0,
                                                         "undecided": 1}


def test_tnet_sweep_names_an_unknown_figure_after_saving_the_runs(tmp_path, capsys):
    code = cli.main(["sweep", "double", "--vary", "net.damping_ratio=0.1", "--duration", "0.3",
                     "--figures", "peak_area_ratio,peak_area", "--out", str(tmp_path),
                     "--quiet"])
    err = capsys.readouterr().err
    assert code == 2
    assert "--figures: unknown figure(s) peak_area " in err and "peak_area_ratio" in err
    assert (tmp_path / "double" / "sweep.json").exists()


def test_tnet_sweep_refuses_a_bad_grid_point_with_exit_2(tmp_path, capsys):
    code = cli.main(["sweep", "double", "--vary", "net.damping_ratio=0.1,-0.5",
                     "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 2 and "net.damping_ratio=-0.5" in err
    assert not (tmp_path / "double").exists()


def test_load_scenario_is_what_a_point_runs():
    """A point's scenario is the loader's, with the same overrides: nothing else changes."""
    (point,) = sweep.grid_points("double", [("net.damping_ratio", [0.2])], SHORT)
    assert point.scenario == load_scenario("double", {**SHORT, "net.damping_ratio": 0.2})


@pytest.mark.parametrize("command, name", [("deploy", "double"), ("capture", "pd")])
def test_an_ensemble_over_two_jobs_is_the_ensemble_in_one_process(command, name, tmp_path,
                                                                  capsys):
    reports = []
    for jobs in ("1", "2"):
        assert cli.main([command, name, "--duration", "0.3", "--ensemble", "3", "--jobs", jobs,
                         "--json", "--quiet", "--out", str(tmp_path / jobs)]) == 0
        report = json.loads(capsys.readouterr().out)[name]
        for run in report["runs"]:
            assert run.pop("wall_time_s") > 0.0
        reports.append(report)
    assert reports[0] == reports[1]
    assert len({run["final_state_digest"] for run in reports[0]["runs"]}) == 3


def _without_wall_time(value):
    """A report with its wall-time figures (which differ from run to run) left out."""
    if isinstance(value, dict):
        return {k: _without_wall_time(v) for k, v in value.items()
                if k not in ("wall_time_s", "real_time_factor")}
    return value


@pytest.mark.parametrize("command, files", [
    ("deploy", ("series.csv", "indices.json")),
    ("capture", ("series.csv", "commands.csv", "capture.json"))])
def test_all_over_two_jobs_writes_what_one_process_writes(command, files, tmp_path, capsys):
    """`all --jobs 2` runs the scenarios in two worker processes: the same series, byte for
    byte, and the same printed report (less the wall times), in the scenarios' order."""
    printed = []
    for jobs in ("1", "2"):
        assert cli.main([command, "all", "--duration", "0.3", "--jobs", jobs, "--json",
                         "--quiet", "--out", str(tmp_path / jobs)]) == 0
        printed.append(_without_wall_time(json.loads(capsys.readouterr().out)))
    assert printed[0] == printed[1]
    assert list(printed[1]) == list(printed[0])    # the scenarios' order
    for name in printed[0]:
        for file in files:
            one = (tmp_path / "1" / name / file).read_bytes()
            two = (tmp_path / "2" / name / file).read_bytes()
            if file.endswith(".json"):      # these hold the run's wall time
                one, two = (_without_wall_time(json.loads(b)) for b in (one, two))
            assert one == two, (name, file)


def test_capture_all_overlays_the_scenarios(tmp_path, capsys):
    assert cli.main(["capture", "all", "--duration", "0.2", "--quiet", "--out",
                     str(tmp_path)]) == 0
    assert (tmp_path / "capture_all.png").read_bytes().startswith(b"\x89PNG")
    assert "capture_all.png" in capsys.readouterr().out


def test_runs_that_stop_in_worker_processes_are_kept_as_stopped_samples(tmp_path, capsys):
    """The drum paying out at 52 m/s exhausts the particle pool (test_deployment): in two
    workers, as in one process, each launch is kept with the reason."""
    argv = ["deploy", "double", "--duration", "2", "--quiet", "--out", str(tmp_path),
            "--set", "winch.mode=velocity", "--set", "winch.max_rate_rad_s=1000",
            "--set", "winch.commanded_rate_rad_s=-1000", "--ensemble", "2", "--json"]
    assert cli.main(argv + ["--jobs", "2"]) == 0
    report = json.loads(capsys.readouterr().out)["double"]
    assert [s["launch_change"] for s in report["stopped"]] == [0.0, 1e-9]
    assert all("pool is exhausted" in s["reason"] for s in report["stopped"])


def test_tnet_sweep_refuses_an_empty_ensemble_and_a_missing_scenario(capsys):
    assert cli.main(["sweep", "double", "--vary", "net.damping_ratio=0.1", "--ensemble", "0",
                     "--quiet"]) == 2
    assert "--ensemble" in capsys.readouterr().err
    assert cli.main(["sweep", "nosuch", "--vary", "net.damping_ratio=0.1"]) == 2
    err = capsys.readouterr().err
    assert "no such scenario" in err and "grid point" not in err


@pytest.mark.parametrize("extra", [["--jobs", "2"], ["--jobs", "0", "--ensemble", "2"]])
def test_bad_jobs_are_refused(extra, capsys):
    assert cli.main(["deploy", "double", "--duration", "0.3", "--quiet", *extra]) == 2
    assert "--jobs" in capsys.readouterr().err


def test_no_plots_skips_the_sweep_picture(tmp_path):
    assert cli.main(["sweep", "double", "--vary", "net.damping_ratio=0.1,0.2", "--duration",
                     "0.3", "--no-plots", "--quiet", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "double" / "sweep.json").exists()
    assert not (tmp_path / "double" / "sweep.png").exists()


def test_sigterm_ends_a_parallel_sweep_and_its_workers(tmp_path):
    """SIGTERM (what `timeout` or a service manager sends) to `tnet sweep --jobs 2` while its
    workers run: it exits with 143 at once, and no worker of its process group is left."""
    import os
    import signal
    import subprocess
    import sys
    import time

    proc = subprocess.Popen(
        [sys.executable, "-m", "tethered_net_sim.cli", "sweep", "pd", "--vary",
         "contact.friction_coefficient=0.3,0.5", "--jobs", "2", "--quiet", "--out",
         str(tmp_path)], start_new_session=True, stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE, text=True)
    time.sleep(6.0)                 # the workers are spawned and inside their 60 s runs
    assert proc.poll() is None
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=20) == 143
    assert "Traceback" not in proc.stderr.read()
    proc.stderr.close()
    deadline = time.monotonic() + 5.0
    while True:
        try:
            os.killpg(proc.pid, 0)  # someone of the group is still there
        except ProcessLookupError:
            break
        assert time.monotonic() < deadline, "a worker outlived tnet sweep"
        time.sleep(0.1)


def test_long_grid_values_show_as_numbered_labels_with_a_legend():
    profile_a = [{"start_s": 0.0, "mode": "free"}, {"start_s": 15.0, "mode": "locked"}]
    profile_b = [{"start_s": 0.0, "mode": "free"}]
    points = [{"values": {"lead_in": v, "mu": m}} for v in (profile_a, profile_b)
              for m in (0.3, 0.5)]
    labels, legend = sweep.sweep_value_labels(points)
    assert [row["lead_in"] for row in labels] == ["[1]", "[1]", "[2]", "[2]"]
    assert [row["mu"] for row in labels] == ["0.3", "0.5", "0.3", "0.5"]
    assert legend == [f"  lead_in [1] = {profile_a}", f"  lead_in [2] = {profile_b}"]


def test_small_grid_values_are_shown_unrounded():
    """A drag of 1e-4 and one of 3e-4 must not both show as 0.000 (the figures' format)."""
    points = [{"values": {"drag": v}} for v in (0.0, 1e-4, 3e-4, 1e-3, None)]
    labels, legend = sweep.sweep_value_labels(points)
    assert [row["drag"] for row in labels] == ["0.0", "0.0001", "0.0003", "0.001", "-"]
    assert legend == []


def test_an_ensemble_table_says_when_a_figure_is_over_fewer_runs():
    """A figure that only some members have (an event that did not happen in the others,
    such as a gain stage that never became the law's stage) is summarised over those it is
    defined in; the printed table says over how many, where the JSON has `members`. A
    figure every run has says nothing more."""
    report = {"scenario": "s", "members": 5, "spread": 1e-9,
              "stopped": [{"launch_change": 2e-9, "reason": "pool"}],
              "verdicts": {}, "figures": {
                  "everywhere": {"median": 1.0, "min": 0.5, "max": 2.0, "members": 4},
                  "sometimes": {"median": 50.3, "min": 50.3, "max": 56.1, "members": 3},
                  "never": None}}
    lines = {line.split()[0]: line for line in cli.format_ensemble(report).splitlines()[2:]}
    assert "(in" not in lines["everywhere"]
    assert lines["sometimes"].rstrip().endswith("(in 3 of 4)")
    assert lines["never"].split() == ["never", "-"]


def test_the_ensembles_of_all_are_tabulated_side_by_side():
    """`tnet capture all --ensemble N` ends with one row per scenario, as `tnet sweep`
    tabulates its points: each verdict's yes count over the runs that decided it, and each
    figure's median (min to max), with the stopped runs counted on the row."""
    def report(name, closure, dz, stopped=()):
        return {"scenario": name, "members": 3, "spread": 1e-9, "stopped": list(stopped),
                "verdicts": {"closure": closure},
                "figures": {"chaser_dz_m": dz, "energy_created_j": None}}

    text = cli.format_ensemble_comparison(
        [report("pd", {"passed": 0, "failed": 3, "undecided": 0},
                {"median": -1.0, "min": -2.0, "max": -0.5, "members": 3}),
         report("gain_scheduled", {"passed": 1, "failed": 1, "undecided": 0},
                {"median": -7.84, "min": -7.84, "max": -7.84, "members": 2},
                stopped=[{"launch_change": 1e-9, "reason": "pool"}])],
        ("chaser_dz_m", "energy_created_j"))
    lines = text.splitlines()
    assert lines[0] == "side by side (3 launches each):"
    assert lines[1].split() == ["scenario", "closure", "yes", "chaser_dz_m", "energy_created_j"]
    assert lines[2].split() == ["pd", "0/3", "-1.000", "(-2.000", "to", "-0.500)", "-"]
    assert lines[3].split() == ["gain_scheduled", "1/2", "-7.840", "-", "[1", "stopped]"]
