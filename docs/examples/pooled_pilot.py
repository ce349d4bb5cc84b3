"""The pilot's paired comparison pooled over several seeds: the same jobs as
``facevalue pilot infinite`` (or ``actor-critic``, or with ``--objects``
the ``grid``) at each seed, each user's
totals paired between the face agent and the task agent, and a paired
two-tailed t-test per population and grip count over every seed's users.
The figures of docs/results/presses.md come from it.

    python docs/examples/pooled_pilot.py --seeds 0-4 --users 20 --grips 4,8 [--population all]
        [--sensor landmarks] [--variant tuned] [--set KEY=VALUE ...] [--agent face-sarsa --base task-sarsa]
        [--cache DIR] [--json OUT] [--workers 2] [--base-set KEY=VALUE ...] [--objects 2,4,8]

With ``--cache DIR`` each session's totals are kept in DIR, keyed by the job
and, for the face agent, by a digest of the engine's code, so that
screening several settings against one baseline runs the baseline once.
The base may be a face agent too (``--base face-sarsa --base-set
wait_steps=0``: the same agent with a setting changed, on the same users
and through the same sensor).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

import facevalue.engine
from facevalue.engine.experiments.jobs import Job, session_job
from facevalue.engine.experiments.setting import Setting
from facevalue.engine.experiments.statistics import paired_t_test
from facevalue.engine.learning.variants import set_option, variant
from facevalue.engine.names import sees_face
from facevalue.engine.world.populations import parse_populations


def totals(job: Job) -> tuple[int, int, int]:
    """One session: its steps, presses and truncated episodes."""
    r = session_job(job)
    return sum(r.steps), sum(r.presses), sum(r.truncated)


def code_digest() -> str:
    h = hashlib.sha1()
    for path in sorted(Path(facevalue.engine.__file__).parent.rglob("*.py")):
        h.update(path.read_bytes())
    return h.hexdigest()[:12]


def cache_key(agent: str, config, sensor: str, episodes: int, experiment: str, code: str) -> str:
    """What a cached session's totals depend on: the agent's settings in
    full (so that a variant file edited under the same name, or a --set,
    is never read from an older cache), and ``code`` ("" for the baseline,
    pinned as it was)."""
    return json.dumps([agent, repr(config), sensor, episodes, experiment, code])


def grips_objects(cell) -> tuple[int, int | None]:
    """A cell's grips and objects: a grip count alone is the infinite setting."""
    return (cell, None) if isinstance(cell, int) else (cell[1], cell[0])


def seeds_of(text: str) -> list[int]:
    lo, _, hi = text.partition("-")
    return list(range(int(lo), int(hi or lo) + 1))


def configured(variant_name: str, agent: str, changes) -> object:
    """``agent``'s settings in ``variant_name``, with each ``KEY=VALUE`` of ``changes`` set."""
    config = variant(variant_name, agent)
    for change in changes:
        key, _, value = change.partition("=")
        config = set_option(config, key.strip(), value.strip())
    return config


