"""Damaged agent files are refused when loaded, naming the file, instead of
a KeyError, or weights that load and break the agent's first step."""

import json

import numpy as np
import pytest

from facevalue.engine.learning.agents import make_agent
from facevalue.engine.learning.agents.io import load_agent, load_critic, read_metadata, save_agent, save_critic
from facevalue.engine.learning.variants import variant
from facevalue.engine.world.task import TaskConfig


def agent(name: str):
    return make_agent(name, TaskConfig(grips=2, objects=2), np.random.default_rng(0), variant("tuned", name))


def rewrite(path, out, **arrays):
    """``path``'s metadata with ``arrays`` instead of its own (a file damaged, or made by hand)."""
    meta, _ = read_metadata(path)
    with open(out, "wb") as f:
        np.savez(f, metadata=np.array(json.dumps(meta)), **arrays)
    return out


@pytest.mark.parametrize("name", ["task-sarsa", "task-ac"])
def test_metadata_without_arrays_is_refused_naming_the_file(name, tmp_path):
    saved = save_agent(tmp_path / "a.npz", agent(name).learner)
    bare = rewrite(saved, tmp_path / "bare.npz")
    with pytest.raises(ValueError, match=r"bare\.npz: holds no '(w|critic)' weights"):
        load_agent(bare, agent(name).learner)


@pytest.mark.parametrize("name, array", [("task-sarsa", "w"), ("task-ac", "critic"), ("task-ac", "theta")])
def test_nan_or_wrongly_shaped_weights_are_refused_naming_the_file(name, array, tmp_path):
    learner = agent(name).learner
    _, arrays = read_metadata(save_agent(tmp_path / "a.npz", learner))
    nan = {**arrays, array: np.full_like(arrays[array], np.nan)}
    with pytest.raises(ValueError, match=rf"nan\.npz: its '{array}' weights are not all finite numbers"):
        load_agent(rewrite(tmp_path / "a.npz", tmp_path / "nan.npz", **nan), agent(name).learner)
    shaped = {**arrays, array: arrays[array][:-1]}
    with pytest.raises(ValueError, match=rf"shape\.npz: its '{array}' weights are \(\d+, ?\d*\)?, this agent's are"):
        load_agent(rewrite(tmp_path / "a.npz", tmp_path / "shape.npz", **shaped), agent(name).learner)


def test_a_critic_with_nan_weights_is_refused(tmp_path):
    learner = agent("task-ac").learner
    saved = save_critic(tmp_path / "c.npz", learner)
    _, arrays = read_metadata(saved)
    damaged = rewrite(saved, tmp_path / "nan.npz", critic=np.full_like(arrays["critic"], np.inf))
    with pytest.raises(ValueError, match=r"nan\.npz: its 'critic' weights are not all finite"):
        load_critic(damaged, agent("task-ac").learner)


def with_config(path, out, **config):
    """``path`` as if saved by an older facevalue whose learner had ``config`` too."""
    meta, arrays = read_metadata(path)
    meta["config"] |= config
    with open(out, "wb") as f:
        np.savez(f, metadata=np.array(json.dumps(meta)), **arrays)
    return out


@pytest.mark.parametrize("name, kept, other", [
    ("face-sarsa", {"init": 0.0}, {"init": 0.5}),
    ("task-ac", {"actor_input": "state"}, {"actor_input": "both"}),
])
def test_a_file_naming_a_retired_option_loads_at_its_default_and_is_refused_otherwise(name, kept, other, tmp_path):
    """docs/results/retired-options.md: sarsa.init (its default, 0.0, loads),
    actor_critic.actor_input=both (its other values load)."""
    saved = agent(name)
    path = save_agent(tmp_path / "a.npz", saved.learner, face=saved.face, evidence=saved.evidence)
    old = with_config(path, tmp_path / "old.npz", **kept)
    fresh = agent(name)
    load_agent(old, fresh.learner, fresh.face, fresh.evidence)
    weights = "w" if name.endswith("sarsa") else "theta"
    loaded = fresh.learner.w.weights if weights == "w" else fresh.learner.theta
    assert np.array_equal(loaded, read_metadata(path)[1][weights])
    (key, value), = other.items()
    option = {"init": "sarsa.init", "actor_input": "actor_critic.actor_input"}[key]
    with pytest.raises(ValueError, match=rf"^{tmp_path / 'retired.npz'}: saved with {option}={value!r}, "
                                         r"an? (option|setting) since retired \(docs/results/retired-options.md\)"):
        load_agent(with_config(path, tmp_path / "retired.npz", **other), agent(name).learner)
    # a critic is a state value whatever its learner was saved with
    critic = save_critic(tmp_path / "c.npz", agent("task-ac").learner)
    load_critic(with_config(critic, tmp_path / "c-old.npz", actor_input="both"), agent("task-ac").learner)


def test_an_agent_saved_with_the_evidence_that_switched_the_face_off_still_loads(tmp_path):
    """Files saved while adapt_to_face could be trust or earn hold the evidence's
    ``told`` too: it no longer means anything, and is ignored."""
    saved = agent("face-sarsa")
    path = save_agent(tmp_path / "a.npz", saved.learner, face=saved.face, evidence=saved.evidence)
    _, arrays = read_metadata(path)
    older = rewrite(path, tmp_path / "older.npz", **arrays, evidence_told=np.array(True))
    fresh = agent("face-sarsa")
    load_agent(older, fresh.learner, fresh.face, fresh.evidence)
    assert fresh.evidence.episodes == saved.evidence.episodes
