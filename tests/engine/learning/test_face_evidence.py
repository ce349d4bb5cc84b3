"""The per-user evidence of how soon the face tells the grip (``adapt_to_face=wait``), on real sessions."""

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


def _session(user: UserConfig, seed: int, episodes: int = 10):
    agent = make_agent("face-sarsa", TASK, np.random.default_rng(seed), variant("tuned", "face-sarsa"))
    episodes = Session(TASK, agent, SimulatedUser(user, seed), episodes=episodes, seed=seed).run()
    return agent, episodes


def test_evidence_is_deterministic_and_prior_until_it_knows():
    runs = [_session(UserConfig(face_delay=1), 3, episodes=4) for _ in range(2)]
    (a, ea), (b, eb) = runs
    assert [e.steps for e in ea] == [e.steps for e in eb]
    assert np.array_equal(a.evidence.loss, b.evidence.loss)
    fresh = FaceEvidence(4, prior_wait=4)
    assert not fresh.ready and fresh.wait == 4


def test_say_and_wait_kept_between_episodes_are_what_the_scores_give():
    """Pure speed: say and wait are worked out once an episode is scored,
    not at each read. Each episode's verdict equals that of evidence rebuilt
    from the same state, which has read nothing yet."""
    rng = np.random.default_rng(5)
    evidence = FaceEvidence(4, prior_wait=4)
    verdicts = set()
    for episode in range(30):
        right = int(rng.integers(4))
        for step in range(40):
            grip = int(rng.integers(4))
            tells = (0.8 if grip == right else -0.8) if episode < 15 else 0.0  # then a face gone blank
            evidence.see(rng.normal(0, 0.3, 4) + tells, grip, True, step % 6)
        evidence.end_episode(right if episode % 7 else None)  # every 7th cut off: no labels
        _ = evidence.say, evidence.wait  # read, so a stale value would be kept
        rebuilt = FaceEvidence(4, prior_wait=4)
        rebuilt.set_state(evidence.state())
        assert (evidence.say, evidence.wait) == (rebuilt.say, rebuilt.wait)
        verdicts.add((evidence.say, evidence.wait))
    assert {(1.0, 4), (1.0, 2), (0.0, 2)} <= verdicts  # prior; the face tells; it has stopped telling


@pytest.mark.parametrize("seed", [0, 1])
def test_wait_mode_shortens_the_wait_for_a_quick_face_and_keeps_it_for_a_late_one(seed):
    quick, _ = _session(UserConfig(face_delay=0, press_delay=0, onset=1.0), seed)
    slow, _ = _session(UserConfig(face_delay=3, press_delay=3), seed)
    prior = variant("tuned", "face-sarsa").wait_steps
    assert quick.evidence.ready and slow.evidence.ready
    assert quick.evidence.wait <= 1 + FaceEvidence.SETTLE < prior == slow.evidence.wait
    assert quick.actions[0].wait == quick.evidence.wait and slow.actions[0].wait == prior


def test_wait_mode_keeps_a_blank_face_and_the_prior_wait():
    """Only the wait is learned: a face that tells nothing is still used,
    and waited for as long as before (never longer)."""
    agent, _ = _session(UserConfig(amplitude=0.0, landmark_noise_px=1.0), 0)
    assert agent.evidence.ready and not agent.evidence._tells().any()
    assert agent.evidence.wait == variant("tuned", "face-sarsa").wait_steps
    # the face part is the whole face, not its bias alone
    face = agent.perception.parts[0]
    landmarks = head_pose(SimulatedUser(UserConfig(), 0).neutral, np.array([320.0, 240.0]), 60.0, 0.0)
    assert len(face(np.array([0, 0, 0, 0]), landmarks, None, agent.memory)) > 1


def test_the_learned_waits_example_counts_every_user():
    """docs/examples/learned_waits.py, which docs/results/held-out-populations.md's waits come from, on two users."""
    example = Path(__file__).resolve().parents[3] / "docs/examples/learned_waits.py"
    out = subprocess.run([sys.executable, str(example), "--population", "restless", "--users", "2"],
                         capture_output=True, text=True, check=True, timeout=120).stdout
    line = next(line for line in out.splitlines() if line.split()[:1] == ["restless"])
    counts = [int(part.split(":")[1]) for part in line.split(None, 1)[1].split(",")]
    assert sum(counts) == 2


def test_a_saved_agent_keeps_the_wait_it_learned(tmp_path):
    from facevalue.engine.learning.agents.io import load_agent, save_agent

    agent, _ = _session(UserConfig(face_delay=0, press_delay=0, onset=1.0), 0)
    assert agent.evidence.ready and agent.evidence.wait < agent.evidence.prior_wait
    path = save_agent(tmp_path / "agent", agent.learner, face=agent.face, evidence=agent.evidence)

    def fresh():
        return make_agent("face-sarsa", TASK, np.random.default_rng(1), variant("tuned", "face-sarsa"))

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


def _says(regain: float) -> list[float]:
    """The say after each episode: a face that tells (episodes 0-14), goes
    blank (15-29), then tells again (30-44)."""
    rng = np.random.default_rng(5)
    evidence = FaceEvidence(4, prior_wait=4, regain_margin=regain)
    says = []
    for episode in range(45):
        right = int(rng.integers(4))
        for step in range(40):
            grip = int(rng.integers(4))
            tells = 0.0 if 15 <= episode < 30 else (0.8 if grip == right else -0.8)
            evidence.see(rng.normal(0, 0.3, 4) + tells, grip, True, step % 6)
        evidence.end_episode(right)
        says.append(evidence.say)
    return says


