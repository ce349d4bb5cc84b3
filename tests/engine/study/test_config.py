"""A study's config: the default study, and one clear line for each bad field."""

from __future__ import annotations

import pytest

from facevalue.engine.errors import ConfigError
from facevalue.engine.study.config import DEFAULT_CONFIG, Condition, parse_config

SMALL = """
[[conditions]]
agent = "face-sarsa"
[[conditions]]
agent = "task-sarsa"
"""


def test_the_default_study_is_face_sarsa_against_task_sarsa_tuned_at_four_grips_infinite():
    c = parse_config(DEFAULT_CONFIG)
    assert c.conditions == (Condition("face-sarsa", "tuned"), Condition("task-sarsa", "tuned"))
    assert (c.grips, c.objects, c.episodes, c.step_seconds, c.order) == (4, None, 15, 0.3, "balanced")
    assert c.camera == 0 and c.population == "default"
    assert "68" in c.consent and c.instructions


def test_what_a_config_leaves_out_is_the_default_study():
    c = parse_config(SMALL)
    assert (c.grips, c.objects, c.episodes, c.step_seconds) == (4, None, 15, 0.3)
    # without [text], the consent still says what the camera does and what is kept
    default = parse_config(DEFAULT_CONFIG)
    assert (c.consent, c.instructions) == (default.consent, default.instructions)
    assert "camera watches your face" in c.consent and "never an image" in c.consent


def test_a_number_of_objects_a_video_for_the_camera_and_three_conditions():
    c = parse_config(SMALL.replace("[[conditions]]\nagent = \"task-sarsa\"",
                                   "[[conditions]]\nagent = \"task-sarsa\"\n[[conditions]]\nagent = \"face-sarsa\"\n"
                                   "variant = \"thesis\"")
                     + '[task]\nobjects = 3\n[study]\ncamera = "clip.mp4"\norder = "random"\n')
    assert c.objects == 3 and c.camera == "clip.mp4" and c.order == "random"
    assert c.conditions[2] == Condition("face-sarsa", "thesis")


@pytest.mark.parametrize("text, field, says", [
    ("[study]\nepisodes = 0\n", "study.episodes", "expected a whole number from 1 to 1000"),
    ("[study]\nepisodes = 2.5\n", "study.episodes", "is 2.5"),
    ("[study]\nstep_seconds = 0\n", "study.step_seconds", "0.01 to 10"),
    ("[study]\norder = \"by hand\"\n", "study.order", "balanced, random"),
    ("[study]\ncolour = 1\n", "study.colour", "not a setting"),
    ("[task]\ngrips = 10\n", "task.grips", "from 1 to 9"),
    ("[task]\nobjects = \"many\"\n", "task.objects", "\"infinite\""),
    ("[simulated]\npopulation = \"nobody\"\n", "simulated.population", "default, clean"),
    ("[text]\nconsent = \"\"\n", "text.consent", "expected some text"),
    ("[[conditions]]\nagent = \"face-sarsa\"\n", "conditions", "has 1: expected 2"),
    ("[[conditions]]\nagent = \"face-sarsa\"\n[[conditions]]\nagent = \"robot\"\n", "conditions[2].agent",
     "face-sarsa, task-sarsa"),
    ("[[conditions]]\nagent = \"face-sarsa\"\n[[conditions]]\nagent = \"task-sarsa\"\nvariant = \"best\"\n",
     "conditions[2].variant", "thesis, tuned"),
    ("[[conditions]]\nagent = \"face-sarsa\"\n[[conditions]]\nagent = \"face-sarsa\"\n", "conditions[2]",
     "again"),
    ("[[conditions]]\nvariant = \"tuned\"\n[[conditions]]\nagent = \"face-sarsa\"\n", "conditions[1].agent",
     "is missing"),
])
def test_a_bad_field_is_named_in_one_line(text, field, says):
    if "[[conditions]]" not in text:
        text = SMALL + text
    with pytest.raises(ConfigError) as caught:
        parse_config(text)
    message = str(caught.value)
    assert caught.value.field == field and message.startswith(field) and says in message
    assert "\n" not in message


def test_no_conditions_and_bad_toml_are_said_so():
    with pytest.raises(ConfigError, match="conditions is missing"):
        parse_config("[task]\ngrips = 2\n")
    with pytest.raises(ConfigError, match=r"study.toml: not TOML \(") as caught:
        parse_config("[task\n", "study.toml")
    assert "\n" not in str(caught.value)


def test_the_readmes_example_is_the_default_study():
    import dataclasses
    import re
    from pathlib import Path

    readme = (Path(__file__).parents[3] / "README.md").read_text(encoding="utf-8")
    section = readme[readme.index("## Running a study"):]
    example = parse_config(re.search(r"```toml\n(.*?)```", section, re.S)[1])
    default = parse_config(DEFAULT_CONFIG)
    assert dataclasses.replace(example, instructions="", consent="") == \
        dataclasses.replace(default, instructions="", consent="")


# --- issue 26: the questions after each session ----------------------------------------------------------


