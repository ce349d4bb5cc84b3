"""A pilot's CSV (engine.experiments.outputs) as published: the columns and
types of docs/schemas/facevalue-pilot-csv-1.tableschema.json, real
booleans, and the pandas and polars calls README.md gives for it."""

from __future__ import annotations

import csv
import json
import re
from pathlib import Path

import pytest

from facevalue.engine.experiments.executors import SerialExecutor
from facevalue.engine.experiments.outputs import CSV_FIELDS, write_outputs
from facevalue.engine.experiments.pilot import PilotConfig, run_pilot

ROOT = Path(__file__).resolve().parents[3]
SCHEMA = json.loads((ROOT / "docs/schemas/facevalue-pilot-csv-1.tableschema.json").read_text(encoding="utf-8"))


@pytest.fixture(scope="module")
def written(tmp_path_factory) -> dict[str, tuple]:
    """An infinite setting (no objects) and a grid one (2 objects), cut at 15
    steps so that some episodes are truncated and some not."""
    out = {}
    for experiment, more in (("infinite", {}), ("grid", {"objects": (2,)})):
        results = run_pilot(PilotConfig(experiment, users=2, episodes=2, grips=(2,), max_steps=15, **more),
                            SerialExecutor())
        folder = tmp_path_factory.mktemp(experiment)
        [path] = [p for p in write_outputs(results, folder, figures=False) if p.suffix == ".csv"]
        out[experiment] = (path, results)
    return out


def cell_problem(field: dict, cell: str) -> str | None:
    """What is wrong with one cell as a Table Schema field (the types this schema uses)."""
    constraints = field.get("constraints", {})
    if cell in SCHEMA["missingValues"]:
        return "missing" if constraints.get("required") else None
    kind = field["type"]
    if kind == "integer":
        if not re.fullmatch(r"-?\d+", cell):
            return f"{cell!r} is not an integer"
        if int(cell) < constraints.get("minimum", int(cell)):
            return f"{cell} is below {constraints['minimum']}"
    elif kind == "boolean":
        if cell not in field.get("trueValues", ["true", "True", "TRUE", "1"]) + \
                field.get("falseValues", ["false", "False", "FALSE", "0"]):
            return f"{cell!r} is not a boolean"
    elif kind != "string":
        return f"type {kind} is not checked here"
    return None


def test_the_header_is_the_schemas_fields(written):
    names = [f["name"] for f in SCHEMA["fields"]]
    assert names == list(CSV_FIELDS)
    for path, _ in written.values():
        with open(path, newline="", encoding="utf-8") as f:
            assert next(csv.reader(f)) == names, path.name


def test_every_cell_is_of_its_fields_type(written):
    fields = SCHEMA["fields"]
    for path, _ in written.values():
        with open(path, newline="", encoding="utf-8") as f:
            rows = list(csv.reader(f))[1:]
        assert rows
        for number, row in enumerate(rows, start=2):
            problems = [f"{field['name']}: {p}" for field, cell in zip(fields, row) if (p := cell_problem(field, cell))]
            assert not problems, f"{path.name}:{number}: {problems}"


def test_truncated_is_true_or_false_as_in_the_results(written):
    path, results = written["infinite"]
    with open(path, newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    assert {r["truncated"] for r in rows} == {"true", "false"}
    for r in rows:
        data = results.settings[0].agents[r["agent"]]
        assert (r["truncated"] == "true") == data.truncated_per_episode[int(r["user"])][int(r["episode"])]
    assert {r["objects"] for r in rows} == {""}  # a new object every episode


def readme_block(call: str) -> str:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    [block] = [b for b in re.findall(r"```python\n(.*?)```", text, re.S) if call in b]
    return block


@pytest.mark.parametrize("experiment", ["infinite", "grid"])
def test_the_documented_pandas_and_polars_calls_type_every_column(written, experiment):
    import polars as pl

    path, _ = written[experiment]
    found = {"path": path}
    exec(readme_block("pd.read_csv(path"), found)
    types = {"integer": "Int64", "boolean": "boolean", "string": "string"}
    assert {name: str(t) for name, t in found["rows"].dtypes.items()} == \
        {f["name"]: types[f["type"]] for f in SCHEMA["fields"]}
    found = {"path": path}
    exec(readme_block("pl.read_csv(path"), found)
    types = {"integer": pl.Int64, "boolean": pl.Boolean, "string": pl.String}
    assert dict(found["rows"].schema) == {f["name"]: types[f["type"]] for f in SCHEMA["fields"]}
    assert found["rows"]["objects"].null_count() == (len(found["rows"]) if experiment == "infinite" else 0)