def test_a_lost_say_is_regained_only_by_the_regain_margin():
    """``say_regain``: the same scores regain the say at the margin the face
    keeps it by, and not at a margin no face reaches; the say is lost alike."""
    plain, strict = _says(0.0), _says(10.0)
    lost = plain.index(0.0)
    assert 15 < lost < 30 and strict.index(0.0) == lost and plain[:lost] == strict[:lost]
    assert plain[-1] == 1.0 and set(strict[lost:]) == {0.0}
    rebuilt = FaceEvidence(4, prior_wait=4, regain_margin=10.0)
    evidence = FaceEvidence(4, prior_wait=4)
    evidence.said = 0.0
    rebuilt.set_state(evidence.state())
    assert rebuilt.said == 0.0  # saved and loaded with the agent


def test_finger_lag_counts_each_trips_first_press():
    """The steps from leaving the station to a trip's first press: none read
    before ``FINGER_TRIPS`` trips had one, their median after, and only the
    first press of a trip counts (later ones, and presses at the station, are
    not the finger's answer to the trip)."""
    evidence = FaceEvidence(4, prior_wait=4, finger=True)

    def trip(lag: int | None, extra_presses: int = 0) -> None:
        evidence.see(None, 0, True, 0, pressed=True)  # a press at the station: not a trip's
        for step in range(1, 8):
            evidence.see(None, 0, False, step, pressed=lag is not None and lag <= step <= lag + extra_presses)

    trip(1, extra_presses=3)
    trip(None)  # a trip with no press: no lag
    trip(3)
    assert evidence.finger_lag is None and evidence.finger_lags.sum() == 2
    trip(1)
    assert evidence.finger_lag == 1 and list(evidence.finger_lags[:4]) == [0, 2, 0, 1]
    trip(4), trip(5)
    assert evidence.finger_lag == 3
    evidence.end_episode(None)  # an episode's end ends the trip too
    evidence.see(None, 0, False, 1, pressed=True)
    assert evidence.finger_lags.sum() == 5
    rebuilt = FaceEvidence(4, prior_wait=4, finger=True)
    rebuilt.set_state(evidence.state())
    assert np.array_equal(rebuilt.finger_lags, evidence.finger_lags)
    older = evidence.state()
    del older["finger_lags"]  # a file saved before the lags were kept: none counted
    rebuilt.set_state(older)
    assert rebuilt.finger_lag is None
    damaged = evidence.state()
    damaged["finger_lags"][2] = -1
    with pytest.raises(ValueError, match="face evidence 'finger_lags' holds a negative count"):
        rebuilt.set_state(damaged)


@pytest.mark.parametrize("seed", [0, 1])
def test_wait_finger_drops_the_wait_for_a_blank_face_only_with_a_quick_finger(seed):
    """``wait_finger`` (``tuned``'s) on real sessions: a face that tells
    nothing is not waited for once this user presses on the first step away
    from the station, and is waited for as before with a user whose press
    comes later. Without the setting (``tuned-faint-wait``), both keep the
    prior wait. (The evidence's wait: the agent's is also 0 wherever the
    face has lost its say, ``face_say=told``, which a face that tells
    nothing does within a few episodes; the rule matters for a face that
    keeps its say but tells by less than the margin that shortens the wait.)"""
    blank = {"amplitude": 0.0, "landmark_noise_px": 1.0}
    waits = {}
    for name, press_delay, variant_name in (("quick", 0, "tuned"), ("late", 3, "tuned"),
                                            ("quick, without", 0, "tuned-faint-wait")):
        config = variant(variant_name, "face-sarsa")
        assert config.wait_finger == (variant_name == "tuned")
        agent = make_agent("face-sarsa", TASK, np.random.default_rng(seed), config)
        Session(TASK, agent, SimulatedUser(UserConfig(press_delay=press_delay, **blank), seed), episodes=10,
                seed=seed).run()
        assert agent.evidence.ready and not agent.evidence._tells().any()
        waits[name] = agent.evidence.finger_lag, agent.evidence.wait
        assert agent.actions[0].wait == round(agent.evidence.wait * agent.learner.say)
    prior = variant("tuned", "face-sarsa").wait_steps
    assert waits["quick"] == (1, 0)
    assert waits["late"][0] > 1 and waits["late"][1] == prior
    assert waits["quick, without"] == (1, prior)


@pytest.mark.parametrize("setting, refused", [
    ({"wait_finger": False}, "wait_presses is learned beside the face's evidence: it needs adapt_to_face=wait "
                             "(or --set wait_presses=0)"),
    ({"wait_presses": 0.0}, "wait_finger is learned beside the face's evidence: it needs adapt_to_face=wait "
                            "(or --set wait_finger=false)"),
    ({}, "wait_presses and wait_finger are learned beside the face's evidence: they need adapt_to_face=wait "
         "(or --set wait_presses=0 --set wait_finger=false)"),
])
def test_settings_of_the_learned_wait_need_it_and_are_named_at_once(setting, refused):
    """tuned with the learned wait turned off: each setting left on is named
    in one message, with what turns it off too."""
    config = replace(variant("tuned", "face-sarsa"), adapt_to_face="none", **setting)
    with pytest.raises(ValueError) as error:
        make_agent("face-sarsa", TASK, np.random.default_rng(0), config)
    assert str(error.value) == f"face-sarsa: {refused}"
