"""Executors run jobs and yield ``(index, result)`` as each finishes: a
process pool by default, serial for tests and ``--workers 1``, and Dask
(``--executor dask``) on a local cluster or on one started elsewhere."""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import logging
import multiprocessing
import math
import os
import signal
import threading
from collections.abc import Callable, Iterator, Sequence
from typing import Any, Protocol

from ..errors import ConfigError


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
    progress bar's). Each worker ends when this process dies, even by
    ``kill -9`` (``_exit_with_parent``); the fork server, which lives while
    any worker does, and multiprocessing's resource tracker then end too.
    Before this, a killed pilot left them all idle for good: each worker
    waits on a queue whose write end the workers themselves hold."""

    def __init__(self, workers: int | None = None) -> None:
        self.workers = workers or available_cores()

    def imap(self, fn, jobs):
        methods = multiprocessing.get_all_start_methods()
        if "forkserver" in methods:
            context = multiprocessing.get_context("forkserver")
            context.set_forkserver_preload(["facevalue.engine.experiments.pilot", "facevalue.engine.run.builder", "facevalue.engine.learning.agents",
                                            "facevalue.engine.world.populations", "facevalue.engine.world.users"])
        else:
            context = multiprocessing.get_context("spawn")
        jobs = list(jobs)  # no more processes than jobs
        _start_resource_tracker()
        # this process holds the only write end: the workers' read ends see EOF when it dies
        alive, holder = context.Pipe(duplex=False)
        try:
            with cf.ProcessPoolExecutor(max_workers=max(1, min(self.workers, len(jobs))), mp_context=context,
                                        initializer=_exit_with_parent, initargs=(alive,)) as pool:
                try:
                    with _terminal_signals_blocked():  # the pool's processes start in submit
                        futures = {pool.submit(fn, job): i for i, job in enumerate(jobs)}
                    for future in cf.as_completed(futures):
                        yield futures[future], future.result()
                except BaseException:  # a job failed, or the run was interrupted or stopped (SIGTERM)
                    # every worker stops now, running jobs too, and the pool fails the jobs not run (no
                    # public API for this before Python 3.14; cancelling them first trips a bug in 3.11's pool)
                    for process in list(pool._processes.values()):
                        process.terminate()
                    raise
        finally:  # after the pool's workers have ended
            holder.close()
            alive.close()


#: What a terminal sends its whole process group: Ctrl-C, and a hang-up.
TERMINAL_SIGNALS = {signal.SIGINT, signal.SIGHUP}


@contextlib.contextmanager
def _terminal_signals_blocked():
    """While the pool's processes start (the fork server, on the pool's first
    use, and the workers it forks), the terminal's signals are blocked, and
    processes keep the mask they start with: Ctrl-C and a hang-up reach this
    process alone, which stops the workers itself. Else the fork server,
    still importing the engine, and idle workers each printed a
    KeyboardInterrupt traceback. This process acts on one of them, or on a
    SIGTERM, that comes meanwhile (to another of its threads, which have
    their own masks) once they have started: one that cut into a worker's
    start left that worker reading a pool that was gone, and printing so."""
    if not hasattr(signal, "pthread_sigmask") or threading.current_thread() is not threading.main_thread():
        yield
        return
    came: list[int] = []
    # SIGTERM (kill) too is held until they have started, but not blocked: they keep its default, and end by it
    handlers = {number: signal.signal(number, lambda number, frame: came.append(number))
                for number in (*TERMINAL_SIGNALS, signal.SIGTERM)}
    before = signal.pthread_sigmask(signal.SIG_BLOCK, TERMINAL_SIGNALS)
    try:
        _start_resource_tracker()
        signal.pthread_sigmask(signal.SIG_BLOCK, TERMINAL_SIGNALS)  # again: starting it unblocks SIGINT here
        yield
    finally:
        for number, handler in handlers.items():
            signal.signal(number, handler)
        signal.pthread_sigmask(signal.SIG_SETMASK, before)  # one still pending goes to its handler now
        for number in came[:1]:  # as it would have been handled when it came
            handler = handlers[number]
            if callable(handler):
                handler(number, None)  # Python's KeyboardInterrupt, the command line's SystemExit
            elif handler == signal.SIG_DFL:
                os.kill(os.getpid(), number)


def _start_resource_tracker() -> None:
    """multiprocessing's resource tracker, started (if it is not) with the
    terminal's signals blocked, which it keeps: it ignores SIGINT and SIGTERM
    itself, but a hang-up killed it, and the one started in its place raised
    KeyError over the names it had never been told of. Before the pool is
    made: its queues' locks start it."""
    from multiprocessing import resource_tracker

    if not hasattr(signal, "pthread_sigmask"):
        return
    before = signal.pthread_sigmask(signal.SIG_BLOCK, TERMINAL_SIGNALS)
    try:
        resource_tracker.ensure_running()
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, before)


