"""The ``robot`` section of a run file: the arm (a URDF or an example-robot-data name), its task, start,
limits and dynamics. ``robot.base`` and ``robot.collision`` have their own modules (``base_section``,
``scene_section``)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from pmke.config.base_section import base_echo, base_section
from pmke.config.fields import Field
from pmke.exceptions import ConfigError
from pmke.model import registry
from pmke.model.motors import motors_from_section
from pmke.model.robot import TASK_ROWS, Robot, load_robot

DEFAULT_GRAVITY = (0.0, 0.0, -9.81)  # m/s^2, Pinocchio's
PER_JOINT = ("max_acceleration", "max_effort")  # one number, or one per joint

ROBOT_FIELDS = {
    "urdf": Field("str", None),
    "name": Field("str", None),
    "ee_frame": Field("str", None),
    "task": Field("str", "xyz", choices=tuple(TASK_ROWS)),
    "q_init": Field("floats", None),
    "locked_joints": Field("strs", None),
    "max_acceleration": Field("floats", None),
    "max_effort": Field("floats", None),
    "gravity": Field("floats", None),
    "torque_weights": Field("floats", None),
}


def split_robot(raw: Any) -> tuple[Any, dict | None, Any]:
    """The robot section without its ``base`` and ``collision`` subsections (a number for a per-joint key made
    a list of one), the validated base section (None: a fixed base) and the raw collision subsection."""
    if not isinstance(raw, dict):
        return raw, None, None
    raw = dict(raw)
    for key in PER_JOINT:
        if isinstance(raw.get(key), (int, float)) and not isinstance(raw.get(key), bool):
            raw[key] = [raw[key]]
    bsec = base_section(raw.pop("base")) if "base" in raw else None
    return raw, bsec, raw.pop("collision", None)


def robot_echo(sec: dict, robot: Robot, q_init: np.ndarray) -> dict[str, Any]:
    """The robot section as resolved: the source given, the frame, task, start and locked joints used."""
    source = {"urdf": sec["urdf"]} if sec["urdf"] is not None else {"name": sec["name"]}
    return {**source, "ee_frame": robot.ee_frame, "task": robot.task, "q_init": q_init.tolist(),
            "locked_joints": list(robot.locked_joints), "max_acceleration": robot.acceleration_limit.tolist(),
            "gravity": robot.gravity.tolist(), "base": base_echo(robot),
            **({"torque_weights": robot.torque_weights.tolist()} if robot.torque_weights is not None else {}),
            **({"max_effort": robot.effort_limit.tolist()} if sec["max_effort"] is not None else {})}


def default_srdf(sec: dict) -> str | None:
    """The registry's SRDF of an arm loaded by name (its disabled collision pairs), else None."""
    entry = registry.lookup(sec["name"]) if sec["name"] is not None else None
    return str(registry.robots_dir() / entry.srdf) if entry is not None and entry.srdf else None


def robot_from_section(sec: dict, base: Path | None) -> Robot:
    if (sec["urdf"] is None) == (sec["name"] is None):
        raise ConfigError("robot: give exactly one of urdf (a file) or name (an example-robot-data arm)")
    if sec["urdf"] is not None:
        p = Path(sec["urdf"])
        if not p.is_absolute() and base is not None:
            p = (base / p).resolve()
        sec["urdf"] = source = str(p)
    else:
        source = sec["name"]
    robot = load_robot(source, sec["ee_frame"], sec["task"], sec["locked_joints"], base)
    for key, unit, limit in (("max_acceleration", "rad/s^2 (m/s^2 for sliding joints)", robot.set_acceleration_limit),
                             ("max_effort", "N m (N for sliding joints)", robot.set_effort_limit)):
        values = sec[key]
        if values is None:
            continue
        if len(values) not in (1, robot.nv) or not all(v > 0 for v in values):
            raise ConfigError(f"robot.{key}: give one number or {robot.nv} (one per joint of {robot.name}), each > 0, "
                              f"in {unit}; got {values}")
        limit(values if len(values) == robot.nv else values[0])
    return robot


def set_dynamics(robot: Robot, sec: dict[str, Any], motors: Any = None) -> None:
    """Give ``robot`` the dynamics of a robot section and a ``motors:`` section (a config's, or a result's echo).

    ``gravity`` (m/s^2, world frame; default Pinocchio's -9.81 z), ``torque_weights`` (W of the
    torque cost; default identity) and the motors (:mod:`pmke.model.motors`); each is set, given or not.
    """
    g = sec.get("gravity")
    if g is not None and len(g) != 3:
        raise ConfigError(f"robot.gravity: give 3 numbers (m/s^2, world frame), got {len(g)}")
    robot.set_gravity(DEFAULT_GRAVITY if g is None else g)
    w = sec.get("torque_weights")
    if w is not None and (len(w) not in (1, robot.nv) or not all(x >= 0 for x in w) or not any(x > 0 for x in w)):
        raise ConfigError(f"robot.torque_weights: give one number or {robot.nv} (one per joint of {robot.name}), "
                          f"each >= 0 and not all 0; got {w}")
    robot.torque_weights = None if w is None else np.array(w * robot.nv if len(w) == 1 else w, float)
    robot.motors = motors_from_section(motors, [j.name for j in robot.joints])


def q_init_from_section(sec: dict, robot: Robot) -> np.ndarray:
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
