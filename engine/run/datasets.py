"""Session records as datasets (``facevalue export``): their steps, episodes
and sessions as three tables with one fixed schema each, written as Parquet
(through pyarrow, the ``datasets`` extra) or CSV.

Every column has its type whatever a record holds: a field no line of a
record has is a column of nulls of its type, never a column typed ``null``,
so the tables of any records stack. In Parquet the landmarks are a
fixed-size list of 68 points of 2 floats (``null`` when no face was seen),
``available`` a list of integers and the flags booleans; in CSV the 68
points are 136 columns (``landmark_0_x``, ``landmark_0_y``, …), ``available``
a JSON array, the flags ``true``/``false``, a missing value an empty cell.
The columns are ``TABLES``; their Frictionless Table Schemas (the CSV form)
are ``table_schema``'s, and docs/schemas/facevalue-export-*.tableschema.json.

The records are read by ``record.read_session``, the one reader: a line it
skips (torn, malformed, of the wrong type) is in no table, and is said in
its ``problems`` and counted in the sessions table's ``skipped_lines``.
pyarrow is imported only to write Parquet.
"""

from __future__ import annotations

import csv
import json
import math
import os
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

from .. import __version__
from .record import POINTS, SessionRecord

#: The exported tables' format, in each Parquet file's metadata and the CSVs' data package.
FORMAT = "facevalue-export/1"
FORMATS = ("parquet", "csv")


@dataclass(frozen=True)
class Column:
    name: str
    #: ``string``, ``integer``, ``number``, ``boolean``, ``actions`` (a list
    #: of action numbers) or ``landmarks`` (68 points of x, y, or null).
    kind: str
    description: str
    #: Never null (the keys).
    required: bool = False
    #: Never negative.
    count: bool = False
    #: A sessions column: where in the header (or ``end.``, the end line) its value is.
    source: tuple[str, ...] = ()


RECORD = Column("record", "string", "the session record's path, as found: the key that joins the three tables",
                required=True)

STEPS = (
    RECORD,
    Column("episode", "integer", "episode number, from 0", required=True, count=True),
    Column("step", "integer", "steps taken in this episode, this one included (from 1)", required=True, count=True),
    Column("time", "number", "Unix time of the step (s)"),
    Column("object", "integer", "the object after the action", count=True),
    Column("grip", "integer", "the grip held after the action (0-based)", count=True),
    Column("position", "integer", "the position after the action (0: the station; the track's length: the object)",
           count=True),
    Column("action", "integer", "the action taken", count=True),
    Column("action_name", "string", "the action's name: grip_1..grip_n, up, down (Clever Hans: tap, wait, stop)"),
    Column("available", "actions", "the actions the agent could choose from (the task's mask)"),
    Column("reward", "number", "the reward the learner received this step (-1: the button, for the last action)"),
    Column("pressed", "boolean", "whether the button was pressed since the previous step"),
    Column("value", "number", "the learner's value estimate (NaN: an agent outside the loop)"),
    Column("td_error", "number", "the learner's TD error (NaN: an agent outside the loop)"),
    Column("face_present", "boolean", "whether the agent saw a face this step"),
    Column("terminated", "boolean", "the episode ended with a grasp"),
    Column("truncated", "boolean", "the episode was cut off at the step limit"),
    Column("landmarks", "landmarks", "the 68 face points (iBUG order) in image pixels, rounded to 0.01 px; "
           "null when no face was seen"),
)

EPISODES = (
    RECORD,
    Column("episode", "integer", "episode number, from 0", required=True, count=True),
    Column("object", "integer", "the episode's object", count=True),
    Column("steps", "integer", "steps taken", required=True, count=True),
    Column("presses", "integer", "button presses", required=True, count=True),
    Column("wrong_trips", "integer", "trips towards the object with a wrong grip", count=True),
    Column("turned_back_before_press", "integer", "wrong trips the agent abandoned before any press", count=True),
    Column("truncated", "boolean", "the episode was cut off at the step limit"),
)

