"""Effort limits on an IK step: the torques the step will cost kept within the motors' rating.

The step ``dq`` from ``q_i`` fixes the torques at sample i as the verdict reads them
(:func:`pmke.costs.dynamic.sample_motion`): the speed ``v = dq / dt`` held over the step and the
acceleration ``a = (dq - dq_prev) / dt^2``, so

    tau_i(dq) = RNEA(q_i, dq / dt, (dq - dq_prev) / dt^2)        (N m, or N for a sliding joint)

(on a free base the torques with the base unforced: the model's ``torques``). Where the step the
tracker chose keeps ``|tau_i| <= effort`` it is kept as it is (one RNEA pass). Otherwise the step
is the QP of the tracker's collision step, ``min (dq - dq0)' W (dq - dq0)`` under ``J dq = e``, the
box and any dampers, with the torques linearised at that step,

    tau(dq) + D (x - dq),   D = (dtau/da) / dt^2 + (dtau/dv) / dt,

held within ``EFFORT_TARGET`` of the limit (the linearisation's slack). Where the box leaves no
room for that (the path itself needs more torque than the motors give), the effort rows are met
as nearly as the box allows, the task exact, and the verdict reports ``limits_violated``. (Keeping
the tracker's own step there instead was worse: on sim 1 at 0.7 mN m the switches between the two
steps gave 30 times the limit, against 1.8 this way and 3.1 for a step that ignores the limit.)
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pmke.planners.dampers import dampers
from pmke.planners.qp import Rows, at_least, equal, solve_qp, step_metric

Tracker = Any  # a pmke.planners.tracker.Tracker (its robot, dt, collision and effort are read)

EFFORT_TARGET = 0.995  # the QP's torques stay within this share of the limit: the linearisation's slack


def step_torques(tracker: Tracker, q: np.ndarray, dq: np.ndarray, dq_prev: np.ndarray) -> np.ndarray:
    """``tau_i`` of the module docstring for the step ``dq`` (N m or N)."""
    dt = tracker.dt
    return tracker.robot.torques(q, dq / dt, (dq - dq_prev) / dt**2)


def keep_effort(tracker: Tracker, q: np.ndarray, J: np.ndarray, e: np.ndarray, dq0: np.ndarray | None,
                lo: np.ndarray, hi: np.ndarray, W: np.ndarray | None, dq: np.ndarray, dq_prev: np.ndarray
                ) -> np.ndarray:
    """``dq`` when its torques are within the effort limits; else the QP step of the module docstring."""
    limit = tracker.effort
    tau = step_torques(tracker, q, dq, dq_prev)
    if (np.abs(tau) <= limit).all():
        return dq
    dt, rows = tracker.dt, np.isfinite(limit)
    _, _, Tv, Ta = tracker.robot.torque_derivatives(q, dq / dt, (dq - dq_prev) / dt**2)
    D = (Ta / dt**2 + Tv / dt)[rows]
    room = EFFORT_TARGET * limit[rows]
    upper, lower = room - tau[rows] + D @ dq, -room - tau[rows] + D @ dq
    n = len(dq)
    Wn, d0 = step_metric(W, dq0, n)
    f = -Wn @ d0
    A, b = (dampers(tracker, q)[:2] if tracker.collision is not None else (np.zeros((0, n)), np.zeros(0)))
    for kind in ("inequality", "soft"):  # soft: as near to the limits as the rest allows
        step = solve_qp(Wn, f, lo, hi, equal(J, e), at_least(A, b), Rows(D, lower, upper, kind))
        if step is not None:
            return step
    return dq
