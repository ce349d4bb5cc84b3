"""A pilot's outputs: ``results.json`` (``PilotResults.to_json``), one CSV
per setting (a row per agent, user and episode) and PNG figures
(matplotlib, imported only there), all from a ``PilotResults``
(``engine.experiments.results``), read by attribute. Nothing here draws on
a terminal: ``tui.pilot_view`` does that."""

from __future__ import annotations

import csv
import json
import math
import os
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from ..locks import take_lock
from .results import POOLED, PilotResults, SettingResult, read_results
from .setting import CLEVER_HANS

#: The CSV's columns; their types are docs/schemas/facevalue-pilot-csv-1.tableschema.json (a Frictionless
#: Table Schema): ``truncated`` is ``true``/``false``, ``grips`` and ``objects`` are empty where the setting
#: has none (Clever Hans; a new object every episode).
CSV_FIELDS = ("experiment", "population", "setting", "grips", "objects", "agent", "user", "episode", "steps", "cumulative_steps",
              "presses", "turned_back_before_press", "wrong_trips", "truncated")


def _episode_rows(setting: SettingResult) -> Iterator[dict]:
    for agent, data in setting.agents.items():
        for user, steps in enumerate(data.steps_per_episode):
            cumulative = np.cumsum(steps)
            for episode, n in enumerate(steps):
                yield {
                    "experiment": setting.experiment, "population": setting.population, "setting": setting.name,
                    "grips": "" if setting.grips is None else setting.grips,
                    "objects": "" if setting.objects is None else setting.objects, "agent": agent,
                    "user": user, "episode": episode, "steps": n, "cumulative_steps": int(cumulative[episode]),
                    "presses": data.presses_per_episode[user][episode],
                    "turned_back_before_press": data.turned_back_per_episode[user][episode],
                    "wrong_trips": data.wrong_trips_per_episode[user][episode],
                    "truncated": "true" if data.truncated_per_episode[user][episode] else "false",
                }


def setting_file(setting: SettingResult, kind: str, several: bool = False) -> str:
    """``EXPERIMENT-SETTING.csv`` / ``.png``; ``EXPERIMENT-POPULATION-SETTING``
    when the run has ``several`` populations."""
    population = f"{setting.population}-" if several else ""
    return f"{setting.experiment}-{population}{setting.name}.{kind}"


def _csv_settings(results: PilotResults) -> list[SettingResult]:
    """The settings with a CSV: not the pooled ones (their rows are the populations')."""
    return [s for s in results.settings if s.population != POOLED]


def output_names(results: PilotResults) -> set[str]:
    """The files ``write_outputs`` writes for ``results`` (with figures)."""
    several = results.several_populations
    names = {"results.json", f"{results.experiment}.png"}
    names |= {setting_file(s, "csv", several) for s in _csv_settings(results)}
    names |= {setting_file(s, "png", several) for s in results.settings}
    return names


#: The file in an output folder that says which process is writing there (held with ``flock``).
LOCK_NAME = ".facevalue-lock"


class FolderInUse(ValueError):
    """Another process holds the output folder."""


@contextmanager
def hold_folder(out: Path | str, what: str) -> Iterator[Path]:
    """Holds ``out`` for this process while the block runs: ``out/.facevalue-lock``,
    locked with ``flock`` (released by the kernel however the process ends,
    so a killed run leaves no stale lock) and naming this process and ``what``
    it is. Raises ``FolderInUse`` naming the process that holds it."""
    path = Path(out) / LOCK_NAME
    fd, held = take_lock(path)
    if fd is None:
        holder = held.decode("utf-8", errors="replace").strip() or "another process"
        raise FolderInUse(f"in use by {holder}; wait for it to end, or choose another folder")
    try:
        os.ftruncate(fd, 0)
        os.write(fd, f"pid {os.getpid()} ({what}, since {time.strftime('%H:%M:%S')})\n".encode())
        yield Path(out)
    finally:
        path.unlink(missing_ok=True)  # before the lock goes: a process waiting on this file starts again
        os.close(fd)


