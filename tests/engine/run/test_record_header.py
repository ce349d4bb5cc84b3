"""A record's header has one shape whoever the user is, so that readers can
stack the tables of many records (polars' vertical ``pl.concat``)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from facevalue.engine.learning.agents import Percept
from facevalue.engine.learning.agents.base import StepValues
from facevalue.engine.run.builder import UserSpec, build_session
from facevalue.engine.world.populations import POPULATIONS
from facevalue.engine.world.task import TaskConfig

#: What the camera sees of the person.
FACE = np.full((68, 2), 300.0)


class Up:
    """Goes up the track: a few steps an episode, and no learning to wait for."""

    name = "up"
    last = StepValues(value=0.0, td_error=0.0)

    def perceive(self, obs, landmarks, reward=0.0, info=None):
        return Percept([0], face_present=landmarks is not None)

    def start(self, x, mask):
        return 4 if mask[4] else 5

    def step(self, reward, x, mask):
        return 4 if mask[4] else 5

    def end(self, reward):
        pass

    def truncate(self, reward, x, mask):
        pass


def record(folder: Path, user: UserSpec) -> Path:
    built = build_session(TaskConfig(grips=4, objects=None, max_steps=4), Up(), user, episodes=1, seed=0,
                          record_dir=folder, header={"agent": "task-sarsa", "blind": False, "episodes": 1},
                          preference=None if user.simulated else (lambda obj: 1))
    while not built.session.finished:  # a person's face from the camera; a simulated user's its own
        built.session.tick(face=None if user.simulated else FACE)
    built.close()
    return built.record_path


def test_records_of_a_person_and_of_every_population_stack_in_polars(tmp_path):
    import polars as pl  # here, not at the top: only the worker that runs this test pays for the import

    users = [UserSpec()] + [UserSpec(population, index, 0) for population in POPULATIONS for index in (0, 1)]
    paths = [record(tmp_path, user) for user in users]
    headers = [json.loads(path.read_text(encoding="utf-8").splitlines()[0])["user"] for path in paths]
    cues = {tuple(h["config"]["pleased"].values()) for h in headers if h["config"]}
    assert len(cues) > 1  # users who show different cues: the weights differ, not the keys
    assert len({json.dumps(shape(h)) for h in headers if h["config"]}) == 1
    assert headers[0] == {"kind": "person", "name": None, "population": None, "index": None, "config": None}
    person, *simulated = [pl.read_ndjson(path, infer_schema_length=None) for path in paths]
    stacked = pl.concat(simulated)  # how="vertical": the same columns, and the same struct in each
    assert stacked.filter(pl.col("type") == "header")["user"].struct.field("population").to_list() == \
        [u.population for u in users[1:]]
    # a person's nulls are polars' Null type, which only the relaxed concat casts
    everyone = pl.concat([person, *simulated], how="vertical_relaxed")
    assert everyone.filter(pl.col("type") == "header")["user"].struct.field("kind").to_list() == \
        ["person"] + ["simulated"] * len(simulated)

def shape(value):
    """The keys and JSON types of ``value``, all the way down."""
    if isinstance(value, dict):
        return {k: shape(v) for k, v in value.items()}
    if isinstance(value, list):
        return [shape(v) for v in value]
    return type(value).__name__
