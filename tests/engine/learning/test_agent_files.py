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
