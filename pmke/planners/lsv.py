"""LSV: Least Squares Velocities, the plain Moore-Penrose solution.

Eq. (2) with the null-space term zero: ``qd = J^+ xd`` (plus the tracker's
dead-beat feedback), the locally minimum joint-speed-norm motion.
"""

from __future__ import annotations

import numpy as np

from pmke.model.interface import ArmModel
from pmke.paths.curves import TimedPath
from pmke.planners.base import Planner, run_tracking
from pmke.planners.motion import Motion
from pmke.planners.settings import LSVSettings


class LSV(Planner):
    """Plain pseudoinverse planner (settings: :class:`~pmke.planners.settings.LSVSettings`)."""

    name = "lsv"
    Settings = LSVSettings

    def _plan(self, model: ArmModel, path: TimedPath, q_init: np.ndarray) -> Motion:
        return run_tracking(model, path, q_init, self.settings.dt, self.tracker(model), deadline=self.deadline)
