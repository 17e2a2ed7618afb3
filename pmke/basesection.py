"""The ``robot.base`` section: ``fixed`` (the default) or a free-floating base.

::

    robot:
      base: {type: free, mass: 5.0, inertia: [0.05, 0.05, 0.08], size: [0.3, 0.3, 0.2],
             pose: [0.0, 0.0, 0.0]}

- ``mass`` (kg) and ``inertia`` (kg m^2, about the base's centre of mass, base frame:
  one number Izz for a planar base, three for a diagonal, or six: ixx, iyy, izz, ixy,
  ixz, iyz): default the URDF root link's, which must then have a mass;
- ``com``: the base's centre of mass in its frame, m (default the root link's, or 0);
- ``size``: the box drawn for the base in the replay, m (default 0.3 each side);
- ``pose``: the base at t = 0 (planar: x, y, yaw; free-flyer: x, y, z, roll, pitch, yaw; m, rad).

An ``xy`` task floats the base in the plane (x, y, yaw); ``xyz`` and ``pose`` tasks on a
6-DOF free-flyer. The momentum starts at zero and there is no gravity (the base is in
free fall): a nonzero ``robot.gravity`` with a free base is refused.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .exceptions import ConfigError
from .floating import BaseSpec, FloatingArm
from .robot import Robot
from .schema import Field, validate_section

BASE_FIELDS = {
    "type": Field("str", "fixed", choices=("fixed", "free")),
    "mass": Field("float", None),
    "inertia": Field("floats", None),
    "com": Field("floats", None),
    "size": Field("floats", None),
    "pose": Field("floats", None),
}
DEFAULT_SIZE = (0.3, 0.3, 0.3)  # m


def base_section(raw: Any) -> dict[str, Any] | None:
    """The validated section (``fixed`` given as a word or as ``{type: fixed}``: None)."""
    if raw is None or raw == "fixed":
        return None
    if isinstance(raw, str):
        raise ConfigError(f"robot.base: '{raw}' is neither fixed nor a section {{type: free, mass, inertia, ...}}")
    sec = validate_section("robot.base", raw, BASE_FIELDS)
    if sec["type"] == "fixed":
        extra = [k for k in BASE_FIELDS if k != "type" and sec[k] is not None]
        if extra:
            raise ConfigError(f"robot.base.{extra[0]}: only a free base takes it (type: free)")
        return None
    return sec


def _inertia(values: list[float] | None, planar: bool, urdf: np.ndarray) -> np.ndarray:
    if values is None:
        return urdf
    if any(not np.isfinite(v) for v in values):
        raise ConfigError("robot.base.inertia: every value must be finite")
    if len(values) == 1 and planar:
        v = values[0]
        inertia = np.diag([v, v, v])
    elif len(values) == 3:
        inertia = np.diag(values)
    elif len(values) == 6:
        ixx, iyy, izz, ixy, ixz, iyz = values
        inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    else:
        raise ConfigError(f"robot.base.inertia: give {'1 (Izz), ' if planar else ''}3 (a diagonal) or 6 numbers "
                          f"(ixx, iyy, izz, ixy, ixz, iyz), kg m^2; got {len(values)}")
    if np.linalg.eigvalsh(inertia)[0] <= 0:
        raise ConfigError(f"robot.base.inertia: must be positive definite (kg m^2); got {values}")
    return inertia


def free_base(sec: dict[str, Any], arm: Robot, gravity_given: list[float] | None) -> FloatingArm:
    """``arm`` on the free base of a validated section (see the module docstring)."""
    planar = arm.task == "xy"
    root = arm.model.inertias[0]  # the root link's, as Pinocchio's URDF parser attaches it
    mass = sec["mass"] if sec["mass"] is not None else float(root.mass)
    if not np.isfinite(mass) or mass <= 0:
        where = "robot.base.mass" if sec["mass"] is not None else "robot.base"
        raise ConfigError(f"{where}: the base needs a mass > 0 (kg)" + (
            "" if sec["mass"] is not None else f"; the root link of {arm.name} has none: give mass and inertia"))
    if sec["inertia"] is None and root.mass <= 0:
        raise ConfigError(f"robot.base.inertia: the root link of {arm.name} has none: give one (kg m^2)")
    inertia = _inertia(sec["inertia"], planar, np.array(root.inertia))
    com = np.array(sec["com"] if sec["com"] is not None else (root.lever if root.mass > 0 else np.zeros(3)), float)
    if com.shape != (3,):
        raise ConfigError(f"robot.base.com: give 3 numbers (m, base frame); got {len(com)}")
    size = tuple(sec["size"]) if sec["size"] is not None else DEFAULT_SIZE
    if len(size) != 3 or not all(s > 0 for s in size):
        raise ConfigError(f"robot.base.size: give 3 numbers > 0 (m); got {list(size)}")
    n_pose = 3 if planar else 6
    pose = np.array(sec["pose"] if sec["pose"] is not None else np.zeros(n_pose), float)
    if pose.shape != (n_pose,):
        what = "x, y, yaw (a planar base: xy task)" if planar else "x, y, z, roll, pitch, yaw"
        raise ConfigError(f"robot.base.pose: give {n_pose} numbers, {what}; got {len(pose)}")
    if gravity_given is not None and any(g != 0 for g in gravity_given):
        raise ConfigError("robot.gravity: a free-floating base is in free fall: give [0, 0, 0] or leave it out")
    arm.set_gravity(np.zeros(3))
    spec = BaseSpec("planar" if planar else "free", float(mass), inertia, com, size, pose)  # type: ignore[arg-type]
    return FloatingArm(arm, spec)


def base_echo(robot: Robot) -> dict[str, Any]:
    """The section as resolved, for result.json."""
    if not isinstance(robot, FloatingArm):
        return {"type": "fixed"}
    s = robot.base_spec
    return {"type": "free", "mass": s.mass, "inertia": s.inertia.tolist(), "com": s.com.tolist(),
            "size": list(s.size), "pose": s.pose.tolist()}
