"""The readers cannot crash: mutated records (wrong types, wrong shapes,
out-of-range actions, NaN and inf, torn lines, byte-order marks, binary)
fed to what ``report``, ``replay`` and ``study report`` do with a record,
and mutated results.json to ``read_results`` and the pilot's tables.

None of them may raise anything but the one-line ``ValueError`` of a file
that is not a record at all; every bad line is named once, and every line
kept is valid against docs/schemas/facevalue-session-1.schema.json (its
fields; the reader keeps older records that lack some). The validator they
share is ``engine.run.record.check_line``."""

from __future__ import annotations

import copy
import io
import itertools
import json
import os
import re
import warnings
from pathlib import Path

import jsonschema
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rich.console import Console
from textual.geometry import Size

from facevalue.engine.experiments.pilot import PilotConfig, run_pilot
from facevalue.engine.experiments.results import read_results
from facevalue.engine.run.live_config import Parts, RunConfig
from facevalue.engine.run.record import check_line, read_session
from facevalue.engine.study.analysis import _read as study_read
from facevalue.engine.study.analysis import session_measures
from facevalue.engine.study.folder import _episodes_in
from facevalue.tui.live_run import LiveRun
from facevalue.tui.pilot_view import episode_table, pilot_table, report_table, session_summary
from facevalue.tui.replay_app import face_shown, task_state
from facevalue.tui.replay_run import Replay
from facevalue.tui.widgets.face_view import FaceView
from facevalue.tui.widgets.task_view import TaskView
from facevalue.tui.widgets.value_plot import _ticks, _yticks
from tests.tui.conftest import ScriptedAgent

ROOT = Path(__file__).resolve().parents[2]
SCHEMA = json.loads((ROOT / "docs/schemas/facevalue-session-1.schema.json").read_text(encoding="utf-8"))


def _relaxed(schema: dict) -> dict:
    """The schema with no field required but ``type``: the reader keeps a
    line that lacks fields (an older writer's); every field it keeps must
    still be as the schema says."""
    schema = copy.deepcopy(schema)
    for definition in schema["$defs"].values():
        if "required" in definition:
            definition["required"] = [name for name in definition["required"] if name == "type"]
    return schema


RELAXED = {kind: jsonschema.Draft202012Validator({**_relaxed(SCHEMA), "oneOf": [{"$ref": f"#/$defs/{kind}"}]})
           for kind in ("step", "episode", "end")}


@pytest.fixture(scope="module")
def base(tmp_path_factory) -> list[str]:
    """A real record's lines (the live run's own writer), a few of each kind
    (the reader checks each line alone; a short record keeps the fuzz fast):
    the header, the first steps of two episodes, their episode lines, the end line."""
    folder = tmp_path_factory.mktemp("base")
    config = RunConfig(user="simulated", episodes=2, seed=0, sessions_dir=str(folder))
    parts = Parts(agent=ScriptedAgent(config.task), agent_name="scripted", blind=False, rng=np.random.default_rng(0))
    ticks = itertools.count()
    live = LiveRun(config, parts, record_name="base.jsonl", clock=lambda: 1_800_000_000 + 0.3 * next(ticks))
    live.run_headless()
    lines = live.record_path.read_text(encoding="utf-8").splitlines()
    kinds = [json.loads(line)["type"] for line in lines]
    second = kinds.index("episode") + 1
    kept = [0, *range(1, 4), kinds.index("episode"), *range(second, second + 4), len(lines) - 2, len(lines) - 1]
    assert [kinds[i] for i in kept] == ["header", *["step"] * 3, "episode", *["step"] * 4, "episode", "end"]
    return Lines(lines[i] for i in kept)


class Lines(list):
    """A record's lines, shown short in a failure's report."""

    def __repr__(self) -> str:
        return f"<{len(self)} lines of a record>"


_known: dict = {}


def known_lines(base: list[str]) -> Known:
    if not _known:
        _known["base"] = Known([json.loads(line) for line in base])
    return _known["base"]


# --- what is fed in -------------------------------------------------------------------

numbers = st.one_of(st.integers(-3, 12), st.integers(), st.floats(allow_nan=True, allow_infinity=True))
leaves = st.one_of(st.none(), st.booleans(), numbers, st.text(max_size=8))
values = st.recursive(leaves, lambda inner: st.one_of(st.lists(inner, max_size=4),
                                                      st.dictionaries(st.text(max_size=4), inner, max_size=3)),
                      max_leaves=5)
#: Faces that are not 68 points of two finite numbers: ragged, short, of strings, NaN.
bad_faces = st.one_of(
    st.just("hello"), st.just([[1]] * 68), st.lists(st.lists(numbers, min_size=2, max_size=2), max_size=70),
    st.just([[float("nan"), 1.0]] * 68), st.just([["a", "b"]] * 68), st.just([[1, 2, 3]] * 68), values)
