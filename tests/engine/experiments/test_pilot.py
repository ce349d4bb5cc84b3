"""The pilot runner: statistics, the results schema, pairing and determinism
across executors, outputs, and records written from worker processes."""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import os
import stat
from dataclasses import asdict

import numpy as np
import pytest
from scipy import stats

from facevalue.engine.experiments.catalog import EXPERIMENTS, Setting
from facevalue.engine.experiments.executors import PoolExecutor, SerialExecutor, make_executor
from facevalue.engine.experiments.jobs import Job, JobResult
from facevalue.engine.experiments.outputs import write_outputs
from facevalue.engine.experiments.pilot import PilotConfig, plan, run_pilot
from facevalue.engine.experiments.results import summarise_agent
from facevalue.engine.experiments.json_form import json_ready
from facevalue.engine.experiments.statistics import MeanStd, mean_std, paired_t_test
from facevalue.engine.run.record import read_session
from tests.engine.face_fixtures import bundle  # noqa: F401 - fixture

# --- statistics ---------------------------------------------------------------


def test_paired_t_test_matches_a_hand_computation_and_scipy():
    a = [10, 12, 9, 14]
    b = [11, 15, 12, 13]
    # by hand: differences -1, -3, -3, 1; mean -1.5; sample sd sqrt(11/3); n = 4
    t = -1.5 / (math.sqrt(11 / 3) / 2)
    p = 2 * stats.t.sf(abs(t), df=3)
    result = paired_t_test(a, b, names=("face-sarsa", "task-sarsa"))
    assert result.statistic == pytest.approx(t) and result.statistic == pytest.approx(-1.5667, abs=1e-4)
    assert result.p_value == pytest.approx(p)
    reference = stats.ttest_rel(a, b)
    assert result.statistic == pytest.approx(reference.statistic) and result.p_value == pytest.approx(reference.pvalue)
    assert result.mean_difference == -1.5 and result.n == 4 and result.note is None
    assert (result.a, result.b) == ("face-sarsa", "task-sarsa")
    assert all(type(x) is float for x in (result.statistic, result.p_value, result.mean_difference))
    # a - b: swapping the groups flips the sign, not the p-value
    swapped = paired_t_test(b, a)
    assert swapped.statistic == pytest.approx(-t) and swapped.p_value == pytest.approx(p)


def test_undefined_t_tests_are_nan_and_null_in_json():
    assert math.isnan(paired_t_test([5], [3]).p_value)  # one pair
    same = paired_t_test([100, 200, 300], [90, 190, 290])  # every difference the same: zero variance
    assert math.isnan(same.statistic) and math.isnan(same.p_value) and same.mean_difference == 10
    assert "undefined" in same.note
    both_cut_off = paired_t_test([7500, 7500], [7500, 7500])
    assert math.isnan(both_cut_off.p_value) and both_cut_off.mean_difference == 0
    assert json_ready(same) == {"measure": "total_steps", "a": "a", "b": "b", "n": 3, "mean_difference": 10.0,
                                "statistic": None, "p_value": None, "note": same.note}
    assert list(json_ready(paired_t_test([1, 2], [2, 4]))) == ["measure", "a", "b", "n", "mean_difference",
                                                              "statistic", "p_value"]  # no note: none
    json.dumps(json_ready(same), allow_nan=False)
    assert math.isnan(paired_t_test([], []).mean_difference)
    with pytest.raises(ValueError, match="as many values"):
        paired_t_test([1, 2, 3], [1, 2])


def test_statistics_are_frozen_and_equal_nan_to_nan():
    one = paired_t_test([5], [3])
    assert one == paired_t_test([5], [3]) and hash(one) == hash(paired_t_test([5], [3]))
    assert one != paired_t_test([5], [4])
    assert mean_std([7]) == MeanStd(7.0, float("nan"))  # another NaN object: still the same result
    with pytest.raises(AttributeError):
        one.p_value = 0.5


