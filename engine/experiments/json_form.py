"""Results and their JSON form, both ways, in one place.

``json_ready`` is what every results file writes (a pilot's ``results.json``,
the study report, the sweep summary): a frozen dataclass becomes an object
of its fields in their order (a field marked ``ABSENT_WHEN_NONE`` left out
when it is ``None``), a tuple a list, and a float that is NaN or infinite
(an undefined statistic) null.

``from_json_form`` reads such an object back into its dataclass, checking
every field against the dataclass's types once, so that what reads the
results never meets a missing field or a string where a number should be:
``FormError`` names the field (``settings[2].agents.face-sarsa.total_steps``)
and what it should have been. Null is read as NaN wherever a number is
expected, as ``json_ready`` writes it. Keys the dataclass does not have are
left aside.

Cheap to import (the standard library only).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import types
import typing
from typing import Any, Union

#: A dataclass field's metadata: the field is left out of the JSON when it is
#: ``None`` (a t-test's ``note``, a setting's ``answers``), and ``None`` when read without it.
ABSENT_WHEN_NONE = {"json": "absent when None"}


def json_ready(value: Any) -> Any:
    """``value`` as ``json.dumps`` takes it (module docstring)."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        out = {}
        for f in dataclasses.fields(value):
            v = getattr(value, f.name)
            if v is None and f.metadata.get("json") == ABSENT_WHEN_NONE["json"]:
                continue
            out[f.name] = json_ready(v)
        return out
    if isinstance(value, dict):
        return {k: json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(v) for v in value]
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return value
    if isinstance(value, float):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, int):
        return int(value)
    if hasattr(value, "tolist"):  # a numpy scalar or array
        return json_ready(value.tolist())
    raise TypeError(f"not a result: {type(value).__name__} {value!r}")


class FormError(ValueError):
    """A field of a results file that is not what it should be: ``where`` is
    its path (``settings[2].agents.face-sarsa.total_steps``), ``detail`` what
    is wrong (``expected a list of integers, got a string at [1]``)."""

    def __init__(self, where: str, detail: str) -> None:
        self.where = where
        self.detail = detail
        super().__init__(f"{where}: {detail}" if where else detail)


def from_json_form(cls: type, data: Any, where: str = "") -> Any:
    """The ``cls`` (a dataclass) that ``json_ready`` wrote as ``data``;
    ``FormError`` on the first field that does not fit."""
    return _read(cls, data, where)


def field_path(where: str, name: str | int) -> str:
    """``where.name``, or ``where[name]`` for a list index."""
    if isinstance(name, int):
        return f"{where}[{name}]"
    return f"{where}.{name}" if where else name


# --- reading, by type -----------------------------------------------------------


@functools.cache
def _hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _args(t: Any) -> tuple:
    return typing.get_args(t)


def _optional(t: Any) -> Any | None:
    """``X`` of ``X | None``, else ``None``."""
    if typing.get_origin(t) in (Union, types.UnionType):
        rest = [a for a in _args(t) if a is not type(None)]
        if len(rest) == 1 and len(_args(t)) == 2:
            return rest[0]
    return None


def _one(t: Any) -> str:
    """What a value of type ``t`` is, in words: ``a list of integers``."""
    return _words(t)[0]


@functools.cache
def _words(t: Any) -> tuple[str, str]:
    """(one, many): ``an integer``, ``integers``."""
    inner = _optional(t)
    if inner is not None:
        one, many = _words(inner)
        return f"{one} or null", f"{many} or nulls"
    origin = typing.get_origin(t)
    if origin is tuple:
        args = _args(t)
        if len(args) == 2 and args[1] is Ellipsis:
            many = _words(args[0])[1]
            return f"a list of {many}", f"lists of {many}"
        many = _words(args[0])[1] if len(set(args)) == 1 else "values"
        return f"a list of {len(args)} {many}", f"lists of {len(args)} {many}"
    if origin is dict:
        many = _words(_args(t)[1])[1]
        return f"an object of {many}", f"objects of {many}"
    return {bool: ("true or false", "booleans"), int: ("an integer", "integers"),
            float: ("a number", "numbers"), str: ("a string", "strings"),
            tuple: ("a list", "lists")}.get(t, ("an object", "objects"))


