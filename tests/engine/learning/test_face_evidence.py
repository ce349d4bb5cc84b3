"""The per-user evidence of what the face tells (``adapt_to_face``), on real sessions."""

import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from facevalue.engine.learning.agents import make_agent
from facevalue.engine.learning.agents.face_evidence import FaceEvidence
from facevalue.engine.learning.variants import variant
from facevalue.engine.run.session import Session
from facevalue.engine.world.task import TaskConfig
from facevalue.engine.world.users.face import head_pose
from facevalue.engine.world.users.user import SimulatedUser, UserConfig

TASK = TaskConfig(grips=4, objects=None)


def agent_config(adapt: str):
    config = replace(variant("tuned", "face-sarsa"), adapt_to_face=adapt)
    return replace(config, face_alpha=0.1) if adapt == "trust" else config


def _session(user: UserConfig, seed: int, episodes: int = 10, adapt: str = "trust"):
    agent = make_agent("face-sarsa", TASK, np.random.default_rng(seed), agent_config(adapt))
    episodes = Session(TASK, agent, SimulatedUser(user, seed), episodes=episodes, seed=seed).run()
    return agent, episodes


@pytest.mark.parametrize("seed", [0, 1])
def test_the_wait_follows_the_users_reaction_time(seed):
    quick, _ = _session(UserConfig(face_delay=0, press_delay=0, onset=1.0), seed)
    slow, _ = _session(UserConfig(face_delay=3, press_delay=3), seed)
    assert quick.evidence.ready and slow.evidence.ready
    assert quick.evidence.face_helps and slow.evidence.face_helps
    assert quick.evidence.wait <= 1 + FaceEvidence.SETTLE < 3 + FaceEvidence.SETTLE <= slow.evidence.wait
    # and the waiting rule waits that long
    assert quick.actions[0].wait == quick.evidence.wait and slow.actions[0].wait == slow.evidence.wait


def test_a_face_that_shows_nothing_is_not_used_nor_waited_for():
    agent, _ = _session(UserConfig(amplitude=0.0, landmark_noise_px=1.0), 0)
    assert agent.evidence.ready and not agent.evidence.face_helps and agent.evidence.wait == 0
    # the face part is then its bias alone
    face = agent.perception.parts[0]
    landmarks = head_pose(SimulatedUser(UserConfig(), 0).neutral, np.array([320.0, 240.0]), 60.0, 0.0)
    assert list(face(np.array([0, 0, 0, 0]), landmarks, None, agent.memory)) == [face.features.bias]
    assert face.features.last_face_present


def test_evidence_is_deterministic_and_prior_until_it_knows():
    runs = [_session(UserConfig(face_delay=1), 3, episodes=4) for _ in range(2)]
    (a, ea), (b, eb) = runs
    assert [e.steps for e in ea] == [e.steps for e in eb]
    assert np.array_equal(a.evidence.loss, b.evidence.loss)
    fresh = FaceEvidence(4, prior_wait=4)
    assert not fresh.ready and fresh.face_helps and fresh.wait == 4


@pytest.mark.parametrize("seed", [0, 1])
def test_wait_mode_shortens_the_wait_for_a_quick_face_and_keeps_it_for_a_late_one(seed):
    quick, _ = _session(UserConfig(face_delay=0, press_delay=0, onset=1.0), seed, adapt="wait")
    slow, _ = _session(UserConfig(face_delay=3, press_delay=3), seed, adapt="wait")
    prior = variant("tuned", "face-sarsa").wait_steps
    assert quick.evidence.ready and slow.evidence.ready
    assert quick.evidence.wait <= 1 + FaceEvidence.SETTLE < prior == slow.evidence.wait
    assert quick.actions[0].wait == quick.evidence.wait and slow.actions[0].wait == prior


def test_wait_mode_keeps_a_blank_face_and_the_prior_wait():
    """Only the wait is learned: a face that tells nothing is still used,
    and waited for as long as before (never longer)."""
    agent, _ = _session(UserConfig(amplitude=0.0, landmark_noise_px=1.0), 0, adapt="wait")
    assert agent.evidence.ready and not agent.evidence._tells().any()
    assert agent.evidence.face_helps and agent.evidence.wait == variant("tuned", "face-sarsa").wait_steps


def test_the_learned_waits_example_counts_every_user():
    """docs/examples/learned_waits.py, which the README's figures come from, on two users."""
    example = Path(__file__).resolve().parents[3] / "docs/examples/learned_waits.py"
    out = subprocess.run([sys.executable, str(example), "--population", "restless", "--users", "2"],
                         capture_output=True, text=True, check=True, timeout=120).stdout
    line = next(line for line in out.splitlines() if line.split()[:1] == ["restless"])
    counts = [int(part.split(":")[1]) for part in line.split(None, 1)[1].split(",")]
    assert sum(counts) == 2


def test_a_saved_agent_keeps_the_wait_it_learned(tmp_path):
    from facevalue.engine.learning.agents.io import load_agent, save_agent

    agent, _ = _session(UserConfig(face_delay=0, press_delay=0, onset=1.0), 0, adapt="wait")
    assert agent.evidence.ready and agent.evidence.wait < agent.evidence.prior_wait
    path = save_agent(tmp_path / "agent", agent.learner, face=agent.face, evidence=agent.evidence)

    def fresh():
        return make_agent("face-sarsa", TASK, np.random.default_rng(1), agent_config("wait"))

    loaded = fresh()
    load_agent(path, loaded.learner, loaded.face, loaded.evidence)
    assert loaded.evidence.ready and loaded.evidence.wait == agent.evidence.wait
    assert loaded.actions[0].wait == agent.evidence.wait
    # a file from before the wait was learned loads, and the wait is learned again
    older = save_agent(tmp_path / "older", agent.learner, face=agent.face)
    relearning = fresh()
    load_agent(older, relearning.learner, relearning.face, relearning.evidence)
    assert not relearning.evidence.ready and relearning.evidence.wait == relearning.evidence.prior_wait
    # a damaged one is refused, naming the file and the array
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files}
    arrays["evidence_trials"] = arrays["evidence_trials"][:2]
    np.savez(tmp_path / "damaged.npz", **arrays)
    with pytest.raises(ValueError, match=r"damaged\.npz: face evidence 'trials' is of shape \(2,\)"):
        load_agent(tmp_path / "damaged.npz", fresh().learner, fresh().face, fresh().evidence)
