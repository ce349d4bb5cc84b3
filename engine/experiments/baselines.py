"""``facevalue baselines``: a leaderboard of agents on the same simulated users.

The project's tabular agents (face-sarsa, task-sarsa and the oracle, a
calibration told whether its grip is right) and, with the ``[baselines]``
extra (stable-baselines3, sb3-contrib, torch), four off-the-shelf deep RL
agents (MaskablePPO, PPO, DQN, A2C) each work with the same users in the
infinite setting (a new object every episode): user ``i`` of a population
at ``--seed`` (``make_user``), with the same task seed (objects and first
grips) as the pilot's ``infinite`` jobs for that user (``Job.env_seed``),
for the same number of episodes.

How every agent learns: online, in one session per user, as a person would
sit through it. A fresh agent for each user learns from that user's
presses as the episodes go; the episodes the user sits through are the
budget, and every step counted is one the user watched (exploration and
all). The tabular agents run through the pilot's own jobs
(``jobs.session_job``). An SB3 agent is trained with ``learn`` on
``facevalue/FaceValuing-v0`` for that user (``user_seed=--seed``, the env's
first reset seeded with the task seed), and stopped once ``episodes``
episodes have ended; its steps, presses, wrong trips and truncations are the
env's ``info`` at each episode's end, which are the pilot's own counters
(the env is the pilot's step loop). PPO, DQN and A2C see no mask: an action
the mask excludes is a step in which nothing moves, counted as a step.

Every row is paired with face-sarsa's, user by user, by scipy's paired
two-tailed t-test (``statistics.paired_t_test``).

Cheap to import (no numpy): the command line reads the agents from here.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from .. import __version__
from ..errors import ConfigError
from ..names import ORACLE
from ..world.populations import make_user, parse_populations
from .json_form import json_ready
from .setting import Setting

if TYPE_CHECKING:
    from .executors import Executor
    from .jobs import Job, JobResult
    from .results import AgentSummary
    from .statistics import TTest

FORMAT = "facevalue-baselines/1"
#: The agent every other is paired with.
REFERENCE = "face-sarsa"
#: The project's agents, run as the pilot runs them (no extra needed).
TABULAR = ("face-sarsa", "task-sarsa", ORACLE)
#: The experiment whose jobs (and task seeds) the leaderboard shares: a new object every episode.
EXPERIMENT = "infinite"
#: What the ``[baselines]`` extra brings, by import name.
EXTRA_MODULES = ("torch", "stable_baselines3", "sb3_contrib")
#: How to get them (torch first, pinned: a plain ``torch`` pulls a multi-GB CUDA build).
INSTALL = "pip install torch==2.13.0 && pip install -e '.[baselines]'"


@dataclass(frozen=True)
class Sb3Agent:
    """An off-the-shelf agent of stable-baselines3 or sb3-contrib, as the leaderboard builds it."""

    #: One line for ``--help``.
    help: str
    #: Where its class is: ``stable_baselines3`` or ``sb3_contrib``.
    module: str
    name: str
    #: It reads the env's ``action_masks()`` (MaskablePPO); the others see no mask.
    masked: bool
    #: Its constructor's keyword arguments beside SB3's defaults, as (name, value) pairs.
    settings: tuple[tuple[str, object], ...] = ()


#: The SB3 agents. Settings: SB3's defaults but for what a 15-episode session
#: needs: PPO's rollout of 256 steps (its 2048 is more than most users' 15
#: episodes, docs/results/maskable-ppo.md); DQN's replay buffer the session's
#: most steps (``buffer_size`` is set per run to ``episodes × max_steps``) and its
#: target network copied every 500 steps (SB3's 10,000 is more than a session's
#: 7,500 at most: it would never be copied); its exploration schedule is a
#: fraction of that budget (``learn``'s ``total_timesteps``).
SB3_AGENTS = {
    "maskable-ppo": Sb3Agent("sb3-contrib's MaskablePPO, masked as the env's action_masks() says", "sb3_contrib",
                             "MaskablePPO", True, (("n_steps", 256), ("batch_size", 64))),
    "ppo": Sb3Agent("stable-baselines3's PPO (no mask)", "stable_baselines3", "PPO", False,
                    (("n_steps", 256), ("batch_size", 64))),
    "dqn": Sb3Agent("stable-baselines3's DQN (no mask)", "stable_baselines3", "DQN", False,
                    (("target_update_interval", 500),)),
    "a2c": Sb3Agent("stable-baselines3's A2C (no mask)", "stable_baselines3", "A2C", False),
}
#: Every agent, in the leaderboard's default order.
AGENTS = TABULAR + tuple(SB3_AGENTS)
#: One line each, for ``--help``.
AGENT_HELP = {
    "face-sarsa": "Sarsa(λ) over the face (every row is paired with it)",
    "task-sarsa": "Sarsa(λ) over the object and the grip: the presses alone",
    ORACLE: "a calibration, told whether its grip is right",
    **{name: spec.help for name, spec in SB3_AGENTS.items()},
}


def extra_installed() -> bool:
    """Whether the ``[baselines]`` extra is importable here (nothing is imported)."""
    return all(importlib.util.find_spec(name) is not None for name in EXTRA_MODULES)


def parse_agents(text: str) -> tuple[str, ...]:
    """``face-sarsa,ppo`` or ``all``: the agents named, checked, in the leaderboard's order."""
    if text == "all":
        return AGENTS
    names = tuple(name.strip() for name in text.split(","))
    for name in names:
        if name not in AGENTS:
            raise ConfigError("agents", f"{name}: unknown agent; expected {', '.join(AGENTS)} "
                              "(several separated by commas) or all")
    if len(set(names)) != len(names):
        raise ConfigError("agents", f"{text}: names an agent twice")
    return tuple(a for a in AGENTS if a in names)


