"""The prediction spline of PMKE (paper Table 1, step 6).

A piecewise polynomial through the h + 1 predicted configurations at the
sample times t0, t0 + dT, ..., t0 + h dT, with

- velocity and acceleration at t0 equal to the arm's (``v0``, ``a0``),
- zero velocity and acceleration at t0 + h dT,
- velocity and acceleration continuous at the inner knots.

Pieces are quartic (4th order, as in the paper). For h = 2, the paper's case,
these 4h + 2 conditions fix the 5h coefficients exactly. For h > 2 the h - 2
free coefficients are chosen to minimise the integral of the squared
acceleration; for h = 1 a single quartic cannot meet six conditions, so the
one piece is quintic. Units follow the inputs (s; rad, rad/s, rad/s^2).
"""

from __future__ import annotations

from math import factorial

import numpy as np
from scipy.interpolate import PPoly


def _row(p: int, tau: float, d: int) -> np.ndarray:
    """Coefficients (ascending powers) mapping c to the d-th derivative at tau."""
    r = np.zeros(p + 1)
    for i in range(d, p + 1):
        r[i] = factorial(i) / factorial(i - d) * tau ** (i - d)
    return r


def _accel_gram(p: int, span: float) -> np.ndarray:
    """Q with c^T Q c = integral over the piece of (d2 q / dt2)^2."""
    Q = np.zeros((p + 1, p + 1))
    for i in range(2, p + 1):
        for j in range(2, p + 1):
            e = i + j - 3
            Q[i, j] = i * (i - 1) * j * (j - 1) * span**e / e
    return Q


def fit_prediction_spline(times: np.ndarray, knots: np.ndarray, v0: np.ndarray, a0: np.ndarray) -> PPoly:
    """The spline of step 6 through ``knots`` (h+1, n) at ``times`` (h+1,).

    Returns a :class:`scipy.interpolate.PPoly` giving q(t) as an (n,) vector.
    """
    times = np.asarray(times, float)
    knots = np.atleast_2d(np.asarray(knots, float))
    h, n = len(times) - 1, knots.shape[1]
    p = 4 if h >= 2 else 5
    spans = np.diff(times)
    w = p + 1
    rows, rhs = [], []

    def add(entries: list[tuple[int, np.ndarray]], value: np.ndarray) -> None:
        r = np.zeros(w * h)
        for piece, coeffs in entries:
            r[piece * w : (piece + 1) * w] += coeffs
        rows.append(r)
        rhs.append(value)

    zero = np.zeros(n)
    for k in range(h):
        add([(k, _row(p, 0.0, 0))], knots[k])
        add([(k, _row(p, spans[k], 0))], knots[k + 1])
    add([(0, _row(p, 0.0, 1))], np.asarray(v0, float))
    add([(0, _row(p, 0.0, 2))], np.asarray(a0, float))
    add([(h - 1, _row(p, spans[-1], 1))], zero)
    add([(h - 1, _row(p, spans[-1], 2))], zero)
    for k in range(1, h):
        for d in (1, 2):
            add([(k - 1, _row(p, spans[k - 1], d)), (k, -_row(p, 0.0, d))], zero)
    A, B = np.array(rows), np.array(rhs)
    if A.shape[0] == A.shape[1]:
        coef = np.linalg.solve(A, B)
    else:
        Q = np.zeros((w * h, w * h))
        for k in range(h):
            Q[k * w : (k + 1) * w, k * w : (k + 1) * w] = _accel_gram(p, spans[k])
        m = A.shape[0]
        kkt = np.block([[Q, A.T], [A, np.zeros((m, m))]])
        coef = np.linalg.solve(kkt, np.vstack([np.zeros((w * h, n)), B]))[: w * h]
    c = coef.reshape(h, w, n)[:, ::-1, :].transpose(1, 0, 2)  # PPoly: highest power first
    return PPoly(c, times, extrapolate=True)
