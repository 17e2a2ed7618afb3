"""Costs of the joint torques: what the motors pay (``torque``, ``electrical``).

Their rate depends on the torques ``tau = model.torques(q, v, a)``, Pinocchio's RNEA
(the single source of torques: on a fixed base the arm's, with its gravity; on a
free base the floating model's, the base unforced, :meth:`pmke.model.floating.FloatingArm.torques`),
so on the accelerations too. On samples ``q_0..q_N`` with steps ``h_k`` (s) the speeds and
accelerations are the motion's own differences, the arm at rest before ``t_0`` and
after ``t_N`` (as :func:`pmke.evaluate.validate.accelerations` has them)::

    v_i = (q_{i+1} - q_i) / h_i  (v_N = 0),   a_i = (v_i - v_{i-1}) / hb_i  (v_{-1} = 0),

``hb_i`` the mean of the steps around sample i; the integral is
``sum_{i=0}^{N} hb_i l(tau_i, v_i)``, every sample's rate held for its step (for a
uniform grid, ``dt`` times the sum over all N+1 samples). A sample couples
``q_{i-1}, q_i, q_{i+1}`` (``coupling = 3``). :func:`sample_terms` gives the
integral's exact gradient and its Gauss-Newton Hessian (the torques' second
derivatives left out), block pentadiagonal, for the whole-path solver.
"""

from __future__ import annotations

from abc import abstractmethod
from dataclasses import dataclass

import numpy as np

from pmke.costs.base import Cost, PathTerms, register
from pmke.exceptions import ConfigError
from pmke.model.interface import ArmModel
from pmke.model.motors import FRICTION_SPEED, POWER_SMOOTHING, Motors, assumed_motors


@dataclass(frozen=True)
class TorqueRateDerivatives:
    """``l(tau, v)`` per sample (K,) and its derivatives: ``t`` (K, n), ``v``, ``tt``, ``tv`` (rows tau), ``vv``."""

    value: np.ndarray
    t: np.ndarray
    v: np.ndarray
    tt: np.ndarray
    tv: np.ndarray
    vv: np.ndarray


class TorqueCost(Cost):
    """A rate ``l(tau, v)`` of the joint torques and speeds (see the module docstring)."""

    coupling = 3
    of_torques = True

    def path_integral(self, model: ArmModel, Q: np.ndarray, dts: np.ndarray, a: float = 0.0,
                      smooth: bool = False) -> float:
        return sample_integral(self, model, Q, dts, exact=not smooth)

    def step_terms(self, model: ArmModel, Q: np.ndarray, dts: np.ndarray) -> np.ndarray:
        return sample_rates(self, model, Q, dts)[1]  # each sample's rate already weighted by its step

    def path_terms(self, model: ArmModel, Q: np.ndarray, dts: np.ndarray, a: float = 0.0, hessian: bool = True,
                   batched: bool = True, **ends) -> PathTerms:
        """:func:`sample_terms` (``a`` and ``batched`` do not apply: the terms sit on the samples)."""
        return PathTerms(*sample_terms(self, model, Q, dts, hessian, **ends))

    def rate(self, model: ArmModel, q: np.ndarray, v: np.ndarray) -> float:
        raise TypeError(f"cost {self.name} depends on accelerations: use pmke.costs.integral on a motion's samples")

    def derivatives(self, model, q, v, hessian=False, qq=True):  # noqa: ANN001, ANN201
        raise TypeError(f"cost {self.name} couples three samples: use pmke.costs.dynamic.sample_terms")

    @abstractmethod
    def torque_rate(self, model: ArmModel, tau: np.ndarray, v: np.ndarray, exact: bool = True) -> np.ndarray:
        """``l`` at every row of ``tau``, ``v`` (K, n); ``exact`` False: the smoothed rate the optimisers use."""

    @abstractmethod
    def torque_derivatives(self, model: ArmModel, tau: np.ndarray, v: np.ndarray) -> TorqueRateDerivatives:
        """The smoothed rate's derivatives at every row."""

    @abstractmethod
    def torque_weight(self, model: ArmModel) -> np.ndarray:
        """The diagonal ``d2l/dtau2`` (n,): the scale of this cost in torque."""

    def curvature(self, model: ArmModel, q: np.ndarray) -> float:
        M = model.mass_matrix(q)
        return float(np.mean(np.diag(M @ np.diag(self.torque_weight(model)) @ M)))

    def stiffness(self, model: ArmModel, q: np.ndarray, h: float) -> float:
        # a step's curvature in q: tau ~ M dq / h^2, held for h
        return self.curvature(model, q) / h**3


