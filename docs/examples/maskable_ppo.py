"""MaskablePPO (sb3-contrib) on facevalue/FaceValuing-v0, as the pilot runs its agents.

The answer to "what would a user pick instead": an off-the-shelf agent, a
fresh one for each of the pilot's users (the ``default`` population, 4 grips,
a new object every episode, 15 episodes), with the pilot's users and task
seeds, so each user's totals pair with face-sarsa's and task-sarsa's in
``facevalue pilot infinite --grips 4 --users 20 --seed 0 --out DIR``.

    pip install -e '.[baselines]'
    python docs/examples/maskable_ppo.py --compare DIR/results.json --json > ppo.json

It prints the pilot's per-user lists and their mean ± std, and with
``--compare`` the paired t-tests against the pilot's agents. The landmarks
are pixels; ``VecNormalize`` scales them (running mean and std), as one
would for any unscaled observation. PPO learns only from the presses, as
the pilot's agents do.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

import facevalue.engine.envs  # noqa: F401  (registers facevalue/FaceValuing-v0)
from facevalue.engine.experiments.catalog import Setting
from facevalue.engine.experiments.jobs import Job
from facevalue.engine.experiments.json_form import json_ready
from facevalue.engine.experiments.results import FORMAT
from facevalue.engine.experiments.statistics import mean_std, paired_t_test

AGENT = "maskable-ppo"


def task_seed(user: int, seed: int, grips: int, episodes: int) -> int:
    """The pilot's task seed for this user: the same objects and first grips as its agents had."""
    return Job(Setting("infinite", grips, None), AGENT, user, episodes, seed, "default", "tuned", None).env_seed()


def train_one_user(user: int, seed: int, grips: int, episodes: int, n_steps: int) -> dict:
    """A fresh MaskablePPO with user ``user``, until it has done ``episodes`` episodes."""
    import gymnasium as gym
    import torch
    from sb3_contrib import MaskablePPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.logger import Logger
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    torch.set_num_threads(1)  # one process a user: the cores are the pool's

    class Episodes(BaseCallback):
        """Keeps each finished episode's counts; stops the run after ``episodes``."""

        def __init__(self) -> None:
            super().__init__()
            self.done: list[dict] = []

        def _on_step(self) -> bool:
            for info, end in zip(self.locals["infos"], self.locals["dones"]):
                if end:
                    counts = {k: int(info[k]) for k in ("steps", "presses", "wrong_trips", "turned_back_before_press")}
                    self.done.append({**counts, "truncated": bool(info.get("TimeLimit.truncated", False))})
            return len(self.done) < episodes

    started = time.process_time()
    # object_encoding="index": the observation docs/results/maskable-ppo.md was measured with (the object's
    # number, which SB3 one-hots); the env's default leaves it out, as each object is new
    venv = DummyVecEnv([lambda: gym.make("facevalue/FaceValuing-v0", population="default", user=user,
                                         user_seed=seed, grips=grips, objects=None, object_encoding="index")])
    venv = VecNormalize(venv, norm_obs=True, norm_obs_keys=["landmarks"], norm_reward=False)
    agent_seed = int(np.random.SeedSequence([seed, user, 0x0BB0]).generate_state(1)[0])
    model = MaskablePPO("MultiInputPolicy", venv, n_steps=n_steps, batch_size=64, seed=agent_seed, device="cpu")
    model.set_logger(Logger(None, []))  # its default makes a folder in the temp dir on every learn()
    venv.seed(task_seed(user, seed, grips, episodes))  # after the model's own seeding, which reseeds the env
    callback = Episodes()
    model.learn(total_timesteps=10**7, callback=callback)  # the callback stops it after the episodes
    done = callback.done[:episodes]
    return {"user": user, "steps": [e["steps"] for e in done], "presses": [e["presses"] for e in done],
            "wrong_trips": [e["wrong_trips"] for e in done],
            "turned_back_before_press": [e["turned_back_before_press"] for e in done],
            "truncated": [e["truncated"] for e in done], "cpu_seconds": time.process_time() - started}


