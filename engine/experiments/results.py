"""The results of a pilot run (``facevalue-pilot/1``): its schema, in one place.

``run_pilot`` builds a ``PilotResults`` and hands it out as JSON-ready
dicts (``PilotResults.to_json``, ``dataclasses.asdict``), which is also what
``results.json`` holds and what ``read_results`` returns: the report, the
CSV and the figures read that one form, from a run or from a file. Per-user
lists are in user order; per-episode lists are users × episodes.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .statistics import MeanStd, TTest, _num, mean_std, paired_t_test

FORMAT = "facevalue-pilot/1"
#: The population of a setting's result over the users of every population run.
POOLED = "pooled"
#: Episodes at the end of a session whose mean steps say how well it learned.
LAST = 5
#: Episodes at the start of a session: how fast it learned (transfer's measure).
FIRST = 5


@dataclass
class AgentTotals:
    """Over users: mean and sample standard deviation of each user's total."""

    total_steps: MeanStd
    presses: MeanStd
    turned_back_before_press: MeanStd
    wrong_trips: MeanStd
    #: Episodes cut off at ``max_steps``, over all users.
    truncated_episodes: int
    last_five_steps_per_episode: MeanStd
    #: The mean of the last five episodes' steps over the perfect agent's.
    last_five_over_perfect: float | None
    first_five_steps: MeanStd


@dataclass
class CumulativeSteps:
    """Cumulative steps after each episode, over users (``std``: null with one user)."""

    mean: list[float]
    std: list[float | None] | None


@dataclass
class AgentSummary:
    """One agent in one setting: per user, then totals."""

    total_steps: list[int]
    presses: list[int]
    steps_per_episode: list[list[int]]
    presses_per_episode: list[list[int]]
    turned_back_per_episode: list[list[int]]
    wrong_trips_per_episode: list[list[int]]
    truncated_per_episode: list[list[bool]]
    #: Wrong-grip trips the agent turned back from before any press.
    turned_back_before_press: list[int]
    wrong_trips: list[int]
    #: Episodes cut off, per user.
    truncated: list[int]
    #: Steps of the first ``FIRST`` episodes, per user.
    first_five_steps: list[int]
    #: Mean steps an episode over the last ``LAST`` episodes, per user.
    last_five_steps_per_episode: list[float]
    summary: AgentTotals
    cumulative_steps: CumulativeSteps
    #: ``--sensor tracker`` (or ``tracker-model``), per user: frames the
    #: landmarker read (or its model stood in for), and those it found no
    #: face in (null: the agent got the landmarks, or does not see the face).
    frames_tracked: list[int] | None = None
    no_face_frames: list[int] | None = None


@dataclass
class SettingResult:
    """One setting: every agent, and the pair's paired t-tests (a − b)."""

    experiment: str
    #: Whose users: a population's name, or ``pooled`` (every population run).
    population: str
    #: ``infinite-grips-4``, ``objects-2-grips-8``, ``clever-hans``.
    name: str
    #: ``grip-selection`` or ``clever-hans``.
    task: str
    grips: int | None
    objects: int | None
    episodes: int
    users: int
    #: 11 in the grip task; the mean over questions in Clever Hans.
    perfect_steps_per_episode: float
    perfect_total_steps: float
    #: Clever Hans only (left out of the JSON elsewhere): the numbers a user may think of.
    answers: int | None
    pair: list[str]
    agents: dict[str, AgentSummary]
    t_test: TTest
    t_test_presses: TTest
    t_test_first_five: TTest


@dataclass
class PilotResults:
    format: str
    version: str
    experiment: str
    description: str
    seed: int
    #: As asked for: a population, several separated by commas, or ``all``.
    population: str
    #: The populations run, in order (``settings`` has each one's, then the pooled).
    populations: list[str]
    variant: str
    #: How the face agents got the face: ``landmarks`` or ``tracker``.
    sensor: str
    #: Every agent's settings (``AgentConfig`` as a dict), changes applied.
    agent_configs: dict[str, dict]
    #: ``--set`` changes to the face agents, ``KEY=VALUE``.
    changes: list[str]
    pair: list[str]
    calibration: list[str]
    #: Users of each population.
    users: int
    #: ``{"population", "index", "name", "config"}`` of each simulated user.
    user_models: list[dict]
    episodes: int
    max_steps: int
    #: Processes the run had (null: an executor that does not say).
    workers: int | None
    elapsed_seconds: float
    cpu_seconds: float
    #: Session record paths (``--record``), else null.
    records: list[str] | None
    settings: list[SettingResult]

    def to_json(self) -> dict:
        return dataclasses.asdict(self, dict_factory=_without_absent)


