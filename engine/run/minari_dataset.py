"""Session records as a Minari dataset (``facevalue export --format minari``,
the ``minari`` extra): the recorded episodes as transitions of
``facevalue/FaceValuing-v0``, in its spaces, with ``mask_in_obs=True`` (the
record holds the mask the agent saw, ``available``).

A step line holds what the agent saw before its action (``available``,
``landmarks``), the press's reward for its last action, and the task after
it; an env transition is an observation, an action, then the reward for it
and the next observation. So observation ``t`` (after action ``t``) is the
task of step line ``t`` with the face, mask and lock of line ``t + 1``, and
reward ``t`` is line ``t + 1``'s press, as ``FaceValuingEnv`` gives them:
``tests/engine/run/test_minari_dataset.py`` steps the env with a record's
actions and gets the same transitions. The last observation keeps the face
of the last step (the env senses none after an episode's end) and its
reward is 0 (the user's reaction to a grasp is never seen).

One thing a record does not hold: the grip the task started an episode
with. Where an episode's first action is a grip, observation 0 shows the
grip it chose; where it is ``up``, the grip held, as the env's.

An episode the record does not hold whole (one cut off by ``kill``, or with
a step line the reader skipped) is left out, and said. The landmarks are
kept in the env's 640×480 frame, as its observation is (a point outside it
is moved to its edge, and counted).
"""

from __future__ import annotations

import dataclasses
import os
import re
import shutil
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..landmarks import N_LANDMARKS
from ..world.task import OBJECT_SLOTS, TaskConfig
from .face_valuing import FRAME_SIZE
from .record import SessionRecord

ENV_ID = "facevalue/FaceValuing-v0"
#: The dataset's id when none is given: ``OUT/facevalue/records-v0``.
DATASET_ID = "facevalue/records-v0"

#: A dataset id as Minari spells one, ``NAMESPACE/NAME-vN`` (each part letters, digits, ``_``, ``-``, ``.``,
#: never ``..``): a folder under ``--out``, and nowhere else.
_ID = re.compile(r"(?:[A-Za-z0-9_][A-Za-z0-9_.-]*/)*[A-Za-z0-9_][A-Za-z0-9_.-]*-v\d+")

_HIGH = np.tile(np.array(FRAME_SIZE, dtype=np.float32), N_LANDMARKS)


@dataclasses.dataclass
class Episode:
    """One recorded episode as env transitions: ``observations`` holds
    ``len(actions) + 1`` of each key of the env's observation."""

    record: str
    episode: int
    observations: dict[str, np.ndarray]
    actions: np.ndarray
    rewards: np.ndarray
    terminations: np.ndarray
    truncations: np.ndarray
    #: Landmark coordinates moved to the frame's edge.
    clipped: int = 0


def check_dataset_id(dataset_id: str) -> str:
    if not _ID.fullmatch(dataset_id) or ".." in dataset_id:
        raise ValueError(f"{dataset_id}: expected NAMESPACE/NAME-vN, e.g. {DATASET_ID} (letters, digits, _, - and .)")
    return dataset_id


def record_task(record: SessionRecord) -> TaskConfig:
    """The grip task of ``record``'s header as ``FaceValuing-v0`` can have it
    (``ValueError`` naming what it cannot: Clever Hans, another track)."""
    task = record.header.get("task") if isinstance(record.header.get("task"), dict) else {}
    if "answers" in task:
        raise ValueError(f"{record.path}: a Clever Hans session; {ENV_ID} is the grip task")
    if type(task.get("grips")) is not int or not (task.get("objects") is None or type(task["objects"]) is int):
        raise ValueError(f"{record.path}: its header names no grip task (task.grips, task.objects)")
    if task.get("track_length", 10) != 10:
        raise ValueError(f"{record.path}: a track of {task['track_length']}; {ENV_ID}'s is 10")
    return TaskConfig(grips=task["grips"], objects=task.get("objects"), max_steps=task.get("max_steps", 500))


