"""Checks shared by the capture and deployment ensemble tests."""
from __future__ import annotations


def check_samples_of_the_launch(ensemble, plain_digest: str, scenario) -> dict:
    """Member 0 is the scenario itself (``plain_digest``, the final state of a plain run),
    members 1 and 2 launch at v (1 +- 1e-9) and end in other states, and the summary brackets
    every figure (min <= median <= max). Returns the summary."""
    digests = [m["final_state_digest"] for m in ensemble.members]
    assert digests[0] == plain_digest
    assert len(set(digests)) == len(digests)
    v = scenario.initial_conditions.corner_mass_speed_m_s
    assert [m["corner_mass_speed_m_s"] for m in ensemble.members] == [
        v, v * (1 + 1e-9), v * (1 - 1e-9)]
    summary = ensemble.summary()
    for key, stats in summary["figures"].items():
        if stats is not None:
            assert stats["min"] <= stats["median"] <= stats["max"], key
    return summary


def check_cli_writes_the_ensemble(main, command: str, name: str, duration_s: float, tmp_path,
                                  capsys) -> dict:
    """`tnet <command> <name> --ensemble 2 --json` exits 0, prints both members and writes the
    same report to <out>/<name>/ensemble.json. Returns the report."""
    import json

    rc = main([command, name, "--duration", str(duration_s), "--ensemble", "2", "--out",
               str(tmp_path), "--json", "--quiet"])
    assert rc == 0
    report = json.loads(capsys.readouterr().out)[name]
    assert report["members"] == 2 and len(report["runs"]) == 2
    assert json.loads((tmp_path / name / "ensemble.json").read_text()) == report
    return report
