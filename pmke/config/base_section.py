"""The ``robot.base`` section: ``fixed`` (the default) or a free-floating base.

::

    robot:
      base: {type: free, mass: 5.0, inertia: [0.05, 0.05, 0.08], size: [0.3, 0.3, 0.2],
             pose: [0.0, 0.0, 0.0]}

- ``mass`` (kg) and ``inertia`` (kg m^2, about the base's centre of mass, base frame:
  one number Izz for a planar base, three for a diagonal, or six: ixx, iyy, izz, ixy,
  ixz, iyz): the spacecraft's body, to which the URDF's root link is attached (its
  mass adds); give both or neither (then the root link alone is the base, and must
  have a mass and inertia); the inertia must be positive definite and its principal moments
  meet the triangle inequality, as a real body's do;
- ``com``: the spacecraft body's centre of mass in the base frame, m (default 0); it must be
  near the body: within its box (``size``) grown by its largest side, per axis;
- ``size``: the box drawn for the base in the replay, m (default 0.3 each side);
- ``pose``: the base at t = 0 (planar: x, y, yaw; free-flyer: x, y, z, roll, pitch, yaw; m, rad).

An ``xy`` task floats the base in the plane (x, y, yaw); ``xyz`` and ``pose`` tasks on a
6-DOF free-flyer. The momentum starts at zero and there is no gravity (the base is in
free fall): a nonzero ``robot.gravity`` with a free base is refused.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from pmke.config.fields import Field, validate_section
from pmke.exceptions import ConfigError
from pmke.model.floating import BaseSpec, FloatingArm
from pmke.model.robot import Robot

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


def _inertia(values: list[float], planar: bool) -> np.ndarray:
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
    moments = np.linalg.eigvalsh(inertia)
    if moments[0] <= 0:
        raise ConfigError(f"robot.base.inertia: must be positive definite (kg m^2); got {values}")
    if moments[0] + moments[1] < moments[2] * (1 - 1e-9):  # as for a URDF link: no body has these moments
        raise ConfigError(f"robot.base.inertia: principal moments {', '.join(f'{m:.6g}' for m in moments)} kg m^2 "
                          "break the triangle inequality (the two smaller must add up to the largest at least)")
    return inertia


def free_base(sec: dict[str, Any], arm: Robot, gravity_given: list[float] | None) -> FloatingArm:
    """``arm`` on the free base of a validated section (see the module docstring).

    The URDF's root link rides on the base (Pinocchio's ``appendModel`` merges it into the base's
    body): a given mass and inertia are the spacecraft's, added to it; without them the root link
    alone is the base.
    """
    planar = arm.task == "xy"
    if planar:
        _check_planar(arm)
    root = arm.model.inertias[0]  # the root link's, as Pinocchio's URDF parser attaches it
    if (sec["mass"] is None) != (sec["inertia"] is None):
        given, missing = ("mass", "inertia") if sec["inertia"] is None else ("inertia", "mass")
        raise ConfigError(f"robot.base.{missing}: give it with {given} (or neither: the URDF's root link is the base)")
    if sec["mass"] is None:
        if root.mass <= 0 or np.linalg.eigvalsh(np.array(root.inertia))[0] <= 0:
            raise ConfigError(f"robot.base: the root link of {arm.name} has no mass and inertia to float on: "
                              f"give robot.base.mass and robot.base.inertia")
        mass, inertia, com = 0.0, np.zeros((3, 3)), np.zeros(3)
    else:
        mass = sec["mass"]
        if not np.isfinite(mass) or mass <= 0:
            raise ConfigError(f"robot.base.mass: must be > 0 (kg); got {mass}")
        inertia = _inertia(sec["inertia"], planar)
        com = np.array(sec["com"] if sec["com"] is not None else np.zeros(3), float)
        if com.shape != (3,):
            raise ConfigError(f"robot.base.com: give 3 numbers (m, base frame); got {len(com)}")
    size = tuple(sec["size"]) if sec["size"] is not None else DEFAULT_SIZE
    if len(size) != 3 or not all(s > 0 and np.isfinite(s) for s in size):
        raise ConfigError(f"robot.base.size: give 3 numbers > 0 (m); got {list(size)}")
    reach = np.asarray(size) / 2 + max(size)  # near: the body's box grown by its largest side all round
    if not np.all(np.isfinite(com)) or np.any(np.abs(com) > reach):
        raise ConfigError(f"robot.base.com: {com.tolist()} m is not near the body (size {list(size)} m): the "
                          f"arm's mount must be within {np.round(reach, 6).tolist()} m of its centre, per axis")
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


def _check_planar(arm: Robot) -> None:
    """A planar base (an xy task) needs an arm that moves in the plane: every joint turning about z or
    sliding in x-y, which leaves the z, roll and pitch rows of its Jacobian zero everywhere."""
    rng = np.random.default_rng(0)
    for _ in range(3):
        q = np.clip(rng.uniform(-2.0, 2.0, arm.nv), arm.lower, arm.upper)
        J6 = pin.computeJointJacobians(arm.model, arm.model.createData(), arm.to_pin(q))
        if np.max(np.abs(J6[2:5])) > 1e-9:
            raise ConfigError(f"robot.base: a planar base (task xy) needs an arm that moves in the x-y plane; "
                              f"{arm.name} has joints that leave it (use task xyz or pose for a 6-DOF free-flyer)")


def base_echo(robot: Robot) -> dict[str, Any]:
    """The section as resolved, for result.json."""
    if robot.free_base is None:
        return {"type": "fixed"}
    s = robot.free_base.base_spec
    m = s.inertia
    own = {"mass": s.mass, "inertia": [float(v) for v in (m[0, 0], m[1, 1], m[2, 2], m[0, 1], m[0, 2], m[1, 2])],
           "com": s.com.tolist()} if s.mass > 0 else {}  # the URDF's root link alone: nothing of its own
    return {"type": "free", **own, "size": list(s.size), "pose": s.pose.tolist()}
