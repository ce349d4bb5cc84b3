import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from facevalue.engine.world.task import GripSelectionEnv, TaskConfig


def perfect_episode(env: GripSelectionEnv) -> int:
    obs, info = env.reset()
    obs, _, terminated, truncated, info = env.step(env.preferred_grip())
    steps = 1
    while not (terminated or truncated):
        obs, _, terminated, truncated, info = env.step(env.config.up)
        steps += 1
    assert terminated and not truncated
    return steps


def test_passes_gymnasium_env_checker():
    check_env(GripSelectionEnv(), skip_render_check=True)
    check_env(GripSelectionEnv(TaskConfig(grips=8, objects=None)), skip_render_check=True)


@pytest.mark.parametrize("grips,objects", [(2, 2), (4, 8), (8, None)])
def test_perfect_policy_takes_exactly_11_steps(grips, objects):
    env = GripSelectionEnv(TaskConfig(grips=grips, objects=objects))
    env.reset(seed=3)
    assert [perfect_episode(env) for _ in range(20)] == [11] * 20


def test_masks_follow_the_station_rule():
    env = GripSelectionEnv(TaskConfig(grips=3, objects=2), strict=True)
    _, info = env.reset(seed=0)
    assert info["action_mask"].dtype == np.int8
    assert info["action_mask"].tolist() == [1, 1, 1, 1, 0]  # grips + up at the station
    _, _, _, _, info = env.step(3)
    assert info["action_mask"].tolist() == [0, 0, 0, 1, 1]  # up/down away from it
    with pytest.raises(ValueError, match="grip_1 is not available at position 1"):
        env.step(0)


def test_each_mask_handed_out_is_the_callers_own():
    env = GripSelectionEnv(TaskConfig(grips=3, objects=2))
    env.reset(seed=0)
    mask = env.action_mask()
    mask[:] = 0  # the env's three masks are made once: a caller's writes must not reach them
    assert env.action_mask().tolist() == [1, 1, 1, 1, 0]
    _, _, _, _, info = env.step(3)
    info["action_mask"][:] = 1
    assert env.action_mask().tolist() == [0, 0, 0, 1, 1]


def test_press_gives_minus_one_and_locks_until_station():
    env = GripSelectionEnv(TaskConfig(grips=2, objects=2), strict=True)
    env.reset(seed=0)
    env.step(2)
    env.step(2)
    assert env.press() == -1.0
    assert env.action_mask().tolist() == [0, 0, 0, 1]
    with pytest.raises(ValueError, match="locked"):
        env.step(2)
    _, _, _, _, info = env.step(3)
    assert info["action_mask"].tolist() == [0, 0, 0, 1]
    _, _, _, _, info = env.step(3)
    assert env.position == 0 and info["action_mask"].tolist() == [1, 1, 1, 0]
    assert env.presses == 1


def test_wrong_grip_at_object_does_not_end_and_task_never_rewards():
    env = GripSelectionEnv(TaskConfig(grips=2, objects=1, max_steps=30))
    env.reset(seed=0, options={"grip": 0})
    wrong = 1 - env.preferred_grip()
    env.step(wrong)
    rewards, ends = [], []
    for _ in range(15):
        _, r, terminated, truncated, _ = env.step(env.config.up)
        rewards.append(r)
        ends.append(terminated)
    assert env.position == 10 and not any(ends) and set(rewards) == {0.0}


def test_an_unavailable_action_is_a_flagged_step_in_which_nothing_moves():
    env = GripSelectionEnv(TaskConfig(grips=2, objects=1))
    obs, _ = env.reset(seed=0)
    after, _, _, _, info = env.step(3)  # down at the station
    assert info["unavailable_action"] and (after == obs).all() and env.steps == 1


def test_step_limit_truncates():
    env = GripSelectionEnv(TaskConfig(grips=2, objects=1, max_steps=5))
    env.reset(seed=0)
    results = [env.step(env.action_mask().nonzero()[0][0]) for _ in range(5)]
    assert [r[3] for r in results] == [False] * 4 + [True]


def test_infinite_setting_never_repeats_an_object():
    env = GripSelectionEnv(TaskConfig(grips=4, objects=None))
    seen = [env.reset(seed=1 if i == 0 else None)[0][0] for i in range(50)]
    assert len(set(seen)) == 50


def test_preferred_grip_is_not_in_the_observation():
    # two users with different preferences see identical observations
    a = GripSelectionEnv(TaskConfig(grips=4, objects=2), preference=lambda o: 0)
    b = GripSelectionEnv(TaskConfig(grips=4, objects=2), preference=lambda o: 3)
    assert (a.reset(seed=5)[0] == b.reset(seed=5)[0]).all()


@pytest.mark.parametrize("bad", [99, -1, "up", None])
def test_unknown_action_is_a_clear_error(bad):
    env = GripSelectionEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="unknown action"):
        env.step(bad)


def test_bad_config_is_refused():
    with pytest.raises(ValueError, match="grips"):
        TaskConfig(grips=0)
