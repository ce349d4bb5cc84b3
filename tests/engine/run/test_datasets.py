"""Records as datasets (engine.run.datasets): the three tables' schemas, the
CSV and Parquet files they are written to, and what pyarrow, pandas and
polars read back, on real records (a simulated user's, a person's with no
face seen, and one cut off before its first step)."""

from __future__ import annotations

import json
import math
import stat
import warnings
from pathlib import Path

import numpy as np
import pytest

from facevalue.engine.learning.agents import Percept
from facevalue.engine.learning.agents.base import StepValues
from facevalue.engine.run import datasets
from facevalue.engine.run.builder import UserSpec, build_session
from facevalue.engine.run.datasets import TABLES, Export, export, read_back, rows, table_schema
from facevalue.engine.run.record import read_session
from facevalue.engine.world.task import TaskConfig

ROOT = Path(__file__).resolve().parents[3]


class GoesUp:
    """Goes up whenever it may, down when locked: episodes end in a grasp or
    at the step limit, and the presses lock it. Its value is NaN now and then
    (as an agent outside the loop's is)."""

    name = "up"

    def __init__(self, task: TaskConfig) -> None:
        self.task, self.n = task, 0
        self.last = StepValues(value=0.5, td_error=-0.25)

    def perceive(self, obs, landmarks, reward=0.0, info=None):
        return Percept(np.array([0]), face_present=landmarks is not None)

    def _choose(self, mask) -> int:
        self.n += 1
        self.last = StepValues(value=float("nan") if self.n % 7 == 0 else 0.5, td_error=-0.25)
        return self.task.up if mask[self.task.up] else self.task.down

    def start(self, x, mask):
        return self._choose(mask)

    def step(self, reward, x, mask):
        return self._choose(mask)

    def end(self, reward):
        pass

    def truncate(self, reward, x, mask):
        pass


def record(folder: Path, user: UserSpec, name: str, episodes: int = 3) -> Path:
    task = TaskConfig(grips=2, objects=None, max_steps=25)
    built = build_session(task, GoesUp(task), user, episodes=episodes, seed=1, record_dir=folder, record_name=name,
                          header={"agent": "task-sarsa", "blind": False, "app": "facevalue pilot", "seed": 1,
                                  "episodes": episodes},
                          preference=None if user.simulated else (lambda obj: 1))
    built.session.run()
    built.close()
    return built.record_path


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> Path:
    """Three records: a simulated user's (with a no-face step, a torn line and a
    line of the wrong type, which the reader skips), a person's (no face is ever
    seen: every landmark null, the user's fields null) and one with its header alone."""
    folder = tmp_path_factory.mktemp("records")
    simulated = record(folder, UserSpec("default", 2, 0), "a-simulated.jsonl")  # a grasp, cut-offs, presses
    lines = simulated.read_text(encoding="utf-8").splitlines()
    third = json.loads(lines[3])
    lines[3] = json.dumps({**third, "landmarks": None, "face_present": False})
    lines.insert(5, json.dumps({**json.loads(lines[5]), "pressed": 1}))  # skipped: not a boolean
    simulated.write_text("\n".join(lines) + '\n{"type": "step", "epis', encoding="utf-8")
    record(folder, UserSpec(), "b-person.jsonl")
    header = simulated.read_text(encoding="utf-8").splitlines()[0]
    (folder / "c-header-only.jsonl").write_text(header + "\n", encoding="utf-8")
    return folder


@pytest.fixture(scope="module")
def records(folder):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return [read_session(p) for p in sorted(folder.glob("*.jsonl"))]


def same(a, b) -> bool:
    """Equal, NaN equal to NaN (a value of an agent outside the loop)."""
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    return a == b and type(a) is type(b) or (type(a) in (int, float) and type(b) in (int, float) and a == b)


def test_the_records_have_what_the_tables_must_carry(records):
    simulated, person, header_only = records
    assert len(simulated.problems) == 2 and not person.problems and not header_only.steps
    steps = simulated.steps + person.steps
    assert any(s["landmarks"] is None for s in simulated.steps) and all(s["landmarks"] is None for s in person.steps)
    assert any(math.isnan(s["value"]) for s in steps) and any(s["pressed"] for s in simulated.steps)
    assert {e["truncated"] for e in simulated.episodes + person.episodes} == {True, False}


def test_the_published_table_schemas_are_the_tables():
    for table in TABLES:
        path = ROOT / f"docs/schemas/facevalue-export-{table}-1.tableschema.json"
        assert json.loads(path.read_text(encoding="utf-8")) == table_schema(table), \
            f"{path.name} is out of date: write it again from engine.run.datasets.table_schema('{table}')"
        assert [f["name"] for f in table_schema(table)["fields"]] == datasets.csv_fields(table)
    steps = table_schema("steps")["fields"]
    assert len(steps) == 17 + 136 and steps[17]["name"] == "landmark_0_x" and steps[-1]["name"] == "landmark_67_y"


