"""Base poses: Pinocchio's planar (x, y, cos, sin) and free-flyer (x, y, z, quaternion x, y, z, w)
configurations as quaternions and attitudes; where the base's box sits. Units: m, rad."""

from __future__ import annotations

import numpy as np
import pinocchio as pin


def body_centre(kind: str, com: np.ndarray, size: tuple[float, float, float]) -> np.ndarray:
    """Where the base's box sits in the base frame, m: about the body's centre of mass, and for a planar
    base 5 cm below the arm's plane (the arm rides on top of it, as on a planar testbed's air bearing),
    so that the box is the body the arm must not strike and the replay draws."""
    centre = np.asarray(com, float)
    return centre - [0.0, 0.0, size[2] / 2 + 0.05] if kind == "planar" else centre


def xyz_quaternion(base: np.ndarray) -> np.ndarray:
    """Base poses (K, 4: planar x, y, cos, sin; or K, 7: free-flyer) as position and unit quaternion
    x, y, z, w, (K, 7), world frame."""
    if base.shape[1] == 7:
        return np.array(base, float)
    half = 0.5 * np.arctan2(base[:, 3], base[:, 2])
    zero = np.zeros(len(base))
    return np.column_stack([base[:, 0], base[:, 1], zero, zero, zero, np.sin(half), np.cos(half)])


def attitude(base: np.ndarray) -> np.ndarray:
    """The base's rotation from its first pose, rad, at every pose: a planar base's signed yaw (unwrapped),
    a free-flyer's angle of ``R_0^T R(t)``."""
    if base.shape[1] == 4:
        yaw = np.unwrap(np.arctan2(base[:, 3], base[:, 2]))
        return yaw - yaw[0]
    R0 = pin.Quaternion(base[0, 3:7]).toRotationMatrix()
    return np.array([np.linalg.norm(pin.log3(R0.T @ pin.Quaternion(b[3:7]).toRotationMatrix())) for b in base])


def angular_rate(twists: np.ndarray) -> np.ndarray:
    """The base's angular rate, rad/s, from its twists (K, 3 planar or K, 6 free-flyer, own frame)."""
    return np.abs(twists[:, 2]) if twists.shape[1] == 3 else np.linalg.norm(twists[:, 3:], axis=1)
