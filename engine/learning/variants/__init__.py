"""Named agent settings, one data file each (``NAME.toml`` in this folder, as
google/dopamine keeps one gin file per published agent), and
``set_option``, one setting changed from text (``--set KEY=VALUE``).

A variant's file says what it is (``summary``: one line, the ``--variant``
help), how it was chosen (``chosen``), where its figures are (``figures``,
a page under docs/results/), and its settings for the face agents and the
task agents (``[face]``, ``[task]``) as ``--set`` keys (``wait_steps = 4``,
``sarsa.epsilon = 0.02``, ``face.tiling = "pca"``) applied on top of the
thesis' defaults (``AgentConfig()``). Each file lists every setting that
differs from the thesis' in full: it reads alone, with no other file.

Cheap to import: this module reads the files with ``tomllib`` and loads
neither numpy nor the agents, so the command line builds ``--variant``'s
choices and help from ``VARIANTS``. A variant's ``AgentConfig`` is built,
and each of its keys checked, the first time it is asked for (``variant``).
"""

from __future__ import annotations

import dataclasses
import functools
import tomllib
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, Iterable

from ...errors import ConfigError
from ...names import sees_face

if TYPE_CHECKING:
    from ..agents.config import AgentConfig

#: Where the variant files are: this package's folder, one ``NAME.toml`` each.
VARIANT_DIR = Path(__file__).parent
#: The parts of an ``AgentConfig`` a key can name as ``PART.FIELD``.
PARTS = ("sarsa", "actor_critic", "face")
#: Which agents each table of a variant file is for.
SIDES = ("face", "task")
_META = ("summary", "chosen", "figures")


@dataclass(frozen=True)
class VariantSpec:
    """One variant file, read: what it is, how it was chosen, where its
    figures are, and its settings, ``(key, value)`` in the file's order."""

    name: str
    #: One line: the ``--variant`` help.
    summary: str
    chosen: str
    #: The page of docs/results/ with its figures.
    figures: str
    #: The face agents' settings (face-sarsa, face-ac).
    face: tuple[tuple[str, Any], ...]
    #: The task agents' settings (task-sarsa, task-ac, and the oracle).
    task: tuple[tuple[str, Any], ...]
    #: The file it was read from.
    path: str

    def config(self, side: str) -> AgentConfig:
        """The ``AgentConfig`` of the ``side`` ("face" or "task") agents."""
        if side not in SIDES:
            raise ValueError(f"side must be 'face' or 'task', got {side!r}")
        return _built(self, side)


def _flat(table: dict, prefix: str = "") -> Iterable[tuple[str, Any]]:
    """A TOML table's keys as ``--set`` keys: ``sarsa.epsilon = 0.02`` is
    the table {"sarsa": {"epsilon": 0.02}} to tomllib, "sarsa.epsilon" here."""
    for key, value in table.items():
        if isinstance(value, dict):
            yield from _flat(value, f"{prefix}{key}.")
        else:
            yield prefix + key, _frozen(value)


def _frozen(value):
    """TOML arrays as tuples, so a spec is hashable (no setting takes one: refused when built)."""
    if isinstance(value, list):
        return tuple(_frozen(item) for item in value)
    return tuple((k, _frozen(v)) for k, v in value.items()) if isinstance(value, dict) else value


def read_variant(path: str | Path) -> VariantSpec:
    """A variant file's provenance and settings; its keys are checked when
    its ``AgentConfig`` is first built (``VariantSpec.config``). A bad file
    raises a one-line ``ConfigError`` naming it and the bad key."""

    def bad(detail: str) -> ConfigError:
        return ConfigError(str(path), f": {detail}")

    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as error:
        raise bad(f"not valid TOML: {error}") from None
    except OSError as error:
        raise bad(f"cannot be read: {error.strerror}") from None
    unknown = [key for key in data if key not in _META + SIDES]
    if unknown:
        raise bad(f"unknown key {unknown[0]!r}; expected {', '.join(_META)}, [face] and [task] (a variant lists "
                  "its settings in full: it has no base)")
    for key in _META:
        if not isinstance(data.get(key), str) or not data[key].strip():
            raise bad(f"{key}: expected a string saying " + {
                "summary": "what the variant is, in one line", "chosen": "how it was chosen",
                "figures": "where its figures are (docs/results/PAGE.md)"}[key])
    if "\n" in data["summary"].strip():
        raise bad("summary: expected one line (it is the --variant help)")
    if not (data["figures"].startswith("docs/results/") and data["figures"].endswith(".md")):
        raise bad(f"figures: expected a page of docs/results/ (docs/results/PAGE.md), got {data['figures']!r}")
    for side in SIDES:
        if not isinstance(data.get(side), dict):
            raise bad(f"no [{side}] table: expected the {side} agents' settings (an empty table: the thesis')")
    return VariantSpec(path.stem, data["summary"].strip(), data["chosen"].strip(), data["figures"],
                       tuple(_flat(data["face"])), tuple(_flat(data["task"])), str(path))


def _registry() -> dict[str, VariantSpec]:
    files = sorted(VARIANT_DIR.glob("*.toml"), key=lambda path: path.stem)
    if not files:
        raise ImportError(f"no variant files (*.toml) in {VARIANT_DIR}: the installation is missing its data files")
    return {path.stem: read_variant(path) for path in files}


