"""The interval check: a window's update interval played out before its prediction steers the arm.

Under a cost of the torques a window can steer the null space so fast that, within the acceleration
limits, the task can no longer be followed a few tenths of a second later: on random Panda paths one
motion in twenty missed the path by up to 18 mm (docs/pmke.md). The IK steps of the interval depend only
on the arm's state at the update tick, the path and the prediction, all known when the window is solved,
so they can be played out first, on a copy of the IK step: where they miss the path, the window's
prediction gives way to the previous one (or to none, the cost's metric step alone) where that one keeps
it. It plays no further than the window's end, so PMKE stays online. Where the window keeps the path the
run's own steps are the played ones, taken from the tracker's ``memo`` rather than solved twice.
"""

from __future__ import annotations

import copy
from collections.abc import Callable

import numpy as np
import pinocchio as pin

from pmke.model.interface import ArmModel
from pmke.model.near import NearCache
from pmke.paths.curves import TimedPath
from pmke.planners.base import TrackingLoop
from pmke.planners.tracker import Tracker

MISSED = 1e-6  # m: a step this far off the path misses it (the verdict's tracking tolerance)
MISSED_TURN = 1e-6  # rad: an orientation this far off misses it too, on a pose task (the verdict's)


def played_error(tracker: Tracker, robot: ArmModel, path: TimedPath, q: np.ndarray, qd_recent: np.ndarray,
                 i: int, steps: int, n_steps: int, dt: float, steering: Callable[[int, np.ndarray], np.ndarray]
                 | None) -> tuple[float, float]:
    """The largest position error (m) and orientation error (rad; 0 but on a pose task) of IK steps
    i .. i + steps - 1 played out from ``q`` at step i, the previous velocities ``qd_recent`` (k, n) and
    ``robot`` (the model at step i: on a free base anchored at ``q``, with the run's held centre of mass), the
    secondary step's target ``steering(k, q_k)`` (rad or m; None: no secondary step), in a run of ``n_steps``.

    The steps are the tracking loop's own (:class:`~pmke.planners.base.TrackingLoop` resumed at i), on a copy
    of ``tracker`` with its own caches, so the run that follows is not touched; the copy records its steps in
    the tracker's ``memo`` (where there is one), which the run then reads.
    """
    steps = min(steps, n_steps - i)
    if steps <= 0:
        return 0.0, 0.0
    sim = copy.copy(tracker)
    sim.near, sim._factor, sim.records = NearCache(), (None, None), True
    secondary = None if steering is None else (lambda k, qk, _h, model: model.difference(qk, steering(k, qk)))
    loop = TrackingLoop(robot, q, dt, sim, n_steps, secondary)
    floating = robot.free_base is not None
    loop.resume(i, q, qd_recent, robot if floating else None)
    if floating:  # the run's own model at step i: a loop started at q_i would hold another centre of mass
        loop.model, loop.tracker = robot, sim.on(robot)
    x_ref = path.sample((i + 1 + np.arange(steps)) * dt)[0]
    for x_next in x_ref:
        loop.step(x_next)
    placement, _ = loop.model.kinematics(loop.q[i + steps])
    x = np.vstack((loop.x[i + 1:i + steps], loop.model.task_vector(placement)))
    d = x_ref - x
    if robot.task != "pose":
        return float(np.max(np.linalg.norm(d, axis=1))), 0.0
    turn = max(np.linalg.norm(pin.log3(pin.exp3(r).T @ pin.exp3(a))) for r, a in zip(x_ref[:, 3:], x[:, 3:],
                                                                                      strict=True))
    return float(np.max(np.linalg.norm(d[:, :3], axis=1))), float(turn)


def misses(errors: tuple[float, float]) -> bool:
    """Whether :func:`played_error`'s errors miss the path (either tolerance)."""
    return errors[0] > MISSED or errors[1] > MISSED_TURN
