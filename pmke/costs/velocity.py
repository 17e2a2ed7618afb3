"""Costs of the joint velocities: ``1/2 v^T W(q) v`` (kinetic energy, joint speed)."""

from __future__ import annotations

import numpy as np

from ..model import ArmModel
from .base import RateDerivatives, VelocityMetricCost, register


@register
class KineticEnergy(VelocityMetricCost):
    """``1/2 qd^T M(q) qd``: the arm's kinetic energy, J; integral J s (the paper's eq. 4)."""

    name = "kinetic_energy"
    unit = "J s"
    rate_unit = "J"

    def metric(self, model: ArmModel, q: np.ndarray) -> np.ndarray:
        return model.mass_matrix(q)

    def metric_derivative(self, model: ArmModel, q: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return model.inertia_derivative(q, a)


@register
class JointSpeed(VelocityMetricCost):
    """``1/2 |qd|^2``, rad^2/s^2; integral rad^2/s: LSV's pointwise objective, integrated."""

    name = "joint_speed"
    unit = "rad^2/s"
    rate_unit = "rad^2/s^2"

    def metric(self, model: ArmModel, q: np.ndarray) -> np.ndarray:
        return np.eye(model.nv)

    def metric_derivative(self, model: ArmModel, q: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return np.eye(model.nv), np.zeros((model.nv, model.nv))

    def _rate_qq(self, model: ArmModel, q: np.ndarray, v: np.ndarray, Lq: np.ndarray) -> np.ndarray:
        return np.zeros((model.nv, model.nv))

    def derivatives_rows(self, model: ArmModel, P: np.ndarray, V: np.ndarray) -> RateDerivatives:
        K, n = V.shape
        eye, zero = np.broadcast_to(np.eye(n), (K, n, n)), np.zeros((K, n, n))
        return RateDerivatives(0.5 * np.sum(V**2, axis=1), np.zeros((K, n)), V.copy(), zero, zero, eye)
