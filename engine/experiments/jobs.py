"""A job is one (setting, agent, user) session, picklable, run wherever the
executor puts it. Every random draw of a job comes from (seed, setting,
agent, user index), so results depend on neither the number of workers nor
the order jobs finish in.

Pairing: user ``i`` is ``make_user(population, i, seed)``, made afresh for
each agent, and the task's seed (the objects and the initial grips) for user
``i`` is the same for every agent of a setting.
"""

from __future__ import annotations

import dataclasses
import time
import zlib
from dataclasses import KW_ONLY, dataclass
from typing import Any

import numpy as np

from ..specs import UserSpec
from .setting import Setting


def _tag(text: str) -> int:
    return zlib.crc32(text.encode())


@dataclass(frozen=True)
class Job:
    """One session: an agent with a user in a setting. Picklable."""

    setting: Setting
    agent: str
    user: int
    episodes: int
    seed: int
    population: str
    variant: str
    #: This agent's settings (``engine.learning.agents.AgentConfig``, frozen).
    config: Any
    _: KW_ONLY
    max_steps: int = 500
    #: Folder for a session record, or ``None`` (no record).
    record_dir: str | None = None
    #: Prefix of the record's file name: one per pilot run.
    run_id: str = ""
    #: How the agent gets the face (``engine.sensor.sensors.SENSORS``).
    sensor: str = "landmarks"

    def agent_seed(self) -> np.random.SeedSequence:
        return np.random.SeedSequence([self.seed, _tag(self.setting.name), _tag(self.agent), self.user])

    def env_seed(self) -> int:
        """The task's seed: the same for every agent with this user here."""
        ss = np.random.SeedSequence([self.seed, _tag(self.setting.name), _tag("task"), self.user])
        return int(ss.generate_state(1)[0])

    def source_seed(self) -> int:
        """Transfer: the seed of the source task the critic learns in: the
        same objects and initial grips for a user whatever setting the critic
        is then given to; the training learner's draws are seeded from it and
        the user too, so each user has one critic for every setting."""
        ss = np.random.SeedSequence([self.seed, _tag("transfer-source"), self.user])
        return int(ss.generate_state(1)[0])

    @property
    def record_name(self) -> str:
        return f"{self.run_id}{self.setting.experiment}-{self.setting.name}-{self.agent}-user{self.user:03d}.jsonl"

    def user_spec(self) -> UserSpec:
        return UserSpec(self.population, self.user, self.seed)

    def header(self, **seeds) -> dict:
        """The session record's header fields (the builder adds the task and the user)."""
        return {
            "agent": self.agent,
            "blind": False,
            "app": "facevalue pilot",
            "experiment": self.setting.experiment,
            "setting": self.setting.name,
            "seed": self.seed,
            "seeds": {"agent": self.agent_seed().entropy, "task": self.env_seed(),
                      "user": [self.population, self.user, self.seed], **seeds},
            "episodes": self.episodes,
            "variant": self.variant,
            "agent_config": dataclasses.asdict(self.config),
            "sensor": self.sensor,
        }


@dataclass(frozen=True)
class JobResult:
    """One session's episodes, as plain lists (cheap to send between processes)."""

    steps: list[int]
    presses: list[int]
    turned_back_before_press: list[int]
    wrong_trips: list[int]
    truncated: list[bool]
    cpu_seconds: float = 0.0
    record: str | None = None
    #: ``--sensor tracker``, an agent that sees the face: frames the
    #: landmarker read, and those it found no face in (else ``None``).
    frames: int | None = None
    no_face_frames: int | None = None

    @classmethod
    def of(cls, episodes, start: float, record=None, camera=None) -> JobResult:
        """From a session's episodes; ``start``: ``time.process_time()`` when the job began."""
        return cls(
            steps=[e.steps for e in episodes],
            presses=[e.presses for e in episodes],
            turned_back_before_press=[e.turned_back_before_press for e in episodes],
            wrong_trips=[e.wrong_trips for e in episodes],
            truncated=[bool(e.truncated) for e in episodes],
            cpu_seconds=time.process_time() - start,
            record=None if record is None else str(record),
            frames=None if camera is None else camera.frames,
            no_face_frames=None if camera is None else camera.no_face_frames,
        )


def job_session(job: Job, **build):
    """The job's agent and its session (``build_session``'s, not yet run)
    with the job's user and sensor; ``build``: more of ``build_session``'s
    arguments (a record, ``on_step``…)."""
    from ..learning.agents import make_agent
    from ..run.builder import build_session

    task = job.setting.task_config(job.max_steps)
    agent = make_agent(job.agent, task, np.random.default_rng(job.agent_seed()), job.config)
    built = build_session(task, agent, job.user_spec(), episodes=job.episodes, seed=job.env_seed(), **build)
    built.session.camera = camera = webcam(job, built.user)
    built.session.body_sensor = body_sensor(job, camera)
    return agent, built


def session_job(job: Job) -> JobResult:
    """One session of a named agent with a simulated user."""
    start = time.process_time()
    _, built = job_session(job, header=job.header(), record_dir=job.record_dir, record_name=job.record_name)
    try:
        episodes = built.session.run()
    finally:
        built.close()
    return JobResult.of(episodes, start, built.record_path, built.session.camera)


def body_sensor(job: Job, camera=None):
    """The body language the job's agent reads beyond the face
    (``modalities``), as its ``--sensor`` reports it; ``None``: the face alone."""
    from ..names import sees_face
    from ..sensor.body_sensing import session_body_sensor
    from ..sensor.simulated import camera_seed

    if not sees_face(job.agent) or job.config is None:
        return None
    seed = camera_seed(job.population, job.user, job.seed).spawn(3)[2]  # apart from the webcam's own draws
    return session_body_sensor(job.sensor, job.config.body_modalities, seed, camera)


def webcam(job: Job, user):
    """The job's ``--sensor`` webcam (``tracker``: on this worker's
    landmarker), or ``None``: the landmarks as they are. Only for an agent
    that sees the face: the others never read it, so their sessions are the
    same whichever the sensor."""
    from ..names import sees_face
    from ..sensor.simulated import session_camera
    from ..world.task import STEP_SECONDS

    if not sees_face(job.agent):
        return None
    modalities = job.config.modalities.split(",") if job.config is not None else ("face",)
    return session_camera(job.sensor, user, job.population, job.user, job.seed, step_seconds=STEP_SECONDS,
                          modalities=modalities)
