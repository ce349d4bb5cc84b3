"""Pilot runs: the thesis' experiments with simulated users, headless.

An *experiment* is a list of *settings* (a task: grips × objects); in each
setting every agent of the experiment's *pair* (the face-valuing agent and
the task-feature agent, compared blind: the user model never knows which
runs) and the ``oracle`` (a calibration row, never in the t-test) runs one
15-episode session with each of the same simulated users. A *job* is one
(setting, agent, user) session; jobs run on an ``Executor`` (a process pool
by default, serial for tests and ``--workers 1``), and every random draw of
a job comes from (seed, setting, agent, user index), so the results do not
depend on the number of workers or the order jobs finish in.

Pairing: user ``i`` is ``make_user(population, i, seed)``, made afresh for
each agent, and the task's seed (the objects and the initial grips) for user
``i`` is the same for every agent of a setting.

``run_pilot`` returns the results as a JSON-ready dict (``FORMAT``); the
statistics are scipy's (``ttest_rel``: paired, two-tailed). ``write_outputs``
writes ``results.json``, one CSV per setting and PNG figures (matplotlib,
imported only there). Nothing here draws on a terminal: ``tui.pilot_view``
does that.
"""

from __future__ import annotations

import concurrent.futures as cf
import csv
import dataclasses
import json
import math
import multiprocessing
import os
import secrets
import sys
import time
import warnings
import zlib
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from engine import __version__

FORMAT = "facevalue-pilot/1"
ORACLE = "oracle"
#: Episodes at the end of a session whose mean steps say how well it learned.
LAST = 5
#: Episodes at the start of a session: how fast it learned (transfer's measure).
FIRST = 5


# --- experiments and settings -------------------------------------------------


GRIP_TASK = "grip-selection"
CLEVER_HANS = "clever-hans"


@dataclass(frozen=True)
class Setting:
    """One task configuration of an experiment."""

    experiment: str
    #: Grips of the grip-selection task (``None`` for the Clever Hans task).
    grips: int | None
    #: ``None``: the infinite setting (a new object every episode).
    objects: int | None
    #: ``grip-selection`` or ``clever-hans`` (transfer's second task).
    task: str = GRIP_TASK

    @property
    def name(self) -> str:
        if self.task == CLEVER_HANS:
            return CLEVER_HANS
        objects = "infinite" if self.objects is None else f"objects-{self.objects}"
        return f"{objects}-grips-{self.grips}"

    def task_config(self, max_steps: int = 500):
        from engine.world.task import CountingConfig, TaskConfig

        if self.task == CLEVER_HANS:
            return CountingConfig(max_steps=max_steps)
        return TaskConfig(grips=self.grips, objects=self.objects, max_steps=max_steps)


@dataclass(frozen=True)
class Experiment:
    name: str
    description: str
    #: The two agents the t-test compares, (a, b): statistic is of a − b.
    pair: tuple[str, str]
    objects: tuple[int | None, ...]
    grips: tuple[int, ...] = (2, 4, 8)
    #: Agents reported beside the pair, not compared by the t-test.
    calibration: tuple[str, ...] = (ORACLE,)
    #: Settings of other tasks, after the grip settings.
    other_tasks: tuple[str, ...] = ()

    @property
    def agents(self) -> tuple[str, ...]:
        return self.pair + self.calibration

    def settings(self, grips: Sequence[int] | None = None,
                 objects: Sequence[int | None] | None = None) -> list[Setting]:
        grips = tuple(grips) if grips else self.grips
        objects = tuple(objects) if objects else self.objects
        return [Setting(self.name, g, o) for o in objects for g in grips] + [
            Setting(self.name, None, None, task) for task in self.other_tasks]

    def agent_config(self, variant_name: str, agent: str, changes: Sequence[str] = ()):
        """The variant's settings for ``agent`` (transfer's two are the
        variant's ``transfer_agent``), with ``changes`` (``KEY=VALUE``, for
        the face agents)."""
        from engine.learning.agents import set_option, variant

        if agent in ("transferred", "fresh"):
            from engine.experiments.transfer import transfer_agent

            agent = transfer_agent(variant_name)
        config = variant(variant_name, agent)
        if agent.startswith("face"):
            for change in changes:
                key, _, value = change.partition("=")
                config = set_option(config, key.strip(), value.strip())
        return config


