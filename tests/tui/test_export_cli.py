"""``facevalue export``: what it writes, and what it refuses in one line
before writing anything."""

from __future__ import annotations

import json
import stat
import sys
from pathlib import Path

import pytest

from facevalue.engine.run.builder import UserSpec
from facevalue.tui.cli import build_parser, main
from tests.engine.run.test_datasets import record


@pytest.fixture(scope="module")
def records(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("sessions")
    record(folder, UserSpec("default", 2, 0), "a.jsonl", episodes=2)
    path = record(folder, UserSpec("default", 1, 0), "b.jsonl", episodes=1)
    with path.open("a", encoding="utf-8") as f:
        f.write('{"type": "episode", "episode": "x", "steps": 3, "presses": 0}\n{"type": "st')
    return folder


def one_line(capsys, *args) -> str:
    assert main(list(args)) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("facevalue: "), err
    return err[0]


def test_the_help_says_the_formats_the_tables_and_the_extra():
    (commands,) = [a.choices for a in build_parser(["export"])._actions if hasattr(a, "choices") and a.choices]
    text = " ".join(commands["export"].format_help().split())
    for said in ("parquet, minari or csv", "facevalue[minari]", "MINARI_DATASETS_PATH=OUT", "OUT/steps", "OUT/episodes", "OUT/sessions", "facevalue[datasets]",
                 "skipped, each named in a warning", "0600"):
        assert said in text


def test_csv_of_a_folder_and_a_file_in_it_reads_each_record_once(records, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["export", str(records), str(records / "a.jsonl"), "--format", "csv", "--out", str(out)]) == 0
    said = capsys.readouterr()
    assert said.out.startswith("exported 2 records (") and "2 lines skipped" in said.out
    assert said.out.rstrip().endswith("steps.csv, episodes.csv, sessions.csv, datapackage.json")
    warnings = said.err.strip().splitlines()
    assert len(warnings) == 2 and all(w.startswith(f"warning: {records / 'b.jsonl'}:") for w in warnings)
    assert "the episode's 'episode' is \"x\"" in warnings[0] and "torn last line" in warnings[1]
    assert stat.S_IMODE(out.stat().st_mode) == 0o700
    assert sorted(p.name for p in out.iterdir()) == ["datapackage.json", "episodes.csv", "sessions.csv", "steps.csv"]
    assert all(stat.S_IMODE(p.stat().st_mode) == 0o600 for p in out.iterdir())
    assert (out / "episodes.csv").read_text().count("\n") == 1 + 3  # the header, 2 + 1 episodes


def test_parquet_by_default(records, tmp_path, capsys):
    pq = pytest.importorskip("pyarrow.parquet")
    assert main(["export", str(records), "--out", str(tmp_path)]) == 0
    assert "steps.parquet, episodes.parquet, sessions.parquet" in capsys.readouterr().out
    sessions = pq.read_table(tmp_path / "sessions.parquet").to_pylist()
    assert [s["skipped_lines"] for s in sessions] == [0, 2]


def test_an_earlier_export_is_kept_unless_force(records, tmp_path, capsys):
    args = ["export", str(records / "a.jsonl"), "--format", "csv", "--out", str(tmp_path)]
    assert main(args) == 0
    before = (tmp_path / "steps.csv").read_bytes()
    said = one_line(capsys, *args[:2], str(records / "b.jsonl"), *args[2:])
    assert said == (f"facevalue: --out {tmp_path}: holds an earlier export (steps.csv, episodes.csv, sessions.csv, "
                    "datapackage.json); expected a new folder, or --force to replace it")
    assert (tmp_path / "steps.csv").read_bytes() == before
    assert main([*args[:2], str(records / "b.jsonl"), *args[2:], "--force"]) == 0
    assert (tmp_path / "steps.csv").read_bytes() != before


def test_a_missing_path_is_one_line_naming_it(tmp_path, capsys):
    out = tmp_path / "out"
    said = one_line(capsys, "export", str(tmp_path / "nothere.jsonl"), "--out", str(out))
    assert said == f"facevalue: {tmp_path / 'nothere.jsonl'}: no such session file or folder"
    assert not out.exists()


def test_a_file_that_is_not_a_record_is_one_line_and_nothing_is_written(records, tmp_path, capsys):
    bad = tmp_path / "notes.jsonl"
    bad.write_text('{"type": "note"}\n', encoding="utf-8")
    out = tmp_path / "out"
    said = one_line(capsys, "export", str(records / "a.jsonl"), str(bad), "--format", "csv", "--out", str(out))
    assert said.startswith(f"facevalue: {bad}:1: expected a facevalue-session/1 header, got ")
    assert said.endswith("; nothing exported (leave it out, or move it)")
    assert not out.exists()  # made for the export, and taken away again: no partial file, no empty folder
    out.mkdir()
    one_line(capsys, "export", str(records / "a.jsonl"), str(bad), "--format", "csv", "--out", str(out))
    assert list(out.iterdir()) == []


def test_an_unknown_format_is_one_line_naming_it(records, tmp_path, capsys):
    said = one_line(capsys, "export", str(records), "--format", "xlsx", "--out", str(tmp_path / "out"))
    assert said == "facevalue: --format xlsx: unknown format; expected parquet, minari or csv"
    assert not (tmp_path / "out").exists()


def test_parquet_without_pyarrow_says_how_to_get_it(records, tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "pyarrow", None)  # import pyarrow raises ImportError
    said = one_line(capsys, "export", str(records), "--out", str(tmp_path / "out"))
    assert said == ("facevalue: --format parquet needs pyarrow, which is not installed: pip install "
                    "'facevalue[datasets]' (or --format csv)")


def test_a_study_folder_points_to_its_participants_records(tmp_path, capsys):
    (tmp_path / "study.json").write_text("{}")
    (tmp_path / "log.jsonl").write_text(json.dumps({"event": "created"}) + "\n")
    said = one_line(capsys, "export", str(tmp_path), "--format", "csv", "--out", str(tmp_path / "out"))
    assert "is a study folder" in said and f"{tmp_path}/participants/P01" in said


def test_minari_writes_the_dataset_and_says_how_to_load_it(records, tmp_path, capsys):
    minari = pytest.importorskip("minari")
    out = tmp_path / "out"
    assert main(["export", str(records), "--format", "minari", "--out", str(out), "--dataset-id", "me/grips-v1"]) == 0
    said = capsys.readouterr()
    steps = sum(line.startswith('{"type":"step"') for p in records.glob("*.jsonl") for line in p.open())
    assert said.out.strip() == (f"exported 2 records (3 whole episodes of {steps} steps) to {out}/me/grips-v1: "
                                f"minari.load_dataset('me/grips-v1') with MINARI_DATASETS_PATH={out}")
    assert len(said.err.strip().splitlines()) == 2  # b.jsonl's two skipped lines
    assert minari.MinariDataset(out / "me" / "grips-v1" / "data").total_episodes == 3
    said = one_line(capsys, "export", str(records), "--format", "minari", "--out", str(out), "--dataset-id",
                    "me/grips-v1")
    assert said == (f"facevalue: --format minari: {out}/me/grips-v1: an earlier dataset me/grips-v1; expected "
                    "another --out or --dataset-id, or --force to replace it")


@pytest.mark.parametrize("dataset_id", ["../up-v0", "no-version", "a//b-v0"])
def test_a_dataset_id_outside_out_or_without_a_version_is_refused(records, tmp_path, capsys, dataset_id):
    said = one_line(capsys, "export", str(records), "--format", "minari", "--out", str(tmp_path / "o"),
                    "--dataset-id", dataset_id)
    assert said.startswith(f"facevalue: --dataset-id {dataset_id}: expected NAMESPACE/NAME-vN")
    assert not (tmp_path / "o").exists()