#: Fields left out of the JSON when they do not apply (``None``).
_ABSENT_WHEN_NONE = {"answers"}


def _without_absent(items: list[tuple[str, object]]) -> dict:
    return {k: v for k, v in items if not (k in _ABSENT_WHEN_NONE and v is None)}


def summarise_agent(runs, perfect_steps: float) -> AgentSummary:
    """``runs``: each user's ``JobResult``, in user order."""
    steps = np.array([r.steps for r in runs], dtype=float)  # users × episodes
    total = steps.sum(axis=1)
    presses = [int(sum(r.presses)) for r in runs]
    cumulative = steps.cumsum(axis=1)
    last = steps[:, -LAST:].mean(axis=1)
    first = steps[:, :FIRST].sum(axis=1)
    return AgentSummary(
        total_steps=[int(t) for t in total],
        presses=presses,
        steps_per_episode=[[int(x) for x in r.steps] for r in runs],
        presses_per_episode=[list(map(int, r.presses)) for r in runs],
        turned_back_per_episode=[list(map(int, r.turned_back_before_press)) for r in runs],
        wrong_trips_per_episode=[list(map(int, r.wrong_trips)) for r in runs],
        truncated_per_episode=[list(map(bool, r.truncated)) for r in runs],
        turned_back_before_press=[int(sum(r.turned_back_before_press)) for r in runs],
        wrong_trips=[int(sum(r.wrong_trips)) for r in runs],
        truncated=[int(sum(r.truncated)) for r in runs],
        first_five_steps=[int(x) for x in first],
        last_five_steps_per_episode=[float(x) for x in last],
        summary=AgentTotals(
            total_steps=mean_std(total),
            presses=mean_std(presses),
            turned_back_before_press=mean_std(sum(r.turned_back_before_press) for r in runs),
            wrong_trips=mean_std(sum(r.wrong_trips) for r in runs),
            truncated_episodes=int(sum(sum(r.truncated) for r in runs)),
            last_five_steps_per_episode=mean_std(last),
            last_five_over_perfect=_num(last.mean() / perfect_steps),
            first_five_steps=mean_std(first),
        ),
        cumulative_steps=CumulativeSteps(
            mean=[float(x) for x in cumulative.mean(axis=0)],
            std=[_num(x) for x in cumulative.std(axis=0, ddof=1)] if len(runs) > 1 else None,
        ),
        frames_tracked=None if any(r.frames is None for r in runs) else [int(r.frames) for r in runs],
        no_face_frames=None if any(r.no_face_frames is None for r in runs) else [int(r.no_face_frames) for r in runs],
    )


def summarise_setting(setting, experiment, task, episodes: int, runs: dict, population: str) -> SettingResult:
    """``runs[agent]``: that agent's ``JobResult`` per user, in user order (paired across agents)."""
    perfect = task.perfect_steps
    agents = {agent: summarise_agent(runs[agent], perfect) for agent in experiment.agents if agent in runs}
    a, b = experiment.pair
    users = len(runs[a])

    def test(measure: str) -> TTest:
        return paired_t_test(getattr(agents[a], measure), getattr(agents[b], measure), measure, (a, b))

    return SettingResult(
        experiment=experiment.name, population=population, name=setting.name, task=setting.task, grips=setting.grips,
        objects=setting.objects, episodes=episodes, users=users, perfect_steps_per_episode=perfect,
        perfect_total_steps=perfect * episodes, answers=getattr(task, "answers", None), pair=[a, b], agents=agents,
        t_test=test("total_steps"), t_test_presses=test("presses"), t_test_first_five=test("first_five_steps"),
    )


def read_results(path: Path | str) -> dict:
    """A pilot's ``results.json`` (or the ``--out`` folder holding it)."""
    path = Path(path)
    if path.is_dir():
        path = path / "results.json"
    try:
        results = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ValueError(f"{path}: no such file") from None
    except (OSError, UnicodeDecodeError, ValueError) as error:
        raise ValueError(f"{path}: not a pilot's results ({error})") from None
    if not isinstance(results, dict) or results.get("format") != FORMAT:
        found = results.get("format") if isinstance(results, dict) else type(results).__name__
        raise ValueError(f"{path}: format {found!r}, expected a pilot's results ({FORMAT!r})")
    return results
