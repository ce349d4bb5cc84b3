"""Saving and loading learners: one ``.npz`` holding the weights and a JSON
metadata entry (what the agent is, its settings and sizes).

Loading goes into an agent built the same way, so a file made for another
feature or action count is refused with both sizes named. A file whose
settings name an option since retired (docs/results/retired-options.md)
loads if the option had its default, and is refused naming it otherwise.
"""

from __future__ import annotations

import dataclasses
import io
import json
import os
import zipfile
from pathlib import Path

import numpy as np

from ... import __version__
from .sarsa import SarsaAgent

FORMAT = "facevalue-agent/1"

#: Settings of a learner's config (saved as the metadata's ``config``) since
#: retired, by the learner's kind: the option as ``--set`` named it, and its
#: default. A file saved with the default loads (the option changed nothing).
RETIRED_SETTINGS: dict[str, dict[str, tuple[str, object]]] = {
    "sarsa": {"init": ("sarsa.init", 0.0)},
}
#: Values of a setting since retired, the setting kept for its other values.
RETIRED_VALUES: dict[str, dict[str, tuple[str, tuple]]] = {
    "actor-critic": {"actor_input": ("actor_critic.actor_input", ("both",))},
}


def _metadata(learner, part: str, extra: dict | None) -> dict:
    return {
        "format": FORMAT,
        "version": __version__,
        "part": part,
        "kind": learner.kind,
        "n_features": learner.critic.n_features if part == "critic" else learner.n_features,
        "n_actions": learner.n_actions,
        "config": dataclasses.asdict(learner.config),
        **(extra or {}),
    }


def _write(path, arrays: dict, meta: dict) -> Path:
    path = Path(path)
    if path.suffix != ".npz":
        path = path.with_name(path.name + ".npz")
    path.parent.mkdir(parents=True, exist_ok=True)
    # weights learned from a face are the person's data too: owner-only
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    os.fchmod(fd, 0o600)  # also when the file was already there
    with os.fdopen(fd, "wb") as f:
        np.savez(f, metadata=np.array(json.dumps(meta)), **arrays)
    return path


#: How a study's sealed agent file begins (``engine.study.sealed``): it opens only with the study's key.
SEALED_MAGIC = b"facevalue-sealed/"


def read_metadata(path) -> tuple[dict, dict]:
    path = Path(path)
    try:
        with path.open("rb") as f:
            sealed = f.read(len(SEALED_MAGIC)) == SEALED_MAGIC
    except OSError:
        sealed = False
    if sealed:
        raise ValueError(f"{path}: a study's sealed agent file (its agent stays hidden until the study is "
                         "unblinded); 'facevalue study unseal DIR FILE --out AGENT.npz' gives the .npz")
    try:
        with np.load(path, allow_pickle=False) as data:
            meta = json.loads(str(data["metadata"]))
            arrays = {k: data[k] for k in data.files if k != "metadata"}
    except FileNotFoundError:
        raise ValueError(f"{path}: no such agent file") from None
    except (OSError, KeyError, ValueError, EOFError, zipfile.BadZipFile) as error:
        # numpy's own message would suggest loading it with pickles allowed
        what = {EOFError: "is empty, ", zipfile.BadZipFile: "is a truncated or damaged archive, "}.get(type(error), "")
        raise ValueError(f"{path}: {what}not a facevalue agent file (expected the .npz archive facevalue "
                         "saves an agent or critic in)") from None
    if meta.get("format") != FORMAT:
        raise ValueError(f"{path}: format {meta.get('format')!r}, expected {FORMAT!r}")
    return meta, arrays


def _check_retired(path, meta: dict) -> None:
    """Refuses a file saved with a retired option at other than its default."""
    config = meta.get("config") if isinstance(meta.get("config"), dict) else {}
    kind = meta.get("kind")
    for field, (option, default) in RETIRED_SETTINGS.get(kind, {}).items():
        if field in config and config[field] != default:
            raise ValueError(f"{path}: saved with {option}={config[field]!r}, an option since retired "
                             f"(docs/results/retired-options.md); this facevalue has only its default, {default!r}")
    for field, (option, values) in RETIRED_VALUES.get(kind, {}).items():
        if config.get(field) in values:
            raise ValueError(f"{path}: saved with {option}={config[field]!r}, a setting since retired "
                             "(docs/results/retired-options.md)")


