"""Costs of the joint velocities: ``1/2 v^T W(q) v`` (kinetic energy, joint speed, base rate).

``base_rate``: ``1/2 |omega_b|^2`` (rad^2/s^2; integral rad^2/s), the base's angular rate
on a free-floating base, ``omega_b = G_w(q) qd`` (the angular rows of the base's
twist per unit joint speed, :meth:`pmke.floating.FloatingArm.base_velocity_map`):
the cost of minimum attitude disturbance, ``W = G_w^T G_w`` (only semidefinite:
add it to a definite cost, e.g. ``kinetic_energy + 10 * base_rate``).
"""

from __future__ import annotations

import numpy as np

from ..model import ArmModel
from .base import _FD, RateDerivatives, UnknownCost, VelocityMetricCost, register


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


@register
class BaseRate(VelocityMetricCost):
    """``1/2 |omega_b|^2``, rad^2/s^2: a free base's attitude disturbance (see the module docstring)."""

    name = "base_rate"
    unit = "rad^2/s"
    rate_unit = "rad^2/s^2"

    def available(self, model: ArmModel) -> bool:
        return hasattr(model, "base_velocity_map")

    def _rows(self, model: ArmModel, q: np.ndarray) -> np.ndarray:
        G = model.base_velocity_map(q)
        return G[2:3] if len(G) == 3 else G[3:]  # planar: the yaw rate; free-flyer: the angular rows

    def metric(self, model: ArmModel, q: np.ndarray) -> np.ndarray:
        if not self.available(model):
            raise UnknownCost(f"cost base_rate: {model.name} has a fixed base (set robot.base to a free one)")
        Gw = self._rows(model, q)
        return Gw.T @ Gw

    def metric_derivative(self, model: ArmModel, q: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        cols = [(self.metric(model, q + e) @ a - self.metric(model, q - e) @ a) / (2 * _FD)
                for e in np.eye(model.nv) * _FD]
        return self.metric(model, q), np.array(cols).T

    def curvature(self, model: ArmModel, q: np.ndarray) -> float:
        return max(float(np.mean(np.diag(self.metric(model, q)))), 1e-12)
