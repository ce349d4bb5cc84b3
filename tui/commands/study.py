"""``facevalue study``: new, run, status, report, forget; and ``facevalue
sessions forget``. The study's logic is ``engine.study``; this is the
command line's part and the app's start for a study session. A bad input
raises ``StudyError``, which the handlers' wrapper turns into the command
line's one-line ``CommandError``."""

from __future__ import annotations

import argparse
import json
import signal
import sys
import time
from pathlib import Path

from ...engine.errors import ConfigError
from ...engine.study import StudyError
from . import COMMANDS
from ..console import CommandError, console, said_stopped

INCOMPLETE_CHOICES = ("repeat", "continue")


def _open(folder: str, key: str | None = None):
    from ...engine.study.folder import Study

    try:
        return Study(folder, key)
    except ConfigError as error:
        raise StudyError(str(error)) from None
    except FileNotFoundError as error:
        raise StudyError(f"{folder}: not a whole study folder ({Path(error.filename).name} is missing)") from None


# --- new -------------------------------------------------------------------------


def study_new(args: argparse.Namespace) -> int:
    from ...engine.study.config import CODES, DEFAULT_CONFIG
    from ...engine.study.folder import Study

    if args.config is None:
        text, source = DEFAULT_CONFIG, "the default study"
    else:
        try:
            text, source = Path(args.config).read_text(encoding="utf-8"), args.config
        except (OSError, UnicodeDecodeError) as error:
            raise StudyError(f"--config {args.config}: cannot read it ({getattr(error, 'strerror', None) or error})") from None
    try:
        study = Study.create(args.folder, text, args.key)
    except ConfigError as error:
        raise StudyError(f"{source}: {error}") from None
    c = study.config
    objects = "a new object every episode" if c.objects is None else f"{c.objects} objects"
    print(f"made the study {study.folder} ({source}): {len(c.conditions)} conditions, coded "
          f"{', '.join(CODES[: len(c.conditions)])} in an order of their own; {c.grips} grips, {objects}, "
          f"{c.episodes} episodes a session, {c.step_seconds:g} s a step")
    if args.key:
        print(f"which code is which agent is in {args.key} (the key), not in the study folder: keep it apart from "
              f"{study.folder}; study run, unseal and report --unblind are given it with --key {args.key}")
        print(f"next: facevalue study run {study.folder} --key {args.key} --participant P01")
    else:
        print(f"which code is which agent is in {study.folder}/allocation.json until 'facevalue study report "
              f"{study.folder} --unblind --reason WHY'")
        print(f"next: facevalue study run {study.folder} --participant P01")
    return 0


# --- unblinding -------------------------------------------------------------------

UNBLINDING = ("unblinded", "unsealed")


def _unblinder() -> str:
    """Who is unblinding: the login name (getpass), or the uid without one."""
    import getpass
    import os

    try:
        return getpass.getuser()
    except (OSError, KeyError):
        return f"uid {os.getuid()}"


def _reason(args: argparse.Namespace, what: str) -> str:
    reason = (args.reason or "").strip()
    if not reason:
        raise StudyError(f"{what} needs --reason TEXT: why the study is unblinded (logged with who did it); "
                         "nothing was unblinded")
    return reason


def _unblindings(study) -> list[dict]:
    return [e for e in study.events() if e["event"] in UNBLINDING]


def _said(event: dict) -> str:
    """An unblinding, as status and run say it: what, when, by whom, why."""
    when = time.strftime("%Y-%m-%d %H:%M", time.localtime(event["time"]))
    by = f" by {event['by']}" if event.get("by") else ""
    why = f": {event['reason']}" if event.get("reason") else ""
    return f"{event['event']} {when}{by}{why}"


# --- run ---------------------------------------------------------------------------


def _ask_incomplete(state, session) -> str:
    last = session.attempts[-1]
    question = (f"{state.participant}'s session {session.number} (condition {session.code}) was left incomplete "
                f"at {last.episodes} of its episodes.\n  r  repeat it from the start\n  c  continue with the next "
                f"session (it stays incomplete)\n  q  stop here\nchoice [r/c/q]: ")
    while True:
        try:
            answer = input(question).strip().lower()
        except EOFError:
            answer = "q"
        if answer in ("r", "repeat"):
            return "repeat"
        if answer in ("c", "continue"):
            return "continue"
        if answer in ("q", "quit"):
            raise StudyError("stopped: nothing was run")


