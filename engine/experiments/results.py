"""The results of a pilot run (``facevalue-pilot/1``): its schema, in one place.

``run_pilot`` returns a ``PilotResults``: frozen dataclasses all the way down
(the statistics are ``engine.experiments.statistics``'s, NaN where they are
undefined), read by attribute. ``PilotResults.to_json`` is what
``results.json`` holds and ``--json`` prints (``json_form.json_ready``: NaN
as null, ``answers`` left out where it does not apply); ``read_results``
reads a file back with ``PilotResults.from_json``, which checks every field
once and names the first that is wrong, so that the report, the CSV and the
figures never meet a file cut short or edited by hand. Per-user lists are in
user order; per-episode lists are users × episodes.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .json_form import ABSENT_WHEN_NONE, FormError, field_path, from_json_form, json_ready
from .setting import CLEVER_HANS, GRIP_TASK
from .statistics import MeanStd, NaNEqual, TTest, mean_std, paired_t_test

FORMAT = "facevalue-pilot/1"
#: The population of a setting's result over the users of every population run.
POOLED = "pooled"
#: Episodes at the end of a session whose mean steps say how well it learned.
LAST = 5
#: Episodes at the start of a session: how fast it learned (transfer's measure).
FIRST = 5


@dataclass(frozen=True, eq=False)
class AgentTotals(NaNEqual):
    """Over users: mean and sample standard deviation of each user's total."""

    total_steps: MeanStd
    presses: MeanStd
    turned_back_before_press: MeanStd
    wrong_trips: MeanStd
    #: Episodes cut off at ``max_steps``, over all users.
    truncated_episodes: int
    last_five_steps_per_episode: MeanStd
    #: The mean of the last five episodes' steps over the perfect agent's.
    last_five_over_perfect: float
    first_five_steps: MeanStd


@dataclass(frozen=True, eq=False)
class CumulativeSteps(NaNEqual):
    """Cumulative steps after each episode, over users."""

    mean: tuple[float, ...]
    #: ``None`` with one user.
    std: tuple[float, ...] | None


@dataclass(frozen=True)
class AgentSummary:
    """One agent in one setting: per user, then totals."""

    total_steps: tuple[int, ...]
    presses: tuple[int, ...]
    steps_per_episode: tuple[tuple[int, ...], ...]
    presses_per_episode: tuple[tuple[int, ...], ...]
    turned_back_per_episode: tuple[tuple[int, ...], ...]
    wrong_trips_per_episode: tuple[tuple[int, ...], ...]
    truncated_per_episode: tuple[tuple[bool, ...], ...]
    #: Wrong-grip trips the agent turned back from before any press.
    turned_back_before_press: tuple[int, ...]
    wrong_trips: tuple[int, ...]
    #: Episodes cut off, per user.
    truncated: tuple[int, ...]
    #: Steps of the first ``FIRST`` episodes, per user.
    first_five_steps: tuple[int, ...]
    #: Mean steps an episode over the last ``LAST`` episodes, per user.
    last_five_steps_per_episode: tuple[float, ...]
    summary: AgentTotals
    cumulative_steps: CumulativeSteps
    #: ``--sensor tracker`` (or ``tracker-model``), per user: frames the
    #: landmarker read (or its model stood in for), and those it found no
    #: face in (``None``: the agent got the landmarks, or does not see the face).
    frames_tracked: tuple[int, ...] | None = None
    no_face_frames: tuple[int, ...] | None = None

    #: The per-user lists (``users`` long) and the per-episode ones (``users`` × ``episodes``).
    PER_USER = ("total_steps", "presses", "turned_back_before_press", "wrong_trips", "truncated", "first_five_steps",
                "last_five_steps_per_episode")
    PER_EPISODE = ("steps_per_episode", "presses_per_episode", "turned_back_per_episode", "wrong_trips_per_episode",
                   "truncated_per_episode")


