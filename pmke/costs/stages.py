"""From rates to stage terms: one step's term, its derivatives, and integrals along a motion."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from pmke.model.interface import ArmModel


class Cost(Protocol):
    """What a stage term needs of a cost: its rate and the rate's derivatives (:class:`pmke.costs.Cost`'s;
    named here, not imported, because that class builds its own terms from these functions)."""

    def rate(self, model: ArmModel, q: np.ndarray, v: np.ndarray) -> float: ...

    def derivatives(self, model: ArmModel, q: np.ndarray, v: np.ndarray, hessian: bool = False,
                    qq: bool = True) -> Any: ...

    def derivatives_rows(self, model: ArmModel, P: np.ndarray, V: np.ndarray) -> Any: ...

    def path_integral(self, model: ArmModel, Q: np.ndarray, dts: np.ndarray, a: float = 0.0,
                      smooth: bool = False) -> float: ...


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


def integral(cost: Cost, model: ArmModel, Q: np.ndarray, dts: np.ndarray, a: float = 0.0,
             smooth: bool = False) -> float:
    """Sum of the stage terms of the samples ``Q`` (N+1, n) over steps ``dts`` (N,), in ``cost.unit``.

    The cost's own :meth:`~pmke.costs.base.Cost.path_integral`: a cost of the torques
    (:mod:`pmke.costs.dynamic`) sums over the samples instead; ``smooth`` gives the smoothed figure its
    optimisers minimise rather than the exact one.
    """
    return cost.path_integral(model, Q, dts, a, smooth)
