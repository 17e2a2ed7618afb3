"""The ``path`` section of a run file: a line, circle or waypoints from the start, timed by the paper's
eq. (5) (a samples file has its own module, ``path_files``)."""

from __future__ import annotations

from typing import Any

import numpy as np

from pmke.config.fields import Field
from pmke.config.path_files import SAMPLES_KEYS
from pmke.exceptions import ConfigError
from pmke.model.robot import Robot
from pmke.paths.curves import TimedPath, build_geometry

PATH_FIELDS = {
    "type": Field("str", choices=("line", "circle", "waypoints", "samples")),
    "duration": Field("float", 10.0),
    "direction": Field("floats", None),
    "length": Field("float", None),
    "radius": Field("float", None),
    "center_offset": Field("floats", None),
    "center_direction": Field("floats", None),
    "normal": Field("floats", None),
    "turns": Field("float", 1.0),
    "clockwise": Field("bool", False),
    "points": Field("points", None),
    "relative": Field("bool", False),
    "file": Field("str", None),
    "rest": Field("bool", True),
}

PATH_NEEDS = {"line": ("direction", "length"), "circle": (), "waypoints": ("points",), "samples": ("file",)}


def path_echo(sec: dict) -> dict[str, Any]:
    """The path section as resolved: keys that do not apply to its type (left null) are dropped.

    A samples path keeps only its own keys (its duration comes from the file)."""
    if sec["type"] == "samples":
        return {k: sec[k] for k in SAMPLES_KEYS}
    return {k: v for k, v in sec.items() if v is not None and k not in ("file", "rest")}


def path_from_section(sec: dict, robot: Robot, q_init: np.ndarray) -> TimedPath:
    for key in PATH_NEEDS[sec["type"]]:
        if sec[key] is None:
            raise ConfigError(f"path.{key}: required for a {sec['type']} path")
    placement = robot.frame_placement(q_init)
    start = robot.task_vector(placement)[: 2 if robot.task == "xy" else 3]
    geometry = build_geometry(sec, start)
    orientation = robot.task_vector(placement)[3:] if robot.task == "pose" else None
    return TimedPath(geometry, sec["duration"], orientation)
