"""``facevalue study`` driven through the command line as a researcher
would: a whole study of four simulated participants (every session a real
subprocess, one killed mid-session and one quit, both repeated), blind until
unblinded, the report's numbers checked against scipy on the same records,
and forgetting a participant or a record."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
import tomllib
import zipfile
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from facevalue.engine.learning.agents.io import read_metadata
from facevalue.engine.names import AGENT_NAMES
from facevalue.engine.run.record import SessionWriter, read_session
from tests.tui.test_terminal import Terminal
from facevalue.tui.cli import main

#: The test study. 2 grips keep a headless session short (some 110 to 400
#: steps, each paced at 2 ms); a session in the app, at 0.2 s a step, then
#: still lasts 20 s or more, long enough to be killed or quit mid-session
#: under load (and its redraws take little of the CPU the test shares).
CONFIG = """
[study]
title = "a test study"
episodes = 6
step_seconds = 0.2

[task]
grips = 2
objects = "infinite"

[[conditions]]
agent = "face-sarsa"
variant = "tuned"

[[conditions]]
agent = "task-sarsa"
variant = "tuned"

[text]
instructions = "Press space when the agent goes wrong."
consent = "Only landmarks are kept, under a pseudonym."
"""
MEASURES = ("total_steps", "presses", "first_five_steps", "last_five_steps")


def cli(capsys, *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    out = capsys.readouterr()
    return code, out.out, out.err


def start(folder: Path, participant: str, *more: str) -> subprocess.Popen:
    """A participant's next session, headless, in a process of its own."""
    return subprocess.Popen([sys.executable, "-m", "facevalue.tui.cli", "study", "run", str(folder), "--participant", participant,
                             "--user", "simulated", "--headless", *more],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, stdin=subprocess.DEVNULL,
                            cwd=folder.parent)


def finish(process: subprocess.Popen) -> subprocess.CompletedProcess:
    out, err = process.communicate(timeout=120)
    return subprocess.CompletedProcess(process.args, process.returncode, out, err)


def run(folder: Path, participant: str, *more: str) -> subprocess.CompletedProcess:
    return finish(start(folder, participant, *more))


def until(condition, limit: float = 60.0) -> None:
    """Polls ``condition``; the limit only bounds a broken run."""
    deadline = time.monotonic() + limit
    while time.monotonic() < deadline:
        if condition():
            return
        time.sleep(0.05)
    raise AssertionError("condition never became true")


def has_step(path: Path) -> bool:
    return path.is_file() and '"type":"step"' in path.read_text(encoding="utf-8")


def names_an_agent(text: str) -> list[str]:
    return [name for name in AGENT_NAMES if name in text]


def measures_of(path: Path) -> dict:
    """A session's measures, read from its record here, not by the code under test."""
    episodes = [json.loads(line) for line in path.read_text(encoding="utf-8").splitlines()
                if json.loads(line)["type"] == "episode"]
    steps = [e["steps"] for e in episodes]
    return {"total_steps": sum(steps), "presses": sum(e["presses"] for e in episodes),
            "first_five_steps": sum(steps[:5]), "last_five_steps": sum(steps[-5:])}


@pytest.fixture
def study(tmp_path, capsys):
    config = tmp_path / "study.toml"
    config.write_text(CONFIG, encoding="utf-8")
    folder = tmp_path / "study"
    code, out, _ = cli(capsys, "study", "new", str(folder), "--config", str(config))
    assert code == 0 and f"facevalue study run {folder} --participant P01" in out
    return folder


def tui_session(folder: Path, participant: str) -> tuple[Terminal, Path]:
    """A participant's session in the app, in a real terminal, started past the consent."""
    t = Terminal(["study", "run", str(folder), "--participant", participant, "--user", "simulated"],
                 folder.parent, size=(100, 30))
    t.read_until("I agree")
    assert not (folder / "participants" / participant).exists()  # nothing before consent
    t.send("\r")
    return t, folder / "participants" / participant