@dataclass(frozen=True)
class BaselinesConfig:
    #: A population (``engine.world.populations.POPULATIONS``), several separated
    #: by commas, or ``all``: one table each.
    population: str = "default"
    #: Simulated users of each population, the same for every agent.
    users: int = 20
    #: Episodes per session: the budget of every agent.
    episodes: int = 15
    #: Seed of every random draw (the pilot's --seed: the same users and tasks).
    seed: int = 0
    #: Grips of the task (a new object every episode).
    grips: int = 4
    #: The tabular agents' settings (``AgentSpec.variant``).
    variant: str = "tuned"
    #: The agents that run (face-sarsa always does: every row is paired with it).
    agents: tuple[str, ...] = AGENTS
    #: Steps after which an episode is cut off, counted as truncated.
    max_steps: int = 500

    def __post_init__(self) -> None:
        for name in ("users", "episodes"):
            if getattr(self, name) < 1:
                raise ConfigError(name, f"must be at least 1, got {getattr(self, name)}")
        if self.seed < 0:
            raise ConfigError("seed", f"must be 0 or more, got {self.seed}")
        try:
            populations = self.populations
        except ValueError as error:
            raise ConfigError("population", f": {error}") from None
        if len(set(populations)) != len(populations):
            raise ConfigError("population", f"{self.population}: names a population twice")
        unknown = [a for a in self.agents if a not in AGENTS]
        if unknown:
            raise ConfigError("agents", f"{unknown[0]}: unknown agent; expected {', '.join(AGENTS)}")
        if REFERENCE not in self.agents:
            object.__setattr__(self, "agents", (REFERENCE, *self.agents))
        object.__setattr__(self, "agents", tuple(a for a in AGENTS if a in self.agents))
        try:
            self.agent_spec  # refuses an unknown variant
        except ValueError as error:
            raise ConfigError("variant", f": {error}") from None
        try:
            self.setting.task_config(self.max_steps)  # the task refuses bad grips and max_steps
        except ValueError as error:
            name = "max_steps" if str(error).startswith("max_steps") else "grips"
            raise ConfigError(name, f": {error}") from None

    @property
    def populations(self) -> tuple[str, ...]:
        return parse_populations(self.population)

    @property
    def setting(self) -> Setting:
        return Setting(EXPERIMENT, self.grips, None)

    @property
    def agent_spec(self):
        from ..specs import AgentSpec

        return AgentSpec(self.variant)

    @property
    def sb3_agents(self) -> tuple[str, ...]:
        return tuple(a for a in self.agents if a in SB3_AGENTS)


