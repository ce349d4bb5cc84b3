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
