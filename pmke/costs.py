"""Stage costs: what the planners minimise and what every result reports.

A cost is a *rate* ``L(q, v)`` (per second) integrated along a motion. Each cost
gives its value, its gradient and its Hessian blocks in ``q`` and ``v``;
:func:`stage` and :func:`stage_derivatives` turn it into the term of one step of
length ``h`` between consecutive samples ``q0``, ``q1``,

    S(q0, q1) = h L(p, v),   v = difference(q0, q1) / h,   p = integrate(q0, a difference(q0, q1)),

with the evaluation point ``a`` = 0 (left rule: the metrics and the whole-path
solver) or 1/2 (midpoint: PMKE's window). A cost whose rate also depends on the
acceleration couples three samples (``coupling = 3``); the two here couple two.

Costs now:

- ``kinetic_energy``: ``1/2 v^T M(q) v`` (J), integral in J s;
- ``joint_speed``: ``1/2 |v|^2`` (rad^2/s^2), integral in rad^2/s: what LSV
  minimises at each instant.

Adding a cost: write one class here (subclass :class:`Cost`, or
:class:`VelocityMetricCost` when the rate is ``1/2 v^T W(q) v``), decorate it
with ``@register``, and test its derivatives against finite differences
(``tests/test_costs.py`` runs that check on every registered cost). It is then
accepted as ``cost:`` by the optimising planners and reported in every
``result.json`` under ``costs``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from .exceptions import PmkeError, did_you_mean
from .model import ArmModel

_FD = 1e-6  # finite-difference step for the q-Hessian of a rate, rad


@dataclass(frozen=True)
class RateDerivatives:
    """``L`` and its derivatives at one (q, v): ``q``, ``v`` gradients; ``qq``, ``qv``, ``vv`` Hessian blocks.

    ``qv[i, j] = d2L / dq_i dv_j``. The Hessian blocks are None unless asked for.
    """

    value: float
    q: np.ndarray
    v: np.ndarray
    qq: np.ndarray | None = None
    qv: np.ndarray | None = None
    vv: np.ndarray | None = None


class Cost(ABC):
    """A rate ``L(q, v)`` to integrate along a motion (see the module docstring)."""

    name: ClassVar[str]
    unit: ClassVar[str]  # of the integral
    rate_unit: ClassVar[str]
    coupling: ClassVar[int] = 2  # consecutive samples one stage term couples

    @abstractmethod
    def rate(self, model: ArmModel, q: np.ndarray, v: np.ndarray) -> float:
        """``L(q, v)``, in :attr:`rate_unit`."""

    @abstractmethod
    def derivatives(self, model: ArmModel, q: np.ndarray, v: np.ndarray, hessian: bool = False,
                    qq: bool = True) -> RateDerivatives:
        """``L`` with its gradient, and with its Hessian blocks when ``hessian``.

        ``qq`` False leaves ``d2L/dq2`` zero (second order in the speed; a Gauss-Newton
        Hessian for solvers that iterate anyway, saving its finite differences).
        """

    def derivatives_rows(self, model: ArmModel, P: np.ndarray, V: np.ndarray) -> RateDerivatives:
        """:meth:`derivatives` with the Hessian at every row of ``P``, ``V`` (K, n): fields stacked on a first axis."""
        rows = [self.derivatives(model, p, v, hessian=True) for p, v in zip(P, V, strict=True)]
        fields = ("value", "q", "v", "qq", "qv", "vv")
        return RateDerivatives(*(np.array([getattr(r, f) for r in rows]) for f in fields))

    def curvature(self, model: ArmModel, q: np.ndarray) -> float:
        """A typical diagonal entry of ``d2L/dv2`` at ``q`` (at rest): the scale optimisers and penalties use."""
        vv = self.derivatives(model, q, np.zeros(model.nv), hessian=True).vv
        return float(np.mean(np.diag(vv)))

    def __repr__(self) -> str:
        return f"<cost {self.name} [{self.unit}]>"


class VelocityMetricCost(Cost):
    """``L = 1/2 v^T W(q) v`` for a symmetric positive definite metric ``W(q)``.

    Such a cost also has an instantaneous minimiser under ``J v = xd``, the
    ``W``-weighted pseudoinverse, and a constant-speed transition cost, which the
    self-motion sweep uses.
    """

    @abstractmethod
    def metric(self, model: ArmModel, q: np.ndarray) -> np.ndarray:
        """``W(q)``, (nv, nv)."""

    @abstractmethod
    def metric_derivative(self, model: ArmModel, q: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``W(q)`` and ``d(W(q) a)/dq`` at fixed ``a``."""

    def rate(self, model: ArmModel, q: np.ndarray, v: np.ndarray) -> float:
        return 0.5 * float(v @ self.metric(model, q) @ v)

    def curvature(self, model: ArmModel, q: np.ndarray) -> float:
        return float(np.mean(np.diag(self.metric(model, q))))

    def derivatives(self, model: ArmModel, q: np.ndarray, v: np.ndarray, hessian: bool = False,
                    qq: bool = True) -> RateDerivatives:
        W, D = self.metric_derivative(model, q, v)
        Wv = W @ v
        Lq = 0.5 * (v @ D)
        if not hessian:
            return RateDerivatives(0.5 * float(v @ Wv), Lq, Wv)
        Lqq = self._rate_qq(model, q, v, Lq) if qq else np.zeros((len(q), len(q)))
        return RateDerivatives(0.5 * float(v @ Wv), Lq, Wv, Lqq, D.T, W)

    def derivatives_rows(self, model: ArmModel, P: np.ndarray, V: np.ndarray) -> RateDerivatives:
        n = model.nv
        WD = [self.metric_derivative(model, p, v) for p, v in zip(P, V, strict=True)]
        W, D = np.array([w for w, _ in WD]), np.array([d for _, d in WD])
        Wv = np.einsum("kij,kj->ki", W, V)
        Lq = 0.5 * np.einsum("ki,kij->kj", V, D)
        Dp = np.array([[self.metric_derivative(model, model.integrate(p, e), v)[1] for e in np.eye(n) * _FD]
                       for p, v in zip(P, V, strict=True)])  # (K, n perturbations, n, n)
        K = (0.5 * np.einsum("ki,keij->kej", V, Dp) - Lq[:, None]) / _FD
        return RateDerivatives(0.5 * np.einsum("ki,ki->k", V, Wv), Lq, Wv, 0.5 * (K + K.transpose(0, 2, 1)),
                               D.transpose(0, 2, 1), W)

    def _rate_qq(self, model: ArmModel, q: np.ndarray, v: np.ndarray, Lq: np.ndarray) -> np.ndarray:
        """``d2L/dq2`` at fixed v, by forward differences of the analytic gradient."""
        rows = [0.5 * (v @ self.metric_derivative(model, model.integrate(q, e), v)[1]) - Lq
                for e in np.eye(len(q)) * _FD]
        K = np.array(rows) / _FD
        return 0.5 * (K + K.T)


