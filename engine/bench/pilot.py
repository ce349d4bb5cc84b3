"""``facevalue bench pilot``: the pilot's sessions per second on each
executor (the process pool and Dask, at 1 and 2 workers), and what the
executor itself costs a job.

For each executor the same pilot runs ``repeats`` times (a Dask cluster is
started once, before the timing, and its start reported apart). Reported:

- ``sessions_per_second``: sessions over the run's wall time (median);
- ``cpu_seconds_per_session``: the sessions' own CPU time (process time in
  the worker), the cost a plan for N workers scales from, and its inverse,
  ``sessions_per_cpu_second`` (``--reference``: the same beside an older
  commit, ``pilot_reference``);
- ``efficiency``: that CPU time over workers × wall time: 1 when every
  worker computed sessions all the time; less for scheduling, waiting at
  the end for the last job, and, on a shared machine, other programs;
- ``overhead_ms_per_job``: the wall time per job of five runs of the pilot's
  jobs (its real ``Job`` objects, pickled and sent, in its batches) with a
  function that does nothing, so the executor's own cost, a pool's start
  included; for Dask also unbatched (a job a task). ``overhead_share`` puts
  it against a session's cost at that many workers (``overhead × workers /
  cpu per session``: an upper bound, as if none of it overlapped the sessions).
"""

from __future__ import annotations

import os
import pickle
import statistics
import time

from ..experiments.executors import DaskExecutor, PoolExecutor
from ..experiments.pilot import PilotConfig, plan, run_pilot
from .machine import machine

#: Runs of the pilot's jobs, doing nothing, timed per executor for its overhead.
NOOP_ROUNDS = 5


def noop(job) -> None:
    """A job that does nothing: what is left of its time is the executor's."""
    return None


def _executors(workers: tuple[int, ...]):
    for n in workers:
        yield f"pool-{n}", lambda n=n: PoolExecutor(n)
    for n in workers:
        yield f"dask-{n}", lambda n=n: DaskExecutor(n)


def _timed(executor, config: PilotConfig, repeats: int, noop_rounds: int) -> dict:
    runs = [run_pilot(config, executor) for _ in range(repeats)]
    sessions = len(plan(config))
    walls = [r.elapsed_seconds for r in runs]
    cpu = statistics.median(r.cpu_seconds for r in runs) / sessions
    workers = runs[0].workers
    overhead = _overhead(executor, plan(config), noop_rounds)
    return {
        "workers": workers,
        "sessions": sessions,
        "sessions_per_second": round(sessions / statistics.median(walls), 2),
        "wall_seconds": [round(w, 2) for w in walls],
        "cpu_seconds_per_session": round(cpu, 4),
        "sessions_per_cpu_second": round(1 / cpu, 3),
        "efficiency": round(statistics.median(r.cpu_seconds / (workers * r.elapsed_seconds) for r in runs), 3),
        "overhead_ms_per_job": round(1000 * overhead, 3),
        "overhead_share": round(overhead * workers / cpu, 4),
    }


def _overhead(executor, jobs: list, rounds: int) -> float:
    """Seconds a job of doing nothing, run as the pilot's jobs are: in runs
    of the pilot's size (so in its batches, with each run's setting up)."""
    started = time.perf_counter()
    for _ in range(rounds):
        for _ in executor.imap(noop, jobs):
            pass
    return (time.perf_counter() - started) / (rounds * len(jobs))


def bench_pilot(users: int = 4, episodes: int = 15, grips: int = 4, population: str = "all", repeats: int = 2,
                workers: tuple[int, ...] = (1, 2), noop_rounds: int = NOOP_ROUNDS, seed: int = 0) -> dict:
    config = PilotConfig("infinite", users=users, episodes=episodes, grips=(grips,), population=population, seed=seed)
    load = [round(x, 2) for x in os.getloadavg()] if hasattr(os, "getloadavg") else None
    results: dict = {"pilot": {"experiment": "infinite", "users": users, "episodes": episodes, "grips": grips,
                               "population": population, "sessions": len(plan(config)), "repeats": repeats}}
    for name, make in _executors(workers):
        executor = make()
        started = time.perf_counter()
        if isinstance(executor, DaskExecutor):
            with executor:
                start_seconds = time.perf_counter() - started
                results[name] = {**_timed(executor, config, repeats, noop_rounds),
                                 "cluster_start_seconds": round(start_seconds, 2),
                                 "jobs_per_batch": executor.batch_size(len(plan(config)))}
                executor.BATCHES_PER_WORKER = len(plan(config))  # a job a task: what batching saves
                results[name]["overhead_ms_per_job_unbatched"] = round(
                    1000 * _overhead(executor, plan(config), noop_rounds), 3)
        else:
            results[name] = _timed(executor, config, repeats, noop_rounds)
    results["job_pickle_bytes"] = round(statistics.median(len(pickle.dumps(j)) for j in plan(config)))
    results["machine"] = {
        **machine(), "load_average_before": load,
        "load_average_after": [round(x, 2) for x in os.getloadavg()] if hasattr(os, "getloadavg") else None,
    }
    return results
