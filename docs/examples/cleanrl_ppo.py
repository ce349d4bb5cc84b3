"""PPO on facevalue/FaceValuing-v0 in one file, in CleanRL's manner (vwxyzjn/cleanrl's ppo.py).

One simulated user, one session: the agent learns online from the user's
presses (a −1 reward each) and stops once the user has sat through
``--episodes`` episodes, the budget `facevalue baselines` gives every agent.
The action mask in ``info`` masks the policy's logits (``--no-mask-actions``
to leave it out). torch is the only extra:

    pip install torch==2.13.0
    python docs/examples/cleanrl_ppo.py --user 3 --episodes 15

Each ended episode prints its steps, presses and whether it was cut off;
the last line, the session's totals.
"""

from __future__ import annotations

import argparse
import dataclasses
import random
import time
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
import torch
import torch.nn as nn
import torch.optim as optim
from torch.distributions.categorical import Categorical

import facevalue.engine.envs  # noqa: F401  (registers facevalue/FaceValuing-v0)


@dataclass
class Args:
    seed: int = 1
    """seed of the agent's draws (torch, numpy, random)"""
    torch_deterministic: bool = True
    """torch.backends.cudnn.deterministic"""
    population: str = "default"
    """the simulated users' population (facevalue.engine.world.populations.POPULATIONS)"""
    user: int = 0
    """the user's index in its population"""
    user_seed: int = 0
    """the pilot's --seed: user `user` at this seed is the pilot's user"""
    task_seed: int = 0
    """the seed of the first reset: the objects and first grips"""
    grips: int = 4
    """grips of the task (a new object every episode)"""
    episodes: int = 15
    """episodes the user sits through: the session's budget"""
    max_steps: int = 500
    """steps after which an episode is cut off"""
    mask_actions: bool = True
    """mask the policy's logits with info["action_mask"]"""
    learning_rate: float = 2.5e-4
    """the optimizer's learning rate"""
    num_steps: int = 128
    """steps of each rollout between updates"""
    gamma: float = 0.99
    """the discount factor"""
    gae_lambda: float = 0.95
    """lambda of the generalized advantage estimate"""
    num_minibatches: int = 4
    """mini-batches of each rollout"""
    update_epochs: int = 4
    """epochs over each rollout"""
    clip_coef: float = 0.2
    """the surrogate clipping coefficient"""
    ent_coef: float = 0.01
    """the entropy's coefficient"""
    vf_coef: float = 0.5
    """the value function's coefficient"""
    max_grad_norm: float = 0.5
    """the gradients' largest norm"""


