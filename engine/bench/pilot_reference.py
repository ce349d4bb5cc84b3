"""``facevalue bench pilot --reference COMMIT``: the pilot's sessions per
CPU-second, this code's beside an older commit's, measured side by side.

Each run is ``facevalue pilot infinite`` on one worker in a subprocess of
its own (the same Python): this code as installed, and the older commit
from a ``git worktree`` of it, imported through a one-file shim package
that points ``facevalue`` at the worktree. The runs alternate (reference,
current, current, reference, …), so the machine's load falls on both alike.
A run's CPU time is its ``results.json``'s ``cpu_seconds``: the sessions'
own process time, not the start-up. Reported: each side's median sessions
per CPU-second, their ratio, and whether the two wrote the same results
(timing fields aside): a change that is pure speed must.
"""

from __future__ import annotations

import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from .machine import machine

#: results.json's fields that depend on the run, not on what it computed.
TIMING_FIELDS = ("elapsed_seconds", "cpu_seconds", "workers")


class UnusableReference(ValueError):
    """A reference commit that cannot be measured: the message says why."""


def _source_root() -> Path:
    """The git checkout this code runs from (the reference is a commit of it)."""
    import facevalue.engine

    here = Path(facevalue.engine.__file__).resolve().parent
    run = subprocess.run(["git", "-C", str(here), "rev-parse", "--show-toplevel"], capture_output=True, text=True)
    if run.returncode != 0:
        raise UnusableReference(f"--reference needs the code to run from a git checkout; {here} is not in one")
    return Path(run.stdout.strip())


def _resolve(root: Path, commit: str) -> str:
    run = subprocess.run(["git", "-C", str(root), "rev-parse", "--verify", "--quiet", f"{commit}^{{commit}}"],
                         capture_output=True, text=True)
    if run.returncode != 0:
        raise UnusableReference(f"--reference {commit!r}: not a commit of {root}")
    return run.stdout.strip()


def _shim(worktree: Path, into: Path) -> Path:
    """A folder whose ``facevalue`` package is the worktree's: its own
    ``facevalue/`` files, and ``facevalue.engine`` / ``facevalue.tui`` from
    the worktree's top-level ``engine/`` and ``tui/`` (as the editable
    install maps them)."""
    package = worktree / "facevalue"
    if not (package / "__main__.py").exists() or not (worktree / "engine").is_dir():
        raise UnusableReference(f"the reference has no facevalue/__main__.py beside engine/: it predates the "
                              "facevalue package (2026-12-15); choose a later commit")
    (into / "facevalue").mkdir(parents=True)
    (into / "facevalue" / "__init__.py").write_text(
        f"__path__ = [{str(package)!r}, {str(worktree)!r}]\n"
        f"exec(compile(open({str(package / '__init__.py')!r}).read(), {str(package / '__init__.py')!r}, 'exec'))\n")
    return into


def _run(args: list[str], out: Path, shim: Path | None, cwd: Path) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    if shim is not None:
        env["PYTHONPATH"] = str(shim)
    run = subprocess.run([sys.executable, "-m", "facevalue", "pilot", *args, "--out", str(out), "--force"],
                         capture_output=True, text=True, env=env, cwd=cwd)
    if run.returncode != 0:
        tail = (run.stderr.strip().splitlines() or ["(no message)"])[-1]
        raise UnusableReference(f"{'the reference' if shim else 'this code'}'s pilot failed: {tail}")
    return json.loads((out / "results.json").read_text())


def _computed(results: dict) -> dict:
    return {k: v for k, v in results.items() if k not in TIMING_FIELDS}


def bench_pilot_reference(reference: str, users: int = 20, episodes: int = 15, grips: int = 4,
                          population: str = "default", repeats: int = 3, seed: int = 0) -> dict:
    from ..experiments.pilot import PilotConfig, plan

    sessions = len(plan(PilotConfig("infinite", users=users, episodes=episodes, grips=(grips,),
                                    population=population, seed=seed)))
    args = ["infinite", "--users", str(users), "--episodes", str(episodes), "--grips", str(grips),
            "--population", population, "--seed", str(seed), "--workers", "1", "--no-plot"]
    root = _source_root()
    commit = _resolve(root, reference)
    load = [round(x, 2) for x in os.getloadavg()] if hasattr(os, "getloadavg") else None
    scratch = Path(tempfile.mkdtemp(prefix="facevalue-bench-reference-"))
    worktree = scratch / "worktree"
    added = subprocess.run(["git", "-C", str(root), "worktree", "add", "--detach", "--quiet", str(worktree), commit],
                           capture_output=True, text=True)
    try:
        if added.returncode != 0:
            raise UnusableReference(f"git worktree add of {commit[:12]} failed: {added.stderr.strip()}")
        shim = _shim(worktree, scratch / "shim")
        rates: dict[str, list[float]] = {"reference": [], "current": []}
        last: dict[str, dict] = {}
        for i in range(repeats):
            order = ("reference", "current") if i % 2 == 0 else ("current", "reference")
            for side in order:
                results = _run(args, scratch / f"{side}-{i}", shim if side == "reference" else None, scratch)
                if not results.get("cpu_seconds"):
                    raise UnusableReference(f"the {side} pilot's results.json has no cpu_seconds: it predates them")
                rates[side].append(sessions / results["cpu_seconds"])
                last[side] = results
    finally:
        subprocess.run(["git", "-C", str(root), "worktree", "remove", "--force", str(worktree)], capture_output=True)
        shutil.rmtree(scratch, ignore_errors=True)
    current, old = _computed(last["current"]), _computed(last["reference"])
    median = {side: statistics.median(r) for side, r in rates.items()}
    return {
        "pilot": {"experiment": "infinite", "users": users, "episodes": episodes, "grips": grips,
                  "population": population, "seed": seed, "sessions": sessions, "repeats": repeats, "workers": 1},
        "current": {"sessions_per_cpu_second": round(median["current"], 3),
                    "runs": [round(r, 3) for r in rates["current"]]},
        "reference": {"commit": commit, "sessions_per_cpu_second": round(median["reference"], 3),
                      "runs": [round(r, 3) for r in rates["reference"]]},
        "ratio": round(median["current"] / median["reference"], 3),
        "identical_results": current == old,
        "differing_fields": sorted(k for k in current.keys() | old.keys() if current.get(k) != old.get(k)),
        "machine": {**machine(), "load_average_before": load,
                    "load_average_after": [round(x, 2) for x in os.getloadavg()] if hasattr(os, "getloadavg") else None},
    }
