"""LSV: Least Squares Velocities, the plain Moore-Penrose solution.

Eq. (2) with the null-space term zero: ``qd = J^+ xd`` (plus the tracker's
dead-beat feedback), the locally minimum joint-speed-norm motion.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from ..motion import Motion
from ..paths import TimedPath
from ..robot import Robot
from ..schema import Field
from .base import Tracker, run_tracking


class LSV:
    """Plain pseudoinverse planner.

    Args:
        dt: IK step, s.
        singular_threshold: smallest singular value of J below which the step is
            damped and the run flagged singular (m/rad for position tasks).
        corrections: Gauss-Newton corrections per step.
    """

    name: ClassVar[str] = "lsv"
    FIELDS: ClassVar[dict[str, Field]] = {}

    def __init__(self, dt: float = 0.01, singular_threshold: float = 1e-2, corrections: int = 1, **_: object):
        self.dt, self.singular_threshold, self.corrections = dt, singular_threshold, corrections

    def plan(self, robot: Robot, path: TimedPath, q_init: np.ndarray) -> Motion:
        tracker = Tracker(robot, self.singular_threshold, self.corrections, dt=self.dt)
        return run_tracking(robot, path, np.asarray(q_init, float), self.dt, tracker)
