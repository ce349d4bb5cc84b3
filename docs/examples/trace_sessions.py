"""Where an agent's steps go: the pilot's own sessions (the same users, seeds
and sensor as ``pooled_pilot.py``), counted episode by episode. The traces
in docs/results/presses.md and actor-critic.md come from it.

    python docs/examples/trace_sessions.py --population quick --grips 4 --seeds 0-4 --users 20
        --sensor tracker-model --run tuned=face-sarsa --run nowait=face-sarsa:wait_steps=0 [--json OUT]

Each ``--run LABEL=AGENT[:KEY=VALUE,...]`` is an agent of ``--variant`` with
those settings changed. For each episode it counts the steps, the presses,
the steps at the station and away from it, the grip changes (the grip held
differs from the last step's), the steps the waiting rule forced
(``WaitForFace``), and, at the episode's start, the wait and the face's say.
It prints each run's totals a session and their means per episode, the
paired change of each run against the first, and for a face agent that
learns its wait, the runs split by the wait it held in its last episode.
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from facevalue.engine.experiments.jobs import Job, job_session
from facevalue.engine.experiments.setting import Setting
from facevalue.engine.experiments.statistics import paired_t_test
from facevalue.engine.learning.agents.actions import WaitForFace
from pooled_pilot import configured, seeds_of  # beside this file: the same seeds and settings

#: What each episode's row counts, in the order printed.
COUNTS = ("steps", "presses", "truncated", "station", "away", "changes", "forced")


def parse_run(text: str) -> tuple[str, str, tuple[str, ...]]:
    """``LABEL=AGENT[:KEY=VALUE,...]`` -> (label, agent, changes)."""
    label, sep, rest = text.partition("=")
    agent, _, changes = rest.partition(":")
    if not sep or not label or not agent:
        raise argparse.ArgumentTypeError(f"--run {text!r}: expected LABEL=AGENT[:KEY=VALUE,...]")
    return label, agent, tuple(c for c in changes.split(",") if c)


def trace(job: Job) -> list[dict]:
    """One session of ``job`` (the pilot's: ``job_session``), a row per episode."""
    counts: dict = defaultdict(int)
    last_grip: list[int | None] = [None]
    rows: list[dict] = []

    def on_step(step) -> None:
        counts["station" if step.position == 0 else "away"] += 1
        counts["changes"] += last_grip[0] is not None and step.grip != last_grip[0]
        last_grip[0] = step.grip

    def on_episode(episode) -> None:
        nonlocal start
        rows.append({"steps": episode.steps, "presses": episode.presses, "truncated": int(episode.truncated),
                     **{k: counts[k] for k in ("station", "away", "changes", "forced")}, **start})
        counts.clear()
        last_grip[0] = None
        start = at_start()

    agent, built = job_session(job, on_step=on_step, on_episode=on_episode)
    waiter = next((w for w in agent.actions if isinstance(w, WaitForFace)), None)
    if waiter is not None:  # count the steps it forces (the mask it leaves has one action)
        mask = waiter.mask

        def counted(m):
            out = mask(m)
            counts["forced"] += waiter._waited
            return out
        waiter.mask = counted

    def at_start() -> dict:
        return {"wait": waiter.wait if waiter is not None else 0, "say": float(getattr(agent.learner, "say", 1.0))}

    start = at_start()
    try:
        built.session.run()
    finally:
        built.close()
    return rows


def main(argv: list[str] | None = None) -> None:
    a = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    a.add_argument("--population", default="default", help="one population")
    a.add_argument("--grips", type=int, default=4)
    a.add_argument("--seeds", default="101-105", help="a seed or a range (default: the development seeds)")
    a.add_argument("--users", type=int, default=20)
    a.add_argument("--sensor", default="landmarks")
    a.add_argument("--variant", default="tuned")
    a.add_argument("--episodes", type=int, default=15)
    a.add_argument("--run", type=parse_run, action="append", required=True, metavar="LABEL=AGENT[:KEY=VALUE,...]")
    a.add_argument("--workers", type=int, default=2)
    a.add_argument("--json", type=Path, help="write every episode's row here")
    args = a.parse_args(argv)
    labels = [label for label, _, _ in args.run]
    if len(set(labels)) != len(labels):
        a.error(f"--run labels must differ, got {', '.join(labels)}")
    jobs = {}
    for label, agent, changes in args.run:
        config = configured(args.variant, agent, changes)
        experiment = "actor-critic" if agent.endswith("-ac") else "infinite"
        for seed in seeds_of(args.seeds):
            for user in range(args.users):
                jobs[label, seed, user] = Job(Setting(experiment, args.grips, None), agent, user, args.episodes,
                                              seed, args.population, args.variant, config, sensor=args.sensor)
    with ProcessPoolExecutor(args.workers) as pool:
        traced = dict(zip(jobs, pool.map(trace, jobs.values(), chunksize=2)))
    users = [(s, u) for s in seeds_of(args.seeds) for u in range(args.users)]

    def totals(label: str, key: str) -> np.ndarray:
        return np.array([sum(r[key] for r in traced[label, s, u]) for s, u in users], dtype=float)

    def per_episode(label: str, key: str) -> np.ndarray:
        return np.array([[r[key] for r in traced[label, s, u]] for s, u in users], dtype=float).mean(axis=0)

    print(f"{args.population}, {args.grips} grips, --sensor {args.sensor}, seeds {args.seeds} x {args.users} users "
          f"({len(users)}), totals a session:")
    for label in labels:
        print(f"  {label:10s} " + "  ".join(f"{k} {totals(label, k).mean():.1f}" for k in COUNTS))
        for key in ("steps", "changes", "forced", "wait", "say"):
            print(f"    per episode, {key:8s}" + " ".join(f"{v:6.2f}" for v in per_episode(label, key)))
    first = labels[0]
    for label in labels[1:]:
        for key in ("steps", "presses"):
            x, y = totals(label, key), totals(first, key)
            print(f"  {label} against {first}, {key}: {x.mean():.1f} / {y.mean():.1f} "
                  f"({x.mean() / y.mean() - 1:+.1%}, p = {paired_t_test(x, y).p_value:.2g})")
    for label in labels:
        final = {(s, u): traced[label, s, u][-1]["wait"] for s, u in users}
        if len(set(final.values())) < 2:
            continue
        print(f"  {label}, by the wait held in the last episode (users; steps a session; forced steps):")
        for wait in sorted(set(final.values())):
            held = [i for i, (s, u) in enumerate(users) if final[s, u] == wait]
            line = f"    wait {wait}: {len(held)} users, {totals(label, 'steps')[held].mean():.0f} steps, " \
                   f"{totals(label, 'forced')[held].mean():.0f} forced"
            for other in labels:
                if other != label:
                    line += f"; {other} {totals(other, 'steps')[held].mean():.0f} steps"
            print(line)
    if args.json:
        args.json.write_text(json.dumps({"args": {k: str(v) for k, v in vars(args).items()},
                                         "sessions": {f"{lb}/{s}/{u}": rows for (lb, s, u), rows in traced.items()}}))


if __name__ == "__main__":
    main()