def test_mean_std_is_the_sample_std():
    assert mean_std([1, 2, 3, 4]) == MeanStd(2.5, pytest.approx(np.std([1, 2, 3, 4], ddof=1)))
    seven = mean_std([7])
    assert seven.mean == 7.0 and math.isnan(seven.std)
    assert json_ready(seven) == {"mean": 7.0, "std": None}
    assert json_ready(mean_std([])) == {"mean": None, "std": None}


def test_summarise_agent_per_user_lists_and_last_five():
    runs = [
        JobResult(steps=[30, 20, 11, 11, 11, 11, 12], presses=[3, 1, 0, 0, 0, 0, 1],
                  turned_back_before_press=[1, 0, 0, 0, 0, 0, 0], wrong_trips=[2, 1, 0, 0, 0, 0, 0],
                  truncated=[False] * 7),
        JobResult(steps=[500, 40, 22, 11, 11, 11, 11], presses=[9, 2, 1, 0, 0, 0, 0],
                  turned_back_before_press=[0, 2, 1, 0, 0, 0, 0], wrong_trips=[4, 3, 1, 0, 0, 0, 0],
                  truncated=[True] + [False] * 6),
    ]
    s = summarise_agent(runs, 11)
    assert s.total_steps == (106, 606) and s.presses == (5, 12)
    assert s.steps_per_episode[1] == (500, 40, 22, 11, 11, 11, 11)
    assert s.turned_back_before_press == (1, 3) and s.wrong_trips == (3, 8) and s.truncated == (0, 1)
    assert s.last_five_steps_per_episode == (pytest.approx(56 / 5), pytest.approx(66 / 5))
    assert s.first_five_steps == (83, 584)
    assert s.summary.truncated_episodes == 1
    assert s.summary.last_five_over_perfect == pytest.approx((56 / 5 + 66 / 5) / 2 / 11)
    assert s.cumulative_steps.mean[:2] == (265.0, 295.0)
    assert s.summary.presses == MeanStd(8.5, pytest.approx(np.std([5, 12], ddof=1)))


# --- experiments, jobs and seeds -----------------------------------------------


def test_plan_covers_every_setting_agent_and_user():
    jobs = plan(PilotConfig("grid", users=3))
    assert len(jobs) == 9 * 3 * 3
    assert {(j.setting.objects, j.setting.grips) for j in jobs} == {(o, g) for o in (2, 4, 8) for g in (2, 4, 8)}
    assert {j.agent for j in jobs} == {"face-sarsa", "task-sarsa", "oracle"}
    assert {j.setting.objects for j in plan(PilotConfig("infinite", users=1))} == {None}
    assert {j.agent for j in plan(PilotConfig("actor-critic", users=1))} == {"face-ac", "task-ac", "oracle"}
    # each agent gets its own kind's settings of the variant
    from facevalue.engine.learning.variants import variant

    for job in plan(PilotConfig("infinite", users=1, grips=(2,))):
        assert job.config == variant("tuned", job.agent)
    assert EXPERIMENTS["transfer"].pair == ("transferred", "fresh")
    custom = plan(PilotConfig("grid", users=1, grips=(3,), objects=(5, 6)))
    assert {(j.setting.objects, j.setting.grips) for j in custom} == {(5, 3), (6, 3)}


def test_without_the_oracle_the_pair_runs_the_same_sessions():
    config = dict(users=2, episodes=2, grips=(2,))
    full = run_pilot(PilotConfig("infinite", **config))
    pair = run_pilot(PilotConfig("infinite", calibrate=False, **config))
    assert len(plan(PilotConfig("infinite", calibrate=False, **config))) == 2 * 2
    assert pair.calibration == () and set(pair.settings[0].agents) == {"face-sarsa", "task-sarsa"}
    for agent in ("face-sarsa", "task-sarsa"):
        assert pair.settings[0].agents[agent] == full.settings[0].agents[agent]
    assert pair.settings[0].t_test == full.settings[0].t_test


