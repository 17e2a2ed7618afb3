"""What every planner shares: the interface and the IK step of eq. (2).

A planner is a small object with one method, ``plan(robot, path, q_init)``,
returning a :class:`~pmke.motion.Motion` sampled every ``dt`` seconds.

:func:`run_tracking` integrates eq. (2) over a whole path with the IK step of
:class:`~pmke.planners.tracker.Tracker`, for LSV (no secondary task) and PMKE
(the prediction spline as secondary task); the motion records the first time
the Jacobian was near-singular.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import ClassVar, Protocol

import numpy as np

from ..exceptions import ConfigError
from ..motion import Motion
from ..paths import TimedPath
from ..robot import Robot
from ..schema import Field, positive
from .tracker import StepResult, Tracker

__all__ = ["COMMON_FIELDS", "Planner", "StepResult", "Tracker", "needs_redundancy", "run_tracking", "whole_multiple"]

COMMON_FIELDS: dict[str, Field] = {
    "name": Field("str", "pmke"),
    "dt": Field("float", 0.01, positive),
    "singular_threshold": Field("float", 1e-2, positive),
    "corrections": Field("int", 1, lambda v: None if 0 <= v <= 10 else f"must be between 0 and 10 (got {v})"),
}


class Planner(Protocol):
    """A planner: configured once, then ``plan(robot, path, q_init) -> Motion``."""

    name: ClassVar[str]

    def plan(self, robot: Robot, path: TimedPath, q_init: np.ndarray) -> Motion: ...


def needs_redundancy(planner: str, robot: Robot) -> str | None:
    """Why ``planner`` cannot run: the task leaves no redundancy to optimise; None when it does."""
    if robot.nv <= robot.m:
        return (f"planner {planner}: {robot.name} has no redundancy for a {robot.task} task "
                f"({robot.nv} joints, {robot.m} task rows); use planner lsv")
    return None


def whole_multiple(value: float, step: float, field: str, unit: str = "s") -> int:
    """``value / step`` as an integer, or a ConfigError naming ``field``."""
    k = value / step
    if abs(k - round(k)) > 1e-6 or round(k) < 1:
        raise ConfigError(f"{field}: {value} {unit} is not a whole multiple of planner.dt = {step} {unit}")
    return int(round(k))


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
    n_steps = path.steps(dt)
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
