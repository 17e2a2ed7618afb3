"""What the arm does to its base: reactions on a fixed mount, the motion of a free one.

- **Fixed base**: the wrench the arm applies to its mount, from Pinocchio's RNEA on the arm
  put on a free-flyer held still (``v_b = a_b = 0``): the base rows of the generalized
  force are the wrench the mount must give (N, N m, base frame, the robot's gravity
  included); the arm puts the opposite on the mount. Reported: peak force and torque
  (norms) and their impulses (integrals of the norms, N s and N m s), the accelerations
  the motion's own (:func:`pmke.evaluate.validate.accelerations`).
- **Free base** (:class:`pmke.model.floating.FloatingArm`): the base's displacement (m) and
  attitude change (rad) from t = 0 to the end, the largest attitude excursion on the way,
  the peak angular rate (rad/s), and ``max_momentum_deviation``: the largest norm of the
  system's momentum (Pinocchio's centroidal momentum at each sample, the base's twist the
  planner's, ``G(q) qd``) relative to the largest momentum the joints' motion imparts on the
  base (``|H_bm qd|``), which is what a fixed base would have to absorb; and
  ``max_momentum_deviation_integrated``, the same with the base's twist taken from its
  integrated poses instead (their difference over each step, at the step's midpoint): what
  the base's integration leaves, O(dt^2).
"""

from __future__ import annotations

import weakref

import numpy as np
import pinocchio as pin

from pmke.evaluate.validate import accelerations
from pmke.model.base_pose import angular_rate, attitude
from pmke.model.floating import FloatingArm, mounted
from pmke.model.interface import ArmModel
from pmke.planners.motion import Motion

_MOUNTS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()  # robot -> its mounted model and data


def _mount(robot: ArmModel) -> tuple[pin.Model, pin.Data]:
    """The arm on a free-flyer root (the mount), with the robot's current gravity; built once per robot."""
    kept = _MOUNTS.get(robot)
    g = np.asarray(robot.gravity, float)
    if kept is None or not np.array_equal(kept[0].gravity.linear, g):
        model = mounted(robot.model, pin.JointModelFreeFlyer(), "mount")[1]
        model.gravity = pin.Motion(g, np.zeros(3))
        kept = _MOUNTS[robot] = (model, model.createData())
    return kept


def mount_wrenches(robot: ArmModel, motion: Motion) -> np.ndarray:
    """The wrench (force, torque) the mount gives the arm at every sample, (N+1, 6), N and N m."""
    model, data = _mount(robot)
    b0, z = pin.neutral(model)[:7], np.zeros(6)
    A = accelerations(motion)
    return np.array([pin.rnea(model, data, np.concatenate([b0, robot.to_pin(q)]), np.concatenate([z, v]),
                              np.concatenate([z, a]))[:6].copy() for q, v, a in zip(motion.q, motion.qd, A,
                                                                                     strict=True)])


def reaction_summary(robot: ArmModel, motion: Motion) -> dict[str, float]:
    """Peak force (N) and torque (N m) on a fixed mount, and their impulses (N s, N m s)."""
    w = mount_wrenches(robot, motion)
    f, tau = np.linalg.norm(w[:, :3], axis=1), np.linalg.norm(w[:, 3:], axis=1)
    return {"peak_force": float(f.max()), "peak_torque": float(tau.max()),
            "force_impulse": float(np.sum(f[:-1]) * motion.dt), "torque_impulse": float(np.sum(tau[:-1]) * motion.dt)}


def base_summary(robot: FloatingArm, motion: Motion) -> dict[str, float]:
    """The free base's motion and the momentum check (see the module docstring)."""
    B, V = motion.base, motion.base_velocity
    att = attitude(B)
    lin = 2 if robot.base_spec.kind == "planar" else 3
    rate = angular_rate(V)
    h = np.array([robot.momentum(b, q, v) for b, q, v in zip(B, motion.q, motion.qd, strict=True)])
    imparted = max(float(np.max(np.linalg.norm(
        [robot._inertia(q)[1][: robot.nb, robot.nb:] @ v for q, v in zip(motion.q, motion.qd, strict=True)],
        axis=1))), 1e-300)
    # the base's own motion: its pose differences over each step, at the step's midpoint (O(dt^2))
    steps = [robot.momentum_of_twist(pin.interpolate(robot.root, b0, b1, 0.5), 0.5 * (q0 + q1),
                                     pin.difference(robot.root, b0, b1) / motion.dt, v)
             for b0, b1, q0, q1, v in zip(B[:-1], B[1:], motion.q[:-1], motion.q[1:], motion.qd[:-1], strict=True)]
    return {"displacement": float(np.linalg.norm(B[-1, :lin] - B[0, :lin])),
            "attitude_change": float(abs(att[-1])), "max_attitude_excursion": float(np.max(np.abs(att))),
            "peak_rate": float(rate.max()),
            "max_momentum_deviation": float(np.max(np.linalg.norm(h, axis=1)) / imparted),
            "max_momentum_deviation_integrated": float(np.max(np.linalg.norm(steps, axis=1)) / imparted)}


def base_metrics(robot: ArmModel, motion: Motion) -> dict[str, dict[str, float]]:
    """``{"base": ...}`` for a free base, ``{"reactions": ...}`` for a fixed one."""
    if robot.free_base is not None:
        return {"base": base_summary(robot, motion)}
    return {"reactions": reaction_summary(robot, motion)}
