"""The session format as published: its JSON Schema, and the pandas and
polars calls of sessions/README.md, on real records."""

from __future__ import annotations

import json
import re
from pathlib import Path

import jsonschema
import numpy as np
import pytest

from facevalue.engine.learning.agents import Percept
from facevalue.engine.learning.agents.base import StepValues
from facevalue.engine.run.builder import UserSpec, build_session
from facevalue.engine.run.record import FIELD_TYPES
from facevalue.engine.world.task import TaskConfig

ROOT = Path(__file__).resolve().parents[3]
SCHEMA = json.loads((ROOT / "docs/schemas/facevalue-session-1.schema.json").read_text(encoding="utf-8"))
VALIDATOR = jsonschema.Draft202012Validator(SCHEMA)
#: The JSON Schema type of each of FIELD_TYPES' descriptions.
JSON_TYPE = {"a string": "string", "an object": "object", "an integer": "integer", "an integer or null": ["integer", "null"],
             "a number": "number", "a finite number": "number", "true or false": "boolean", "a list of counts": "array"}


class StaysAtTheStation:
    """Re-selects grip 1 for ever: every episode runs to the step limit, so
    the first episode line comes after more than 100 lines."""

    name = "stays"
    last = StepValues(value=0.5, td_error=-0.25)

    def perceive(self, obs, landmarks, reward=0.0, info=None):
        return Percept(np.array([0]), face_present=landmarks is not None)

    def start(self, x, mask):
        return 0

    def step(self, reward, x, mask):
        return 0

    def end(self, reward):
        pass

    def truncate(self, reward, x, mask):
        pass


def record(folder: Path, user: UserSpec, **end) -> Path:
    task = TaskConfig(grips=2, objects=None, max_steps=120)
    built = build_session(task, StaysAtTheStation(), user, episodes=2, seed=0, record_dir=folder,
                          header={"agent": "task-sarsa", "blind": False, "app": "facevalue pilot", "seed": 0,
                                  "episodes": 2}, preference=None if user.simulated else (lambda obj: 1))
    built.session.run()
    built.close(**end)
    return built.record_path


@pytest.fixture(scope="module")
def simulated(tmp_path_factory) -> Path:
    return record(tmp_path_factory.mktemp("records"), UserSpec("default", 0, 0))


def lines(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text(encoding="utf-8").splitlines()]


def test_every_line_of_a_simulated_and_a_persons_record_is_valid(simulated, tmp_path):
    person = record(tmp_path, UserSpec(), agent="task-sarsa", steps=240, episodes=2)
    for path in (simulated, person):
        for number, line in enumerate(lines(path), start=1):
            errors = [e.message for e in VALIDATOR.iter_errors(line)]
            assert not errors, f"{path.name}:{number}: {errors}"
    assert lines(person)[-1]["type"] == "end"


@pytest.mark.parametrize("change", [{"type": "step", "episode": "x"}, {"type": "step", "reward": None},
                                    {"type": "step", "pressed": 1}, {"type": "episode", "presses": -1},
                                    {"type": "lap"}])
def test_a_line_of_the_wrong_type_is_invalid(simulated, change):
    line = next(x for x in lines(simulated) if x["type"] == change["type"]) if change["type"] != "lap" else {}
    assert not VALIDATOR.is_valid({**line, **change})


def test_the_schema_says_what_the_reader_checks():
    for kind, fields in FIELD_TYPES.items():
        definition = SCHEMA["$defs"][kind]["properties"]
        for name, expected in fields.items():
            prop = definition
            *parents, last = name.split(".")
            for parent in parents:
                prop = prop[parent]["properties"]
            prop = prop[last]
            prop = SCHEMA["$defs"][prop["$ref"].split("/")[-1]] if "$ref" in prop else prop
            if expected == "68 points or null":  # an array of 68 points, or null
                [points, none] = prop["oneOf"]
                assert (points["minItems"], points["maxItems"], none) == (68, 68, {"type": "null"})
                continue
            assert prop["type"] == JSON_TYPE[expected], f"{kind} {name}"
            if expected == "a list of counts":
                assert prop["items"] == {"$ref": "#/$defs/count"}


def readme_code(call: str) -> str:
    """The block that makes the call, the same in README.md and sessions/README.md:
    the test runs what readers are told."""
    blocks = []
    for readme in ("README.md", "sessions/README.md"):
        text = (ROOT / readme).read_text(encoding="utf-8")
        [block] = [b for b in re.findall(r"```python\n(.*?)```", text, re.S) if call in b]
        blocks.append(block)
    assert blocks[0] == blocks[1], "README.md and sessions/README.md document different calls"
    return blocks[0]


#: What each of FIELD_TYPES' types reads as.
PANDAS = {"an integer": "Int64", "a number": "Float64", "a finite number": "Float64", "true or false": "boolean"}
#: The same for polars, by the name of its type (``pl.Int64`` and the others: polars is imported by the test
#: that reads with it, not by every pytest worker that collects this module).
POLARS = {"an integer": "Int64", "a number": "Float64", "a finite number": "Float64", "true or false": "Boolean"}


def test_the_documented_pandas_call_gives_every_column_its_type(simulated):
    import pandas as pd

    first_episode = next(i for i, line in enumerate(lines(simulated)) if line["type"] == "episode")
    assert first_episode > 100  # past what a reader that guesses from the first lines sees
    found = {"path": simulated}
    exec(readme_code("pd.read_json"), found)
    for kind in ("step", "episode"):
        table = found[f"{kind}s"]
        assert len(table) == (240 if kind == "step" else 2)
        for name, expected in FIELD_TYPES[kind].items():
            if expected not in PANDAS:  # lists and strings: below
                continue
            assert str(table[name].dtype) == PANDAS[expected], f"{kind} {name}: {table[name].dtype}"
            assert not table[name].isna().any(), f"{kind} {name}"
    assert pd.api.types.is_string_dtype(found["steps"]["action_name"])
    assert len(found["steps"]["landmarks"].iloc[0]) == 68


def test_the_documented_polars_call_gives_every_column_its_type(simulated):
    import polars as pl

    found = {"path": simulated}
    exec(readme_code("pl.read_ndjson"), found)
    for kind in ("step", "episode"):
        table = found[f"{kind}s"]
        assert table.height == (240 if kind == "step" else 2)
        for name, expected in FIELD_TYPES[kind].items():
            if expected not in POLARS:  # lists and strings: below
                continue
            assert table.schema[name] == getattr(pl, POLARS[expected]), f"{kind} {name}: {table.schema[name]}"
            assert table[name].null_count() == 0, f"{kind} {name}"
    assert found["steps"].schema["landmarks"] == pl.List(pl.List(pl.Float64))
