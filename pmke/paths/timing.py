"""The paper's timing law, eq. (5): curvilinear abscissa s(t) along a path.

The paper labels eq. (5) as ds/dt, but the formula is s(t) itself
(SCENARIOS.md): s(0) = 0, s(T/2) = L/2, s(T) = L, with zero speed and zero
acceleration at both ends. With beta = 2 pi / T and f(t) for t <= T/2,

    f(t) = (4 L / T^2) (t^2 / 2 + (cos(2 beta t) - 1) / (2 beta)^2)

and s(t) = L - f(T - t) on the second half. Units: t, T in s; s, L in m.
"""

from __future__ import annotations

import numpy as np


def abscissa(t: np.ndarray | float, length: float, duration: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """s(t), ds/dt, d2s/dt2 of eq. (5), in m, m/s, m/s^2; t is clipped to [0, T]."""
    t = np.clip(np.asarray(t, dtype=float), 0.0, duration)
    k = 4.0 * length / duration**2
    w = 4.0 * np.pi / duration  # 2 beta
    first = t <= duration / 2
    u = np.where(first, t, duration - t)
    f = k * (u**2 / 2 + (np.cos(w * u) - 1.0) / w**2)
    fd = k * (u - np.sin(w * u) / w)
    fdd = k * (1.0 - np.cos(w * u))
    s = np.where(first, f, length - f)
    sd = fd  # symmetric: d/dt [L - f(T - t)] = f'(T - t)
    sdd = np.where(first, fdd, -fdd)
    return s, sd, sdd
