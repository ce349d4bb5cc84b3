"""A study's results: each session's measures, the paired comparison of the
conditions across participants, the order effect, and tidy tables.

With three or more conditions (or sessions, for the order effect) each
measure also gets Friedman's omnibus test over the participants who did
them all, and the pairwise paired tests' p-values Holm-corrected over the
pairs (one family a measure and a test). Repeated-measures ANOVA is not
offered: the measures are counts (steps, presses) bounded below and
skewed by the step limit, in studies of a few participants, where its
normality and sphericity cannot be checked; Friedman is the rank-based
omnibus that matches the signed-rank tests, and the paired t-tests are
still reported for each pair.

Blind unless ``unblind``: the conditions are their codes; with it, each
code's agent is added beside it (read from the allocation)."""

from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass
from itertools import combinations

from ..experiments.json_form import ABSENT_WHEN_NONE, json_ready
from ..experiments.statistics import NAN, NaNEqual, PairedComparison, mean_std, paired_comparison
from .config import CODES, MEASURES
from .folder import Study
from .questionnaire import read_answers

REPORT_FORMAT = "facevalue-study-report/1"
#: What each attempt's rows say of it: who it was, on which camera, when, and how it ended.
ATTEMPT_FIELDS = ("user", "camera", "started", "seconds", "ended", "session_status")
EPISODE_FIELDS = ("participant", "session", "condition", "agent", "attempt", "complete", "in_report",
                  *ATTEMPT_FIELDS, "episode",
                  "object", "steps", "presses", "wrong_trips", "turned_back_before_press", "truncated")
SESSION_FIELDS = ("participant", "session", "condition", "agent", "attempt", "complete", "in_report",
                  *ATTEMPT_FIELDS, "episodes", *MEASURES, "steps_recorded", "presses_recorded")
#: A row per question asked after an attempt: long (tidy), ``value`` for a
#: scale's number, ``text`` for a choice or free text (the other empty).
ANSWER_FIELDS = ("participant", "session", "condition", "agent", "attempt", "complete", "in_report",
                 *ATTEMPT_FIELDS, "source", "instrument", "item", "kind", "value", "text")


def session_measures(episodes: list[dict]) -> dict:
    steps = [e["steps"] for e in episodes]
    return {"total_steps": sum(steps), "presses": sum(e["presses"] for e in episodes),
            "first_five_steps": sum(steps[:5]), "last_five_steps": sum(steps[-5:])}


@dataclass(frozen=True, eq=False)
class Comparison(PairedComparison):
    """``paired_comparison``, with each side's mean (NaN with no pairs)."""

    mean_a: float = NAN
    mean_b: float = NAN
    #: The t-test's and the signed-rank test's p, Holm-corrected over the
    #: pairs compared for the measure (the raw p with one pair of conditions).
    p_value_holm: float = NAN
    wilcoxon_p_value_holm: float = NAN


@dataclass(frozen=True, eq=False)
class Friedman(NaNEqual):
    """Friedman's test of ``k`` related samples (scipy.stats.friedmanchisquare)
    over the ``n`` participants with every one of them, and Kendall's W
    (chi-square over n(k − 1)): 0 no agreement among participants on the
    ranks, 1 all ranking alike."""

    measure: str
    n: int
    k: int
    #: Each sample's mean over the ``n`` participants, in the samples' order.
    means: tuple[float, ...]
    statistic: float = NAN
    p_value: float = NAN
    kendalls_w: float = NAN
    note: str | None = dataclasses.field(default=None, metadata=ABSENT_WHEN_NONE)


def holm(p_values: list[float]) -> list[float]:
    """Holm's step-down adjustment of a family of p-values, in their order:
    the i-th smallest of m is multiplied by m − i (i from 0), each kept at
    least the one before it, at most 1. A NaN (a test that could not be
    done) stays NaN and is not counted in the family."""
    order = sorted((p, i) for i, p in enumerate(p_values) if not math.isnan(p))
    adjusted, running = [NAN] * len(p_values), 0.0
    for rank, (p, i) in enumerate(order):
        running = max(running, min(1.0, (len(order) - rank) * p))
        adjusted[i] = running
    return adjusted


def friedman(samples: list[list[float]], measure: str) -> Friedman:
    """``samples[j][i]``: participant i's ``measure`` in sample j (a
    condition, or a session's place in the order); NaN where undefined
    (fewer than two participants, or every participant's values all tied)."""
    from scipy import stats

    k, n = len(samples), len(samples[0]) if samples else 0
    means = tuple(mean_std(s).mean for s in samples)
    if n < 2:
        return Friedman(measure, n, k, means, note=f"{n} participant{'' if n == 1 else 's'} with every one: "
                        "Friedman's test needs two or more")
    if all(len(set(row)) == 1 for row in zip(*samples)):
        return Friedman(measure, n, k, means, note="every participant's values are all tied: the test is undefined")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = stats.friedmanchisquare(*samples)
    statistic = float(result.statistic)
    return Friedman(measure, n, k, means, statistic, float(result.pvalue), statistic / (n * (k - 1)))