FIELDS = ("type", "time", "episode", "step", "object", "grip", "position", "action", "action_name", "available",
          "reward", "pressed", "value", "td_error", "landmarks", "face_present", "terminated", "truncated",
          "steps", "presses", "wrong_trips", "turned_back_before_press", "agent", "complete", "task", "episodes")


@st.composite
def mutation(draw, lines: int):
    """One change to one line: ``(index, kind, argument)``."""
    index = draw(st.integers(0, lines - 1))
    kind = draw(st.sampled_from(("set", "set", "set", "face", "action", "delete", "torn", "bom", "binary",
                                 "duplicate", "blank", "nonobject")))
    if kind == "set":
        return index, kind, (draw(st.sampled_from(FIELDS)), draw(values))
    if kind == "face":
        return index, kind, draw(bad_faces)
    if kind == "action":
        return index, kind, draw(st.integers(-2, 200))
    if kind == "delete":
        return index, kind, draw(st.sampled_from(FIELDS))
    if kind == "torn":
        return index, kind, draw(st.floats(0, 1))
    if kind == "binary":
        return index, kind, draw(st.binary(min_size=1, max_size=40))
    if kind == "nonobject":
        return index, kind, draw(st.one_of(leaves, st.lists(leaves, max_size=3)))
    return index, kind, None


def mutated(lines: list[str], changes) -> bytes:
    """The record's bytes after ``changes``."""
    out: list[bytes] = [line.encode() for line in lines]
    for index, kind, arg in changes:
        index = min(index, len(out) - 1)
        try:
            entry = json.loads(out[index])
        except ValueError:
            entry = None
        if kind in ("set", "face", "action", "delete") and isinstance(entry, dict):
            if kind == "set":
                entry[arg[0]] = arg[1]
            elif kind == "face":
                entry["landmarks"] = arg
            elif kind == "action":
                entry["action"] = arg
            else:
                entry.pop(arg, None)
            out[index] = json.dumps(entry).encode()  # NaN and Infinity as Python writes them
        elif kind == "torn":
            out[index] = out[index][: int(len(out[index]) * arg)]
        elif kind == "bom":
            out[index] = b"\xef\xbb\xbf" + out[index]
        elif kind == "binary":
            out[index] = arg.replace(b"\n", b"\x00")
        elif kind == "duplicate":
            out.insert(index, out[index])
        elif kind == "blank":
            out[index] = b""
        elif kind == "nonobject":
            out[index] = json.dumps(arg).encode()
    return b"\n".join(out) + b"\n"


# --- what is run on it ------------------------------------------------------------


class Known:
    """The base record's lines and faces, checked against the schema and
    drawn once (by the test of the issue's records): the fuzz leaves them out
    (the schema's validator takes 10 ms a step line, a face 4 ms to draw)."""

    def __init__(self, lines: list[dict] = ()) -> None:
        self.lines = {json.dumps(line.get("time", line.get("type"))) + json.dumps(line.get("episode")): line
                      for line in lines}
        self.faces = {_face(line.get("landmarks")) for line in lines}

    def __contains__(self, line: dict) -> bool:
        key = json.dumps(line.get("time", line.get("type"))) + json.dumps(line.get("episode"))
        return self.lines.get(key) == line


def _face(points) -> tuple | None:
    return None if points is None else tuple(map(tuple, points))


#: The replay's panels, made once (a widget takes 0.3 ms to make), drawn outside an app.
VIEWS = TaskView(), FaceView()


def read_as_every_reader_does(path: Path, known: Known = Known(), render: bool = False) -> None:
    """report, replay and study report on one record; raises only what the
    test counts as a crash. ``known``: what needs no checking again;
    ``render``: the report's tables printed too (12 ms), the study reader run too."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            record = read_session(path)
        except ValueError as error:  # not a record at all: refused in one line naming the file
            assert str(error).startswith(str(path)) and "\n" not in str(error)
            return
    # every bad line named once; every other line kept
    named = [int(re.match(rf"{re.escape(str(path))}:(\d+): ", p)[1]) for p in record.problems]
    assert len(named) == len(set(named)), record.problems
    lines = path.read_bytes().decode("utf-8", errors="replace").split("\n")
    total = len(lines) - (lines[-1] == "")
    assert 1 + len(record.steps) + len(record.episodes) + (record.end is not None) + len(named) == total
    for kind, kept in (("step", record.steps), ("episode", record.episodes), ("end", [record.end] if record.end else [])):
        for line in kept:
            if line in known:
                continue
            errors = [e.message for e in RELAXED[kind].iter_errors(line)]
            assert not errors and check_line(line, record.header) is None, (line, errors)
    # report (the table, the episode table, --json)
    summary = session_summary(record)
    json.dumps(summary)
    tables = report_table([summary], width=100), episode_table(record)  # their cells are made here
    if render:
        Console(file=io.StringIO(), width=100).print(*tables)
    # study report (its reader is read_session: run again only with render, 3 ms)
    study_record = study_read(path) if render else record
    if study_record is not None:
        session_measures(study_record.episodes)
    _episodes_in(path)
    # replay: every step as the screen shows it
    try:
        replay = Replay(record)
    except ValueError as error:  # a record it cannot draw, said in one line
        assert str(error).startswith(str(path)) and "\n" not in str(error)
        return
    task_view, face_view = VIEWS
    drawn = record.header in known  # its known steps are drawn as the base record's were
    for cursor in range(len(replay.steps) + 1):
        replay.cursor = cursor
        replay.elapsed(), replay.end_text(), replay.episode_target(1), replay.episode_target(-1)
        if drawn and replay.step is not None and replay.step in known:
            continue
        task_view.state = task_state(replay, paused=True)
        task_view.build_text(Size(60, 7))
        points, status = face_shown(replay)
        if _face(points) in known.faces:
            continue
        face_view.show(points, status)
        if face_view.points is not None:
            face_view.build_text(Size(26, 10))
        if replay.step is not None and replay.plotted(replay.step):
            _yticks(min(-1.0, replay.step["value"]), max(0.5, replay.step["td_error"]))
    _ticks(1, replay.episodes, 8)


def fresh(path: Path) -> Path:
    """``path`` with no file there: each example writes a new file rather than
    truncating the last one's (tmp_path is shared by a test's examples), as
    ext4 (auto_da_alloc) flushes a file truncated and rewritten when it is
    closed: 1.5 ms a record or more under load, half of the fuzz's time."""
    path.unlink(missing_ok=True)
    return path