def _kind(value: Any) -> str:
    """What a JSON value is, in words."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "a boolean"
    return {int: "an integer", float: "a number", str: "a string", list: "a list", dict: "an object"}.get(
        type(value), type(value).__name__)


class _Misfit(Exception):
    """A value below a list of plain values that does not fit: ``at`` is its
    index path (``[1]``, ``[0][3]``) under that list."""

    def __init__(self, at: str, value: Any) -> None:
        self.at = at
        self.value = value


def _plain(t: Any) -> bool:
    """Whether ``t`` holds no dataclass: a misfit is reported at the outermost such list."""
    inner = _optional(t)
    if inner is not None:
        return _plain(inner)
    origin = typing.get_origin(t)
    if origin in (tuple, dict):
        return all(_plain(a) for a in _args(t) if a is not Ellipsis)
    return not dataclasses.is_dataclass(t)


def _read(t: Any, value: Any, where: str) -> Any:
    if _plain(t) and typing.get_origin(t) in (tuple, dict) or (_optional(t) is not None and _plain(t)):
        try:
            return _read_plain(t, value, "")
        except _Misfit as misfit:
            at = f" at {misfit.at}" if misfit.at else ""
            raise FormError(where, f"expected {_one(t)}, got {_kind(misfit.value)}{at}") from None
    inner = _optional(t)
    if inner is not None:
        return None if value is None else _read(inner, value, where)
    origin = typing.get_origin(t)
    if origin is tuple:
        args = _args(t)
        if not isinstance(value, list) or (args[-1] is not Ellipsis and len(value) != len(args)):
            raise FormError(where, f"expected {_one(t)}, got {_kind(value)}")
        items = [args[0]] * len(value) if args[-1] is Ellipsis else list(args)
        return tuple(_read(a, v, field_path(where, i)) for i, (a, v) in enumerate(zip(items, value)))
    if origin is dict:
        if not isinstance(value, dict):
            raise FormError(where, f"expected {_one(t)}, got {_kind(value)}")
        return {k: _read(_args(t)[1], v, field_path(where, k)) for k, v in value.items()}
    if dataclasses.is_dataclass(t):
        if not isinstance(value, dict):
            raise FormError(where, f"expected an object, got {_kind(value)}")
        hints = _hints(t)
        fields = {}
        for f in dataclasses.fields(t):
            if not f.init:
                continue
            if f.name not in value:
                if f.metadata.get("json") == ABSENT_WHEN_NONE["json"]:
                    fields[f.name] = None
                    continue
                raise FormError(field_path(where, f.name), f"missing; expected {_one(hints[f.name])}")
            fields[f.name] = _read(hints[f.name], value[f.name], field_path(where, f.name))
        return t(**fields)
    try:
        return _read_plain(t, value, "")
    except _Misfit as misfit:
        raise FormError(where, f"expected {_one(t)}, got {_kind(misfit.value)}") from None


def _read_plain(t: Any, value: Any, at: str) -> Any:
    inner = _optional(t)
    if inner is not None:
        return None if value is None else _read_plain(inner, value, at)
    origin = typing.get_origin(t)
    if origin is tuple:
        args = _args(t)
        if not isinstance(value, list) or (args[-1] is not Ellipsis and len(value) != len(args)):
            raise _Misfit(at, value)
        items = [args[0]] * len(value) if args[-1] is Ellipsis else list(args)
        return tuple(_read_plain(a, v, f"{at}[{i}]") for i, (a, v) in enumerate(zip(items, value)))
    if origin is dict:
        if not isinstance(value, dict):
            raise _Misfit(at, value)
        return {k: _read_plain(_args(t)[1], v, f"{at}.{k}") for k, v in value.items()}
    if t is dict:  # any JSON object, kept as it is
        if not isinstance(value, dict):
            raise _Misfit(at, value)
        return value
    if t is tuple:  # a list of any values, as a tuple
        if not isinstance(value, list):
            raise _Misfit(at, value)
        return tuple(value)
    if t is bool:
        if not isinstance(value, bool):
            raise _Misfit(at, value)
        return value
    if t is int:
        if not isinstance(value, int) or isinstance(value, bool):
            raise _Misfit(at, value)
        return value
    if t is float:
        if value is None:
            return math.nan  # json_ready's NaN
        if not isinstance(value, (int, float)) or isinstance(value, bool):
            raise _Misfit(at, value)
        return value  # as written: 11 stays 11, so that it is written again the same
    if t is str:
        if not isinstance(value, str):
            raise _Misfit(at, value)
        return value
    raise TypeError(f"no JSON form for {t!r}")
