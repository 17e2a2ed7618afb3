"""What every planner shares: the interface and the tracking loop of eq. (2).

A planner is a small object, configured once by its typed settings, with one
method, ``plan(model, path, q_init) -> Motion``, the motion sampled every ``dt``
seconds. Progress goes to an optional callback; a planner prints nothing.

:func:`run_tracking` integrates eq. (2) over a whole path with the IK step of
:class:`~pmke.planners.tracker.Tracker`, for LSV (no secondary task) and PMKE
(the prediction spline as secondary task); the motion records the first time
the Jacobian was near-singular.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import ClassVar

import numpy as np

from pmke.costs import VelocityMetricCost
from pmke.exceptions import PlannerError
from pmke.model.interface import ArmModel, redundancy
from pmke.paths.curves import TimedPath
from pmke.planners import clock
from pmke.planners.motion import Motion
from pmke.planners.settings import TrackerSettings
from pmke.planners.tracker import StepResult, Tracker

__all__ = ["DeadlineReached", "Planner", "Progress", "StepResult", "Tracker", "TrackingLoop", "run_tracking"]

Progress = Callable[[str], None]
_CHECK_EVERY = 32  # IK steps between two looks at the clock


class DeadlineReached(PlannerError):
    """A planner was stopped by its caller's deadline before the end of the path (GLOBAL's starts)."""


class Planner:
    """A planner: ``Planner(settings, progress=None).plan(model, path, q_init) -> Motion``.

    Subclasses set ``name``, ``Settings`` (their settings class) and, when they
    optimise over the null space, ``needs_redundancy``. The default :meth:`_plan` is the tracking
    loop of eq. (2) with the planner's IK step (:meth:`tracker`): LSV and WPINV differ only in that
    step; PMKE and GLOBAL override :meth:`_plan`.
    """

    name: ClassVar[str]
    Settings: ClassVar[type[TrackerSettings]]
    needs_redundancy: ClassVar[bool] = False

    def __init__(self, settings: TrackerSettings | None = None, progress: Progress | None = None) -> None:
        settings = self.Settings() if settings is None else settings
        if type(settings) is not self.Settings:
            raise TypeError(f"planner {self.name} takes {self.Settings.__name__}, not {type(settings).__name__}")
        self.settings, self.progress = settings, progress
        self.deadline: float | None = None  # clock.now() value past which plan() stops (DeadlineReached)

    @classmethod
    def supports(cls, model: ArmModel) -> str | None:
        """Why this planner cannot run on ``model`` and its task, or None."""
        if cls.needs_redundancy and redundancy(model) <= 0:
            return (f"planner {cls.name}: {model.name} has no redundancy for a {model.task} task "
                    f"({model.nv} joints, {model.m} task rows); use planner lsv")
        return None

    def plan(self, model: ArmModel, path: TimedPath, q_init: np.ndarray) -> Motion:
        """The motion along ``path`` from ``q_init``; PlannerError when the planner cannot run here."""
        reason = self.supports(model)
        if reason:
            raise PlannerError(reason)
        return self._plan(model, path, np.asarray(q_init, float))

    def _plan(self, model: ArmModel, path: TimedPath, q_init: np.ndarray) -> Motion:
        return run_tracking(model, path, q_init, self.settings.dt, self.tracker(model), deadline=self.deadline)

    def tracker(self, model: ArmModel, metric_cost: VelocityMetricCost | None = None,
                steering_brake: float | None = None) -> Tracker:
        """The IK step with this planner's settings; with ``metric_cost``, steps in its metric W(q);
        ``steering_brake`` as :class:`Tracker`'s."""
        s = self.settings
        metric = (lambda q: metric_cost.metric(model, q)) if metric_cost is not None else None
        return Tracker(model, s.singular_threshold, s.corrections, dt=s.dt, metric=metric,
                       steering_brake=steering_brake)


