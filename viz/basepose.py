"""A free base in the replay: its pose at every sample as a 4 x 4 transform, and its box.

A run planned on a free base (``config.robot.base.type: free``) carries the base's pose in
``motion.npz`` (``base``: Pinocchio's planar x, y, cos, sin or free-flyer x, y, z, qx, qy, qz,
qw). The replay hangs the arm, its ghosts and the base's box under that transform, so the
whole arm moves and turns with its base; a fixed base has none of this.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from pmke.model.base_pose import attitude, body_centre, xyz_quaternion
from pmke_viz.runs import Run
from pmke_viz.scene import ee_positions, skeleton


def base_transforms(run: Run) -> np.ndarray | None:
    """(N+1, 4, 4) world transforms of the base at every sample, or None for a fixed base."""
    base = run.arrays.get("base")
    if base is None:
        return None
    return np.array([pin.XYZQUATToSE3(b).homogeneous for b in xyz_quaternion(base)])


def base_attitude(run: Run) -> np.ndarray | None:
    """The base's rotation from its start, rad, at every sample (:func:`pmke.model.base_pose.attitude`), or None."""
    base = run.arrays.get("base")
    return None if base is None else attitude(base)


def base_box(run: Run) -> tuple[list[float], np.ndarray]:
    """The box drawn for the base: size (m) and its centre in the base frame (the body's centre of mass;
    for a planar arm, seen from above, just below the arm's plane so that the arm stays in view)."""
    sec = ((run.meta.get("config") or {}).get("robot") or {}).get("base") or {}
    size = [float(v) for v in (sec.get("size") or [0.3, 0.3, 0.3])]
    return size, body_centre("planar" if run.task == "xy" else "free", sec.get("com") or [0.0, 0.0, 0.0], size)


def box_corners(run: Run, transforms: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """The base box's corners in the world at the samples ``idx``, (8 len(idx), 3): for framing."""
    size, centre = base_box(run)
    local = centre + 0.5 * np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * size
    return np.vstack([local @ transforms[i, :3, :3].T + transforms[i, :3, 3] for i in idx])


def in_world(transforms: np.ndarray | None, points: np.ndarray) -> np.ndarray:
    """Points (N, 3) given in the base frame at each sample, put in the world (unchanged for a fixed base)."""
    if transforms is None:
        return points
    return np.einsum("kij,kj->ki", transforms[:, :3, :3], points) + transforms[:, :3, 3]


def world_skeleton(run: Run, k: int) -> np.ndarray:
    """The arm's link polyline at sample ``k`` in the world, its base where the run's base was."""
    pts = skeleton(run.robot, run.arrays["q"][k])
    T = base_transforms(run)
    return pts if T is None else pts @ T[k, :3, :3].T + T[k, :3, 3]


def world_ee(run: Run) -> np.ndarray:
    """End-effector positions at every sample in the world (N+1, 3)."""
    return in_world(base_transforms(run), ee_positions(run.robot, run.arrays["q"]))


def base_outline(run: Run, k: int) -> np.ndarray | None:
    """The base box's footprint (5 x 3, closed) at sample ``k``, seen from above; None for a fixed base."""
    T = base_transforms(run)
    if T is None:
        return None
    size, centre = base_box(run)
    corners = centre + 0.5 * np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0], [-1, -1, 0]]) * size
    return corners @ T[k, :3, :3].T + T[k, :3, 3]