def test_every_column_comes_from_a_field_the_reader_checks():
    from facevalue.engine.run.record import FIELD_TYPES

    kinds = {"an integer": "integer", "a number": "number", "a finite number": "number", "true or false": "boolean",
             "a string": "string", "a list of counts": "actions", "68 points or null": "landmarks"}
    for table, kind in (("steps", "step"), ("episodes", "episode")):
        columns = {c.name: c.kind for c in TABLES[table] if c.name != "record"}
        assert columns == {name: kinds[t] for name, t in FIELD_TYPES[kind].items()}, table


def test_the_csv_export_reads_back_as_the_records_lines(records, tmp_path):
    written, counts = export(records, tmp_path, "csv")
    assert [p.name for p in written] == ["steps.csv", "episodes.csv", "sessions.csv", "datapackage.json"]
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(p.name for p in written)  # no partial file left
    assert all(stat.S_IMODE(p.stat().st_mode) == 0o600 for p in written)
    lines = {"steps": [(r, s) for r in records for s in r.steps],
             "episodes": [(r, e) for r in records for e in r.episodes]}
    for table, expected in lines.items():
        with open(tmp_path / f"{table}.csv", encoding="utf-8") as f:
            assert f.readline().rstrip("\n").split(",") == [f["name"] for f in table_schema(table)["fields"]]
        got = list(read_back(tmp_path, table))
        assert len(got) == len(expected) == counts[table]
        for row, (record, line) in zip(got, expected):
            assert row["record"] == str(record.path)
            for column in TABLES[table][1:]:
                assert same(row[column.name], line.get(column.name)), (table, column.name)
    sessions = list(read_back(tmp_path, "sessions"))
    assert [s["skipped_lines"] for s in sessions] == [2, 0, 0]
    assert [s["steps_recorded"] for s in sessions] == [len(r.steps) for r in records]
    assert [s["user_kind"] for s in sessions] == ["simulated", "person", "simulated"]
    assert sessions[1]["user_population"] is None and sessions[0]["user_population"] == "default"
    assert json.loads(sessions[0]["header"]) == records[0].header
    package = json.loads((tmp_path / "datapackage.json").read_text(encoding="utf-8"))
    assert [(r["path"], r["schema"]) for r in package["resources"]] == [(f"{t}.csv", table_schema(t)) for t in TABLES]


def test_a_header_of_the_wrong_type_is_a_null_of_its_column(records):
    record = records[0]
    odd = type(record)(path=record.path, header={**record.header, "seed": "seven", "blind": 1,
                                                 "task": {**record.header["task"], "grips": True}})
    [session] = rows(odd)["sessions"]
    assert session["seed"] is None and session["blind"] is None and session["grips"] is None
    assert session["track_length"] == 10


def test_a_failed_export_leaves_nothing_and_an_earlier_one_whole(records, tmp_path):
    export(records[1:2], tmp_path, "csv")
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    with pytest.raises(RuntimeError), Export(tmp_path, "csv") as exporting:
        exporting.add(records[0])
        exporting.BATCH = 1
        exporting.add(records[0])  # written to the partial files
        raise RuntimeError("stopped")
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before


# --- Parquet: needs the datasets extra (pyarrow) ------------------------------------


@pytest.fixture(scope="module")
def parquet(records, tmp_path_factory) -> Path:
    pytest.importorskip("pyarrow")
    out = tmp_path_factory.mktemp("parquet")
    written, _ = export(records, out, "parquet")
    assert [p.name for p in written] == ["steps.parquet", "episodes.parquet", "sessions.parquet"]
    assert all(stat.S_IMODE(p.stat().st_mode) == 0o600 for p in written)
    return out


def test_parquet_reads_back_in_pyarrow_as_written(records, parquet):
    import pyarrow as pa
    import pyarrow.parquet as pq

    for table in TABLES:
        read = pq.read_table(parquet / f"{table}.parquet")
        assert read.schema.equals(datasets.arrow_schema(table)), table
        assert all(read.schema.field(c.name).metadata[b"description"] == c.description.encode() for c in TABLES[table])
        assert not any(pa.types.is_null(f.type) for f in read.schema), table
        assert json.loads(read.schema.metadata[b"facevalue"])["format"] == "facevalue-export/1"
        expected = [row for r in records for row in rows(r)[table]]
        got = read.to_pylist()
        assert len(got) == len(expected)
        for row, want in zip(got, expected):
            assert all(same(row[k], want[k]) for k in want), table
    landmarks = pq.read_table(parquet / "steps.parquet").schema.field("landmarks").type
    assert landmarks == pa.list_(pa.list_(pa.float64(), 2), 68)


