"""``PilotResults`` both ways: a real pilot of each experiment comes back
from its JSON form the same, and a results.json cut short or edited by
hand is refused in one line naming the file and the field."""

from __future__ import annotations

import json
import math

import pytest

from facevalue.engine.experiments.catalog import EXPERIMENTS
from facevalue.engine.experiments.json_form import json_ready
from facevalue.engine.experiments.pilot import PilotConfig, run_pilot
from facevalue.engine.experiments.results import PilotResults, read_results


def _run(experiment: str, **options) -> PilotResults:
    return run_pilot(PilotConfig(experiment, **{"users": 2, "episodes": 2, "grips": (2,), "max_steps": 60, **options}))


@pytest.fixture(scope="module")
def pilots() -> dict[str, PilotResults]:
    return {experiment: _run(experiment) for experiment in EXPERIMENTS}


@pytest.mark.parametrize("experiment", list(EXPERIMENTS))
def test_a_pilot_comes_back_from_its_json_the_same(pilots, experiment):
    r = pilots[experiment]
    assert PilotResults.from_json(r.to_json()) == r
    # through the text too: what results.json holds
    assert PilotResults.from_json(json.loads(json.dumps(r.to_json(), allow_nan=False))) == r


@pytest.mark.parametrize("options", [
    {"users": 1},  # every standard deviation and t-test undefined: NaN, null in the JSON
    {"population": "quick,faint"},  # a pooled setting
    {"sensor": "tracker-model"},  # frames tracked
    {"changes": ("wait_steps=2",), "calibrate": False},
])
def test_the_round_trip_holds_for_undefined_statistics_and_every_optional_field(options):
    r = _run("infinite", **options)
    assert PilotResults.from_json(json.loads(json.dumps(r.to_json(), allow_nan=False))) == r
    if options.get("users") == 1:
        s = r.settings[0]
        assert math.isnan(s.t_test.p_value) and math.isnan(s.agents["face-sarsa"].summary.total_steps.std)
        assert r.to_json()["settings"][0]["t_test"]["p_value"] is None


def test_results_are_frozen_and_read_by_attribute(pilots):
    r = pilots["transfer"]
    hans = r.settings[-1]
    assert hans.task == "clever-hans" and hans.answers >= 1 and r.settings[0].answers is None
    assert "answers" in r.to_json()["settings"][-1] and "answers" not in r.to_json()["settings"][0]
    assert r.pair == ("transferred", "fresh") and isinstance(hans.agents["fresh"].total_steps, tuple)
    with pytest.raises(AttributeError):
        r.seed = 1
    # the JSON keeps the fields in the dataclasses' order (workers_lost: absent when no worker was lost)
    assert list(r.to_json()) == [f for f in PilotResults.__dataclass_fields__ if f != "workers_lost"]


# --- a file that is not whole ---------------------------------------------------------------


@pytest.fixture
def written(pilots, tmp_path):
    """``(path, data)``: an infinite pilot's results.json, and its JSON to edit and write again."""
    path = tmp_path / "results.json"
    data = pilots["infinite"].to_json()
    path.write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")
    return path, json.loads(path.read_text(encoding="utf-8"))


def _refusal(path, data) -> str:
    path.write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")
    with pytest.raises(ValueError) as error:
        read_results(path)
    message = str(error.value)
    assert "\n" not in message and message.startswith(f"{path}: ")
    return message.removeprefix(f"{path}: ")


def test_a_whole_file_reads(written, pilots):
    path, _ = written
    assert read_results(path) == pilots["infinite"]
    assert read_results(path.parent) == pilots["infinite"]  # its folder: the same file