COSTS: dict[str, Cost] = {}


def register(cls: type[Cost]) -> type[Cost]:
    """Class decorator: make a cost known by its ``name``."""
    COSTS[cls.name] = cls()
    return cls


class UnknownCost(PmkeError):
    """A cost name that is not registered."""


def get_cost(name: str | Cost) -> Cost:
    """The registered cost called ``name`` (a :class:`Cost` is returned as it is)."""
    if isinstance(name, Cost):
        return name
    if name not in COSTS:
        raise UnknownCost(f"unknown cost '{name}'{did_you_mean(name, COSTS)}; known: {', '.join(COSTS)}")
    return COSTS[name]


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


# ---- from rates to stage terms ---------------------------------------------------------------
@dataclass(frozen=True)
class StageDerivatives:
    """One stage term ``S(q0, q1)``: value, gradients ``g0``, ``g1`` and Hessian blocks.

    ``h00 = d2S/dq0^2``, ``h11 = d2S/dq1^2``, ``h10 = d2S/dq1 dq0`` (rows q1, columns q0).
    """

    value: float
    g0: np.ndarray
    g1: np.ndarray
    h00: np.ndarray | None = None
    h11: np.ndarray | None = None
    h10: np.ndarray | None = None


def _point_and_speed(model: ArmModel, q0: np.ndarray, q1: np.ndarray, h: float, a: float):
    d = model.difference(q0, q1)
    return (model.integrate(q0, a * d) if a else np.asarray(q0, float)), d / h


