"""The codebook of a study's tables (``study report --csv OUT``): every
column of ``episodes.csv``, ``sessions.csv`` and ``answers.csv``, its type,
units, what it means, and its levels where it has a fixed set, written
beside them as ``codebook.json`` (for programs) and ``codebook.md`` (for
people). Types: ``integer``, ``number``, ``string``, ``boolean`` (written
``true`` or ``false``; ``true_values`` and ``false_values`` say so). An
empty cell is a missing value; ``missing`` says when there is one.

Format 2: format 1 wrote the booleans 0 or 1."""

from __future__ import annotations

import json

from .config import CODES, StudyConfig
from .folder import ENDINGS

CODEBOOK_FORMAT = "facevalue-study-codebook/2"
#: How a boolean cell is written.
TRUE, FALSE = "true", "false"
STATUSES = ("complete", "incomplete", "skipped", "to do")

#: name → (type, units, description, missing): shared by the tables.
_ATTEMPT = {
    "participant": ("string", "", "the participant's pseudonym", ""),
    "session": ("integer", "place in the order", "the session's place in the participant's order, from 1", ""),
    "condition": ("string", "", "the condition's code (blind: which agent it is, is in the allocation)", ""),
    "agent": ("string", "", "the condition's agent and its settings", "empty unless the report was unblinded"),
    "attempt": ("integer", "", "the attempt at the session, from 1 (a quit or killed one is repeated)", ""),
    "complete": ("boolean", "", "the attempt did every episode of the session", ""),
    "in_report": ("boolean", "", "the report's comparisons read this row: the session's first complete attempt, "
                  "of a participant with at least two conditions complete", ""),
    "user": ("string", "", "who it was: webcam (a person on the study's camera) or simulated (--user simulated)",
             "empty for attempts logged before this was"),
    "camera": ("string", "", "the camera a person worked on", "empty for a simulated user"),
    "started": ("number", "seconds since 1970-01-01 UTC (Unix time)", "when the participant agreed to the session",
                "empty when the log does not say"),
    "seconds": ("number", "seconds", "from agreeing to the attempt's end",
                "empty for an attempt killed outright (no end logged) or still running"),
    "ended": ("string", "", "how the attempt ended: done (every episode), quit, killed (by a signal, or outright: "
              "no end logged), running", ""),
    "session_status": ("string", "", "the session's status over all its attempts", ""),
}
_EPISODE = {
    "episode": ("integer", "", "the episode, from 0", ""),
    "object": ("integer", "", "the object the grip was carried to (its index)", "empty when the task has none"),
    "steps": ("integer", "steps", "the agent's steps in the episode (a perfect agent takes the task's perfect steps)", ""),
    "presses": ("integer", "presses", "the participant's presses (\"I do not want that\") in the episode", ""),
    "wrong_trips": ("integer", "trips", "trips towards the object with a wrong grip", ""),
    "turned_back_before_press": ("integer", "trips", "of the wrong trips, those the agent gave up before any press",
                                 ""),
    "truncated": ("boolean", "", "the episode was cut off at the task's step limit", ""),
}
_SESSION = {
    "episodes": ("integer", "episodes", "the episodes the attempt finished", ""),
    "total_steps": ("integer", "steps", "steps over the attempt's finished episodes", ""),
    "presses": ("integer", "presses", "presses over the attempt's finished episodes", ""),
    "first_five_steps": ("integer", "steps", "steps in the first five episodes (fewer when there are fewer)", ""),
    "last_five_steps": ("integer", "steps", "steps in the last five finished episodes", ""),
    "steps_recorded": ("integer", "steps", "every step the record holds, an unfinished episode's too", ""),
    "presses_recorded": ("integer", "presses", "every press the record holds, an unfinished episode's too", ""),
}
_ANSWER = {
    "source": ("string", "", "who gave the answers: participant (on the screen) or --answers FILE (a headless run)",
               ""),
    "instrument": ("string", "", "the questionnaire the item belongs to", ""),
    "item": ("string", "", "the question (its id in the study's [questionnaire])", ""),
    "kind": ("string", "", "scale (a number in value), choice or text (in text)", ""),
    "value": ("integer", "points on the item's scale (NASA-TLX 0-100 in steps of 5; Likert 1 to its points)",
              "the answer to a scale item", "empty for a choice or text item, or a question left unanswered"),
    "text": ("string", "", "the answer to a choice or text item", "empty for a scale item, or left unanswered"),
}


