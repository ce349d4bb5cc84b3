"""``facevalue sweep`` and ``facevalue sweep report`` from the command line."""

from __future__ import annotations

import json

from facevalue.tui.cli import main

SPEC = """\
experiment = "infinite"
population = "quick,faint"
users = 2
seeds = [3]
grips = [2]
episodes = 2
trials = 4

[params]
wait_steps = { low = 0, high = 6 }
"""


def test_a_sweep_and_its_report(tmp_path, capsys):
    spec = tmp_path / "tiny.toml"
    spec.write_text(SPEC)
    out = tmp_path / "out"
    assert main(["sweep", str(spec), "--workers", "1", "--out", str(out)]) == 0
    printed = capsys.readouterr()
    assert "trial #3: worst population" in printed.err  # a line a trial
    assert "4 of 4 trials complete" in printed.out and "--set wait_steps=" in printed.out
    assert main(["sweep", "report", str(out)]) == 0
    report = capsys.readouterr().out
    for text in ("best trials", "importances (PED-ANOVA)", "wait_steps", "history.png",
                 "facevalue pilot infinite --population quick,faint --grips 2 --users 2"):
        assert text in report, text
    assert (out / "history.png").read_bytes()[:4] == b"\x89PNG"
    assert main(["sweep", "report", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["trials"]["complete"] == 4 and len(summary["best"]) == 4


def test_bad_sweeps_are_one_line(tmp_path, capsys):
    spec = tmp_path / "bad.toml"
    spec.write_text(SPEC.replace("wait_steps", "wait_step"))
    assert main(["sweep", str(spec), "--out", str(tmp_path / "out")]) == 2
    assert capsys.readouterr().err.strip().splitlines() == [
        f"facevalue: {spec}: params.wait_step: no setting 'wait_step'; expected one of "
        + _face_agent_settings()]
    assert main(["sweep", "report", str(tmp_path)]) == 2
    assert "no sweep.json; expected a folder 'facevalue sweep' wrote" in capsys.readouterr().err
    assert main(["sweep", "report"]) == 2
    assert "report: expected the sweep's folder" in capsys.readouterr().err


def _face_agent_settings() -> str:
    import dataclasses

    from facevalue.engine.learning.variants import variant

    return ", ".join(sorted(f.name for f in dataclasses.fields(variant("tuned", "face-sarsa"))))