def without_extra(config: BaselinesConfig) -> tuple[BaselinesConfig, tuple[str, ...]]:
    """``config`` less its SB3 agents when the extra is not installed, and those left out."""
    skipped = () if extra_installed() else config.sb3_agents
    if not skipped:
        return config, ()
    return dataclasses.replace(config, agents=tuple(a for a in config.agents if a not in skipped)), skipped


def agent_settings(config: BaselinesConfig, agent: str):
    """What a job of ``agent`` carries as its ``config``: the tabular agent's
    ``AgentConfig``, or the SB3 agent's spec with its per-run settings."""
    if agent in SB3_AGENTS:
        spec = SB3_AGENTS[agent]
        extra = (("buffer_size", config.episodes * config.max_steps),) if spec.name == "DQN" else ()
        return dataclasses.replace(spec, settings=spec.settings + extra)
    from .catalog import experiment

    return experiment(EXPERIMENT).agent_config(config.agent_spec, agent)


def plan(config: BaselinesConfig) -> list[Job]:
    """Every job, the SB3 agents' (the longest) first."""
    from .jobs import Job

    settings = {agent: agent_settings(config, agent) for agent in config.agents}
    jobs = [Job(config.setting, agent, user, config.episodes, config.seed, population, config.variant,
                settings[agent], max_steps=config.max_steps)
            for population in config.populations for agent in config.agents for user in range(config.users)]
    return sorted(jobs, key=lambda j: (j.agent not in SB3_AGENTS, AGENTS.index(j.agent), j.user))


def run_job(job: Job) -> JobResult:
    """One session (in whichever process the executor chose)."""
    if job.agent in SB3_AGENTS:
        return sb3_job(job)
    from .catalog import experiment

    return experiment(EXPERIMENT).run_job(job)


def baseline_env(job: Job, **options):
    """``facevalue/FaceValuing-v0`` with the job's user (the pilot's) and
    task, and the seed of its first reset (the pilot's task seed);
    ``options``: more of the env's keyword arguments (``object_encoding``)."""
    import gymnasium as gym

    import facevalue.engine.envs  # noqa: F401  (registers the ids)

    env = gym.make("facevalue/FaceValuing-v0", population=job.population, user=job.user, user_seed=job.seed,
                   grips=job.setting.grips, objects=job.setting.objects, max_steps=job.max_steps,
                   max_episode_steps=job.max_steps, **options)
    return env, job.env_seed()


def episode_counts(info: dict, truncated: bool) -> dict:
    """An ended episode's counts, from the env's ``info`` at its last step:
    the pilot's own counters (``Session``'s), as ``JobResult`` lists them."""
    return {"steps": int(info["steps"]), "presses": int(info["presses"]), "wrong_trips": int(info["wrong_trips"]),
            "turned_back_before_press": int(info["turned_back_before_press"]), "truncated": bool(truncated)}


def job_result(episodes: list[dict], start: float) -> JobResult:
    """``episode_counts`` of a session's episodes as the pilot's ``JobResult``."""
    from .jobs import JobResult

    return JobResult(steps=[e["steps"] for e in episodes], presses=[e["presses"] for e in episodes],
                     turned_back_before_press=[e["turned_back_before_press"] for e in episodes],
                     wrong_trips=[e["wrong_trips"] for e in episodes], truncated=[e["truncated"] for e in episodes],
                     cpu_seconds=time.process_time() - start)


