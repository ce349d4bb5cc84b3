"""The report's and the pilot's tables fit the terminal they are printed
to, the report counts what was recorded, and the plots tell their lines
apart without colour."""

from __future__ import annotations

import re
from pathlib import Path
from types import SimpleNamespace

import pytest
from rich.console import Console

from facevalue.engine.run.record import SessionRecord
from facevalue.tui.pilot_view import pilot_plots, pilot_table, report_plot, report_table, session_summary


def summary(file, agent="face-sarsa", user="default-0", task="2 grips, new objects", steps=525):
    return {"file": file, "agent": agent, "user": user, "task": task, "planned": 15, "episodes": 15,
            "unfinished_steps": 0, "total_steps": steps, "presses": 47, "last_five": 40.0, "turned_back": 5,
            "truncated": 0}


def render(summaries, width):
    console = Console(width=width, record=True, color_system=None)
    console.print(report_table(summaries, width=width))
    return console.export_text()


def test_a_pilot_runs_records_fit_80_columns_with_every_number_whole():
    run = "sessions/20261213-162929-ba61-infinite-infinite-grips-2-"
    summaries = [summary(f"{run}{agent}-user00{u}.jsonl", agent, f"default-{u}", steps=500 + 100 * u + i)
                 for i, agent in enumerate(("face-sarsa", "oracle", "task-sarsa")) for u in range(2)]
    text = render(summaries, 80)
    assert max(len(line) for line in text.splitlines()) <= 80
    assert "2 grips, new objects" in text.splitlines()[0]  # one task: said in the title
    for s in summaries:
        assert f"{s['total_steps']}" in text
    (header,) = [line for line in text.splitlines() if "agent" in line]
    assert "session" not in header  # the names say only agent and user: no column for them


def test_names_in_a_mixed_folder_keep_what_tells_them_apart_and_the_numbers_whole():
    summaries = [summary("sessions/20261213-162538-face-sarsa-def18c.jsonl", task="4 grips, 4 objects", steps=12345),
                 summary("sessions/20261213-162744-54b4-infinite-infinite-grips-2-face-sarsa-user000.jsonl")]
    text = render(summaries, 120)
    assert max(len(line) for line in text.splitlines()) <= 120
    # the agent, user and task have their own columns, so they leave the names, as does the common date
    assert "12345" in text and "162538-def18c" in text and "162538-face-sarsa" not in text
    assert "162744-54b4" in text and "infinite-grips-2" not in text and "(20261213-…)" in text


def test_rows_of_two_runs_and_a_cut_session_are_told_apart_on_one_line_each():
    runs = {"162744-54b4": "2 grips, new objects", "163012-9f0e": "4 grips, new objects"}
    summaries = [summary(f"a/20261213-{run}-infinite-infinite-grips-{task[0]}-{agent}-user00{u}.jsonl", agent,
                         f"default-{u}", task) for run, task in runs.items()
                 for agent in ("face-sarsa", "task-sarsa") for u in range(2)]
    summaries.append({**summary("b/20261213-170101-face-sarsa-0a1b2c.jsonl", task="4 grips, 4 objects"),
                      "episodes": 0, "unfinished_steps": 232, "total_steps": 232, "last_five": None})
    summaries.append(summary("b/first.jsonl"))
    for width in (80, 120):
        text = render(summaries, width)
        lines = text.splitlines()
        assert max(len(line) for line in lines) <= width
        rows = [line for line in lines if "default-" in line]
        assert len(rows) == len(summaries)  # nothing wraps
        # each row's session is the end of its name (the run's or the session's tag), the rest being common
        names = [row.split()[0].lstrip("…") for row in rows]
        assert len(set(names)) == 4 and names[-1] == "first"
        stamps = [f"20261213-{run}" for run in runs for _ in range(4)] + ["20261213-170101-0a1b2c"]
        assert all(stamp.endswith(name) for stamp, name in zip(stamps, names))
        assert all(f" {task} " in rows[i] for i, task in ((0, "2g ∞"), (4, "4g ∞"), (8, "4g 4o")))
        assert "0/15 (+232)" in rows[8] and "g: grips, o: objects, ∞: a new object" in " ".join(lines)


def record(steps, episodes):
    return SessionRecord(path=Path("s.jsonl"), header={"agent": "face-sarsa", "episodes": 15,
                                                       "task": {"grips": 4, "objects": None}},
                         steps=steps, episodes=episodes)


def test_steps_and_presses_count_every_recorded_step_an_episode_cut_off_included():
    def steps(episode, n, pressed):
        return [{"type": "step", "episode": episode, "step": k + 1, "pressed": k in pressed} for k in range(n)]

    first_cut = session_summary(record(steps(0, 232, range(0, 170, 5)), []))
    assert (first_cut["total_steps"], first_cut["presses"], first_cut["unfinished_steps"]) == (232, 34, 232)
    assert first_cut["episodes"] == 0 and first_cut["steps"] == [] and first_cut["last_five"] is None
    finished = {"type": "episode", "episode": 0, "steps": 20, "presses": 2, "turned_back_before_press": 1,
                "truncated": False}
    later_cut = session_summary(record(steps(0, 20, {3, 9}) + steps(1, 7, {6}), [finished]))
    assert (later_cut["total_steps"], later_cut["presses"], later_cut["unfinished_steps"]) == (27, 3, 7)
    assert later_cut["steps"] == [20] and later_cut["last_five"] == 20.0  # finished episodes only
    row = [line for line in render([first_cut], 80).splitlines() if "face-sarsa" in line]
    assert row[0].split()[-6:] == ["(+232)", "232", "34", "-", "0", "0"]