#: A headless study session's steps take at least this long, on average
#: from its start, and its record says exactly this much a step: how long an
#: agent's steps take would otherwise tell the conditions apart.
HEADLESS_STEP_SECONDS = 0.002


def _camera_of(study):
    from ...engine.run.live_config import parse_camera

    try:
        return parse_camera(str(study.config.camera))
    except ValueError as error:
        raise StudyError(f"{study.folder}/study.toml: study.camera: {error}") from None


def _no_camera(study, participant: str, detail: str) -> StudyError:
    return StudyError(f"no camera for {participant}'s session ({detail}; study.camera is "
                      f"{str(study.config.camera)!r}): a study records a person on the camera, never a simulated "
                      "user in their place; nothing was recorded. For a dry run: --user simulated (logged and "
                      "exported as simulated)")


def study_run(args: argparse.Namespace) -> int:
    from ...engine.sensor.face_source import camera_present
    from ...engine.study.folder import check_pseudonym

    study = _open(args.folder, args.key)
    check_pseudonym(args.participant)
    if args.headless and args.user != "simulated":
        raise StudyError("--headless needs --user simulated: a person needs the screen")
    answers = _answers_given(args, study)
    camera = _camera_of(study)
    if args.user == "webcam" and not camera_present(camera):
        raise _no_camera(study, args.participant, f"no camera at /dev/video{camera}")
    if not args.headless and not sys.stdout.isatty():
        raise StudyError("'facevalue study run' needs a terminal: stdout is not one "
                         "(try it in a terminal or over ssh -t, or --user simulated --headless)")
    study.allocation()  # the key at hand and as written, before anything is held or asked
    held = study.lock(args.participant)  # one run of a participant at a time, until this process ends
    unblinded = _unblindings(study)
    if unblinded:
        print(f"facevalue: warning: this study was unblinded ({'; '.join(map(_said, unblinded))}; in "
              f"{study.log_path}): whoever read it is no longer blind to the conditions", file=sys.stderr)
    try:
        return _run_held(args, study, camera, answers)
    finally:
        held.release()


def _answers_given(args: argparse.Namespace, study) -> dict | None:
    """``--answers FILE``, checked now, before the session: a headless run's
    answers to the questions after it (without it a headless run skips them)."""
    from ...engine.study.questionnaire import read_answers_file

    if args.answers is None:
        return None
    if not args.headless:
        raise StudyError(f"--answers {args.answers}: is for --headless runs; on the screen the participant answers")
    if study.config.questionnaire is None:
        raise StudyError(f"--answers {args.answers}: this study asks no questions ([questionnaire] enabled = false)")
    try:
        return read_answers_file(args.answers, study.config.questionnaire)
    except ValueError as error:
        raise StudyError(str(error)) from None


def _keep_answers(study, record: Path, answers: dict, source: str, where: dict) -> None:
    from ...engine.study.questionnaire import write_answers

    write_answers(record, answers, study.config.questionnaire, source)
    study.log("answered", record=record.name, source=source,
              answered=sum(v is not None for v in answers.values()), **where)


