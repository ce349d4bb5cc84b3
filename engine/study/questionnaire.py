"""The questions a participant answers after each session: the raw NASA-TLX
(six scales, 0 to 100 in steps of 5), Likert items (satisfaction and trust
by default), a blinding check, and optional free text, as the study's
``[questionnaire]`` table sets them; the answers checked, written to the
participant's folder (0600), and read back for the report.

No Textual here: ``tui/screens/questionnaire.py`` shows the items."""

from __future__ import annotations

import json
import re
import time
from dataclasses import dataclass
from pathlib import Path

from ..errors import ConfigError

ANSWERS_FORMAT = "facevalue-study-answers/1"

#: The raw NASA-TLX (Hart 2006): each scale 0 to 100 in steps of 5, its
#: prompt and its ends' words; the raw score is their mean, unweighted.
TLX = (
    ("tlx_mental", "Mental demand: how mentally demanding was the task?", "very low", "very high"),
    ("tlx_physical", "Physical demand: how physically demanding was the task?", "very low", "very high"),
    ("tlx_temporal", "Temporal demand: how hurried or rushed was the pace of the task?", "very low", "very high"),
    ("tlx_performance", "Performance: how successful were you in accomplishing what you were asked to do?",
     "perfect", "failure"),
    ("tlx_effort", "Effort: how hard did you have to work to accomplish your level of performance?",
     "very low", "very high"),
    ("tlx_frustration", "Frustration: how insecure, discouraged, irritated, stressed and annoyed were you?",
     "very low", "very high"),
)
TLX_RAW = "tlx_raw"
DEFAULT_LIKERT = (
    ("satisfaction", "I was satisfied with how this session's agent worked with me."),
    ("trust", "I trusted this session's agent to do what I wanted."),
)
BLINDING = "blinding_check"
BLINDING_PROMPT = "Which condition do you think learned from your face? Did this session's agent?"
BLINDING_OPTIONS = ("yes", "no", "don't know")
FREE_TEXT = "comment"
FREE_TEXT_PROMPT = "Anything else you would like to tell us about this session? (optional)"
#: Free text is cut at this many characters.
TEXT_LIMIT = 2000
_ID = re.compile(r"[a-z][a-z0-9_]{0,31}")


@dataclass(frozen=True)
class Item:
    """One question: ``kind`` scale (whole numbers ``low`` to ``high`` in
    ``step``s, ``anchors`` at the ends), choice (one of ``options``) or text."""

    id: str
    instrument: str  # nasa_tlx, likert, blinding_check, free_text
    kind: str
    prompt: str
    low: int = 0
    high: int = 0
    step: int = 1
    anchors: tuple[str, str] = ("", "")
    options: tuple[str, ...] = ()

    @property
    def expected(self) -> str:
        if self.kind == "scale":
            steps = f" in steps of {self.step}" if self.step != 1 else ""
            return f"a whole number from {self.low} to {self.high}{steps}"
        if self.kind == "choice":
            return "one of " + ", ".join(repr(o) for o in self.options)
        return f"some text (at most {TEXT_LIMIT} characters)"

    def check(self, value, where: str):
        """``value`` as stored, or ``ValueError`` naming it and what was expected
        (``None``: not answered, which is always allowed)."""
        if value is None:
            return None
        if self.kind == "scale":
            if type(value) is not int or not self.low <= value <= self.high or (value - self.low) % self.step:
                raise ValueError(f"{where}{self.id} is {value!r}: expected {self.expected}")
        elif self.kind == "choice":
            if value not in self.options:
                raise ValueError(f"{where}{self.id} is {value!r}: expected {self.expected}")
        elif not isinstance(value, str) or len(value) > TEXT_LIMIT:
            raise ValueError(f"{where}{self.id} is {str(value)[:40]!r}: expected {self.expected}")
        return value

    def to_json(self) -> dict:
        out = {"id": self.id, "instrument": self.instrument, "kind": self.kind, "prompt": self.prompt}
        if self.kind == "scale":
            out.update(low=self.low, high=self.high, step=self.step, anchors=list(self.anchors))
        if self.kind == "choice":
            out.update(options=list(self.options))
        return out


