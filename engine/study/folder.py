"""The study folder: what ``facevalue study new`` writes and every other
``study`` command reads.

    DIR/                         0700
      study.toml                 the config as given (names the conditions, not their codes)
      study.json                 the config's SHA-256, when it was made, by which facevalue
      allocation.json            the secret seed and which code is which condition
      log.jsonl                  who did what when, one event a line, append-only
      participants/ID/           0700, a participant's records and saved agents:
        sessionN-CODE-attemptM.jsonl, sessionN-CODE-attemptM-agent.npz

Only ``allocation.json`` says which code is which agent; the run reads it
to build the agent and says nothing of it, the report reads it with
``--unblind``. Everything else names a condition by its code.
"""

from __future__ import annotations

import fcntl
import json
import os
import re
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path

from .. import __version__
from ..errors import ConfigError
from . import StudyError
from .allocation import Allocation
from .config import StudyConfig, config_hash, parse_config

STUDY_FORMAT = "facevalue-study/1"
#: A participant's ID in files: a pseudonym (letters, digits, - and _, with a digit), never a name.
PSEUDONYM = re.compile(r"(?=.*[0-9])[A-Za-z0-9_-]{1,24}")
_RECORD = re.compile(r"session(\d+)-([A-Z])-attempt(\d+)\.jsonl")


def check_pseudonym(participant: str) -> str:
    if not PSEUDONYM.fullmatch(participant):
        raise StudyError(f"--participant {participant!r}: expected a pseudonym such as P07 (1 to 24 letters, "
                         "digits, - or _, at least one digit), never a person's name")
    return participant


def _private_file(path: Path, text: str) -> None:
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(fd, "w", encoding="utf-8") as f:
        f.write(text)


@dataclass
class Attempt:
    path: Path
    number: int
    episodes: int
    complete: bool


@dataclass
class SessionState:
    """One of a participant's sessions: ``number`` 1, 2, … in their order."""

    number: int
    code: str
    attempts: list[Attempt] = field(default_factory=list)
    skipped: bool = False

    @property
    def status(self) -> str:
        """``complete``, ``incomplete`` (tried, none finished), ``skipped``
        (incomplete, and the next run went on past it) or ``to do``."""
        if any(a.complete for a in self.attempts):
            return "complete"
        if self.skipped:
            return "skipped"
        return "incomplete" if self.attempts else "to do"

    @property
    def record(self) -> Attempt | None:
        """The attempt the report uses: the first complete one."""
        return next((a for a in self.attempts if a.complete), None)


@dataclass
class ParticipantState:
    participant: str
    slot: int
    order: list[str]
    sessions: list[SessionState]
    forgotten: bool = False

    @property
    def next(self) -> SessionState | None:
        """The session the next run is for (an incomplete one asks first)."""
        return next((s for s in self.sessions if s.status in ("to do", "incomplete")), None)