def _exit_with_parent(alive) -> None:
    """A pool worker's initializer: a thread that ends the worker at once
    when the process that made the pool dies, however it died. ``alive`` is
    the read end of a pipe whose one write end that process holds, and
    nothing is ever written: the read returns (EOF) only when it is gone."""
    def watch() -> None:
        try:
            alive.recv_bytes()
        except (EOFError, OSError):
            pass
        os._exit(1)  # its parent is gone: no one is left to take its results

    threading.Thread(target=watch, name="exit-with-parent", daemon=True).start()


class DaskExecutor:
    """Jobs on a Dask cluster: a ``distributed.LocalCluster`` of ``workers``
    single-threaded processes on this machine, or the scheduler at
    ``scheduler`` (``tcp://HOST:8786``) and whatever workers it has.

    Jobs are sent in batches of a few, so each costs one scheduler round trip
    in several; the batches are small enough to share out evenly. A worker
    that dies has its batches run again elsewhere (the scheduler's doing,
    up to ``distributed.scheduler.allowed-failures`` times a batch). Used as a
    context manager, one cluster serves every run inside it (a sweep's
    trials); otherwise each ``imap`` starts and stops its own."""

    #: Batches per worker a run is cut into, at most: enough that a slow
    #: worker or a lost one leaves the others work to take.
    BATCHES_PER_WORKER = 8

    #: Workers the cluster lost (removed unexpectedly: killed, crashed,
    #: cut off) during the last ``imap``; their batches ran again elsewhere.
    workers_lost = 0

    def __init__(self, workers: int | None = None, scheduler: str | None = None) -> None:
        if workers is not None and scheduler:
            raise ConfigError("workers", f"{workers}: the cluster at {scheduler} has its own workers; "
                              "expected --workers only with a local cluster")
        self.scheduler = scheduler
        self.workers = workers or (None if scheduler else available_cores())
        self._client = None
        self._cluster = None

    def __enter__(self) -> DaskExecutor:
        from distributed import Client, LocalCluster

        if self.scheduler:
            try:
                self._client = Client(self.scheduler, timeout=10)
            except (OSError, TimeoutError) as error:
                raise ConfigError("scheduler", f"{self.scheduler}: no Dask scheduler answered ({error}); "
                                  "expected the address 'dask scheduler' prints, e.g. tcp://HOST:8786") from None
            self._check_same_engine()
            self.workers = max(1, sum(self._client.nthreads().values()))
        else:
            # the dashboard (or, without bokeh, the scheduler's bare HTTP routes) on this machine only,
            # on any free port: 8787 may be another cluster's (":0" listened on every interface); errors
            # only: an interrupted run's workers are stopped mid-batch, which Dask would report at length
            self._cluster = LocalCluster(n_workers=self.workers, threads_per_worker=1, processes=True,
                                         dashboard_address=LOCAL_DASHBOARD, silence_logs=logging.ERROR)
            self._client = Client(self._cluster)
        return self

    def _check_same_engine(self) -> None:
        """Refuses a cluster whose scheduler or workers run other engine code:
        they would fail on the first batch, or, worse, run other sessions."""
        here = engine_digest()
        try:
            workers = self._client.run(engine_digest)
            there = {"the scheduler": self._client.run_on_scheduler(engine_digest),
                     **{f"worker {w}": d for w, d in workers.items()}}
        except Exception as error:  # noqa: BLE001 - whatever a remote import raised
            workers, there = None, {"the cluster": f"not this engine: {type(error).__name__}: {error}"}
        other = {who: digest for who, digest in there.items() if digest != here}
        problem = None
        if other:
            who, digest = next(iter(other.items()))
            problem = f"{who} runs other facevalue code ({digest}; here {here}); expected the same on every machine"
        elif not workers:
            problem = "the scheduler has no workers; expected 'dask worker ADDRESS' started on some machine"
        if problem:
            self.__exit__()
            raise ConfigError("scheduler", f"{self.scheduler}: {problem}")

    def __exit__(self, *exc) -> None:
        if self._client is not None:
            self._client.close()
        if self._cluster is not None:
            self._cluster.close()
        self._client = self._cluster = None

    def batch_size(self, jobs: int) -> int:
        return max(1, math.ceil(jobs / (max(self.workers or 1, 1) * self.BATCHES_PER_WORKER)))

    def imap(self, fn, jobs):
        if self._client is None:
            with self:
                yield from self.imap(fn, jobs)
            return
        from distributed import as_completed

        jobs = list(jobs)
        size = self.batch_size(len(jobs))
        starts = range(0, len(jobs), size)
        self.workers_lost = 0
        since = max((when for when, _ in self._removals()), default=float("-inf"))
        futures = {self._client.submit(_run_batch, fn, jobs[i:i + size], pure=False): i for i in starts}
        try:
            # on this client's loop: as_completed's default is the process's default client, which with
            # several clients (a test's beside the executor's) may be another, and then it fails or hangs
            for future in as_completed(futures, loop=self._client.loop):
                for k, result in enumerate(future.result()):
                    yield futures[future] + k, result
        except BaseException:
            self._client.cancel(list(futures))
            raise
        self.workers_lost = len({event.get("worker") for when, event in self._removals()
                                 if when > since and not event.get("expected")})

    def _removals(self) -> list[tuple[float, dict]]:
        """The scheduler's log of workers it removed, as (its time, the event)."""
        try:
            events = self._client.get_events("all")
        except Exception:  # noqa: BLE001 - a scheduler that keeps no such log: nothing to tell
            return []
        return [(when, event) for when, event in events
                if isinstance(event, dict) and event.get("action") == "remove-worker"]


