"""The project's own agent as a Gymnasium client of its env: the loop a user of the env writes."""


def episode_ends_through_the_env(agent, env, n: int, seed: int) -> list[tuple[dict, bool]]:
    """``n`` episodes of ``agent`` on ``env`` (first reset seeded): each one's
    last ``info`` and whether the step limit cut it off."""
    ends = []
    obs, info = env.reset(seed=seed)
    start, reward = True, 0.0
    while len(ends) < n:
        x = agent.perceive(obs["task"], obs["landmarks"].reshape(68, 2), reward, info).x
        action = agent.start(x, info["action_mask"]) if start else agent.step(reward, x, info["action_mask"])
        start = False
        obs, reward, terminated, truncated, info = env.step(action)
        if terminated:
            agent.end(reward)
        elif truncated:
            agent.truncate(reward, agent.perceive(obs["task"], obs["landmarks"].reshape(68, 2), 0.0, info).x,
                           info["action_mask"])
        if terminated or truncated:
            ends.append((info, truncated))
            (obs, info), start, reward = env.reset(), True, 0.0
    return ends