EXPERIMENTS: dict[str, Experiment] = {
    e.name: e
    for e in (
        Experiment("grid", "Experiment 1 (§5.3): 2, 4, 8 objects × 2, 4, 8 grips, Sarsa(λ)",
                   ("face-sarsa", "task-sarsa"), objects=(2, 4, 8)),
        Experiment("infinite", "Experiment 2 (§5.4): a new object every episode, Sarsa(λ)",
                   ("face-sarsa", "task-sarsa"), objects=(None,)),
        Experiment("actor-critic", "Chapter 6: the infinite setting with the actor-critic",
                   ("face-ac", "task-ac"), objects=(None,)),
        Experiment("transfer", "Chapter 6's transfer: a face critic learned with the user (infinite objects, "
                   "4 grips, as many episodes), handed to a fresh agent with 2 or 8 grips or in the Clever Hans "
                   "task, against a critic learned from scratch (thesis: the actor-critic's; tuned: shaping Sarsa)",
                   ("transferred", "fresh"), objects=(None,), grips=(2, 8), calibration=(),
                   other_tasks=(CLEVER_HANS,)),
    )
}


def experiment(name: str) -> Experiment:
    if name not in EXPERIMENTS:
        raise ValueError(f"unknown experiment {name!r}: expected one of {', '.join(EXPERIMENTS)}")
    return EXPERIMENTS[name]


# --- jobs -----------------------------------------------------------------------


def _tag(text: str) -> int:
    return zlib.crc32(text.encode())


@dataclass(frozen=True)
class Job:
    """One session: an agent with a user in a setting. Picklable."""

    setting: Setting
    agent: str
    user: int
    episodes: int
    seed: int
    population: str
    variant: str
    #: This agent's settings (``engine.learning.agents.AgentConfig``, frozen).
    config: Any
    max_steps: int = 500
    #: Folder for a session record, or ``None`` (no record).
    record_dir: str | None = None
    #: Prefix of the record's file name: one per pilot run.
    run_id: str = ""

    def agent_seed(self) -> np.random.SeedSequence:
        return np.random.SeedSequence([self.seed, _tag(self.setting.name), _tag(self.agent), self.user])

    def env_seed(self) -> int:
        """The task's seed: the same for every agent with this user here."""
        ss = np.random.SeedSequence([self.seed, _tag(self.setting.name), _tag("task"), self.user])
        return int(ss.generate_state(1)[0])

    def source_seed(self) -> int:
        """Transfer: the seed of the source task the critic learns in: the
        same objects and initial grips for a user whatever setting the critic
        is then given to; the training learner's draws are seeded from it and
        the user too, so each user has one critic for every setting."""
        ss = np.random.SeedSequence([self.seed, _tag("transfer-source"), self.user])
        return int(ss.generate_state(1)[0])

    @property
    def record_name(self) -> str:
        return f"{self.run_id}{self.setting.experiment}-{self.setting.name}-{self.agent}-user{self.user:03d}.jsonl"


@dataclass
class JobResult:
    """One session's episodes, as plain lists (cheap to send between processes)."""

    steps: list[int]
    presses: list[int]
    turned_back_before_press: list[int]
    wrong_trips: list[int]
    truncated: list[bool]
    cpu_seconds: float = 0.0
    record: str | None = None


def run_job(job: Job) -> JobResult:
    """Runs one job (in whichever process the executor chose)."""
    if job.setting.experiment == "transfer":
        return transfer_job(job)
    return session_job(job)


class _Recorder:
    """A job's session record, or nothing."""

    def __init__(self, job: Job, task, user_name: str, user_config) -> None:
        self.writer = None
        self.on_step = self.on_episode = None
        if job.record_dir is not None:
            from engine.run.record import SessionWriter

            self.writer = SessionWriter(job.record_dir, record_header(job, task, user_name, user_config),
                                        name=job.record_name)
            self.on_step, self.on_episode = self.writer.write_step, self.writer.write_episode

    @property
    def path(self) -> str | None:
        return None if self.writer is None else str(self.writer.path)

    def close(self) -> None:
        if self.writer is not None:
            self.writer.close()