SESSIONS = (
    RECORD,
    Column("format", "string", "the record's format (facevalue-session/1)", source=("format",)),
    Column("version", "string", "the facevalue version that wrote it", source=("version",)),
    Column("created", "number", "Unix time the record was created", source=("created",)),
    Column("app", "string", "facevalue run, facevalue pilot or facevalue study run", source=("app",)),
    Column("agent", "string", "the agent; blind in a blind session; a study's condition code",
           source=("agent",)),
    Column("end_agent", "string", "the agent the end line names (a blind session's, else the header's)",
           source=("end", "agent")),
    Column("blind", "boolean", "whether the person was kept from knowing which agent ran", source=("blind",)),
    Column("experiment", "string", "(pilot) the experiment", source=("experiment",)),
    Column("setting", "string", "(pilot) the setting", source=("setting",)),
    Column("variant", "string", "(pilot) the agents' variant", source=("variant",)),
    Column("sensor", "string", "(pilot) how the agent got the face: landmarks, tracker, tracker-model",
           source=("sensor",)),
    Column("seed", "integer", "the run's seed", source=("seed",)),
    Column("planned_episodes", "integer", "the planned number of episodes", count=True, source=("episodes",)),
    Column("grips", "integer", "the task's grips", count=True, source=("task", "grips")),
    Column("objects", "integer", "the task's objects (null: a new object every episode)", count=True,
           source=("task", "objects")),
    Column("track_length", "integer", "the task's track length", count=True, source=("task", "track_length")),
    Column("max_steps", "integer", "the step limit of an episode", count=True, source=("task", "max_steps")),
    Column("answers", "integer", "(Clever Hans) the answers", count=True, source=("task", "answers")),
    Column("user_kind", "string", "who gave the feedback: person or simulated", source=("user", "kind")),
    Column("user_name", "string", "the simulated user's name", source=("user", "name")),
    Column("user_population", "string", "the simulated user's population", source=("user", "population")),
    Column("user_index", "integer", "the simulated user's index in its population", count=True,
           source=("user", "index")),
    Column("participant", "string", "(study) the participant's pseudonym", source=("study", "participant")),
    Column("study_session", "integer", "(study) the session's place in the participant's order, from 1",
           count=True, source=("study", "session")),
    Column("condition", "string", "(study) the condition's code", source=("study", "condition")),
    Column("step_seconds", "number", "(app) seconds between steps", source=("step_seconds",)),
    Column("complete", "boolean", "every planned episode done, as the end line says (null: no end line, the "
           "session was cut off)", source=("end", "complete")),
    Column("steps_recorded", "integer", "step lines exported", required=True, count=True),
    Column("episodes_recorded", "integer", "episode lines exported", required=True, count=True),
    Column("skipped_lines", "integer", "lines the reader skipped (torn, malformed, of the wrong type), each "
           "named in a warning", required=True, count=True),
    Column("header", "string", "the header line, whole, as JSON (the agents' settings, seeds, the user's "
           "config)", required=True),
)

#: The three tables, in the order they are written.
TABLES = {"steps": STEPS, "episodes": EPISODES, "sessions": SESSIONS}
#: Each table's key.
KEYS = {"steps": ("record", "episode", "step"), "episodes": ("record", "episode"), "sessions": ("record",)}

_TYPES = {"string": str, "integer": int, "number": (int, float), "boolean": bool}


# --- rows ----------------------------------------------------------------------


def rows(record: SessionRecord) -> dict[str, list[dict]]:
    """The record's rows of each table: a dict of each table's columns by
    name. The step and episode lines were checked by the reader (each field
    of its type, or absent: ``None``); a header field of another type than
    its column's (the reader checks only what it counts by) is ``None``."""
    name = str(record.path)
    steps = [{c.name: line.get(c.name) for c in STEPS} | {"record": name} for line in record.steps]
    episodes = [{c.name: line.get(c.name) for c in EPISODES} | {"record": name} for line in record.episodes]
    session = {"record": name, "steps_recorded": len(steps), "episodes_recorded": len(episodes),
               "skipped_lines": len(record.problems),
               "header": json.dumps(record.header, separators=(",", ":"), allow_nan=True)}
    lines = {**record.header, "end": record.end or {}}
    for column in SESSIONS:
        if column.source:
            session[column.name] = _typed(_at(lines, column.source), column.kind)
    return {"steps": steps, "episodes": episodes, "sessions": [session]}


