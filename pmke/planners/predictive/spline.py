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

from functools import lru_cache
from math import factorial

import numpy as np
from scipy.interpolate import PPoly


def spline_row(p: int, tau: float, d: int) -> np.ndarray:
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


@lru_cache(maxsize=64)
def spline_system(spans: tuple[float, ...]) -> tuple[int, np.ndarray, list[tuple[str, int]]]:
    """Degree, and the matrix mapping the condition values to the coefficients.

    The conditions depend only on the spans, so PMKE's windows (all spans dT)
    share one factorised system. Rows are tagged with what their value is.
    """
    h = len(spans)
    p = 4 if h >= 2 else 5
    w = p + 1
    rows, tags = [], []

    def add(entries: list[tuple[int, np.ndarray]], tag: tuple[str, int]) -> None:
        r = np.zeros(w * h)
        for piece, coeffs in entries:
            r[piece * w : (piece + 1) * w] += coeffs
        rows.append(r)
        tags.append(tag)

    for k in range(h):
        add([(k, spline_row(p, 0.0, 0))], ("knot", k))
        add([(k, spline_row(p, spans[k], 0))], ("knot", k + 1))
    add([(0, spline_row(p, 0.0, 1))], ("v0", 0))
    add([(0, spline_row(p, 0.0, 2))], ("a0", 0))
    add([(h - 1, spline_row(p, spans[-1], 1))], ("zero", 0))
    add([(h - 1, spline_row(p, spans[-1], 2))], ("zero", 0))
    for k in range(1, h):
        for d in (1, 2):
            add([(k - 1, spline_row(p, spans[k - 1], d)), (k, -spline_row(p, 0.0, d))], ("zero", 0))
    A = np.array(rows)
    if A.shape[0] == A.shape[1]:
        return p, np.linalg.inv(A), tags
    Q = np.zeros((w * h, w * h))
    for k in range(h):
        Q[k * w : (k + 1) * w, k * w : (k + 1) * w] = _accel_gram(p, spans[k])
    m = A.shape[0]
    kkt = np.block([[Q, A.T], [A, np.zeros((m, m))]])
    return p, np.linalg.inv(kkt)[: w * h, w * h :], tags


def fit_prediction_spline(times: np.ndarray, knots: np.ndarray, v0: np.ndarray, a0: np.ndarray) -> PPoly:
    """The spline of step 6 through ``knots`` (h+1, n) at ``times`` (h+1,).

    Returns a :class:`scipy.interpolate.PPoly` giving q(t) as an (n,) vector.
    """
    times = np.asarray(times, float)
    knots = np.atleast_2d(np.asarray(knots, float))
    h, n = len(times) - 1, knots.shape[1]
    p, solve, tags = spline_system(tuple(np.round(np.diff(times), 12)))
    values = {"v0": np.asarray(v0, float), "a0": np.asarray(a0, float), "zero": np.zeros(n)}
    B = np.array([knots[i] if tag == "knot" else values[tag] for tag, i in tags])
    coef = solve @ B
    c = coef.reshape(h, p + 1, n)[:, ::-1, :].transpose(1, 0, 2)  # PPoly: highest power first
    return PPoly(c, times, extrapolate=True)


def midspan_weights(times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The spline's value at the middle of each span as a linear map of what it is fitted to.

    The spline of :func:`fit_prediction_spline` is linear in its knots, ``v0`` and ``a0``, joint by joint with
    the same weights, so at the middle of span k it is ``Wk[k] @ knots + wv[k] v0 + wa[k] a0``. Returns
    ``Wk`` (h, h+1), ``wv`` (h,) and ``wa`` (h,) (``wv`` in s, ``wa`` in s^2).
    """
    spans = np.diff(np.asarray(times, float))
    h = len(spans)
    p, solve, tags = spline_system(tuple(np.round(spans, 12)))
    w = p + 1
    Wk, wv, wa = np.zeros((h, h + 1)), np.zeros(h), np.zeros(h)
    for k, span in enumerate(spans):
        row = np.zeros(w * h)
        row[k * w : (k + 1) * w] = spline_row(p, span / 2, 0)
        weights = row @ solve  # over the condition rows
        for (tag, i), c in zip(tags, weights, strict=True):
            if tag == "knot":
                Wk[k, i] += c
            elif tag == "v0":
                wv[k] += c
            elif tag == "a0":
                wa[k] += c
    return Wk, wv, wa