@dataclass(frozen=True)
class Questionnaire:
    items: tuple[Item, ...]

    @property
    def ids(self) -> tuple[str, ...]:
        return tuple(i.id for i in self.items)

    @property
    def has_tlx(self) -> bool:
        return any(i.instrument == "nasa_tlx" for i in self.items)

    def measures(self) -> dict[str, str]:
        """What the report compares, with its words: the raw TLX and each scale."""
        out = {TLX_RAW: "raw NASA-TLX (0-100, the six scales' mean)"} if self.has_tlx else {}
        for i in self.items:
            if i.kind == "scale":
                out[i.id] = (f"TLX {i.id.removeprefix('tlx_')} (0-100)" if i.instrument == "nasa_tlx"
                             else f"{i.id} ({i.low}-{i.high})")
        return out

    def check(self, answers, source: str) -> dict:
        """``answers`` (item id → value) checked: every id known, every value
        as its item expects; ``ValueError`` naming ``source``, the item and
        the value. Items left out are not answered (``None``)."""
        if not isinstance(answers, dict):
            raise ValueError(f"{source}: expected a table of answers (item = value), got {type(answers).__name__}")
        for key in answers:
            if key not in self.ids:
                raise ValueError(f"{source}: {key!r} is not a question of this study; expected one of "
                                 f"{', '.join(self.ids)}")
        return {i.id: i.check(answers.get(i.id), f"{source}: ") for i in self.items}

    def scores(self, answers: dict) -> dict[str, float | None]:
        """The measures of one session's answers: each scale's value, and the
        raw TLX when all six TLX scales were answered (else ``None``)."""
        out: dict[str, float | None] = {}
        if self.has_tlx:
            tlx = [answers.get(i.id) for i in self.items if i.instrument == "nasa_tlx"]
            out[TLX_RAW] = sum(tlx) / len(tlx) if None not in tlx else None
        for i in self.items:
            if i.kind == "scale":
                out[i.id] = answers.get(i.id)
        return out

    def to_json(self) -> list[dict]:
        return [i.to_json() for i in self.items]


def _text(table: dict, key: str, default: str) -> str:
    value = table.get(key, default)
    if not isinstance(value, str) or not value.strip():
        raise ConfigError(f"questionnaire.{key}", f"is {value!r}: expected some text")
    return " ".join(value.split())


def _bool(table: dict, key: str, default: bool) -> bool:
    value = table.get(key, default)
    if type(value) is not bool:
        raise ConfigError(f"questionnaire.{key}", f"is {value!r}: expected true or false")
    return value