def torque_weights(model: ArmModel) -> np.ndarray:
    """W of the torque cost, (n,): the robot's ``torque_weights`` (config ``robot.torque_weights``), else ones."""
    w = getattr(model, "torque_weights", None)
    return np.ones(model.nv) if w is None else np.asarray(w, float)


@register
class Torque(TorqueCost):
    """``tau^T W tau`` (N^2 m^2), W diagonal; integral N^2 m^2 s: the torque norm integral.

    ``weights``: W's diagonal (n,) held by this cost; None (the registered ``torque``): the model's
    ``torque_weights`` (config ``robot.torque_weights``), else ones.
    """

    name = "torque"
    unit = "N^2 m^2 s"
    rate_unit = "N^2 m^2"

    def __init__(self, weights: np.ndarray | None = None) -> None:
        self.weights = None if weights is None else np.asarray(weights, float)

    def _w(self, model: ArmModel) -> np.ndarray:
        return torque_weights(model) if self.weights is None else _per_joint("weights", self.weights, model)

    def torque_weight(self, model: ArmModel) -> np.ndarray:
        return 2.0 * self._w(model)

    def torque_rate(self, model: ArmModel, tau: np.ndarray, v: np.ndarray, exact: bool = True) -> np.ndarray:
        return np.einsum("kj,j,kj->k", tau, self._w(model), tau)

    def torque_derivatives(self, model: ArmModel, tau: np.ndarray, v: np.ndarray) -> TorqueRateDerivatives:
        K, n = tau.shape
        w = self._w(model)
        zero = np.zeros((K, n, n))
        return TorqueRateDerivatives(self.torque_rate(model, tau, v), 2.0 * w * tau, np.zeros((K, n)),
                                     np.broadcast_to(np.diag(2.0 * w), (K, n, n)), zero, zero)


