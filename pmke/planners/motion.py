"""A planned joint motion: what every planner returns.

One row per IK sample ``t_i = i dt``, i = 0..N, N = T / dt. ``q[0]`` is
``q_init``; ``qd[i] = (q[i+1] - q[i]) / dt`` is the velocity held over step i,
and ``qd[N] = 0`` (every path ends at rest).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Motion:
    """Joint trajectory and what the planner noticed while making it.

    Attributes:
        t: sample times, s, shape (N+1,).
        q: joint positions, rad or m, (N+1, n).
        qd: joint velocities, rad/s or m/s, (N+1, n).
        x: achieved task vector, (N+1, m); ``x_ref`` the reference.
        sigma_min: smallest singular value of the task Jacobian at each sample.
        singular: whether sigma_min fell below the planner's threshold.
        singular_time: first time it did, s, or None.
        diagnostics: what the planner reports of its own work (updates, failed
            windows, starts, ...); ``result.json`` nests it under ``diagnostics``.
        trouble: what the planner itself found wrong, as (status, reason) pairs
            (``optimiser_failed``, ``time_limit``); :mod:`pmke.evaluate.validate` adds the rest.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    x: np.ndarray
    x_ref: np.ndarray
    sigma_min: np.ndarray
    singular: bool = False
    singular_time: float | None = None
    diagnostics: dict = field(default_factory=dict)
    trouble: list[tuple[str, str]] = field(default_factory=list)
    base: np.ndarray | None = None  # a free base's pose at every sample (Pinocchio's root configuration)
    base_velocity: np.ndarray | None = None  # its twist in its own frame, (N+1, nb): G(q_i) qd_i

    @property
    def dt(self) -> float:
        return float(self.t[1] - self.t[0])
