"""``facevalue bench pilot --reference COMMIT``: this code and an older
commit's, each a real ``facevalue pilot`` subprocess, the older one from a
git worktree."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _git(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True, text=True)


def _bench(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "facevalue", "bench", "pilot", *args],
                          capture_output=True, text=True, cwd=ROOT.parent)


@pytest.fixture(scope="module")
def checkout():
    if _git("rev-parse", "HEAD").returncode != 0:
        pytest.skip("not a git checkout: --reference needs one")
    return ROOT


def test_head_beside_this_code(checkout):
    before = _git("worktree", "list").stdout
    run = _bench("--reference", "HEAD", "--users", "1", "--episodes", "2", "--repeats", "1")
    assert run.returncode == 0, run.stderr
    result = json.loads(run.stdout)
    assert result["reference"]["commit"] == _git("rev-parse", "HEAD").stdout.strip()
    assert result["pilot"]["sessions"] == 3  # face-sarsa, task-sarsa, the oracle
    for side in ("current", "reference"):
        assert len(result[side]["runs"]) == 1 and result[side]["sessions_per_cpu_second"] > 0
    assert result["ratio"] == pytest.approx(result["current"]["sessions_per_cpu_second"]
                                            / result["reference"]["sessions_per_cpu_second"], rel=0.01)
    if _git("diff", "--quiet", "HEAD", "--", "engine").returncode == 0:
        # the same engine on both sides: the same sessions
        assert result["identical_results"] and result["differing_fields"] == []
    assert _git("worktree", "list").stdout == before  # the worktree is gone again


def test_a_reference_that_is_not_a_commit_is_one_line(checkout):
    run = _bench("--reference", "no-such-commit")
    assert run.returncode != 0
    assert run.stderr.strip() == f"facevalue: --reference 'no-such-commit': not a commit of {ROOT}"


def test_a_commit_before_the_package_is_refused(checkout):
    first = _git("rev-list", "--max-parents=0", "HEAD").stdout.split()[0]
    run = _bench("--reference", first, "--users", "1", "--episodes", "1", "--repeats", "1")
    assert run.returncode != 0
    assert "predates the facevalue package" in run.stderr and len(run.stderr.strip().splitlines()) == 1