def _run_held(args: argparse.Namespace, study, camera, answers: dict | None) -> int:
    from ..live_run import LiveRun, NoCameraError
    from ...engine.run.live_config import RunConfig, build_condition

    # enrolled now, not at consent: two terminals starting at once must not take the same order
    state = study.enroll(args.participant)
    if state.forgotten:
        raise StudyError(f"--participant {args.participant}: their data were deleted (study forget); "
                         "a participant who comes back takes a new pseudonym")
    passed: set[int] = set()
    session = state.next
    while session is not None and session.status in ("incomplete", "skipped"):
        choice = args.incomplete
        if choice is None:
            if not sys.stdin.isatty():
                raise StudyError(f"{args.participant}'s session {session.number} is {session.status}: "
                                 "--incomplete repeat or --incomplete continue says what to do")
            choice = _ask_incomplete(state, session)
        if choice == "repeat":
            break
        if session.status == "incomplete":
            study.log("skipped", participant=args.participant, session=session.number)
        passed.add(session.number)
        state = study.state(args.participant)
        session = state.next_after(passed)
    if session is None:
        raise StudyError(f"{args.participant} has had every session ({len(state.sessions)}); "
                         f"'facevalue study status {args.folder}' shows them")
    c = study.config
    allocation = study.allocation()
    condition = allocation.condition(c, session.code)
    folder = study.participant_folder(args.participant)  # made once they agree: nothing before
    try:
        config = RunConfig(user=args.user, agent="blind", grips=c.grips, objects=c.objects, episodes=c.episodes,
                           seed=allocation.session_seed(state.slot), camera=camera,
                           step_seconds=c.step_seconds, sessions_dir=str(folder), population=c.population)
        parts = build_condition(config, condition.agent, condition.variant, session.code)
    except ValueError as error:
        raise StudyError(f"{study.folder}/study.toml: {error}") from None
    parts.seal = study.save_sealed  # a saved agent tells nothing of its condition
    name, attempt = study.record_name(session), study.next_attempt(session)
    user = {"user": args.user, "camera": str(camera) if args.user == "webcam" else None}
    header = {"title": c.title, "participant": args.participant, "session": session.number,
              "sessions": len(state.sessions), "attempt": attempt,
              "condition": session.code, "config_sha256": study.config_hash, **user}
    where = {"participant": args.participant, "session": session.number, "condition": session.code}

    def consented() -> None:
        from ...engine.study.folder import private_dir

        private_dir(folder)
        study.log("consented", record=name, attempt=attempt, **user, **where)

    def log_ended(stopped: int | None):
        """Logs how the attempt ended (killed, with the signal's name, when
        ``stopped`` by one); the participant's state after it, and whether
        the attempt is complete."""
        after = study.state(args.participant)
        done = next((a for s in after.sessions for a in s.attempts if a.path.name == name), None)
        complete = bool(done and done.complete)
        how = "done" if complete else "killed" if stopped is not None else "quit"
        by = {"signal": signal.Signals(stopped).name} if stopped is not None else {}
        study.log("ended", record=name, attempt=attempt, episodes=done.episodes if done else 0, complete=complete,
                  how=how, **by, **user, **where)
        return after, complete

    stopped: int | None = None  # the signal that ended the app, if one did
    if args.headless:
        live = LiveRun(config, parts, record_name=name, study=header)
        consented()  # a simulated participant agrees: the same log as a person's
        try:
            live.run_headless(step_floor=HEADLESS_STEP_SECONDS)
        except OSError as error:
            raise StudyError(f"cannot write the record in {folder}: {error.strerror or error}") from None
        except (KeyboardInterrupt, SystemExit) as stop:  # Ctrl-C, or SIGTERM or SIGHUP (console.stopping_signals)
            if isinstance(stop, KeyboardInterrupt) or (isinstance(stop.code, int) and stop.code > 128):
                log_ended(signal.SIGINT if isinstance(stop, KeyboardInterrupt) else stop.code - 128)  # record closed
            raise
        outcome, agreed = live.outcome(), True
        if answers is not None and live.session.finished:
            _keep_answers(study, folder / name, answers, f"--answers {args.answers}", where)
    else:
        from ..app import FaceValueApp

        def answered(given: dict) -> None:
            _keep_answers(study, folder / name, given, "participant", where)

        try:
            app = FaceValueApp(config, parts=parts, record_name=name, study=header, on_consent=consented,
                               consent=(c.title, f"participant {args.participant}, session {session.number} of "
                                        f"{len(state.sessions)}", c.instructions, c.consent),
                               questionnaire=c.questionnaire, on_answers=answered)
        except NoCameraError as error:
            raise _no_camera(study, args.participant, str(error)) from None
        app.run()
        if app.refused is not None:
            raise _no_camera(study, args.participant, app.refused)
        outcome, agreed = app.live.outcome(), app.consented
        if (app.return_code or 0) > 128:  # SIGTERM, SIGINT or SIGHUP: the app closed the record and the terminal
            stopped = app.return_code - 128
    if not agreed:
        if stopped is not None:  # no choice of the participant's: nothing to log as declined
            print(f"{args.participant}'s session {session.number} was stopped before they agreed: nothing was "
                  "recorded")
            return said_stopped(stopped)
        study.log("declined", **where)
        print(f"{args.participant} did not agree: nothing was recorded")
        return 0
    after, complete = log_ended(stopped)
    for line in outcome.lines():
        print(line)
    following = after.next
    status = "complete" if complete else "incomplete (the next run asks whether to repeat it)"
    print(f"{args.participant}: session {session.number} of {len(state.sessions)} {status}"
          + (f"; next: facevalue study run {args.folder} --participant {args.participant}" if following else
             "; every session done"))
    return 0 if stopped is None else said_stopped(stopped)


