"""A cost of the torques over a PMKE window, on the prediction spline the tracker follows.

The window's samples are dT apart (1 s by default): second differences over them
see the accelerations, so the torques, far too coarsely, and the steering toward
the samples adds accelerations they never see (docs/costs.md). Here the torques
are those of the spline of :mod:`pmke.planners.predictive.spline` itself: at ``nodes`` Gauss-Legendre
points in each span,

    tau(t) = RNEA(q(t), qd(t), qdd(t)),   cost = sum_s w_s l(tau(t_s), qd(t_s)),

with the spline's position, speed and acceleration at every point affine in the
knots (the spline's conditions are linear; ``v0`` and ``a0`` fixed), so the
gradient is exact and the Gauss-Newton Hessian (torques' second derivatives left
out, as in :func:`pmke.costs.dynamic.sample_terms`) is dense over the window:
h n unknowns, a few dozen. Units: the cost's (N^2 m^2 s for ``torque``).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from pmke.costs import TorqueCost
from pmke.model.interface import ArmModel
from pmke.planners.predictive.spline import spline_row, spline_system

NODES = 4  # Gauss-Legendre points per span: a quartic's torques to high order


@lru_cache(maxsize=64)
def spline_maps(spans: tuple[float, ...], nodes: int = NODES, last: bool = True):
    """Weights w (S,) and maps (3, S, h+1), (3, S), (3, S) of the points' (q, qd, qdd) from the
    knots, ``v0`` and ``a0``: ``X_d = W[d] @ knots + cv[d] v0 + ca[d] a0``.

    ``last`` False leaves the last span out (the spline brakes there to rest; the motion goes on).
    """
    p, solve, tags = spline_system(spans)
    h, w = len(spans), p + 1
    x, wx = np.polynomial.legendre.leggauss(nodes)
    rows, weights = [], []
    for k, span in enumerate(spans[: h if last or h == 1 else h - 1]):
        for xi, wi in zip(x, wx, strict=True):
            tau = 0.5 * span * (xi + 1.0)
            r = np.zeros((3, w * h))
            for d in range(3):
                r[d, k * w:(k + 1) * w] = spline_row(p, tau, d)
            rows.append(r @ solve)
            weights.append(0.5 * span * wi)
    R = np.array(rows).transpose(1, 0, 2)  # (3, S, conditions)
    W = np.zeros((3, R.shape[1], h + 1))
    cv, ca = np.zeros(R.shape[:2]), np.zeros(R.shape[:2])
    for c, (tag, i) in enumerate(tags):
        if tag == "knot":
            W[:, :, i] += R[:, :, c]
        elif tag == "v0":
            cv += R[:, :, c]
        elif tag == "a0":
            ca += R[:, :, c]
    return np.array(weights), W, cv, ca


def spline_terms(cost: TorqueCost, model: ArmModel, Q: np.ndarray, spans: np.ndarray, v0: np.ndarray,
                 a0: np.ndarray, hessian: bool = True, last: bool = True):
    """Value, gradient (h+1, n) and, if ``hessian``, the Gauss-Newton Hessian ((h+1) n, (h+1) n)
    of the cost over the spline through the knots Q (h+1, n) on ``spans`` (s)."""
    w, W, cv, ca = spline_maps(tuple(np.round(np.asarray(spans, float), 12)), NODES, last)
    X = [W[d] @ Q + np.outer(cv[d], v0) + np.outer(ca[d], a0) for d in range(3)]
    parts = [model.torque_derivatives(q, v, a) for q, v, a in zip(*X, strict=True)]
    tau, Tq, Tv, Ta = (np.array([p[k] for p in parts]) for k in range(4))
    r = cost.torque_derivatives(model, tau, X[1])
    S, n = len(w), Q.shape[1]
    # dtau_s / dQ_j = Tq_s W0[s, j] + Tv_s W1[s, j] + Ta_s W2[s, j]; columns (j, i): (S, n, (h+1) n)
    Jf = sum(T[:, :, None, :] * W[d][:, None, :, None] for d, T in enumerate((Tq, Tv, Ta))).reshape(S, n, -1)
    # dqd_s / dQ_j = W1[s, j] I
    Dv = (W[1][:, None, :, None] * np.eye(n)[None, :, None, :]).reshape(S, n, -1)
    g = (np.einsum("s,sta,st->a", w, Jf, r.t) + np.einsum("s,sva,sv->a", w, Dv, r.v)).reshape(-1, n)
    value = float(w @ r.value)
    if not hessian:
        return value, g, None
    wJ, wD = w[:, None, None] * Jf, w[:, None, None] * Dv
    H = (np.sum(wJ.transpose(0, 2, 1) @ (r.tt @ Jf + r.tv @ Dv), axis=0)
         + np.sum(wD.transpose(0, 2, 1) @ (r.vv @ Dv), axis=0))
    H += np.sum(wD.transpose(0, 2, 1) @ (r.tv.transpose(0, 2, 1) @ Jf), axis=0)
    return value, g, 0.5 * (H + H.T)
