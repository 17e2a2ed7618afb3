"""The cost interface and the registry (see the package docstring)."""

from __future__ import annotations

import re
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from pmke.costs.stages import stage, stage_derivatives, stage_derivatives_rows
from pmke.exceptions import PmkeError, did_you_mean, expect_name
from pmke.model.interface import ArmModel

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


@dataclass(frozen=True)
class PathTerms:
    """A cost's integral over samples ``q_0..q_N`` (its unit), gradient ``g`` (N+1, n) and banded Hessian
    blocks: diagonal ``Hd`` (N+1, n, n), ``B_k = d2/dq_{k+1}dq_k`` (N, n, n), ``B2_k = d2/dq_{k+2}dq_k``
    (N-1, n, n; zero for a cost of the velocities). The blocks are None for a gradient alone."""

    value: float
    g: np.ndarray
    Hd: np.ndarray | None = None
    B: np.ndarray | None = None
    B2: np.ndarray | None = None


class Cost(ABC):
    """A rate ``L(q, v)`` to integrate along a motion (see the module docstring).

    Every cost brings its own terms over a motion's samples (:meth:`path_integral`, :meth:`path_terms`,
    :meth:`step_terms`) and, where it has one, its metric (:meth:`as_metric`): the planners and plots ask
    the cost, never its class.
    """

    name: ClassVar[str]
    unit: ClassVar[str]  # of the integral
    rate_unit: ClassVar[str]
    coupling: ClassVar[int] = 2  # consecutive samples one stage term couples
    of_torques: ClassVar[bool] = False  # its rate is of the torques, so of the accelerations too

    def as_metric(self) -> VelocityMetricCost | None:
        """This cost as a velocity metric ``1/2 v^T W(q) v`` (what the weighted pseudoinverse and the metric
        steering need), or None when its rate is not one."""
        return None

    def smoothed(self, model: ArmModel) -> bool:
        """Whether the optimisers see a smoothed stand-in for a kink in this cost's rate on ``model`` that
        :meth:`sharpened` can narrow (results always report the exact figure); False here."""
        return False

    def sharpened(self, factor: float) -> Cost:
        """This cost with its smoothing ``factor`` times narrower (:meth:`smoothed`); itself where it has none."""
        return self

    def path_integral(self, model: ArmModel, Q: np.ndarray, dts: np.ndarray, a: float = 0.0,
                      smooth: bool = False) -> float:
        """The sum of the stage terms of samples ``Q`` (N+1, n) on steps ``dts`` (N,, s), in :attr:`unit`
        (point ``a`` along each step; ``smooth``: the smoothed figure an optimiser minimises, where it differs)."""
        return float(sum(stage(self, model, Q[k], Q[k + 1], h, a) for k, h in enumerate(dts)))

    def step_terms(self, model: ArmModel, Q: np.ndarray, dts: np.ndarray) -> np.ndarray:
        """Each sample's share of :meth:`path_integral` (N+1,): its step's term, none for the last sample."""
        return np.append([stage(self, model, Q[k], Q[k + 1], h) for k, h in enumerate(dts)], 0.0)

    def path_terms(self, model: ArmModel, Q: np.ndarray, dts: np.ndarray, a: float = 0.0, hessian: bool = True,
                   batched: bool = True, **ends) -> PathTerms:
        """:meth:`path_integral` with its gradient and, when ``hessian``, its Hessian blocks (:class:`PathTerms`).

        ``batched``: the Hessians of all steps in one pass (:func:`~pmke.costs.stages.stage_derivatives_rows`,
        for long motions) or one call a step (a short window); the same terms to rounding. ``ends``: what a
        cost of the torques needs of the motion around the samples (:func:`~pmke.costs.dynamic.sample_motion`);
        a cost of the velocities needs nothing.
        """
        N, n = len(Q) - 1, Q.shape[1]
        g = np.zeros((N + 1, n))
        if hessian and batched:
            d = stage_derivatives_rows(self, model, Q, dts, a)
            g[:-1] += d.g0
            g[1:] += d.g1
            Hd = np.zeros((N + 1, n, n))
            Hd[:-1] += d.h00
            Hd[1:] += d.h11
            return PathTerms(float(np.sum(d.value)), g, Hd, d.h10.copy(), np.zeros((max(N - 1, 0), n, n)))
        total = 0.0
        Hd, B = (np.zeros((N + 1, n, n)), np.zeros((N, n, n))) if hessian else (None, None)
        for k in range(N):
            d = stage_derivatives(self, model, Q[k], Q[k + 1], dts[k], a, hessian=hessian)
            total += d.value
            g[k] += d.g0
            g[k + 1] += d.g1
            if hessian:
                Hd[k] += d.h00
                Hd[k + 1] += d.h11
                B[k] = d.h10
        return PathTerms(total, g, Hd, B, np.zeros((max(N - 1, 0), n, n)) if hessian else None)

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

    def available(self, model: ArmModel) -> bool:
        """Whether this cost can be evaluated on ``model`` (``base_rate`` needs a free base)."""
        return True

    def derivatives_rows(self, model: ArmModel, P: np.ndarray, V: np.ndarray) -> RateDerivatives:
        """:meth:`derivatives` with the Hessian at every row of ``P``, ``V`` (K, n): fields stacked on a first axis."""
        rows = [self.derivatives(model, p, v, hessian=True) for p, v in zip(P, V, strict=True)]
        fields = ("value", "q", "v", "qq", "qv", "vv")
        return RateDerivatives(*(np.array([getattr(r, f) for r in rows]) for f in fields))

    def stiffness(self, model: ArmModel, q: np.ndarray, h: float) -> float:
        """A typical diagonal entry of one step's Hessian in ``q`` for steps of ``h`` s: what penalties scale to."""
        return self.curvature(model, q) / h

    def curvature(self, model: ArmModel, q: np.ndarray) -> float:
        """A typical diagonal entry of ``d2L/dv2`` at ``q`` (at rest): the scale optimisers and penalties use."""
        vv = self.derivatives(model, q, np.zeros(model.nv), hessian=True).vv
        return float(np.mean(np.diag(vv)))

    def __repr__(self) -> str:
        return f"<cost {self.name} [{self.unit}]>"


