"""The engine stays pure and the command line answers."""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

from facevalue.engine import __version__

ENGINE = Path(__file__).resolve().parents[1] / "engine"


def test_engine_never_loads_textual():
    code = (
        "import sys\nfrom facevalue import engine\n"
        "import pkgutil, importlib\n"
        "for m in pkgutil.walk_packages(engine.__path__, 'facevalue.engine.'):\n"
        "    importlib.import_module(m.name)\n"
        "bad = sorted(m for m in sys.modules if m.split('.')[0] == 'textual' or m.startswith('facevalue.tui'))\n"
        "print(bad)\n"
        "sys.exit(1 if bad else 0)\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr


def imported_modules(folder: Path) -> dict[str, set[str]]:
    """Every module each file under ``folder`` imports, at the top or inside a function."""
    found = {}
    for path in sorted(folder.rglob("*.py")):
        names = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                names |= {alias.name for alias in node.names}
            elif isinstance(node, ast.ImportFrom) and node.module:
                names |= {node.module} | {f"{node.module}.{alias.name}" for alias in node.names}
        found[str(path.relative_to(ENGINE.parent))] = names
    return found


@pytest.mark.parametrize("folder, forbidden", [
    ("", ("textual", "tui")),
    ("sensor", ("facevalue.engine.learning",)),
    ("learning", ("facevalue.engine.sensor", "facevalue.engine.run")),
])
def test_the_engine_folders_import_only_down_the_data_flow(folder, forbidden):
    files = imported_modules(ENGINE / folder)
    assert files, f"no Python files in engine/{folder}"
    bad = {path: sorted(m for m in names if any(m == f or m.startswith(f + ".") for f in forbidden))
           for path, names in files.items()}
    assert not {path: names for path, names in bad.items() if names}


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "facevalue.tui.cli", *args], capture_output=True, text=True)


def test_help_and_version():
    result = run_cli("--help")
    assert result.returncode == 0 and "pilot" in result.stdout and "bench" in result.stdout
    result = run_cli("--version")
    assert result.returncode == 0 and result.stdout.strip() == f"facevalue {__version__}"


def test_python_dash_m_facevalue_is_the_command():
    result = subprocess.run([sys.executable, "-m", "facevalue", "--version"], capture_output=True, text=True)
    assert result.returncode == 0 and result.stdout.strip() == f"facevalue {__version__}", result.stderr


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
    # the tuned agent's state: 4 components × 8 tilings × 3 tiles + bias, once for each of
    # face_since + 1 steps since the grip changed and once away from the station; task and history features
    assert data["face-sarsa-tuned"]["features"] == 97 * (3 + 2) + 1024 + 8 + 1 + 28


def test_bench_pilot_times_the_pool_and_dask():
    import json

    result = run_cli("bench", "pilot", "--users", "1", "--population", "quick", "--episodes", "2", "--repeats", "1",
                     "--workers", "1")
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    assert data["pilot"]["sessions"] == 3 and set(data) >= {"pool-1", "dask-1", "job_pickle_bytes", "machine"}
    for name in ("pool-1", "dask-1"):
        assert data[name]["workers"] == 1 and data[name]["sessions_per_second"] > 0
        assert 0 < data[name]["efficiency"] <= 1.5 and data[name]["overhead_ms_per_job"] > 0
    assert data["dask-1"]["cluster_start_seconds"] > 0 and data["dask-1"]["overhead_ms_per_job_unbatched"] > 0


def test_the_wheel_installs_one_top_level_name_and_every_package(tmp_path):
    """``pip install`` adds ``facevalue`` alone to site-packages, and the
    package list in pyproject.toml has every folder of engine/ and tui/."""
    import zipfile

    import shutil

    root = ENGINE.parent
    source = tmp_path / "source"  # a copy: setuptools writes build/ beside the sources
    source.mkdir()
    for name in ("pyproject.toml", "README.md", "engine", "tui", "facevalue"):
        copy = shutil.copytree if (root / name).is_dir() else shutil.copy
        copy(root / name, source / name, **({"ignore": shutil.ignore_patterns("__pycache__")}
                                            if (root / name).is_dir() else {}))
    built = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q",
                            "-w", str(tmp_path / "wheel"), str(source)], capture_output=True, text=True)
    assert built.returncode == 0, built.stderr
    (wheel,) = (tmp_path / "wheel").glob("facevalue-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    assert {n.split("/")[0] for n in names} == {"facevalue", wheel.name.split("-py")[0] + ".dist-info"}
    folders = {"facevalue/" + str(init.parent.relative_to(root)) for top in ("engine", "tui")
               for init in (root / top).rglob("__init__.py")}
    assert folders == {n.rsplit("/", 1)[0] for n in names if n.endswith("/__init__.py")} - {"facevalue"}
    data = {"facevalue/" + str(f.relative_to(root)) for top in ("engine", "tui") for f in (root / top).rglob("*")
            if f.is_file() and f.suffix not in (".py", ".pyc")}
    assert data and data <= set(names), sorted(data - set(names))  # stylesheets, variant files, py.typed