def _a(word: str) -> str:
    return ("an " if word[:1] in "aeio" else "a ") + word


def _saved_with(meta: dict) -> str:
    """How the app's session that saved the file was started, as options,
    so a size mismatch says what to run with ("" for files without it)."""
    if "grips" not in meta:
        return ""
    objects = "--infinite" if meta.get("objects") is None else f"--objects {meta['objects']}"
    agent = f"--agent {meta['agent']} " if "agent" in meta else ""  # the kind too, or the advice fails again
    return (f"; it was saved by {meta.get('agent', 'an agent')} with {agent}--grips {meta['grips']} {objects} "
            f"--variant {meta.get('variant', 'tuned')}: start with those")


def _check(path, meta: dict, learner, part: str) -> None:
    if meta["part"] != part and not (part == "critic" and meta["kind"] == "actor-critic"):
        raise ValueError(f"{path}: holds {_a(meta['part'])} ({meta['kind']}), expected {_a(part)}")
    n_features, whose = (learner.critic.n_features, "this agent's critic") if part == "critic" else \
        (learner.n_features, "this agent")
    if meta["n_features"] != n_features:
        raise ValueError(f"{path}: made for {meta['n_features']} features, {whose} has {n_features}{_saved_with(meta)}")
    if part != "critic" and meta["n_actions"] != learner.n_actions:
        raise ValueError(f"{path}: made for {meta['n_actions']} actions, this agent has {learner.n_actions}"
                         f"{_saved_with(meta)}")


def _weights(path, arrays: dict, name: str, like: np.ndarray) -> np.ndarray:
    """``arrays[name]``, refused naming the file when it is missing, of
    another shape than ``like``, or not finite (NaN weights would load and
    then break the agent's first step)."""
    if name not in arrays:
        raise ValueError(f"{path}: holds no {name!r} weights; expected the arrays facevalue saves an agent with")
    weights = arrays[name]
    if weights.shape != like.shape:
        raise ValueError(f"{path}: its {name!r} weights are {weights.shape}, this agent's are {like.shape}")
    if not np.issubdtype(weights.dtype, np.number) or not np.isfinite(weights).all():
        raise ValueError(f"{path}: its {name!r} weights are not all finite numbers (NaN, infinite or "
                         "not numbers): a damaged file")
    return weights


_BASIS = "basis_"  # prefix of the face features' per-user state in a file


def _face_state(face) -> dict:
    return {} if face is None else {_BASIS + k: v for k, v in face.state().items()}


def _load_face_state(path, arrays: dict, face) -> None:
    """Weights learned on a user's expression basis need that basis."""
    if face is None or not face.state():
        return
    state = {k[len(_BASIS):]: v for k, v in arrays.items() if k.startswith(_BASIS)}
    if not state:
        raise ValueError(f"{path}: holds no expression basis, and this agent's face features need one "
                         "(it was saved by an older facevalue or without its face features)")
    for key, value in state.items():
        if np.issubdtype(value.dtype, np.number) and not np.isfinite(value).all():
            raise ValueError(f"{path}: its expression basis ({key!r}) holds NaN or infinite values: a damaged file")
    face.set_state(state)


_EVIDENCE = "evidence_"  # prefix of what the agent learned of how soon this user's face tells


def save_agent(path, learner, extra: dict | None = None, face=None, evidence=None) -> Path:
    """The whole learner: weights (and the actor's), settings and sizes,
    ``face``'s per-user state (``FaceFeatures``) when it has one, and
    ``evidence`` (``FaceEvidence``: the wait it learned for this user)."""
    return _write(path, _agent_arrays(learner, face, evidence), _metadata(learner, "agent", extra))