def sb3_job(job: Job) -> JobResult:
    """A fresh SB3 agent with the job's user, learning online until the user
    has sat through ``job.episodes`` episodes (module docstring)."""
    import importlib

    import torch
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.logger import Logger
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    start = time.process_time()
    torch.set_num_threads(1)  # one process a session: the cores are the executor's
    spec: Sb3Agent = job.config
    model_class = getattr(importlib.import_module(spec.module), spec.name)

    class Episodes(BaseCallback):
        """Each ended episode's counts; stops the learning after the session's episodes."""

        def __init__(self) -> None:
            super().__init__()
            self.done: list[dict] = []

        def _on_step(self) -> bool:
            for info, end in zip(self.locals["infos"], self.locals["dones"]):
                if end:
                    self.done.append(episode_counts(info, info.get("TimeLimit.truncated", False)))
            return len(self.done) < job.episodes

    env, task_seed = baseline_env(job)
    # the landmarks are pixels: scaled by a running mean and std, as any unscaled observation would be
    venv = VecNormalize(DummyVecEnv([lambda: env]), norm_obs=True, norm_obs_keys=["landmarks"], norm_reward=False)
    agent_seed = int(job.agent_seed().generate_state(1)[0])
    model = model_class("MultiInputPolicy", venv, seed=agent_seed, device="cpu", verbose=0, **dict(spec.settings))
    model.set_logger(Logger(None, []))  # SB3's default makes a folder in the temp dir on every learn()
    venv.seed(task_seed)  # after the model's own seeding, which reseeds the env: the first reset is the pilot's task
    callback = Episodes()
    try:
        # the most steps a session can have: the callback stops it once the episodes are done;
        # schedules that follow the progress (DQN's exploration) are fractions of this budget
        model.learn(total_timesteps=job.episodes * job.max_steps, callback=callback)
    finally:
        venv.close()
    if len(callback.done) < job.episodes:
        raise RuntimeError(f"{job.agent} with user {job.user}: {len(callback.done)} of {job.episodes} episodes "
                           f"in {job.episodes * job.max_steps} steps")
    return job_result(callback.done[:job.episodes], start)


# --- results ------------------------------------------------------------------


@dataclass(frozen=True)
class Board:
    """One population's leaderboard: each agent's summary (per user, paired
    across agents) and its paired tests against face-sarsa."""

    population: str
    agents: dict[str, AgentSummary]
    #: agent → its t-tests against ``REFERENCE`` (``total_steps``, ``presses``); not the reference's own.
    vs_reference: dict[str, dict[str, TTest]]

    def ranked(self) -> list[str]:
        """The agents by mean total steps, fewest first."""
        return sorted(self.agents, key=lambda a: (self.agents[a].summary.total_steps.mean, AGENTS.index(a)))


@dataclass(frozen=True)
class BaselinesResults:
    format: str
    version: str
    seed: int
    #: As asked for: a population, several separated by commas, or ``all``.
    population: str
    populations: tuple[str, ...]
    users: int
    episodes: int
    grips: int
    max_steps: int
    #: The tabular agents' variant.
    variant: str
    #: The agents that ran, in order.
    agents: tuple[str, ...]
    #: Agents asked for and not run (the extra is not installed).
    skipped: tuple[str, ...]
    #: Each agent's settings, as JSON (the SB3 agents': their class and the keyword arguments beside SB3's defaults).
    agent_settings: dict[str, dict]
    #: Versions of the SB3 packages that ran (empty without them).
    packages: dict[str, str]
    workers: int | None
    elapsed_seconds: float
    cpu_seconds: float
    boards: tuple[Board, ...]
    reference: str = REFERENCE
    calibration: tuple[str, ...] = (ORACLE,)
    perfect_steps_per_episode: float = field(default=11.0)

    def to_json(self) -> dict:
        return json_ready(self)


