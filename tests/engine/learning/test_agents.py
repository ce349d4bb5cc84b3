from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from facevalue.engine.learning.agents import AGENT_NAMES, AgentConfig, make_agent
from facevalue.engine.learning.variants import variant
from facevalue.engine.learning.agents.actor_critic import ActorCriticAgent, ActorCriticConfig
from facevalue.engine.learning.agents.io import load_agent, load_critic, save_agent, save_critic
from facevalue.engine.learning.agents.sarsa import SarsaAgent, SarsaConfig
from facevalue.engine.learning.agents.traces import TracedWeights
from facevalue.engine.world.task import GripSelectionEnv, TaskConfig

ALL = np.ones(3, dtype=np.int8)


def test_sarsa_step_matches_hand_computation():
    # 4 features, 3 actions, α = 0.4 normalised over 2 active features
    cfg = SarsaConfig(alpha=0.4, lam=0.5, gamma=1.0, epsilon=0.0)
    agent = SarsaAgent(4, 3, cfg, np.random.default_rng(0))
    w = np.zeros((4, 3))
    w[0, 1] = 1.0  # Q(x0, a1) = 1 makes a1 greedy in state {0, 3}
    agent.w.set_weights(w)
    a0 = agent.start(np.array([0, 3]), ALL)
    assert a0 == 1 and agent.last.value == 1.0
    # next state {1, 3}: all Q = 0, ties; reward -1
    a1 = agent.step(-1.0, np.array([1, 3]), np.array([1, 0, 0], dtype=np.int8))
    assert a1 == 0
    # δ = -1 + 0 - 1 = -2; e(x0,a1) = e(x3,a1) = 1; w += 0.2 * -2 * e
    assert agent.last.td_error == pytest.approx(-2.0)
    expected = w.copy()
    expected[[0, 3], 1] += 0.2 * -2.0
    assert np.allclose(agent.w.weights, expected)
    # end with reward 0: δ = 0 - Q(x1,a0) = 0 - 0 = 0... give -1 instead
    agent.end(-1.0)
    # δ = -1 - 0 = -1; e = γλ e_old + ψ(x1, a0): old traces 0.5, new 1
    expected[[0, 3], 1] += 0.2 * -1.0 * 0.5
    expected[[1, 3], 0] += 0.2 * -1.0 * 1.0
    assert agent.last.td_error == pytest.approx(-1.0)
    assert np.allclose(agent.w.weights, expected)
    assert np.allclose(agent.w.trace, 0.0)


def test_a_truncated_episode_bootstraps_from_where_it_stopped():
    # The step limit is not the end of the task: the last action is judged by
    # r + γQ(S', A'), not by r alone as if S' were terminal.
    cfg = SarsaConfig(alpha=1.0, lam=0.5, gamma=1.0, epsilon=0.0)
    w = np.zeros((2, 3))
    w[1] = -4.0  # S' = {1} is a bad state: Q = -4 for every action
    ended, cut = SarsaAgent(2, 3, cfg, np.random.default_rng(0)), SarsaAgent(2, 3, cfg, np.random.default_rng(0))
    for agent in (ended, cut):
        agent.w.set_weights(w)
        a = agent.start(np.array([0]), ALL)
    ended.end(0.0)
    cut.truncate(0.0, np.array([1]), ALL)
    assert ended.w.weights[0, a] == 0.0  # δ = 0 − 0
    assert cut.w.weights[0, a] == pytest.approx(-4.0)  # δ = 0 + (−4) − 0, α = 1
    assert cut.last.td_error == pytest.approx(-4.0)
    assert np.allclose(cut.w.trace, 0.0)
    with pytest.raises(RuntimeError, match="before start"):
        cut.step(0.0, np.array([0]), ALL)  # the episode is over


