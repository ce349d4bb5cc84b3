"""facevalue baselines (engine.experiments.baselines): the leaderboard's
agents on the pilot's users and tasks, counted as the pilot counts them,
and paired with face-sarsa. The SB3 agents' tests skip without the
[baselines] extra; the rest is tiny and runs in make test."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
from scipy import stats

from facevalue.engine.errors import ConfigError
from facevalue.engine.experiments.baselines import (AGENTS, REFERENCE, SB3_AGENTS, TABULAR, BaselinesConfig,
                                                    baseline_env, episode_counts, job_result, markdown_table,
                                                    output_names, parse_agents, plan, run_baselines, run_job,
                                                    without_extra, write_outputs)
from facevalue.engine.experiments.executors import SerialExecutor
from facevalue.engine.experiments.jobs import session_job
from facevalue.engine.experiments.pilot import PilotConfig, run_pilot
from facevalue.engine.learning.agents import make_agent
from tests.engine.env_client import episode_ends_through_the_env

from .test_pilot_csv import SCHEMA, cell_problem

TINY = dict(users=3, episodes=2, grips=2, max_steps=40)


@pytest.fixture(scope="module")
def tabular():
    return run_baselines(BaselinesConfig(agents=TABULAR, population="default,quick", **TINY), SerialExecutor())


def test_the_tabular_agents_have_the_pilots_sessions_exactly(tabular):
    """The same users, task seeds and agent seeds as `facevalue pilot infinite`:
    every agent's every episode is the pilot's."""
    pilot = run_pilot(PilotConfig("infinite", population="default,quick", users=3, episodes=2, grips=(2,),
                                  max_steps=40), SerialExecutor())
    for board in tabular.boards:
        (setting,) = [s for s in pilot.settings if s.population == board.population]
        assert set(board.agents) == set(setting.agents) == set(TABULAR)
        for agent, summary in board.agents.items():
            assert summary == setting.agents[agent], (board.population, agent)


def test_every_row_is_paired_with_face_sarsa_by_scipys_t_test(tabular):
    for board in tabular.boards:
        reference = board.agents[REFERENCE]
        assert set(board.vs_reference) == set(TABULAR) - {REFERENCE}
        for agent, tests in board.vs_reference.items():
            for measure in ("total_steps", "presses"):
                a, b = getattr(board.agents[agent], measure), getattr(reference, measure)
                t = tests[measure]
                assert (t.a, t.b, t.n) == (agent, REFERENCE, 3)
                assert t.mean_difference == pytest.approx(np.mean(np.subtract(a, b)))
                if t.note is None:
                    assert t.p_value == pytest.approx(stats.ttest_rel(a, b).pvalue)
        ranked = board.ranked()
        means = [board.agents[a].summary.total_steps.mean for a in ranked]
        assert means == sorted(means)
        table = markdown_table(tabular, board).splitlines()
        assert table[0].startswith("| agent | steps | presses |") and len(table) == 2 + len(TABULAR)
        assert [row.split(" | ")[0].strip("| ").split()[0] for row in table[2:]] == ranked


def test_an_env_client_counted_as_the_sb3_agents_are_has_the_pilots_episodes():
    """The env the SB3 agents learn on (baseline_env: the job's user, its
    first reset the pilot's task seed), counted at each episode's end by
    episode_counts as their callback does: driven by the project's own
    agent with the same seed, it gives session_job's episodes, truncations
    (a 30-step limit) included."""
    config = BaselinesConfig(agents=("face-sarsa",), users=2, episodes=5, grips=2, max_steps=30)
    for job in plan(config):
        expected = session_job(job)
        assert any(expected.truncated) and not all(expected.truncated)  # both kinds of episode end
        agent = make_agent(job.agent, job.setting.task_config(job.max_steps), np.random.default_rng(job.agent_seed()),
                           job.config)
        # object_encoding="index": the task's own [object, grip, position, locked], what the agents read
        env, seed = baseline_env(job, object_encoding="index")
        done = [episode_counts(info, truncated)
                for info, truncated in episode_ends_through_the_env(agent, env, job.episodes, seed)]
        got = job_result(done, 0.0)
        for name in ("steps", "presses", "wrong_trips", "turned_back_before_press", "truncated"):
            assert getattr(got, name) == getattr(expected, name), (job.user, name)


def test_the_outputs_one_table_and_csv_a_population_and_the_learning_curves(tabular, tmp_path):
    written = write_outputs(tabular, tmp_path)
    assert sorted(p.name for p in written) == sorted(output_names(tabular))
    assert (tmp_path / "baselines.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    data = json.loads((tmp_path / "baselines.json").read_text())
    assert data["format"] == "facevalue-baselines/1" and data["populations"] == ["default", "quick"]
    assert [b["population"] for b in data["boards"]] == ["default", "quick"]
    fields = {f["name"]: f for f in SCHEMA["fields"]}
    for board in tabular.boards:
        text = (tmp_path / f"baselines-{board.population}.md").read_text()
        assert markdown_table(tabular, board) in text and f"{board.population} population" in text
        with open(tmp_path / f"baselines-{board.population}.csv", newline="") as f:
            reader = csv.DictReader(f)
            rows = list(reader)
        assert reader.fieldnames == list(fields)  # the pilot's CSV, its published schema
        assert len(rows) == len(TABULAR) * 3 * 2
        assert not [(r, name) for r in rows for name, cell in r.items() if cell_problem(fields[name], cell)]
        for r in rows:
            summary = board.agents[r["agent"]]
            assert int(r["steps"]) == summary.steps_per_episode[int(r["user"])][int(r["episode"])]
            assert (r["truncated"] == "true") == summary.truncated_per_episode[int(r["user"])][int(r["episode"])]


@pytest.mark.parametrize(("kwargs", "message"), [
    (dict(agents=("face-sarsa", "sac")), "agents sac: unknown agent; expected face-sarsa, task-sarsa, oracle"),
    (dict(population="default,nobody"), "population: unknown population 'nobody': expected one of default"),
    (dict(population="quick,quick"), "population quick,quick: names a population twice"),
    (dict(variant="best"), "variant: unknown variant 'best'"),
    (dict(users=0), "users must be at least 1, got 0"),
    (dict(grips=0), "grips: grips must be at least 1, got 0"),
])
def test_bad_settings_are_refused_naming_the_value(kwargs, message):
    with pytest.raises(ConfigError) as error:
        BaselinesConfig(**kwargs)
    assert str(error.value).startswith(message)


def test_agents_are_named_checked_and_face_sarsa_always_runs():
    assert parse_agents("all") == AGENTS
    assert parse_agents("ppo,task-sarsa") == ("task-sarsa", "ppo")  # the leaderboard's order
    for text, message in (("ppo,td3", "agents td3: unknown agent"), ("ppo,ppo", "agents ppo,ppo: names an agent twice")):
        with pytest.raises(ConfigError, match=message):
            parse_agents(text)
    assert BaselinesConfig(agents=("task-sarsa",)).agents == ("face-sarsa", "task-sarsa")


def test_without_the_extra_the_sb3_agents_are_left_out_and_named(monkeypatch):
    import facevalue.engine.experiments.baselines as baselines

    monkeypatch.setattr(baselines, "extra_installed", lambda: False)
    config, skipped = without_extra(BaselinesConfig())
    assert skipped == tuple(SB3_AGENTS) and config.agents == TABULAR
    assert without_extra(BaselinesConfig(agents=TABULAR)) == (BaselinesConfig(agents=TABULAR), ())


# --- with the [baselines] extra --------------------------------------------------


def test_each_sb3_agent_learns_online_for_the_users_episodes_deterministically():
    pytest.importorskip("stable_baselines3")
    pytest.importorskip("sb3_contrib")
    config = BaselinesConfig(users=2, episodes=3, grips=2, max_steps=30)
    results = run_baselines(config, SerialExecutor())
    (board,) = results.boards
    assert set(board.agents) == set(AGENTS) and results.skipped == ()
    assert set(results.packages) == {"stable-baselines3", "sb3-contrib", "torch"}
    for agent in SB3_AGENTS:
        summary = board.agents[agent]
        assert [len(s) for s in summary.steps_per_episode] == [3, 3]
        for steps, truncated in zip(summary.steps_per_episode, summary.truncated_per_episode):
            assert all(1 <= n <= 30 for n in steps)
            assert list(truncated) == [n == 30 for n in steps]  # cut off at the limit, and only there
        assert results.agent_settings[agent]["class"].endswith(SB3_AGENTS[agent].name)
        assert set(board.vs_reference[agent]) == {"total_steps", "presses"}
    assert results.agent_settings["dqn"]["buffer_size"] == 3 * 30
    # seeded: a job again gives the same episodes
    job = next(j for j in plan(config) if j.agent == "maskable-ppo" and j.user == 1)
    again = run_job(job)
    assert again.steps == list(board.agents["maskable-ppo"].steps_per_episode[1])
    assert again.presses == list(board.agents["maskable-ppo"].presses_per_episode[1])