def test_a_file_cut_short_is_refused_naming_it(written):
    path, _ = written
    text = path.read_text()
    path.write_text(text[: len(text) // 2])
    with pytest.raises(ValueError, match=rf"^{path}: not a pilot's results \(.*line \d+ column \d+") as error:
        read_results(path)
    assert "\n" not in str(error.value)


def test_a_list_edited_by_hand_is_refused_naming_the_field(written):
    path, data = written
    data["settings"][0]["agents"]["face-sarsa"]["total_steps"][1] = "many"
    assert _refusal(path, data) == "settings[0].agents.face-sarsa.total_steps: expected a list of integers, " \
                                   "got a string at [1]"


@pytest.mark.parametrize("edit, message", [
    (lambda d: d["settings"][0]["agents"]["task-sarsa"].pop("steps_per_episode"),
     "settings[0].agents.task-sarsa.steps_per_episode: missing; expected a list of lists of integers"),
    (lambda d: d["settings"][0]["agents"]["oracle"]["truncated_per_episode"][0].__setitem__(1, 0),
     "settings[0].agents.oracle.truncated_per_episode: expected a list of lists of booleans, got an integer at [0][1]"),
    (lambda d: d["settings"][0]["t_test"].__setitem__("p_value", "0.05"),
     "settings[0].t_test.p_value: expected a number, got a string"),
    (lambda d: d["settings"][0]["agents"]["face-sarsa"]["summary"].__setitem__("total_steps", [300, 20]),
     "settings[0].agents.face-sarsa.summary.total_steps: expected an object, got a list"),
    (lambda d: d["settings"][0]["agents"]["face-sarsa"]["presses"].pop(),
     "settings[0].agents.face-sarsa.presses: expected 2 values (one a user), got 1"),
    (lambda d: d["settings"][0]["agents"]["face-sarsa"]["steps_per_episode"][1].pop(),
     "settings[0].agents.face-sarsa.steps_per_episode: expected 2 lists (one a user) of 2 values (one an episode), "
     "got 2 of [1, 2]"),
    (lambda d: d["settings"][0]["agents"].pop("task-sarsa"), "settings[0].agents: no 'task-sarsa', one of the pair"),
    (lambda d: d["settings"].append({"experiment": "infinite"}), "settings[1].population: missing; expected a string"),
    (lambda d: d.__setitem__("settings", {}), "settings: expected a list of objects, got an object"),
    (lambda d: d.__setitem__("records", [1]), "records: expected a list of strings or null, got an integer at [0]"),
    (lambda d: d.__setitem__("workers", "2"), "workers: expected an integer or null, got a string"),
    (lambda d: d.__setitem__("pair", ["face-sarsa"]), "pair: expected a list of 2 strings, got a list"),
    (lambda d: d["user_models"][1].pop("config"), "user_models[1].config: missing; expected an object"),
    (lambda d: d.pop("settings"), "settings: missing; expected a list of objects"),
    (lambda d: d["settings"][0].__setitem__("task", "counting"),
     "settings[0].task: expected 'grip-selection' or 'clever-hans', got 'counting'"),
    (lambda d: d["settings"][0].__setitem__("task", "clever-hans"),
     "settings[0].answers: missing; expected an integer (a Clever Hans setting's)"),
])
def test_a_field_edited_or_cut_is_refused_naming_it(written, edit, message):
    path, data = written
    edit(data)
    assert _refusal(path, data) == message


def test_a_file_of_another_format_is_refused(written):
    path, data = written
    with pytest.raises(ValueError, match=r"format 'facevalue-pilot/2', expected a pilot's results"):
        PilotResults.from_json({**data, "format": "facevalue-pilot/2"}, str(path))
    with pytest.raises(ValueError, match=r"format 'list'"):
        PilotResults.from_json([data])


def test_null_reads_as_nan_and_extra_keys_are_left_aside(written, pilots):
    path, data = written
    data["settings"][0]["agents"]["face-sarsa"]["summary"]["total_steps"]["std"] = None
    data["note"] = "mine"
    path.write_text(json.dumps(data))
    r = read_results(path)
    assert math.isnan(r.settings[0].agents["face-sarsa"].summary.total_steps.std)
    assert "note" not in r.to_json() and json_ready(r)["settings"][0]["agents"]["face-sarsa"]["summary"][
        "total_steps"]["std"] is None