def test_a_user_meets_the_same_task_with_every_agent():
    setting = Setting("infinite", 4, None)
    seeds = {(agent, user): (Job(setting, agent, user, 15, 0, "default", "tuned", None).env_seed(),
                             Job(setting, agent, user, 15, 0, "default", "tuned", None).agent_seed().entropy)
             for agent in ("face-sarsa", "task-sarsa", "oracle") for user in range(3)}
    for user in range(3):
        assert len({seeds[(a, user)][0] for a in ("face-sarsa", "task-sarsa", "oracle")}) == 1
    assert len({seeds[("face-sarsa", u)][0] for u in range(3)}) == 3
    # agents draw from their own streams
    assert len({str(v[1]) for v in seeds.values()}) == 9


@pytest.mark.parametrize("bad, match", [
    (dict(experiment="nope"), "unknown experiment 'nope'"),
    (dict(users=0), "users must be at least 1"),
    (dict(variant="x"), "unknown variant 'x'"),
    (dict(population="x"), "unknown population 'x'"),
    (dict(experiment="infinite", objects=(2,)), "grid only"),
    (dict(grips=(0,)), "grips must be at least 1"),
])
def test_bad_configs_name_the_value(bad, match):
    options = {"experiment": "grid", **bad}
    with pytest.raises(ValueError, match=match):
        PilotConfig(**options)


@pytest.mark.parametrize("experiment", ["infinite", "transfer"])
def test_settings_an_agent_refuses_together_are_refused_before_any_job(experiment):
    """--set face.tiling=points with tuned's adapt_to_face ended in a worker's
    ValueError traceback: each agent is now built once in the parent, as its jobs build it."""
    from facevalue.engine.errors import ConfigError

    with pytest.raises(ConfigError) as refused:
        PilotConfig(experiment, changes=("face.tiling=points",))
    assert refused.value.field == "set"
    assert refused.value.naming("--set") == ("--set face.tiling=points: face-sarsa: adapt_to_face reads the face's "
                                             "expression coordinates: it needs face.tiling=pca, not points "
                                             "(with variant tuned)")
    together = ("face.tiling=points", "adapt_to_face=none", "wait_presses=0", "wait_finger=false")
    PilotConfig(experiment, changes=together)  # together, fine


def test_make_executor():
    assert isinstance(make_executor(1), SerialExecutor)
    assert make_executor(3).workers == 3
    with pytest.raises(ValueError, match="at least 1"):
        make_executor(0)


def test_transfer_pairs_transferred_and_fresh_in_both_tasks():
    r = run_pilot(PilotConfig("transfer", users=2, episodes=2, grips=(2,), max_steps=100))
    assert [(s.task, s.grips) for s in r.settings] == [("grip-selection", 2), ("clever-hans", None)]
    assert r.pair == ("transferred", "fresh") and r.calibration == ()
    hans = r.settings[1]
    assert set(hans.agents) == {"transferred", "fresh"} and hans.answers >= 1
    assert hans.perfect_steps_per_episode == (hans.answers + 1) / 2 + 1
    assert hans.t_test_first_five.a == "transferred"
    # both agents of a user meet the same questions: the task seed is shared
    jobs = plan(PilotConfig("transfer", users=2, grips=(2,)))
    for user in range(2):
        mine = [j for j in jobs if j.user == user]
        assert len({j.env_seed() for j in mine if j.setting.task == "clever-hans"}) == 1
        assert len({j.source_seed() for j in mine}) == 1


# --- a tiny run ---------------------------------------------------------------

TINY = dict(experiment="infinite", users=2, episodes=2, grips=(2,), seed=3)


@pytest.fixture(scope="module")
def tiny_serial():
    return run_pilot(PilotConfig(**TINY), SerialExecutor())


