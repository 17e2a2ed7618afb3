"""LSV: Least Squares Velocities, the plain Moore-Penrose solution.

Eq. (2) with the null-space term zero: ``qd = J^+ xd`` (plus the tracker's
dead-beat feedback), the locally minimum joint-speed-norm motion.
"""

from __future__ import annotations

import numpy as np

from ..model import ArmModel
from ..motion import Motion
from ..paths import TimedPath
from .base import Planner, run_tracking
from .settings import LSVSettings


class LSV(Planner):
    """Plain pseudoinverse planner (settings: :class:`~pmke.planners.settings.LSVSettings`)."""

    name = "lsv"
    Settings = LSVSettings

    def _plan(self, model: ArmModel, path: TimedPath, q_init: np.ndarray) -> Motion:
        return run_tracking(model, path, q_init, self.settings.dt, self.tracker(model), deadline=self.deadline)
