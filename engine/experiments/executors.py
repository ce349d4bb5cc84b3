"""Executors run jobs and yield ``(index, result)`` as each finishes: a
process pool by default, serial for tests and ``--workers 1``."""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import os
from collections.abc import Callable, Iterator, Sequence
from typing import Any, Protocol

from engine.errors import ConfigError


class Executor(Protocol):
    """Runs ``fn`` over ``jobs``; yields ``(index, result)`` as each finishes,
    in any order. A distributed engine can stand in for the process pool."""

    def imap(self, fn: Callable[[Any], Any], jobs: Sequence[Any]) -> Iterator[tuple[int, Any]]: ...


class SerialExecutor:
    """In this process, in order: for tests and ``--workers 1``."""

    workers = 1

    def imap(self, fn, jobs):
        for i, job in enumerate(jobs):
            yield i, fn(job)


class PoolExecutor:
    """A process pool on ``workers`` cores (default: all this process may use).

    Workers come from a fork server that has imported the engine once, so
    each starts in milliseconds and none inherits the parent's threads (the
    progress bar's)."""

    def __init__(self, workers: int | None = None) -> None:
        self.workers = workers or available_cores()

    def imap(self, fn, jobs):
        methods = multiprocessing.get_all_start_methods()
        if "forkserver" in methods:
            context = multiprocessing.get_context("forkserver")
            context.set_forkserver_preload(["engine.experiments.pilot", "engine.run.builder", "engine.learning.agents",
                                            "engine.world.users"])
        else:
            context = multiprocessing.get_context("spawn")
        jobs = list(jobs)  # no more processes than jobs
        with cf.ProcessPoolExecutor(max_workers=max(1, min(self.workers, len(jobs))), mp_context=context) as pool:
            futures = {pool.submit(fn, job): i for i, job in enumerate(jobs)}
            try:
                for future in cf.as_completed(futures):
                    yield futures[future], future.result()
            except BaseException:
                for future in futures:
                    future.cancel()
                raise


def available_cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def make_executor(workers: int | None = None) -> Executor:
    """``workers`` 1: serial; ``None``: a pool on every core."""
    if workers is not None and workers < 1:
        raise ConfigError("workers", f"must be at least 1, got {workers}")
    return SerialExecutor() if workers == 1 else PoolExecutor(workers)
