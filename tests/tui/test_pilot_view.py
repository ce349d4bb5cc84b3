"""The report's summary table fits the terminal it is printed to."""

from __future__ import annotations

from rich.console import Console

from tui.pilot_view import report_table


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


def test_long_names_in_a_mixed_folder_are_cut_short_not_the_numbers():
    summaries = [summary("sessions/20261213-162538-face-sarsa-def18c.jsonl", task="4 grips, 4 objects", steps=12345),
                 summary("sessions/20261213-162744-54b4-infinite-infinite-grips-2-face-sarsa-user000.jsonl")]
    text = render(summaries, 120)
    assert max(len(line) for line in text.splitlines()) <= 120
    # the agent has its own column, so it leaves the names
    assert "12345" in text and "162538-def18c" in text and "162538-face-sarsa" not in text
    assert "162744-54b4-infinite-infinite-grips-2-user000" not in text and "…" in text


def test_the_pilot_table_keeps_every_column_readable_at_80_columns():
    from engine.pilot import PilotConfig, run_pilot
    from tui.pilot_view import pilot_table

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