def test_a_truncated_actor_critic_bootstraps_its_critic():
    cfg = ActorCriticConfig(alpha_v=1.0, lam=0.0, gamma=1.0)
    agent = ActorCriticAgent(2, 3, cfg, np.random.default_rng(0))
    w = np.zeros((2, 1))
    w[1] = -4.0
    agent.critic.set_weights(w)
    agent.start(np.array([0]), ALL)
    agent.truncate(0.0, np.array([1]), ALL)
    assert agent.critic.weights[0, 0] == pytest.approx(-4.0)
    assert np.allclose(agent.theta_trace, 0.0) and np.allclose(agent.critic.trace, 0.0)


def test_actor_critic_step_matches_hand_computation():
    cfg = ActorCriticConfig(alpha_v=0.2, alpha_pi=0.9, lam=0.0, gamma=1.0,
                            value_low=-1.0, value_high=1.0, value_tiles=2, value_tilings=1)
    agent = ActorCriticAgent(3, 2, cfg, np.random.default_rng(0))
    mask = np.array([1, 1], dtype=np.int8)
    a = agent.start(np.array([0, 2]), mask)  # v = 0; actor features: tile 1 of 2, bias
    assert agent.last.value == 0.0
    psi = agent.value_features(0.0)
    assert psi.tolist() == [1, 2]
    agent.step(-1.0, np.array([1, 2]), mask)
    # δ = -1 + v(S') - v(S) = -1; critic: w[0] = w[2] = 0.1 * -1
    assert agent.last.td_error == pytest.approx(-1.0)
    assert np.allclose(agent.critic.weights[:, 0], [-0.1, 0.0, -0.1])
    # actor: π = (0.5, 0.5); ∇ = ψ ⊗ (1[b=a] - 0.5); θ += 0.9/2 · δ · ∇
    expected = np.zeros((2, 3))
    for b in range(2):
        expected[b, psi] = 0.45 * -1.0 * ((b == a) - 0.5)
    assert np.allclose(agent.theta, expected)


def test_an_actor_that_sees_the_state_learns_on_the_state_features():
    cfg = ActorCriticConfig(alpha_v=0.2, alpha_pi=0.9, lam=0.0, value_low=-1.0, value_high=1.0,
                            value_tiles=2, value_tilings=1, actor_input="state")
    agent = ActorCriticAgent(3, 2, cfg, np.random.default_rng(0))
    mask = np.array([1, 1], dtype=np.int8)
    a = agent.start(np.array([0, 2]), mask)
    agent.step(-1.0, np.array([1, 2]), mask)  # δ = -1, as above
    active = np.array([0, 2])
    assert agent.theta.shape == (2, 3)
    expected = np.zeros_like(agent.theta)
    for b in range(2):
        expected[b, active] = 0.9 / active.size * -1.0 * ((b == a) - 0.5)
    assert np.allclose(agent.theta, expected)
    # the learned preference now tells the two states apart
    _, p_seen, _ = agent.policy(0.0, mask, np.array([0, 2]))
    _, p_unseen, _ = agent.policy(0.0, mask, np.array([1]))
    assert p_seen[a] < 0.5 and p_unseen[a] == pytest.approx(0.5)


def test_an_unknown_actor_input_is_refused():
    with pytest.raises(ValueError, match="actor_input must be one of value, state, task, got 'face'"):
        ActorCriticConfig(actor_input="face")


def test_td_lambda_critic_spreads_error_over_the_trace():
    cfg = ActorCriticConfig(alpha_v=0.5, lam=0.5)
    agent = ActorCriticAgent(3, 2, cfg, np.random.default_rng(0))
    mask = np.array([1, 1], dtype=np.int8)
    agent.start(np.array([0]), mask)
    agent.step(0.0, np.array([1]), mask)  # δ = 0
    agent.end(-1.0)  # δ = -1; trace: x0 at 0.5, x1 at 1; α = 0.5 (one active)
    assert np.allclose(agent.critic.weights[:, 0], [-0.25, -0.5, 0.0])