def parse_questionnaire(table) -> Questionnaire | None:
    """The config's ``[questionnaire]`` table (``None`` when it is absent:
    the default questionnaire), checked; ``None`` with ``enabled = false``."""
    if table is None:
        table = {}
    if not isinstance(table, dict):
        raise ConfigError("questionnaire", f"is {table!r}: expected a table [questionnaire]")
    known = ("enabled", "nasa_tlx", "likert", "blinding_check", "blinding_prompt", "free_text", "free_text_prompt")
    for key in table:
        if key not in known:
            raise ConfigError(f"questionnaire.{key}", f": not a setting; expected one of {', '.join(known)}")
    if not _bool(table, "enabled", True):
        return None
    items: list[Item] = []
    if _bool(table, "nasa_tlx", True):
        items += [Item(id_, "nasa_tlx", "scale", prompt, 0, 100, 5, (low, high)) for id_, prompt, low, high in TLX]
    likert = table.get("likert")
    if likert is None:
        likert = [{"id": id_, "text": text} for id_, text in DEFAULT_LIKERT]
    if not isinstance(likert, list) or not all(isinstance(x, dict) for x in likert):
        raise ConfigError("questionnaire.likert", f"is {likert!r}: expected [[questionnaire.likert]] tables, each "
                          'with id = "satisfaction" and text = "I was satisfied ..."')
    for n, given in enumerate(likert, start=1):
        where = f"questionnaire.likert[{n}]"
        for key in given:
            if key not in ("id", "text", "points", "low", "high"):
                raise ConfigError(f"{where}.{key}", ": not a setting; expected one of id, text, points, low, high")
        id_ = given.get("id")
        if not isinstance(id_, str) or not _ID.fullmatch(id_):
            raise ConfigError(f"{where}.id", f"is {id_!r}: expected a short name such as \"satisfaction\" "
                              "(lower-case letters, digits and _, a letter first)")
        if id_ in {i.id for i in items} | {TLX_RAW, BLINDING, FREE_TEXT}:
            raise ConfigError(f"{where}.id", f"is {id_!r} again: expected a name of its own")
        text = given.get("text")
        if not isinstance(text, str) or not text.strip():
            raise ConfigError(f"{where}.text", f"is {text!r}: expected the statement the participant rates")
        points = given.get("points", 7)
        if type(points) is not int or not 2 <= points <= 11:
            raise ConfigError(f"{where}.points", f"is {points!r}: expected a whole number from 2 to 11")
        anchors = []
        for key, default in (("low", "strongly disagree"), ("high", "strongly agree")):
            word = given.get(key, default)
            if not isinstance(word, str) or not word.strip():
                raise ConfigError(f"{where}.{key}", f"is {word!r}: expected the words at that end of the scale")
            anchors.append(word.strip())
        items.append(Item(id_, "likert", "scale", " ".join(text.split()), 1, points, 1, tuple(anchors)))
    if _bool(table, "blinding_check", True):
        items.append(Item(BLINDING, "blinding_check", "choice", _text(table, "blinding_prompt", BLINDING_PROMPT),
                          options=BLINDING_OPTIONS))
    if _bool(table, "free_text", True):
        items.append(Item(FREE_TEXT, "free_text", "text", _text(table, "free_text_prompt", FREE_TEXT_PROMPT)))
    if not items:
        raise ConfigError("questionnaire", "has no questions: expected one, or enabled = false")
    return Questionnaire(tuple(items))


def read_answers_file(path: Path | str, questionnaire: Questionnaire) -> dict:
    """A ``--answers FILE`` (TOML, or JSON for a ``.json``): a table of item
    id = value, checked against ``questionnaire``; ``ValueError`` names the
    file, the item and the value."""
    import tomllib

    path = Path(path)
    source = f"--answers {path}"
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as error:
        raise ValueError(f"{source}: cannot read it ({getattr(error, 'strerror', None) or error})") from None
    try:
        data = json.loads(text) if path.suffix == ".json" else tomllib.loads(text)
    except ValueError as error:
        kind = "JSON" if path.suffix == ".json" else "TOML (or a .json file)"
        raise ValueError(f"{source}: not {kind} ({error})") from None
    return questionnaire.check(data, source)


def answers_path(record: Path) -> Path:
    """Where a session record's answers go: beside it, ``…-answers.json``."""
    record = Path(record)
    return record.with_name(f"{record.stem}-answers.json")


def write_answers(record: Path, answers: dict, questionnaire: Questionnaire, source: str) -> Path:
    """The checked ``answers`` of the session ``record`` holds, 0600, beside
    it. ``source``: who gave them (``participant``, or ``--answers FILE``)."""
    from .sealed import write_private

    answers = questionnaire.check(answers, source)
    path = answers_path(record)
    write_private(path, (json.dumps({"format": ANSWERS_FORMAT, "record": Path(record).name, "source": source,
                                     "time": round(time.time(), 3), "answers": answers}) + "\n").encode())
    return path


def read_answers(record: Path, questionnaire: Questionnaire) -> dict | None:
    """The answers given after the session ``record`` holds, or ``None`` (none
    given, or a file that is not answers: left out of the report)."""
    path = answers_path(record)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        if data.get("format") != ANSWERS_FORMAT:
            return None
        return questionnaire.check(data["answers"], str(path))
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return None
