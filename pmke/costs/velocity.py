"""Costs of the joint velocities: ``1/2 v^T W(q) v`` (kinetic energy, joint speed, base rate).

``base_rate``: ``1/2 |omega_b|^2`` (rad^2/s^2; integral rad^2/s), the base's angular rate
on a free-floating base, ``omega_b = G_w(q) qd`` (the angular rows of the base's
twist per unit joint speed, :meth:`pmke.model.floating.FloatingArm.base_velocity_map`):
the cost of minimum attitude disturbance, ``W = G_w^T G_w`` (only semidefinite:
add it to a definite cost, e.g. ``kinetic_energy + 10 * base_rate``).
"""

from __future__ import annotations

import numpy as np

from pmke.costs.base import RateDerivatives, UnknownCost, VelocityMetricCost, register
from pmke.model.interface import ArmModel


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
    definite = False  # joint motions that do not turn the base cost nothing

    def available(self, model: ArmModel) -> bool:
        return model.free_base is not None

    def _select(self, model: ArmModel) -> np.ndarray:
        """S, the angular rows of the base's twist: the yaw of a planar base, the last three of a free-flyer."""
        nb = model.nb
        return np.eye(nb)[2:3] if nb == 3 else np.eye(nb)[3:]

    def metric(self, model: ArmModel, q: np.ndarray) -> np.ndarray:
        if not self.available(model):
            raise UnknownCost(f"cost base_rate: {model.name} has a fixed base (set robot.base to a free one)")
        Gw = self._select(model) @ model.base_velocity_map(q)
        return Gw.T @ Gw

    def metric_derivative(self, model: ArmModel, q: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        # W a = G^T S^T S G a: d/dq = d(G^T z)/dq at z = S^T S G a, plus G^T S^T S d(G a)/dq
        S = self._select(model)
        G = model.base_velocity_map(q)
        z = S.T @ (S @ (G @ a))
        dGa, dGtz = model.base_map_derivatives(q, a, z)
        return self.metric(model, q), dGtz + G.T @ S.T @ S @ dGa

    def curvature(self, model: ArmModel, q: np.ndarray) -> float:
        return max(float(np.mean(np.diag(self.metric(model, q)))), 1e-12)