@pytest.mark.parametrize("traces, expected", [("accumulating", -0.75), ("replacing", -0.5)])
def test_critic_traces_on_a_repeated_state(traces, expected):
    # the same state twice (as while waiting), then a press: accumulating
    # traces blame it 1 + 0.5, replacing traces once
    cfg = ActorCriticConfig(alpha_v=0.5, lam=0.5, traces=traces)
    agent = ActorCriticAgent(2, 2, cfg, np.random.default_rng(0))
    mask = np.array([1, 1], dtype=np.int8)
    agent.start(np.array([0]), mask)
    agent.step(0.0, np.array([0]), mask)  # δ = 0
    agent.end(-1.0)  # δ = -1, α = 0.5
    assert np.isclose(agent.critic.weights[0, 0], expected)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 10_000), decay=st.sampled_from([0.0, 0.3, 0.9, 0.99, 1.0]),
       n=st.sampled_from([30, 3000]), episode=st.sampled_from([97, 180]))
def test_scaled_traces_equal_dense_accumulating_traces(seed, decay, n, episode):
    # 3000 features: few enough are traced that folds touch only them;
    # 180-step episodes fold mid-episode at 0.9 as well as at their ends
    rng = np.random.default_rng(seed)
    k = 3
    fast = TracedWeights(n, k, decay)
    w = np.zeros((n, k))
    e = np.zeros((n, k))
    for t in range(400):  # long enough to fold several times at 0.9
        idx = rng.choice(n, size=4, replace=False)
        out = int(rng.integers(k))
        step = float(rng.normal())
        at = fast.positions(idx, out)
        assert fast.value(at) == pytest.approx(w[idx, out].sum(), abs=1e-8)
        fast.update(at, step)
        e *= decay
        e[idx, out] += 1.0
        w += step * e
        if t % episode == episode - 1:
            fast.clear_traces()
            e[:] = 0
    assert np.allclose(fast.weights, w, atol=1e-8)
    assert np.allclose(fast.values(np.array([0, 1, 2])), w[[0, 1, 2]].sum(axis=0), atol=1e-8)


@pytest.mark.parametrize("name", AGENT_NAMES)
def test_masked_actions_are_never_chosen(name):
    rng = np.random.default_rng(1)
    task = TaskConfig(grips=4, objects=2)
    agent = make_agent(name, task, rng)
    x = agent.features(np.array([0, 0, 0, 0]), None)
    chosen = set()
    masks = [np.array(m, dtype=np.int8) for m in ([1, 1, 1, 1, 1, 0], [0, 0, 0, 0, 1, 1], [0, 0, 0, 0, 0, 1])]
    agent.start(x, masks[0])
    for t in range(3000):
        mask = masks[t % 3]
        a = agent.step(-1.0 if t % 7 == 0 else 0.0, x, mask)
        assert mask[a] == 1
        chosen.add((t % 3, a))
    assert {a for m, a in chosen if m == 0} == {0, 1, 2, 3, 4}  # explores every allowed action


def test_mask_with_no_action_is_refused():
    agent = SarsaAgent(4, 3)
    with pytest.raises(ValueError, match="allows no action"):
        agent.start(np.array([0]), np.zeros(3, dtype=np.int8))
    with pytest.raises(ValueError, match="expected 3"):
        agent.start(np.array([0]), np.ones(4, dtype=np.int8))


@pytest.mark.parametrize("bad", [np.array([-1, 2]), np.array([0, 9]), np.array([0.5]), np.array([], dtype=int)])
def test_bad_feature_indices_are_refused(bad):
    agent = SarsaAgent(4, 3)
    with pytest.raises(ValueError, match="feature"):
        agent.start(bad, ALL)