def test_parquet_reads_back_in_pandas_with_every_column_typed(records, parquet):
    pd = pytest.importorskip("pandas")
    import pyarrow as pa

    steps = pd.read_parquet(parquet / "steps.parquet", dtype_backend="pyarrow")
    for name, dtype in steps.dtypes.items():
        assert isinstance(dtype, pd.ArrowDtype) and not pa.types.is_null(dtype.pyarrow_dtype), name
    assert str(steps["pressed"].dtype) == "bool[pyarrow]" and str(steps["episode"].dtype) == "int64[pyarrow]"
    assert len(steps) == sum(len(r.steps) for r in records)
    first = records[0].steps[0]["landmarks"]
    assert np.array(steps["landmarks"].iloc[0]).tolist() == first
    assert steps["landmarks"].isna().sum() == sum(s["landmarks"] is None for r in records for s in r.steps)
    sessions = pd.read_parquet(parquet / "sessions.parquet", dtype_backend="pyarrow")
    # a column no record has a value for keeps its type
    assert sessions["participant"].isna().all() and str(sessions["participant"].dtype) == "string[pyarrow]"
    assert str(sessions["complete"].dtype) == "bool[pyarrow]"


def test_parquet_reads_back_in_polars_with_every_column_typed(records, parquet, tmp_path):
    pl = pytest.importorskip("polars")

    for table in TABLES:
        frame = pl.read_parquet(parquet / f"{table}.parquet")
        assert pl.Null not in frame.schema.dtypes(), table
    steps = pl.read_parquet(parquet / "steps.parquet")
    assert steps.schema["landmarks"] == pl.Array(pl.Float64, (68, 2))
    assert steps.schema["pressed"] == pl.Boolean and steps.schema["available"] == pl.List(pl.Int64)
    assert steps["landmarks"][0].to_list() == records[0].steps[0]["landmarks"]
    # each record exported alone (a person's has no user, no face) stacks with the others
    frames = []
    for k, record in enumerate(records):
        export([record], tmp_path / str(k), "parquet")
        frames.append(pl.read_parquet(tmp_path / str(k) / "steps.parquet"))
    assert pl.concat(frames).equals(steps)
    joined = steps.join(pl.read_parquet(parquet / "sessions.parquet"), on="record")
    assert joined.height == steps.height and set(joined["user_kind"]) == {"simulated", "person"}


def test_the_csv_export_reads_typed_in_pandas_and_polars_through_its_types(records, tmp_path):
    import pandas as pd
    import polars as pl

    export(records, tmp_path, "csv")
    for table in TABLES:
        path = tmp_path / f"{table}.csv"
        frame = pd.read_csv(path, dtype=datasets.pandas_dtypes(table))
        assert {name: str(t) for name, t in frame.dtypes.items()} == datasets.pandas_dtypes(table), table
        polars = pl.read_csv(path, schema=datasets.polars_schema(table))
        assert polars.height == len(frame) and pl.Null not in polars.schema.dtypes()
    sessions = pd.read_csv(tmp_path / "sessions.csv", dtype=datasets.pandas_dtypes("sessions"))
    # all empty, and typed all the same (pandas' guess: float64)
    assert sessions["participant"].isna().all() and str(sessions["participant"].dtype) == "string"
    steps = pl.read_csv(tmp_path / "steps.csv", schema=datasets.polars_schema("steps"))
    assert steps["value"].is_nan().any() and steps["landmark_0_x"].null_count() == sum(
        s["landmarks"] is None for r in records for s in r.steps)


def test_the_readmes_parquet_calls_read_every_column_typed(records, tmp_path, monkeypatch):
    import re

    pd = pytest.importorskip("pandas")
    pl = pytest.importorskip("polars")
    pytest.importorskip("pyarrow")
    export(records, tmp_path / "dataset", "parquet")
    monkeypatch.chdir(tmp_path)
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    blocks = [b for b in re.findall(r"```python\n(.*?)```", text, re.S) if "dataset/steps.parquet" in b]
    assert len(blocks) == 2
    for block in blocks:
        found = {}
        exec(block, found)
        steps = found["steps"]
        if isinstance(steps, pl.DataFrame):
            assert pl.Null not in steps.schema.dtypes() and steps.schema["landmarks"] == pl.Array(pl.Float64, (68, 2))
            assert "user_kind" in steps.columns  # joined to the sessions table
        else:
            assert all(isinstance(t, pd.ArrowDtype) for t in steps.dtypes)