def session_job(job: Job) -> JobResult:
    from engine.learning.agents import make_agent
    from engine.run.session import Session
    from engine.world.users import make_user

    start = time.process_time()
    task = job.setting.task_config(job.max_steps)
    user = make_user(job.population, job.user, job.seed)
    rng = np.random.default_rng(job.agent_seed())
    holder: dict[str, Session] = {}

    def grip_is_right(obs) -> bool:  # the oracle's privileged sight
        env = holder["session"].env
        return env.grip == env.preferred_grip()

    agent = make_agent(job.agent, task, rng, job.config, grip_is_right=grip_is_right if job.agent == ORACLE else None)
    recorder = _Recorder(job, task, user.name, user.config)
    try:
        session = Session(task, agent, user, episodes=job.episodes, seed=job.env_seed(),
                          on_step=recorder.on_step, on_episode=recorder.on_episode)
        holder["session"] = session
        episodes = session.run()
    finally:
        recorder.close()
    return _job_result(episodes, start, recorder.path)


def _job_result(episodes, start: float, record: str | None) -> JobResult:
    return JobResult(
        steps=[e.steps for e in episodes],
        presses=[e.presses for e in episodes],
        turned_back_before_press=[e.turned_back_before_press for e in episodes],
        wrong_trips=[e.wrong_trips for e in episodes],
        truncated=[bool(e.truncated) for e in episodes],
        cpu_seconds=time.process_time() - start,
        record=record,
    )


def transfer_job(job: Job) -> JobResult:
    """``transfer``'s two agents (``engine.experiments.transfer``): ``transferred``, a
    fresh face agent (``transfer_agent(job.variant)``) given the critic
    learned with user ``job.user`` in the source setting; ``fresh``, the same
    agent with a critic from scratch. Both meet the same user and the same
    task seed; only the test session is returned (and recorded)."""
    from engine.experiments.transfer import run_transfer, transfer_agent
    from engine.world.users import make_user

    start = time.process_time()
    task = job.setting.task_config(job.max_steps)
    user = make_user(job.population, job.user, job.seed)  # for the record's header only
    recorder = _Recorder(job, task, user.name, user.config)
    try:
        episodes = run_transfer(job.agent, task, job.config, job.population, job.user, job.seed, job.episodes,
                                np.random.default_rng(job.agent_seed()), train_seed=job.source_seed(),
                                test_seed=job.env_seed(), on_step=recorder.on_step, on_episode=recorder.on_episode,
                                agent_name=transfer_agent(job.variant))
    finally:
        recorder.close()
    return _job_result(episodes, start, recorder.path)


def record_header(job: Job, task, user_name: str, user_config) -> dict:
    """The session record's header for a pilot job."""
    return {
        "agent": job.agent,
        "blind": False,
        "app": "facevalue pilot",
        "experiment": job.setting.experiment,
        "setting": job.setting.name,
        "task": dataclasses.asdict(task),
        "seed": job.seed,
        "seeds": {"agent": job.agent_seed().entropy, "task": job.env_seed(), "user": [job.population, job.user, job.seed],
                  **({"source_task": job.source_seed()} if job.setting.experiment == "transfer" else {})},
        "episodes": job.episodes,
        "variant": job.variant,
        "agent_config": dataclasses.asdict(job.config),
        "user": {"kind": "simulated", "name": user_name, "population": job.population, "index": job.user,
                 "config": dataclasses.asdict(user_config)},
    }


# --- executors ------------------------------------------------------------------


class Executor(Protocol):
    """Runs ``fn`` over ``jobs``; yields ``(index, result)`` as each finishes,
    in any order. A distributed engine can stand in for the process pool."""

    def imap(self, fn: Callable[[Any], Any], jobs: Sequence[Any]) -> Iterator[tuple[int, Any]]: ...


class SerialExecutor:
    """In this process, in order: for tests and ``--workers 1``."""

    workers = 1

    def imap(self, fn, jobs):
        for i, job in enumerate(jobs):
            yield i, fn(job)