def summarise(runs: list[dict]) -> dict:
    """The pilot's per-user lists and totals (``AgentSummary``'s names) for the agent."""
    total = [sum(r["steps"]) for r in runs]
    presses = [sum(r["presses"]) for r in runs]
    return {
        "total_steps": total, "presses": presses,
        "steps_per_episode": [r["steps"] for r in runs], "presses_per_episode": [r["presses"] for r in runs],
        "turned_back_before_press": [sum(r["turned_back_before_press"]) for r in runs],
        "wrong_trips": [sum(r["wrong_trips"]) for r in runs], "truncated": [sum(r["truncated"]) for r in runs],
        "summary": {"total_steps": json_ready(mean_std(total)), "presses": json_ready(mean_std(presses)),
                    "truncated_episodes": int(sum(sum(r["truncated"]) for r in runs))},
    }


def compare(agent: dict, results_path: str, grips: int) -> dict:
    """Paired t-tests of this agent against each of a pilot's agents in its 4-grip infinite setting."""
    with open(results_path, encoding="utf-8") as f:
        pilot = json.load(f)
    if pilot.get("format") != FORMAT or pilot.get("experiment") != "infinite":
        raise SystemExit(f"{results_path}: expected an infinite pilot's results ({FORMAT})")
    setting = next((s for s in pilot["settings"] if s["grips"] == grips and s["population"] == "default"), None)
    if setting is None:
        raise SystemExit(f"{results_path}: no {grips}-grip setting of the default population")
    if setting["users"] != len(agent["total_steps"]):
        raise SystemExit(f"{results_path}: {setting['users']} users, this run {len(agent['total_steps'])}: "
                         "pair them with as many --users")
    tests = {}
    for other, summary in setting["agents"].items():
        tests[other] = {m: json_ready(paired_t_test(agent[m], summary[m], m, (AGENT, other)))
                        for m in ("total_steps", "presses")}
        tests[other]["mean"] = {m: summary["summary"][m] for m in ("total_steps", "presses")}
    return tests


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--users", type=int, default=20, help="simulated users (default 20, the pilot's)")
    parser.add_argument("--episodes", type=int, default=15, help="episodes per user (default 15)")
    parser.add_argument("--seed", type=int, default=0, help="the pilot's --seed (default 0)")
    parser.add_argument("--grips", type=int, default=4, help="grips (default 4)")
    parser.add_argument("--n-steps", type=int, default=256,
                        help="PPO's rollout length (default 256: SB3's 2048 is more than most users' 15 episodes)")
    parser.add_argument("--workers", type=int, default=2, help="processes, one user each (default 2)")
    parser.add_argument("--compare", metavar="RESULTS", help="a pilot's results.json to pair the users with")
    parser.add_argument("--json", action="store_true", help="print the whole result as JSON")
    args = parser.parse_args(argv)
    for name in ("users", "episodes", "grips", "n_steps", "workers"):
        if getattr(args, name) < 1:
            parser.error(f"--{name.replace('_', '-')} {getattr(args, name)}: expected at least 1")
    started = time.perf_counter()
    with ProcessPoolExecutor(args.workers) as pool:
        runs = list(pool.map(train_one_user, range(args.users), [args.seed] * args.users, [args.grips] * args.users,
                             [args.episodes] * args.users, [args.n_steps] * args.users))
    result = {"agent": AGENT, "population": "default", "grips": args.grips, "objects": None, "users": args.users,
              "episodes": args.episodes, "seed": args.seed, "n_steps": args.n_steps, **summarise(runs),
              "elapsed_seconds": round(time.perf_counter() - started, 1),
              "cpu_seconds": round(sum(r["cpu_seconds"] for r in runs), 1)}
    if args.compare:
        result["t_tests"] = compare(result, args.compare, args.grips)
    if args.json:
        json.dump(result, sys.stdout, indent=1)
        print()
        return 0
    s = result["summary"]
    print(f"{AGENT}: {s['total_steps']['mean']:.0f} ± {s['total_steps']['std'] or 0:.0f} steps, "
          f"{s['presses']['mean']:.0f} ± {s['presses']['std'] or 0:.0f} presses over {args.episodes} episodes "
          f"({args.users} users, {s['truncated_episodes']} episodes truncated; {result['elapsed_seconds']} s)")
    for other, tests in result.get("t_tests", {}).items():
        steps, presses = tests["total_steps"], tests["presses"]
        print(f"  vs {other}: {tests['mean']['total_steps']['mean']:.0f} steps (p = {steps['p_value']:.2g}), "
              f"{tests['mean']['presses']['mean']:.0f} presses (p = {presses['p_value']:.2g})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