def parse_args(argv: list[str] | None = None) -> Args:
    """``Args`` from the command line (CleanRL uses tyro; argparse keeps torch the only extra)."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    for f in dataclasses.fields(Args):
        flag = f"--{f.name.replace('_', '-')}"
        if f.type in (bool, "bool"):
            parser.add_argument(flag, action=argparse.BooleanOptionalAction, default=f.default)
        else:
            parser.add_argument(flag, type=type(f.default), default=f.default)
    return Args(**vars(parser.parse_args(argv)))


def flatten(obs: dict, space: gym.spaces.Dict) -> np.ndarray:
    """The observation as one float vector: the task one-hot (gymnasium's
    ``flatten``), the face's 68 points centred on their mean and scaled by
    their spread (the landmarks are pixels), and whether no face was seen."""
    task = gym.spaces.flatten(space["task"], obs["task"])
    points = obs["landmarks"].reshape(68, 2).astype(np.float64)
    points = points - points.mean(axis=0)
    face = (points / (points.std() or 1.0)).ravel()
    return np.concatenate([task, face, [float(obs["no_face"])]]).astype(np.float32)


def layer_init(layer: nn.Linear, std: float = np.sqrt(2), bias_const: float = 0.0) -> nn.Linear:
    torch.nn.init.orthogonal_(layer.weight, std)
    torch.nn.init.constant_(layer.bias, bias_const)
    return layer


class Agent(nn.Module):
    def __init__(self, n_inputs: int, n_actions: int) -> None:
        super().__init__()
        self.critic = nn.Sequential(layer_init(nn.Linear(n_inputs, 64)), nn.Tanh(), layer_init(nn.Linear(64, 64)),
                                    nn.Tanh(), layer_init(nn.Linear(64, 1), std=1.0))
        self.actor = nn.Sequential(layer_init(nn.Linear(n_inputs, 64)), nn.Tanh(), layer_init(nn.Linear(64, 64)),
                                   nn.Tanh(), layer_init(nn.Linear(64, n_actions), std=0.01))

    def get_value(self, x: torch.Tensor) -> torch.Tensor:
        return self.critic(x)

    def get_action_and_value(self, x: torch.Tensor, mask: torch.Tensor, action: torch.Tensor | None = None):
        logits = self.actor(x).masked_fill(~mask, -1e8)  # an action the mask excludes is never drawn
        probs = Categorical(logits=logits)
        if action is None:
            action = probs.sample()
        return action, probs.log_prob(action), probs.entropy(), self.critic(x)


def main(argv: list[str] | None = None) -> dict:
    args = parse_args(argv)
    batch_size = args.num_steps
    minibatch_size = batch_size // args.num_minibatches
    random.seed(args.seed)
    np.random.seed(args.seed)
    torch.manual_seed(args.seed)
    torch.backends.cudnn.deterministic = args.torch_deterministic
    torch.set_num_threads(1)
    started = time.perf_counter()

    # env setup: one user, one session (an unseeded reset is the same user's next episode)
    env = gym.make("facevalue/FaceValuing-v0", population=args.population, user=args.user, user_seed=args.user_seed,
                   grips=args.grips, objects=None, max_steps=args.max_steps, max_episode_steps=args.max_steps)
    obs, info = env.reset(seed=args.task_seed)
    n_actions = env.action_space.n
    next_obs = torch.tensor(flatten(obs, env.observation_space))
    next_mask = torch.tensor(info["action_mask"].astype(bool) if args.mask_actions else np.ones(n_actions, bool))
    next_done = torch.zeros(())

    agent = Agent(next_obs.numel(), n_actions)
    optimizer = optim.Adam(agent.parameters(), lr=args.learning_rate, eps=1e-5)

    # storage for one rollout
    obs_buf = torch.zeros((args.num_steps, next_obs.numel()))
    masks = torch.zeros((args.num_steps, n_actions), dtype=torch.bool)
    actions = torch.zeros(args.num_steps, dtype=torch.long)
    logprobs = torch.zeros(args.num_steps)
    rewards = torch.zeros(args.num_steps)
    dones = torch.zeros(args.num_steps)
    values = torch.zeros(args.num_steps)

    episodes: list[dict] = []
    while len(episodes) < args.episodes:
        for step in range(args.num_steps):
            obs_buf[step], masks[step], dones[step] = next_obs, next_mask, next_done
            with torch.no_grad():
                action, logprob, _, value = agent.get_action_and_value(next_obs, next_mask)
            actions[step], logprobs[step], values[step] = action, logprob, value.squeeze()

            obs, reward, terminated, truncated, info = env.step(int(action))
            rewards[step] = float(reward)
            next_done = torch.tensor(float(terminated or truncated))
            if terminated or truncated:
                episodes.append({"steps": info["steps"], "presses": info["presses"], "truncated": bool(truncated)})
                e = episodes[-1]
                print(f"episode {len(episodes) - 1}: {e['steps']} steps, {e['presses']} presses"
                      + (" (cut off)" if e["truncated"] else ""), flush=True)
                if len(episodes) == args.episodes:
                    break
                obs, info = env.reset()
            next_obs = torch.tensor(flatten(obs, env.observation_space))
            next_mask = torch.tensor(info["action_mask"].astype(bool) if args.mask_actions
                                     else np.ones(n_actions, bool))
        if len(episodes) == args.episodes:
            break  # the user's budget is spent: no update on a rollout cut short

        # bootstrap value, generalized advantage estimate
        with torch.no_grad():
            next_value = agent.get_value(next_obs).squeeze()
            advantages = torch.zeros_like(rewards)
            lastgaelam = 0.0
            for t in reversed(range(args.num_steps)):
                if t == args.num_steps - 1:
                    nextnonterminal, nextvalues = 1.0 - next_done, next_value
                else:
                    nextnonterminal, nextvalues = 1.0 - dones[t + 1], values[t + 1]
                delta = rewards[t] + args.gamma * nextvalues * nextnonterminal - values[t]
                advantages[t] = lastgaelam = delta + args.gamma * args.gae_lambda * nextnonterminal * lastgaelam
            returns = advantages + values

        # optimizing the policy and value network
        b_inds = np.arange(batch_size)
        for _ in range(args.update_epochs):
            np.random.shuffle(b_inds)
            for start in range(0, batch_size, minibatch_size):
                mb = b_inds[start:start + minibatch_size]
                _, newlogprob, entropy, newvalue = agent.get_action_and_value(obs_buf[mb], masks[mb], actions[mb])
                ratio = (newlogprob - logprobs[mb]).exp()
                mb_adv = advantages[mb]
                mb_adv = (mb_adv - mb_adv.mean()) / (mb_adv.std() + 1e-8)
                pg_loss = torch.max(-mb_adv * ratio, -mb_adv * torch.clamp(ratio, 1 - args.clip_coef,
                                                                            1 + args.clip_coef)).mean()
                v_loss = 0.5 * ((newvalue.squeeze(-1) - returns[mb]) ** 2).mean()
                loss = pg_loss - args.ent_coef * entropy.mean() + v_loss * args.vf_coef
                optimizer.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(agent.parameters(), args.max_grad_norm)
                optimizer.step()

    env.close()
    total = {"steps": sum(e["steps"] for e in episodes), "presses": sum(e["presses"] for e in episodes),
             "truncated": sum(e["truncated"] for e in episodes), "seconds": round(time.perf_counter() - started, 1)}
    print(f"{args.population} user {args.user}: {total['steps']} steps, {total['presses']} presses, "
          f"{total['truncated']} of {len(episodes)} episodes cut off ({total['seconds']} s)")
    return {"episodes": episodes, **total}


if __name__ == "__main__":
    main()