# --- status ------------------------------------------------------------------------


def _cell(session) -> str:
    status = session.status
    if session.attempts and session.attempts[-1].ended == "running":
        return f"{session.code} running now"
    if status == "complete":
        tries = f", {len(session.attempts)} attempts" if len(session.attempts) > 1 else ""
        return f"{session.code} done{tries}"
    if status in ("incomplete", "skipped"):
        return f"{session.code} {status} ({session.attempts[-1].episodes} episodes)"
    return f"{session.code} to do"


def _who(attempt) -> str:
    if attempt.user == "webcam":
        return f"a person, camera {attempt.camera}"
    return {"simulated": "simulated (--user simulated)", None: "not logged"}.get(attempt.user, attempt.user)


def _attempt_json(a) -> dict:
    return {"record": a.path.name, "attempt": a.number, "episodes": a.episodes, "complete": a.complete,
            "ended": a.ended, "user": a.user, "camera": a.camera, "started": a.started, "seconds": a.seconds}


def study_status(args: argparse.Namespace) -> int:
    from rich.table import Table

    study = _open(args.folder)
    people = study.participants()
    k = len(study.config.conditions)
    unblinded = _unblindings(study)
    if args.json:
        print(json.dumps({"title": study.config.title, "conditions": k, "unblinded": bool(unblinded),
                          "unblindings": [{"event": e["event"], "time": e["time"], "by": e.get("by"),
                                           "reason": e.get("reason")} for e in unblinded],
                          "participants": [
            {"participant": p.participant, "slot": p.slot, "order": p.order, "forgotten": p.forgotten,
             "running": study.running(p.participant) is not None,
             "next": None if p.next is None or p.forgotten else p.next.number,
             "sessions": [{"session": s.number, "condition": s.code,
                           "status": "deleted" if p.forgotten else s.status,
                           "attempts": [_attempt_json(a) for a in s.attempts]} for s in p.sessions]}
            for p in people]}))
        return 0
    out = console()
    blind = "blind" if not unblinded else \
        f"unblinded {time.strftime('%Y-%m-%d %H:%M', time.localtime(unblinded[0]['time']))}"
    table = Table(title=f"{study.config.title}: {len(people)} participants, {k} conditions ({blind})")
    for column in ("participant", "order", *(f"session {n}" for n in range(1, k + 1)), "next"):
        table.add_column(column)
    for p in people:
        cells = ["deleted"] * k if p.forgotten else [_cell(s) for s in p.sessions]
        nxt = "—" if p.forgotten or p.next is None else f"session {p.next.number}"
        table.add_row(p.participant, "".join(p.order), *cells, nxt)
    out.print(table)
    attempts = Table(title="attempts")
    for column in ("participant", "session", "attempt", "started", "minutes", "ended", "episodes", "who"):
        attempts.add_column(column)
    for p in people:
        for s in [] if p.forgotten else p.sessions:
            for a in s.attempts:
                when = "—" if a.started is None else time.strftime("%Y-%m-%d %H:%M", time.localtime(a.started))
                attempts.add_row(p.participant, f"{s.number} ({s.code})", str(a.number), when,
                                 "—" if a.seconds is None else f"{a.seconds / 60:.1f}", a.ended, str(a.episodes),
                                 _who(a))
    if attempts.row_count:
        out.print(attempts)
    done = sum(all(s.status == "complete" for s in p.sessions) for p in people if not p.forgotten)
    incomplete = [f"{p.participant} session {s.number}" for p in people if not p.forgotten
                  for s in p.sessions if s.status in ("incomplete", "skipped")]
    out.print(f"{done} of {len(people)} participants have done every session"
              + (f"; incomplete: {', '.join(incomplete)}" if incomplete else ""))
    for event in unblinded:
        out.print(f"unblinding: {_said(event)}")
    return 0


# --- report ------------------------------------------------------------------------


def _num(x, digits: int = 1) -> str:
    return "—" if x is None else f"{x:.{digits}f}"


def _p(x) -> str:
    return "—" if x is None else f"{x:.2g}"


