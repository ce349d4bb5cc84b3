"""A study's results: each session's measures, the paired comparison of the
conditions across participants, the order effect, and tidy tables.

Blind unless ``unblind``: the conditions are their codes; with it, each
code's agent is added beside it (read from the allocation)."""

from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass
from itertools import combinations

from ..experiments.json_form import json_ready
from ..experiments.statistics import NAN, PairedComparison, mean_std, paired_comparison
from .config import CODES
from .folder import Study

REPORT_FORMAT = "facevalue-study-report/1"
#: What is compared, with the words that say it.
MEASURES = {
    "total_steps": "steps over the whole session",
    "presses": "presses over the whole session",
    "first_five_steps": "steps in the first five episodes",
    "last_five_steps": "steps in the last five episodes",
}
#: What each attempt's rows say of it: who it was, on which camera, when, and how it ended.
ATTEMPT_FIELDS = ("user", "camera", "started", "seconds", "ended", "session_status")
EPISODE_FIELDS = ("participant", "session", "condition", "agent", "attempt", "complete", "in_report",
                  *ATTEMPT_FIELDS, "episode",
                  "object", "steps", "presses", "wrong_trips", "turned_back_before_press", "truncated")
SESSION_FIELDS = ("participant", "session", "condition", "agent", "attempt", "complete", "in_report",
                  *ATTEMPT_FIELDS, "episodes", *MEASURES, "steps_recorded", "presses_recorded")


def session_measures(episodes: list[dict]) -> dict:
    steps = [e["steps"] for e in episodes]
    return {"total_steps": sum(steps), "presses": sum(e["presses"] for e in episodes),
            "first_five_steps": sum(steps[:5]), "last_five_steps": sum(steps[-5:])}


@dataclass(frozen=True, eq=False)
class Comparison(PairedComparison):
    """``paired_comparison``, with each side's mean (NaN with no pairs)."""

    mean_a: float = NAN
    mean_b: float = NAN


def _compare(pairs: list[tuple[dict, dict]], measure: str, names: tuple[str, str]) -> Comparison:
    """``paired_comparison`` of ``measure`` over ``pairs``, with each side's mean."""
    a, b = [p[0][measure] for p in pairs], [p[1][measure] for p in pairs]
    tests = paired_comparison(a, b, measure, names)
    fields = {f.name: getattr(tests, f.name) for f in dataclasses.fields(tests)}
    if len(pairs) == 1 and fields["wilcoxon_note"] is None:  # scipy says p = 1 for one pair: it tests nothing
        fields.update(wilcoxon_statistic=NAN, wilcoxon_p_value=NAN,
                      wilcoxon_note="one pair: the signed-rank test is undefined")
    return Comparison(**fields, mean_a=mean_std(a).mean, mean_b=mean_std(b).mean)


def _read(path):
    from ..run.record import read_session

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # an incomplete attempt may end in a torn line
        try:
            return read_session(path)
        except ValueError:
            return None