#: Mutated records a hypothesis example reads (hypothesis' own cost is an example's, not a record's),
#: and the examples: 2000 records in all (FUZZ_EXAMPLES to change it).
RECORDS = 4
EXAMPLES = int(os.environ.get("FUZZ_EXAMPLES", 2000 // RECORDS))
LINES = 11  # the base record's


@settings(max_examples=EXAMPLES, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(records=st.lists(st.lists(mutation(LINES), min_size=1, max_size=3), min_size=RECORDS, max_size=RECORDS))
def test_mutated_records_never_crash_a_reader(base, tmp_path, records):
    assert len(base) == LINES
    for number, changes in enumerate(records):
        path = tmp_path / f"fuzzed{number}.jsonl"
        fresh(path).write_bytes(mutated(base, changes))
        read_as_every_reader_does(path, known_lines(base))


def test_the_issues_records_are_read_to_their_good_lines(base, tmp_path):
    """The issue's: ``"landmarks": "hello"``, a ragged face and ``"action": 99``, each named."""
    steps = [i for i, line in enumerate(base) if '"type":"step"' in line]
    bad = {steps[3]: ("face", "hello"), steps[4]: ("face", [[1]] * 68), steps[5]: ("action", 99)}
    path = tmp_path / "bad.jsonl"
    path.write_bytes(mutated(base, [(i, kind, arg) for i, (kind, arg) in bad.items()]))
    with pytest.warns(UserWarning) as caught:
        record = read_session(path)
    assert [str(w.message) for w in caught] == [
        f"{path}:{steps[3] + 1}: skipped a line: the step's 'landmarks' is \"hello\", expected 68 points or null",
        f"{path}:{steps[4] + 1}: skipped a line: the step's 'landmarks' is [[1], [1], [1], [1], [1], [1], [1], [1]…, "
        "expected 68 points or null",
        f"{path}:{steps[5] + 1}: skipped a line: the step's 'action' is 99, expected 0 to 5 in this record's task",
    ]
    assert len(record.steps) == len(steps) - 3
    read_as_every_reader_does(path, render=True)


# --- a pilot's results.json ---------------------------------------------------------


@pytest.fixture(scope="module")
def results_json() -> dict:
    return run_pilot(PilotConfig("transfer", users=2, episodes=2, max_steps=60)).to_json()


def _paths(node, at=()):
    """Every place in a JSON value: a path of keys and indexes."""
    yield at
    if isinstance(node, dict):
        for key, value in node.items():
            yield from _paths(value, (*at, key))
    elif isinstance(node, list):
        for i, value in enumerate(node):
            yield from _paths(value, (*at, i))


@settings(max_examples=150, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(data=st.data())
def test_mutated_results_are_read_or_refused_in_one_line(results_json, tmp_path, data):
    results = copy.deepcopy(results_json)
    places = list(_paths(results))[1:]
    for _ in range(data.draw(st.integers(1, 3))):
        place = data.draw(st.sampled_from(places))
        node = results
        try:
            for key in place[:-1]:
                node = node[key]
            node[place[-1]] = data.draw(values)
        except (KeyError, IndexError, TypeError):
            continue  # the place went with an earlier change
    path = tmp_path / "results.json"
    fresh(path).write_text(json.dumps(results), encoding="utf-8")
    try:
        read = read_results(path)
    except ValueError as error:
        assert str(error).startswith(str(path)) and "\n" not in str(error)
        return
    Console(file=io.StringIO(), width=120).print(pilot_table(read, 120))