def _comparison_table(title: str, names: tuple[str, str], measures: dict, words: dict, holm: bool = False):
    """A pair's paired tests; ``holm``: with the p-values Holm-corrected over the pairs too."""
    from rich.table import Table

    table = Table(title=title)
    columns = ("measure", names[0], names[1], "mean difference [95% CI]", "t-test p",
               *(("Holm",) if holm else ()), "Wilcoxon p", *(("Holm",) if holm else ()), "d_z", "n")
    for column in columns:
        table.add_column(column)
    for m, r in measures.items():
        low, high = r["ci95"]
        table.add_row(words[m], _num(r["mean_a"]), _num(r["mean_b"]),
                      f"{_num(r['mean_difference'])} [{_num(low)}, {_num(high)}]", _p(r["p_value"]),
                      *((_p(r["p_value_holm"]),) if holm else ()), _p(r["wilcoxon_p_value"]),
                      *((_p(r["wilcoxon_p_value_holm"]),) if holm else ()), _num(r["effect_size"], 2), str(r["n"]))
    return table


def _omnibus_table(title: str, names: list[str], omnibus: dict, words: dict):
    """Friedman's test of each measure, with each sample's mean."""
    from rich.table import Table

    table = Table(title=f"{title}: Friedman's test over the {omnibus['n']} participants with all {omnibus['k']}")
    for column in ("measure", *names, "χ²", "df", "p", "Kendall's W"):
        table.add_column(column)
    for m, r in omnibus["measures"].items():
        table.add_row(words[m], *(_num(x) for x in r["means"]), _num(r["statistic"], 2), str(omnibus["k"] - 1),
                      _p(r["p_value"]), _num(r["kendalls_w"], 2))
    return table


def study_report(args: argparse.Namespace) -> int:
    from ...engine.study.analysis import study_report as report_of, write_tables

    study = _open(args.folder, args.key)
    if args.unblind:
        reason = _reason(args, "--unblind")
        study.allocation()  # there and as written, or nothing is logged
        study.log("unblinded", by=_unblinder(), reason=reason, key_apart=study.key_apart)
    elif args.reason:
        raise StudyError("--reason: is what --unblind logs; expected --unblind with it")
    report = report_of(study, unblind=args.unblind)
    rows = report.pop("_rows")
    if args.csv:
        try:
            written = write_tables({**report, "_rows": rows}, args.csv, study.config)
        except OSError as error:
            raise StudyError(f"--csv {args.csv}: cannot write the tables ({error.strerror or error})") from None
    if args.json:
        print(json.dumps(report))
        return 0
    out = console()
    agents = report.get("agents", {})

    def name(code: str) -> str:
        return f"{code} = {agents[code]}" if code in agents else code

    out.print(f"[b]{report['title']}[/b]: {report['complete_participants']} of {len(report['participants'])} "
              f"participants with every session complete" + ("" if args.unblind else
              " (blind: --unblind names the conditions' agents)"))
    protocol = report["protocol"]
    if protocol is None:
        out.print("protocol: none recorded (a study made before study new locked the analysis plan)")
    else:
        plan = protocol["plan"]
        out.print(f"protocol (locked at study new, config SHA-256 {protocol['config_sha256'][:12]}…): "
                  f"{plan['participants']} participants planned; measures {', '.join(plan['measures'])}; "
                  f"alpha {plan['alpha']:g}; stopping rule: {plan['stopping_rule']}")
        for deviation in protocol["deviations"]:
            out.print(f"[b]deviation from the protocol[/b]: {deviation}")
    holm = len(report["conditions"]) >= 3  # more than one pair: each measure's p-values are a family
    if report["omnibus"] is not None:
        out.print(_omnibus_table("the conditions", [name(c) for c in report["conditions"]], report["omnibus"],
                                 report["measures"]))
    for c in report["comparisons"]:
        out.print(_comparison_table(f"{name(c['a'])} against {name(c['b'])}, paired over {c['n']} participants "
                                    f"(difference: {c['a']} − {c['b']})" + (", Holm over the pairs" if holm else ""),
                                    (c["a"], c["b"]), c["measures"], report["measures"], holm))
    order = report["order_effect"]
    orders = ", ".join(f"{k}: {v}" for k, v in order["orders"].items())
    if order["omnibus"] is not None:
        out.print(_omnibus_table(f"order effect (orders {orders})",
                                 [f"session {n}" for n in range(1, order["sessions"] + 1)], order["omnibus"],
                                 report["measures"]))
    for c in order["pairwise"]:
        out.print(_comparison_table(f"order effect: {c['a']} against {c['b']}, over {c['n']} participants "
                                    f"(orders {orders})", (c["a"], c["b"]), c["measures"], report["measures"], holm))
    if report["questionnaire"] is not None:
        _questionnaire_tables(out, report, name, holm)
    for note in report["notes"]:
        out.print(f"note: {note}")
    if not args.no_plot:
        _participant_plots(out, report, name)
    if args.csv:
        out.print(f"wrote {', '.join(str(p) for p in written)}")
    return 0


