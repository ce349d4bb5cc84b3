"""The Dask executor on real local clusters: the pool's results from the
command line, a worker killed mid-run, and the batches it sends."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys

import pytest

from facevalue.engine.experiments.executors import DaskExecutor, SerialExecutor, make_executor
from facevalue.engine.experiments.pilot import PilotConfig, run_pilot

#: What may differ between two runs of the same pilot: how long it took.
TIMING = ("elapsed_seconds", "cpu_seconds")


def _untimed(results: dict) -> dict:
    return {k: v for k, v in results.items() if k not in TIMING}


#: Users of the pilot both executors run: 3 sessions a user, 18 in all, the
#: fewest that two workers take in batches of more than one (2 a batch).
USERS = 6


def _pilot_json(*args: str, cwd) -> dict:
    env = {**os.environ, "COLUMNS": "120"}
    env.pop("DASK_SCHEDULER_ADDRESS", None)
    done = subprocess.run([sys.executable, "-m", "facevalue.tui.cli", "pilot", "infinite", "--users", str(USERS),
                           "--episodes", "2", "--grips", "2", "--seed", "5", "--workers", "2", "--json", *args],
                          capture_output=True, text=True, cwd=cwd, env=env)
    assert done.returncode == 0, done.stderr
    assert f"{3 * USERS}/{3 * USERS} sessions" in done.stderr  # the progress bar reached the end
    return json.loads(done.stdout)


def test_dask_gives_the_pools_results_from_the_command_line(tmp_path):
    pool = _pilot_json(cwd=tmp_path)
    dask = _pilot_json("--executor", "dask", cwd=tmp_path)
    assert _untimed(dask) == _untimed(pool)
    assert dask["workers"] == 2
    (setting,) = dask["settings"]
    assert DaskExecutor(2).batch_size(3 * USERS) == 2  # the batches' results are put back in order
    assert setting["users"] == USERS and len(setting["agents"]["face-sarsa"]["total_steps"]) == USERS


@pytest.fixture
def cluster():
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address="127.0.0.1:0") as cluster, \
            Client(cluster) as client:
        yield cluster, client


def test_a_worker_killed_mid_run_has_its_jobs_run_elsewhere(cluster):
    cluster, client = cluster
    config = PilotConfig("infinite", users=6, episodes=4, grips=(2,), seed=2)
    before = client.run(os.getpid)
    victim = sorted(before.values())[0]
    killed = []

    def progress(done: int, total: int) -> None:
        if done and not killed:  # the first batch is back: both workers hold more
            os.kill(victim, signal.SIGKILL)
            killed.append(done)

    with DaskExecutor(scheduler=cluster.scheduler_address) as executor:
        assert executor.workers == 2 and executor.batch_size(18) == 2  # 9 batches: the victim holds some
        results = run_pilot(config, executor, progress=progress)
    assert killed and killed[0] < 18
    with pytest.raises(ProcessLookupError):
        os.kill(victim, 0)  # it is gone, not merely left idle
    assert victim not in client.run(os.getpid).values()
    assert results.settings == run_pilot(config, SerialExecutor()).settings
    assert results.workers_lost == 1 and results.to_json()["workers_lost"] == 1  # the run says so
    again = run_pilot(config, DaskExecutor(scheduler=cluster.scheduler_address))
    assert again.workers_lost is None and "workers_lost" not in again.to_json()  # a run that lost none does not


def test_the_local_clusters_dashboard_listens_on_this_machine_only():
    with DaskExecutor(1) as executor:
        hosts = {s.getsockname()[0] for s in executor._cluster.scheduler.http_server._sockets.values()}
    assert hosts == {"127.0.0.1"}


def test_batches_cover_every_job_once_in_order():
    executor = DaskExecutor(2)
    assert [executor.batch_size(n) for n in (1, 16, 17, 160, 1000)] == [1, 1, 2, 10, 63]
    with executor:
        seen = dict(executor.imap(abs, [-i for i in range(37)]))
    assert seen == {i: i for i in range(37)}


def test_dask_options_are_refused_where_they_do_not_apply():
    with pytest.raises(ValueError, match="scheduler tcp://h:8786: a scheduler is Dask's"):
        make_executor(2, "pool", "tcp://h:8786")
    with pytest.raises(ValueError, match="workers 2: the cluster at tcp://h:8786 has its own workers"):
        make_executor(2, "dask", "tcp://h:8786")
    with pytest.raises(ValueError, match="executor 'ray': expected one of pool, dask"):
        make_executor(None, "ray")


def test_a_cluster_without_workers_is_refused_before_the_run():
    from distributed import LocalCluster

    with LocalCluster(n_workers=0, dashboard_address="127.0.0.1:0") as empty:
        with pytest.raises(ValueError, match="the scheduler has no workers; expected 'dask worker ADDRESS'"):
            DaskExecutor(scheduler=empty.scheduler_address).__enter__()


def test_a_run_that_lost_a_worker_says_so_in_its_summary(monkeypatch, capsys, tmp_path):
    import dataclasses

    from facevalue.engine.experiments import pilot
    from facevalue.tui.cli import main

    real = pilot.run_pilot
    monkeypatch.setattr(pilot, "run_pilot", lambda *a, **k: dataclasses.replace(real(*a, **k), workers_lost=2))
    monkeypatch.chdir(tmp_path)
    assert main(["pilot", "infinite", "--users", "1", "--episodes", "1", "--grips", "2", "--workers", "1",
                 "--no-plot"]) == 0
    out = " ".join(capsys.readouterr().out.split())
    assert "the Dask cluster lost 2 workers during the run: their sessions ran again on the others" in out