def run_trajectory(name: str, seed: int, steps: int = 300):
    task = TaskConfig(grips=4, objects=None)
    env = GripSelectionEnv(task)
    agent = make_agent(name, task, np.random.default_rng(seed))
    face_rng = np.random.default_rng(99)
    from facevalue.engine.landmarks import template_face

    base = template_face() * 200

    def face():
        return base + face_rng.normal(0, 3, base.shape)

    obs, info = env.reset(seed=seed)
    actions = [agent.start(agent.features(obs, face()), info["action_mask"])]
    for t in range(steps):
        obs, r, term, trunc, info = env.step(actions[-1])
        if t % 9 == 0:
            r += env.press()
            info["action_mask"] = env.action_mask()
        if term or trunc:
            agent.end(r)
            obs, info = env.reset()
            actions.append(agent.start(agent.features(obs, face()), info["action_mask"]))
        else:
            actions.append(agent.step(r, agent.features(obs, face()), info["action_mask"]))
    return actions


@pytest.mark.parametrize("name", AGENT_NAMES)
def test_same_seed_same_trajectory(name):
    assert run_trajectory(name, 5) == run_trajectory(name, 5)
    assert run_trajectory(name, 5) != run_trajectory(name, 6)


def test_save_and_load_roundtrip(tmp_path):
    task = TaskConfig(grips=4, objects=None)
    for name in AGENT_NAMES:
        agent = make_agent(name, task, np.random.default_rng(0))
        x = agent.features(np.array([0, 0, 0, 0]), None)
        agent.start(x, np.ones(6, dtype=np.int8))
        agent.step(-1.0, x, np.ones(6, dtype=np.int8))
        path = save_agent(tmp_path / name, agent.learner, {"agent": name})
        fresh = make_agent(name, task, np.random.default_rng(1))
        meta = load_agent(path, fresh.learner)
        assert meta["agent"] == name and path.suffix == ".npz"
        assert path.stat().st_mode & 0o777 == 0o600
        assert np.allclose(fresh.learner.q_values(x) if "sarsa" in name else fresh.learner.critic.values(x),
                           agent.learner.q_values(x) if "sarsa" in name else agent.learner.critic.values(x))


def test_a_saved_tuned_face_agent_carries_its_expression_basis(tmp_path):
    from facevalue.engine.learning.variants import variant
    from facevalue.engine.world.populations import make_user

    task = TaskConfig(grips=4, objects=None)
    config = variant("tuned", "face-sarsa")
    agent = make_agent("face-sarsa", task, np.random.default_rng(0), config)
    user = make_user("default", 0, 0)
    obs, mask = np.array([0, 0, 0, 0]), np.ones(6, dtype=np.int8)
    agent.start(agent.features(obs, user.react()[0]), mask)
    for _ in range(60):  # past the basis' warm-up
        agent.step(0.0, agent.features(obs, user.react()[0]), mask)
    path = save_agent(tmp_path / "tuned", agent.learner, face=agent.face)
    fresh = make_agent("face-sarsa", task, np.random.default_rng(1), config)
    load_agent(path, fresh.learner, fresh.face)
    frame = user.react()[0]
    # the same frame reads the same on the loaded basis: the weights still apply
    assert np.array_equal(fresh.face(frame), agent.face(frame)) and fresh.face(frame).size > 1
    # weights without their basis are refused, not silently misread
    bare = save_agent(tmp_path / "bare", agent.learner)
    with pytest.raises(ValueError, match="holds no expression basis"):
        load_agent(bare, fresh.learner, fresh.face)


def test_loading_a_file_for_another_size_names_both(tmp_path):
    small = make_agent("face-ac", TaskConfig(grips=2, objects=None), np.random.default_rng(0))
    path = save_critic(tmp_path / "critic", small.learner)
    other = ActorCriticAgent(500, 4)
    with pytest.raises(ValueError, match="made for 9201 features, this agent's critic has 500"):
        load_critic(path, other)
    # a critic moves to a task with another number of grips
    bigger = make_agent("face-ac", TaskConfig(grips=8, objects=None), np.random.default_rng(0))
    load_critic(path, bigger.learner)
    sarsa = SarsaAgent(9201, 4)
    with pytest.raises(ValueError, match="holds a critic"):
        load_agent(path, sarsa)


