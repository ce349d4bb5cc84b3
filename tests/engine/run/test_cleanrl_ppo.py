"""docs/examples/cleanrl_ppo.py: a CleanRL-style PPO on FaceValuing-v0 in
one file, one Args dataclass and one loop, torch its only extra (the run
skips without torch; the file's imports are checked everywhere)."""

import ast
import dataclasses
import importlib.util
import sys
from pathlib import Path

import pytest

EXAMPLE = Path(__file__).resolve().parents[3] / "docs/examples/cleanrl_ppo.py"
#: What the project installs anyway (its dependencies) and the standard library the file uses.
BESIDE_TORCH = {"__future__", "argparse", "dataclasses", "random", "time", "gymnasium", "numpy", "facevalue"}


def test_torch_is_its_only_extra_and_args_its_one_dataclass():
    tree = ast.parse(EXAMPLE.read_text(encoding="utf-8"))
    imported = {alias.name.split(".")[0] for node in ast.walk(tree) if isinstance(node, ast.Import)
                for alias in node.names}
    imported |= {node.module.split(".")[0] for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)}
    assert imported - BESIDE_TORCH == {"torch"}
    assert set(imported) <= set(sys.stdlib_module_names) | BESIDE_TORCH | {"torch"}
    classes = [node for node in tree.body if isinstance(node, ast.ClassDef)
               and any(getattr(d, "id", None) == "dataclass" for d in node.decorator_list)]
    assert [c.name for c in classes] == ["Args"]
    # every field has its docstring, as CleanRL's do
    body = classes[0].body
    fields = [i for i, node in enumerate(body) if isinstance(node, ast.AnnAssign)]
    assert fields and all(isinstance(body[i + 1], ast.Expr) and isinstance(body[i + 1].value, ast.Constant)
                          for i in fields)


def load():
    pytest.importorskip("torch")
    spec = importlib.util.spec_from_file_location("cleanrl_ppo", EXAMPLE)
    example = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = example  # where its dataclass looks its annotations up
    spec.loader.exec_module(example)
    return example


def test_it_learns_for_the_users_episodes_and_is_seeded(capsys):
    example = load()
    argv = ["--episodes", "2", "--grips", "2", "--max-steps", "40", "--num-steps", "32", "--user", "1"]
    first, again = example.main(argv), example.main(argv)
    assert first == {**again, "seconds": first["seconds"]}
    assert len(first["episodes"]) == 2 and first["steps"] == sum(e["steps"] for e in first["episodes"])
    assert all(e["truncated"] == (e["steps"] == 40) for e in first["episodes"])
    assert "default user 1:" in capsys.readouterr().out.splitlines()[-1]
    args = example.parse_args(["--no-mask-actions", "--learning-rate", "0.001"])
    assert not args.mask_actions and args.learning_rate == 0.001
    assert dataclasses.asdict(example.parse_args([])) == dataclasses.asdict(example.Args())
