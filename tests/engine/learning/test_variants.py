"""The variants as data files (engine/learning/variants/*.toml): each
loads, says what it is, how it was chosen and where its figures are, and a
bad one is refused in one line naming the file and the key."""

from __future__ import annotations

import dataclasses
import subprocess
import sys

import pytest

from facevalue.engine.errors import ConfigError
from facevalue.engine.learning.agents.config import AgentConfig
from facevalue.engine.learning.variants import (VARIANT_DIR, VARIANTS, VariantSpec, read_variant, set_option,
                                                variant)


def test_the_registry_is_the_files():
    files = sorted(path.stem for path in VARIANT_DIR.glob("*.toml"))
    assert sorted(VARIANTS) == files
    assert {"thesis", "tuned", "tuned-face-always", "tuned-learned-wait", "tuned-fixed-wait", "tuned-on-default"} <= set(files)


@pytest.mark.parametrize("name", sorted(VARIANTS))
def test_every_variant_file_loads_and_says_where_it_comes_from(name):
    spec = VARIANTS[name]
    assert isinstance(spec, VariantSpec) and spec.name == name
    assert spec.summary and "\n" not in spec.summary
    assert len(spec.chosen) > 40
    assert spec.figures.startswith("docs/results/") and spec.figures.endswith(".md")
    for side in ("face", "task"):
        assert isinstance(spec.config(side), AgentConfig)
    with pytest.raises(dataclasses.FrozenInstanceError):
        spec.summary = "changed"


def test_the_thesis_is_the_defaults():
    assert VARIANTS["thesis"].face == VARIANTS["thesis"].task == ()
    assert variant("thesis", "face-sarsa") == variant("thesis", "task-ac") == AgentConfig()


@pytest.mark.parametrize("name", sorted(VARIANTS))
def test_each_file_lists_its_settings_in_full(name):
    """Flat, not chained: a variant's settings are its file's keys over the
    defaults, and no file names another variant as its base."""
    text = (VARIANT_DIR / f"{name}.toml").read_text()
    assert "base" not in {line.split("=")[0].strip() for line in text.splitlines() if "=" in line}
    for side, agent in (("face", "face-sarsa"), ("task", "task-sarsa")):
        config = variant(name, agent)
        for key, value in getattr(VARIANTS[name], side):
            part, _, field = key.rpartition(".")
            assert getattr(getattr(config, part) if part else config, field) == value


def test_importing_the_variants_loads_neither_numpy_nor_the_agents():
    code = ("import sys\nfrom facevalue.engine.learning.variants import VARIANTS\n"
            "print([v.summary for v in VARIANTS.values()] and sorted(m for m in sys.modules if m.split('.')[0] == "
            "'numpy' or m.startswith('facevalue.engine.learning.agents')))\n")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0 and result.stdout.strip() == "[]", result.stdout + result.stderr


GOOD = '''summary = "a test"
chosen = "by hand"
figures = "docs/results/infinite.md"
[face]
{face}
[task]
'''


def _file(tmp_path, face: str = "", text: str | None = None):
    path = tmp_path / "mine.toml"
    path.write_text(GOOD.format(face=face) if text is None else text)
    return path


def test_a_variant_file_applies_its_settings_over_the_defaults(tmp_path):
    spec = read_variant(_file(tmp_path, 'face.low = 3.0\nface.tiling = "pca"\nwait_steps = 2\nsarsa.alpha = 1'))
    assert spec.name == "mine" and spec.face == (("face.low", 3.0), ("face.tiling", "pca"), ("wait_steps", 2),
                                                 ("sarsa.alpha", 1))
    config = spec.config("face")
    # checked together: low above the default high is valid only with pca, which comes after it
    assert config.face.low == 3.0 and config.face.tiling == "pca" and config.wait_steps == 2
    assert config.sarsa.alpha == 1.0 and isinstance(config.sarsa.alpha, float)  # an integer is a number
    assert spec.config("task") == AgentConfig()


@pytest.mark.parametrize("face, message", [
    ("sarsa.epsilonn = 0.1", "[face] sarsa.epsilonn: no setting 'epsilonn'; expected one of alpha, epsilon"),
    ("sarsa = 1", "[face] sarsa: a part, not a setting; expected sarsa.FIELD"),
    ("critic.alpha = 1", "[face] critic.alpha: no part 'critic'; expected sarsa, actor_critic or face"),
    ("face.points = [1, 2]", "[face] face.points: cannot be set (a tuple"),
    ("wait_steps = 4.0", "[face] wait_steps = 4.0: expected an integer like 0"),
    ('wait_steps = "4"', "[face] wait_steps = \"4\": expected an integer like 0"),
    ("relative_grips = 1", "[face] relative_grips = 1: expected true or false like false"),
    ("face.tiling = 3", "[face] face.tiling = 3: expected a word like \"points\""),
    ("face.tiles = 0", "[face] face.tiles = 0: tiles must be at least 1, got 0"),
    ("history = -1", "[face] history = -1: history must be 0 or more, got -1"),
])
def test_a_bad_setting_is_one_line_naming_the_file_and_the_key(tmp_path, face, message):
    path = _file(tmp_path, face)
    with pytest.raises(ConfigError) as error:
        read_variant(path).config("face")
    assert str(error.value).startswith(f"{path}: {message}") and "\n" not in str(error.value)


@pytest.mark.parametrize("text, message", [
    (GOOD.format(face="") + 'base = "tuned"\n', "[task] base: no setting 'base'"),
    ('base = "tuned"\n' + GOOD.format(face=""), "unknown key 'base'; expected summary, chosen, figures"),
    (GOOD.format(face="").replace('summary = "a test"', 'summary = """two\nlines"""'), "summary: expected one line"),
    (GOOD.format(face="").replace('chosen = "by hand"\n', ""), "chosen: expected a string saying how it was chosen"),
    (GOOD.format(face="").replace("docs/results/infinite.md", "README.md"), "figures: expected a page of docs/results/"),
    (GOOD.format(face="").replace("[task]\n", ""), "no [task] table"),
    (GOOD.format(face="wait_steps = 1\nwait_steps = 2"), "not valid TOML"),
])
def test_a_bad_file_is_one_line_naming_it(tmp_path, text, message):
    path = _file(tmp_path, text=text)
    with pytest.raises(ConfigError) as error:
        read_variant(path).config("task")
    assert str(error.value).startswith(f"{path}: {message}") and "\n" not in str(error.value)


def test_set_option_refuses_the_points_naming_what_can_be_set():
    with pytest.raises(ConfigError, match=r"^set face.points: cannot be set \(a tuple.*expected one of align_eyes, "):
        set_option(variant("tuned"), "face.points", "17,19")
    with pytest.raises(ConfigError) as error:
        set_option(variant("tuned"), "face.nope", "1")
    assert "points" not in str(error.value) and "tiling" in str(error.value)


def test_set_option_changes_one_setting_from_text():
    config = set_option(set_option(variant("tuned"), "sarsa.lam", "0.8"), "relative_grips", "false")
    assert config == dataclasses.replace(variant("tuned"), relative_grips=False,
                                         sarsa=dataclasses.replace(variant("tuned").sarsa, lam=0.8))
