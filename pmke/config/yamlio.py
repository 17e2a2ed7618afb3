"""Reading YAML run files: the C parser when present, duplicate keys refused, a size limit.

PyYAML's pure-Python parser is some 10 times slower than libyaml's; ``CSafeLoader``
is used whenever PyYAML was built with it. A mapping that repeats a key (which YAML
forbids and PyYAML silently resolves by keeping the last) is an error naming the
key and its line. Run files are small: one over :data:`MAX_CONFIG_BYTES` is refused
before it is parsed, with a pointer to sample files for long point lists.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from pmke.exceptions import ConfigError

MAX_CONFIG_BYTES = 1_000_000
_BASE = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


class _UniqueKeyLoader(_BASE):  # type: ignore[misc, valid-type]
    """A safe loader whose mappings refuse a repeated key."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: dict[Any, int] = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            line = key_node.start_mark.line + 1
            if key in seen:
                raise ConfigError(f"line {line}: key '{key}' repeats the one at line {seen[key]}")
            seen[key] = line
        return super().construct_mapping(node, deep)


def read_yaml(path: Path) -> Any:
    """The parsed contents of ``path``; :class:`ConfigError` (naming the file) for any problem."""
    try:
        size = path.stat().st_size
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read: {exc.strerror}") from None
    if size > MAX_CONFIG_BYTES:
        raise ConfigError(f"{path}: {size / 1e6:.1f} MB, over the {MAX_CONFIG_BYTES / 1e6:.0f} MB limit for a run "
                          "file; put long point lists in a samples file (path: {type: samples, file: ...})")
    try:
        text = path.read_text(encoding="utf-8")
        return yaml.load(text, Loader=_UniqueKeyLoader)  # noqa: S506 (a safe loader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark else ""
        raise ConfigError(f"{path}: YAML syntax error{where}: {getattr(exc, 'problem', exc)}") from None
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: cannot read: {exc}") from None