def test_a_whole_study_blind_counterbalanced_and_reported(study, capsys):
    folder = study
    outputs = []
    assert oct(folder.stat().st_mode & 0o777) == "0o700"

    # P01's first session: saved once, then killed mid-session
    t, p01 = tui_session(folder, "P01")
    until(lambda: any(p01.glob("*.jsonl")))
    (record,) = p01.glob("*.jsonl")
    until(lambda: has_step(record))
    t.send("s")
    until(lambda: Path(f"{record.with_suffix('')}-agent.sealed").is_file())
    os.killpg(t.process.pid, signal.SIGKILL)
    t.wait()
    killed = read_session(record)
    assert killed.steps and killed.end is None and len(killed.episodes) < 6

    code, out, _ = cli(capsys, "study", "status", str(folder), "--json")
    (p,) = json.loads(out)["participants"]
    assert p["sessions"][0]["status"] == "incomplete" and p["next"] == 1
    outputs.append(out)

    code, _, err = cli(capsys, "study", "run", str(folder), "--participant", "P01", "--user", "simulated",
                       "--headless")  # no terminal to ask in: told what to say
    assert code == 2 and "--incomplete repeat or --incomplete continue" in err
    for result in (run(folder, "P01", "--incomplete", "repeat"), run(folder, "P01")):
        assert result.returncode == 0, result.stderr
        outputs.append(result.stdout)

    # P02's first session: quit with q (the agent unsaved: asked, and quit without saving)
    t, p02 = tui_session(folder, "P02")
    until(lambda: any(has_step(r) for r in p02.glob("*.jsonl")))
    t.send("q")
    t.read_until("Quit?")
    t.send("y")
    screen = t.read_until("next: facevalue study run")
    assert t.wait() == 0
    assert "condition " in screen and "incomplete" in screen and not names_an_agent(screen)
    for args in (("--incomplete", "repeat"), (), ):
        result = run(folder, "P02", *args)
        assert result.returncode == 0, result.stderr
        outputs.append(result.stdout)
    for _ in range(2):  # P03 and P04 at the same time, as from two terminals
        for result in [finish(p) for p in (start(folder, "P03"), start(folder, "P04"))]:
            assert result.returncode == 0, result.stderr
            outputs.append(result.stdout)

    code, out, _ = cli(capsys, "study", "status", str(folder))
    outputs.append(out)
    assert "4 of 4 participants have done every session" in out
    code, out, _ = cli(capsys, "study", "status", str(folder), "--json")
    people = json.loads(out)["participants"]
    assert [p["participant"] for p in people][:2] == ["P01", "P02"] and len(people) == 4
    assert sorted(p["slot"] for p in people) == [0, 1, 2, 3]  # never the same place twice
    assert [len(p["sessions"][0]["attempts"]) for p in people] == [2, 2, 1, 1]
    # counterbalanced: two in each order (AB, BA)
    assert sorted("".join(p["order"]) for p in people) == ["AB", "AB", "BA", "BA"]

    code, out, _ = cli(capsys, "study", "report", str(folder), "--json")
    report = json.loads(out)
    outputs.append(out)
    code, out, _ = cli(capsys, "study", "report", str(folder), "--no-plot")
    outputs.append(out)
    assert "A against B, paired over 4 participants" in out

    # blind: no file but the config names an agent, and no output did
    allocation = json.loads((folder / "allocation.json").read_text())
    for path in folder.rglob("*"):
        if path.is_file() and path.name != "study.toml":
            assert not names_an_agent(path.read_bytes().decode("latin-1")), path
        if path.suffix == ".sealed":  # opens only with the study's key, and then says the code alone
            unsealed = folder.parent / "unsealed.npz"
            code, _, _ = cli(capsys, "study", "unseal", str(folder), str(path), "--out", str(unsealed),
                             "--reason", "the test checks the seal")
            assert code == 0 and oct(unsealed.stat().st_mode & 0o777) == "0o600"
            meta = read_metadata(unsealed)[0]
            code = path.name.split("-")[1]  # sessionN-CODE-attemptM-agent.sealed
            assert meta["agent"] == code == meta["variant"] and "participants/P01" in meta["record"]
            unsealed.unlink()
    assert not names_an_agent("".join(outputs))
    assert "A" not in tomllib.loads((folder / "study.toml").read_text())  # the config gives no codes

    # the numbers: from the records, by scipy
    assert report["conditions"] == ["A", "B"] and not report["unblinded"] and "agents" not in report
    assert report["complete_participants"] == 4
    values = {}
    for person in report["participants"]:
        for s in person["sessions"]:
            last = sorted((folder / "participants" / person["participant"]).glob(
                f"session{s['session']}-{s['condition']}-attempt*.jsonl"))[-1]
            values[(person["participant"], s["condition"])] = measures_of(last)
            values[(person["participant"], s["session"])] = measures_of(last)
    (comparison,) = report["comparisons"]
    assert comparison["n"] == 4
    people_ids = ["P01", "P02", "P03", "P04"]
    for m in MEASURES:
        a = [values[(p, "A")][m] for p in people_ids]
        b = [values[(p, "B")][m] for p in people_ids]
        r = comparison["measures"][m]
        t_test, wilcoxon = stats.ttest_rel(a, b), stats.wilcoxon(a, b)
        assert np.isclose(r["p_value"], t_test.pvalue) and np.isclose(r["statistic"], t_test.statistic)
        assert np.isclose(r["wilcoxon_p_value"], wilcoxon.pvalue)
        assert np.isclose(r["mean_difference"], np.mean(np.subtract(a, b)))
        assert np.isclose(r["mean_a"], np.mean(a)) and r["ci95"][0] < r["mean_difference"] < r["ci95"][1]
        first = [values[(p, 1)][m] for p in people_ids]
        second = [values[(p, 2)][m] for p in people_ids]
        (pair,) = report["order_effect"]["pairwise"]
        order = pair["measures"][m]
        assert np.isclose(order["p_value"], stats.ttest_rel(first, second).pvalue)
    assert report["order_effect"]["orders"] == {"AB": 2, "BA": 2} and (pair["a"], pair["b"]) == ("session 1", "session 2")
    assert report["omnibus"] is None is report["order_effect"]["omnibus"]  # two: the paired tests are the test

    # unblinded: each code's agent, as the allocation says, and the log says when
    code, out, _ = cli(capsys, "study", "report", str(folder), "--unblind", "--reason", "analysis", "--json", "--csv", str(folder.parent / "csv"))
    unblinded = json.loads(out)
    conditions = tomllib.loads((folder / "study.toml").read_text())["conditions"]
    assert unblinded["agents"] == {code: f"{conditions[i]['agent']} (tuned)" for code, i in allocation["codes"].items()}
    assert unblinded["comparisons"] == report["comparisons"]
    events = [json.loads(line)["event"] for line in (folder / "log.jsonl").read_text().splitlines()]
    assert events.count("unblinded") == 1 and events.count("skipped") == 0 and events.count("unsealed") == 1
    code, out, _ = cli(capsys, "study", "status", str(folder))
    assert "conditions (unblinded" in out and "(blind)" not in out
    book = check_codebook(folder.parent / "csv")
    (agent,) = [c for c in book["tables"]["sessions"]["columns"] if c["name"] == "agent"]
    assert sorted(agent["levels"]) == sorted(unblinded["agents"].values())  # unblinded: the agents are levels
    with open(folder.parent / "csv" / "sessions.csv", newline="") as f:
        sessions = list(csv.DictReader(f))
    assert len(sessions) == 10 and sum(r["in_report"] == "true" for r in sessions) == 8  # 2 incomplete attempts
    assert {r["agent"] for r in sessions} == set(unblinded["agents"].values())
    # every attempt says who it was and how it ended; the killed one keeps its steps and presses
    assert {(r["user"], r["camera"]) for r in sessions} == {("simulated", "")}
    assert all(float(r["started"]) > 0 for r in sessions)
    first = {(r["participant"], r["session"], r["attempt"]): r for r in sessions}
    killed_row = first[("P01", "1", "1")]
    assert killed_row["ended"] == "killed" and killed_row["seconds"] == ""
    assert int(killed_row["steps_recorded"]) == len(killed.steps) > 0
    assert int(killed_row["presses_recorded"]) == sum(s["pressed"] for s in killed.steps)
    assert first[("P02", "1", "1")]["ended"] == "quit" and first[("P02", "1", "2")]["ended"] == "done"
    assert {r["ended"] for r in sessions if r["in_report"] == "true"} == {"done"}
    with open(folder.parent / "csv" / "episodes.csv", newline="") as f:
        episodes = list(csv.DictReader(f))
    assert sum(r["in_report"] == "true" for r in episodes) == 8 * 6
    used = [r for r in sessions if r["in_report"] == "true" and r["participant"] == "P03"]
    assert sum(int(r["steps"]) for r in episodes if r["participant"] == "P03" and r["in_report"] == "true") == \
        sum(int(r["total_steps"]) for r in used)

    # forgotten: P02's records and saved agents gone, the log says so, no run for them again
    code, _, err = cli(capsys, "study", "forget", str(folder), "--participant", "P02")
    assert code == 2 and "--yes says it is meant" in err and p02.exists()
    code, out, _ = cli(capsys, "study", "forget", str(folder), "--participant", "P02", "--yes")
    assert code == 0 and "deleted P02's 3 files" in out and not p02.exists() and "report --csv" in out
    assert json.loads((folder / "log.jsonl").read_text().splitlines()[-1])["event"] == "forgotten"
    code, out, _ = cli(capsys, "study", "status", str(folder), "--json")
    forgotten = json.loads(out)["participants"][1]
    assert forgotten["forgotten"] and forgotten["next"] is None
    assert [s["status"] for s in forgotten["sessions"]] == ["deleted", "deleted"]  # not "to do"
    code, _, err = cli(capsys, "study", "run", str(folder), "--participant", "P02", "--user", "simulated", "--headless")
    assert code == 2 and "their data were deleted" in err
    code, _, err = cli(capsys, "study", "forget", str(folder), "--participant", "P02", "--yes")
    assert code == 2 and "already forgotten" in err
    assert sum(e["event"] == "forgotten" for e in map(json.loads, (folder / "log.jsonl").read_text().splitlines())) == 1
    code, _, err = cli(capsys, "study", "run", str(folder), "--participant", "p01", "--user", "simulated", "--headless")
    assert code == 2 and "--participant p01: too like P01, who is enrolled" in err
    code, out, _ = cli(capsys, "study", "report", str(folder), "--json")
    after = json.loads(out)
    assert after["comparisons"][0]["n"] == 3 == after["order_effect"]["n"]
    assert sum(after["order_effect"]["orders"].values()) == 3  # the forgotten one is counted nowhere