@dataclass(frozen=True)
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
    answers: int | None = field(metadata=ABSENT_WHEN_NONE)
    pair: tuple[str, str]
    agents: dict[str, AgentSummary]
    t_test: TTest
    t_test_presses: TTest
    t_test_first_five: TTest


@dataclass(frozen=True)
class UserModel:
    """One simulated user: ``make_user(population, index, seed)``."""

    population: str
    index: int
    name: str
    #: Its ``UserConfig``, as JSON.
    config: dict


@dataclass(frozen=True)
class PilotResults:
    format: str
    version: str
    experiment: str
    description: str
    seed: int
    #: As asked for: a population, several separated by commas, or ``all``.
    population: str
    #: The populations run, in order (``settings`` has each one's, then the pooled).
    populations: tuple[str, ...]
    variant: str
    #: How the face agents got the face (``engine.sensor.sensors.SENSORS``).
    sensor: str
    #: Every agent's settings (``AgentConfig``, as JSON), changes applied.
    agent_configs: dict[str, dict]
    #: ``--set`` changes to the face agents, ``KEY=VALUE``.
    changes: tuple[str, ...]
    pair: tuple[str, str]
    calibration: tuple[str, ...]
    #: Users of each population.
    users: int
    user_models: tuple[UserModel, ...]
    episodes: int
    max_steps: int
    #: Processes the run had (``None``: an executor that does not say).
    workers: int | None
    elapsed_seconds: float
    cpu_seconds: float
    #: Session record paths (``--record``), else ``None``.
    records: tuple[str, ...] | None
    settings: tuple[SettingResult, ...]
    #: Dask: workers the cluster lost during the run, whose sessions ran
    #: again on others (``None``, and absent from the JSON: none lost).
    workers_lost: int | None = field(default=None, metadata=ABSENT_WHEN_NONE)

    @property
    def several_populations(self) -> bool:
        """More than one population run (each setting's file names its population; a pooled setting each)."""
        return len(self.populations) > 1

    def to_json(self) -> dict:
        """What ``results.json`` holds."""
        return json_ready(self)

    @classmethod
    def from_json(cls, data: object, source: str = "results") -> PilotResults:
        """The results ``to_json`` wrote, every field checked: a ``ValueError``
        naming ``source`` and the first field that is wrong, e.g.
        ``results.json: settings[2].agents.face-sarsa.total_steps: expected a
        list of integers, got a string at [1]``."""
        if not isinstance(data, dict) or data.get("format") != FORMAT:
            found = data.get("format") if isinstance(data, dict) else type(data).__name__
            raise ValueError(f"{source}: format {found!r}, expected a pilot's results ({FORMAT!r})")
        try:
            results = from_json_form(cls, data)
            for i, setting in enumerate(results.settings):
                _check_setting(setting, field_path("settings", i))
        except FormError as error:
            raise ValueError(f"{source}: {error}") from None
        return results


def _check_setting(setting: SettingResult, where: str) -> None:
    """What the types cannot say: every list as long as the setting's users and episodes, the pair among the agents."""
    users, episodes = setting.users, setting.episodes
    if setting.task not in (GRIP_TASK, CLEVER_HANS):
        raise FormError(field_path(where, "task"), f"expected {GRIP_TASK!r} or {CLEVER_HANS!r}, got {setting.task!r}")
    if setting.task == CLEVER_HANS and setting.answers is None:
        raise FormError(field_path(where, "answers"), "missing; expected an integer (a Clever Hans setting's)")
    for agent in setting.pair:
        if agent not in setting.agents:
            raise FormError(field_path(where, "agents"), f"no {agent!r}, one of the pair")
    for agent, data in setting.agents.items():
        at = field_path(field_path(where, "agents"), agent)
        lists = {name: getattr(data, name) for name in AgentSummary.PER_USER}
        lists.update({name: getattr(data, name) for name in ("frames_tracked", "no_face_frames")
                      if getattr(data, name) is not None})
        for name, values in lists.items():
            if len(values) != users:
                raise FormError(field_path(at, name), f"expected {users} values (one a user), got {len(values)}")
        for name in AgentSummary.PER_EPISODE:
            values = getattr(data, name)
            if len(values) != users or any(len(v) != episodes for v in values):
                raise FormError(field_path(at, name), f"expected {users} lists (one a user) of {episodes} values "
                                f"(one an episode), got {len(values)} of {sorted({len(v) for v in values})}")
        cumulative = data.cumulative_steps
        for name, values in (("mean", cumulative.mean), ("std", cumulative.std)):
            if values is not None and len(values) != episodes:
                raise FormError(field_path(field_path(at, "cumulative_steps"), name),
                                f"expected {episodes} values (one an episode), got {len(values)}")


