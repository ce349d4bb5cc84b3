"""Terminal output of ``facevalue pilot`` and ``facevalue report``: rich
tables, plotext plots and the progress bar. No Textual: these are plain
commands whose output can be piped. A pilot's results are a
``PilotResults`` (``engine.experiments.results``), read by attribute."""

from __future__ import annotations

import math
import os
import re
import shutil
from collections import defaultdict
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING

from rich import box
from rich.console import Console
from rich.table import Table

if TYPE_CHECKING:
    from ..engine.experiments.results import PilotResults, SettingResult
    from ..engine.experiments.statistics import MeanStd, TTest


def _ms(summary: MeanStd, digits: int = 0, std: bool = True) -> str:
    """mean ± std (the mean alone without ``std``, or where the std is undefined)."""
    mean, sd = summary.mean, summary.std
    if not math.isfinite(mean):
        return "-"
    return f"{mean:.{digits}f}" if not math.isfinite(sd) or not std else f"{mean:.{digits}f} ± {sd:.{digits}f}"



def _count(n, thing: str) -> str:
    """``1 grip``, ``4 grips``."""
    return f"{n} {thing}{'' if n == 1 else 's'}"


def _and(words: list[str]) -> str:
    return " and ".join(words) if len(words) < 3 else f"{', '.join(words[:-1])} and {words[-1]}"


def _p(test: TTest) -> str:
    p = test.p_value
    if not math.isfinite(p):
        return "-"
    return f"{p:.2g}" if p >= 1e-4 else f"{p:.1e}"


@contextmanager
def progress_bar(console: Console, description: str, enabled: bool = True) -> Iterator:
    """A callback ``(done, total)`` drawing a rich progress bar on ``console``."""
    if not enabled:
        yield lambda done, total: None
        return
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    with Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TextColumn("sessions"),
                  TimeElapsedColumn(), TextColumn("eta"), TimeRemainingColumn(), console=console) as progress:
        task = progress.add_task(description, total=None)

        def update(done: int, total: int) -> None:
            progress.update(task, completed=done, total=total)

        yield update


# --- pilot -------------------------------------------------------------------


def setting_label(setting: SettingResult) -> str:
    if setting.task == "clever-hans":
        return f"Clever Hans, {setting.answers} answers"
    objects = "" if setting.objects is None else f"{_count(setting.objects, 'object')}, "
    return f"{objects}{_count(setting.grips, 'grip')}"


def _users(results: PilotResults) -> str:
    populations = results.populations
    if len(populations) == 1:
        return _count(results.users, populations[0] + " user")
    return f"{_count(results.users, 'user')} of each of {', '.join(populations)} (and pooled)"


def pilot_table(results: PilotResults, width: int = 120) -> Table:
    """``width``: the console's; narrower than the table with every std
    (80×24 and the like), the cells hold means only, so that every column
    stays readable, and transfer's test of the presses leaves the table;
    narrower than 80, the columns are one space apart and only the test of
    the steps stays. The title names a sensor other than the landmarks
    (its ``SENSORS`` label)."""
    from ..engine.sensor.sensors import SENSORS

    episodes = results.episodes
    infinite = all(s.objects is None for s in results.settings)
    transfer = results.experiment == "transfer"
    std = width >= (132 if transfer else 110)  # transfer's table has a column more
    tight = width < 80
    # with five episodes or fewer, the first five are every episode: that test is the steps' test again
    first_five = transfer and episodes > 5
    tests = {"presses": std or not (transfer or tight), **({"the first five episodes": not tight} if first_five else {})}
    shown = ["total steps"] + [t for t, on in tests.items() if on]
    hidden = [t for t, on in tests.items() if not on]
    table = Table(
        title=f"{results.experiment}: {_users(results)} × "
        f"{_count(episodes, 'episode')}"
        f"{', a new object every episode' if infinite else ''}; {results.variant} agents, seed {results.seed}"
        f"{SENSORS[results.sensor].label if results.sensor in SENSORS else ''}",
        caption=f"{'mean ± std' if std else 'mean (± std in a wider terminal, and in --json)'} over users. "
        f"perfect agent: 11 steps an episode, {11 * episodes} in all"
        f"{' (Clever Hans: (answers + 1) / 2 + 1 on average)' if any(x.task == 'clever-hans' for x in results.settings) else ''}. "
        f"{'turned back' if std else 'back'}: wrong-grip trips abandoned before any press; "
        f"{'truncated' if std else 'cut'}: episodes cut off at the step limit. "
        f"p: paired two-tailed t-test of {' and '.join(results.pair)} "
        f"on {_and(shown)}{f' ({_and(hidden)}: in a wider terminal)' if hidden else ''}"
        f"{' (oracle: a calibration, not tested)' if results.calibration else ''}",
        header_style="bold",
        # narrow: no rules between columns, one space of padding; tight: not even that
        **({} if std else {"box": box.SIMPLE_HEAD, "padding": 0 if tight else (0, 1, 0, 0), "pad_edge": False,
                           "show_edge": not tight}),
    )
    columns = [("setting", "left"), ("agent", "left"), ("steps", "right"), ("presses", "right"),
               (f"last {min(5, episodes)}" + (" steps/ep" if std else ""), "right"),
               ("turned back" if std else "back", "right"), ("trunc." if std else "cut", "right"),
               ("p steps", "right")] + ([("p presses" if std else "p press", "right")] if tests["presses"] else [])
    if tests.get("the first five episodes"):
        columns.append(("p first 5" if std else "p 1st 5", "right"))
    for column, justify in columns:
        table.add_column(column, justify=justify, no_wrap=column != "setting",
                         min_width=(11 if std else 7) if column == "setting" else None)
    several = results.several_populations
    for k, setting in enumerate(results.settings):
        label = (f"{setting.population}: " if several else "") + setting_label(setting)
        for j, (agent, data) in enumerate(setting.agents.items()):
            s = data.summary
            calibration = agent in results.calibration
            truncated = s.truncated_episodes
            table.add_row(
                label if j == 0 else "",
                f"[dim]{agent}[/dim]" if calibration else agent,
                _ms(s.total_steps, std=std),
                _ms(s.presses, std=std),
                _ms(s.last_five_steps_per_episode, 1, std),
                _ms(s.turned_back_before_press, 1, std),
                f"[red]{truncated}[/red]" if truncated else "0",
                _p(setting.t_test) if j == 0 else "",
                *((_p(setting.t_test_presses) if j == 0 else "",) if tests["presses"] else ()),
                *((_p(setting.t_test_first_five) if j == 0 else "",) if tests.get("the first five episodes") else ()),
                end_section=j == len(setting.agents) - 1 and k < len(results.settings) - 1,
            )
    return table