def _has(v: dict, key, m: str) -> bool:
    return key in v and v[key].get(m) is not None


def _pairwise(values: dict[str, dict], keys: list, names, measures=MEASURES) -> list[dict]:
    """Every pair of ``keys`` compared over the participants with both
    (``values``: participant → key → measures; a measure that is ``None``,
    a question left unanswered, leaves that participant out of its pairs),
    Holm-corrected a measure at a time."""
    out = []
    for a, b in combinations(keys, 2):
        tests = {}
        for m in measures:
            pairs = [(v[a], v[b]) for v in values.values() if _has(v, a, m) and _has(v, b, m)]
            tests[m] = _compare(pairs, m, (names(a), names(b)))
        out.append({"a": names(a), "b": names(b), "n": sum(a in v and b in v for v in values.values()),
                    "measures": tests})
    for m in measures:
        tests = [c["measures"][m] for c in out]
        for field in ("p_value", "wilcoxon_p_value"):
            for c, adjusted in zip(out, holm([getattr(t, field) for t in tests])):
                c["measures"][m] = dataclasses.replace(c["measures"][m], **{f"{field}_holm": adjusted})
    return out


def _omnibus(values: dict[str, dict], keys: list, measures=MEASURES) -> dict | None:
    """Friedman's test of each measure over ``keys`` (three or more), over the
    participants with every one; ``None`` with two (the paired tests are the test)."""
    if len(keys) < 3:
        return None
    whole = [v for v in values.values() if all(k in v for k in keys)]
    tests = {}
    for m in measures:
        rows = [v for v in whole if all(_has(v, k, m) for k in keys)]
        tests[m] = friedman([[v[k][m] for v in rows] for k in keys], m)
    return {"test": "friedman", "n": len(whole), "k": len(keys), "measures": tests}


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
    questionnaire = config.questionnaire
    people, episode_rows, session_rows, answer_rows = [], [], [], []
    answered: dict[str, dict[str, dict]] = {}  # participant → code → the questionnaire's measures
    given: dict[str, dict[str, dict]] = {}  # participant → code → the answers
    values: dict[str, dict[str, dict[str, int]]] = {}  # participant → code → measures
    by_position: dict[str, dict[int, dict]] = {}  # participant → place in their order → measures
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
                answers = None if questionnaire is None else read_answers(attempt.path, questionnaire)
                if answers is not None:
                    source = _answers_source(attempt.path)
                    for item in questionnaire.items:
                        value = answers[item.id]
                        answer_rows.append({**{k: base[k] for k in ANSWER_FIELDS if k in base}, "source": source,
                                            "instrument": item.instrument, "item": item.id, "kind": item.kind,
                                            "value": value if item.kind == "scale" and value is not None else "",
                                            "text": value if item.kind != "scale" and value is not None else ""})
                    if attempt is used:
                        answered.setdefault(state.participant, {})[s.code] = questionnaire.scores(answers)
                        given.setdefault(state.participant, {})[s.code] = answers
            if used:
                by_position.setdefault(state.participant, {})[s.number] = values[state.participant][s.code]
        people.append({"participant": state.participant, "order": state.order, "sessions": sessions})
    codes = list(CODES[: len(config.conditions)])
    # in the report: the attempt it reads, of a participant in at least one of its pairs
    for row in episode_rows + session_rows + answer_rows:
        row["in_report"] = row["in_report"] and len(values.get(row["participant"], {})) >= 2
    answered = {p: v for p, v in answered.items() if len(values.get(p, {})) >= 2}  # as the other measures
    comparisons = _pairwise(values, codes, str)
    k = len(codes)
    positions = list(range(1, k + 1))
    # the order effect: every place in the order, over participants with at least two of them
    in_order = [p for p, v in by_position.items() if len(v) >= 2]
    orders: dict[str, int] = {}  # of the participants the order effect is over, no others
    for person in people:
        if person["participant"] in in_order:
            key = "".join(person["order"])
            orders[key] = orders.get(key, 0) + 1
    placed = {p: by_position[p] for p in in_order}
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
        "omnibus": _omnibus(values, codes),
        "comparisons": comparisons,
        # each session against each later one, whatever the condition: what practice (or tiring) does
        "order_effect": {"n": len(in_order), "sessions": k, "orders": dict(sorted(orders.items())),
                         "omnibus": _omnibus(placed, positions),
                         "pairwise": _pairwise(placed, positions, lambda n: f"session {n}")},
        "protocol": _protocol(study, values, questionnaire),
        "questionnaire": None if questionnaire is None else _questionnaire_report(
            questionnaire, codes, answered, {p: g for p, g in given.items() if p in answered}),
        "_rows": {"episodes": episode_rows, "sessions": session_rows,
                  **({"answers": answer_rows} if questionnaire is not None else {})},
    })


