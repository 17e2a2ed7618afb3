"""A small declarative schema for the YAML run files.

Each section is a table of :class:`Field`. Validation walks the raw mapping
once and raises :class:`ConfigError` with one line that names the field:
unknown keys (with the nearest valid name), wrong types, impossible values.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import PurePath
from typing import Any

import numpy as np

from pmke.exceptions import ConfigError, did_you_mean

_MISSING = object()
_FLOAT = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)[eE][-+]?\d+")


@dataclass(frozen=True)
class Field:
    """One key of a section: its kind, default and an optional value check.

    kind: ``float``, ``int``, ``bool``, ``str``, ``floats`` (list of numbers),
    ``strs`` (list of strings), ``points`` (list of lists of numbers).
    ``check(value)`` returns an error text, or ``None`` when the value is fine.
    """

    kind: str
    default: Any = _MISSING
    check: Callable[[Any], str | None] | None = None
    choices: tuple[str, ...] = ()

    @property
    def required(self) -> bool:
        return self.default is _MISSING




def plain(value: Any) -> Any:
    """A config as Python callers write it, made what YAML gives: numpy arrays and tuples become lists,
    numpy scalars Python numbers, paths strings (recursively; other values are left for the checks)."""
    if isinstance(value, dict):
        return {k: plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return plain(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, PurePath):
        return str(value)
    return value


def is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _yaml11_float(v: Any) -> Any:
    """YAML 1.1 reads 1e-3 (exponent, no dot) as a string; take it as the number it is."""
    return float(v) if isinstance(v, str) and _FLOAT.fullmatch(v.strip()) else v


def coerce(where: str, kind: str, v: Any) -> Any:
    def bad(expected: str) -> ConfigError:
        return ConfigError(f"{where}: expected {expected}, got {type(v).__name__} {v!r}"[:200])

    if kind == "float":
        v = _yaml11_float(v)
        if not is_number(v):
            raise bad("a number")
        if not math.isfinite(v):
            raise ConfigError(f"{where}: must be a finite number (got {v})")
        return float(v)
    if kind == "int":
        if not (isinstance(v, int) and not isinstance(v, bool)):
            raise bad("a whole number")
        return v
    if kind == "bool":
        if not isinstance(v, bool):
            raise bad("true or false")
        return v
    if kind == "str":
        if not isinstance(v, str) or not v:
            raise bad("a non-empty string")
        return v
    if kind == "strs":
        if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
            raise bad("a list of strings")
        return list(v)
    if kind == "floats":
        v = [_yaml11_float(x) for x in v] if isinstance(v, list) else v
        if not isinstance(v, list) or not all(is_number(x) for x in v):
            raise bad("a list of numbers")
        if not all(math.isfinite(x) for x in v):
            raise ConfigError(f"{where}: must be finite numbers (got {v})")
        return [float(x) for x in v]
    if kind == "points":
        if not isinstance(v, list) or not v:
            raise bad("a non-empty list of points")
        return [coerce(f"{where}[{i}]", "floats", p) for i, p in enumerate(v)]
    raise AssertionError(kind)


def validate_section(where: str, raw: Any, fields: dict[str, Field]) -> dict[str, Any]:
    """Check one mapping against ``fields``; return it with defaults filled in."""
    if raw is None:
        raw = {}
    if not isinstance(raw, dict):
        raise ConfigError(f"{where}: expected a mapping, got {type(raw).__name__}")
    for key in raw:
        if key not in fields:
            raise ConfigError(f"{where}.{key}: unknown key{did_you_mean(key, fields)}")
    out: dict[str, Any] = {}
    for key, f in fields.items():
        if key not in raw or raw[key] is None:
            if f.required:
                raise ConfigError(f"{where}.{key}: required")
            out[key] = f.default
            continue
        value = coerce(f"{where}.{key}", f.kind, raw[key])
        if f.choices and value not in f.choices:
            hint = did_you_mean(value, f.choices)
            raise ConfigError(f"{where}.{key}: '{value}' is not one of {', '.join(f.choices)}{hint}")
        problem = f.check(value) if f.check else None
        if problem:
            raise ConfigError(f"{where}.{key}: {problem}")
        out[key] = value
    return out