def sample_motion(model: ArmModel, Q: np.ndarray, dts: np.ndarray, v_before: np.ndarray | None = None,
                  last: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Speeds V (N+1, n), accelerations A (N+1, n) and weights hb (N+1,) of samples Q on steps dts
    (``hb_i``, the mean step around sample i, is also what ``a_i`` divides by).

    ``v_before``: the speed before ``q_0`` (default rest); ``last`` False leaves the last sample
    out of the integral (weight 0: a window of a motion that goes on, PMKE's).
    """
    h = np.asarray(dts, float)
    d = model.difference(Q[:-1], Q[1:]) / h[:, None]
    z = np.zeros((1, Q.shape[1]))
    V = np.vstack([d, z])
    hb = _mean_steps(h)
    before = z if v_before is None else np.asarray(v_before, float)[None]
    A = (V - np.vstack([before, d])) / hb[:, None]
    return V, A, hb if last else np.append(hb[:-1], 0.0)


def _mean_steps(h: np.ndarray) -> np.ndarray:
    """hb_i, the mean of the steps around each sample (the first and last steps repeated at the ends)."""
    H = np.concatenate([h[:1], h, h[-1:]])
    return 0.5 * (H[1:] + H[:-1])


def sample_integral(cost: TorqueCost, model: ArmModel, Q: np.ndarray, dts: np.ndarray, exact: bool = True,
                    **ends) -> float:
    """``sum_i hb_i l(tau_i, v_i)`` over the samples (see the module docstring), in ``cost.unit``.

    ``ends``: ``v_before`` and ``last`` of :func:`sample_motion`.
    """
    return float(np.sum(sample_rates(cost, model, Q, dts, exact, **ends)[1]))


def sample_torques(model: ArmModel, Q: np.ndarray, dts: np.ndarray, **ends
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The torques (N+1, n) of the motion's own speeds and accelerations (:func:`sample_motion`), N m or N,
    with those speeds V and the samples' weights hb: what the torque costs and the effort limits read."""
    V, A, hb = sample_motion(model, Q, dts, **ends)
    return np.array([model.torques(q, v, a) for q, v, a in zip(Q, V, A, strict=True)]), V, hb


def sample_rates(cost: TorqueCost, model: ArmModel, Q: np.ndarray, dts: np.ndarray,
                 exact: bool = True, **ends) -> tuple[np.ndarray, np.ndarray]:
    """The rate ``l_i`` at every sample (N+1,) and its weighted terms ``hb_i l_i``."""
    tau, V, hb = sample_torques(model, Q, dts, **ends)
    rate = cost.torque_rate(model, tau, V, exact)
    return rate, hb * rate


def sample_terms(cost: TorqueCost, model: ArmModel, Q: np.ndarray, dts: np.ndarray, hessian: bool = True, **ends):
    """Value, gradient g (N+1, n) and Gauss-Newton Hessian blocks of the smoothed integral.

    Blocks as :meth:`pmke.planners.wholepath.trajopt.PathProblem._energy_terms` wants them: diagonal
    Hd (N+1, n, n), ``B_k = d2/dq_{k+1}dq_k`` (N, n, n), ``B2_k = d2/dq_{k+2}dq_k`` (N-1, n, n).
    ``ends``: ``v_before`` and ``last`` of :func:`sample_motion` (neither changes the derivative maps).
    ``hessian`` False: the blocks are None (a gradient for SLSQP).
    """
    N, n = len(Q) - 1, Q.shape[1]
    h = np.asarray(dts, float)
    V, A, w_i = sample_motion(model, Q, dts, **ends)
    hb = _mean_steps(h)
    parts = [model.torque_derivatives(q, v, a) for q, v, a in zip(Q, V, A, strict=True)]
    tau, Tq, Tv, Ta = (np.array([p[k] for p in parts]) for k in range(4))
    r = cost.torque_derivatives(model, tau, V)
    # d v_i / d q_{i+o} and d a_i / d q_{i+o} for the offsets o = -1, 0, +1 (rest before and after)
    inv = np.append(1.0 / h, 0.0)  # 1/h_i, 0 for i = N (v_N = 0)
    inv_prev = np.concatenate([[0.0], 1.0 / h])  # 1/h_{i-1}, 0 for i = 0
    dv = {-1: np.zeros(N + 1), 0: -inv, 1: inv}
    da = {-1: inv_prev / hb, 0: (-inv - inv_prev) / hb, 1: inv / hb}
    Jt = {o: da[o][:, None, None] * Ta + dv[o][:, None, None] * Tv + (Tq if o == 0 else 0.0) for o in (-1, 0, 1)}
    g = np.zeros((N + 1, n))
    Hd, B, B2 = np.zeros((N + 1, n, n)), np.zeros((N, n, n)), np.zeros((max(N - 1, 0), n, n))
    w = w_i[:, None]
    for o in (-1, 0, 1):
        go = w * (np.einsum("kti,kt->ki", Jt[o], r.t) + dv[o][:, None] * r.v)
        _scatter(g, go, o)
    if not hessian:
        return float(np.sum(w_i * r.value)), g, None, None, None
    for o in (-1, 0, 1):
        for p in (-1, 0, 1):
            if p < o:
                continue
            blk = (np.einsum("kti,ktu,kuj->kij", Jt[p], r.tt, Jt[o])
                   + dv[o][:, None, None] * np.einsum("kti,ktj->kij", Jt[p], r.tv)
                   + dv[p][:, None, None] * np.einsum("kti,ktj->kji", Jt[o], r.tv)
                   + (dv[o] * dv[p])[:, None, None] * r.vv) * w_i[:, None, None]  # rows q_{i+p}, cols q_{i+o}
            _scatter_block(Hd, B, B2, blk, o, p)
    return float(np.sum(w_i * r.value)), g, Hd, B, B2


def _scatter(g: np.ndarray, rows: np.ndarray, o: int) -> None:
    """Add rows[i] to g[i + o] where that sample exists."""
    N1 = len(g)
    i = np.arange(N1)
    keep = (i + o >= 0) & (i + o < N1)
    np.add.at(g, i[keep] + o, rows[keep])


def _scatter_block(Hd: np.ndarray, B: np.ndarray, B2: np.ndarray, blk: np.ndarray, o: int, p: int) -> None:
    """Add the block (rows q_{i+p}, columns q_{i+o}), p >= o, of every sample i to the banded blocks."""
    N1 = len(Hd)
    i = np.arange(N1)
    keep = (i + o >= 0) & (i + p < N1)
    col = i[keep] + o
    target = {0: Hd, 1: B, 2: B2}[p - o]
    np.add.at(target, col, blk[keep] if p != o else 0.5 * (blk[keep] + blk[keep].transpose(0, 2, 1)))


def _motors(model: ArmModel) -> Motors:
    m = getattr(model, "motors", None)
    return assumed_motors(model.nv) if m is None else m


def _per_joint(name: str, values: np.ndarray, model: ArmModel) -> np.ndarray:
    if values.shape != (model.nv,):
        raise ConfigError(f"{name}: {values.size} values for the {model.nv} joints of {model.name}")
    return values


@register
class Electrical(TorqueCost):
    """The motors' electrical power (W), integral J: copper losses and mechanical power (:mod:`pmke.model.motors`).

    ``u = tau + b v + c tanh(v / e)`` (joint torque plus friction), ``P = sum_j r_j u_j^2 + s(u_j v_j)`` with
    ``r = R / (k n)^2``; ``s(x) = x`` with regeneration, else ``max(x, 0)``, smoothed for the optimisers as
    ``(x + sqrt(x^2 + d^2)) / 2`` (and the Coulomb sign as tanh); results report the exact figure.
    """

    name = "electrical"
    unit = "J"
    rate_unit = "W"

    def __init__(self, motors: Motors | None = None, smoothing: float = POWER_SMOOTHING) -> None:
        """``motors``: the parameters held by this cost; None (the registered ``electrical``): the model's
        (config ``motors:``), else the assumed ones. ``smoothing``: d, W (see the class docstring)."""
        self.motors, self.smoothing = motors, float(smoothing)

    def smoothed(self, model: ArmModel) -> bool:
        """Whether the power's kink ``max(x, 0)`` is smoothed on ``model`` (no regeneration); the Coulomb sign's
        tanh is smoothed either way, with its own fixed width, and is not what :meth:`sharpened` narrows."""
        return not self._m(model).regeneration

    def sharpened(self, factor: float) -> Electrical:
        """This cost with its power smoothing ``factor`` times narrower: a closer model of the exact rate,
        harder for a Newton method from far away (GLOBAL polishes with it from its first answer)."""
        return type(self)(self.motors, self.smoothing / factor)

    def _m(self, model: ArmModel) -> Motors:
        if self.motors is None:
            return _motors(model)
        _per_joint("motors", np.asarray(self.motors.copper), model)
        return self.motors

    def torque_weight(self, model: ArmModel) -> np.ndarray:
        return 2.0 * self._m(model).copper

    def torque_rate(self, model: ArmModel, tau: np.ndarray, v: np.ndarray, exact: bool = True) -> np.ndarray:
        if not exact:
            return self._smooth(self._m(model), tau, v, self.smoothing)[0]
        return np.sum(self.joint_power(model, tau, v), axis=1)

    def joint_power(self, model: ArmModel, tau: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Each joint's exact electrical power (K, n), W: ``r_j u_j^2 + u_j v_j`` (or its positive part)."""
        m = self._m(model)
        u = tau + m.viscous * v + m.coulomb * np.sign(v)
        x = u * v
        return m.copper * u**2 + (x if m.regeneration else np.maximum(x, 0.0))

    def torque_derivatives(self, model: ArmModel, tau: np.ndarray, v: np.ndarray) -> TorqueRateDerivatives:
        value, (lt, lv, ltt, ltv, lvv) = self._smooth(self._m(model), tau, v, self.smoothing, derivatives=True)
        diag = lambda d: d[:, :, None] * np.eye(d.shape[1])  # noqa: E731
        return TorqueRateDerivatives(value, lt, lv, diag(ltt), diag(ltv), diag(lvv))

    @staticmethod
    def _smooth(m: Motors, tau: np.ndarray, v: np.ndarray, d: float, derivatives: bool = False):  # noqa: ANN205
        r, th = m.copper, np.tanh(v / FRICTION_SPEED)
        f = m.viscous * v + m.coulomb * th
        f1 = m.viscous + m.coulomb * (1 - th**2) / FRICTION_SPEED
        f2 = -2 * m.coulomb * th * (1 - th**2) / FRICTION_SPEED**2
        u = tau + f
        x = u * v
        if m.regeneration:
            s, s1, s2 = x, np.ones_like(x), np.zeros_like(x)
        else:
            sq = np.sqrt(x**2 + d**2)
            s, s1, s2 = 0.5 * (x + sq), 0.5 * (1 + x / sq), 0.5 * d**2 / sq**3
        value = np.sum(r * u**2 + s, axis=1)
        if not derivatives:
            return value, None
        A, xv = 2 * r * u + s1 * v, f1 * v + u
        dA = 2 * r * f1 + s2 * xv * v + s1
        lvv = dA * f1 + A * f2 + s2 * xv * u + s1 * f1
        return value, (A, A * f1 + s1 * u, 2 * r + s2 * v**2, dA, lvv)
