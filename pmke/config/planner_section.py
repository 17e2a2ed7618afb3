"""The ``planner`` section of a run file: the planner a plain run uses, the shared IK step and one
subsection per planner, each onto that planner's typed settings (:mod:`pmke.planners.settings`). A
setting in the wrong place is refused naming where it belongs."""

from __future__ import annotations

import dataclasses
import functools
import types
import typing
from typing import Any

from pmke.config.fields import Field, validate_section
from pmke.exceptions import ConfigError, SettingsError, did_you_mean
from pmke.planners import PLANNERS, SHARED_SETTINGS, TrackerSettings

DEFAULT_PLANNER = "pmke"


def setting_where(planner: str, key: str) -> str:
    return f"planner.{key}" if key in SHARED_SETTINGS else f"planner.{planner}.{key}"


_KINDS = {float: "float", int: "int", str: "str", bool: "bool"}


@functools.cache
def own_settings(name: str) -> dict[str, Field]:
    """Schema fields of planner ``name``'s own settings (not the shared ones), their kinds read from the settings
    class's type hints (``float | None`` is a float that may be left out)."""
    cls = PLANNERS[name].Settings
    hints = typing.get_type_hints(cls)
    return {f.name: Field(_kind(name, f.name, hints[f.name]), None)
            for f in dataclasses.fields(cls) if f.name not in SHARED_SETTINGS}


def _kind(planner: str, key: str, tp: Any) -> str:
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        tp = next(a for a in typing.get_args(tp) if a is not type(None))
    if tp in _KINDS:
        return _KINDS[tp]
    if typing.get_origin(tp) in (list, tuple) and set(typing.get_args(tp)) <= {float, int, Ellipsis}:
        return "floats"
    raise TypeError(f"planner {planner}: setting {key} of type {tp} has no run-file kind")


def owners_of(key: str) -> list[str]:
    """The planners that have their own setting called ``key``."""
    return [n for n in PLANNERS if key in own_settings(n)]


def planner_section(raw: Any) -> tuple[str, float, dict[str, dict[str, Any]]]:
    """(planner name, shared dt, validated per-planner subsections) of the ``planner`` section."""
    if raw is None:
        raw = {}
    if not isinstance(raw, dict):
        raise ConfigError(f"planner: expected a mapping, got {type(raw).__name__}")
    for key in raw:
        if key in ("name", *SHARED_SETTINGS, *PLANNERS):
            continue
        owners = owners_of(key)
        if owners:
            raise ConfigError(f"planner.{key}: a setting of {_join(owners)}, not shared; write it under "
                              f"planner.{owners[0]} (shared keys: {', '.join(SHARED_SETTINGS)})")
        known = {k for n in PLANNERS for k in own_settings(n)}
        raise ConfigError(f"planner.{key}: unknown key{did_you_mean(key, [*known, 'name', *SHARED_SETTINGS])}")
    top = validate_section("planner", {k: raw[k] for k in ("name", *SHARED_SETTINGS) if k in raw},
                           {"name": Field("str", DEFAULT_PLANNER), "dt": Field("float", TrackerSettings.dt)})
    name = top["name"]
    if name not in PLANNERS:
        hint = did_you_mean(name, PLANNERS)
        raise ConfigError(f"planner.name: unknown planner '{name}'{hint}; known: {', '.join(PLANNERS)}")
    try:
        TrackerSettings(dt=top["dt"])
    except SettingsError as exc:
        raise ConfigError(f"planner.{exc.field}: {exc.reason}") from None
    sections = {}
    for pname, cls in PLANNERS.items():
        if pname in raw and raw[pname] is not None:
            sections[pname] = _subsection(pname, cls, raw[pname], top["dt"])
    return name, top["dt"], sections


def _join(names: list[str]) -> str:
    return names[0] if len(names) == 1 else f"{', '.join(names[:-1])} and {names[-1]}"


def _subsection(pname: str, cls: type, raw: Any, dt: float) -> dict[str, Any]:
    where = f"planner.{pname}"
    if isinstance(raw, dict):
        for key in raw:
            if key in SHARED_SETTINGS:
                raise ConfigError(f"{where}.{key}: shared by every planner; write it as planner.{key}")
            if key not in own_settings(pname):
                owners = [o for o in owners_of(key) if o != pname]
                hint = (f" (it is a setting of {_join(owners)}: planner.{owners[0]}.{key})" if owners
                        else did_you_mean(key, own_settings(pname)))
                raise ConfigError(f"{where}.{key}: not a setting of {pname}{hint}")
    values = {k: v for k, v in validate_section(where, raw, own_settings(pname)).items() if v is not None}
    try:
        cls.Settings(dt=dt, **values)
    except SettingsError as exc:
        raise ConfigError(f"{setting_where(pname, exc.field)}: {exc.reason}") from None
    return values