class TrackingLoop:
    """Eq. (2) one IK step at a time: what :func:`run_tracking` loops over, and what a streaming controller
    (:mod:`pmke.online`) calls once a tick. The loop owns the motion so far and, on a free base, the anchor.

    ``n_steps`` IK steps of ``dt`` s from ``q_init`` (the arm at rest at both ends); ``secondary`` as for
    :func:`run_tracking`.
    """

    def __init__(self, model: ArmModel, q_init: np.ndarray, dt: float, tracker: Tracker, n_steps: int,
                 secondary: Callable[[int, np.ndarray, np.ndarray, ArmModel], np.ndarray | None] | None = None
                 ) -> None:
        self.dt, self.n_steps, self.secondary, self.i = dt, n_steps, secondary, 0
        self.q = np.empty((n_steps + 1, model.nv))
        self.qd = np.zeros_like(self.q)
        self.sigma = np.empty(n_steps + 1)
        self.x = np.empty((n_steps + 1, model.m))
        self.q[0] = q_init
        self.floating = model.free_base is not None
        self.base = None
        if self.floating:  # a free base: integrated along the motion, step by step, from where the plan starts
            model = model.free_base.at_start(q_init)
            tracker = tracker.on(model)
            self.base = np.empty((n_steps + 1, model.nqb))
            self.base[0] = model.base_at(q_init)
        self.model, self.tracker = model, tracker
        self.singular_time: float | None = None

    def resume(self, j: int, q_j: np.ndarray, qd_recent: np.ndarray, anchored: ArmModel | None = None) -> None:
        """Go on from step j of a motion made elsewhere: its ``q_j`` and its last velocities ``qd_recent``
        (k, n), qd_{j-k} .. qd_{j-1}: what the steps and PMKE's window read (the other records before j
        stay as they were). On a free base ``anchored`` is that motion's model at q_j, whose anchor this
        loop's own model takes."""
        self.q[j], self.i = q_j, j
        if len(qd_recent):
            self.qd[j - len(qd_recent):j] = qd_recent
        if self.floating:
            self.model = self.model.moved(anchored.q_anchor, anchored.b_anchor)
            self.tracker = self.tracker.on(self.model)

    def step(self, x_next: np.ndarray) -> StepResult:
        """IK step i (the next one) toward ``x_next``, the task vector at t_{i+1}."""
        i, q, qd, model, dt = self.i, self.q, self.qd, self.model, self.dt
        dq0 = self.secondary(i, q[i], qd[:i], model) if self.secondary else None
        # from rest, to rest: the previous step (none before the first) and the steps left
        r = self.tracker.step(q[i], x_next, dq0, qd[i - 1] * dt if i else np.zeros(model.nv), self.n_steps - i)
        q[i + 1], self.x[i], self.sigma[i] = r.q, r.x, r.sigma_min
        qd[i] = model.difference(q[i], r.q) / dt
        if self.floating:  # the next step's model: the anchor moved to q_{i+1}, the base integrated there
            self.model = model.advanced(r.q)
            self.tracker = self.tracker.on(self.model)
            self.base[i + 1] = self.model.b_anchor
        if r.damped and self.singular_time is None:
            self.singular_time = float(i * dt)
        self.i += 1
        return r

    def motion(self, t: np.ndarray, x_ref: np.ndarray) -> Motion:
        """The motion, after the last step: samples ``t`` (N+1,) and the reference ``x_ref`` (N+1, m)."""
        q, qd, model = self.q, self.qd, self.model
        placement, J_end = model.kinematics(q[-1])
        self.sigma[-1] = np.linalg.svd(J_end, compute_uv=False)[-1]
        self.x[-1] = model.task_vector(placement)
        motion = Motion(t, q, qd, self.x, x_ref, self.sigma, self.singular_time is not None, self.singular_time)
        if self.floating:
            motion.base = self.base
            motion.base_velocity = np.array([model.base_velocity_map(qi) @ v for qi, v in zip(q, qd, strict=True)])
        return motion


def run_tracking(
    model: ArmModel,
    path: TimedPath,
    q_init: np.ndarray,
    dt: float,
    tracker: Tracker,
    secondary: Callable[[int, np.ndarray, np.ndarray, ArmModel], np.ndarray | None] | None = None,
    deadline: float | None = None,
) -> Motion:
    """Integrate eq. (2) over the whole path (:class:`TrackingLoop`, every step).

    ``secondary(i, q_i, qd_history, model_i)`` returns ``dq0`` for step i (or None);
    ``qd_history`` holds the velocities of the steps done so far, ``model_i`` is the model at step i (on a
    free base anchored at ``q_i``: the loop owns the anchor, and advances it after every step). Past ``deadline``
    (a :func:`pmke.planners.clock.now` value) it raises :class:`DeadlineReached`.
    """
    n_steps = path.steps(dt)
    t = np.arange(n_steps + 1) * dt
    x_ref = path.sample(t)[0]
    loop = TrackingLoop(model, q_init, dt, tracker, n_steps, secondary)
    for i in range(n_steps):
        if deadline is not None and i % _CHECK_EVERY == 0 and clock.now() > deadline:
            raise DeadlineReached(f"stopped by the deadline at t = {t[i]:g} s of {t[-1]:g} s")
        loop.step(x_ref[i + 1])
    return loop.motion(t, x_ref)
