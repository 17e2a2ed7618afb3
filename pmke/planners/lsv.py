"""LSV: Least Squares Velocities, the plain Moore-Penrose solution.

Eq. (2) with the null-space term zero: ``qd = J^+ xd`` (plus the tracker's
dead-beat feedback), the locally minimum joint-speed-norm motion.
"""

from __future__ import annotations

from pmke.planners.base import Planner
from pmke.planners.settings import LSVSettings


class LSV(Planner):
    """Plain pseudoinverse planner (settings: :class:`~pmke.planners.settings.LSVSettings`)."""

    name = "lsv"
    Settings = LSVSettings