def _at(value, path: tuple[str, ...]):
    for key in path:
        if not isinstance(value, dict):
            return None
        value = value.get(key)
    return value


def _typed(value, kind: str):
    """``value`` if it is of ``kind`` (a bool is no integer or number), else ``None``."""
    if type(value) is bool and kind != "boolean":
        return None
    return value if isinstance(value, _TYPES[kind]) else None


# --- Arrow (Parquet) --------------------------------------------------------------


def arrow_schema(table: str):
    """The table's pyarrow schema: each column's type, nullability and
    description (field metadata), the table's format in the schema's."""
    import pyarrow as pa

    point = pa.list_(pa.float64(), 2)
    types = {"string": pa.string(), "integer": pa.int64(), "number": pa.float64(), "boolean": pa.bool_(),
             "actions": pa.list_(pa.int64()), "landmarks": pa.list_(point, POINTS)}
    fields = [pa.field(c.name, types[c.kind], nullable=not c.required, metadata={"description": c.description})
              for c in TABLES[table]]
    meta = {"format": FORMAT, "table": table, "key": list(KEYS[table]), "facevalue": __version__}
    return pa.schema(fields, metadata={"facevalue": json.dumps(meta)})


def arrow_table(table: str, table_rows: list[dict]):
    """``table_rows`` as a pyarrow Table of the table's schema."""
    import pyarrow as pa

    schema = arrow_schema(table)
    return pa.Table.from_pydict({c.name: [r[c.name] for r in table_rows] for c in TABLES[table]}, schema=schema)


# --- CSV and its Table Schema -------------------------------------------------------


def csv_fields(table: str) -> list[str]:
    """The table's CSV header: each column, the landmarks as 136 (``landmark_0_x``, ``landmark_0_y``, …)."""
    return [name for c in TABLES[table] for name in csv_fields_of(c)]


def csv_row(table: str, row: dict) -> list[str]:
    """One row's CSV cells: ``true``/``false``, ``NaN``/``INF``/``-INF``, a JSON array of actions, 136
    landmark cells, and an empty cell for a missing value."""
    cells = []
    for c in TABLES[table]:
        value = row[c.name]
        if c.kind == "landmarks":
            cells += [""] * (2 * POINTS) if value is None else [_cell(v) for point in value for v in point]
        elif c.kind == "actions":
            cells.append("" if value is None else json.dumps(value, separators=(",", ":")))
        else:
            cells.append(_cell(value))
    return cells


def _cell(value) -> str:
    if value is None:
        return ""
    if value is True or value is False:
        return "true" if value else "false"
    if type(value) is float:
        if math.isnan(value):
            return "NaN"
        if math.isinf(value):
            return "INF" if value > 0 else "-INF"
        return repr(value)
    return str(value)


def csv_kinds(table: str) -> dict[str, str]:
    """Each CSV column's kind (``Column.kind``; a landmark coordinate's is ``number``)."""
    kinds = {}
    for c in TABLES[table]:
        kinds |= {name: "number" for name in csv_fields_of(c)} if c.kind == "landmarks" else {c.name: c.kind}
    return kinds


def csv_fields_of(column: Column) -> list[str]:
    if column.kind == "landmarks":
        return [f"landmark_{i}_{axis}" for i in range(POINTS) for axis in "xy"]
    return [column.name]


def pandas_dtypes(table: str) -> dict[str, str]:
    """``pd.read_csv(path, dtype=pandas_dtypes(table))``: every CSV column its
    type, an all-empty one too (pandas would guess float64). pandas reads
    ``NaN`` as missing, like an empty cell; Parquet keeps them apart."""
    names = {"string": "string", "integer": "Int64", "number": "Float64", "boolean": "boolean", "actions": "string"}
    return {name: names[kind] for name, kind in csv_kinds(table).items()}


