"""What every planner shares: the interface and the IK step of eq. (2).

A planner is a small object with one method, ``plan(robot, path, q_init)``,
returning a :class:`~pmke.motion.Motion` sampled every ``dt`` seconds.

The IK step (:class:`Tracker`) integrates eq. (2) from q_i to q_{i+1}:

    dq = J^+ (x_ref(t_{i+1}) - x(q_i)) + (I - J^+ J) dq0

The first term is the feed-forward motion plus feedback on the task error with
gain 1/dt (dead-beat: the linearised error vanishes at the next sample);
``dq0 = qd0 dt`` is the secondary task (zero for LSV). Up to
``corrections`` Gauss-Newton steps ``q += J^+ e`` then remove the second-order
remainder, so tracking is exact to ~1e-10 m. Where the smallest singular value
of J falls below ``singular_threshold`` the step uses damped least squares
with damping equal to the threshold, and the motion records the first time.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import ClassVar, Protocol

import numpy as np

from ..exceptions import ConfigError
from ..motion import Motion
from ..paths import TimedPath
from ..robot import Robot
from ..schema import Field, positive

COMMON_FIELDS: dict[str, Field] = {
    "name": Field("str", "pmke"),
    "dt": Field("float", 0.01, positive),
    "singular_threshold": Field("float", 1e-2, positive),
    "corrections": Field("int", 1, lambda v: None if v >= 0 else "must be >= 0"),
}


class Planner(Protocol):
    """A planner: configured once, then ``plan(robot, path, q_init) -> Motion``."""

    name: ClassVar[str]

    def plan(self, robot: Robot, path: TimedPath, q_init: np.ndarray) -> Motion: ...


def whole_multiple(value: float, step: float, field: str, unit: str = "s") -> int:
    """``value / step`` as an integer, or a ConfigError naming ``field``."""
    k = value / step
    if abs(k - round(k)) > 1e-6 or round(k) < 1:
        raise ConfigError(f"{field}: {value} {unit} is not a whole multiple of planner.dt = {step} {unit}")
    return int(round(k))


@dataclass
class StepResult:
    """The next configuration, and what the step saw at the current one."""

    q: np.ndarray
    x: np.ndarray
    sigma_min: float
    damped: bool


class Tracker:
    """The IK step of eq. (2) with dead-beat tracking and singularity handling."""

    def __init__(self, robot: Robot, singular_threshold: float = 1e-2, corrections: int = 1) -> None:
        self.robot, self.threshold, self.corrections = robot, singular_threshold, corrections
        self.tol = 1e-11

    def pinv(self, J: np.ndarray) -> tuple[np.ndarray, np.ndarray, float, bool]:
        """(J^+, row-space basis V (n x m), smallest singular value, damped?)."""
        U, s, Vt = np.linalg.svd(J, full_matrices=False)
        smin = float(s[-1])
        damped = smin < self.threshold
        inv = s / (s**2 + self.threshold**2) if damped else 1.0 / s
        return (Vt.T * inv) @ U.T, Vt.T, smin, damped

    def step(self, q: np.ndarray, x_next: np.ndarray, dq0: np.ndarray | None = None) -> StepResult:
        """One IK step from ``q`` to the configuration that reaches ``x_next``."""
        robot = self.robot
        placement, J = robot.kinematics(q)
        x = robot.task_vector(placement)
        Jp, V, smin, damped = self.pinv(J)
        dq = Jp @ robot.task_error(placement, x_next)
        if dq0 is not None:
            dq += dq0 - (Jp @ (J @ dq0) if damped else V @ (V.T @ dq0))
        q1 = q + dq
        for _ in range(self.corrections):
            placement, J = robot.kinematics(q1)
            e = robot.task_error(placement, x_next)
            if np.max(np.abs(e)) < self.tol:
                break
            q1 = q1 + self.pinv(J)[0] @ e
        return StepResult(q1, x, smin, damped)


def run_tracking(
    robot: Robot,
    path: TimedPath,
    q_init: np.ndarray,
    dt: float,
    tracker: Tracker,
    secondary: Callable[[int, np.ndarray, np.ndarray], np.ndarray | None] | None = None,
) -> Motion:
    """Integrate eq. (2) over the whole path.

    ``secondary(i, q_i, qd_history)`` returns ``dq0`` for step i (or None);
    ``qd_history`` holds the velocities of the steps done so far.
    """
    n_steps = int(round(path.duration / dt))
    t = np.arange(n_steps + 1) * dt
    x_ref = path.sample(t)[0]
    q = np.empty((n_steps + 1, robot.nv))
    qd = np.zeros_like(q)
    sigma = np.empty(n_steps + 1)
    x = np.empty_like(x_ref)
    q[0] = q_init
    singular_time = None
    for i in range(n_steps):
        dq0 = secondary(i, q[i], qd[:i]) if secondary else None
        r = tracker.step(q[i], x_ref[i + 1], dq0)
        q[i + 1], x[i], sigma[i] = r.q, r.x, r.sigma_min
        qd[i] = (r.q - q[i]) / dt
        if r.damped and singular_time is None:
            singular_time = float(t[i])
    placement, J_end = robot.kinematics(q[-1])
    sigma[-1] = np.linalg.svd(J_end, compute_uv=False)[-1]
    x[-1] = robot.task_vector(placement)
    return Motion(t, q, qd, x, x_ref, sigma, singular_time is not None, singular_time)
