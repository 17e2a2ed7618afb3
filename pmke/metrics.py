"""Figures of merit of a motion.

Kinetic-energy integral (paper eq. 4 over the whole run): ``sum_i 1/2 qd_i^T
M(q_i) qd_i dt`` over the N steps, J s. Spectral radius of M (paper eq. 6),
kg m^2. Peak joint speed, rad/s. Tracking error: norm of the position part of
``x_ref - x``, m.
"""

from __future__ import annotations

import numpy as np

from .motion import Motion
from .robot import Robot


def series(robot: Robot, motion: Motion) -> dict[str, np.ndarray]:
    """Per-sample kinetic energy (J), its running integral (J s), spectral radius of M."""
    n = len(motion.t)
    power = np.empty(n)
    radius = np.empty(n)
    for i in range(n):
        M = robot.mass_matrix(motion.q[i])
        power[i] = 0.5 * motion.qd[i] @ M @ motion.qd[i]
        radius[i] = np.linalg.eigvalsh(M)[-1]
    running = np.concatenate([[0.0], np.cumsum(power[:-1]) * motion.dt])
    return {"kinetic_energy": power, "energy_integral": running, "spectral_radius": radius}


def tracking_errors(robot: Robot, motion: Motion) -> np.ndarray:
    """Position tracking error at every sample, m."""
    d = motion.x_ref - motion.x
    if robot.task == "pose":
        d = d[:, :3]
    return np.linalg.norm(d, axis=1)


def orientation_error(motion: Motion) -> float:
    """Largest angle between the reference and the achieved orientation (pose tasks), rad."""
    import pinocchio as pin

    return float(max(np.linalg.norm(pin.log3(pin.exp3(r).T @ pin.exp3(a)))
                     for r, a in zip(motion.x_ref[:, 3:], motion.x[:, 3:], strict=True)))


def summary(robot: Robot, motion: Motion, s: dict[str, np.ndarray]) -> dict:
    """The scalar metrics of result.json."""
    rad = s["spectral_radius"]
    return {
        "kinetic_energy_integral": float(s["energy_integral"][-1]),
        "peak_joint_speed": np.max(np.abs(motion.qd), axis=0).tolist(),
        "max_tracking_error": float(np.max(tracking_errors(robot, motion))),
        **({"max_orientation_error": orientation_error(motion)} if robot.task == "pose" else {}),
        "min_singular_value": float(np.min(motion.sigma_min)),
        "spectral_radius_min": float(np.min(rad)),
        "spectral_radius_min_time": float(motion.t[int(np.argmin(rad))]),
        "spectral_radius_max": float(np.max(rad)),
        "max_limit_violation": limit_violation(robot, motion),
    }


def limit_violation(robot: Robot, motion: Motion, tol: float = 1e-9) -> float:
    """Largest excursion beyond a position (rad or m) or velocity (rad/s) limit; 0 when none.

    Excursions below ``tol`` are rounding, not violations, and count as 0.
    """
    with np.errstate(invalid="ignore"):  # inf - inf on continuous joints
        pos = np.maximum(robot.lower - motion.q, motion.q - robot.upper)
        vel = np.abs(motion.qd) - robot.velocity_limit
    worst = float(np.nanmax(np.concatenate([pos.ravel(), vel.ravel(), [0.0]])))
    return worst if worst > tol else 0.0