def agent_archive(learner, extra: dict | None = None, face=None, evidence=None) -> bytes:
    """The bytes ``save_agent`` would write, in memory (a study seals them
    before anything reaches the disk)."""
    buffer = io.BytesIO()
    np.savez(buffer, metadata=np.array(json.dumps(_metadata(learner, "agent", extra))),
             **_agent_arrays(learner, face, evidence))
    return buffer.getvalue()


def _agent_arrays(learner, face, evidence) -> dict:
    if isinstance(learner, SarsaAgent):
        arrays = {"w": learner.w.weights}
        if hasattr(learner, "critic"):  # a Sarsa with a critic beside it keeps that too
            arrays["critic"] = learner.critic.weights
        if hasattr(learner, "task_view"):  # and one whose face earns its say, its task-only learner
            arrays["task_view"] = learner.task_view.weights
    else:
        arrays = {"critic": learner.critic.weights, "theta": learner.theta}
        if hasattr(learner, "task_critic"):  # one whose face earns its say: its task-only critic
            arrays["task_critic"] = learner.task_critic.weights
    if evidence is not None:
        arrays |= {_EVIDENCE + k: v for k, v in evidence.state().items()}
    return arrays | _face_state(face)


def _load_evidence(path, arrays: dict, evidence) -> None:
    """A file from before the wait was learned has none: the agent then learns it again."""
    state = {k[len(_EVIDENCE):]: v for k, v in arrays.items() if k.startswith(_EVIDENCE)}
    if evidence is None or not state:
        return
    try:
        evidence.set_state(state)
    except ValueError as error:
        raise ValueError(f"{path}: {error}: a damaged file, or one saved with other face settings") from None


def load_agent(path, learner, face=None, evidence=None) -> dict:
    meta, arrays = read_metadata(path)
    _check_retired(path, meta)
    _check(path, meta, learner, "agent")
    if meta["kind"] != learner.kind:
        raise ValueError(f"{path}: holds {_a(meta['kind'])} agent, this one is {_a(learner.kind)}{_saved_with(meta)}")
    if isinstance(learner, SarsaAgent):
        learner.w.set_weights(_weights(path, arrays, "w", learner.w.weights))
        if hasattr(learner, "critic") and "critic" in arrays:
            learner.critic.set_weights(_weights(path, arrays, "critic", learner.critic.weights))
        if hasattr(learner, "task_view"):
            if "task_view" not in arrays:
                raise ValueError(f"{path}: holds no task-only learner (task_view), which this agent's "
                                 f"face_say needs{_saved_with(meta)}")
            learner.task_view.set_weights(_weights(path, arrays, "task_view", learner.task_view.weights))
    else:
        learner.critic.set_weights(_weights(path, arrays, "critic", learner.critic.weights))
        learner.theta[:] = _weights(path, arrays, "theta", learner.theta)
        learner.theta_trace[:] = 0.0
        if hasattr(learner, "task_critic"):
            if "task_critic" not in arrays:
                raise ValueError(f"{path}: holds no task-only critic (task_critic), which this agent's "
                                 f"face_say needs{_saved_with(meta)}")
            learner.task_critic.set_weights(_weights(path, arrays, "task_critic", learner.task_critic.weights))
    _load_face_state(path, arrays, face)
    _load_evidence(path, arrays, evidence)
    return meta


def save_critic(path, learner, extra: dict | None = None, face=None) -> Path:
    """The critic alone (of an actor-critic, or of a ``SarsaWithCritic``):
    the user's value function, which carries to other tasks (with the face
    features' per-user state it was learned on)."""
    return _write(path, {"critic": learner.critic.weights} | _face_state(face), _metadata(learner, "critic", extra))


def load_critic(path, learner, face=None) -> dict:
    """A critic loads whatever retired option its learner was saved with:
    none of them changed what a critic is (a state value over the features)."""
    meta, arrays = read_metadata(path)
    _check(path, meta, learner, "critic")
    learner.critic.set_weights(_weights(path, arrays, "critic", learner.critic.weights))
    _load_face_state(path, arrays, face)
    return meta