def _size(width: int | None, rows: int) -> tuple[int, int]:
    columns, lines = shutil.get_terminal_size((120, 40))
    width = width or min(columns, 160)
    return width, max(12, min(18, (lines - 4) // max(rows, 1))) * rows


def _episode_ticks(n: int) -> list[int]:
    step = next(s for s in (1, 2, 5, 10, 20, 50, 100) if n / s <= 8)
    return [1] + list(range(step, n + 1, step)) if step > 1 else list(range(1, n + 1))


#: Without colour, the marks that tell the lines apart (the perfect line's is "dot")
_MARKERS = ("braille", "x", "o", "+", "*", "#", "%", "=")


def _marker(i: int, color: bool) -> str:
    return "braille" if color else _MARKERS[i % len(_MARKERS)]


def pilot_plots(results: PilotResults, width: int | None = None, color: bool = True) -> str:
    """Cumulative steps per episode (mean over users), one panel per setting,
    like the thesis' Figures 5.3-5.5 and 6.1."""
    import plotext as plt

    from ..engine.experiments.outputs import grid_shape

    settings = results.settings
    rows, cols = grid_shape(settings)
    plt.clear_figure()
    plt.subplots(rows, cols)
    colors = ["blue", "red", "green", "orange", "magenta"]
    for k, setting in enumerate(settings):
        plt.subplot(k // cols + 1, k % cols + 1)
        plt.theme("pro" if color else "clear")
        episodes = list(range(1, setting.episodes + 1))
        for i, (agent, data) in enumerate(setting.agents.items()):
            plt.plot(episodes, list(data.cumulative_steps.mean), label=agent if k == 0 else None,
                     color=colors[i % len(colors)], marker=_marker(i, color))
        plt.plot(episodes, [e * setting.perfect_steps_per_episode for e in episodes],
                 label="perfect" if k == 0 else None, color="gray", marker="dot")
        population = f"{setting.population}: " if results.several_populations else ""
        plt.title(population + setting_label(setting) + f"  p={_p(setting.t_test)}")
        plt.xticks(_episode_ticks(len(episodes)))
        plt.xlabel("episode")
        if k % cols == 0:
            plt.ylabel("cumulative steps")
    plt.limit_size(False, False)
    plt.main().plot_size(*_size(width, rows))
    text = plt.build()
    plt.clear_figure()
    return text if color else plt.uncolorize(text)


# --- report ------------------------------------------------------------------


def _task_label(header: dict) -> str:
    task = header.get("task") or {}
    if "answers" in task:  # the counting task transfer tests on
        return f"Clever Hans, {task['answers']} answers"
    if "grips" not in task:
        return "?"
    objects = "new objects" if task.get("objects") is None else _count(task["objects"], "object")
    return f"{_count(task['grips'], 'grip')}, {objects}"


#: A task label as the report's task column writes it ("4g ∞", "4g 2o",
#: "CH 5a"): whole, it would wrap in 80 columns
_ABBREVIATIONS = (("Clever Hans, ", "CH "), (" answers", "a"), (" grips,", "g"), (" grip,", "g"),
                  ("new objects", "∞"), (" objects", "o"), (" object", "o"))
_TASK_LEGEND = "g: grips, o: objects, ∞: a new object every episode"


def _short_task(label: str) -> str:
    for long, short in _ABBREVIATIONS:
        label = label.replace(long, short)
    return label


def _user_label(header: dict) -> str:
    user = header.get("user")
    if isinstance(user, dict):
        return str(user.get("name") or user.get("kind") or "?")
    return "?" if user is None else str(user)


def session_summary(record) -> dict:
    """Totals of one ``SessionRecord``. Steps and presses count every
    recorded step, an episode cut off included; ``steps`` (the plot's),
    ``last_five``, ``turned_back`` and ``truncated`` are of finished episodes."""
    episodes = record.episodes
    steps = [e.get("steps", 0) for e in episodes]
    last_done = max((e.get("episode", -1) for e in episodes), default=-1)
    last = steps[-5:]
    return {
        "file": str(record.path),
        # a blind session names its agent on its end line
        "agent": str((record.end or {}).get("agent") or record.header.get("agent", "?")),
        "user": _user_label(record.header),
        "task": _task_label(record.header),
        "planned": record.header.get("episodes"),
        "episodes": len(episodes),
        "steps": steps,
        "total_steps": len(record.steps),
        "unfinished_steps": sum(1 for s in record.steps if s.get("episode", -1) > last_done),
        "presses": sum(s.get("pressed", False) for s in record.steps),
        "last_five": sum(last) / len(last) if last else None,
        "turned_back": sum(e.get("turned_back_before_press", 0) for e in episodes),
        "truncated": sum(e.get("truncated", False) for e in episodes),
        "problems": list(record.problems),
    }


def _session_names(summaries: list[dict]) -> tuple[list[str], str]:
    """What tells each record's file apart from the others', its agent, user
    and task left to their columns, and what all of them start with. A pilot
    file (RUN-EXPERIMENT-SETTING-AGENT-userNNN) is told apart by its run, an
    app's (STAMP-AGENT-XXXXXX) by its time stamp and tag."""
    names = []
    for s in summaries:
        name = Path(s["file"]).name.removesuffix(".jsonl")
        name = re.sub(rf"^(\d{{8}}-\d{{6}}-[0-9a-f]{{4}})-.+-{re.escape(s['agent'])}-user\d+$", r"\1", name)
        names.append(name.replace(f"-{s['agent']}-", "-"))
    if len(set(names)) == 1:  # one session, or one pilot run: no column, the title names it
        return [], names[0]
    common = os.path.commonprefix(names)
    common = common[: common.rfind("-") + 1]  # whole parts of the name only
    return [n[len(common):] for n in names], common


def report_table(summaries: list[dict], width: int = 120) -> Table:
    """``width``: the console's. Narrow, the columns are one space apart, and
    then a long name (its start), user or agent is cut short; the numbers keep
    their width."""
    names, common = _session_names(summaries)
    tasks = {s["task"] for s in summaries}
    one_task = len(tasks) == 1  # said once, in the title
    title = f"{len(summaries)} session{'s' if len(summaries) != 1 else ''}" + \
        (f", {next(iter(tasks))}" if one_task else "") + (f" ({common}{'…' if names else ''})" if common else "")
    # as the pilot's table has it: the last five episodes, or every one of fewer
    last = min(5, max(s["episodes"] for s in summaries)) or 5
    caption = "eps: episodes finished / planned (+ steps of one cut off, counted in steps and presses); " \
        f"last {last}: steps an episode over the last {_count(last, 'episode') if last > 1 else 'episode'} " \
        "finished (perfect: 11); back: wrong-grip trips turned back before a press; cut: episodes cut off at the " \
        "step limit" + \
        (f"; task: {_TASK_LEGEND}" if not one_task else "; new objects: a new object each episode"
         if "new objects" in title else "")
    columns = [("session", "left")] if names else []
    columns += [("agent", "left"), ("user", "left")] + ([] if one_task else [("task", "left")])
    columns += [("eps", "right"), ("steps", "right"), ("presses", "right"), (f"last {last}", "right"),
                ("back", "right"), ("cut", "right")]
    rows = []
    for s, name in zip(summaries, names or [None] * len(summaries)):
        episodes = f"{s['episodes']}/{s['planned'] if s['planned'] is not None else '?'}"
        if s["unfinished_steps"]:
            episodes += f" (+{s['unfinished_steps']})"
        cells = ([name] if names else []) + [s["agent"], s["user"]] + ([] if one_task else [_short_task(s["task"])])
        cells += [episodes, str(s["total_steps"]), str(s["presses"]),
                  "-" if s["last_five"] is None else f"{s['last_five']:.1f}", str(s["turned_back"]),
                  str(s["truncated"])]
        rows.append(cells)
    widths = {column: max([len(column)] + [len(r[i]) for r in rows]) for i, (column, _) in enumerate(columns)}
    # roomy: each column padded by one on its right, a one-space divider between and an edge at both ends;
    # else only the divider
    roomy = sum(widths.values()) + 2 * len(columns) <= width
    spare = width - sum(widths.values()) - (2 * len(columns) if roomy else len(columns) - 1)
    for flexible, least in (("session", 8), ("user", 7), ("agent", 8), ("task", 5)):
        if flexible in widths and spare < 0:
            cut = min(-spare, widths[flexible] - min(least, widths[flexible]))
            widths[flexible] -= cut
            spare += cut
    table = Table(title=title, caption=caption, header_style="bold", box=box.SIMPLE_HEAD, pad_edge=False,
                  padding=(0, 1, 0, 0) if roomy else 0, show_edge=roomy)
    for column, justify in columns:
        table.add_column(column, justify=justify, width=widths[column], no_wrap=True, overflow="ellipsis")
    for cells in rows:
        if names and len(cells[0]) > widths["session"]:
            cells[0] = "…" + cells[0][1 - widths["session"]:]  # a name's end tells it apart: a run's or a session's tag
        if cells[-1] != "0":
            cells[-1] = f"[red]{cells[-1]}[/red]"
        table.add_row(*cells)
    return table


def _from_one(index) -> str:
    """Episodes and objects are counted from 1 on screen, as in the app."""
    return str(index + 1) if isinstance(index, int) else "?"


def episode_table(record) -> Table:
    table = Table(title=str(record.path.name), header_style="bold")
    for column in ("episode", "object", "steps", "presses", "wrong trips", "turned back", "truncated"):
        table.add_column(column, justify="right")
    for e in record.episodes:
        table.add_row(_from_one(e.get("episode")), _from_one(e.get("object")), str(e.get("steps", "?")),
                      str(e.get("presses", "?")), str(e.get("wrong_trips", "?")),
                      str(e.get("turned_back_before_press", "?")), "yes" if e.get("truncated") else "")
    if not record.episodes:
        table.caption = "no episode finished"
    return table


def report_plot(summaries: list[dict], width: int | None = None, color: bool = True) -> str:
    """Cumulative steps per finished episode (an episode cut off is left
    out): one line per session, or, with more than eight, the mean of each
    agent's sessions."""
    import numpy as np
    import plotext as plt

    plt.clear_figure()
    plt.theme("pro" if color else "clear")
    lines: list[tuple[str, list[float]]] = []
    with_steps = [s for s in summaries if s["steps"]]
    if len(with_steps) <= 8:
        labels = [f"{s['agent']} {s['user']}" for s in with_steps]
        for i, s in enumerate(with_steps):
            label = labels[i] if labels.count(labels[i]) == 1 else f"{labels[i]} ({Path(s['file']).stem})"
            lines.append((label, np.cumsum(s["steps"]).tolist()))
    else:
        by_agent: dict[str, list[list[int]]] = defaultdict(list)
        for s in with_steps:
            by_agent[s["agent"]].append(s["steps"])
        tasks = "" if len({s["task"] for s in with_steps}) == 1 else ", all tasks"
        for agent, runs in by_agent.items():
            # the sessions that got furthest: one quit early would cut every line short
            n = max(len(r) for r in runs)
            full = [r for r in runs if len(r) == n]
            shorter = f", {len(runs) - len(full)} shorter left out" if len(full) < len(runs) else ""
            lines.append((f"{agent} (mean of {len(full)}{tasks}{shorter})",
                          np.mean([np.cumsum(r) for r in full], axis=0).tolist()))
    longest = max((len(y) for _, y in lines), default=0)
    for i, (label, y) in enumerate(lines):
        plt.plot(list(range(1, len(y) + 1)), y, label=label, marker=_marker(i, color))
    if longest:
        plt.plot(list(range(1, longest + 1)), [11 * e for e in range(1, longest + 1)], label="perfect",
                 color="gray", marker="dot")
    plt.title("cumulative steps per finished episode")
    plt.xticks(_episode_ticks(longest))
    plt.xlabel("episode")
    plt.limit_size(False, False)
    plt.plot_size(*_size(width, 1))
    text = plt.build()
    plt.clear_figure()
    return text if color else plt.uncolorize(text)