class PoolExecutor:
    """A process pool on ``workers`` cores (default: all this process may use).

    Workers come from a fork server that has imported the engine once, so
    each starts in milliseconds and none inherits the parent's threads (the
    progress bar's)."""

    def __init__(self, workers: int | None = None) -> None:
        self.workers = workers or available_cores()

    def imap(self, fn, jobs):
        methods = multiprocessing.get_all_start_methods()
        if "forkserver" in methods:
            context = multiprocessing.get_context("forkserver")
            context.set_forkserver_preload(["engine.experiments.pilot", "engine.run.session", "engine.learning.agents", "engine.world.users"])
        else:
            context = multiprocessing.get_context("spawn")
        jobs = list(jobs)  # no more processes than jobs
        with cf.ProcessPoolExecutor(max_workers=max(1, min(self.workers, len(jobs))), mp_context=context) as pool:
            futures = {pool.submit(fn, job): i for i, job in enumerate(jobs)}
            try:
                for future in cf.as_completed(futures):
                    yield futures[future], future.result()
            except BaseException:
                for future in futures:
                    future.cancel()
                raise


def available_cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def make_executor(workers: int | None = None) -> Executor:
    """``workers`` 1: serial; ``None``: a pool on every core."""
    if workers is not None and workers < 1:
        raise ValueError(f"workers must be at least 1, got {workers}")
    return SerialExecutor() if workers == 1 else PoolExecutor(workers)


# --- the run --------------------------------------------------------------------


@dataclass
class PilotConfig:
    experiment: str
    users: int = 20
    episodes: int = 15
    seed: int = 0
    population: str = "default"
    variant: str = "tuned"
    grips: tuple[int, ...] | None = None
    objects: tuple[int, ...] | None = None
    max_steps: int = 500
    record_dir: str | None = None
    #: Changes to the face agents' settings, ``KEY=VALUE`` (``--set``).
    changes: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        from engine.learning.agents import VARIANTS
        from engine.world.users import POPULATIONS

        experiment(self.experiment)
        if self.users < 1:
            raise ValueError(f"users must be at least 1, got {self.users}")
        if self.episodes < 1:
            raise ValueError(f"episodes must be at least 1, got {self.episodes}")
        if self.seed < 0:
            raise ValueError(f"seed must be 0 or more, got {self.seed}")
        if self.population not in POPULATIONS:
            raise ValueError(f"unknown population {self.population!r}: expected one of {', '.join(POPULATIONS)}")
        if self.variant not in VARIANTS:
            raise ValueError(f"unknown variant {self.variant!r}: expected one of {', '.join(VARIANTS)}")
        for g in self.grips or ():
            if g < 1:
                raise ValueError(f"grips must be at least 1, got {g}")
        if self.objects is not None:
            if None in EXPERIMENTS[self.experiment].objects:
                raise ValueError(f"objects: {self.experiment!r} has a new object every episode; "
                                 "a number of objects applies to grid only")
            for o in self.objects:
                if o < 1:
                    raise ValueError(f"objects must be at least 1, got {o}")
        if self.max_steps < 1:
            raise ValueError(f"max_steps must be at least 1, got {self.max_steps}")
        for change in self.changes:
            if "=" not in change:
                raise ValueError(f"--set {change}: expected KEY=VALUE, e.g. wait_steps=0")
        EXPERIMENTS[self.experiment].agent_config(self.variant, "face-sarsa", self.changes)  # refuses bad keys now


def plan(config: PilotConfig) -> list[Job]:
    """Every job of the run, longest settings and face agents first (so the
    pool's last jobs are short ones)."""
    exp = experiment(config.experiment)
    configs = {agent: exp.agent_config(config.variant, agent, config.changes) for agent in exp.agents}
    run_id = f"{time.strftime('%Y%m%d-%H%M%S')}-{secrets.token_hex(2)}-" if config.record_dir else ""
    jobs = [
        Job(setting, agent, user, config.episodes, config.seed, config.population, config.variant, configs[agent],
            config.max_steps, config.record_dir, run_id)
        for setting in exp.settings(config.grips, config.objects)
        for agent in exp.agents
        for user in range(config.users)
    ]
    weight = {a: i for i, a in enumerate(exp.agents)}
    return sorted(jobs, key=lambda j: (-(j.setting.grips or 0), -(j.setting.objects or 99), weight[j.agent], j.user))