def test_loading_garbage_is_a_clear_error(tmp_path):
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="not a facevalue agent file"):
        load_agent(bad, SarsaAgent(4, 3))
    with pytest.raises(ValueError, match="no such agent file"):
        load_agent(tmp_path / "missing.npz", SarsaAgent(4, 3))


def test_loading_an_empty_or_truncated_file_says_which_it_is(tmp_path):
    agent = SarsaAgent(4000, 3)
    whole = save_agent(tmp_path / "agent", agent).read_bytes()
    empty, cut = tmp_path / "empty.npz", tmp_path / "cut.npz"
    empty.write_bytes(b"")
    cut.write_bytes(whole[:5000])
    for load in (load_agent, load_critic):
        with pytest.raises(ValueError, match=f"{empty}: is empty, not a facevalue agent file"):
            load(empty, agent)
        with pytest.raises(ValueError, match=f"{cut}: is a truncated or damaged archive, not a facevalue agent file"):
            load(cut, agent)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10_000), replacing=st.booleans())
def test_fused_td_update_equals_value_then_update(seed, replacing):
    rng = np.random.default_rng(seed)
    a, b = TracedWeights(20, 2, 0.81, replacing=replacing), TracedWeights(20, 2, 0.81, replacing=replacing)
    for _ in range(300):
        idx = rng.choice(20, size=3, replace=False)
        out, target = int(rng.integers(2)), float(rng.normal())
        at = a.positions(idx, out)
        delta = target - b.value(at)
        b.update(at, 0.1 * delta)
        assert a.td_update(at, target, 0.1) == pytest.approx(delta)
    assert np.allclose(a.weights, b.weights) and np.allclose(a.trace, b.trace)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10_000), replacing=st.booleans(), decay=st.sampled_from([0.0, 0.5, 0.9]))
def test_per_feature_step_sizes_equal_the_textbook_update(seed, replacing, decay):
    # e ← γλe + αᵢxᵢ (replacing: eᵢ ← αᵢ); w ← w + δe, with δ from the weights before
    rng = np.random.default_rng(seed)
    n, k = 12, 2
    rate = rng.uniform(0.01, 0.3, n)  # fixed per feature, as a part's share is
    fast, w, e = TracedWeights(n, k, decay, replacing=replacing), np.zeros((n, k)), np.zeros((n, k))
    for t in range(400):  # folds several times at 0.9
        idx = rng.choice(n, size=3, replace=False)
        out, target = int(rng.integers(k)), float(rng.normal())
        delta = target - w[idx, out].sum()
        assert fast.td_update(fast.positions(idx, out), target, rate[idx]) == pytest.approx(delta, abs=1e-8)
        e *= decay
        e[idx, out] = rate[idx] if replacing else e[idx, out] + rate[idx]
        w += delta * e
        if t % 90 == 89:
            fast.clear_traces()
            e[:] = 0
    assert np.allclose(fast.weights, w, atol=1e-8)


def test_critic_shaped_sarsa_learns_from_the_reward_shaped_by_its_critic():
    from facevalue.engine.learning.agents.sarsa import SarsaWithCritic

    agent = SarsaWithCritic(3, 2, SarsaConfig(alpha=0.1, lam=0.0, epsilon=0.0),
                              ActorCriticConfig(alpha_v=0.5, lam=0.0), np.random.default_rng(0))
    agent.critic.set_weights(np.array([[-1.0], [0.0], [0.0]]))  # v(x0) = -1: a state the user dislikes
    mask = np.array([1, 1], dtype=np.int8)
    a = agent.start(np.array([0]), mask)
    agent.step(0.0, np.array([1]), mask)
    # shaped reward 0 + v(x1) - v(x0) = +1: Q(x0, a) = 0.1 * (1 + 0 - 0); the critic's δ = 1
    assert agent.w.weights[0, a] == pytest.approx(0.1)
    assert agent.critic.weights[:, 0] == pytest.approx([-0.5, 0.0, 0.0])
    agent.end(-1.0)  # shaped: -1 - v(x1) = -1; the critic's δ = -1
    assert agent.critic.weights[1, 0] == pytest.approx(-0.5)