def test_the_default_questionnaire_is_raw_tlx_satisfaction_trust_a_blinding_check_and_a_comment():
    q = parse_config(SMALL).questionnaire
    assert q == parse_config(DEFAULT_CONFIG).questionnaire  # left out: as the default study has it
    assert q.ids == ("tlx_mental", "tlx_physical", "tlx_temporal", "tlx_performance", "tlx_effort",
                     "tlx_frustration", "satisfaction", "trust", "blinding_check", "comment")
    tlx = [i for i in q.items if i.instrument == "nasa_tlx"]
    assert {(i.low, i.high, i.step) for i in tlx} == {(0, 100, 5)}
    assert {(i.low, i.high) for i in q.items if i.instrument == "likert"} == {(1, 7)}
    (check,) = [i for i in q.items if i.instrument == "blinding_check"]
    assert "learned from your face" in check.prompt and check.options == ("yes", "no", "don't know")
    assert list(q.measures())[:2] == ["tlx_raw", "tlx_mental"]
    answers = q.check({"tlx_mental": 50, "tlx_physical": 0, "tlx_temporal": 100, "tlx_performance": 25,
                       "tlx_effort": 5, "tlx_frustration": 60, "trust": 7}, "x")
    assert answers["satisfaction"] is None and q.scores(answers)["tlx_raw"] == 40.0
    assert q.scores({**answers, "tlx_effort": None})["tlx_raw"] is None  # the raw TLX needs all six
    assert parse_config(SMALL + "[questionnaire]\nenabled = false\n").questionnaire is None


def test_a_questionnaire_of_ones_own():
    q = parse_config(SMALL + '[questionnaire]\nnasa_tlx = false\nfree_text = false\nblinding_prompt = "Face?"\n'
                     '[[questionnaire.likert]]\nid = "fun"\ntext = "It was fun."\npoints = 5\nlow = "no"\n'
                     'high = "yes"\n').questionnaire
    assert q.ids == ("fun", "blinding_check") and q.items[0].anchors == ("no", "yes") and q.items[1].prompt == "Face?"
    assert q.measures() == {"fun": "fun (1-5)"}


@pytest.mark.parametrize("table, message", [
    ("[questionnaire]\nnasa_tlx = 1\n", "questionnaire.nasa_tlx is 1: expected true or false"),
    ("[questionnaire]\nlikert = 3\n", "questionnaire.likert is 3: expected [[questionnaire.likert]] tables"),
    ("[[questionnaire.likert]]\nid = \"Trust me\"\ntext = \"x\"\n", "questionnaire.likert[1].id is 'Trust me': "
     "expected a short name"),
    ("[[questionnaire.likert]]\nid = \"tlx_effort\"\ntext = \"x\"\n", "questionnaire.likert[1].id is "
     "'tlx_effort' again"),
    ("[[questionnaire.likert]]\nid = \"fun\"\ntext = \"x\"\npoints = 12\n", "questionnaire.likert[1].points is 12: "
     "expected a whole number from 2 to 11"),
    ("[[questionnaire.likert]]\nid = \"fun\"\n", "questionnaire.likert[1].text is None: expected the statement"),
    ("[questionnaire]\nscales = 3\n", "questionnaire.scales: not a setting"),
    ("[questionnaire]\nnasa_tlx = false\nblinding_check = false\nfree_text = false\nlikert = []\n",
     "questionnaire has no questions: expected one, or enabled = false"),
])
def test_a_bad_questionnaire_is_one_line_naming_its_field(table, message):
    with pytest.raises(ConfigError) as error:
        parse_config(SMALL + table)
    assert message in str(error.value) and "\n" not in str(error.value)


def test_the_default_plan_is_every_measure_and_a_whole_number_of_latin_squares():
    plan = parse_config(SMALL).plan
    assert plan.participants == 12 and plan.alpha == 0.05 and "no interim analysis" in plan.stopping_rule
    assert plan.measures[:4] == ("total_steps", "presses", "first_five_steps", "last_five_steps")
    assert "tlx_raw" in plan.measures and "trust" in plan.measures
    five = SMALL + "".join(f'[[conditions]]\nagent = "{a}"\n' for a in ("face-ac", "task-ac"))
    five += '[[conditions]]\nagent = "face-sarsa"\nvariant = "thesis"\n'
    assert parse_config(five).plan.participants == 20  # 5 conditions: a Latin square of 10 orders, twice
    assert parse_config(five + '[study]\norder = "random"\n').plan.participants == 12


@pytest.mark.parametrize("table, message", [
    ("[plan]\nparticipants = 1\n", "plan.participants is 1: expected a whole number of participants from 2"),
    ("[plan]\nmeasures = [\"speed\"]\n", "plan.measures has 'speed': expected measures of this study, of total_steps"),
    ("[questionnaire]\nnasa_tlx = false\n[plan]\nmeasures = [\"tlx_raw\"]\n", "plan.measures has 'tlx_raw'"),
    ("[plan]\nmeasures = []\n", "plan.measures is []: expected a list of measures"),
    ("[plan]\nalpha = 5\n", "plan.alpha is 5: expected a significance level between 0 and 1"),
    ("[plan]\nstop = 3\n", "plan.stop: not a setting; expected one of participants"),
])
def test_a_bad_plan_is_one_line_naming_its_field(table, message):
    with pytest.raises(ConfigError) as error:
        parse_config(SMALL + table)
    assert message in str(error.value) and "\n" not in str(error.value)
