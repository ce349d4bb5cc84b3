"""Sealed files (a study's saved agents): one size whatever they hold, back
whole with the key, refused in one line otherwise; and io.py says what a
sealed file is instead of calling it damaged."""

from __future__ import annotations

import os

import numpy as np
import pytest

from facevalue.engine.learning.agents import make_agent
from facevalue.engine.learning.agents.io import agent_archive, load_agent, read_metadata, save_agent
from facevalue.engine.study.sealed import UNIT, padded_size, seal, unseal, write_private
from facevalue.engine.world.task import TaskConfig

KEY, OTHER = bytes(16), bytes(range(16))


def test_sealed_archives_of_any_length_are_one_size_and_come_back_whole():
    size = padded_size(1000)
    assert size % UNIT == 0 and size >= 1000 + UNIT
    blobs = [seal(bytes([7]) * n, KEY, size) for n in (0, 10, 1000, 30_000)]
    assert len({len(b) for b in blobs}) == 1
    assert [len(unseal(b, KEY)) for b in blobs] == [0, 10, 1000, 30_000]
    assert seal(b"x", KEY, size) != seal(b"x", KEY, size)  # a fresh nonce each time
    assert len(seal(bytes(size + 1), KEY, size)) > len(blobs[0])  # larger than the size: a whole size more


def test_a_wrong_key_or_a_changed_byte_is_refused_naming_the_file():
    blob = seal(b"weights", KEY, UNIT)
    with pytest.raises(ValueError, match="P01/x.sealed: its seal does not match this study's key"):
        unseal(blob, OTHER, "P01/x.sealed")
    changed = bytearray(blob)
    changed[40] ^= 1
    with pytest.raises(ValueError, match="does not match"):
        unseal(bytes(changed), KEY, "f")
    with pytest.raises(ValueError, match="f: not a sealed facevalue file"):
        unseal(b"PK\x03\x04", KEY, "f")


def test_an_archive_in_memory_is_what_save_agent_writes_and_loads_the_same(tmp_path):
    task = TaskConfig(grips=2, objects=None)
    agent = make_agent("face-sarsa", task, np.random.default_rng(0))
    agent.learner.w.weights[:] = np.random.default_rng(1).random(agent.learner.w.weights.shape)
    extra = {"agent": "A", "variant": "A"}
    plain = save_agent(tmp_path / "plain.npz", agent.learner, extra, agent.face, agent.evidence)
    old = os.umask(0)
    try:
        sealed = write_private(tmp_path / "x-agent.sealed", seal(agent_archive(agent.learner, extra, agent.face,
                                                                             agent.evidence), KEY, UNIT * 4))
    finally:
        os.umask(old)
    assert oct(sealed.stat().st_mode & 0o777) == "0o600" and not list(tmp_path.glob(".*"))
    with pytest.raises(ValueError, match=f"{sealed}: a study's sealed agent file .*facevalue study unseal"):
        read_metadata(sealed)
    (tmp_path / "back.npz").write_bytes(unseal(sealed.read_bytes(), KEY))
    for path in (plain, tmp_path / "back.npz"):
        fresh = make_agent("face-sarsa", task, np.random.default_rng(5))
        assert load_agent(path, fresh.learner, fresh.face, fresh.evidence)["agent"] == "A"
        assert np.array_equal(fresh.learner.w.weights, agent.learner.w.weights)
