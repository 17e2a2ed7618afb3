"""The run file's JSON Schema (draft 2020-12), for editors: a YAML language server given it completes and
checks run files as they are typed (``# yaml-language-server: $schema=run.schema.json``, the file
``pmke schema --out`` wrote).

It is built from the definitions the loader itself checks against, never written twice: the sections'
field tables (:mod:`~pmke.config.robot_section`, :mod:`~pmke.config.base_section`,
:mod:`~pmke.config.scene_section`, :mod:`~pmke.config.path_section`), the motors' parameters and each
planner's typed settings (:mod:`pmke.planners.settings`, their units and one-line documentation as
descriptions). The loader stays the judge of what the schema cannot say (a q_init inside the limits, a
path within reach, a name of a link) and gives its one-line errors; every shipped run file validates
against the schema (``tests/test_schema.py``, by the ``jsonschema`` library).
"""

from __future__ import annotations

import dataclasses
from typing import Any

from pmke.config.base_section import BASE_FIELDS
from pmke.config.fields import Field
from pmke.config.path_files import SAMPLES_KEYS
from pmke.config.path_section import PATH_FIELDS, PATH_NEEDS
from pmke.config.planner_section import DEFAULT_PLANNER, own_settings
from pmke.config.robot_section import PER_JOINT, ROBOT_FIELDS
from pmke.config.scene_section import COLLISION_FIELDS, POSE_FIELDS, SHAPE_FIELDS
from pmke.model.motors import ASSUMED
from pmke.planners import PLANNERS, TrackerSettings

SCHEMA_ID = "https://pmke.dev/schema/run.json"
_NUMBERS = {"type": "array", "items": {"type": "number"}}
_KIND = {
    "float": {"type": "number"},
    "int": {"type": "integer"},
    "bool": {"type": "boolean"},
    "str": {"type": "string", "minLength": 1},
    "floats": _NUMBERS,
    "strs": {"type": "array", "items": {"type": "string"}},
    "points": {"type": "array", "minItems": 1, "items": _NUMBERS},
}


def _field(f: Field, description: str | None = None, one_or_many: bool = False) -> dict[str, Any]:
    out = dict(_KIND[f.kind])
    if f.choices:
        out["enum"] = list(f.choices)
    if one_or_many:  # one number for every joint, or one per joint
        out = {"anyOf": [{"type": "number"}, out]}
    if not f.required and f.default is not None:
        out["default"] = list(f.default) if isinstance(f.default, tuple) else f.default
    if description:
        out["description"] = description
    return out


def _section(fields: dict[str, Field], extra: dict[str, Any] | None = None, one_or_many: tuple[str, ...] = (),
             descriptions: dict[str, str] | None = None) -> dict[str, Any]:
    props = {k: _field(f, (descriptions or {}).get(k), k in one_or_many) for k, f in fields.items()}
    props.update(extra or {})
    required = [k for k, f in fields.items() if f.required]
    return {"type": "object", "properties": props, "additionalProperties": False,
            **({"required": required} if required else {})}


def _robot() -> dict[str, Any]:
    base = {"anyOf": [{"const": "fixed"}, _section(BASE_FIELDS)],
            "description": "fixed, or a free-floating base: {type: free, mass, inertia, com, size, pose}"}
    pair = {"type": "array", "items": {"type": "string", "minLength": 1}, "minItems": 2, "maxItems": 2}
    collision = _section(COLLISION_FIELDS, {"disabled_pairs": {"type": "array", "items": pair}})
    sec = _section(ROBOT_FIELDS, {"base": base, "collision": collision}, PER_JOINT + ("torque_weights",))
    sec["oneOf"] = [{"required": ["urdf"]}, {"required": ["name"]}]  # exactly one source
    return sec


def _path() -> dict[str, Any]:
    samples = {k: PATH_FIELDS[k] for k in SAMPLES_KEYS}
    branches = [_section(samples, {"type": {"const": "samples"}}) | {"required": ["type", "file"]}]
    for kind, needs in PATH_NEEDS.items():
        if kind == "samples":
            continue
        fields = {k: f for k, f in PATH_FIELDS.items() if k not in ("file", "rest")}
        branches.append(_section(fields, {"type": {"const": kind}}) | {"required": ["type", *needs]})
    return {"oneOf": branches, "description": "line | circle | waypoints | samples (a CSV of your own)"}


def _settings(name: str) -> dict[str, Any]:
    own = own_settings(name)
    fields = {f.name: f for f in dataclasses.fields(PLANNERS[name].Settings)}
    described = {k: fields[k].metadata["doc"] + (f" [{fields[k].metadata['unit']}]" if fields[k].metadata.get("unit")
                                                 else "") for k in own}
    sec = _section(own, descriptions=described)
    for k, prop in sec["properties"].items():
        if isinstance(fields[k].default, (bool, int, float, str)):
            prop["default"] = fields[k].default
    return sec


def _planner() -> dict[str, Any]:
    props: dict[str, Any] = {"name": {"enum": list(PLANNERS), "default": DEFAULT_PLANNER},
                             "dt": {"type": "number", "exclusiveMinimum": 0, "default": TrackerSettings.dt,
                                    "description": "the IK step, shared by every planner [s]"}}
    props.update({name: _settings(name) for name in PLANNERS})
    return {"type": "object", "properties": props, "additionalProperties": False}


def _motors() -> dict[str, Any]:
    by_joint = {"type": "object", "additionalProperties": {"type": "number"}}
    per_joint = {"anyOf": [{"type": "number"}, _NUMBERS, by_joint]}
    props = {k: per_joint for k in ASSUMED} | {"regeneration": {"type": "boolean"}}
    return {"type": "object", "properties": props, "additionalProperties": False}


def _scene() -> dict[str, Any]:
    shapes = []
    for shape, fields in SHAPE_FIELDS.items():
        sec = _section({**POSE_FIELDS, **fields}, {"shape": {"const": shape}})
        sec["required"] = ["shape", *[k for k, f in fields.items() if f.required]]
        shapes.append(sec)
    return {"type": "array", "items": {"oneOf": shapes}}


def run_file_schema() -> dict[str, Any]:
    """The JSON Schema of a run file (``pmke schema`` prints it)."""
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "$id": SCHEMA_ID,
        "title": "pmke run file",
        "type": "object",
        "properties": {"robot": _robot(), "path": _path(), "planner": _planner(), "motors": _motors(),
                       "scene": _scene()},
        "required": ["robot", "path"],
        "additionalProperties": False,
    }