def _questionnaire_tables(out, report: dict, name, holm: bool) -> None:
    """The answers after the sessions, by condition, and their tests as the session measures have them."""
    from rich.table import Table

    q, codes = report["questionnaire"], report["conditions"]
    table = Table(title=f"the questions after each session, over the {q['participants']} participants in the "
                  "report who answered: mean (sd) n, or how many answered so")
    table.add_column("question")
    for code in codes:
        table.add_column(name(code))
    per = q["per_condition"]
    for m, words in q["measures"].items():
        table.add_row(words, *(f"{_num(per[c][m]['mean'])} ({_num(per[c][m]['sd'])}) {per[c][m]['n']}"
                               for c in codes))
    for item in q["items"]:
        if item["kind"] == "choice":
            for option in (*item["options"], "unanswered"):
                table.add_row(f"{item['id']}: {option}", *(str(per[c][item["id"]][option]) for c in codes))
        elif item["kind"] == "text":
            table.add_row(f"{item['id']}: written", *(str(per[c][item["id"]]["written"]) for c in codes))
    out.print(table)
    if not q["participants"]:
        return
    if q["omnibus"] is not None:
        out.print(_omnibus_table("the questions", [name(c) for c in codes], q["omnibus"], q["measures"]))
    for c in q["comparisons"]:
        out.print(_comparison_table(f"the questions: {name(c['a'])} against {name(c['b'])} (difference: "
                                    f"{c['a']} − {c['b']}; n: who answered both)", (c["a"], c["b"]),
                                    c["measures"], q["measures"], holm))


def _participant_plots(out, report: dict, name) -> None:
    """Each participant's sessions' cumulative steps, as ``facevalue report`` draws them."""
    from ..pilot_view import report_plot

    for person in report["participants"]:
        summaries = [{"file": f"session {s['session']}", "agent": name(s["condition"]),
                      "user": f"session {s['session']}", "task": "", "steps": s["steps_per_episode"]}
                     for s in person["sessions"] if "steps_per_episode" in s]
        if summaries:
            out.print(f"[b]{person['participant']}[/b] (order {''.join(person['order'])})")
            print(report_plot(summaries, width=out.width, color=out.is_terminal))


# --- forget ------------------------------------------------------------------------


def study_forget(args: argparse.Namespace) -> int:

    study = _open(args.folder)
    if study.state(args.participant) is not None and not args.yes:
        if not sys.stdin.isatty():
            raise StudyError(f"--participant {args.participant}: deleting their data cannot be undone; "
                             "--yes says it is meant (there is no terminal to ask in)")
        try:
            typed = input(f"delete every record and saved agent of {args.participant}? "
                          f"type {args.participant} to confirm: ").strip()
        except EOFError:
            typed = ""
        if typed != args.participant:
            raise StudyError(f"not confirmed ({typed!r} is not {args.participant!r}): nothing was deleted")
    deleted = study.forget(args.participant)
    print(f"deleted {args.participant}'s {deleted} files (records and saved agents); "
          f"{study.log_path} says when. Tables exported earlier (report --csv) still hold their rows: "
          "delete those too")
    return 0