def summarise(config: BaselinesConfig, results: dict, skipped: tuple[str, ...], elapsed: float,
              workers: int | None) -> BaselinesResults:
    """``results[(population, agent, user)]``: each session's ``JobResult``."""
    from importlib import metadata

    from .results import summarise_agent
    from .statistics import paired_t_test

    perfect = config.setting.task_config(config.max_steps).perfect_steps
    boards = []
    for population in config.populations:
        agents = {a: summarise_agent([results[(population, a, u)] for u in range(config.users)], perfect)
                  for a in config.agents}
        reference = agents[REFERENCE]
        tests = {a: {m: paired_t_test(getattr(s, m), getattr(reference, m), m, (a, REFERENCE))
                     for m in ("total_steps", "presses")} for a, s in agents.items() if a != REFERENCE}
        boards.append(Board(population, agents, tests))
    packages = {}
    if config.sb3_agents:
        for name in ("stable-baselines3", "sb3-contrib", "torch"):
            try:
                packages[name] = metadata.version(name)
            except metadata.PackageNotFoundError:
                pass
    settings = {}
    for agent in config.agents:
        value = agent_settings(config, agent)
        settings[agent] = ({"class": f"{value.module}.{value.name}", "masked": value.masked,
                            "policy": "MultiInputPolicy", **dict(value.settings)}
                           if agent in SB3_AGENTS else json_ready(dataclasses.asdict(value)))
    return BaselinesResults(
        format=FORMAT, version=__version__, seed=config.seed, population=config.population,
        populations=config.populations, users=config.users, episodes=config.episodes, grips=config.grips,
        max_steps=config.max_steps, variant=config.variant, agents=config.agents, skipped=skipped,
        agent_settings=settings, packages=packages, workers=workers, elapsed_seconds=round(elapsed, 3),
        cpu_seconds=round(sum(r.cpu_seconds for r in results.values()), 3), boards=tuple(boards),
        perfect_steps_per_episode=float(perfect))


def run_baselines(config: BaselinesConfig, executor: Executor | None = None,
                  progress: Callable[[int, int], None] | None = None,
                  skipped: tuple[str, ...] = ()) -> BaselinesResults:
    """Runs every agent with every user; ``progress(done, total)`` after each
    session. ``skipped``: agents asked for and left out, said in the results."""
    from .executors import SerialExecutor

    executor = executor or SerialExecutor()
    for population in config.populations:
        make_user(population, 0, config.seed)  # a bad population here, not in a worker
    jobs = plan(config)
    started = time.perf_counter()
    results = {}
    if progress:
        progress(0, len(jobs))
    for done, (i, result) in enumerate(executor.imap(run_job, jobs), start=1):
        job = jobs[i]
        results[(job.population, job.agent, job.user)] = result
        if progress:
            progress(done, len(jobs))
    workers = getattr(executor, "workers", None)
    return summarise(config, results, skipped, time.perf_counter() - started,
                     None if workers is None else min(workers, len(jobs)))


# --- the tables, as text --------------------------------------------------------


def _p(p: float) -> str:
    import math

    return "" if math.isnan(p) else f"{p:.2g}"


def table_rows(results: BaselinesResults, board: Board) -> list[dict[str, str]]:
    """One population's table, an agent a row, fewest steps first: what the
    terminal, the Markdown file and the docs show."""
    rows = []
    n = results.users * results.episodes
    for agent in board.ranked():
        s = board.agents[agent].summary
        tests = board.vs_reference.get(agent)

        def versus(measure: str) -> str:
            if tests is None:
                return ""
            t = tests[measure]
            return f"{t.mean_difference:+.0f} (p = {_p(t.p_value)})" if _p(t.p_value) else f"{t.mean_difference:+.0f}"

        label = agent + (" (calibration)" if agent in results.calibration else "")
        rows.append({
            "agent": label,
            "steps": f"{s.total_steps.mean:.0f} ± {s.total_steps.std:.0f}" if results.users > 1
            else f"{s.total_steps.mean:.0f}",
            "presses": f"{s.presses.mean:.0f} ± {s.presses.std:.0f}" if results.users > 1 else f"{s.presses.mean:.0f}",
            "last 5 steps/ep": f"{s.last_five_steps_per_episode.mean:.0f}",
            "truncated episodes": f"{s.truncated_episodes} of {n}",
            f"steps vs {REFERENCE}": versus("total_steps"),
            f"presses vs {REFERENCE}": versus("presses"),
        })
    return rows


def markdown_table(results: BaselinesResults, board: Board) -> str:
    rows = table_rows(results, board)
    header = list(rows[0])
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row[h] for h in header) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def caption(results: BaselinesResults, board: Board) -> str:
    """What the table is of, in one line."""
    return (f"{board.population} population, {results.users} users × {results.episodes} episodes, {results.grips} "
            f"grips, a new object every episode, seed {results.seed}, variant {results.variant}; steps and presses: "
            f"mean ± sd over users of each user's total; vs {REFERENCE}: the mean paired difference and the paired "
            f"two-tailed t-test's p over the users")