class VelocityMetricCost(Cost):
    """``L = 1/2 v^T W(q) v`` for a symmetric positive definite metric ``W(q)`` (``definite`` False: only
    semidefinite, usable only in a weighted sum with a definite cost).

    Such a cost also has an instantaneous minimiser under ``J v = xd``, the
    ``W``-weighted pseudoinverse, and a constant-speed transition cost, which the
    self-motion sweep uses.
    """

    definite: ClassVar[bool] = True

    def as_metric(self) -> VelocityMetricCost:
        return self

    def __mul__(self, weight: float) -> WeightedSum:
        """``w * cost``: the cost weighted, a :class:`WeightedSum` of one term."""
        return WeightedSum([(_weight(weight, self), self)])

    __rmul__ = __mul__

    def __add__(self, other: Cost) -> WeightedSum:
        """``cost_a + cost_b``: a :class:`WeightedSum` of the terms of both (Crocoddyl's ``CostModelSum``)."""
        return WeightedSum(_terms(self) + _terms(other))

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
    expect_name("cost", name, UnknownCost)
    if "+" in name or "*" in name:
        return weighted_sum(name)
    if name not in COSTS:
        raise UnknownCost(f"unknown cost '{name}'{did_you_mean(name, COSTS)}; known: {', '.join(COSTS)}")
    return COSTS[name]


# ---- weighted sums: a cost name "w1 * name1 + w2 * name2" of costs of the velocities, whose metric is
# the weighted sum of theirs and whose unit is the first term's (the weights carry the rest)
_TERM = re.compile(r"^\s*(?:([0-9.eE+-]+)\s*\*\s*)?([a-z_]+)\s*$")


class WeightedSum(VelocityMetricCost):
    """``sum_k w_k L_k`` of costs of the velocities (see the module docstring), composed as objects
    (``COSTS["kinetic_energy"] + 10 * COSTS["base_rate"]``) or read from a string (:func:`weighted_sum`)."""

    def __init__(self, terms: list[tuple[float, VelocityMetricCost]], name: str | None = None) -> None:
        self.terms = terms
        self.name = name or " + ".join(f"{w:g} * {c.name}" for w, c in terms)
        self.definite = any(w > 0 and c.definite for w, c in terms)
        self.unit, self.rate_unit = terms[0][1].unit, terms[0][1].rate_unit

    def available(self, model: ArmModel) -> bool:
        return all(c.available(model) for _, c in self.terms)

    def metric(self, model: ArmModel, q: np.ndarray) -> np.ndarray:
        return sum(w * c.metric(model, q) for w, c in self.terms)

    def metric_derivative(self, model: ArmModel, q: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        parts = [(w, c.metric_derivative(model, q, a)) for w, c in self.terms]
        return sum(w * p[0] for w, p in parts), sum(w * p[1] for w, p in parts)


def weighted_sum(text: str) -> WeightedSum:
    """The cost a ``"w1 * name1 + w2 * name2"`` string names; UnknownCost with the term at fault."""
    terms = []
    for part in re.split(r"(?<![0-9.][eE])\+", text):  # not the + of an exponent, 1e+2
        m = _TERM.match(part)
        if not m:
            raise UnknownCost(f"cost '{text}': cannot read the term '{part.strip()}' (write [weight *] name)")
        try:
            w = float(m.group(1)) if m.group(1) else 1.0
        except ValueError:
            raise UnknownCost(f"cost '{text}': '{m.group(1)}' is not a number") from None
        name = m.group(2)
        if name not in COSTS:
            raise UnknownCost(f"cost '{text}': unknown cost '{name}'; known: {', '.join(COSTS)}")
        if COSTS[name].as_metric() is None:
            raise UnknownCost(f"cost '{text}': {name} is a cost of the torques; only costs of the velocities sum")
        if not np.isfinite(w) or w < 0:
            raise UnknownCost(f"cost '{text}': the weight of {name} must be >= 0 (got {w})")
        terms.append((w, COSTS[name]))
    return WeightedSum(terms)


def _terms(cost: Cost) -> list[tuple[float, VelocityMetricCost]]:
    metric = cost.as_metric() if isinstance(cost, Cost) else None
    if metric is None:
        raise UnknownCost(f"{cost!r}: only costs of the velocities sum")
    return list(metric.terms) if isinstance(metric, WeightedSum) else [(1.0, metric)]


def _weight(w: float, cost: Cost) -> float:
    w = float(w)
    if not np.isfinite(w) or w < 0:
        raise UnknownCost(f"the weight of {cost.name} must be >= 0 (got {w})")
    return w