#: Every variant, by name (its file's name): thesis, tuned, tuned-faint-wait, tuned-flipping-say, tuned-body, tuned-face-always, tuned-learned-wait, tuned-fixed-wait, tuned-on-default.
VARIANTS: dict[str, VariantSpec] = _registry()


@functools.cache
def _built(spec: VariantSpec, side: str) -> AgentConfig:
    """Built once a process: every key of the file is checked once."""
    from ..agents.config import AgentConfig

    try:
        return _apply(AgentConfig(), [(key, value, f"{key} = {_toml(value)}") for key, value in getattr(spec, side)])
    except _Refused as error:
        raise ConfigError(spec.path, f": [{side}] {error}") from None


def variant(name: str, agent: str = "face-sarsa", **changes) -> AgentConfig:
    """The settings of variant ``name`` for the agent called ``agent``."""
    if name not in VARIANTS:
        raise ValueError(f"unknown variant {name!r}: expected one of {', '.join(VARIANTS)}")
    return replace(VARIANTS[name].config("face" if sees_face(agent) else "task"), **changes)


def set_option(config: AgentConfig, key: str, text: str) -> AgentConfig:
    """``config`` with one setting changed from text: ``wait_steps=0``,
    ``sarsa.lam=0.9``, ``face.tiling=points`` (for measured ablations).
    A bad key or value raises a ``ConfigError`` about the field ``set``."""
    try:
        current = _current(config, key)
        return _apply(config, [(key, _parse(key, text, current), f"{key}={text}")])
    except _Refused as error:
        raise ConfigError("set", str(error)) from None


# --- the one place settings are checked and applied: --set and the files --


class _Refused(ValueError):
    """A bad key or value, the message naming it (its caller adds where from)."""


def _settable(target) -> list[str]:
    """The fields of ``target`` a key can name: one number, word or flag
    each (or, at the top, a part), so not ``face.points``, a tuple."""
    return sorted(f.name for f in dataclasses.fields(target) if not isinstance(getattr(target, f.name), tuple))


def _current(config: AgentConfig, key: str):
    """The value the setting ``key`` has in ``config``, or ``_Refused``."""
    path = key.split(".")
    if len(path) > 2:
        raise _Refused(f"{key}: expected FIELD or PART.FIELD (part: {', '.join(PARTS)})")
    target = getattr(config, path[0], None) if len(path) == 2 else config
    if target is None or not dataclasses.is_dataclass(target):
        raise _Refused(f"{key}: no part {path[0]!r}; expected sarsa, actor_critic or face")
    names = {f.name for f in dataclasses.fields(target)}
    if path[-1] not in names:
        raise _Refused(f"{key}: no setting {path[-1]!r}; expected one of {', '.join(_settable(target))}")
    current = getattr(target, path[-1])
    if dataclasses.is_dataclass(current):
        raise _Refused(f"{key}: a part, not a setting; expected {key}.FIELD, one of {', '.join(_settable(current))}")
    if isinstance(current, tuple):
        raise _Refused(f"{key}: cannot be set (a tuple, not one number, word or true/false); expected one of "
                       f"{', '.join(_settable(target))}")
    return current


def _kind(current) -> str:
    name = type(current).__name__
    return {"int": "an integer", "float": "a number", "str": "a word", "bool": "true or false"}.get(name, f"a {name}")


def _parse(key: str, text: str, current):
    """``text`` as the type of ``current`` (``--set``)."""
    try:
        if isinstance(current, bool):
            if text.lower() not in ("true", "false", "1", "0"):
                raise ValueError
            return text.lower() in ("true", "1")
        return type(current)(text)
    except ValueError:
        raise _Refused(f"{key}={text}: expected {_kind(current)} like {current!r}") from None


def _typed(value, current, shown: str):
    """A file's ``value`` as the type of ``current``: TOML's types must
    match (an integer is a number too), nothing is converted from text."""
    if isinstance(current, bool) or isinstance(value, bool):
        ok = isinstance(current, bool) and isinstance(value, bool)
    elif isinstance(current, float):
        ok, value = isinstance(value, (int, float)), float(value) if isinstance(value, (int, float)) else value
    else:
        ok = type(value) is type(current)
    if not ok:
        raise _Refused(f"{shown}: expected {_kind(current)} like {_toml(current)}")
    return value


def _toml(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return f'"{value}"' if isinstance(value, str) else repr(value)


def _apply(config: AgentConfig, settings: list[tuple[str, Any, str]]) -> AgentConfig:
    """``config`` with every ``(key, value, shown)`` set: each key checked
    on its own, then each part changed at once (so settings that are valid
    only together, such as ``face.tiling`` and what it needs, are checked
    together by the part's own checks). ``shown`` is how the caller wrote
    the setting, for the messages. Raises ``_Refused``."""
    parts: dict[str, dict[str, Any]] = {}
    shown_in: dict[str, list[str]] = {}
    for key, value, shown in settings:
        value = _typed(value, _current(config, key), shown)
        part, _, name = key.rpartition(".")
        parts.setdefault(part, {})[name] = value
        shown_in.setdefault(part, []).append(shown)
    changed = {}
    for part, fields in parts.items():
        if not part:
            continue
        try:
            changed[part] = replace(getattr(config, part), **fields)
        except ValueError as error:  # the part's own checks
            raise _Refused(f"{', '.join(shown_in[part])}: {error}") from None
    try:
        return replace(config, **parts.get("", {}), **changed)
    except ValueError as error:
        raise _Refused(f"{', '.join(shown_in.get('', [shown for _, _, shown in settings]))}: {error}") from None