def run_pilot(config: PilotConfig, executor: Executor | None = None,
              progress: Callable[[int, int], None] | None = None) -> dict:
    """Runs the experiment; returns the results (``FORMAT``, JSON-ready).
    ``progress(done, total)`` is called after each job."""
    from engine.world.users import make_user

    executor = executor or SerialExecutor()
    exp = experiment(config.experiment)
    jobs = plan(config)
    started = time.perf_counter()
    results: dict[tuple[str, str, int], JobResult] = {}
    if progress:
        progress(0, len(jobs))
    for done, (i, result) in enumerate(executor.imap(run_job, jobs), start=1):
        job = jobs[i]
        results[(job.setting.name, job.agent, job.user)] = result
        if progress:
            progress(done, len(jobs))
    elapsed = time.perf_counter() - started
    workers = getattr(executor, "workers", None)
    settings = [summarise_setting(s, exp, config, results) for s in exp.settings(config.grips, config.objects)]
    users = [make_user(config.population, i, config.seed) for i in range(config.users)]
    return {
        "format": FORMAT,
        "version": __version__,
        "experiment": exp.name,
        "description": exp.description,
        "seed": config.seed,
        "population": config.population,
        "variant": config.variant,
        "agent_configs": {agent: dataclasses.asdict(exp.agent_config(config.variant, agent, config.changes))
                          for agent in exp.agents},
        "changes": list(config.changes),
        "pair": list(exp.pair),
        "calibration": list(exp.calibration),
        "users": config.users,
        "user_models": [{"index": i, "name": u.name, "config": dataclasses.asdict(u.config)} for i, u in enumerate(users)],
        "episodes": config.episodes,
        "max_steps": config.max_steps,
        "workers": None if workers is None else min(workers, len(jobs)),  # the processes the run had
        "elapsed_seconds": round(elapsed, 3),
        "cpu_seconds": round(sum(r.cpu_seconds for r in results.values()), 3),
        "records": sorted(r.record for r in results.values() if r.record) if config.record_dir else None,
        "settings": settings,
    }


# --- statistics -----------------------------------------------------------------


def _num(x) -> float | None:
    """A JSON-safe float (NaN and infinities become null)."""
    x = float(x)
    return None if not math.isfinite(x) else x


def mean_std(values: Iterable[float]) -> dict:
    """Mean and sample standard deviation (ddof 1; null with one value)."""
    v = np.asarray(list(values), dtype=float)
    return {"mean": _num(v.mean()) if v.size else None, "std": _num(v.std(ddof=1)) if v.size > 1 else None}


def paired_t_test(a: Sequence[float], b: Sequence[float], measure: str = "total_steps",
                  names: tuple[str, str] = ("a", "b")) -> dict:
    """Paired two-tailed t-test (scipy.stats.ttest_rel) of a − b.

    ``statistic`` and ``p_value`` are null when the test is undefined (fewer
    than two pairs, or every difference the same: say both agents hit the
    step limit in every episode; ``note`` says so)."""
    from scipy import stats

    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.shape != b.shape:
        raise ValueError(f"paired t-test needs as many values in each group, got {a.size} and {b.size}")
    diff = a - b
    out = {"measure": measure, "a": names[0], "b": names[1], "n": int(a.size),
           "mean_difference": _num(diff.mean()) if a.size else None, "statistic": None, "p_value": None}
    if a.size >= 2 and np.ptp(diff) == 0:
        out["note"] = f"every difference is {diff[0]:g}: the t-test is undefined"
    elif a.size >= 2:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # zero variance: nan, reported as null
            result = stats.ttest_rel(a, b)
        out["statistic"], out["p_value"] = _num(result.statistic), _num(result.pvalue)
    return out