def main() -> None:
    a = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    a.add_argument("--population", default="all")
    a.add_argument("--seeds", default="0-4", help="a seed or a range, 0-4")
    a.add_argument("--users", type=int, default=20)
    a.add_argument("--grips", default="4,8")
    a.add_argument("--objects", default="infinite",
                   help="infinite (a new object every episode), or counts, 2,4,8: the pilot's grid")
    a.add_argument("--sensor", default="landmarks", help="the face agent's sensor (the task agent sees no face)")
    a.add_argument("--variant", default="tuned")
    a.add_argument("--agent", default="face-sarsa")
    a.add_argument("--base", default="task-sarsa")
    a.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="for the face agent")
    a.add_argument("--base-set", action="append", default=[], metavar="KEY=VALUE", help="for the base agent")
    a.add_argument("--episodes", type=int, default=15)
    a.add_argument("--workers", type=int, default=2)
    a.add_argument("--cache", type=Path)
    a.add_argument("--json", type=Path)
    args = a.parse_args()
    seeds, grips = seeds_of(args.seeds), [int(g) for g in args.grips.split(",")]
    populations = parse_populations(args.population)
    objects = [None] if args.objects == "infinite" else [int(o) for o in args.objects.split(",")]
    if objects != [None] and args.agent.endswith("-ac"):
        a.error(f"--objects {args.objects} with --agent {args.agent}: the grid is Sarsa's, as the pilot's is")
    experiment = "actor-critic" if args.agent.endswith("-ac") else "infinite" if objects == [None] else "grid"
    # a cell is its grip count in the infinite setting (the keys the cache was first written with), else (objects, grips)
    cells = [g if o is None else (o, g) for o in objects for g in grips]
    code = code_digest()

    def jobs(agent: str, config, sensor: str) -> dict:
        return {(c, p, s, u): Job(Setting(experiment, *grips_objects(c)), agent, u, args.episodes, s, p,
                                  args.variant, config, sensor=sensor)
                for c in cells for p in populations for s in seeds for u in range(args.users)}

    results = {}
    with ProcessPoolExecutor(args.workers) as pool:
        # a task agent sees no face: its sessions are the same through any sensor, and pinned as they were
        base_sees_face = sees_face(args.base)
        for role, agent, changes, sensor in (
                ("base", args.base, args.base_set, args.sensor if base_sees_face else "landmarks"),
                ("agent", args.agent, args.set, args.sensor)):
            config = configured(args.variant, agent, changes)
            todo = jobs(agent, config, sensor)
            pinned = role == "base" and not base_sees_face
            key = cache_key(agent, config, sensor, args.episodes, experiment, "" if pinned else code)
            files = {ids: args.cache / (hashlib.sha1((key + repr(ids)).encode()).hexdigest()[:16] + ".json")
                     for ids in todo} if args.cache else {}
            if args.cache:
                args.cache.mkdir(parents=True, exist_ok=True)
            missing = [ids for ids in todo if not (ids in files and files[ids].exists())]
            done = {}
            # each session cached as it comes in: a report cut short keeps what it ran
            for n, (ids, value) in enumerate(zip(missing, pool.map(totals, [todo[ids] for ids in missing],
                                                                   chunksize=4)), 1):
                done[ids] = value
                if args.cache:
                    files[ids].write_text(json.dumps(value))
                if n % 50 == 0 or n == len(missing):
                    print(f"  {agent}: {n}/{len(missing)} sessions run", file=sys.stderr, flush=True)
            results[role] = {ids: done[ids] if ids in done else tuple(json.loads(files[ids].read_text()))
                              for ids in todo}

    face, task = results["agent"], results["base"]
    print(f"{args.agent} {' '.join(args.set)} [{args.variant}, --sensor {args.sensor}] against "
          f"{args.base} {' '.join(args.base_set)}; "
          f"seeds {args.seeds} x {args.users} users")
    rows = []
    for c in cells:
        g, o = grips_objects(c)
        for p in (*populations, "pooled"):
            ids = [i for i in face if i[0] == c and p in ("pooled", i[1])]
            f, t = np.array([face[i] for i in ids], float), np.array([task[i] for i in ids], float)
            row = dict(grips=g, **({} if o is None else {"objects": o}), population=p, users=len(ids),
                       face_steps=f[:, 0].mean(), task_steps=t[:, 0].mean(),
                       p_steps=paired_t_test(f[:, 0], t[:, 0]).p_value,
                       face_presses=f[:, 1].mean(), task_presses=t[:, 1].mean(),
                       p_presses=paired_t_test(f[:, 1], t[:, 1]).p_value,
                       face_truncated=int(f[:, 2].sum()), task_truncated=int(t[:, 2].sum()))
            rows.append(row)
            steps, presses = row["face_steps"] / row["task_steps"] - 1, row["face_presses"] / row["task_presses"] - 1
            worse = (steps > 0 and row["p_steps"] < 0.05) or (presses > 0 and row["p_presses"] < 0.05)
            print(f"  {'' if o is None else f'{o} obj '}{g} grips {p:10s} steps {row['face_steps']:6.0f} vs {row['task_steps']:6.0f} "
                  f"({steps:+.0%}, p={row['p_steps']:.2g})  presses {row['face_presses']:5.0f} vs "
                  f"{row['task_presses']:5.0f} ({presses:+.0%}, p={row['p_presses']:.2g})"
                  f"{'  WORSE' if worse else ''}")
    if args.json:
        args.json.write_text(json.dumps(dict(args={k: str(v) for k, v in vars(args).items()}, code=code,
                                             rows=rows), indent=1))


if __name__ == "__main__":
    main()
