"""Importing facevalue before numpy leaves numpy's OpenBLAS one thread
(the engine's matrices are small: a second thread only spins), unless the
user set a number themselves."""

import json
import os
import subprocess
import sys

import pytest

PROBE = """
import facevalue.engine, numpy, ctypes, glob, os, sys
found = glob.glob(os.path.join(os.path.dirname(numpy.__file__), '..', 'numpy.libs', 'libscipy_openblas*'))
if not found:
    sys.exit(3)
print(ctypes.CDLL(found[0]).scipy_openblas_get_num_threads64_())
"""


def _threads(env: dict) -> int:
    run = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, env=env)
    if run.returncode == 3:
        pytest.skip("numpy here is not linked to scipy-openblas: nothing to ask the thread count of")
    assert run.returncode == 0, run.stderr
    return int(run.stdout)


def test_one_blas_thread_by_default():
    env = {k: v for k, v in os.environ.items() if k not in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS")}
    assert _threads(env) == 1


def test_a_thread_count_the_user_set_is_kept():
    env = {k: v for k, v in os.environ.items() if k != "OMP_NUM_THREADS"} | {"OPENBLAS_NUM_THREADS": "2"}
    assert _threads(env) == 2


SESSION = """
import facevalue.engine, json
from facevalue.engine.experiments.pilot import PilotConfig, plan
from facevalue.engine.experiments.jobs import session_job
job = next(j for j in plan(PilotConfig("infinite", users=1, episodes=4, grips=(4,), seed=3)) if j.agent == "face-sarsa")
r = session_job(job)
print(json.dumps([r.steps, r.presses, r.truncated]))
"""


def test_one_blas_thread_computes_the_same_sessions_as_two():
    """Pure speed: a face session (its expression basis refitted every few
    frames, by BLAS) comes out the same whatever the thread count."""
    runs = []
    for threads in ("1", "2"):
        env = {k: v for k, v in os.environ.items() if k != "OMP_NUM_THREADS"} | {"OPENBLAS_NUM_THREADS": threads}
        run = subprocess.run([sys.executable, "-c", SESSION], capture_output=True, text=True, env=env)
        assert run.returncode == 0, run.stderr
        runs.append(run.stdout)
    assert runs[0] == runs[1]
    assert sum(json.loads(runs[0])[0]) > 30  # steps past the basis' warm-up: refits happened
