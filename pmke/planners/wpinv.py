"""WPINV: the cost-weighted pseudoinverse, the instantaneous minimiser of the cost's rate.

For a cost whose rate is ``1/2 qd^T W(q) qd`` (:class:`~pmke.costs.VelocityMetricCost`),
each IK step takes the joint velocity that meets the task at least rate,

    qd = W^-1 J^T (J W^-1 J^T)^-1 xd       (plus the tracker's dead-beat feedback),

the closed-form minimiser of ``qd^T W qd`` under ``J qd = xd``. For
``kinetic_energy`` (W the inertia matrix M) it is Whitney's inertia-weighted
pseudoinverse, the locally minimum kinetic-energy motion; for ``joint_speed``
(W = I) it is LSV. Same tracker, limits, singularity handling and result fields
as LSV: only the step's norm changes.
"""

from __future__ import annotations

from pmke.costs import get_cost
from pmke.model.interface import ArmModel
from pmke.planners.base import Planner
from pmke.planners.settings import WPinvSettings
from pmke.planners.tracker import Tracker


class WeightedPinv(Planner):
    """Cost-weighted pseudoinverse planner (settings: :class:`~pmke.planners.settings.WPinvSettings`)."""

    name = "wpinv"
    Settings = WPinvSettings

    def tracker(self, model: ArmModel) -> Tracker:
        return super().tracker(model, get_cost(self.settings.cost))
