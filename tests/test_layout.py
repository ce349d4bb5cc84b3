"""The engine stays pure and the command line answers."""

import subprocess
import sys

from engine import __version__


def test_engine_never_loads_textual():
    code = (
        "import sys, engine, engine.learning.agents, engine.world.task, engine.learning.features, engine.bench.learner\n"
        "import pkgutil, importlib\n"
        "for m in pkgutil.walk_packages(engine.__path__, 'engine.'):\n"
        "    importlib.import_module(m.name)\n"
        "bad = sorted(m for m in sys.modules if m.split('.')[0] in ('textual', 'tui'))\n"
        "print(bad)\n"
        "sys.exit(1 if bad else 0)\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "tui.cli", *args], capture_output=True, text=True)


def test_help_and_version():
    result = run_cli("--help")
    assert result.returncode == 0 and "pilot" in result.stdout and "bench" in result.stdout
    result = run_cli("--version")
    assert result.returncode == 0 and result.stdout.strip() == f"facevalue {__version__}"


def test_unknown_option_names_it():
    result = run_cli("bench", "learner", "--stepz", "3")
    assert result.returncode == 2 and "--stepz" in result.stderr


def test_bench_learner_prints_json_for_every_agent():
    import json

    result = run_cli("bench", "learner", "--steps", "200")
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    for name in ("face-sarsa", "face-ac", "task-sarsa", "task-ac", "face-sarsa-tuned"):
        assert data[name]["steps_per_second"] > 0 and data[name]["steps"] == 200
    assert data["face-sarsa"]["features"] == 9201 and data["face-sarsa"]["actions"] == 10
    # the tuned agent's state: 4 components × 8 tilings × 3 tiles + bias, task and history features
    assert data["face-sarsa-tuned"]["features"] == 97 + 1024 + 8 + 1 + 28