def one_task(records: list[SessionRecord]) -> TaskConfig:
    """The task every record has: a dataset has one observation space."""
    tasks = [record_task(r) for r in records]
    for record, task in zip(records, tasks):
        if task != tasks[0]:
            raise ValueError(f"a Minari dataset has one task: {records[0].path} has {_task(tasks[0])}, "
                             f"{record.path} {_task(task)}; export them apart (--dataset-id)")
    return tasks[0]


def _task(task: TaskConfig) -> str:
    return f"{task.label} and {task.max_steps} steps at most"


def env_kwargs(task: TaskConfig) -> dict:
    return {"grips": task.grips, "objects": task.objects, "max_steps": task.max_steps, "mask_in_obs": True}


def episodes(record: SessionRecord, task: TaskConfig) -> tuple[list[Episode], list[str]]:
    """The record's whole episodes as ``FaceValuing-v0`` transitions, and a
    line for each episode left out."""
    from ..world.observation import TaskObservation

    shown = TaskObservation.of(task, "auto", mask_in_obs=True)
    by_episode: dict[int, list[dict]] = {}
    for step in record.steps:
        by_episode.setdefault(step["episode"], []).append(step)
    done, left_out = [], []
    needed = ("object", "grip", "position", "action", "available", "reward", "terminated", "truncated")
    for number, steps in by_episode.items():
        why = None
        if [s["step"] for s in steps] != list(range(1, len(steps) + 1)):
            why = "a step line is missing (skipped by the reader) or out of order"
        elif not (steps[-1].get("terminated") or steps[-1].get("truncated")):
            why = "unfinished (the record ends inside it)"
        elif any(name not in s for s in steps for name in needed):
            why = f"a step line lacks one of {', '.join(needed)}"
        if why:
            left_out.append(f"{record.path}: episode {number} left out of the Minari dataset: {why}")
            continue
        done.append(_episode(record, number, steps, task, shown))
    return done, left_out


def _mask(available, n: int) -> np.ndarray:
    mask = np.zeros(n, dtype=np.int8)
    mask[list(available)] = 1
    return mask


def _episode(record: SessionRecord, number: int, steps: list[dict], task: TaskConfig, shown) -> Episode:
    n, down = len(steps), [task.down]
    obj = steps[0]["object"] % OBJECT_SLOTS if task.infinite else steps[0]["object"]
    task_obs = np.zeros((n + 1, 4), dtype=np.int64)
    masks = np.zeros((n + 1, task.n_actions), dtype=np.int8)
    faces = [steps[0].get("landmarks")]
    # before the first action: at the station, unlocked (a press there locks nothing)
    task_obs[0] = (obj, steps[0]["grip"], 0, 0)
    masks[0] = _mask(steps[0]["available"], task.n_actions)
    for t in range(1, n):  # after action t: its task, then the face and the press sensed after it
        now, sensed = steps[t - 1], steps[t]
        locked = now["position"] > 0 and sensed["available"] == down
        task_obs[t] = (obj, now["grip"], now["position"], locked)
        masks[t] = _mask(sensed["available"], task.n_actions)
        faces.append(sensed.get("landmarks"))
    last = steps[-1]
    before = steps[-2]["position"] if n > 1 else 0
    locked = before > 0 and last["available"] == down and last["position"] > 0
    task_obs[n] = (obj, last["grip"], last["position"], locked)
    masks[n] = _mask([task.down] if locked else [*range(task.grips), task.up] if last["position"] == 0
                     else [task.up, task.down], task.n_actions)
    faces.append(last.get("landmarks"))  # nothing is sensed after an episode's end
    observations = shown.encode(task_obs, masks)
    points = np.array([np.zeros(2 * N_LANDMARKS) if f is None else np.asarray(f, dtype=np.float64).reshape(-1)
                       for f in faces], dtype=np.float32)
    inside = np.clip(points, 0.0, _HIGH)
    observations["landmarks"] = inside
    observations["no_face"] = np.array([int(f is None) for f in faces], dtype=np.int64)
    rewards = np.array([float(s["reward"]) for s in steps[1:]] + [0.0])
    return Episode(record=str(record.path), episode=number, observations=observations,
                   actions=np.array([s["action"] for s in steps], dtype=np.int64), rewards=rewards,
                   terminations=np.array([bool(s["terminated"]) for s in steps]),
                   truncations=np.array([bool(s["truncated"]) for s in steps]),
                   clipped=int((inside != points).sum()))