def test_results_schema(tiny_serial):
    r = tiny_serial
    for key in ("version", "seed", "population", "variant", "agent_configs", "elapsed_seconds", "settings", "users",
                "episodes", "pair", "calibration", "user_models"):
        assert key in r.to_json(), key
    assert r.variant == "tuned" and r.seed == 3 and r.population == "default"
    from facevalue.engine.learning.variants import variant

    assert set(r.agent_configs) == {"face-sarsa", "task-sarsa", "oracle"}
    for agent, config in r.agent_configs.items():
        assert config == json_ready(asdict(variant("tuned", agent)))
    (s,) = r.settings
    assert (s.experiment, s.grips, s.objects, s.episodes, s.users) == ("infinite", 2, None, 2, 2)
    assert s.perfect_total_steps == 22
    assert set(s.agents) == {"face-sarsa", "task-sarsa", "oracle"}
    assert (s.t_test.a, s.t_test.b) == ("face-sarsa", "task-sarsa")
    for data in s.agents.values():
        assert len(data.total_steps) == len(data.presses) == len(data.turned_back_before_press) == 2
        assert [len(e) for e in data.steps_per_episode] == [2, 2]
        assert data.total_steps == tuple(sum(e) for e in data.steps_per_episode)
        assert all(n >= 10 for e in data.steps_per_episode for n in e)  # ten steps to the object at least
    json.dumps(r.to_json(), allow_nan=False)


def test_serial_and_pool_give_identical_results(tiny_serial):
    pooled = run_pilot(PilotConfig(**TINY), PoolExecutor(2))
    assert pooled.settings == tiny_serial.settings
    assert pooled.workers == 2 and tiny_serial.workers == 1
    other_seed = run_pilot(PilotConfig(**{**TINY, "seed": 4}), SerialExecutor())
    assert other_seed.settings != tiny_serial.settings


def test_the_thesis_variant_runs():
    r = run_pilot(PilotConfig("actor-critic", users=2, episodes=1, grips=(2,), variant="thesis", max_steps=60))
    assert r.variant == "thesis" and r.agent_configs["face-ac"]["relative_grips"] is False
    agents = r.settings[0].agents
    assert set(agents) == {"face-ac", "task-ac", "oracle"}
    # the step limit shows up as truncated episodes, never as a longer episode
    for data in agents.values():
        for episodes, truncated in zip(data.steps_per_episode, data.truncated):
            assert all(n <= 60 for n in episodes)
            assert truncated == sum(n == 60 for n in episodes)


