"""Velocity dampers on an IK step: the collision-avoiding step of :mod:`pmke.planners.tracker`.

For every pair with signed distance ``d`` below ``margin + influence`` (m):

    grad d . dq >= -damper_speed dt (d - margin) / influence      (m)

With ``dq`` the step's joint displacement (rad or m), ``dt`` the IK step (s) and ``damper_speed``
(m/s) the fastest approach allowed at the influence distance. The QP's are :func:`pmke.planners.qp.solve_qp`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pmke.model.near import near_gradients
from pmke.planners.qp import at_least, equal, solve_qp, step_metric

Tracker = Any  # a pmke.planners.tracker.Tracker (its robot, collision, dt and threshold are read)

def dampers(tracker: Tracker, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rows ``A`` (k, n) and bounds ``b`` (k,) of the dampers ``A dq >= b`` at ``q``, and the pairs' distances
    ``d`` (k,, m); none when nothing is near."""
    s = tracker.collision.settings
    d, A = near_gradients(tracker.robot, q, s.margin + s.influence, tracker.near)
    if not len(d):  # the usual case: nothing near, no rows (and no arithmetic on empty vectors)
        return A, d, d
    return A, -s.damper_speed * tracker.dt * (d - s.margin) / s.influence, d


def avoid(tracker: Tracker, q: np.ndarray, J: np.ndarray, e: np.ndarray, dq0: np.ndarray | None,
          lo: np.ndarray, hi: np.ndarray, W: np.ndarray | None, dq: np.ndarray, damped: bool
          ) -> tuple[np.ndarray, bool]:
    """The step ``dq`` when it meets every damper; else the damped QP step (the module docstring of the tracker).

    Also says whether the task was given up for clearance (then no correction may restore it)."""
    A, b, d = dampers(tracker, q)
    if not len(b) or np.all(A @ dq >= b - 1e-12):
        return dq, False
    n = len(dq)
    Wn, d0 = step_metric(W, dq0, n)
    if not damped:
        step = solve_qp(Wn, -Wn @ d0, lo, hi, equal(J, e), at_least(A, b))
        if step is None:  # the box leaves no room to slow the approach that much: as near as it allows
            step = solve_qp(Wn, -Wn @ d0, lo, hi, equal(J, e), at_least(A, b, soft=True))
            if step is not None and np.any(d + A @ step < tracker.collision.margin / 2):
                step = None  # ... unless that runs into the margin: then clearance comes first
        if step is not None:
            return step, False
    # no step tracks the task and keeps clear: clearance first, then the task, within the box
    lam2 = tracker.threshold**2
    step = solve_qp(J.T @ J + lam2 * Wn, -(J.T @ e + lam2 * Wn @ d0), lo, hi, at_least(A, b, soft=True))
    return (dq, False) if step is None else (step, True)