def codebook(config: StudyConfig, fields: dict[str, tuple[str, ...]], agents: dict[str, str] | None = None) -> dict:
    """The codebook of the tables named in ``fields`` (table → its columns,
    in order), with the levels this study's config gives them."""
    from .questionnaire import TLX_RAW

    codes = list(CODES[: len(config.conditions)])
    q = config.questionnaire
    levels = {
        "condition": codes, "ended": list(ENDINGS), "session_status": list(STATUSES),
        "user": ["webcam", "simulated"], "session": list(range(1, len(codes) + 1)),
        "instrument": sorted({i.instrument for i in q.items}) if q else [],
        "item": [i.id for i in q.items] if q else [], "kind": ["scale", "choice", "text"],
    }
    if agents:
        levels["agent"] = [agents[c] for c in codes]
    rows = {"episodes": "a recorded episode of an attempt at a session",
            "sessions": "an attempt at a session (killed, quit, running or done)",
            "answers": "a question asked after an attempt at a session (long: one row an item)"}
    tables = {}
    for table, columns in fields.items():
        described = []
        for name in columns:
            kind, units, meaning, missing = ({**_ATTEMPT, **_ANSWER, **_EPISODE} if table != "sessions"
                                             else {**_ATTEMPT, **_SESSION})[name]
            column = {"name": name, "type": kind, "units": units, "description": meaning}
            if name in levels and levels[name]:
                column["levels"] = levels[name]
            if kind == "boolean":
                column["true_values"], column["false_values"] = [TRUE], [FALSE]
            if missing:
                column["missing"] = missing
            described.append(column)
        tables[table] = {"file": f"{table}.csv", "row": rows[table], "columns": described}
    if q is not None and "answers" in tables:
        tables["answers"]["items"] = q.to_json()
        tables["answers"]["derived"] = {TLX_RAW: "the raw NASA-TLX: the mean of the six tlx_ items' values of one "
                                                 "attempt, when all six were answered"} if q.has_tlx else {}
    return {"format": CODEBOOK_FORMAT, "title": config.title, "tables": tables}


def codebook_markdown(book: dict) -> str:
    """``codebook`` as Markdown: a table of columns per file."""
    def cell(x) -> str:
        return str(x).replace("|", "\\|").replace("\n", " ")

    lines = [f"# Codebook: {cell(book['title'])}", "",
             "Tidy (long) tables, a row per observation. Types: integer, number, string, boolean (true or false). "
             "An empty cell is a missing value.", ""]
    for table in book["tables"].values():
        lines += [f"## `{table['file']}`", "", f"A row: {table['row']}.", "",
                  "| column | type | units | description | levels | missing |", "|---|---|---|---|---|---|"]
        for c in table["columns"]:
            levels = ", ".join(f"`{cell(v)}`" for v in c.get("levels", []))
            lines.append(f"| `{c['name']}` | {c['type']} | {cell(c['units'])} | {cell(c['description'])} | {levels} | "
                         f"{cell(c.get('missing', ''))} |")
        for item in table.get("items", []):
            if item is table["items"][0]:
                lines += ["", "The items:", "", "| item | instrument | kind | prompt | answers |", "|---|---|---|---|---|"]
            answers = (f"{item['low']} ({item['anchors'][0]}) to {item['high']} ({item['anchors'][1]}), step "
                       f"{item['step']}" if item["kind"] == "scale" else
                       ", ".join(item.get("options", [])) or "free text")
            lines.append(f"| `{item['id']}` | {item['instrument']} | {item['kind']} | {cell(item['prompt'])} | "
                         f"{cell(answers)} |")
        for name, meaning in table.get("derived", {}).items():
            lines += ["", f"Derived in the report: `{name}`, {meaning}."]
        lines.append("")
    return "\n".join(lines)


def codebook_json(book: dict) -> str:
    return json.dumps(book, indent=1) + "\n"
