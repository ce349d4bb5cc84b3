"""facevalue-pilot/1 as published: a real run's results validate against
docs/schemas/facevalue-pilot-1.schema.json, the schema names every field of
the dataclasses that make them, and its experiments and sensors are the
registries'."""

from __future__ import annotations

import dataclasses
import json
import typing
from pathlib import Path

import jsonschema
import pytest

from facevalue.engine.experiments import results
from facevalue.engine.experiments.catalog import EXPERIMENTS
from facevalue.engine.experiments.pilot import PilotConfig, run_pilot
from facevalue.engine.experiments.statistics import MeanStd, TTest
from facevalue.engine.sensor.sensors import SENSORS

ROOT = Path(__file__).resolve().parents[3]
SCHEMA = json.loads((ROOT / "docs/schemas/facevalue-pilot-1.schema.json").read_text(encoding="utf-8"))
VALIDATOR = jsonschema.Draft202012Validator(SCHEMA)


@pytest.fixture(scope="module")
def transfer_results() -> dict:
    # transfer has every kind of setting: grip tasks and Clever Hans (its "answers")
    return run_pilot(PilotConfig("transfer", users=2, episodes=2, max_steps=60)).to_json()


def test_a_runs_results_are_valid(transfer_results):
    errors = [f"{'/'.join(map(str, e.absolute_path))}: {e.message}" for e in VALIDATOR.iter_errors(transfer_results)]
    assert not errors
    assert any("answers" in s for s in transfer_results["settings"])


def test_a_result_missing_a_field_or_of_another_format_is_invalid(transfer_results):
    broken = json.loads(json.dumps(transfer_results))
    del broken["settings"][0]["agents"]["fresh"]["steps_per_episode"]
    assert not VALIDATOR.is_valid(broken)
    assert not VALIDATOR.is_valid({**transfer_results, "format": "facevalue-pilot/2"})


@pytest.mark.parametrize("shape", [results.PilotResults, results.SettingResult, results.AgentSummary,
                                   results.AgentTotals, results.CumulativeSteps, results.UserModel, MeanStd,
                                   TTest])
def test_the_schema_names_every_field(shape):
    fields = [f.name for f in dataclasses.fields(shape)] if dataclasses.is_dataclass(shape) else \
        list(typing.get_type_hints(shape))
    definition = SCHEMA["$defs"][shape.__name__] if shape is not results.UserModel else \
        SCHEMA["$defs"]["PilotResults"]["properties"]["user_models"]["items"]
    assert sorted(definition["properties"]) == sorted(fields)
    optional = {"answers", "note", "workers_lost"}  # left out when they do not apply
    assert sorted(definition["required"]) == sorted(set(fields) - optional)


def test_the_schemas_experiments_and_sensors_are_the_registries():
    properties = SCHEMA["$defs"]["PilotResults"]["properties"]
    assert properties["experiment"]["enum"] == list(EXPERIMENTS)
    assert properties["sensor"]["enum"] == list(SENSORS)