def study_unseal(args: argparse.Namespace) -> int:
    """A sealed agent back as the ``.npz`` it was: that names its agent, so it is logged as unblinding is."""
    from ...engine.study.sealed import write_private

    study = _open(args.folder, args.key)
    reason = _reason(args, "unseal")
    archive = study.unseal(args.file)
    out = Path(args.out)
    if out.suffix != ".npz":
        raise StudyError(f"--out {args.out}: expected a file name ending in .npz")
    if out.exists():
        raise StudyError(f"--out {args.out}: already exists; expected a new file")
    try:
        write_private(out, archive)
    except OSError as error:
        raise StudyError(f"--out {args.out}: cannot write it ({error.strerror or error})") from None
    study.log("unsealed", file=Path(args.file).name, participant=Path(args.file).parent.name, by=_unblinder(),
              reason=reason)
    print(f"wrote {out} (owner-only; it names its agent: logged in {study.log_path}); "
          f"facevalue run --load-agent {out} starts from it")
    return 0


def sessions_forget(args: argparse.Namespace) -> int:
    """Deletes session records and the agents saved beside them (``-agent.npz``, ``-critic.npz``,
    a study's ``-agent.sealed``) and a study session's answers (``-answers.json``)."""
    import warnings

    from ...engine.run.record import read_session
    from ...engine.study.folder import study_of

    paths = []
    for given in args.records:
        path = Path(given)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                read_session(path)  # never delete a file that is not a record
            except ValueError as error:
                raise StudyError(f"{error}; nothing was deleted") from None
        paths.append(path)
    for path in paths:
        base = path.with_suffix("")
        gone = [p for p in (path, Path(f"{base}-agent.npz"), Path(f"{base}-critic.npz"), Path(f"{base}-agent.sealed"),
                            Path(f"{base}-answers.json")) if p.exists()]
        study = study_of(path)
        for p in gone:
            p.unlink()
        if study is not None:
            study.log("record forgotten", record=path.name, participant=path.parent.name, files=len(gone))
        print(f"deleted {', '.join(str(p) for p in gone)}" + (f" (logged in {study.log_path})" if study else ""))
    return 0


# --- the parsers -------------------------------------------------------------------


def add(sub: argparse._SubParsersAction) -> None:
    add_study(sub)
    add_sessions(sub)


def _one_line(handler):
    """A study command's ``StudyError`` is the command line's one-line error."""
    def run(args: argparse.Namespace) -> int:
        try:
            return handler(args)
        except StudyError as error:
            raise CommandError(str(error)) from None
    return run


