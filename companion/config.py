"""Reading TOML files that people edit: every value checked, every error one line naming the
file, the key and what was expected (docs/architecture.md, "Rules")."""

from __future__ import annotations

import math
import tomllib
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any


class ConfigError(ValueError):
    """A bad configuration file: ``str(err)`` is the one line to show the user."""

    def __init__(self, file: str | Path, key: str, expected: str, got: Any = None) -> None:
        self.file, self.key, self.expected = str(file), key, expected
        got_text = "" if got is None else f", got {got!r}"
        super().__init__(f"{self.file}: {key}: expected {expected}{got_text}")


class FieldError(ValueError):
    """A dataclass's check of one of its fields (raised in ``__post_init__``): the reader
    reports it as a ConfigError on that key."""

    def __init__(self, name: str, expected: str, got: Any = None) -> None:
        self.name, self.expected, self.got = name, expected, got
        super().__init__(f"{name}: expected {expected}, got {got!r}")


def load_toml(path: str | Path) -> dict:
    """Parse a TOML file; a missing file or a syntax error is a ConfigError."""
    path = Path(path)
    try:
        with open(path, "rb") as f:
            return tomllib.load(f)
    except FileNotFoundError:
        raise ConfigError(path, "(file)", "an existing TOML file") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(path, "(syntax)", f"valid TOML ({exc})") from None
    except UnicodeDecodeError:
        raise ConfigError(path, "(file)", "a UTF-8 text file") from None


class Table:
    """A TOML table with typed, checked access; ``done()`` refuses keys nobody asked for."""

    def __init__(self, data: dict, file: str | Path, prefix: str = "") -> None:
        if not isinstance(data, dict):
            raise ConfigError(file, prefix or "(root)", "a table", type(data).__name__)
        self.data, self.file, self.prefix = data, file, prefix
        self._seen: set[str] = set()

    def key(self, name: str) -> str:
        return f"{self.prefix}.{name}" if self.prefix else name

    def has(self, name: str) -> bool:
        """Whether ``name`` is present; a key asked about counts as known for ``done()``."""
        self._seen.add(name)
        return name in self.data

    def _get(self, name: str, default: Any) -> Any:
        self._seen.add(name)
        if name in self.data:
            return self.data[name]
        if default is _REQUIRED:
            raise ConfigError(self.file, self.key(name), "a value (missing)")
        return default

    def number(self, name: str, default: Any = None, *, minimum: float | None = None,
               maximum: float | None = None, positive: bool = False) -> float:
        if default is None:
            default = _REQUIRED
        value = self._get(name, default)
        if isinstance(value, bool) or not isinstance(value, int | float) \
                or not math.isfinite(value):
            raise ConfigError(self.file, self.key(name), "a finite number", value)
        if positive and value <= 0:
            raise ConfigError(self.file, self.key(name), "a positive number", value)
        if minimum is not None and value < minimum:
            raise ConfigError(self.file, self.key(name), f"a number >= {minimum}", value)
        if maximum is not None and value > maximum:
            raise ConfigError(self.file, self.key(name), f"a number <= {maximum}", value)
        return float(value)

    def integer(self, name: str, default: Any = None, *, minimum: int | None = None,
                maximum: int | None = None) -> int:
        value = self._get(name, _REQUIRED if default is None else default)
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(self.file, self.key(name), "an integer", value)
        if (minimum is not None and value < minimum) or (maximum is not None and value > maximum):
            raise ConfigError(self.file, self.key(name), f"an integer in {minimum}..{maximum}",
                              value)
        return value

    def string(self, name: str, default: Any = None,
               choices: Iterable[str] | None = None) -> str:
        value = self._get(name, _REQUIRED if default is None else default)
        if not isinstance(value, str):
            raise ConfigError(self.file, self.key(name), "a string", value)
        if choices is not None and value not in (choices := list(choices)):
            raise ConfigError(self.file, self.key(name), "one of " + ", ".join(choices), value)
        return value

    def boolean(self, name: str, default: Any = None) -> bool:
        value = self._get(name, _REQUIRED if default is None else default)
        if not isinstance(value, bool):
            raise ConfigError(self.file, self.key(name), "true or false", value)
        return value

    def matrix(self, name: str, rows: int | None = None, cols: int | None = None) -> list:
        """A rectangular list of lists of finite numbers."""
        value = self._get(name, _REQUIRED)
        expected = f"a {rows or 'n'} x {cols or 'm'} matrix of finite numbers"
        if not isinstance(value, list) or not value or not all(
                isinstance(row, list) and row and len(row) == len(value[0]) for row in value):
            raise ConfigError(self.file, self.key(name), expected)
        for row in value:
            for x in row:
                if isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x):
                    raise ConfigError(self.file, self.key(name), expected, x)
        if (rows is not None and len(value) != rows) or (cols is not None
                                                         and len(value[0]) != cols):
            raise ConfigError(self.file, self.key(name), expected,
                              f"{len(value)} x {len(value[0])}")
        return [[float(x) for x in row] for row in value]

    def vector(self, name: str, length: int | None = None, default: Any = None) -> list[float]:
        value = self._get(name, _REQUIRED if default is None else default)
        expected = f"a list of {length or 'n'} finite numbers"
        if not isinstance(value, list) or (length is not None and len(value) != length):
            raise ConfigError(self.file, self.key(name), expected, value)
        for x in value:
            if isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x):
                raise ConfigError(self.file, self.key(name), expected, x)
        return [float(x) for x in value]

    def table(self, name: str, required: bool = True) -> Table:
        value = self._get(name, _REQUIRED if required else {})
        return Table(value, self.file, self.key(name))

    def tables(self, name: str) -> list[Table]:
        """An array of tables (``[[name]]``); empty if absent."""
        value = self._get(name, [])
        if not isinstance(value, list):
            raise ConfigError(self.file, self.key(name), "an array of tables ([[...]])")
        return [Table(v, self.file, f"{self.key(name)}[{i}]") for i, v in enumerate(value)]

    def check(self, name: str, ok: Callable[[Any], bool], expected: str) -> Any:
        value = self._get(name, _REQUIRED)
        if not ok(value):
            raise ConfigError(self.file, self.key(name), expected, value)
        return value

    def done(self) -> None:
        """Refuse keys that no reader asked for (a misspelt key must not pass silently)."""
        unknown = sorted(set(self.data) - self._seen)
        if unknown:
            raise ConfigError(self.file, self.key(unknown[0]),
                              "one of the known keys: " + ", ".join(sorted(self._seen)))


_REQUIRED = object()
