"""How long the tuned face agent has learned to wait for each user's face:
the pilot's own face-sarsa sessions (infinite objects, the same users, task
and agent seeds as ``facevalue pilot infinite``), and the wait each agent
holds at the end of its session, counted per population.

    python docs/examples/learned_waits.py [--grips 4] [--users 20] [--seed 101] [--population all]
"""

from __future__ import annotations

import argparse
from collections import Counter

import numpy as np

from facevalue.engine.experiments.jobs import Job
from facevalue.engine.experiments.pilot import PilotConfig, plan
from facevalue.engine.learning.agents import make_agent
from facevalue.engine.run.builder import build_session

AGENT = "face-sarsa"


def learned_wait(job: Job) -> int | None:
    """The wait the agent of ``job`` holds after its session (None: its evidence was never ready)."""
    task = job.setting.task_config(job.max_steps)
    agent = make_agent(job.agent, task, np.random.default_rng(job.agent_seed()), job.config)
    built = build_session(task, agent, job.user_spec(), episodes=job.episodes, seed=job.env_seed())
    try:
        built.session.run()
    finally:
        built.close()
    evidence = agent.evidence
    return evidence.wait if evidence is not None and evidence.ready else None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--grips", type=int, default=4)
    parser.add_argument("--users", type=int, default=20)
    parser.add_argument("--seed", type=int, default=101)
    parser.add_argument("--population", default="all")
    parser.add_argument("--variant", default="tuned")
    args = parser.parse_args()
    pilot = PilotConfig("infinite", users=args.users, seed=args.seed, population=args.population,
                        variant=args.variant, grips=(args.grips,))
    jobs = [job for job in plan(pilot) if job.agent == AGENT]  # the pilot's own jobs
    print(f"wait held after {pilot.episodes} episodes ({args.variant}, {args.grips} grips, seed {args.seed}): "
          "users per wait")
    for population in pilot.populations:
        waits = Counter(learned_wait(job) for job in jobs if job.population == population)
        shown = ", ".join(f"{'not ready' if w is None else w}: {n}" for w, n in sorted(waits.items(), key=str))
        print(f"  {population:9s} {shown}")


if __name__ == "__main__":
    main()
