"""The study folder: what ``facevalue study new`` writes and every other
``study`` command reads.

    DIR/                         0700
      study.toml                 the config as given (names the conditions, not their codes)
      study.json                 the config's SHA-256, when it was made, by which facevalue
      protocol.json              the analysis plan (the protocol lock), with the config's SHA-256
      allocation.json            the secret seed and which code is which condition (the key;
                                 elsewhere with study new --key FILE), its SHA-256 in study.json
      log.jsonl                  who did what when, one event a line, append-only
      participants/ID/           0700, a participant's records and saved agents:
        sessionN-CODE-attemptM.jsonl, sessionN-CODE-attemptM-agent.sealed,
        sessionN-CODE-attemptM-answers.json (the questions after the session)
      locks/ID.lock              held (flock) while ID's session runs; gone after

Everything in it is 0700 (folders) or 0600 (files) whatever the umask.

Only ``allocation.json`` (the key) says which code is which agent; the run
reads it to build the agent and says nothing of it, the report reads it
with ``--unblind``. Everything else names a condition by its code. A key
kept apart (``study new --key FILE``) is not in the folder at all: the
commands that need it are given it (``--key FILE``), and it is checked
against the SHA-256 ``study.json`` keeps, as the folder's own is.
"""

from __future__ import annotations

import fcntl
import json
import math
import os
import re
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path

from .. import __version__
from ..errors import ConfigError
from ..locks import take_lock
from . import StudyError
from .allocation import Allocation
from .config import CODES, StudyConfig, config_hash, parse_config
from .protocol import protocol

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


def private_dir(path: Path | str) -> Path:
    """``path`` and every missing folder above it made 0700, whatever the
    umask (``mkdir(parents=True)`` makes the parents by the umask alone)."""
    path = Path(path)
    missing = []
    for folder in (path, *path.parents):
        if folder.exists():
            break
        missing.append(folder)
    for folder in reversed(missing):
        try:
            folder.mkdir(mode=0o700)
        except FileExistsError:
            continue  # made at the same time by another run: still checked below
        os.chmod(folder, 0o700)
    if not path.is_dir():
        raise StudyError(f"{path}: is not a folder")
    return path


#: How an attempt ended: its episodes all done; quit (the app ended before
#: them); killed (by a signal, logged with its name; or outright, no end in
#: the log and no run holds the participant); running (a run holds the
#: participant now).
ENDINGS = ("done", "quit", "killed", "running")


@dataclass
class Attempt:
    path: Path
    number: int
    episodes: int
    complete: bool
    #: Who it was: ``webcam`` (a person, on ``camera``) or ``simulated``;
    #: ``None`` when the log does not say (a study from before it did).
    user: str | None = None
    camera: str | None = None
    #: When the participant agreed (the log's time), and the seconds to its end.
    started: float | None = None
    seconds: float | None = None
    ended: str = "killed"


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
        """The session the next run is for (an incomplete one asks first):
        the first to do or incomplete, else the first skipped (one left
        incomplete and gone past can still be repeated at the end)."""
        return self.next_after(set())

    def next_after(self, passed: set[int]) -> SessionState | None:
        """``next``, leaving out the sessions numbered in ``passed``."""
        left = [s for s in self.sessions if s.number not in passed]
        return next((s for s in left if s.status in ("to do", "incomplete")),
                    next((s for s in left if s.status == "skipped"), None))


