"""A study's config (TOML): its conditions, the task, the sessions, the
counterbalancing and the words the participant reads. Every bad value is a
``ConfigError`` naming its field as the file spells it (``task.grips``)."""

from __future__ import annotations

import hashlib
import math
import tomllib
from dataclasses import dataclass

from ..errors import ConfigError
from ..learning.variants import VARIANTS
from ..names import AGENT_NAMES
from ..world.populations import POPULATIONS
from .protocol import Plan, parse_plan
from .questionnaire import Questionnaire, parse_questionnaire

#: The orders a config may ask for: ``balanced``, each order of a Latin
#: square (AB/BA for two) in turn, its rows shuffled in blocks; ``random``,
#: each participant a permutation of their own.
ORDERS = ("balanced", "random")
#: Codes name conditions in everything a participant or a file shows.
CODES = "ABCDEFGH"
#: What the report compares of each session, with the words that say it.
MEASURES = {
    "total_steps": "steps over the whole session",
    "presses": "presses over the whole session",
    "first_five_steps": "steps in the first five episodes",
    "last_five_steps": "steps in the last five episodes",
}

DEFAULT_CONFIG = '''\
# A facevalue study (facevalue study new DIR --config THIS_FILE).
# Each participant works with every condition, one session each, in an
# order drawn for them; records name a condition by its code (A, B, ...)
# only, and which code is which agent is kept in the study folder's
# allocation.json until `facevalue study report DIR --unblind`.

[study]
title = "Face valuing: does an agent learn faster from your face?"
episodes = 15          # episodes per session
step_seconds = 0.3     # seconds between the agent's steps (the thesis' 0.3)
camera = "0"           # a camera index, or a video file or image folder
order = "balanced"     # balanced (a Latin square; AB/BA for two) or random

[task]
grips = 4              # 1 to 9
objects = "infinite"   # a number of objects, or "infinite": a new one every episode

# Two or more conditions: an agent (face-sarsa, task-sarsa, face-ac,
# task-ac) and its settings (tuned, tuned-faint-wait, tuned-flipping-say, tuned-body, tuned-face-always, tuned-learned-wait, tuned-fixed-wait, tuned-on-default or thesis).
[[conditions]]
agent = "face-sarsa"
variant = "tuned"

[[conditions]]
agent = "task-sarsa"
variant = "tuned"

[simulated]
population = "default"  # who a simulated participant is (--user simulated)

# The questions after each session (shown before the end screen). Every
# setting may be left out; enabled = false asks nothing.
[questionnaire]
nasa_tlx = true        # the raw NASA-TLX: six scales, 0 to 100 in steps of 5
blinding_check = true  # "Which condition do you think learned from your face?" yes / no / don't know
free_text = true       # an optional comment

[[questionnaire.likert]]  # 1 to points (7), strongly disagree to strongly agree
id = "satisfaction"
text = "I was satisfied with how this session's agent worked with me."

[[questionnaire.likert]]
id = "trust"
text = "I trusted this session's agent to do what I wanted."

# The analysis plan, recorded by study new in protocol.json (the protocol
# lock); the report says where the data deviate from it.
[plan]
participants = 12      # the planned N: participants with every session complete
stopping_rule = "stop when the planned number of participants have completed every session; no interim analysis, no stopping early for an effect"
alpha = 0.05
# measures = ["total_steps", "presses"]   # the planned measures (default: every one the report gives)

[text]
instructions = """
An agent carries a grip from the station to the object. When it does
something you do not want, press space. You will work with it for a few
minutes, in two sessions with a short break between them.
"""
consent = """
The camera watches your face while you work. Only the positions of 68
points on your face are kept, never an image, on this computer only,
under a pseudonym. You may stop at any time with q, and ask for your
data to be deleted (facevalue study forget).
"""
'''


@dataclass(frozen=True)
class Condition:
    agent: str
    variant: str

    @property
    def label(self) -> str:
        return f"{self.agent} ({self.variant})"


@dataclass(frozen=True)
class StudyConfig:
    title: str
    conditions: tuple[Condition, ...]
    grips: int
    #: ``None``: a new object every episode.
    objects: int | None
    episodes: int
    step_seconds: float
    camera: int | str
    order: str
    population: str
    instructions: str
    consent: str
    #: The questions after each session; ``None``: none (``enabled = false``).
    questionnaire: Questionnaire | None = None
    #: The analysis plan (``[plan]``), which ``study new`` locks in protocol.json.
    plan: Plan | None = None


def _table(data: dict, name: str) -> dict:
    value = data.get(name, {})
    if not isinstance(value, dict):
        raise ConfigError(name, f"is {value!r}: expected a table [{name}]")
    return value


def _check_keys(table: dict, where: str, known: tuple[str, ...]) -> None:
    for key in table:
        if key not in known:
            name = f"{where}.{key}" if where else key
            raise ConfigError(name, f": not a setting; expected one of {', '.join(known)}")