def test_a_face_sarsas_critic_leaves_out_the_task_and_carries_to_other_grips_and_objects(tmp_path):
    from facevalue.engine.learning.variants import variant
    from facevalue.engine.landmarks import template_face

    small = make_agent("face-sarsa", TaskConfig(grips=4, objects=4), np.random.default_rng(0),
                       variant("tuned", "face-sarsa"))
    small.learner.critic.set_weights(np.random.default_rng(1).normal(size=(small.learner.critic.n_features, 1)))
    path = save_critic(tmp_path / "critic", small.learner, face=small.face)
    big = make_agent("face-sarsa", TaskConfig(grips=8, objects=None), np.random.default_rng(0),
                     replace(variant("tuned", "face-sarsa"), sarsa_critic="shaping"))
    assert big.learner.n_features != small.learner.n_features
    load_critic(path, big.learner, big.face)
    # the same face and history, whatever the object and grip, are valued the same in both
    face = template_face() * 200 + 100
    for obs_small, obs_big in (([0, 0, 0, 0], [0, 0, 0, 0]), ([3, 2, 0, 0], [5, 7, 0, 0])):
        values = []
        for agent, obs in ((small, obs_small), (big, obs_big)):
            x = agent.learner._critic_view(agent.features(np.array(obs), face))
            values.append(agent.learner.critic.value(agent.learner.critic.positions(x)))
        assert values[0] == pytest.approx(values[1])


def test_a_saved_face_sarsa_keeps_the_critic_beside_it(tmp_path):
    from facevalue.engine.learning.variants import variant

    task = TaskConfig(grips=4, objects=4)
    agent = make_agent("face-sarsa", task, np.random.default_rng(0), variant("tuned", "face-sarsa"))
    agent.learner.critic.set_weights(np.random.default_rng(1).normal(size=(agent.learner.critic.n_features, 1)))
    path = save_agent(tmp_path / "agent", agent.learner, face=agent.face)
    again = make_agent("face-sarsa", task, np.random.default_rng(0), variant("tuned", "face-sarsa"))
    load_agent(path, again.learner, again.face)
    assert np.array_equal(again.learner.critic.weights, agent.learner.critic.weights)


def test_a_sarsa_critic_is_an_agent_option():
    task = TaskConfig(grips=2, objects=None)
    agent = make_agent("face-sarsa", task, np.random.default_rng(0), AgentConfig(sarsa_critic="shaping"))
    assert agent.learner.critic.n_features == agent.learner.n_features


def test_face_alpha_gives_each_part_its_own_step_size():
    # parts: features 0-2 the face, 3-5 the rest; one update from zero weights
    agent = SarsaAgent(6, 2, SarsaConfig(alpha=0.3, lam=0.0, epsilon=0.0), np.random.default_rng(0),
                       parts=(np.array([0, 0, 0, 1, 1, 1]), (0.2, 0.3)))
    mask = np.ones(2, dtype=np.int8)
    a = agent.start(np.array([0, 1, 4]), mask)
    agent.end(-1.0)  # δ = -1: two face features share 0.2, the one other feature takes 0.3
    expected = np.zeros((6, 2))
    expected[[0, 1], a] = -0.1
    expected[4, a] = -0.3
    assert np.allclose(agent.w.weights, expected)
    # and a face agent built with face_alpha splits its perception that way
    config = replace(variant("tuned", "face-sarsa"), face_alpha=0.05)
    face_agent = make_agent("face-sarsa", TaskConfig(grips=4, objects=None), np.random.default_rng(0), config)
    face_size = face_agent.perception.parts[0].size
    assert face_agent.learner._rates.tolist() == [0.05, config.sarsa.alpha]
    assert (face_agent.learner._parts[:face_size] == 0).all() and (face_agent.learner._parts[face_size:] == 1).all()