class Study:
    """An existing study folder, its config checked against the hash it was made with."""

    def __init__(self, folder: Path | str, key: Path | str | None = None) -> None:
        self.folder = Path(folder)
        #: Where the allocation is kept when it is not in the folder (``study new --key``).
        self.key = None if key is None else Path(key)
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
        self.meta = meta
        #: The analysis plan locked at ``study new`` (``None``: a study made before there was one).
        self.protocol: dict | None = None
        if "protocol_sha256" in meta:
            path = self.folder / "protocol.json"
            try:
                text = path.read_text(encoding="utf-8")
            except OSError as error:
                raise StudyError(f"{path}: cannot read the study's protocol ({error.strerror or error})") from None
            if config_hash(text) != meta["protocol_sha256"] or json.loads(text).get("config_sha256") != self.config_hash:
                raise StudyError(f"{path}: changed since 'study new' (its SHA-256 is not the one in study.json); "
                                 "the analysis plan is locked when the study is made: put it back")
            self.protocol = json.loads(text)

    # --- making one ------------------------------------------------------------

    @classmethod
    def create(cls, folder: Path | str, text: str, key: Path | str | None = None) -> Study:
        """Writes a new study folder for the config ``text`` (checked first);
        the allocation to ``key`` instead of the folder when it is given (a
        new file, outside the folder)."""
        folder = Path(folder)
        if key is not None:
            key = Path(key)
            if key.exists():
                raise StudyError(f"--key {key}: already exists; expected a new file for the study's key")
            if folder.resolve() in (key.resolve(), *key.resolve().parents):
                raise StudyError(f"--key {key}: is inside the study folder {folder}; expected a place apart from "
                                 "it (another disk, a stick), so that the folder alone does not unblind the study")
        config = parse_config(text)
        if isinstance(config.camera, str):  # a video or image folder is checked now, not at the first session
            from ..run.live_config import parse_camera

            try:
                parse_camera(config.camera)
            except ValueError as error:
                raise ConfigError("study.camera", f"is {config.camera!r}: {str(error).split(': ', 1)[-1]}") from None
        if folder.exists() and not folder.is_dir():
            raise StudyError(f"{folder}: is a file, not a folder; expected a new folder to make the study in "
                             "(a study's config is given with --config STUDY.toml)")
        if folder.exists() and any(folder.iterdir()):
            raise StudyError(f"{folder}: already exists and is not empty; expected a new folder for the study")
        allocation = json.dumps(Allocation.draw(config).to_json()) + "\n"
        if key is not None:
            private_dir(key.parent)
            _private_file(key, allocation)
        private_dir(folder)
        os.chmod(folder, 0o700)  # records of faces: the owner's only, whatever the umask
        _private_file(folder / "study.toml", text)
        if key is None:
            _private_file(folder / "allocation.json", allocation)
        created = time.time()
        plan = json.dumps(protocol(config, config_hash(text), created), indent=1) + "\n"
        _private_file(folder / "protocol.json", plan)
        _private_file(folder / "study.json", json.dumps({
            "format": STUDY_FORMAT, "config_sha256": config_hash(text), "created": created,
            "facevalue": __version__, "allocation_sha256": config_hash(allocation),
            "key_apart": key is not None, "protocol_sha256": config_hash(plan)}, indent=1) + "\n")
        study = cls(folder, key)
        study.log("created", conditions=len(config.conditions), key_apart=key is not None)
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

    @property
    def key_apart(self) -> bool:
        """Whether the allocation is kept apart from the folder (``study new --key``)."""
        return bool(self.meta.get("key_apart"))

    def allocation(self) -> Allocation:
        """The allocation (the key), checked against the SHA-256 ``study new``
        kept of it: a hand-edited one, or another study's, is refused."""
        if self.key is None and self.key_apart:
            raise StudyError(f"{self.folder}: its key (the allocation) is kept apart from the folder (study new "
                             "--key): expected --key FILE, the file study new wrote")
        path = self.key or self.folder / "allocation.json"
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as error:
            raise StudyError(f"{path}: cannot read the allocation ({getattr(error, 'strerror', None) or error})") \
                from None
        expected = self.meta.get("allocation_sha256")
        if expected is not None and config_hash(text) != expected:
            raise StudyError(f"{path}: not the allocation 'study new' wrote for {self.folder} (its SHA-256 is not "
                             "the one in study.json): a changed or another study's allocation is refused; "
                             "expected the file as it was written")
        try:
            allocation = Allocation.from_json(json.loads(text))
        except (ValueError, KeyError, TypeError) as error:
            raise StudyError(f"{path}: cannot read the allocation ({error})") from None
        k = len(self.config.conditions)
        if sorted(allocation.codes) != list(CODES[:k]) or sorted(allocation.codes.values()) != list(range(k)):
            raise StudyError(f"{path}: its codes {allocation.codes} are not the study's {k} conditions, each once")
        return allocation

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
        # skipped until repeated: a later attempt of it clears the mark
        skipped = {e["session"] for e in events if e["event"] == "skipped"}
        consented = {e["record"]: e for e in events if e["event"] == "consented" and "record" in e}
        ended = {e["record"]: e for e in events if e["event"] == "ended" and "record" in e}
        running = self.running(participant)
        folder = self.participant_folder(participant)
        for path in sorted(folder.glob("session*-attempt*.jsonl")) if folder.is_dir() else []:
            match = _RECORD.fullmatch(path.name)
            if not match or not 1 <= int(match[1]) <= len(sessions):
                continue
            episodes = _episodes_in(path)
            start, end = consented.get(path.name, {}), ended.get(path.name)
            attempt = Attempt(path, int(match[3]), episodes, episodes >= self.config.episodes,
                              user=start.get("user"), camera=start.get("camera"), started=start.get("time"))
            if end is not None and "time" in end and attempt.started is not None:
                attempt.seconds = round(end["time"] - attempt.started, 3)
            attempt.ended = "done" if attempt.complete else \
                "quit" if end is not None and end.get("how") != "killed" else "killed"
            sessions[int(match[1]) - 1].attempts.append(attempt)
        for s in sessions:
            s.attempts.sort(key=lambda a: a.number)
            s.skipped = s.number in skipped
        if running is not None:  # the attempt the run holding them began (none before they agree)
            mine = [a for x in sessions for a in x.attempts
                    if a.ended == "killed" and a.started is not None and a.started >= running.get("since", math.inf)]
            for a in mine:
                a.ended = "running"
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
                twin = next((e["participant"] for e in self.events() if e["event"] == "enrolled"
                             and e["participant"].casefold() == participant.casefold()), None)
                if twin is not None:
                    raise StudyError(f"--participant {participant}: too like {twin}, who is enrolled (the two would "
                                     f"share a folder where case is not told apart); expected {twin} or another "
                                     "pseudonym")
                slot = sum(e["event"] == "enrolled" for e in self.events())
                self.log("enrolled", participant=participant, slot=slot,
                         order=self.allocation().order(self.config, slot))
            return self.state(participant)
        finally:
            os.close(fd)  # and with it the lock

    # --- one run a participant at a time -------------------------------------------

    def _lock_path(self, participant: str) -> Path:
        return self.folder / "locks" / f"{check_pseudonym(participant)}.lock"

    def lock(self, participant: str) -> ParticipantLock:
        """Holds ``participant`` for this process (until ``release``, or the
        process ends however it ends: the kernel drops a ``flock``). A second
        run of the same participant, from another terminal or machine on the
        same folder, is refused while it is held."""
        path = self._lock_path(participant)
        private_dir(path.parent)
        fd, held = take_lock(path)
        if fd is None:
            holder = _holder(held)
            said = f" (pid {holder['pid']}, since {holder['when']})" if holder else ""
            raise StudyError(f"{participant}'s session is running elsewhere{said}; "
                             "a participant has one session at a time")
        os.ftruncate(fd, 0)
        os.pwrite(fd, (json.dumps({"pid": os.getpid(), "since": round(time.time(), 3),
                                   "when": time.strftime("%Y-%m-%d %H:%M:%S")}) + "\n").encode(), 0)
        return ParticipantLock(path, fd)

    def running(self, participant: str) -> dict | None:
        """The run holding ``participant`` now (its pid and since when), or ``None``."""
        try:
            fd = os.open(self._lock_path(participant), os.O_RDONLY)
        except (OSError, StudyError):
            return None
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
            fcntl.flock(fd, fcntl.LOCK_UN)
            return None
        except BlockingIOError:
            return _holder(os.pread(fd, 500, 0)) or {}
        finally:
            os.close(fd)

    # --- sealed agents ----------------------------------------------------------------

    def sealed_size(self) -> int:
        """The one size of every agent this study saves: room for the largest
        of its conditions' agents (built fresh for the study's task)."""
        import numpy as np

        from ..learning.agents import make_agent
        from ..learning.agents.io import agent_archive
        from ..learning.variants import variant
        from ..world.task import TaskConfig
        from .sealed import padded_size

        task = TaskConfig(grips=self.config.grips, objects=self.config.objects)
        largest = 0
        for c in self.config.conditions:
            agent = make_agent(c.agent, task, np.random.default_rng(0), variant(c.variant, c.agent))
            extra = {"agent": "A", "variant": "A", "steps": 0, "seed": 0, "grips": 0, "objects": None,
                     "record": str(self.folder.resolve() / "participants" / ("P" * 24) / ("x" * 40))}
            largest = max(largest, len(agent_archive(agent.learner, extra, agent.face, agent.evidence)))
        return padded_size(largest)

    def save_sealed(self, path: Path | str, archive: bytes) -> Path:
        """``archive`` (an agent's ``.npz``) sealed to the study's one size, 0600."""
        from .sealed import seal, write_private

        return write_private(path, seal(archive, self.allocation().secret(), self.sealed_size()))

    def unseal(self, path: Path | str) -> bytes:
        from .sealed import unseal

        try:
            blob = Path(path).read_bytes()
        except OSError as error:
            raise StudyError(f"{path}: cannot read it ({error.strerror or error})") from None
        try:
            return unseal(blob, self.allocation().secret(), str(path))
        except ValueError as error:
            raise StudyError(str(error)) from None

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
        if state.forgotten:
            raise StudyError(f"--participant {participant}: already forgotten; nothing is left to delete")
        held = self.lock(participant)  # never while their session runs
        try:
            folder = self.participant_folder(participant)
            files = [p for p in folder.rglob("*") if p.is_file()] if folder.is_dir() else []
            if folder.is_dir():
                shutil.rmtree(folder)
            self.log("forgotten", participant=participant, files=len(files))
        finally:
            held.release()
        return len(files)


@dataclass
class ParticipantLock:
    """A participant held by this process (``Study.lock``)."""

    path: Path
    fd: int

    def release(self) -> None:
        if self.fd < 0:
            return
        try:
            self.path.unlink(missing_ok=True)  # while still held: the next run makes a new one
        finally:
            os.close(self.fd)
            self.fd = -1


def _holder(held: bytes) -> dict | None:
    """Who holds a participant's lock, from what it wrote in the lock file."""
    try:
        holder = json.loads(held.decode("utf-8"))
        return holder if isinstance(holder, dict) and {"pid", "since", "when"} <= holder.keys() else None
    except (OSError, ValueError):
        return None  # written as we read it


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
