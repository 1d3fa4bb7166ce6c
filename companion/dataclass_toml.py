"""Frozen dataclasses to and from TOML tables, every value checked (``companion.config``).

A dataclass field becomes a key of the same name: floats and ints as numbers, strings, bools
(``float | str``: a number or a string), tuples of numbers as lists, numpy arrays as lists of
rows, nested dataclasses as sub-tables.
The dataclass's own checks (``__post_init__`` raising ValueError naming the parameter) are
reported with the file and the table, so a bad value is one line naming file, key and reason.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from typing import Any

import numpy as np

from .config import ConfigError, FieldError, Table


def _is_dataclass_type(tp: Any) -> bool:
    return isinstance(tp, type) and dataclasses.is_dataclass(tp)


def _strip_optional(tp: Any) -> tuple[Any, bool]:
    args = typing.get_args(tp)
    if typing.get_origin(tp) in (typing.Union, types.UnionType) and type(None) in args:
        rest = [a for a in args if a is not type(None)]
        return rest[0], True
    return tp, False


def from_table(cls: type, table: Table) -> Any:
    """Build ``cls`` from ``table``; absent keys take the dataclass defaults."""
    hints = typing.get_type_hints(cls)
    kwargs: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        if not f.init:
            continue
        has_default = (f.default is not dataclasses.MISSING
                       or f.default_factory is not dataclasses.MISSING)
        if not table.has(f.name):
            if not has_default:
                raise ConfigError(table.file, table.key(f.name), "a value (missing)")
            continue
        tp, optional = _strip_optional(hints[f.name])
        kwargs[f.name] = _read(tp, f.name, table, optional)
    table.done()
    try:
        return cls(**kwargs)
    except FieldError as exc:
        raise ConfigError(table.file, table.key(exc.name), exc.expected, exc.got) from None
    except (ValueError, TypeError) as exc:
        raise ConfigError(table.file, table.prefix or "(root)", f"valid values ({exc})") from None


def _read(tp: Any, name: str, table: Table, optional: bool) -> Any:
    if optional and table.data.get(name) == "":
        return None
    origin = typing.get_origin(tp)
    if _is_dataclass_type(tp):
        return from_table(tp, table.table(name))
    if tp is bool:
        return table.boolean(name)
    if tp is int:
        return table.integer(name)
    if tp is float:
        return table.number(name)
    if tp is str:
        return table.string(name)
    if set(typing.get_args(tp)) == {float, str}:  # a number or a word ("auto")
        value = table.data[name]
        return table.string(name) if isinstance(value, str) else table.number(name)
    if tp is np.ndarray:
        value = table.data[name]
        if isinstance(value, list) and value and isinstance(value[0], list):
            return np.array(table.matrix(name))
        return np.array(table.vector(name))
    if origin is tuple or origin is list or origin is typing.Sequence or \
            str(origin) == "<class 'collections.abc.Sequence'>":
        args = typing.get_args(tp)
        if args and args[0] is str:
            value = table.check(name, lambda v: isinstance(v, list)
                                and all(isinstance(s, str) for s in v), "a list of strings")
            return tuple(value)
        return tuple(table.vector(name))
    if origin is dict:
        sub = table.table(name)
        out = {k: sub.number(k) for k in list(sub.data)}
        sub.done()
        return out
    raise ConfigError(table.file, table.key(name), f"a value of a supported type ({tp})")


def to_table(obj: Any) -> dict:
    """The TOML-ready dict of a dataclass instance (inverse of ``from_table``)."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(obj):
        if not f.init:
            continue
        value = getattr(obj, f.name)
        if value is None:
            continue
        out[f.name] = _plain(value)
    return out


def _plain(value: Any) -> Any:
    if dataclasses.is_dataclass(value):
        return to_table(value)
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, tuple | list):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, np.floating | np.integer):
        return value.item()
    if isinstance(value, float) and not math.isfinite(value):
        raise ValueError(f"cannot write a non-finite number to TOML: {value}")
    return value


def dumps(data: dict) -> str:
    """A small TOML writer for nested dicts of numbers, strings, bools, lists and arrays of
    tables (lists of dicts, ``[[name]]``)."""
    lines: list[str] = []
    _emit(data, [], lines)
    return "\n".join(lines).strip() + "\n"


def _scalar(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list):
        if v and isinstance(v[0], list):
            return "[\n" + "".join(f"  {_scalar(row)},\n" for row in v) + "]"
        return "[" + ", ".join(_scalar(x) for x in v) + "]"
    raise ValueError(f"cannot write {type(v).__name__} to TOML")


def _emit(data: dict, path: list[str], lines: list[str], array_item: bool = False) -> None:
    arrays = {k: v for k, v in data.items()
              if isinstance(v, list) and v and all(isinstance(x, dict) for x in v)}
    scalars = {k: v for k, v in data.items() if not isinstance(v, dict) and k not in arrays}
    tables = {k: v for k, v in data.items() if isinstance(v, dict)}
    if array_item:
        lines.append(f"\n[[{'.'.join(path)}]]")
    elif path and scalars:
        lines.append(f"\n[{'.'.join(path)}]")
    for k, v in scalars.items():
        lines.append(f"{k} = {_scalar(v)}")
    for k, v in tables.items():
        _emit(v, [*path, k], lines)
    for k, items in arrays.items():
        for item in items:
            _emit(item, [*path, k], lines, array_item=True)
