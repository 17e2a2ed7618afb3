"""Joint limits of the whole-path problem as an exterior quadratic penalty.

On samples q_0..q_N with steps h_k (s), d_k = difference(q_k, q_{k+1}):

- positions: lower <= q_i <= upper (rad or m);
- speeds: |d_k| <= velocity_limit h_k;
- accelerations, with the arm at rest before q_0 and after q_N (d_{-1} = d_N = 0):
  ``r_k = hb_k (d_k / h_k - d_{k-1} / h_{k-1})``, ``|r_k| <= acceleration_limit hb_k^2``,
  hb_k the mean of the two steps around sample k (k = 0..N). This is what makes
  the optimum start and end at rest.

Each excursion past a margin just inside a limit (``MARGIN``: rad or m for
positions, a fraction for speeds; ``ACCEL_MARGIN``, a fraction, for accelerations,
wider because the exterior penalty's optimum sits past its margin by gradient over
weight, and a coarse optimum put on the fine grid starts far outside an active
acceleration limit) is measured in rad (or m) and
costs ``w/2 excess^2``. Position and speed terms couple at most two samples, the
acceleration terms three, so the Gauss-Newton Hessian of the penalty is block
pentadiagonal: diagonal blocks, ``B_k = d2P/dq_{k+1}dq_k`` and ``B2_k = d2P/dq_{k+2}dq_k``.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from pmke.costs.dynamic import TorqueCost, TorqueRateDerivatives, sample_terms, sample_torques
from pmke.model.near import NearCache, near_gradients

MARGIN = 1e-3
ACCEL_MARGIN = 1e-2


class LimitPenalty:
    """The penalty of one time grid (steps ``dts``, s) for a model's limits; ``weight`` w in cost unit per rad^2."""

    def __init__(self, model, dts: np.ndarray) -> None:
        self.model, self.h = model, np.asarray(dts, float)
        self.lower, self.upper = model.lower, model.upper
        self.vmax, self.amax = model.velocity_limit, model.acceleration_limit
        H = np.concatenate([self.h[:1], self.h, self.h[-1:]])
        self.hb = 0.5 * (H[1:] + H[:-1])  # (N+1,)
        # r_k = a_k d_k - b_k d_{k-1}, k = 0..N: a_N = 0 (rest after), b_0 = 0 (rest before)
        self.a = np.append(self.hb[:-1] / self.h, 0.0)
        self.b = np.concatenate([[0.0], self.hb[1:] / self.h])
        self.weight = 0.0

    def steps(self, Q: np.ndarray) -> np.ndarray:
        return self.model.difference(Q[:-1], Q[1:])

    def accel_residuals(self, Q: np.ndarray) -> np.ndarray:
        """r_k (N+1, n), rad or m (see the module docstring)."""
        d = self.steps(Q)
        z = np.zeros((1, d.shape[1]))
        return self.a[:, None] * np.vstack([d, z]) - self.b[:, None] * np.vstack([z, d])

    def excess(self, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Signed excursions past the margins: positions (N+1, n), steps (N, n), accelerations (N+1, n); 0 inside."""
        with np.errstate(invalid="ignore"):  # inf limits
            pos = np.maximum(Q - (self.upper - MARGIN), 0.0) - np.maximum(self.lower + MARGIN - Q, 0.0)
            d = self.steps(Q)
            step = np.maximum(np.abs(d) - (1 - MARGIN) * self.vmax * self.h[:, None], 0.0) * np.sign(d)
            r = self.accel_residuals(Q)
            acc = np.maximum(np.abs(r) - (1 - ACCEL_MARGIN) * self.amax * self.hb[:, None] ** 2, 0.0) * np.sign(r)
        return np.nan_to_num(pos), np.nan_to_num(step), np.nan_to_num(acc)

    def value(self, Q: np.ndarray) -> float:
        """P(Q), cost unit: zero well inside the limits."""
        pos, step, acc = self.excess(Q)
        return 0.5 * self.weight * float(np.sum(pos**2) + np.sum(step**2) + np.sum(acc**2))

    def violation(self, Q: np.ndarray) -> float:
        """Largest excursion past a true limit, relative to the limit (positions: in rad or m); 0 inside."""
        with np.errstate(invalid="ignore", divide="ignore"):
            pos = np.maximum(self.lower - Q, Q - self.upper)
            vel = (np.abs(self.steps(Q)) / self.h[:, None] - self.vmax) / self.vmax
            acc = (np.abs(self.accel_residuals(Q)) / self.hb[:, None] ** 2 - self.amax) / self.amax
        worst = [np.nanmax(x) if x.size else 0.0 for x in (pos, vel, acc)]
        return float(max(0.0, *worst))

    def add_terms(self, Q: np.ndarray, g: np.ndarray, Hd: np.ndarray, B: np.ndarray, B2: np.ndarray) -> None:
        """Add the penalty's gradient and Gauss-Newton Hessian blocks (see the module docstring) in place."""
        w, idx = self.weight, np.arange(Q.shape[1])
        pos, step, acc = self.excess(Q)
        g += w * pos
        Hd[:, idx, idx] += w * (pos != 0)
        g[1:] += w * step
        g[:-1] -= w * step
        active = w * (step != 0)
        Hd[1:, idx, idx] += active
        Hd[:-1, idx, idx] += active
        B[:, idx, idx] -= active
        # r_k = a_k (q_{k+1} - q_k) - b_k (q_k - q_{k-1})
        cp, cm, cn = self.a[:, None], -(self.a + self.b)[:, None], self.b[:, None]  # on q_{k+1}, q_k, q_{k-1}
        act = w * (acc != 0)
        g += w * acc * cm
        g[1:] += (w * acc * cp)[:-1]
        g[:-1] += (w * acc * cn)[1:]
        Hd[:, idx, idx] += act * cm**2
        Hd[1:, idx, idx] += (act * cp**2)[:-1]
        Hd[:-1, idx, idx] += (act * cn**2)[1:]
        B[:, idx, idx] += (act * cp * cm)[:-1]  # (q_{k+1}, q_k) from r_k, k < N
        B[:, idx, idx] += (act * cm * cn)[1:]  # (q_k, q_{k-1}) from r_k, k >= 1: B index k-1
        B2[:, idx, idx] += (act * cp * cn)[1:-1]  # (q_{k+1}, q_{k-1}) from r_k, 1 <= k <= N-1: B2 index k-1


class ClearancePenalty:
    """Collisions of the whole-path problem, as the limits: an exterior quadratic penalty.

    At every sample q_1..q_N each pair of the model's collision model (:mod:`pmke.model.collision`) nearer
    than ``reach`` (m; default its margin) costs ``w/2 (reach - d)^2`` (m^2 times ``weight``); the gradient
    is coal's witness points' and the Gauss-Newton Hessian ``w grad d grad d^T`` sits on the diagonal blocks.

    ``bases``: on a free base whose poses are part of the problem's state, a function giving the base pose
    at every sample of Q; the distances are then taken there, and :meth:`add_terms_full` gives the terms over
    each sample's joints and base together. None: where the model itself puts the base (a fixed base).
    """

    def __init__(self, model, collision, reach: float | None = None,
                 bases: Callable[[np.ndarray], np.ndarray] | None = None) -> None:
        self.model, self.cm, self.bases = model, collision, bases
        self.reach = collision.margin if reach is None else reach
        self.weight = 0.0
        self._near: dict[str, list[NearCache]] = {}  # per point set, sample i's last distances (pmke.model.near)

    def _caches(self, Q: np.ndarray, points: str = "samples") -> list[NearCache] | None:
        """One cache a sample 1..N of the point set ``points`` (a window asks at its samples and at its
        spline's mid-spans) where the model's own configuration places the geometry, else None."""
        if self.bases is not None or self.model.free_base is not None:
            return None
        if len(self._near.get(points, ())) != len(Q) - 1:
            self._near[points] = [NearCache() for _ in Q[1:]]
        return self._near[points]

    def _configurations(self, Q: np.ndarray) -> list[np.ndarray]:
        if self.bases is None:
            return [self.model.geometry_configuration(q) for q in Q[1:]]
        return [self.model.geometry_configuration(q, b) for q, b in zip(Q[1:], self.bases(Q)[1:], strict=True)]

    def _distances(self, Q: np.ndarray, configurations: list[np.ndarray], partial: bool = True) -> np.ndarray:
        """Every pair's distance at every sample (N, pairs), m; with ``partial``, inf where a sample's cache shows
        a pair is surely no nearer than ``reach`` (only the others are asked, :meth:`NearCache.uncertain`)."""
        caches = self._caches(Q) if partial else None
        d = np.full((len(configurations), len(self.cm)), np.inf)
        for i, qpin in enumerate(configurations):
            rows = caches[i].uncertain(self.cm, qpin, self.reach) if caches else None
            if rows is None:
                d[i] = self.cm.distances(qpin)
                if caches:
                    caches[i].seen(qpin, d[i])
            elif rows.size:
                d[i, rows] = self.cm.distances_of(qpin, rows)
        return d

    def value(self, Q: np.ndarray) -> float:
        short = np.maximum(self.reach - self._distances(Q, self._configurations(Q)), 0.0)  # 0 where surely clear
        return 0.5 * self.weight * float(np.sum(short**2))

    def violation(self, Q: np.ndarray) -> float:
        """The deepest penetration at a sample, m (0 where nothing touches)."""
        if len(Q) < 2:
            return 0.0
        # a pair surely no nearer than reach >= 0 does not touch; below 0 every pair is asked
        return float(max(0.0, -np.min(self._distances(Q, self._configurations(Q), partial=self.reach >= 0))))

    def add_terms(self, Q: np.ndarray, g: np.ndarray, Hd: np.ndarray, points: str = "samples") -> float:
        """Add the penalty's gradient and Gauss-Newton diagonal blocks for samples 1..N in place; returns its
        value (:meth:`value`, from the same distances: one query a sample). ``points`` names the point set,
        for the caches."""
        total, caches = 0.0, self._caches(Q, points)
        for i, q in enumerate(Q[1:], start=1):
            d, A = near_gradients(self.model, q, self.reach, caches[i - 1] if caches else None)
            if d.size:
                g[i] -= self.weight * (self.reach - d) @ A
                Hd[i] += self.weight * A.T @ A
                total += float(np.sum((self.reach - d) ** 2))
        return 0.5 * self.weight * total

    def add_terms_full(self, Q: np.ndarray, g: np.ndarray, Hd: np.ndarray) -> None:
        """As :meth:`add_terms` over each sample's ``y = (dq, db)``, the joints first, then the base's tangent
        (``pin.integrate``'s local twist, the floating model's own velocity): g (N, n + nb), Hd (N, s, s)
        for samples 1..N, the bases from ``bases``."""
        nb = Hd.shape[1] - self.model.nv
        for i, qpin in enumerate(self._configurations(Q)):
            d = self.cm.distances(qpin)
            near = np.flatnonzero(d < self.reach)
            if near.size:
                A = self.cm.gradients(qpin, near)  # base columns first
                A = np.concatenate([A[:, nb:], A[:, :nb]], axis=1)
                g[i] -= self.weight * (self.reach - d[near]) @ A
                Hd[i] += self.weight * A.T @ A


EFFORT_MARGIN = 1e-2  # the effort penalty starts this fraction inside each joint's limit


class EffortExcess(TorqueCost):
    """``l = sum_j e_j^2``, ``e_j = sign(tau_j) max(|tau_j| / effort_j - (1 - EFFORT_MARGIN), 0)``: how far each
    torque goes past its margin, as a fraction of its joint's limit. A rate of the torques, so the sample
    terms of :mod:`pmke.costs.dynamic` give its integral's exact gradient and Gauss-Newton blocks."""

    name, unit, rate_unit = "effort_excess", "s", "1"

    def __init__(self, limit: np.ndarray) -> None:
        self.limit = np.where(np.isfinite(limit), limit, np.inf)

    def excess(self, tau: np.ndarray) -> np.ndarray:
        x = tau / self.limit  # 0 on a joint without a limit
        return np.sign(x) * np.maximum(np.abs(x) - (1 - EFFORT_MARGIN), 0.0)

    def torque_weight(self, model) -> np.ndarray:  # noqa: ANN001
        return np.where(np.isfinite(self.limit), 2.0 / self.limit**2, 0.0)

    def torque_rate(self, model, tau: np.ndarray, v: np.ndarray, exact: bool = True) -> np.ndarray:  # noqa: ANN001
        return np.sum(self.excess(tau) ** 2, axis=1)

    def torque_derivatives(self, model, tau: np.ndarray, v: np.ndarray) -> TorqueRateDerivatives:  # noqa: ANN001
        K, n = tau.shape
        e = self.excess(tau)
        tt = np.zeros((K, n, n))
        idx = np.arange(n)
        tt[:, idx, idx] = 2.0 * (e != 0) / self.limit**2
        zero = np.zeros((K, n, n))
        return TorqueRateDerivatives(np.sum(e**2, axis=1), 2.0 * e / self.limit, np.zeros((K, n)), tt, zero, zero)


class EffortPenalty:
    """The joints' effort limits of the whole-path problem, as the other limits: an exterior penalty
    ``w/2 sum_i hb_i sum_j e_ij^2`` on the torques of the motion's own accelerations
    (:func:`pmke.costs.dynamic.sample_motion`, the torques the verdict checks; on a free base the base
    unforced), ``e_ij`` the excess of :class:`EffortExcess` at sample i, ``hb_i`` its step (s).

    ``weight`` w in cost unit per s. None of it is computed past one RNEA pass while every torque is
    inside its margin, which is where a motion on an arm with spare torque stays.
    """

    def __init__(self, model, dts: np.ndarray) -> None:  # noqa: ANN001
        self.model, self.dts = model, np.asarray(dts, float)
        self.rate = EffortExcess(model.effort_limit)
        self.weight = 0.0
        self._last: tuple[bytes, tuple[np.ndarray, np.ndarray, np.ndarray]] | None = None

    def _torques(self, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:func:`~pmke.costs.dynamic.sample_torques` of Q; the last Q's kept, since a trial's value, the next
        iteration's terms and the polish's violation all read the same motion."""
        key = Q.tobytes()
        if self._last is None or self._last[0] != key:
            self._last = (key, sample_torques(self.model, Q, self.dts))
        return self._last[1]

    def value(self, Q: np.ndarray) -> float:
        """P(Q), cost unit: zero while every torque is inside its margin."""
        tau, V, hb = self._torques(Q)
        if not np.any(self.rate.excess(tau)):
            return 0.0
        return 0.5 * self.weight * float(np.sum(hb * self.rate.torque_rate(self.model, tau, V)))

    def violation(self, Q: np.ndarray) -> float:
        """The largest ``|tau_ij| / effort_j - 1`` over the samples (0 inside every limit)."""
        with np.errstate(invalid="ignore"):
            ratio = np.abs(self._torques(Q)[0]) / self.rate.limit
        return float(max(0.0, np.nanmax(ratio) - 1.0))

    def add_terms(self, Q: np.ndarray, g: np.ndarray, Hd: np.ndarray, B: np.ndarray, B2: np.ndarray) -> None:
        """Add the penalty's gradient and Gauss-Newton blocks (diagonal, B_k, B2_k as LimitPenalty's) in place."""
        if not np.any(self.rate.excess(self._torques(Q)[0])):
            return
        _, gp, Hp, Bp, B2p = sample_terms(self.rate, self.model, Q, self.dts)
        w = 0.5 * self.weight
        g += w * gp
        Hd += w * Hp
        B += w * Bp
        B2 += w * B2p