class Study:
    """An existing study folder, its config checked against the hash it was made with."""

    def __init__(self, folder: Path | str) -> None:
        self.folder = Path(folder)
        if not (self.folder / "study.json").is_file():
            raise StudyError(f"{self.folder}: not a study folder (no study.json); "
                             "'facevalue study new DIR' makes one")
        self.text = (self.folder / "study.toml").read_text(encoding="utf-8")
        meta = json.loads((self.folder / "study.json").read_text(encoding="utf-8"))
        if meta.get("format") != STUDY_FORMAT:
            raise StudyError(f"{self.folder}/study.json: expected {STUDY_FORMAT}, got {meta.get('format')!r}")
        if meta.get("config_sha256") != config_hash(self.text):
            raise StudyError(f"{self.folder}/study.toml: changed since 'study new' (its SHA-256 is not the one in "
                             "study.json); a study keeps one config: put it back, or start a new study")
        self.config: StudyConfig = parse_config(self.text, f"{self.folder}/study.toml")
        self.config_hash = meta["config_sha256"]

    # --- making one ------------------------------------------------------------

    @classmethod
    def create(cls, folder: Path | str, text: str) -> Study:
        """Writes a new study folder for the config ``text`` (checked first)."""
        folder = Path(folder)
        config = parse_config(text)
        if folder.exists() and (not folder.is_dir() or any(folder.iterdir())):
            raise StudyError(f"{folder}: already exists and is not empty; expected a new folder for the study")
        folder.mkdir(mode=0o700, parents=True, exist_ok=True)
        os.chmod(folder, 0o700)  # records of faces: the owner's only, whatever the umask
        _private_file(folder / "study.toml", text)
        _private_file(folder / "allocation.json", json.dumps(Allocation.draw(config).to_json()) + "\n")
        _private_file(folder / "study.json", json.dumps({
            "format": STUDY_FORMAT, "config_sha256": config_hash(text), "created": time.time(),
            "facevalue": __version__}, indent=1) + "\n")
        study = cls(folder)
        study.log("created", conditions=len(config.conditions))
        return study

    # --- the log ------------------------------------------------------------------

    @property
    def log_path(self) -> Path:
        return self.folder / "log.jsonl"

    def log(self, event: str, **fields) -> None:
        fd = os.open(self.log_path, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o600)
        with os.fdopen(fd, "a", encoding="utf-8") as f:
            f.write(json.dumps({"event": event, "time": round(time.time(), 3), **fields}) + "\n")

    def events(self) -> list[dict]:
        if not self.log_path.is_file():
            return []
        events = []
        for line in self.log_path.read_text(encoding="utf-8").splitlines():
            try:
                events.append(json.loads(line))
            except ValueError:
                continue  # a line torn by a crash: the records themselves say what happened
        return events

    # --- the allocation (unblinding) ---------------------------------------------

    def allocation(self) -> Allocation:
        path = self.folder / "allocation.json"
        try:
            return Allocation.from_json(json.loads(path.read_text(encoding="utf-8")))
        except (OSError, ValueError, KeyError) as error:
            raise StudyError(f"{path}: cannot read the allocation ({error})") from None

    # --- participants ---------------------------------------------------------------

    def participant_folder(self, participant: str) -> Path:
        return self.folder / "participants" / check_pseudonym(participant)

    def participants(self) -> list[ParticipantState]:
        """Every enrolled participant, in the order they came."""
        return [self.state(e["participant"]) for e in self.events() if e["event"] == "enrolled"]

    def state(self, participant: str) -> ParticipantState | None:
        """What ``participant`` has done (``None``: not enrolled)."""
        events = [e for e in self.events() if e.get("participant") == participant]
        enrolled = next((e for e in events if e["event"] == "enrolled"), None)
        if enrolled is None:
            return None
        sessions = [SessionState(n, code) for n, code in enumerate(enrolled["order"], start=1)]
        skipped = {e["session"] for e in events if e["event"] == "skipped"}
        folder = self.participant_folder(participant)
        for path in sorted(folder.glob("session*-attempt*.jsonl")) if folder.is_dir() else []:
            match = _RECORD.fullmatch(path.name)
            if not match or not 1 <= int(match[1]) <= len(sessions):
                continue
            episodes = _episodes_in(path)
            sessions[int(match[1]) - 1].attempts.append(
                Attempt(path, int(match[3]), episodes, episodes >= self.config.episodes))
        for s in sessions:
            s.attempts.sort(key=lambda a: a.number)
            s.skipped = s.number in skipped
        return ParticipantState(participant, enrolled["slot"], enrolled["order"], sessions,
                                forgotten=any(e["event"] == "forgotten" for e in events))

    def enroll(self, participant: str) -> ParticipantState:
        """``participant``'s state, enrolled at their first run with the
        allocation's next order. Two runs starting at once (two terminals)
        take turns, so that they never take the same place in it."""
        check_pseudonym(participant)
        fd = os.open(self.log_path, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o600)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX)
            if self.state(participant) is None:
                slot = sum(e["event"] == "enrolled" for e in self.events())
                self.log("enrolled", participant=participant, slot=slot,
                         order=self.allocation().order(self.config, slot))
            return self.state(participant)
        finally:
            os.close(fd)  # and with it the lock

    @staticmethod
    def next_attempt(session: SessionState) -> int:
        return 1 + max((a.number for a in session.attempts), default=0)

    def record_name(self, session: SessionState) -> str:
        return f"session{session.number}-{session.code}-attempt{self.next_attempt(session)}.jsonl"

    def forget(self, participant: str) -> int:
        """Deletes ``participant``'s records and saved agents; logs it. Returns the files deleted."""
        state = self.state(participant)
        if state is None:
            raise StudyError(f"--participant {participant}: not in this study; "
                             f"'facevalue study status {self.folder}' lists who is")
        folder = self.participant_folder(participant)
        files = [p for p in folder.rglob("*") if p.is_file()] if folder.is_dir() else []
        if folder.is_dir():
            shutil.rmtree(folder)
        self.log("forgotten", participant=participant, files=len(files))
        return len(files)


def _episodes_in(path: Path) -> int:
    """The finished episodes a record holds, counted without reading its
    steps (``status`` reads every record): the writer puts ``type`` first,
    and a line torn by a crash has no closing brace."""
    with path.open(encoding="utf-8", errors="replace") as f:
        return sum(line.startswith('{"type":"episode"') and line.endswith("}\n") for line in f)


def study_of(record: Path) -> Study | None:
    """The study a record file belongs to, if it is in one's participants/ folder."""
    for parent in Path(record).resolve().parents:
        if (parent / "study.json").is_file() and (parent / "participants").is_dir():
            try:
                return Study(parent)
            except (StudyError, ConfigError, OSError, ValueError):
                return None
    return None