def polars_schema(table: str) -> dict:
    """``pl.read_csv(path, schema=polars_schema(table))``: every CSV column its
    type, an all-empty one too (polars would guess String)."""
    import polars as pl

    types = {"string": pl.String, "integer": pl.Int64, "number": pl.Float64, "boolean": pl.Boolean,
             "actions": pl.String}
    return {name: types[kind] for name, kind in csv_kinds(table).items()}


def table_schema(table: str) -> dict:
    """The table's CSV form as a Frictionless Table Schema (what
    docs/schemas/facevalue-export-TABLE-1.tableschema.json holds)."""
    fields = []
    for c in TABLES[table]:
        constraints = {**({"required": True} if c.required else {}), **({"minimum": 0} if c.count else {})}
        if c.kind == "landmarks":
            fields += [{"name": name, "type": "number", "description": f"point {name.split('_')[1]}'s "
                        f"{name[-1]} in image pixels (empty when no face was seen)"} for name in csv_fields_of(c)]
        elif c.kind == "actions":
            fields.append({"name": c.name, "type": "array", "description": c.description + ", a JSON array"})
        else:
            fields.append({"name": c.name, "type": c.kind, "description": c.description,
                           **({"constraints": constraints} if constraints else {})})
    schema = {"$schema": "https://specs.frictionlessdata.io/schemas/table-schema.json",
              "title": f"{FORMAT}: {table}.csv", "description": _DESCRIPTIONS[table], "fields": fields,
              "missingValues": [""], "primaryKey": list(KEYS[table])}
    if table != "sessions":
        schema["foreignKeys"] = [{"fields": "record", "reference": {"resource": "sessions", "fields": "record"}}]
    return schema


_DESCRIPTIONS = {
    "steps": "One row per step line of the records exported (facevalue export; sessions/README.md): what the agent "
             "saw before its action (available, landmarks, face_present), the press's reward for its last action, "
             "and the task after it. Booleans are true/false, a missing value an empty cell.",
    "episodes": "One row per episode line of the records exported (facevalue export; sessions/README.md).",
    "sessions": "One row per record exported (facevalue export): its header's fields, its end line's, and what the "
                "reader kept and skipped.",
}


def data_package(format: str) -> dict:
    """The Frictionless Data Package (``datapackage.json``) of an export's three CSV files."""
    if format != "csv":
        raise ValueError(f"a data package describes the CSV export, not {format!r}")
    return {"profile": "tabular-data-package", "name": "facevalue-export",
            "description": f"Session records exported by facevalue {__version__} ({FORMAT}). They hold face "
                           "landmarks: biometric data.",
            "resources": [{"name": t, "path": f"{t}.csv", "profile": "tabular-data-resource", "format": "csv",
                           "encoding": "utf-8", "schema": table_schema(t)} for t in TABLES]}


# --- writing ---------------------------------------------------------------------------


def output_names(format: str) -> list[str]:
    """The files an export writes in its folder."""
    return [f"{t}.{format}" for t in TABLES] + (["datapackage.json"] if format == "csv" else [])