def summarise_agent(runs, perfect_steps: float) -> AgentSummary:
    """``runs``: each user's ``JobResult``, in user order."""
    steps = np.array([r.steps for r in runs], dtype=float)  # users × episodes
    total = steps.sum(axis=1)
    cumulative = steps.cumsum(axis=1)
    last = steps[:, -LAST:].mean(axis=1)
    first = steps[:, :FIRST].sum(axis=1)

    def ints(values) -> tuple[int, ...]:
        return tuple(int(x) for x in values)

    return AgentSummary(
        total_steps=ints(total),
        presses=tuple(int(sum(r.presses)) for r in runs),
        steps_per_episode=tuple(ints(r.steps) for r in runs),
        presses_per_episode=tuple(ints(r.presses) for r in runs),
        turned_back_per_episode=tuple(ints(r.turned_back_before_press) for r in runs),
        wrong_trips_per_episode=tuple(ints(r.wrong_trips) for r in runs),
        truncated_per_episode=tuple(tuple(bool(x) for x in r.truncated) for r in runs),
        turned_back_before_press=tuple(int(sum(r.turned_back_before_press)) for r in runs),
        wrong_trips=tuple(int(sum(r.wrong_trips)) for r in runs),
        truncated=tuple(int(sum(r.truncated)) for r in runs),
        first_five_steps=ints(first),
        last_five_steps_per_episode=tuple(float(x) for x in last),
        summary=AgentTotals(
            total_steps=mean_std(total),
            presses=mean_std(sum(r.presses) for r in runs),
            turned_back_before_press=mean_std(sum(r.turned_back_before_press) for r in runs),
            wrong_trips=mean_std(sum(r.wrong_trips) for r in runs),
            truncated_episodes=int(sum(sum(r.truncated) for r in runs)),
            last_five_steps_per_episode=mean_std(last),
            last_five_over_perfect=float(last.mean() / perfect_steps),
            first_five_steps=mean_std(first),
        ),
        cumulative_steps=CumulativeSteps(
            mean=tuple(float(x) for x in cumulative.mean(axis=0)),
            std=tuple(float(x) for x in cumulative.std(axis=0, ddof=1)) if len(runs) > 1 else None,
        ),
        frames_tracked=None if any(r.frames is None for r in runs) else ints(r.frames for r in runs),
        no_face_frames=None if any(r.no_face_frames is None for r in runs) else ints(r.no_face_frames for r in runs),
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
        perfect_total_steps=perfect * episodes, answers=getattr(task, "answers", None), pair=(a, b), agents=agents,
        t_test=test("total_steps"), t_test_presses=test("presses"), t_test_first_five=test("first_five_steps"),
    )


def read_results(path: Path | str) -> PilotResults:
    """A pilot's ``results.json`` (or the ``--out`` folder holding it),
    every field checked (``PilotResults.from_json``): a ``ValueError``
    naming the file and what is wrong with it."""
    path = Path(path)
    if path.is_dir():
        path = path / "results.json"
    try:
        results = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ValueError(f"{path}: no such file") from None
    except OSError as error:  # one it may not read: why, not "[Errno 13] ..."
        raise ValueError(f"{path}: {error.strerror or error}") from None
    except (UnicodeDecodeError, ValueError) as error:
        raise ValueError(f"{path}: not a pilot's results ({error})") from None
    return PilotResults.from_json(results, str(path))