def write_outputs(results: PilotResults, out: Path | str, figures: bool = True) -> list[Path]:
    """``results.json``, ``EXPERIMENT-SETTING.csv`` (one row per agent, user
    and episode) and, with ``figures``, PNGs of cumulative steps. Returns the
    paths written. The files of an earlier run in ``out`` that this one does
    not rewrite are removed, so that the folder holds one run, not a mix;
    nothing else there is touched."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    path = out / "results.json"
    try:
        earlier = output_names(read_results(path))
    except ValueError:
        earlier = set()  # no earlier run, or not one of ours: leave everything
    path.write_text(json.dumps(results.to_json(), indent=1) + "\n", encoding="utf-8")
    written.append(path)
    for setting in _csv_settings(results):
        path = out / setting_file(setting, "csv", results.several_populations)
        with path.open("w", newline="", encoding="utf-8") as f:
            writer = csv.DictWriter(f, fieldnames=CSV_FIELDS)
            writer.writeheader()
            writer.writerows(_episode_rows(setting))
        written.append(path)
    if figures:
        written.extend(write_figures(results, out))
    for name in earlier - {p.name for p in written}:
        (out / name).unlink(missing_ok=True)
    return written


def write_figures(results: PilotResults, out: Path) -> list[Path]:
    """One PNG per setting and one of the whole experiment: mean cumulative
    steps over users per episode (± one standard deviation), with the perfect
    agent's 11 a step (the thesis' Figures 5.3–5.5 and 6.1)."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    settings = results.settings
    written = []

    def draw(ax, setting: SettingResult, legend=True):
        episodes = np.arange(1, setting.episodes + 1)
        for agent, data in setting.agents.items():
            mean = np.array(data.cumulative_steps.mean)
            style = {"linestyle": ":", "linewidth": 1.2} if agent in results.calibration else {"linewidth": 1.8}
            line, = ax.plot(episodes, mean, marker="o", markersize=3, label=agent, **style)
            std = data.cumulative_steps.std
            if std is not None and agent not in results.calibration:
                std = np.array(std)  # NaN where undefined: no band there
                # steps are never below 0, whatever the spread
                ax.fill_between(episodes, np.maximum(mean - std, 0), mean + std, alpha=0.15, color=line.get_color())
        ax.plot(episodes, episodes * setting.perfect_steps_per_episode, color="black", linewidth=1,
                linestyle="--", label="perfect")
        p = setting.t_test.p_value
        population = f"{setting.population}: " if results.several_populations else ""
        ax.set_title(population + setting_title(setting) + ("" if math.isnan(p) else f" (p = {p:.2g})"), fontsize=9)
        ax.set_xlabel("episode")
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax.set_ylabel("cumulative steps (mean over users)")
        ax.grid(alpha=0.3)
        if legend:
            ax.legend(fontsize=7)

    for setting in settings:
        fig, ax = plt.subplots(figsize=(5, 3.6), dpi=110)
        draw(ax, setting)
        fig.tight_layout()
        path = out / setting_file(setting, "png", results.several_populations)
        fig.savefig(path)
        plt.close(fig)
        written.append(path)
    rows, cols = grid_shape(settings)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.3 * rows), dpi=110, squeeze=False)
    for k, setting in enumerate(settings):
        draw(axes[k // cols][k % cols], setting, legend=k == 0)
    for k in range(len(settings), rows * cols):
        axes[k // cols][k % cols].axis("off")
    fig.suptitle(f"{results.experiment}: {results.users} users, {results.population} population, "
                 f"{results.variant} agents")
    fig.tight_layout()
    path = out / f"{results.experiment}.png"
    fig.savefig(path)
    plt.close(fig)
    written.append(path)
    return written


def setting_title(setting: SettingResult) -> str:
    if setting.task == CLEVER_HANS:
        return f"Clever Hans ({setting.answers} answers)"
    objects = "new object each episode" if setting.objects is None else f"{setting.objects} objects"
    return f"{setting.grips} grips, {objects}"


def grid_shape(settings) -> tuple[int, int]:
    """Rows (objects) × columns (grips) when the settings (``SettingResult``) form that grid."""
    grips = {s.grips for s in settings}
    objects = {s.objects for s in settings}
    if None not in grips and len(grips) * len(objects) == len(settings):
        return len(objects), len(grips)
    cols = min(3, len(settings))
    return -(-len(settings) // cols), cols