def write(records: list[SessionRecord], out: Path | str, dataset_id: str = DATASET_ID, force: bool = False,
          progress: Callable[[int, int], None] | None = None) -> tuple[Path, int, list[str]]:
    """A Minari dataset of every whole episode of ``records`` at
    ``out/dataset_id`` (``minari.load_dataset(dataset_id)`` with
    ``MINARI_DATASETS_PATH=out``): its folder, its episodes and the lines
    that say what was left out or changed. Files owner-only (they hold
    landmarks). ``progress(done, total)``: after each record's episodes are written."""
    import gymnasium as gym
    import minari
    from minari.data_collector import EpisodeBuffer

    from .. import __version__
    from .. import envs  # noqa: F401  (registers the env the dataset names)

    check_dataset_id(dataset_id)
    task = one_task(records)
    kept, said, ends = [], [], []
    for record in records:
        found, left_out = episodes(record, task)
        kept += found
        said += left_out
        ends.append(len(kept))  # the record's episodes end there
    if not kept:
        raise ValueError("no whole episode in the records: a Minari dataset needs one")
    clipped = sum(e.clipped for e in kept)
    if clipped:
        said.append(f"{clipped} landmark coordinates lay outside {ENV_ID}'s {FRAME_SIZE[0]:g}×{FRAME_SIZE[1]:g} "
                    "frame and were moved to its edge, as the env's observation does")
    out = Path(out)
    folder = out / dataset_id
    if folder.exists():
        if not force:
            raise FileExistsError(f"{folder}: an earlier dataset {dataset_id}; expected another --out or "
                                  "--dataset-id, or --force to replace it")
        if not (folder / "data" / "metadata.json").is_file():
            raise FileExistsError(f"{folder}: is there and is no Minari dataset; it is left alone")
        shutil.rmtree(folder)
    spec = gym.spec(ENV_ID)
    spec = dataclasses.replace(spec, kwargs={**spec.kwargs, **env_kwargs(task)},
                               max_episode_steps=max(spec.max_episode_steps or 0, task.max_steps))
    buffers = [EpisodeBuffer(id=k, observations=e.observations, actions=e.actions, rewards=e.rewards,
                             terminations=e.terminations, truncations=e.truncations) for k, e in enumerate(kept)]
    agents = sorted({str(r.header.get("agent")) for r in records})
    before = os.environ.get("MINARI_DATASETS_PATH")
    umask = os.umask(0o077)  # landmarks are biometric data: the dataset is its owner's only
    os.environ["MINARI_DATASETS_PATH"] = str(out.resolve())
    try:
        with warnings.catch_warnings():  # its advice to name an author, a permalink and an evaluation env
            warnings.filterwarnings("ignore", message=r"`\w+` is set to None", category=UserWarning)
            first = next(end for end in ends if end)  # the first record with a whole episode
            dataset = minari.create_dataset_from_buffers(
                dataset_id, buffers[:first], env=spec, algorithm_name=", ".join(agents),
                description=f"{len(kept)} episodes of {len(records)} facevalue session records ({task.label}), "
                            f"exported by facevalue {__version__}. Observation 0's grip is the one the first "
                            "action chose when it chose one (a record does not hold the grip an episode started "
                            "with). The landmarks are biometric data.",
                data_format="arrow")
        for k, end in enumerate(ends):
            start = ends[k - 1] if k else 0
            if start >= first:
                dataset.storage.update_episodes(buffers[start:end])
            if progress is not None:
                progress(k + 1, len(records))
        dataset.storage.update_episode_metadata([{"record": e.record, "record_episode": e.episode} for e in kept],
                                                range(len(kept)))
    except BaseException:
        shutil.rmtree(folder, ignore_errors=True)
        raise
    finally:
        os.umask(umask)
        if before is None:
            os.environ.pop("MINARI_DATASETS_PATH", None)
        else:
            os.environ["MINARI_DATASETS_PATH"] = before
    return folder, len(kept), said