def _int(table: dict, where: str, key: str, default: int, low: int, high: int) -> int:
    value = table.get(key, default)
    if type(value) is not int or not low <= value <= high:
        raise ConfigError(f"{where}.{key}", f"is {value!r}: expected a whole number from {low} to {high}")
    return value


def _text(table: dict, where: str, key: str, default: str) -> str:
    value = table.get(key, default)
    if not isinstance(value, str) or not value.strip():
        raise ConfigError(f"{where}.{key}", f"is {value!r}: expected some text")
    return value.strip()


def _choice(table: dict, where: str, key: str, default: str, choices: tuple[str, ...]) -> str:
    value = table.get(key, default)
    if value not in choices:
        raise ConfigError(f"{where}.{key}", f"is {value!r}: expected one of {', '.join(choices)}")
    return value


def _conditions(data: dict) -> tuple[Condition, ...]:
    given = data.get("conditions")
    if not isinstance(given, list) or not all(isinstance(c, dict) for c in given):
        raise ConfigError("conditions", "is missing: expected two or more [[conditions]] tables, "
                          'each with agent = "face-sarsa" (or another) and variant = "tuned"')
    if not 2 <= len(given) <= len(CODES):
        raise ConfigError("conditions", f"has {len(given)}: expected 2 to {len(CODES)} [[conditions]]")
    conditions = []
    for i, table in enumerate(given, start=1):
        where = f"conditions[{i}]"
        _check_keys(table, where, ("agent", "variant"))
        if "agent" not in table:
            raise ConfigError(f"{where}.agent", f"is missing: expected one of {', '.join(AGENT_NAMES)}")
        conditions.append(Condition(_choice(table, where, "agent", "", AGENT_NAMES),
                                    _choice(table, where, "variant", "tuned", tuple(VARIANTS))))
    for i, condition in enumerate(conditions, start=1):
        if condition in conditions[: i - 1]:
            raise ConfigError(f"conditions[{i}]", f"is {condition.label} again: expected each condition once")
    return tuple(conditions)


def _camera(study: dict) -> int | str:
    value = study.get("camera", "0")
    if type(value) is int and value >= 0:
        return value
    if not isinstance(value, str) or not value.strip():
        raise ConfigError("study.camera", f"is {value!r}: expected a camera index such as \"0\", or a video file")
    value = value.strip()
    return int(value) if value.isdigit() else value


def _default_text(key: str) -> str:
    """The default study's words: a config without ``[text]`` still tells
    the participant of the camera and of what is kept."""
    return tomllib.loads(DEFAULT_CONFIG)["text"][key].strip()


def parse_config(text: str, source: str = "the config") -> StudyConfig:
    """The study ``text`` (TOML) says, checked. ``source`` names it in a syntax error."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise ConfigError(source, f": not TOML ({error})") from None
    _check_keys(data, "", ("study", "task", "conditions", "simulated", "text", "questionnaire", "plan"))
    study, task, simulated, words = (_table(data, name) for name in ("study", "task", "simulated", "text"))
    _check_keys(study, "study", ("title", "episodes", "step_seconds", "camera", "order"))
    _check_keys(task, "task", ("grips", "objects"))
    _check_keys(simulated, "simulated", ("population",))
    _check_keys(words, "text", ("instructions", "consent"))
    objects = task.get("objects", "infinite")
    if objects != "infinite" and (type(objects) is not int or objects < 1):
        raise ConfigError("task.objects", f"is {objects!r}: expected a number of objects (1 or more) or \"infinite\"")
    step_seconds = study.get("step_seconds", 0.3)
    if type(step_seconds) not in (int, float) or not math.isfinite(step_seconds) or not 0.01 <= step_seconds <= 10:
        raise ConfigError("study.step_seconds", f"is {step_seconds!r}: expected 0.01 to 10 seconds (the thesis used 0.3)")
    conditions = _conditions(data)
    order = _choice(study, "study", "order", "balanced", ORDERS)
    questionnaire = parse_questionnaire(data.get("questionnaire"))
    k = len(conditions)
    rows = (k if k % 2 == 0 else 2 * k) if order == "balanced" else 1  # the Latin square's (allocation.py)
    available = (*MEASURES, *(questionnaire.measures() if questionnaire else ()))
    return StudyConfig(
        title=_text(study, "study", "title", "facevalue study"),
        conditions=conditions,
        grips=_int(task, "task", "grips", 4, 1, 9),
        objects=None if objects == "infinite" else objects,
        episodes=_int(study, "study", "episodes", 15, 1, 1000),
        step_seconds=float(step_seconds),
        camera=_camera(study),
        order=order,
        population=_choice(simulated, "simulated", "population", "default", tuple(POPULATIONS)),
        instructions=_text(words, "text", "instructions", _default_text("instructions")),
        consent=_text(words, "text", "consent", _default_text("consent")),
        questionnaire=questionnaire,
        plan=parse_plan(data.get("plan"), available, rows),
    )


def config_hash(text: str) -> str:
    """The config file's SHA-256: a study refuses to run once its config has changed."""
    return hashlib.sha256(text.encode("utf-8")).hexdigest()