def summarise_agent(runs: list[JobResult], perfect_steps: float) -> dict:
    steps = np.array([r.steps for r in runs], dtype=float)  # users × episodes
    total = steps.sum(axis=1)
    presses = [int(sum(r.presses)) for r in runs]
    cumulative = steps.cumsum(axis=1)
    last = steps[:, -LAST:].mean(axis=1)
    first = steps[:, :FIRST].sum(axis=1)
    return {
        "total_steps": [int(t) for t in total],
        "presses": presses,
        "steps_per_episode": [[int(x) for x in r.steps] for r in runs],
        "presses_per_episode": [list(map(int, r.presses)) for r in runs],
        "turned_back_per_episode": [list(map(int, r.turned_back_before_press)) for r in runs],
        "wrong_trips_per_episode": [list(map(int, r.wrong_trips)) for r in runs],
        "truncated_per_episode": [list(map(bool, r.truncated)) for r in runs],
        "turned_back_before_press": [int(sum(r.turned_back_before_press)) for r in runs],
        "wrong_trips": [int(sum(r.wrong_trips)) for r in runs],
        "truncated": [int(sum(r.truncated)) for r in runs],
        "first_five_steps": [int(x) for x in first],
        "last_five_steps_per_episode": [float(x) for x in last],
        "summary": {
            "total_steps": mean_std(total),
            "presses": mean_std(presses),
            "turned_back_before_press": mean_std(sum(r.turned_back_before_press) for r in runs),
            "wrong_trips": mean_std(sum(r.wrong_trips) for r in runs),
            "truncated_episodes": int(sum(sum(r.truncated) for r in runs)),
            "last_five_steps_per_episode": mean_std(last),
            "last_five_over_perfect": _num(last.mean() / perfect_steps),
            "first_five_steps": mean_std(first),
        },
        "cumulative_steps": {
            "mean": [float(x) for x in cumulative.mean(axis=0)],
            "std": [_num(x) for x in cumulative.std(axis=0, ddof=1)] if len(runs) > 1 else None,
        },
    }


def summarise_setting(setting: Setting, exp: Experiment, config: PilotConfig,
                      results: dict[tuple[str, str, int], JobResult]) -> dict:
    task = setting.task_config(config.max_steps)
    perfect = task.perfect_steps  # 11 in the grip task; the mean over questions in Clever Hans
    agents = {
        agent: summarise_agent([results[(setting.name, agent, u)] for u in range(config.users)], perfect)
        for agent in exp.agents
    }
    a, b = exp.pair
    return {
        "experiment": exp.name,
        "name": setting.name,
        "task": setting.task,
        "grips": setting.grips,
        "objects": setting.objects,
        "episodes": config.episodes,
        "users": config.users,
        "perfect_steps_per_episode": perfect,
        "perfect_total_steps": perfect * config.episodes,
        **({"answers": task.answers} if setting.task == CLEVER_HANS else {}),
        "pair": [a, b],
        "agents": agents,
        "t_test": paired_t_test(agents[a]["total_steps"], agents[b]["total_steps"], "total_steps", (a, b)),
        "t_test_presses": paired_t_test(agents[a]["presses"], agents[b]["presses"], "presses", (a, b)),
        "t_test_first_five": paired_t_test(agents[a]["first_five_steps"], agents[b]["first_five_steps"],
                                           "first_five_steps", (a, b)),
    }


# --- outputs --------------------------------------------------------------------

CSV_FIELDS = ("experiment", "setting", "grips", "objects", "agent", "user", "episode", "steps", "cumulative_steps",
              "presses", "turned_back_before_press", "wrong_trips", "truncated")


def _episode_rows(setting: dict) -> Iterator[dict]:
    for agent, data in setting["agents"].items():
        for user, steps in enumerate(data["steps_per_episode"]):
            cumulative = np.cumsum(steps)
            for episode, n in enumerate(steps):
                yield {
                    "experiment": setting["experiment"], "setting": setting["name"],
                    "grips": "" if setting["grips"] is None else setting["grips"],
                    "objects": "" if setting["objects"] is None else setting["objects"], "agent": agent,
                    "user": user, "episode": episode, "steps": n, "cumulative_steps": int(cumulative[episode]),
                    "presses": data["presses_per_episode"][user][episode],
                    "turned_back_before_press": data["turned_back_per_episode"][user][episode],
                    "wrong_trips": data["wrong_trips_per_episode"][user][episode],
                    "truncated": int(data["truncated_per_episode"][user][episode]),
                }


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


def setting_file(setting: dict, kind: str) -> str:
    """``EXPERIMENT-SETTING.csv`` / ``.png``."""
    return f"{setting['experiment']}-{setting['name']}.{kind}"


def output_names(results: dict) -> set[str]:
    """The files ``write_outputs`` writes for ``results`` (with figures)."""
    names = {"results.json", f"{results['experiment']}.png"}
    for setting in results["settings"]:
        names |= {setting_file(setting, kind) for kind in ("csv", "png")}
    return names