# --- the outputs (--out DIR) -------------------------------------------------------


def output_names(results: BaselinesResults) -> list[str]:
    """``baselines.json``, ``baselines.png`` (the learning curves) and, per
    population, ``baselines-POPULATION.md`` (the table) and ``.csv`` (a row
    per agent, user and episode: the pilot's CSV columns and schema,
    docs/schemas/facevalue-pilot-csv-1.tableschema.json)."""
    return ["baselines.json", "baselines.png"] + [f"baselines-{b.population}.{kind}" for b in results.boards
                                                  for kind in ("md", "csv")]


def write_outputs(results: BaselinesResults, out, figures: bool = True) -> list:
    """Writes ``output_names``' files into ``out``; returns their paths."""
    import csv
    import json
    from pathlib import Path

    import numpy as np

    from .outputs import CSV_FIELDS

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    path = out / "baselines.json"
    path.write_text(json.dumps(results.to_json(), indent=1) + "\n", encoding="utf-8")
    written.append(path)
    setting = Setting(EXPERIMENT, results.grips, None)
    for board in results.boards:
        path = out / f"baselines-{board.population}.md"
        path.write_text(f"{caption(results, board)}.\n\n{markdown_table(results, board)}", encoding="utf-8")
        written.append(path)
        path = out / f"baselines-{board.population}.csv"
        with path.open("w", newline="", encoding="utf-8") as f:
            writer = csv.DictWriter(f, fieldnames=CSV_FIELDS)
            writer.writeheader()
            for agent, data in board.agents.items():
                for user, steps in enumerate(data.steps_per_episode):
                    cumulative = np.cumsum(steps)
                    for episode, n in enumerate(steps):
                        writer.writerow({
                            "experiment": "baselines", "population": board.population, "setting": setting.name,
                            "grips": results.grips, "objects": "", "agent": agent, "user": user, "episode": episode,
                            "steps": n, "cumulative_steps": int(cumulative[episode]),
                            "presses": data.presses_per_episode[user][episode],
                            "turned_back_before_press": data.turned_back_per_episode[user][episode],
                            "wrong_trips": data.wrong_trips_per_episode[user][episode],
                            "truncated": "true" if data.truncated_per_episode[user][episode] else "false"})
        written.append(path)
    if figures:
        written.append(write_figure(results, out / "baselines.png"))
    return written


def write_figure(results: BaselinesResults, path):
    """The learning curves: each agent's steps per episode, mean over the
    users (log scale), one panel per population, with the perfect agent's 11."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt
    import numpy as np
    from matplotlib.ticker import MaxNLocator

    boards = results.boards
    cols = min(3, len(boards))
    rows = -(-len(boards) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.6 * cols + 1.6, 3.6 * rows + 0.4), dpi=110, squeeze=False)
    episodes = np.arange(1, results.episodes + 1)
    for k, board in enumerate(boards):
        ax = axes[k // cols][k % cols]
        for agent in board.ranked():
            steps = np.array(board.agents[agent].steps_per_episode, dtype=float).mean(axis=0)
            style = {"linestyle": ":", "linewidth": 1.2} if agent in results.calibration else {"linewidth": 1.8}
            ax.plot(episodes, steps, marker="o", markersize=3, label=agent, **style)
        ax.axhline(results.perfect_steps_per_episode, color="black", linewidth=1, linestyle="--", label="perfect")
        ax.set_yscale("log")
        ax.set_title(f"{board.population}: {results.users} users, {results.grips} grips", fontsize=9)
        ax.set_xlabel("episode")
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax.set_ylabel("steps in the episode (mean over users)")
        ax.grid(alpha=0.3, which="both")
    for k in range(len(boards), rows * cols):
        axes[k // cols][k % cols].axis("off")
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="center right", fontsize=7)  # beside the panels, never over a curve
    fig.suptitle(f"facevalue baselines: a new object every episode, seed {results.seed}, at most "
                 f"{results.max_steps} steps an episode", fontsize=9)
    fig.tight_layout(rect=(0, 0, 1 - 1.5 / fig.get_figwidth(), 1))
    fig.savefig(path)
    plt.close(fig)
    return path