def _protocol(study: Study, values: dict, questionnaire) -> dict | None:
    """The locked plan and where the data deviate from it (``None``: a study from before the lock)."""
    from .protocol import deviations

    if study.protocol is None:
        return None
    plan = study.protocol["plan"]
    enrolled = sum(not p.forgotten for p in study.participants())
    complete = sum(len(v) == len(study.config.conditions) for v in values.values())
    reported = [*MEASURES, *(questionnaire.measures() if questionnaire else ())]
    return {"plan": plan, "config_sha256": study.protocol["config_sha256"], "created": study.protocol["created"],
            "deviations": deviations(plan, enrolled, complete, reported)}


def _answers_source(record) -> str:
    import json

    from .questionnaire import answers_path

    try:
        return str(json.loads(answers_path(record).read_text(encoding="utf-8")).get("source", ""))
    except (OSError, ValueError, AttributeError):
        return ""


def _questionnaire_report(questionnaire, codes: list[str], answered: dict, given: dict) -> dict:
    """Each condition's answers (a scale's n, mean and sd; a choice's counts;
    how many wrote a comment), and the same tests as the session's measures,
    over the participants in the report who answered both (or all)."""
    measures = questionnaire.measures()
    per_condition = {}
    for code in codes:
        scores = [v[code] for v in answered.values() if code in v]
        answers = [g[code] for g in given.values() if code in g]
        summary = {"answered": len(answers)}
        for m in measures:
            numbers = [x[m] for x in scores if x.get(m) is not None]
            ms = mean_std(numbers)
            summary[m] = {"n": len(numbers), "mean": ms.mean, "sd": ms.std}
        for item in questionnaire.items:
            if item.kind == "choice":
                summary[item.id] = {o: sum(a[item.id] == o for a in answers) for o in item.options}
                summary[item.id]["unanswered"] = sum(a[item.id] is None for a in answers)
            elif item.kind == "text":
                summary[item.id] = {"written": sum(a[item.id] is not None for a in answers)}
        per_condition[code] = summary
    return {"items": questionnaire.to_json(), "measures": measures, "participants": len(answered),
            "per_condition": per_condition, "omnibus": _omnibus(answered, codes, measures),
            "comparisons": _pairwise(answered, codes, str, measures)}


def write_tables(report: dict, folder, config=None) -> list:
    """``episodes.csv`` (a row per recorded episode), ``sessions.csv`` (a
    row per attempt) and ``answers.csv`` (a row per question asked after an
    attempt, when the study asks any), tidy, for pandas and R; the ``agent``
    column is empty unless unblinded. With ``config`` (the study's), their
    codebook beside them: ``codebook.json`` and ``codebook.md``."""
    import csv
    from pathlib import Path

    import os

    from .codebook import codebook, codebook_json, codebook_markdown
    from .folder import private_dir

    folder = private_dir(Path(folder))  # 0700, the files 0600: they hold the agents' names once unblinded

    def private(path):
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
        os.fchmod(fd, 0o600)  # also when it was there before
        return os.fdopen(fd, "w", newline="", encoding="utf-8")

    tables = {"episodes": EPISODE_FIELDS, "sessions": SESSION_FIELDS}
    if "answers" in report["_rows"]:
        tables["answers"] = ANSWER_FIELDS
    written = []
    for name, fields in tables.items():
        path = folder / f"{name}.csv"
        with private(path) as f:
            writer = csv.DictWriter(f, fieldnames=fields, extrasaction="ignore")
            writer.writeheader()
            for row in report["_rows"][name]:
                # booleans as true/false (the pilot's CSV's and the export's), which pandas, polars, R
                # and Frictionless read as booleans; 0/1 read as integers
                writer.writerow({k: ("true" if v else "false") if isinstance(v, bool) else v for k, v in row.items()})
        written.append(path)
    if config is not None:
        book = codebook(config, tables, report.get("agents"))
        for path, text in ((folder / "codebook.json", codebook_json(book)),
                           (folder / "codebook.md", codebook_markdown(book))):
            with private(path) as f:
                f.write(text)
            written.append(path)
    return written