def test_continue_past_an_incomplete_session_leaves_it_out_of_the_pairs(study, capsys):
    folder = study
    declined = Terminal(["study", "run", str(folder), "--participant", "P01", "--user", "simulated"], folder.parent)
    declined.read_until("I agree")
    declined.send("q")
    assert "P01 did not agree: nothing was recorded" in declined.read_until("nothing was recorded\r\n")
    assert declined.wait() == 0 and not (folder / "participants").exists()
    assert json.loads((folder / "log.jsonl").read_text().splitlines()[-1])["event"] == "declined"
    t, p01 = tui_session(folder, "P01")
    until(lambda: any(has_step(r) for r in p01.glob("*.jsonl")))
    os.killpg(t.process.pid, signal.SIGKILL)
    t.wait()
    result = run(folder, "P01", "--incomplete", "continue")
    assert result.returncode == 0 and "session 2 of 2 complete" in result.stdout
    code, out, _ = cli(capsys, "study", "status", str(folder), "--json")
    (p,) = json.loads(out)["participants"]
    # the skipped session is still there to be done: the next run offers it
    assert [s["status"] for s in p["sessions"]] == ["skipped", "complete"] and p["next"] == 1
    code, _, err = cli(capsys, "study", "run", str(folder), "--participant", "P01", "--user", "simulated", "--headless")
    assert code == 2 and "session 1 is skipped: --incomplete repeat or --incomplete continue" in err
    code, _, err = cli(capsys, "study", "run", str(folder), "--participant", "P01", "--user", "simulated", "--headless",
                       "--incomplete", "continue")
    assert code == 2 and "has had every session" in err
    code, out, _ = cli(capsys, "study", "report", str(folder), "--json", "--csv", str(folder.parent / "csv"))
    report = json.loads(out)
    assert report["comparisons"][0]["n"] == 0 and report["comparisons"][0]["measures"]["presses"]["p_value"] is None
    assert report["order_effect"]["n"] == 0 and report["order_effect"]["orders"] == {}
    with open(folder.parent / "csv" / "sessions.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    # one session complete is in no pair: not in the report, though its attempt is the one it would read
    assert [(r["session"], r["in_report"], r["session_status"]) for r in rows] == [("1", "false", "skipped"),
                                                                                  ("2", "false", "complete")]
    assert sum(e["event"] == "skipped" for e in map(json.loads, (folder / "log.jsonl").read_text().splitlines())) == 1
    result = run(folder, "P01", "--incomplete", "repeat")
    assert result.returncode == 0 and "session 1 of 2 complete" in result.stdout, result.stderr
    code, out, _ = cli(capsys, "study", "report", str(folder), "--json")
    report = json.loads(out)
    assert report["comparisons"][0]["n"] == 1
    assert report["comparisons"][0]["measures"]["presses"]["wilcoxon_p_value"] is None  # scipy's p = 1 tests nothing
    assert report["notes"] == ["with 6 episodes a session, the first five and the last five share episodes 2, 3, 4, "
                               "5: they are not independent measures"]


def test_bad_requests_are_one_line_and_change_nothing(study, tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(CONFIG.replace("grips = 2", "grips = 12"), encoding="utf-8")
    code, _, err = cli(capsys, "study", "new", str(tmp_path / "other"), "--config", str(bad))
    assert code == 2 and err.strip() == f"facevalue: {bad}: task.grips is 12: expected a whole number from 1 to 9"
    assert not (tmp_path / "other").exists()
    code, _, err = cli(capsys, "study", "new", str(study))
    assert code == 2 and "already exists and is not empty" in err
    garbage = tmp_path / "garbage.bin"  # a file given as the folder: it said "already exists and is not empty"
    garbage.write_bytes(bytes(range(256)))
    code, _, err = cli(capsys, "study", "new", str(garbage))
    assert code == 2 and err == (f"facevalue: {garbage}: is a file, not a folder; expected a new folder to make the "
                                 "study in (a study's config is given with --config STUDY.toml)\n")
    assert garbage.read_bytes() == bytes(range(256))
    bad.write_text(CONFIG.replace("step_seconds = 0.2", 'step_seconds = 0.2\ncamera = "nowhere.mp4"'), encoding="utf-8")
    code, _, err = cli(capsys, "study", "new", str(tmp_path / "other"), "--config", str(bad))
    assert code == 2 and err.startswith(f"facevalue: {bad}: study.camera is 'nowhere.mp4': ") and err.count("\n") == 1
    assert not (tmp_path / "other").exists()
    code, _, err = cli(capsys, "study", "run", str(study), "--participant", "Jane Doe", "--headless",
                       "--user", "simulated")
    assert code == 2 and "expected a pseudonym such as P07" in err
    code, _, err = cli(capsys, "study", "run", str(study), "--participant", "P01", "--headless")
    assert code == 2 and "--headless needs --user simulated" in err
    code, _, err = cli(capsys, "study", "status", str(tmp_path))
    assert code == 2 and "not a study folder" in err
    (study / "study.toml").write_text(CONFIG.replace("episodes = 6", "episodes = 7"), encoding="utf-8")
    code, _, err = cli(capsys, "study", "status", str(study))
    assert code == 2 and "changed since 'study new'" in err
    assert err.count("\n") == 1


def test_the_default_study_and_forgetting_one_record(tmp_path, capsys):
    folder = tmp_path / "default"
    code, out, _ = cli(capsys, "study", "new", str(folder))
    assert code == 0 and "(the default study): 2 conditions" in out and "15 episodes a session, 0.3 s a step" in out
    sessions = tmp_path / "sessions"
    with SessionWriter(sessions, {"agent": "face-sarsa", "episodes": 1, "task": {"grips": 4}}, name="one.jsonl") as w:
        pass
    agent, critic, other = sessions / "one-agent.npz", sessions / "one-critic.npz", sessions / "notes.jsonl"
    for path in (agent, critic):
        path.write_bytes(b"weights")
    other.write_text("my own notes\n")
    code, _, err = cli(capsys, "sessions", "forget", str(w.path), str(other))
    assert code == 2 and "not a session record" in err and "nothing was deleted" in err
    assert w.path.exists() and agent.exists()
    code, out, _ = cli(capsys, "sessions", "forget", str(w.path))
    assert code == 0 and not w.path.exists() and not agent.exists() and not critic.exists() and other.exists()


def test_forgetting_a_record_in_a_study_is_logged(study, capsys):
    assert run(study, "P01").returncode == 0
    (record,) = (study / "participants" / "P01").glob("*.jsonl")
    code, out, _ = cli(capsys, "sessions", "forget", str(record))
    assert code == 0 and "logged in" in out and not record.exists()
    last = json.loads((study / "log.jsonl").read_text().splitlines()[-1])
    assert last["event"] == "record forgotten" and last["participant"] == "P01" and last["record"] == record.name
    code, out, _ = cli(capsys, "study", "status", str(study), "--json")
    assert json.loads(out)["participants"][0]["sessions"][0]["status"] == "to do"


def study_app(tmp_path, questionnaire=None, on_answers=None):
    from facevalue.tui.app import FaceValueApp
    from facevalue.engine.run.live_config import RunConfig, build_condition

    config = RunConfig(user="simulated", agent="blind", grips=1, objects=1, episodes=1, seed=0,
                       sessions_dir=str(tmp_path / "P01"))
    parts = build_condition(config, "task-sarsa", "tuned", "B")
    agreed = []
    app = FaceValueApp(config, parts=parts, timer=False, record_name="session1-B-attempt1.jsonl",
                       study={"participant": "P01", "session": 1, "condition": "B"}, on_consent=lambda: agreed.append(1),
                       consent=("a test study", "participant P01, session 1 of 2", "Press space.",
                                "Only landmarks are kept [b]here[/b]."), questionnaire=questionnaire,
                       on_answers=on_answers)
    return app, agreed, tmp_path / "P01" / "session1-B-attempt1.jsonl"


async def test_nothing_is_recorded_until_the_participant_agrees(tmp_path):
    from facevalue.tui.screens.consent import ConsentScreen

    app, agreed, record = study_app(tmp_path)
    async with app.run_test(size=(80, 24)) as pilot:
        assert isinstance(app.screen, ConsentScreen)
        text = str(app.screen.query_one("#consent-text").render())
        assert "Only landmarks are kept [b]here[/b]." in text  # the config's words as written
        await pilot.press("space", "n")  # not keys of this screen: nothing starts
        assert app.session is None and not record.parent.exists()
        await pilot.press("q")
    assert not app.consented and agreed == [] and not record.parent.exists()


async def test_a_study_session_names_its_condition_only(tmp_path):
    from facevalue.tui.screens.summary import SummaryScreen

    app, agreed, record = study_app(tmp_path)
    async with app.run_test(size=(100, 30)) as pilot:
        await pilot.press("enter")
        assert app.consented and agreed == [1] and record.is_file()
        await pilot.press("p")
        for _ in range(600):
            if isinstance(app.screen, SummaryScreen):
                break
            await pilot.press("n")
        assert isinstance(app.screen, SummaryScreen)
        shown = app.screen.text + app.query_one("#status").render().plain
        assert "condition B" in shown and "task-sarsa" not in shown
        await pilot.press("q")
    header, end = read_session(record).header, read_session(record).end
    assert header["agent"] == "B" == header["config"]["agent"] == header["config"]["variant"]
    assert header["app"] == "facevalue study run" and header["study"]["participant"] == "P01"
    assert end["agent"] == "B" and end["complete"] is True
    assert app.live.outcome().lines()[0].startswith("condition B: its agent stays hidden")
    import jsonschema

    schema = json.loads((Path(__file__).parents[2] / "docs/schemas/facevalue-session-1.schema.json").read_text())
    validator = jsonschema.Draft202012Validator(schema)
    for line in record.read_text().splitlines():
        assert not [e.message for e in validator.iter_errors(json.loads(line))]


# --- issue 26: no fake people, no leaks, owner-only, one run a participant ----------------------------


def four_condition_study(tmp_path, camera: str = "0"):
    from facevalue.engine.study.folder import Study

    conditions = "".join(f'\n[[conditions]]\nagent = "{a}"\nvariant = "tuned"\n' for a in AGENT_NAMES)
    text = CONFIG.split("[[conditions]]")[0].replace('step_seconds = 0.2', f'step_seconds = 0.2\ncamera = "{camera}"')
    return Study.create(tmp_path / "study4", text + conditions + CONFIG.split('variant = "tuned"')[-1])


def test_no_camera_is_refused_never_run_by_a_simulated_user(tmp_path, capsys):
    study = four_condition_study(tmp_path, camera="63")  # no /dev/video63 here
    before = (study.folder / "log.jsonl").read_text()
    code, _, err = cli(capsys, "study", "run", str(study.folder), "--participant", "P10")
    assert code == 2 and err.count("\n") == 1
    assert "no camera for P10's session (no camera at /dev/video63; study.camera is '63')" in err
    assert "--user simulated" in err
    assert (study.folder / "log.jsonl").read_text() == before and not (study.folder / "participants").exists()


async def test_a_camera_lost_before_consent_stops_the_study_session(tmp_path):
    """The camera was there when the run began and says it is absent at consent:
    the session stops with nothing written (outside a study a simulated user takes over)."""
    from facevalue.engine.sensor.face_source import FaceReading, FaceSource, NoCamera
    from facevalue.engine.sensor.status import FaceStatus
    from facevalue.tui.app import FaceValueApp
    from facevalue.tui.live_run import LiveRun, NoCameraError
    from facevalue.engine.run.live_config import RunConfig, build_condition

    class Gone(FaceSource):
        describe = "camera 0"

        def read(self, timeout: float = 0.5) -> FaceReading:
            time.sleep(0.02)
            return FaceReading(None, FaceStatus.NO_CAMERA, "camera 0 could not be opened")

    config = RunConfig(user="webcam", agent="blind", grips=1, objects=1, episodes=1, sessions_dir=str(tmp_path / "P01"))
    parts = build_condition(config, "task-sarsa", "tuned", "A")
    with pytest.raises(NoCameraError):
        LiveRun(config, parts, NoCamera("no camera at /dev/video0"), study={"participant": "P01"})
    agreed = []
    app = FaceValueApp(config, parts=parts, face_source=Gone(), timer=False, record_name="session1-A-attempt1.jsonl",
                       study={"participant": "P01"}, on_consent=lambda: agreed.append(1),
                       consent=("t", "participant P01", "Press space.", "The camera watches."))
    async with app.run_test(size=(80, 24)) as pilot:
        for _ in range(100):
            if app.reading is not None:
                break
            await pilot.pause(0.02)
        await pilot.press("enter")
    assert app.refused == "camera 0 could not be opened" and not app.consented and agreed == []
    assert app.live.user is None and not (tmp_path / "P01").exists()


def test_saved_agents_of_every_condition_look_alike(tmp_path, capsys):
    """Sealed: one size, no zip members, no metadata strings, whatever the
    agent; the study's key gives back the very agent (and under umask 000 the
    file is still 0600)."""
    from facevalue.engine.learning.agents import make_agent
    from facevalue.engine.learning.agents.io import load_agent
    from facevalue.engine.learning.variants import variant
    from facevalue.engine.run.live_config import RunConfig, build_condition
    from facevalue.engine.study.folder import private_dir
    from facevalue.engine.world.task import TaskConfig
    from facevalue.tui.live_run import LiveRun

    study = four_condition_study(tmp_path)
    allocation = study.allocation()
    saved = {}
    old = os.umask(0)
    try:
        folder = private_dir(study.participant_folder("P01"))
        for code in sorted(allocation.codes):
            condition = allocation.condition(study.config, code)
            config = RunConfig(user="simulated", agent="blind", grips=4, objects=None, episodes=15, seed=3,
                               sessions_dir=str(folder))
            parts = build_condition(config, condition.agent, condition.variant, code)
            parts.seal = study.save_sealed
            live = LiveRun(config, parts, record_name=f"session1-{code}-attempt1.jsonl", study={"participant": "P01"})
            live.begin()
            for _ in range(120):  # past the face basis' warm-up: its vectors are saved too
                live.tick(None)
            live.save()
            live.close()
            saved[code] = (live.saved_path, condition, parts.agent.learner)
    finally:
        os.umask(old)
    paths = [p for p, _, _ in saved.values()]
    assert [p.name for p in paths] == [f"session1-{c}-attempt1-agent.sealed" for c in sorted(saved)]
    assert len({p.stat().st_size for p in paths}) == 1 and not list(folder.glob("*.npz"))
    for path in paths:
        blob = path.read_bytes()
        assert oct(path.stat().st_mode & 0o777) == "0o600"
        assert not zipfile.is_zipfile(path)
        for word in (b"kind", b"n_features", b"theta", b"critic", b"sarsa", b"actor", b".npy", b"metadata"):
            assert word not in blob and word.decode().encode("utf-16-le") not in blob, (path, word)
    for code, (path, condition, learner) in saved.items():
        with pytest.raises(ValueError, match=f"{path}: a study's sealed agent file"):
            read_metadata(path)
        out = tmp_path / f"{code}.npz"
        assert cli(capsys, "study", "unseal", str(study.folder), str(path), "--out", str(out), "--reason", "test")[0] == 0
        fresh = make_agent(condition.agent, TaskConfig(grips=4, objects=None), np.random.default_rng(9),
                           variant(condition.variant, condition.agent))
        load_agent(out, fresh.learner, fresh.face, fresh.evidence)
        mine = learner.w.weights if hasattr(learner, "w") else learner.theta
        theirs = fresh.learner.w.weights if hasattr(fresh.learner, "w") else fresh.learner.theta
        assert np.array_equal(mine, theirs)
    other = four_condition_study(tmp_path / "other")
    code, _, err = cli(capsys, "study", "unseal", str(other.folder), str(paths[0]), "--out", str(tmp_path / "x.npz"),
                     "--reason", "test")
    assert code == 2 and "does not match this study's key" in err and not (tmp_path / "x.npz").exists()


def modes(*folders: Path) -> dict[str, str]:
    """Every path below ``folders`` (and each folder) with a mode other than 0700 for folders, 0600 for files."""
    wrong = {}
    for top in folders:
        for path in [top, *top.rglob("*")]:
            want = 0o700 if path.is_dir() else 0o600
            if path.stat().st_mode & 0o777 != want:
                wrong[str(path)] = oct(path.stat().st_mode & 0o777)
    return wrong


def check_codebook(folder: Path, tables=("episodes", "sessions", "answers")) -> dict:
    """The codebook beside the CSVs: every column of each in order, with a
    type, units, a description; every cell of its type, within its levels
    (an empty cell only where the codebook says one may be); and pandas
    reads each table with the codebook's types. Returns the codebook."""
    import pandas as pd

    book = json.loads((folder / "codebook.json").read_text())
    markdown = (folder / "codebook.md").read_text()
    assert book["format"] == "facevalue-study-codebook/2" and sorted(book["tables"]) == sorted(tables)
    dtypes = {"integer": "Int64", "number": "Float64", "string": "string", "boolean": "boolean"}
    for name, table in book["tables"].items():
        assert f"## `{name}.csv`" in markdown
        with open(folder / table["file"], newline="") as f:
            reader = csv.DictReader(f)
            rows = list(reader)
        assert reader.fieldnames == [c["name"] for c in table["columns"]], name
        for c in table["columns"]:
            assert c["type"] in dtypes and "units" in c and c["description"], (name, c)
            assert f"| `{c['name']}` | {c['type']} |" in markdown
            for row in rows:
                cell = row[c["name"]]
                if cell == "":
                    assert "missing" in c, (name, c["name"], row)
                    continue
                value = {"integer": int, "number": float, "string": str, "boolean": str}[c["type"]](cell)
                if c["type"] == "boolean":  # true/false, as the codebook says, not 0/1
                    assert (c["true_values"], c["false_values"]) == (["true"], ["false"])
                    assert value in ("true", "false"), (name, c["name"], value)
                    value = value == "true"
                if "levels" in c:
                    assert value in c["levels"], (name, c["name"], value)
        frame = pd.read_csv(folder / table["file"], keep_default_na=False, na_values=[""],
                            dtype={c["name"]: dtypes[c["type"]] for c in table["columns"]})
        assert len(frame) == len(rows)
        for c in table["columns"]:
            if c["type"] == "boolean":  # read as booleans, each the cell's
                assert frame[c["name"]].dtype == "boolean"
                assert list(frame[c["name"]]) == [r[c["name"]] == "true" for r in rows], (name, c["name"])
    return book


def test_headless_sessions_under_umask_000_are_private_and_paced_alike(tmp_path):
    """Under umask 000, everything the study writes (its folders, records,
    log, locks and the unblinded CSVs) is 0700/0600; and a headless session's
    record steps 2 ms apart, whatever the agent, as its log's times do."""
    from facevalue.tui.commands.study import HEADLESS_STEP_SECONDS

    config = tmp_path / "study.toml"
    config.write_text(CONFIG, encoding="utf-8")
    folder = tmp_path / "deep" / "er" / "study"

    def facevalue(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, "-m", "facevalue.tui.cli", *args], capture_output=True, text=True,
                              cwd=tmp_path, umask=0, stdin=subprocess.DEVNULL, timeout=120)

    assert facevalue("study", "new", str(folder), "--config", str(config)).returncode == 0
    for _ in range(2):
        result = facevalue("study", "run", str(folder), "--participant", "P01", "--user", "simulated", "--headless")
        assert result.returncode == 0, result.stderr
    out = tmp_path / "csv" / "out"
    assert facevalue("study", "report", str(folder), "--unblind", "--reason", "test", "--no-plot", "--csv", str(out)).returncode == 0
    assert modes(tmp_path / "deep", tmp_path / "csv") == {}
    assert (folder / "participants").is_dir() and (out / "sessions.csv").is_file()

    events = [json.loads(line) for line in (folder / "log.jsonl").read_text().splitlines()]
    gaps = {}
    for record in sorted((folder / "participants" / "P01").glob("*.jsonl")):
        steps = read_session(record).steps
        gaps[record.name] = np.diff([s["time"] for s in steps])
        assert np.allclose(gaps[record.name], HEADLESS_STEP_SECONDS, atol=1.5e-4), record.name
        began = next(e["time"] for e in events if e["event"] == "consented" and e["record"] == record.name)
        ended = next(e["time"] for e in events if e["event"] == "ended" and e["record"] == record.name)
        assert ended - began >= len(steps) * HEADLESS_STEP_SECONDS - 0.01
    assert len(gaps) == 2 and len({round(float(np.median(g)), 4) for g in gaps.values()}) == 1


def test_a_participant_runs_one_session_at_a_time(study, capsys):
    """A second run of P42 while the first runs (a real process, in a real
    terminal) is refused, and so is forgetting P42; status says it runs.
    Once the first is killed with SIGKILL, its lock file is left, but the
    kernel has let go of its flock, and the next run of P42 takes it over."""
    t, p42 = tui_session(study, "P42")
    until(lambda: any(has_step(r) for r in p42.glob("*.jsonl")))
    second = run(study, "P42", "--incomplete", "repeat")
    assert second.returncode == 2 and second.stderr.count("\n") == 1
    assert f"facevalue: P42's session is running elsewhere (pid {t.process.pid}, since " in second.stderr
    code, _, err = cli(capsys, "study", "forget", str(study), "--participant", "P42", "--yes")
    assert code == 2 and "P42's session is running elsewhere" in err and p42.is_dir()
    code, out, _ = cli(capsys, "study", "status", str(study), "--json")
    (p,) = json.loads(out)["participants"]
    assert p["running"] and p["sessions"][0]["attempts"][-1]["ended"] == "running"
    assert len(list(p42.glob("*.jsonl"))) == 1  # the second never began an attempt
    assert run(study, "P43").returncode == 0  # another participant meanwhile: not held
    os.killpg(t.process.pid, signal.SIGKILL)
    t.wait()
    # kill -9 runs no finally: its lock file is left, naming a process that is gone, but not held
    [left] = (study / "locks").iterdir()
    assert json.loads(left.read_text())["pid"] == t.process.pid
    code, out, _ = cli(capsys, "study", "status", str(study), "--json")
    (p, _) = json.loads(out)["participants"]
    assert not p["running"] and p["sessions"][0]["attempts"][-1]["ended"] == "killed"
    result = run(study, "P42", "--incomplete", "repeat")
    assert result.returncode == 0, result.stderr
    assert not list((study / "locks").iterdir())  # released: nothing left behind


# --- issue 26, 6: three conditions ----------------------------------------------------------------------

#: A three-condition study beside the two-condition one: three participants, 3 episodes a session, keep
#: its 9 sessions (run in the test's process) short.
CONFIG3 = CONFIG.replace("episodes = 6", "episodes = 3").replace(
    '[text]', '[[conditions]]\nagent = "face-ac"\nvariant = "tuned"\n\n[text]')


def holm_by_hand(p: list[float]) -> list[float]:
    """Holm's adjusted p-values, written out as the definition has them."""
    m, ranked = len(p), sorted(range(len(p)), key=lambda i: p[i])
    out = [0.0] * m
    for place, i in enumerate(ranked):
        out[i] = min(1.0, max((m - j) * p[ranked[j]] for j in range(place + 1)))
    return out


def test_a_three_condition_study_has_friedman_holm_and_an_order_effect_over_every_session(tmp_path, capsys):
    from facevalue.engine.study.folder import Study

    folder = Study.create(tmp_path / "study3", CONFIG3).folder
    people = ["P01", "P02", "P03"]
    for participant in people:
        for _ in range(3):
            code, _, err = cli(capsys, "study", "run", str(folder), "--participant", participant, "--user", "simulated",
                               "--headless")
            assert code == 0, err
    code, out, _ = cli(capsys, "study", "report", str(folder), "--json")
    report = json.loads(out)
    assert report["conditions"] == ["A", "B", "C"] and report["complete_participants"] == 3
    assert report["protocol"]["plan"]["participants"] == 12 and report["protocol"]["deviations"] == []
    assert "Friedman's test over the conditions" in report["protocol"]["plan"]["tests"]
    by_code, by_place = {}, {}
    for person in report["participants"]:
        for s in person["sessions"]:
            (record,) = (folder / "participants" / person["participant"]).glob(f"session{s['session']}-*.jsonl")
            by_code[(person["participant"], s["condition"])] = by_place[(person["participant"], s["session"])] = \
                measures_of(record)
    omnibus, order = report["omnibus"], report["order_effect"]
    assert omnibus["test"] == "friedman" and (omnibus["n"], omnibus["k"]) == (3, 3)
    assert [(c["a"], c["b"], c["n"]) for c in report["comparisons"]] == [("A", "B", 3), ("A", "C", 3), ("B", "C", 3)]
    assert order["n"] == 3 and order["sessions"] == 3 and sum(order["orders"].values()) == 3
    assert [(c["a"], c["b"]) for c in order["pairwise"]] == [("session 1", "session 2"), ("session 1", "session 3"),
                                                             ("session 2", "session 3")]
    for m in MEASURES:
        for result, keys, values in ((omnibus, "ABC", by_code), (order["omnibus"], (1, 2, 3), by_place)):
            samples = [[values[(p, k)][m] for p in people] for k in keys]
            r = result["measures"][m]
            assert r["means"] == [np.mean(s) for s in samples]
            if r["p_value"] is not None:
                expected = stats.friedmanchisquare(*samples)
                assert np.isclose(r["statistic"], expected.statistic) and np.isclose(r["p_value"], expected.pvalue)
                assert np.isclose(r["kendalls_w"], expected.statistic / (3 * 2))
            else:
                assert all(len(set(row)) == 1 for row in zip(*samples)) and r["note"]
        for pairs, values in ((report["comparisons"], by_code), (order["pairwise"], by_place)):
            raw = []
            for c in pairs:
                a, b = ((c["a"], c["b"]) if pairs is report["comparisons"]
                        else (int(c["a"].split()[1]), int(c["b"].split()[1])))
                t = stats.ttest_rel([values[(p, a)][m] for p in people], [values[(p, b)][m] for p in people])
                assert c["measures"][m]["p_value"] is None or np.isclose(c["measures"][m]["p_value"], t.pvalue)
                raw.append(c["measures"][m]["p_value"])
            defined = [i for i, p in enumerate(raw) if p is not None]
            adjusted = holm_by_hand([raw[i] for i in defined])
            for i, expected in zip(defined, adjusted):
                assert np.isclose(pairs[i]["measures"][m]["p_value_holm"], expected)
    code, out, _ = cli(capsys, "study", "report", str(folder), "--no-plot")
    out = " ".join(out.split())  # as wide as the terminal the tests run in
    assert "the conditions: Friedman's test over the 3 participants with all 3" in out
    assert "order effect: session 1 against session 3, over 3 participants" in out and "Holm" in out
    assert "note: with 3 episodes a session, the first five and the last five share episodes 1, 2, 3" in out


# --- issue 26, 7: unblinding held -----------------------------------------------------------------------


def test_a_key_kept_apart_is_needed_checked_and_every_unblinding_says_who_and_why(tmp_path, capsys):
    import getpass

    config = tmp_path / "study.toml"
    config.write_text(CONFIG, encoding="utf-8")
    folder, key = tmp_path / "study", tmp_path / "stick" / "key.json"
    code, _, err = cli(capsys, "study", "new", str(folder), "--config", str(config), "--key", str(folder / "k.json"))
    assert code == 2 and "is inside the study folder" in err and not folder.exists()
    code, out, _ = cli(capsys, "study", "new", str(folder), "--config", str(config), "--key", str(key))
    assert code == 0 and f"--key {key}" in out
    assert not (folder / "allocation.json").exists() and oct(key.stat().st_mode & 0o777) == "0o600"
    assert not names_an_agent("".join(p.read_text() for p in folder.rglob("*") if p.name != "study.toml"))
    simulated = ("--participant", "P01", "--user", "simulated", "--headless")
    code, _, err = cli(capsys, "study", "run", str(folder), *simulated)
    assert code == 2 and "kept apart from the folder (study new --key): expected --key FILE" in err
    assert not (folder / "participants").exists() and "enrolled" not in (folder / "log.jsonl").read_text()
    for _ in range(2):
        code, _, err = cli(capsys, "study", "run", str(folder), "--key", str(key), *simulated)
        assert code == 0 and "unblinded" not in err
    code, out, _ = cli(capsys, "study", "status", str(folder))
    assert "(blind)" in out

    # no reason, no key, another study's key, or a hand-edited one: refused, and nothing is logged
    before = (folder / "log.jsonl").read_text()
    code, _, err = cli(capsys, "study", "report", str(folder), "--unblind", "--key", str(key))
    assert code == 2 and "--unblind needs --reason TEXT" in err
    code, _, err = cli(capsys, "study", "report", str(folder), "--unblind", "--reason", "analysis")
    assert code == 2 and "expected --key FILE" in err
    other = tmp_path / "other-key.json"
    assert cli(capsys, "study", "new", str(tmp_path / "other"), "--config", str(config), "--key", str(other))[0] == 0
    edited = json.loads(key.read_text())
    edited["codes"] = {"A": edited["codes"]["B"], "B": edited["codes"]["A"]}  # the codes swapped by hand
    swapped = tmp_path / "swapped.json"
    swapped.write_text(json.dumps(edited) + "\n")
    for wrong in (other, swapped):
        code, _, err = cli(capsys, "study", "report", str(folder), "--unblind", "--reason", "x", "--key", str(wrong))
        assert code == 2 and f"{wrong}: not the allocation 'study new' wrote for {folder}" in err
        assert err.count("\n") == 1
        code, _, err = cli(capsys, "study", "run", str(folder), "--key", str(wrong), *simulated[:2],
                           "--participant", "P02", *simulated[2:])
        assert code == 2 and "not the allocation 'study new' wrote" in err
    assert (folder / "log.jsonl").read_text() == before

    code, out, _ = cli(capsys, "study", "report", str(folder), "--unblind", "--reason", "the planned analysis",
                       "--key", str(key), "--json")
    assert code == 0 and set(json.loads(out)["agents"].values()) == {"face-sarsa (tuned)", "task-sarsa (tuned)"}
    last = json.loads((folder / "log.jsonl").read_text().splitlines()[-1])
    assert last["event"] == "unblinded" and last["by"] == getpass.getuser()
    assert last["reason"] == "the planned analysis" and last["key_apart"] is True
    code, out, _ = cli(capsys, "study", "status", str(folder))
    out = " ".join(out.split())
    assert "(blind)" not in out and "(unblinded " in out
    assert f"by {getpass.getuser()}: the planned analysis" in out
    code, out, _ = cli(capsys, "study", "status", str(folder), "--json")
    (said,) = json.loads(out)["unblindings"]
    assert said["by"] == getpass.getuser() and said["reason"] == "the planned analysis"
    code, _, err = cli(capsys, "study", "run", str(folder), "--key", str(key), *simulated[:2], "--participant", "P02",
                       *simulated[2:])
    assert code == 0 and "warning: this study was unblinded (unblinded " in err and "the planned analysis" in err


def test_a_hand_edited_allocation_in_the_folder_is_refused_by_name(study, capsys):
    path = study / "allocation.json"
    edited = json.loads(path.read_text())
    edited["codes"] = {"A": edited["codes"]["B"], "B": edited["codes"]["A"]}
    path.write_text(json.dumps(edited) + "\n")
    code, _, err = cli(capsys, "study", "report", str(study), "--unblind", "--reason", "analysis")
    assert code == 2 and err.startswith(f"facevalue: {path}: not the allocation 'study new' wrote") and \
        err.count("\n") == 1
    code, _, err = cli(capsys, "study", "run", str(study), "--participant", "P01", "--user", "simulated", "--headless")
    assert code == 2 and f"{path}: not the allocation" in err and not (study / "participants").exists()
    assert "unblinded" not in (study / "log.jsonl").read_text()


# --- issue 26: the questions after each session -----------------------------------------------------------

ANSWERS = {"tlx_mental": 50, "tlx_physical": 10, "tlx_temporal": 35, "tlx_performance": 20, "tlx_effort": 45,
           "tlx_frustration": 30, "satisfaction": 5, "trust": 4, "blinding_check": "don't know", "comment": "fine"}


def answers_file(folder: Path, name: str, **changed) -> Path:
    path = folder / name
    answers = {**ANSWERS, **changed}
    if path.suffix == ".json":
        path.write_text(json.dumps(answers))
    else:
        path.write_text("".join(f"{k} = {json.dumps(v)}\n" for k, v in answers.items()))
    return path


def test_headless_answers_are_checked_kept_owner_only_tidy_and_reported(tmp_path, capsys):
    from facevalue.engine.study.folder import Study

    folder = Study.create(tmp_path / "study", CONFIG.replace("episodes = 6", "episodes = 3")).folder
    simulated = ("--user", "simulated", "--headless")
    for bad, message in (({"trust": 9}, "trust is 9: expected a whole number from 1 to 7"),
                         ({"tlx_effort": 42}, "tlx_effort is 42: expected a whole number from 0 to 100 in steps of 5"),
                         ({"blinding_check": "B"}, "blinding_check is 'B': expected one of 'yes', 'no', \"don't know\""),
                         ({"truts": 3}, "'truts' is not a question of this study; expected one of tlx_mental")):
        path = answers_file(tmp_path, "bad.json", **bad)
        code, _, err = cli(capsys, "study", "run", str(folder), "--participant", "P01", *simulated,
                           "--answers", str(path))
        assert code == 2 and err.startswith(f"facevalue: --answers {path}: {message}") and err.count("\n") == 1
    (tmp_path / "bad.toml").write_text("trust = \n")
    code, _, err = cli(capsys, "study", "run", str(folder), "--participant", "P01", *simulated,
                       "--answers", str(tmp_path / "bad.toml"))
    assert code == 2 and "bad.toml: not TOML" in err
    code, _, err = cli(capsys, "study", "run", str(folder), "--participant", "P01", "--user", "simulated",
                       "--answers", str(path))
    assert code == 2 and "is for --headless runs" in err
    assert not (folder / "participants").exists() and "enrolled" not in (folder / "log.jsonl").read_text()

    given = {}
    for n, participant in enumerate(("P01", "P02", "P03")):
        for session in (1, 2):
            changed = {"trust": 1 + n + 2 * session, "tlx_effort": 5 * (n + session), "blinding_check": "yes"}
            if participant == "P03" and session == 2:
                changed = {"satisfaction": None}  # not answered: left out of its pairs
            path = answers_file(tmp_path, f"{participant}-{session}.toml", **changed)
            answers = {k: v for k, v in {**ANSWERS, **changed}.items() if v is not None}
            if path.suffix == ".toml":
                path.write_text("".join(f"{k} = {json.dumps(v)}\n" for k, v in answers.items()))
            code, _, err = cli(capsys, "study", "run", str(folder), "--participant", participant, *simulated,
                               "--answers", str(path))
            assert code == 0, err
            given[(participant, session)] = answers
    code, _, err = cli(capsys, "study", "run", str(folder), "--participant", "P04", *simulated)  # skips them
    assert code == 0
    assert not list((folder / "participants" / "P04").glob("*answers*"))
    kept = sorted((folder / "participants").rglob("*-answers.json"))
    assert len(kept) == 6 and modes(folder) == {}
    assert sum(e["event"] == "answered" for e in map(json.loads, (folder / "log.jsonl").read_text().splitlines())) == 6

    code, out, _ = cli(capsys, "study", "report", str(folder), "--json", "--csv", str(tmp_path / "csv"))
    q = json.loads(out)["questionnaire"]
    report = json.loads(out)
    assert q["participants"] == 3 and [i["id"] for i in q["items"]][-2:] == ["blinding_check", "comment"]
    code_of = {(p["participant"], s["session"]): s["condition"] for p in report["participants"] for s in p["sessions"]}
    by = {(p, code_of[(p, n)]): a for (p, n), a in given.items()}
    people = ["P01", "P02", "P03"]
    for measure in ("trust", "tlx_effort", "tlx_raw", "satisfaction"):
        def score(p, c):
            a = by[(p, c)]
            if measure == "tlx_raw":
                return np.mean([a[k] for k in ANSWERS if k.startswith("tlx_")])
            return a.get(measure)
        pairs = [(score(p, "A"), score(p, "B")) for p in people if None not in (score(p, "A"), score(p, "B"))]
        (c,) = q["comparisons"]
        r = c["measures"][measure]
        assert r["n"] == len(pairs) == (2 if measure == "satisfaction" else 3)
        assert np.isclose(q["per_condition"]["A"][measure]["mean"], np.mean([score(p, "A") for p in people
                                                                              if score(p, "A") is not None]))
        if measure == "trust":
            expected = stats.ttest_rel(*zip(*pairs))
            assert np.isclose(r["p_value"], expected.pvalue) and np.isclose(r["mean_difference"],
                                                                             np.mean(np.subtract(*zip(*pairs))))
    assert q["per_condition"]["A"]["blinding_check"]["yes"] + q["per_condition"]["B"]["blinding_check"]["yes"] == 5
    assert q["per_condition"]["A"]["comment"]["written"] + q["per_condition"]["B"]["comment"]["written"] == 6
    with open(tmp_path / "csv" / "answers.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 6 * 10 and modes(tmp_path / "csv") == {}
    book = check_codebook(tmp_path / "csv")
    assert [i["id"] for i in book["tables"]["answers"]["items"]] == list(ANSWERS)
    (agent,) = [c for c in book["tables"]["answers"]["columns"] if c["name"] == "agent"]
    assert "levels" not in agent  # blind: no agent named, not even as a level
    # the README's pandas example, as it is written, on these tables
    readme = (Path(__file__).parents[2] / "README.md").read_text()
    block = readme.split("read into pandas or R with every column typed:\n\n```python\n")[1].split("```")[0]
    (tmp_path / "csv").rename(tmp_path / "out")
    here = os.getcwd()
    os.chdir(tmp_path)
    try:
        names: dict = {}
        exec(block, names)
    finally:
        os.chdir(here)
        (tmp_path / "out").rename(tmp_path / "csv")
    assert names["sessions"]["total_steps"].dtype == "Int64" and len(names["sessions"]) == 6
    assert names["trust"].shape == (3, 2)
    one = {r["item"]: r for r in rows if r["participant"] == "P03" and r["session"] == "2"}
    assert one["satisfaction"]["value"] == "" == one["satisfaction"]["text"]  # unanswered: both empty
    assert one["trust"]["value"] == "4" and one["trust"]["text"] == "" and one["trust"]["kind"] == "scale"
    assert one["blinding_check"]["text"] == "don't know" and one["comment"]["instrument"] == "free_text"
    # every export says when, who and how the attempt ended
    assert {(r["user"], r["ended"], r["complete"]) for r in rows} == {("simulated", "done", "true")}
    assert all(float(r["started"]) > 0 and float(r["seconds"]) > 0 for r in rows)
    assert {r["source"] for r in rows} == {f"--answers {tmp_path / f'{p}-{n}.toml'}" for p in people for n in (1, 2)}
    code, out, _ = cli(capsys, "study", "report", str(folder), "--no-plot")
    out = " ".join(out.split())
    assert "the questions after each session, over the 3 participants" in out
    assert "raw NASA-TLX" in out and "blinding_check: yes" in out
    record = kept[0].with_name(kept[0].name.replace("-answers.json", ".jsonl"))
    assert cli(capsys, "sessions", "forget", str(record))[0] == 0 and not kept[0].exists()  # the answers go too


async def test_the_questions_after_a_study_session_come_before_the_end_screen(tmp_path):
    from facevalue.engine.study.config import DEFAULT_CONFIG, parse_config
    from facevalue.tui.screens.questionnaire import QuestionnaireScreen
    from facevalue.tui.screens.summary import SummaryScreen

    questionnaire = parse_config(DEFAULT_CONFIG).questionnaire
    given = []
    app, agreed, record = study_app(tmp_path, questionnaire, given.append)
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.press("enter", "p")
        for _ in range(600):
            if isinstance(app.screen, QuestionnaireScreen):
                break
            await pilot.press("n")
        screen = app.screen
        assert isinstance(screen, QuestionnaireScreen) and app.session.finished and given == []

        def shown() -> str:
            return str(screen.query_one("#questionnaire-text").render())

        assert "Mental demand" in shown() and "question 1 of 10" in shown() and "condition B" in shown()
        await pilot.press("enter")  # nothing chosen: it asks, and stays
        assert "choose an answer first" in shown() and screen.index == 0
        await pilot.press("right", "right", "right", "left")  # from the middle: 50, 55, 60, 55
        assert "your answer: 55" in shown()
        await pilot.press("enter")
        await pilot.press("left", "enter")  # physical: 50
        await pilot.press("up")  # back to physical, kept
        assert "Physical demand" in shown() and "your answer: 50" in shown()
        await pilot.press("left", "enter")  # 45
        for _ in range(4):  # temporal to frustration: left unanswered
            await pilot.press("escape")
        assert "satisfied" in shown()
        await pilot.press("6", "enter", "9")  # trust: 9 is off its 1-7 scale, nothing chosen
        assert "not chosen yet" in shown()
        await pilot.press("2", "enter")
        assert "learned from your face" in shown()
        await pilot.press("right", "right", "enter")  # yes, then no
        await pilot.press(*"ok, q and s", "enter")  # typed, not keys of the app
        assert isinstance(app.screen, SummaryScreen)
        await pilot.press("q")
    assert given == [{"tlx_mental": 55, "tlx_physical": 45, "tlx_temporal": None, "tlx_performance": None,
                      "tlx_effort": None, "tlx_frustration": None, "satisfaction": 6, "trust": 2,
                      "blinding_check": "no", "comment": "ok, q and s"}]
    assert questionnaire.check(given[0], "the screen") == given[0]


# --- issue 26: the protocol lock ---------------------------------------------------------------------------


def test_the_plan_is_locked_at_study_new_and_the_report_names_each_deviation(tmp_path, capsys):
    from facevalue.engine.study.config import config_hash
    from facevalue.engine.study.folder import Study

    text = CONFIG.replace("episodes = 6", "episodes = 1").replace(
        "[text]", '[plan]\nparticipants = 2\nmeasures = ["total_steps", "presses"]\nstopping_rule = "two, then stop"\n\n'
        "[questionnaire]\nenabled = false\n\n[text]")
    folder = Study.create(tmp_path / "study", text).folder
    protocol = json.loads((folder / "protocol.json").read_text())
    assert protocol["format"] == "facevalue-study-protocol/1" and protocol["config_sha256"] == config_hash(text)
    assert protocol["plan"]["participants"] == 2 and protocol["plan"]["measures"] == ["total_steps", "presses"]
    assert protocol["plan"]["stopping_rule"] == "two, then stop" and protocol["plan"]["alpha"] == 0.05
    assert "paired t-test (two-sided)" in protocol["plan"]["tests"]
    assert json.loads((folder / "study.json").read_text())["protocol_sha256"] == \
        config_hash((folder / "protocol.json").read_text())
    assert oct((folder / "protocol.json").stat().st_mode & 0o777) == "0o600"

    def report() -> tuple[dict, str]:
        code, out, _ = cli(capsys, "study", "report", str(folder), "--json")
        assert code == 0
        code, text, _ = cli(capsys, "study", "report", str(folder), "--no-plot")
        return json.loads(out), " ".join(text.split())

    for participant in ("P01", "P02"):
        for _ in range(2):
            assert cli(capsys, "study", "run", str(folder), "--participant", participant, "--user", "simulated",
                       "--headless")[0] == 0
    data, text = report()
    assert data["protocol"]["deviations"] == ["not in the plan (exploratory): first_five_steps, last_five_steps"]
    assert "protocol (locked at study new" in text and "2 participants planned" in text
    assert "deviation from the protocol: not in the plan (exploratory): first_five_steps" in text
    assert cli(capsys, "study", "run", str(folder), "--participant", "P03", "--user", "simulated", "--headless")[0] == 0
    data, text = report()
    assert data["protocol"]["deviations"][0] == "3 participants enrolled, more than the 2 planned"
    assert cli(capsys, "study", "run", str(folder), "--participant", "P03", "--user", "simulated", "--headless")[0] == 0
    data, text = report()
    assert data["protocol"]["deviations"][0] == "3 participants completed every session, more than the 2 planned"
    assert "deviation from the protocol: 3 participants completed every session, more than the 2 planned" in text

    # the plan stays as it was made
    path = folder / "protocol.json"
    path.write_text(path.read_text().replace('"participants": 2', '"participants": 3'))
    code, _, err = cli(capsys, "study", "report", str(folder))
    assert code == 2 and f"{path}: changed since 'study new'" in err and err.count("\n") == 1


def test_the_questions_in_a_real_terminal_are_kept_as_the_participants(tmp_path):
    """study run in a terminal: the questions come after the last episode,
    before the end screen, and what the participant chose is written beside
    the record as theirs."""
    from facevalue.engine.study.folder import Study

    text = CONFIG.replace("episodes = 6", "episodes = 1").replace("step_seconds = 0.2", "step_seconds = 0.05") \
        .replace("grips = 2", "grips = 1").replace("[text]", "[questionnaire]\nnasa_tlx = false\nfree_text = false\n\n[text]")
    folder = Study.create(tmp_path / "study", text).folder
    t = Terminal(["study", "run", str(folder), "--participant", "P01", "--user", "simulated"], tmp_path, size=(100, 30))
    t.read_until("I agree")
    t.send("\r")
    t.read_until("question 1 of 3")
    assert not list((folder / "participants" / "P01").glob("*answers*"))
    for key, then in (("6", "question 2 of 3"), ("3", "question 3 of 3"), ("1", "Session finished")):
        t.send(key)
        t.read_until(f"your answer: {key}" if key != "1" else "1 yes")
        t.send("\r")
        t.read_until(then)
    t.send("q")
    t.read_until("Quit?")  # the agent unsaved: asked
    t.send("y")
    t.read_until("next: facevalue study run")
    assert t.wait() == 0
    (path,) = (folder / "participants" / "P01").glob("*-answers.json")
    kept = json.loads(path.read_text())
    assert kept["source"] == "participant" and kept["answers"] == {"satisfaction": 6, "trust": 3, "blinding_check": "yes"}
    assert oct(path.stat().st_mode & 0o777) == "0o600"
    last = [json.loads(line) for line in (folder / "log.jsonl").read_text().splitlines()]
    assert [e["event"] for e in last][-2:] == ["answered", "ended"] and last[-2]["answered"] == 3