def test_the_pilot_table_keeps_every_column_readable_at_80_columns():
    from facevalue.engine.experiments.pilot import PilotConfig, run_pilot

    for experiment in ("infinite", "transfer"):
        results = run_pilot(PilotConfig(experiment, users=2, episodes=2, grips=(2,), max_steps=60))
        for width in (80, 140):
            console = Console(width=width, record=True, color_system=None)
            console.print(pilot_table(results, width))
            lines = console.export_text().splitlines()
            assert max(len(line.rstrip()) for line in lines) <= width
            assert not any("…" in line for line in lines)  # no cell or header cut short
            assert any(line.lstrip(" │").startswith("2 grips") for line in lines)  # the setting is named whole
            assert any("±" in line for line in lines if "grips" in line) == (width == 140)


@pytest.fixture(scope="module")
def two_settings():
    from facevalue.engine.experiments.pilot import PilotConfig, run_pilot

    return {experiment: run_pilot(PilotConfig(experiment, users=2, episodes=2, grips=grips, max_steps=60))
            for experiment, grips in (("infinite", (2, 4)), ("transfer", (2,)))}


def test_the_pilot_table_keeps_the_setting_column_at_60_columns(two_settings):
    for experiment, labels in (("infinite", ("2 grips", "4 grips")), ("transfer", ("2 grips", "Clever"))):
        console = Console(width=60, record=True, color_system=None)
        console.print(pilot_table(two_settings[experiment], 60))
        lines = console.export_text().splitlines()
        assert max(len(line.rstrip()) for line in lines) <= 60
        assert not any("…" in line for line in lines)  # no cell or header cut short
        header = next(line for line in lines if line.startswith("setting"))
        assert header.split()[:4] == ["setting", "agent", "steps", "presses"]
        for label in labels:  # each block of rows is named
            assert any(line.startswith(label) for line in lines), label
        assert "in a wider terminal" in " ".join(lines)  # what left the table says so


def legend_marks(text, labels):
    """The two-character mark drawn before each label in a plot's legend."""
    marks = [re.search(rf"(\S\S) {re.escape(label)}(?!\S)", text) for label in labels]
    assert all(marks), text
    return [m.group(1) for m in marks]


def test_without_colour_each_line_of_a_plot_has_its_own_mark(two_settings):
    results = two_settings["infinite"]
    agents = list(results.settings[0].agents) + ["perfect"]
    assert len(set(legend_marks(pilot_plots(results, width=100, color=False), agents))) == len(agents)
    summaries = [{**summary(f"{agent}.jsonl", agent), "steps": [30 + 5 * i, 20, 11]}
                 for i, agent in enumerate(("face-sarsa", "task-sarsa", "oracle"))]
    labels = [f"{s['agent']} {s['user']}" for s in summaries] + ["perfect"]
    text = report_plot(summaries, width=100, color=False)
    assert len(set(legend_marks(text, labels))) == len(labels)
    assert "cumulative steps per finished episode" in text


def test_one_of_a_thing_is_said_in_the_singular():
    from facevalue.tui.pilot_view import _short_task, _task_label, setting_label

    grip_task = {"task": "grip-selection"}
    assert setting_label(SimpleNamespace(**grip_task, objects=1, grips=1)) == "1 object, 1 grip"
    assert setting_label(SimpleNamespace(**grip_task, objects=None, grips=4)) == "4 grips"
    assert _task_label({"task": {"grips": 1, "objects": 1}}) == "1 grip, 1 object"
    assert _short_task("1 grip, 1 object") == "1g 1o" and _short_task("4 grips, new objects") == "4g ∞"


def test_a_session_quit_early_does_not_cut_its_agents_mean_short():
    full = [{**summary(f"f{i}.jsonl"), "steps": [40, 30, 20, 11]} for i in range(9)]
    early = {**summary("early.jsonl"), "steps": [50]}
    text = report_plot(full + [early], width=100, color=False)
    assert "face-sarsa (mean of 9, 1 shorter left out)" in text
    assert "101" in text  # the mean reaches episode 4 (40 + 30 + 20 + 11 steps), not episode 1


def test_transfer_tests_the_first_five_episodes_only_when_there_are_more(two_settings):
    """pilot transfer --episodes 3 had a "p 1st 5" column that repeated "p steps": its first five are every episode."""
    import dataclasses

    results = two_settings["transfer"]  # 2 episodes
    for episodes, shown in ((results.episodes, False), (5, False), (6, True)):
        for width in (80, 140):
            console = Console(width=width, record=True, color_system=None)
            console.print(pilot_table(dataclasses.replace(results, episodes=episodes), width))
            text = console.export_text()
            header = next(line for line in text.splitlines() if "p steps" in line)
            assert ("p 1st 5" in header or "p first 5" in header) == shown, (episodes, width)
            assert ("first five episodes" in " ".join(text.split())) == shown


def test_the_reports_last_episodes_are_named_as_the_pilots_are():
    """report said "last 5" over three episodes where pilot said "last 3"."""
    for finished, said in ((3, "last 3"), (15, "last 5"), (1, "last 1")):
        text = render([{**summary("a.jsonl"), "episodes": finished, "planned": finished}], 120)
        header = next(line for line in text.splitlines() if " eps " in line)
        assert said in header and ("last 5" in header) == (said == "last 5")
        assert f"{said}: steps an episode over the last " in " ".join(text.split())