def add_study(sub: argparse._SubParsersAction) -> None:
    study = sub.add_parser(
        "study", help=COMMANDS["study"].help,
        description="A study: each participant works with every condition (an agent and its settings), one "
        "session each, in a counterbalanced order drawn from a secret seed, blind to which is which. Records, "
        "saved agents, the screen and the messages name a condition by its code (A, B, ...) only, until the "
        "report is --unblind'ed. README: 'Running a study'.")
    which = study.add_subparsers(dest="study", metavar="ACTION", required=True)
    new = which.add_parser("new", help="make a study folder", description="Makes DIR (0700) with the config, its "
                           "SHA-256, the analysis plan (protocol.json, locked) and the allocation (a secret seed "
                           "and the codes' meaning; with --key, in a file of its own outside DIR). Without --config, "
                           "the default study: face-sarsa against task-sarsa (tuned), 4 grips, a new object every "
                           "episode, 15 episodes, 0.3 s steps.")
    new.add_argument("folder", metavar="DIR")
    new.add_argument("--config", metavar="STUDY.toml", help="the study's config (default: the default study)")
    new.add_argument("--key", metavar="FILE", help="keep the key (the allocation: which code is which agent) in "
                     "FILE, a new file outside DIR, instead of DIR/allocation.json; run, unseal and report --unblind "
                     "are then given --key FILE")
    new.set_defaults(handler=_one_line(study_new))

    run = which.add_parser("run", help="a participant's next session", description="Runs the participant's next "
                           "session in their order: a consent screen first (nothing is recorded before they "
                           "agree), then the session as facevalue run has it, blind. A crashed or quit session "
                           "is kept as incomplete; the next run asks whether to repeat it or continue.")
    run.add_argument("folder", metavar="DIR")
    run.add_argument("--participant", required=True, metavar="ID", help="a pseudonym such as P07, never a name")
    run.add_argument("--user", default="webcam", choices=("webcam", "simulated"),
                     help="webcam (a person on the study's camera; refused without one) or simulated (a dry run, "
                     "logged and exported as simulated)")
    run.add_argument("--headless", action="store_true",
                     help="no screen: a simulated participant's session as fast as it goes (scripted pilots)")
    run.add_argument("--key", metavar="FILE", help="the study's key, when study new kept it apart (--key)")
    run.add_argument("--answers", metavar="FILE", help="with --headless: the answers to the questions after the "
                     "session (TOML, or JSON for a .json: item = value, checked); without it a headless run skips "
                     "the questions")
    run.add_argument("--incomplete", choices=INCOMPLETE_CHOICES,
                     help="when the participant's session is incomplete: repeat it, or continue with the next "
                     "(default: ask)")
    run.set_defaults(handler=_one_line(study_run))

    status = which.add_parser("status", help="who has done what", description="Each participant's order and "
                              "sessions (done, incomplete, to do), by code only.")
    status.add_argument("folder", metavar="DIR")
    status.add_argument("--json", action="store_true")
    status.set_defaults(handler=_one_line(study_status))

    report = which.add_parser("report", help="the paired comparison across participants",
                              description="For each pair of conditions, paired over the participants who "
                              "completed both: total steps, presses, and steps in the first and last five "
                              "episodes, by a paired t-test and a Wilcoxon signed-rank test (scipy), the mean "
                              "difference with its 95% confidence interval and d_z; with three or more "
                              "conditions, Friedman's test of each measure and the pairs' p-values "
                              "Holm-corrected; the order effect (each session against each other, and Friedman's "
                              "test over three or more); the answers to the questions after each session, by condition, with "
                              "the same tests; the locked protocol and where the data deviate from it; each "
                              "participant's plot.")
    report.add_argument("folder", metavar="DIR")
    report.add_argument("--unblind", action="store_true", help="name each code's agent (logged in the study log, "
                        "with who and --reason)")
    report.add_argument("--reason", metavar="TEXT", help="why the study is unblinded (needed with --unblind)")
    report.add_argument("--key", metavar="FILE", help="the study's key, when study new kept it apart (--key)")
    report.add_argument("--json", action="store_true", help="the report as JSON on stdout")
    report.add_argument("--csv", metavar="OUT", help="write OUT/episodes.csv, OUT/sessions.csv and OUT/answers.csv "
                        "(tidy, long), with their codebook (OUT/codebook.json, OUT/codebook.md)")
    report.add_argument("--no-plot", action="store_true", help="no per-participant plots")
    report.set_defaults(handler=_one_line(study_report))

    unseal = which.add_parser("unseal", help="a saved agent back as its .npz (unblinds it; logged)",
                              description="A study saves agents sealed (one size, encrypted with the study's "
                              "secret) so that no file tells the conditions apart. This writes FILE's agent as "
                              "the .npz facevalue run --load-agent reads; it names the agent, so it is logged.")
    unseal.add_argument("folder", metavar="DIR")
    unseal.add_argument("file", metavar="FILE", help="a participant's sessionN-CODE-attemptM-agent.sealed")
    unseal.add_argument("--out", required=True, metavar="AGENT.npz", help="the new file to write")
    unseal.add_argument("--reason", metavar="TEXT", help="why it is unsealed (needed: it unblinds; logged with who)")
    unseal.add_argument("--key", metavar="FILE", help="the study's key, when study new kept it apart (--key)")
    unseal.set_defaults(handler=_one_line(study_unseal))

    forget = which.add_parser("forget", help="delete a participant's data",
                              description="Deletes the participant's records and saved agents (biometric data) "
                              "and logs that it was done.")
    forget.add_argument("folder", metavar="DIR")
    forget.add_argument("--participant", required=True, metavar="ID")
    forget.add_argument("--yes", action="store_true", help="do not ask (without a terminal it is needed)")
    forget.set_defaults(handler=_one_line(study_forget))


def add_sessions(sub: argparse._SubParsersAction) -> None:
    sessions = sub.add_parser("sessions", help=COMMANDS["sessions"].help,
                              description="Session records (facevalue run, pilot --record, study run).")
    which = sessions.add_subparsers(dest="sessions", metavar="ACTION", required=True)
    forget = which.add_parser("forget", help="delete records and their saved agents",
                              description="Deletes each session record and the agent and critic saved beside it "
                              "(RECORD-agent.npz, RECORD-critic.npz); in a study folder, logs it.")
    forget.add_argument("records", metavar="RECORD", nargs="+", help="session record files (.jsonl)")
    forget.set_defaults(handler=_one_line(sessions_forget))