def write_outputs(results: dict, out: Path | str, figures: bool = True) -> list[Path]:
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
        earlier = output_names(json.loads(path.read_text(encoding="utf-8")))
    except (OSError, ValueError, KeyError, TypeError):
        earlier = set()  # no earlier run, or not one of ours: leave everything
    path.write_text(json.dumps(results, indent=1) + "\n", encoding="utf-8")
    written.append(path)
    for setting in results["settings"]:
        path = out / setting_file(setting, "csv")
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


def write_figures(results: dict, out: Path) -> list[Path]:
    """One PNG per setting and one of the whole experiment: mean cumulative
    steps over users per episode (± one standard deviation), with the perfect
    agent's 11 a step (the thesis' Figures 5.3–5.5 and 6.1)."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    settings = results["settings"]
    written = []

    def draw(ax, setting, legend=True):
        episodes = np.arange(1, setting["episodes"] + 1)
        for agent, data in setting["agents"].items():
            mean = np.array(data["cumulative_steps"]["mean"])
            style = {"linestyle": ":", "linewidth": 1.2} if agent in results["calibration"] else {"linewidth": 1.8}
            line, = ax.plot(episodes, mean, marker="o", markersize=3, label=agent, **style)
            std = data["cumulative_steps"]["std"]
            if std is not None and agent not in results["calibration"]:
                std = np.array([np.nan if s is None else s for s in std])
                # steps are never below 0, whatever the spread
                ax.fill_between(episodes, np.maximum(mean - std, 0), mean + std, alpha=0.15, color=line.get_color())
        ax.plot(episodes, episodes * setting["perfect_steps_per_episode"], color="black", linewidth=1,
                linestyle="--", label="perfect")
        p = setting["t_test"]["p_value"]
        ax.set_title(setting_title(setting) + ("" if p is None else f" (p = {p:.2g})"), fontsize=9)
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
        path = out / setting_file(setting, "png")
        fig.savefig(path)
        plt.close(fig)
        written.append(path)
    rows, cols = grid_shape(settings)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.3 * rows), dpi=110, squeeze=False)
    for k, setting in enumerate(settings):
        draw(axes[k // cols][k % cols], setting, legend=k == 0)
    for k in range(len(settings), rows * cols):
        axes[k // cols][k % cols].axis("off")
    fig.suptitle(f"{results['experiment']}: {results['users']} users, {results['population']} population, "
                 f"{results['variant']} agents")
    fig.tight_layout()
    path = out / f"{results['experiment']}.png"
    fig.savefig(path)
    plt.close(fig)
    written.append(path)
    return written


def setting_title(setting: dict) -> str:
    if setting.get("task", GRIP_TASK) == CLEVER_HANS:
        return f"Clever Hans ({setting.get('answers', '?')} answers)"
    objects = "new object each episode" if setting["objects"] is None else f"{setting['objects']} objects"
    return f"{setting['grips']} grips, {objects}"


def grid_shape(settings: list[dict]) -> tuple[int, int]:
    """Rows (objects) × columns (grips) when the settings form that grid."""
    grips = {s["grips"] for s in settings}
    objects = {s["objects"] for s in settings}
    if None not in grips and len(grips) * len(objects) == len(settings):
        return len(objects), len(grips)
    cols = min(3, len(settings))
    return -(-len(settings) // cols), cols


def main_results_line(setting: dict) -> str:
    """One line per setting, for logs."""
    a, b = setting["pair"]
    sa, sb = setting["agents"][a]["summary"], setting["agents"][b]["summary"]
    p = setting["t_test"]["p_value"]
    return (f"{setting['experiment']} {setting['name']}: {a} {sa['total_steps']['mean']:.0f} vs "
            f"{b} {sb['total_steps']['mean']:.0f} steps (p={'n/a' if p is None else f'{p:.3g}'})")


if __name__ == "__main__":  # pragma: no cover - a quick look without the CLI
    r = run_pilot(PilotConfig(sys.argv[1] if len(sys.argv) > 1 else "infinite", users=4), PoolExecutor())
    for s in r["settings"]:
        print(main_results_line(s))