#: Where a ``LocalCluster``'s dashboard listens: this machine only, any free port.
LOCAL_DASHBOARD = "127.0.0.1:0"


def engine_digest() -> str:
    """The engine's version and a digest of its source files: what every
    machine of a cluster must share for a run to mean one thing."""
    import hashlib
    from pathlib import Path

    from ... import engine

    root = Path(engine.__file__).parent
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        digest.update(str(path.relative_to(root)).encode() + b"\0" + path.read_bytes())
    return f"{engine.__version__} {digest.hexdigest()[:12]}"


def _run_batch(fn: Callable[[Any], Any], batch: Sequence[Any]) -> list[Any]:
    return [fn(job) for job in batch]


def available_cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


#: ``--executor`` names.
EXECUTORS = ("pool", "dask")


def make_executor(workers: int | None = None, kind: str = "pool", scheduler: str | None = None) -> Executor:
    """``pool``: ``workers`` 1 serial, ``None`` a pool on every core;
    ``dask``: a local cluster of ``workers`` (every core), or ``scheduler``'s."""
    if workers is not None and workers < 1:
        raise ConfigError("workers", f"must be at least 1, got {workers}")
    if kind not in EXECUTORS:
        raise ConfigError("executor", f"{kind!r}: expected one of {', '.join(EXECUTORS)}")
    if kind == "dask":
        return DaskExecutor(workers, scheduler)
    if scheduler:
        raise ConfigError("scheduler", f"{scheduler}: a scheduler is Dask's; expected it with --executor dask")
    return SerialExecutor() if workers == 1 else PoolExecutor(workers)