def stage(cost: Cost, model: ArmModel, q0: np.ndarray, q1: np.ndarray, h: float, a: float = 0.0) -> float:
    """``h L(p, v)`` for one step of ``h`` s from ``q0`` to ``q1`` (point ``a`` along the step)."""
    p, v = _point_and_speed(model, q0, q1, h, a)
    return h * cost.rate(model, p, v)


def stage_derivatives(cost: Cost, model: ArmModel, q0: np.ndarray, q1: np.ndarray, h: float, a: float = 0.0,
                      hessian: bool = False, qq: bool = True) -> StageDerivatives:
    """:func:`stage` with its derivatives by the chain rule.

    With ``c0 = 1 - a``, ``c1 = a`` (dp/dq) and ``s0 = -1``, ``s1 = 1`` (h dv/dq),
    ``dS/dq_i = h c_i L_q + s_i L_v`` and
    ``d2S/dq_i dq_j = h c_i c_j L_qq + c_i s_j L_qv + s_i c_j L_qv^T + s_i s_j L_vv / h``.
    The Jacobians of integrate/difference are taken as the identity, exact on the
    Euclidean chart of a fixed-base arm. ``qq``: see :meth:`Cost.derivatives`.
    """
    p, v = _point_and_speed(model, q0, q1, h, a)
    r = cost.derivatives(model, p, v, hessian, qq)
    c0, c1 = 1.0 - a, a
    g0, g1 = h * c0 * r.q - r.v, h * c1 * r.q + r.v
    if not hessian:
        return StageDerivatives(h * r.value, g0, g1)

    def block(ci: float, si: float, cj: float, sj: float) -> np.ndarray:
        return h * ci * cj * r.qq + ci * sj * r.qv + si * cj * r.qv.T + si * sj * r.vv / h

    return StageDerivatives(h * r.value, g0, g1, block(c0, -1, c0, -1), block(c1, 1, c1, 1), block(c1, 1, c0, -1))


def stage_derivatives_rows(cost: Cost, model: ArmModel, Q: np.ndarray, dts: np.ndarray,
                           a: float = 0.0) -> StageDerivatives:
    """:func:`stage_derivatives` with the Hessian for every step of the samples ``Q`` (N+1, n), steps ``dts``
    (N,): each field stacked over the N steps (one batched pass: :meth:`Cost.derivatives_rows`)."""
    h = np.asarray(dts, float)
    d = model.difference(Q[:-1], Q[1:])
    P = model.integrate(Q[:-1], a * d) if a else np.asarray(Q[:-1], float)
    r = cost.derivatives_rows(model, P, d / h[:, None])
    c0, c1 = 1.0 - a, a
    hv, hm = h[:, None], h[:, None, None]
    qvT = r.qv.transpose(0, 2, 1)

    def block(ci: float, si: float, cj: float, sj: float) -> np.ndarray:
        return hm * ci * cj * r.qq + ci * sj * r.qv + si * cj * qvT + si * sj * r.vv / hm

    return StageDerivatives(h * r.value, hv * c0 * r.q - r.v, hv * c1 * r.q + r.v, block(c0, -1, c0, -1),
                            block(c1, 1, c1, 1), block(c1, 1, c0, -1))


def rates(cost: Cost, model: ArmModel, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """``L(q_i, qd_i)`` at every sample of a motion (rows of ``q`` and ``qd``)."""
    return np.array([cost.rate(model, qi, vi) for qi, vi in zip(q, qd, strict=True)])


def integral(cost: Cost, model: ArmModel, Q: np.ndarray, dts: np.ndarray, a: float = 0.0) -> float:
    """Sum of the stage terms of the samples ``Q`` (N+1, n) over steps ``dts`` (N,), in ``cost.unit``."""
    return float(sum(stage(cost, model, Q[k], Q[k + 1], h, a) for k, h in enumerate(dts)))