class Export:
    """Writes the records given to ``add``, one at a time, into ``out`` as
    ``format`` (``FORMATS``): ``steps``, ``episodes`` and ``sessions``
    files (and the CSVs' ``datapackage.json``), created owner-only (0600, a
    folder made 0700: they hold landmarks, biometric data). They are written beside their
    names (``.NAME.partial``) and put in place by ``close()``: an export
    that failed or was stopped leaves nothing, and an earlier one whole."""

    #: Rows held before they are written (a Parquet row group).
    BATCH = 50_000

    def __init__(self, out: Path | str, format: str) -> None:
        if format not in FORMATS:
            raise ValueError(f"format {format!r}: expected {' or '.join(FORMATS)}")
        self.out, self.format = Path(out), format
        self.out.mkdir(mode=0o700, parents=True, exist_ok=True)
        self.counts = dict.fromkeys(TABLES, 0)
        self._pending = {t: [] for t in TABLES}
        self._files, self._writers = {}, {}
        self._done = False
        if format == "parquet":
            import pyarrow  # noqa: F401  (refused here, before any file, when the extra is missing)

    def _partial(self, name: str) -> Path:
        return self.out / f".{name}.partial"

    def _open(self, name: str):
        fd = os.open(self._partial(name), os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
        os.fchmod(fd, 0o600)  # also when it was there before
        return os.fdopen(fd, "wb" if self.format == "parquet" else "w", **({} if self.format == "parquet" else
                                                                           {"newline": "", "encoding": "utf-8"}))

    def add(self, record: SessionRecord) -> None:
        for table, table_rows in rows(record).items():
            self._pending[table] += table_rows
            self.counts[table] += len(table_rows)
            if len(self._pending[table]) >= self.BATCH:
                self._flush(table)

    def _flush(self, table: str) -> None:
        pending, self._pending[table] = self._pending[table], []
        if table not in self._files:
            self._files[table] = self._open(f"{table}.{self.format}")
            if self.format == "parquet":
                import pyarrow.parquet as pq

                self._writers[table] = pq.ParquetWriter(self._files[table], arrow_schema(table), compression="zstd")
            else:
                self._writers[table] = csv.writer(self._files[table], lineterminator="\n")
                self._writers[table].writerow(csv_fields(table))
        if not pending:
            return
        if self.format == "parquet":
            self._writers[table].write_table(arrow_table(table, pending))
        else:
            self._writers[table].writerows(csv_row(table, row) for row in pending)

    def close(self) -> list[Path]:
        """Writes what is held and puts every file in place; returns their paths."""
        for table in TABLES:
            self._flush(table)  # a table with no rows still has its file, with its schema (or header)
        self._close_files()
        if self.format == "csv":
            with self._open("datapackage.json") as f:
                f.write(json.dumps(data_package("csv"), indent=1) + "\n")
        written = []
        for name in output_names(self.format):
            os.replace(self._partial(name), self.out / name)
            written.append(self.out / name)
        self._done = True
        return written

    def _close_files(self) -> None:
        for table, writer in self._writers.items():
            if self.format == "parquet":
                writer.close()
        for f in self._files.values():
            f.close()
        self._writers, self._files = {}, {}

    def abandon(self) -> None:
        """Removes the partial files (an export that failed or was stopped)."""
        try:
            self._close_files()
        except Exception:  # a writer that failed part-way: its file goes all the same
            pass
        for name in output_names(self.format):
            self._partial(name).unlink(missing_ok=True)

    def __enter__(self) -> Export:
        return self

    def __exit__(self, kind, *exc) -> None:
        if kind is not None or not self._done:
            self.abandon()


def export(records: Iterable[SessionRecord], out: Path | str, format: str) -> tuple[list[Path], dict[str, int]]:
    """Every record of ``records`` into ``out``: the files written and the rows of each table."""
    with Export(out, format) as exporting:
        for record in records:
            exporting.add(record)
        return exporting.close(), exporting.counts


def read_back(out: Path | str, table: str) -> Iterator[dict]:
    """The rows of an exported CSV table, each cell as the Table Schema types
    it (for tests and for readers without pandas or polars): integers,
    floats, booleans, the actions a list, the landmarks 68 ``[x, y]`` or ``None``."""
    kinds = {c.name: c.kind for c in TABLES[table]}
    with open(Path(out) / f"{table}.csv", newline="", encoding="utf-8") as f:
        for cells in csv.DictReader(f):
            row = {}
            for c in TABLES[table]:
                if c.kind == "landmarks":
                    values = [cells[name] for name in csv_fields_of(c)]
                    row[c.name] = None if values[0] == "" else [[float(values[2 * i]), float(values[2 * i + 1])]
                                                                for i in range(POINTS)]
                else:
                    row[c.name] = _parse(cells[c.name], kinds[c.name])
            yield row


def _parse(cell: str, kind: str):
    if cell == "":
        return None
    if kind == "integer":
        return int(cell)
    if kind == "number":
        return float(cell)  # NaN, INF and -INF too
    if kind == "boolean":
        return {"true": True, "false": False}[cell]
    if kind == "actions":
        return json.loads(cell)
    return cell
