"""``facevalue bench tui --modalities``: the app measured with the face
panel's lines for the body language (issue 25's "the TUI's p95 does not
grow"), refused as ``run --modalities`` refuses, and named in the JSON.
Speed itself is the bench's to measure, never asserted here."""

from __future__ import annotations

import json

import pytest

from facevalue.tui.cli import main
from facevalue.tui.widgets.channels_view import ChannelsView


@pytest.mark.parametrize("given, said", [
    ("face,nose", "--modalities face,nose: unknown modality 'nose': expected a comma-separated list of face, head, "
                  "gaze, motion, pose, hands"),
    ("head,gaze", "--modalities head,gaze: the face is always read: expected face and others, like face,head"),
    (",", "--modalities ,: no modality in ','"),
])
def test_bench_tui_refuses_modalities_as_run_does(capsys, given, said):
    assert main(["bench", "tui", "--modalities", given]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"facevalue: {said}") and err.count("\n") == 1, err


def _bench(capsys, monkeypatch, *more: str) -> tuple[dict, list[tuple[str, ...]]]:
    """A short bench (its JSON), and the modalities of each face-panel line set it drew."""
    monkeypatch.setenv("TEXTUAL_COLOR_SYSTEM", "truecolor")  # the bench sets it: put back after
    drawn: list[tuple[str, ...]] = []
    build_text = ChannelsView.build_text

    def counted(self, size):
        drawn.append(self.modalities)
        return build_text(self, size)

    monkeypatch.setattr(ChannelsView, "build_text", counted)
    assert main(["bench", "tui", "--steps", "10", "--step-seconds", "0.05", "--size", "80x24", *more]) == 0
    return json.loads(capsys.readouterr().out), drawn


def test_bench_tui_runs_the_face_panel_with_the_modalities_and_names_them(capsys, monkeypatch):
    result, drawn = _bench(capsys, monkeypatch, "--modalities", "gaze,face,head")
    assert result["modalities"] == "face,head,gaze"  # in the registry's order, as run has them
    assert result["steps"] == 10 and result["size"] == "80x24"
    assert drawn and set(drawn) == {("head", "gaze")}


def test_bench_tui_with_the_face_alone_by_default(capsys, monkeypatch):
    result, drawn = _bench(capsys, monkeypatch)
    assert result["modalities"] == "face"
    assert drawn == []  # no panel lines: the app as it was