def test_outputs(tiny_serial, tmp_path):
    written = write_outputs(tiny_serial, tmp_path / "out")
    names = sorted(p.name for p in written)
    assert names == ["infinite-infinite-grips-2.csv", "infinite-infinite-grips-2.png", "infinite.png", "results.json"]
    assert json.loads((tmp_path / "out" / "results.json").read_text()) == tiny_serial.to_json()
    with open(tmp_path / "out" / "infinite-infinite-grips-2.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 3 * 2 * 2  # agents × users × episodes
    face = [r for r in rows if r["agent"] == "face-sarsa" and r["user"] == "1"]
    steps = tiny_serial.settings[0].agents["face-sarsa"].steps_per_episode[1]
    assert tuple(int(r["steps"]) for r in face) == steps and int(face[-1]["cumulative_steps"]) == sum(steps)
    assert all(r["objects"] == "" for r in rows)
    png = (tmp_path / "out" / "infinite.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000


def test_outputs_replace_an_earlier_run_whole(tiny_serial, tmp_path):
    earlier = dataclasses.replace(tiny_serial, settings=tiny_serial.settings + (
        dataclasses.replace(tiny_serial.settings[0], name="infinite-grips-4", grips=4),))
    write_outputs(earlier, tmp_path, figures=False)
    (tmp_path / "notes.txt").write_text("mine")
    assert (tmp_path / "infinite-infinite-grips-4.csv").exists()
    write_outputs(tiny_serial, tmp_path, figures=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["infinite-infinite-grips-2.csv", "notes.txt", "results.json"]


def test_records_from_worker_processes(tmp_path):
    folder = tmp_path / "sessions"
    r = run_pilot(PilotConfig(**{**TINY, "users": 1}, record_dir=str(folder)), PoolExecutor(2))
    files = sorted(folder.iterdir())
    assert len(files) == 3 and tuple(sorted(map(str, files))) == r.records
    assert stat.S_IMODE(folder.stat().st_mode) == 0o700
    data = r.settings[0].agents
    for path in files:
        assert stat.S_IMODE(os.stat(path).st_mode) == 0o600
        record = read_session(path)
        agent = record.header["agent"]
        assert record.header["app"] == "facevalue pilot" and record.header["user"]["name"] == "default-0"
        assert tuple(e["steps"] for e in record.episodes) == data[agent].steps_per_episode[0]
        assert len(record.steps) == data[agent].total_steps[0] and not record.problems
        assert sum(s["pressed"] for s in record.steps) == data[agent].presses[0]


# --- several populations --------------------------------------------------------------


def test_several_populations_each_reported_then_pooled():
    r = run_pilot(PilotConfig(**{**TINY, "population": "quick,faint"}), SerialExecutor())
    assert r.populations == ("quick", "faint") and r.population == "quick,faint" and r.several_populations
    assert [s.population for s in r.settings] == ["quick", "faint", "pooled"]
    quick, faint, pooled = r.settings
    assert pooled.users == quick.users + faint.users == 4
    for agent in pooled.agents:
        assert pooled.agents[agent].total_steps == quick.agents[agent].total_steps + faint.agents[agent].total_steps
    # the pooled test pairs the same users: face-sarsa's user i against task-sarsa's user i
    a, b = pooled.pair
    expected = stats.ttest_rel(pooled.agents[a].total_steps, pooled.agents[b].total_steps).pvalue
    assert pooled.t_test.p_value == pytest.approx(expected)
    # each population's users are its own, and the same as in a run of it alone
    alone = run_pilot(PilotConfig(**{**TINY, "population": "faint"}), SerialExecutor())
    assert alone.settings[0].agents == faint.agents
    assert {m.name for m in r.user_models} == {"quick-0", "quick-1", "faint-0", "faint-1"}


def test_all_populations_are_every_one_but_clean():
    from facevalue.engine.world.populations import POPULATIONS

    body = ("nodding", "averting", "covering")  # issue 25's: not in all, which the face-only agents were chosen on
    assert PilotConfig("infinite", population="all").populations == tuple(
        p for p in POPULATIONS if p != "clean" and p not in body)
    assert PilotConfig("infinite", population="body").populations == body
    with pytest.raises(ValueError, match="names a population twice"):
        PilotConfig("infinite", population="quick,quick")
    with pytest.raises(ValueError, match="unknown population 'nope'"):
        PilotConfig("infinite", population="quick,nope")


def test_outputs_of_several_populations_name_the_population(tmp_path):
    r = run_pilot(PilotConfig(**{**TINY, "population": "quick,slow"}), SerialExecutor())
    names = sorted(p.name for p in write_outputs(r, tmp_path, figures=False))
    assert names == ["infinite-quick-infinite-grips-2.csv", "infinite-slow-infinite-grips-2.csv", "results.json"]
    with open(tmp_path / "infinite-slow-infinite-grips-2.csv", newline="") as f:
        assert {row["population"] for row in csv.DictReader(f)} == {"slow"}


def test_a_short_tracker_pilot_reads_each_face_agents_user_through_mediapipe(tiny_serial, bundle):  # noqa: F811
    r = run_pilot(PilotConfig(**TINY, sensor="tracker"), SerialExecutor())
    assert r.sensor == "tracker" and tiny_serial.sensor == "landmarks"
    (s,), (direct,) = r.settings, tiny_serial.settings
    face = s.agents["face-sarsa"]
    assert face.frames_tracked == face.total_steps  # one frame a step
    assert all(0 <= n <= f for n, f in zip(face.no_face_frames, face.frames_tracked))
    assert direct.agents["face-sarsa"].frames_tracked is None
    # the agents that never read the face never render it: their sessions are the same either way
    for agent in ("task-sarsa", "oracle"):
        assert s.agents[agent].frames_tracked is None
        assert s.agents[agent] == direct.agents[agent]


def test_the_tracker_sensor_is_refused_by_name_and_for_transfer():
    with pytest.raises(ValueError, match="unknown sensor 'webcam': expected one of landmarks, tracker"):
        PilotConfig("infinite", sensor="webcam")
    with pytest.raises(ValueError, match="sensor tracker: transfer runs with the landmarks only"):
        PilotConfig("transfer", sensor="tracker")
