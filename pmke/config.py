"""YAML run configurations: ``robot``, ``path`` and ``planner`` sections.

Everything is validated before anything runs; each problem raises a
:class:`~pmke.exceptions.ConfigError` whose one-line message names the file
and the field. Relative paths resolve against the config file's folder.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from . import planners
from .exceptions import ConfigError, PmkeError, did_you_mean
from .paths import TimedPath, build_geometry
from .planners.base import whole_multiple
from .reach import check_reachable
from .robot import TASK_ROWS, Robot, load_robot
from .schema import Field, positive, validate_section

ROBOT_FIELDS = {
    "urdf": Field("str", None),
    "name": Field("str", None),
    "ee_frame": Field("str", None),
    "task": Field("str", "xyz", choices=tuple(TASK_ROWS)),
    "q_init": Field("floats", None),
    "locked_joints": Field("strs", None),
}

PATH_FIELDS = {
    "type": Field("str", choices=("line", "circle", "waypoints")),
    "duration": Field("float", 10.0, positive),
    "direction": Field("floats", None),
    "length": Field("float", None),
    "radius": Field("float", None),
    "center_offset": Field("floats", None),
    "center_direction": Field("floats", None),
    "normal": Field("floats", None),
    "turns": Field("float", 1.0, positive),
    "clockwise": Field("bool", False),
    "points": Field("points", None),
    "relative": Field("bool", False),
}

MAX_STEPS = 1_000_000  # a run beyond this is a typo, not a plan
_NEEDS = {"line": ("direction", "length"), "circle": (), "waypoints": ("points",)}


@dataclass
class Config:
    """A validated run: the loaded robot, the timed path, the start and planner parameters.

    ``data`` is the validated configuration as plain data (echoed in result.json).
    """

    robot: Robot
    path: TimedPath
    q_init: np.ndarray
    planner: dict[str, Any]
    data: dict[str, Any]
    source: Path | None = None

    @property
    def name(self) -> str:
        return self.source.stem if self.source else "run"


def load_config(path: str | Path) -> Config:
    """Read, validate and load a YAML run file."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: no such config file")
    try:
        raw = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark else ""
        raise ConfigError(f"{path}: YAML syntax error{where}: {getattr(exc, 'problem', exc)}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: cannot read: {exc}") from None
    try:
        return config_from_dict(raw, base=path.parent, source=path)
    except PmkeError as exc:
        raise type(exc)(f"{path}: {exc}") from None


def config_from_dict(raw: Any, base: Path | None = None, source: Path | None = None) -> Config:
    """Validate a configuration given as a mapping (as parsed from YAML)."""
    if not isinstance(raw, dict):
        raise ConfigError("the file must hold a mapping with robot, path and planner sections")
    for key in raw:
        if key not in ("robot", "path", "planner"):
            hint = did_you_mean(key, ("robot", "path", "planner"))
            raise ConfigError(f"{key}: unknown section{hint}; a config has robot, path and planner")
    rsec = validate_section("robot", raw.get("robot"), ROBOT_FIELDS)
    psec = validate_section("path", raw.get("path"), PATH_FIELDS)
    plsec = validate_section("planner", raw.get("planner"), planners.planner_fields())
    planners.check_name(plsec["name"])
    if psec["duration"] / plsec["dt"] > MAX_STEPS:
        raise ConfigError(f"planner.dt: {plsec['dt']} s over {psec['duration']} s is more than {MAX_STEPS:,} IK steps")
    n_steps = whole_multiple(psec["duration"], plsec["dt"], "path.duration")
    planners.check_params(plsec["name"], plsec, psec["duration"])
    robot = _robot(rsec, base)
    q_init = _q_init(rsec, robot)
    rsec["q_init"] = q_init.tolist()
    path = _path(psec, robot, q_init)
    check_reachable(robot, path, q_init, plsec["dt"])
    reason = planners.unsupported(plsec["name"], robot)
    if reason:
        raise ConfigError(f"planner.name: {reason}")
    data = {"robot": rsec, "path": psec, "planner": plsec, "steps": n_steps}
    return Config(robot, path, q_init, plsec, data, source)


def _robot(sec: dict, base: Path | None) -> Robot:
    if (sec["urdf"] is None) == (sec["name"] is None):
        raise ConfigError("robot: give exactly one of urdf (a file) or name (an example-robot-data arm)")
    if sec["urdf"] is not None:
        p = Path(sec["urdf"])
        if not p.is_absolute() and base is not None:
            p = (base / p).resolve()
        sec["urdf"] = source = str(p)
    else:
        source = sec["name"]
    return load_robot(source, sec["ee_frame"], sec["task"], sec["locked_joints"], base)


def _q_init(sec: dict, robot: Robot) -> np.ndarray:
    if sec["q_init"] is None:
        return np.clip(np.zeros(robot.nv), robot.lower, robot.upper)
    q = np.asarray(sec["q_init"], float)
    if q.shape != (robot.nv,):
        raise ConfigError(f"robot.q_init: {robot.name} has {robot.nv} joints, q_init has {len(q)} values")
    bad = np.flatnonzero((q < robot.lower - 1e-9) | (q > robot.upper + 1e-9))
    if bad.size:
        j = robot.joints[bad[0]]
        raise ConfigError(
            f"robot.q_init[{bad[0]}]: {q[bad[0]]} is outside the limits of {j.name} [{j.lower}, {j.upper}]"
        )
    return q


def _path(sec: dict, robot: Robot, q_init: np.ndarray) -> TimedPath:
    for key in _NEEDS[sec["type"]]:
        if sec[key] is None:
            raise ConfigError(f"path.{key}: required for a {sec['type']} path")
    placement = robot.frame_placement(q_init)
    start = robot.task_vector(placement)[: 2 if robot.task == "xy" else 3]
    geometry = build_geometry(sec, start)
    orientation = robot.task_vector(placement)[3:] if robot.task == "pose" else None
    return TimedPath(geometry, sec["duration"], orientation)