def study_report(study: Study, unblind: bool = False) -> dict:
    """The report's JSON form (``json_ready``: an undefined statistic is
    null), and its tidy rows under ``_rows`` (left out of the JSON)."""
    config = study.config
    agents = {}
    if unblind:
        allocation = study.allocation()
        agents = {code: allocation.condition(config, code).label for code in sorted(allocation.codes)}
    people, episode_rows, session_rows = [], [], []
    values: dict[str, dict[str, dict[str, int]]] = {}  # participant → code → measures
    by_position: dict[str, list[dict]] = {}
    for state in study.participants():
        sessions = []
        for s in state.sessions:
            used = s.record
            sessions.append({"session": s.number, "condition": s.code, "status": s.status,
                             "attempts": len(s.attempts),
                             **({"agent": agents[s.code]} if unblind else {})})
            for attempt in s.attempts:
                record = _read(attempt.path)
                episodes = record.episodes if record is not None else []
                steps = record.steps if record is not None else []
                base = {"participant": state.participant, "session": s.number, "condition": s.code,
                        "agent": agents.get(s.code, ""), "attempt": attempt.number, "complete": attempt.complete,
                        "in_report": attempt is used, "user": attempt.user or "", "camera": attempt.camera or "",
                        "started": "" if attempt.started is None else attempt.started,
                        "seconds": "" if attempt.seconds is None else attempt.seconds, "ended": attempt.ended,
                        "session_status": s.status}
                rows = [{**base, **{k: e.get(k) for k in EPISODE_FIELDS if k in e}} for e in episodes]
                measures = session_measures(episodes)
                # a killed or quit attempt's steps count too, finished episodes or not
                rows.append({**base, "episodes": len(episodes), **measures, "steps_recorded": len(steps),
                             "presses_recorded": sum(bool(x.get("pressed")) for x in steps)})
                episode_rows.extend(rows[:-1])
                session_rows.append(rows[-1])
                if attempt is used:
                    sessions[-1].update(measures, steps_per_episode=[e["steps"] for e in episodes])
                    values.setdefault(state.participant, {})[s.code] = measures
            by_position.setdefault(state.participant, []).append(
                values.get(state.participant, {}).get(s.code) if used else None)
        people.append({"participant": state.participant, "order": state.order, "sessions": sessions})
    codes = list(CODES[: len(config.conditions)])
    # in the report: the attempt it reads, of a participant in at least one of its pairs
    for row in episode_rows + session_rows:
        row["in_report"] = row["in_report"] and len(values.get(row["participant"], {})) >= 2
    comparisons = []
    for a, b in combinations(codes, 2):
        pairs = [(v[a], v[b]) for v in values.values() if a in v and b in v]
        comparisons.append({"a": a, "b": b, "n": len(pairs), "measures": {
            m: _compare(pairs, m, (a, b)) for m in MEASURES}})
    in_order = [p for p, v in by_position.items() if len(v) >= 2 and v[0] is not None and v[1] is not None]
    ordered = [(by_position[p][0], by_position[p][1]) for p in in_order]
    orders: dict[str, int] = {}  # of the participants the order effect is over, no others
    for person in people:
        if person["participant"] in in_order:
            key = "".join(person["order"])
            orders[key] = orders.get(key, 0) + 1
    notes = []
    if config.episodes < 10:
        shared = range(max(1, config.episodes - 4), min(5, config.episodes) + 1)
        notes.append(f"with {config.episodes} episodes a session, the first five and the last five share "
                     f"episode{'s' if len(shared) > 1 else ''} {', '.join(map(str, shared))}: "
                     "they are not independent measures")
    return json_ready({
        "format": REPORT_FORMAT, "title": config.title, "unblinded": unblind, "conditions": codes,
        "notes": notes,
        **({"agents": agents} if unblind else {}),
        "episodes": config.episodes, "measures": MEASURES,
        "participants": people,
        "complete_participants": sum(len(v) == len(codes) for v in values.values()),
        "comparisons": comparisons,
        # first session minus second, whatever the condition: what practice (or tiring) does
        "order_effect": {"n": len(ordered), "orders": dict(sorted(orders.items())), "measures": {
            m: _compare(ordered, m, ("first session", "second session")) for m in MEASURES}},
        "_rows": {"episodes": episode_rows, "sessions": session_rows},
    })


def write_tables(report: dict, folder) -> list:
    """``episodes.csv`` (a row per recorded episode) and ``sessions.csv`` (a
    row per attempt), tidy, for pandas and R; the ``agent`` column is empty
    unless unblinded."""
    import csv
    from pathlib import Path

    import os

    from .folder import private_dir

    folder = private_dir(Path(folder))  # 0700, the files 0600: they hold the agents' names once unblinded
    written = []
    for name, fields in (("episodes", EPISODE_FIELDS), ("sessions", SESSION_FIELDS)):
        path = folder / f"{name}.csv"
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
        os.fchmod(fd, 0o600)  # also when it was there before
        with os.fdopen(fd, "w", newline="", encoding="utf-8") as f:
            writer = csv.DictWriter(f, fieldnames=fields, extrasaction="ignore")
            writer.writeheader()
            for row in report["_rows"][name]:
                writer.writerow({k: int(v) if isinstance(v, bool) else v for k, v in row.items()})
        written.append(path)
    return written
