"""Velocity dampers on an IK step: the collision-avoiding step of :mod:`pmke.planners.tracker`.

For every pair with signed distance ``d`` below ``margin + influence`` (m):

    grad d . dq >= -damper_speed dt (d - margin) / influence      (m)

With ``dq`` the step's joint displacement (rad or m), ``dt`` the IK step (s) and ``damper_speed``
(m/s) the fastest approach allowed at the influence distance. The QP's are solved by daqp (a
dual active-set solver for small dense problems).
"""

from __future__ import annotations

from typing import Any

import daqp
import numpy as np

from pmke.model.collision import near_gradients

Tracker = Any  # a pmke.planners.tracker.Tracker (its robot, collision, dt and threshold are read)

_EQ, _SOFT, _INF = 5, 8, 1e30  # daqp's senses of an equality row and a soft one; its infinity


def dampers(tracker: Tracker, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rows ``A`` (k, n) and bounds ``b`` (k,) of the dampers ``A dq >= b`` at ``q``, and the pairs' distances
    ``d`` (k,, m); none when nothing is near."""
    s = tracker.collision.settings
    d, A = near_gradients(tracker.robot, q, s.margin + s.influence)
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
    Wn = np.eye(n) if W is None else W / np.mean(np.diag(W))
    d0 = np.zeros(n) if dq0 is None else dq0
    if not damped:
        step = _qp(Wn, -Wn @ d0, J, e, A, b, lo, hi)
        if step is None:  # the box leaves no room to slow the approach that much: as near as it allows
            step = _qp(Wn, -Wn @ d0, J, e, A, b, lo, hi, soft=True)
            if step is not None and np.any(d + A @ step < tracker.collision.margin / 2):
                step = None  # ... unless that runs into the margin: then clearance comes first
        if step is not None:
            return step, False
    # no step tracks the task and keeps clear: clearance first, then the task, within the box
    lam2 = tracker.threshold**2
    step = _qp(J.T @ J + lam2 * Wn, -(J.T @ e + lam2 * Wn @ d0), None, None, A, b, lo, hi, soft=True)
    return (dq, False) if step is None else (step, True)


def _qp(H: np.ndarray, f: np.ndarray, J: np.ndarray | None, e: np.ndarray | None, A: np.ndarray, b: np.ndarray,
        lo: np.ndarray, hi: np.ndarray, soft: bool = False) -> np.ndarray | None:
    """``argmin 1/2 x'Hx + f'x`` under ``J x = e`` (when given), ``A x >= b`` and ``lo <= x <= hi``; None if none.

    ``soft``: ``A x >= b`` may be violated where the box leaves no room (daqp's soft constraints, their
    violation weighed far above the objective), so the step comes as near to meeting them as it can.
    """
    rows = [A] if J is None else [J, A]
    upper = [np.full(len(b), _INF)] if J is None else [e, np.full(len(b), _INF)]
    lower = [b] if J is None else [e, b]
    sense = np.zeros(len(lo) + sum(len(r) for r in rows), dtype=np.int32)
    if J is not None:
        sense[len(lo): len(lo) + len(e)] = _EQ
    if soft:
        sense[len(sense) - len(b):] = _SOFT
    x, _, flag, _ = daqp.solve(np.ascontiguousarray(H), np.ascontiguousarray(f), np.ascontiguousarray(np.vstack(rows)),
                               np.concatenate([hi, *upper]), np.concatenate([lo, *lower]), sense, rho_soft=1e-8)
    return np.array(x) if flag >= 1 and np.all(np.isfinite(x)) else None
