"""The IK step of eq. (2), shared by every planner, with joint limits.

One step from q_i to q_{i+1}:

    dq = J^+ (x_ref(t_{i+1}) - x(q_i)) + (I - J^+ J) dq0

The first term is the feed-forward motion plus feedback on the task error with
gain 1/dt (dead-beat: the linearised error vanishes at the next sample);
``dq0 = qd0 dt`` is the secondary task (zero for LSV). ``corrections``
Gauss-Newton steps ``q += J^+ e`` then remove the second-order remainder, so
tracking is exact to ~1e-10 m.

Singularities: where the smallest singular value of J falls below
``singular_threshold`` the step uses damped least squares, damping equal to the
threshold, and the step reports it.

Joint limits (clamped pseudoinverse, in the spirit of saturation in the null
space): each step's dq must keep q inside [lower, upper] (rad or m), |dq|
below velocity_limit dt, and dq within acceleration_limit dt^2 of the previous
step (the arm starts from rest), and it must leave room to brake: with c =
acceleration_limit dt^2 and d the distance to a position limit, a step toward
it is at most c (sqrt(2.25 + 2 d / c) - 1.5), so the joint can still stop
before the limit at that deceleration (a joint approaches a limit smoothly,
never with a step change of speed). A joint that would leave its box is
clamped at the bound and taken out of J; the task and the secondary term are
re-solved with the remaining joints, until no joint violates. When too few
joints remain free the task is tracked as well as the free joints allow, and
the error shows in the tracking metric (and the result's status).

Effort limits (:mod:`pmke.planners.effort`): the torques the step costs at q_i, from its
speed dq / dt and acceleration (dq - dq_prev) / dt^2, are kept within the joints' effort
limits by the same QP, the torques linearised at the step; where the path needs more than
the motors give, as nearly as the box allows, and the verdict says so.

Brakeable steering (``steering_brake``, a fraction f of the acceleration limit): the
secondary step ``dq0`` is first kept inside the same braking envelope at f times
the deceleration, so a joint the prediction drives toward a limit arrives slowly
enough that, when it stops there, the other joints can take over its share of
the task within their own acceleration limits (at the full deceleration they
could not, and the path was missed by up to 0.1 mm on the Panda; docs/pmke.md).
The task's own motion keeps the whole envelope.

Collisions (the model's ``collision``, :mod:`pmke.model.collision`): every pair nearer than the
margin plus the influence distance ``d_i`` gets a velocity damper on the step,

    grad d . dq >= -damper_speed dt (d - margin) / influence,

so an approach slows as it nears the margin and stops there (Faverjon and Tournassoud's
damper; the gradient from coal's witness points and Pinocchio's joint Jacobians). Where the
step above already meets every damper it is kept as it is; otherwise the step is the small QP
``min (dq - dq0)^T W (dq - dq0)`` under ``J dq = e``, the box and the dampers (daqp). Where
the box (the acceleration limits) leaves no room to slow an approach that much, the dampers
are met as nearly as the box allows, the task still exact, as long as no pair comes within
half the margin; otherwise (and where J is near-singular) the task becomes a least-squares
term weighed against ``threshold^2`` times the same objective, so clearance wins over
tracking and the tracking error shows in the result.

Metric (``metric``, for ``wpinv`` and metric-aware PMKE): with ``W(q)``
symmetric positive definite, the step minimises ``(dq - dq0)^T W (dq - dq0)``
under ``J dq = e`` instead of the Euclidean norm: with ``W = L L^T`` and
``u = L^T dq`` it is the plain step above for ``J L^-T`` in ``u``, so for
``dq0 = 0`` it is ``W^-1 J^T (J W^-1 J^T)^-1 e`` (for the inertia matrix,
Whitney's inertia-weighted pseudoinverse, the instantaneous minimum of the
kinetic energy). ``W`` is scaled to a unit mean diagonal first (the minimiser
does not change), so damping near singularities means the same as for LSV;
whether a step is damped is decided on the singular values of J itself. A joint
clamped at its bound enters the free joints' problem through ``W``'s coupling.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from pmke.linalg import cholesky_lower, singular_values, solve_triangular, solve_vector, thin_svd
from pmke.model.collision import avoided
from pmke.model.inertia_bound import mass_diagonal_bound
from pmke.model.interface import ArmModel
from pmke.model.near import NearCache
from pmke.planners.dampers import avoid
from pmke.planners.effort import keep_effort
from pmke.planners.qp import unit_scaled
from pmke.planners.stepbox import BoxConstants, far_from_limits, frozen, stop_free

_TASK_SLACK = 1e-6  # relative task residual a clamped step may leave before the secondary step yields


@dataclass
class StepResult:
    """The next configuration, and what the step saw at the current one."""

    q: np.ndarray
    x: np.ndarray
    sigma_min: float
    damped: bool


class Tracker:
    """The IK step of eq. (2) with dead-beat tracking, singularity handling and limits.

    Args:
        robot: the arm (its lower/upper/velocity_limit are enforced).
        singular_threshold: sigma_min below which steps are damped.
        corrections: Gauss-Newton corrections per step.
        dt: IK step, s (for the velocity and acceleration limits; None: neither).
        metric: ``W(q)`` for a weighted step (see the module docstring); None: Euclidean.
        steering_brake: the secondary step's braking at this fraction of the acceleration limits (see the
            module docstring); None or 0: the step's own box alone.
    """

    def __init__(self, robot: ArmModel, singular_threshold: float = 1e-2, corrections: int = 1,
                 dt: float | None = None, metric: Callable[[np.ndarray], np.ndarray] | None = None,
                 steering_brake: float | None = None) -> None:
        self.robot, self.threshold, self.corrections, self.metric = robot, singular_threshold, corrections, metric
        self.tol = 1e-11
        # steps already taken from the same inputs (PMKE's interval_check plays an interval out first): their results,
        # recorded by the play's copy of this step (``records``) and read by the run
        self.memo: dict | None = None
        self.records = False
        self.lower, self.upper = robot.lower, robot.upper
        self.max_step = robot.velocity_limit * dt if dt else np.full(robot.nv, np.inf)
        self.max_change = robot.acceleration_limit * dt**2 if dt else np.full(robot.nv, np.inf)
        self.dt, self.collision = dt, avoided(robot) if dt else None
        self.near = NearCache()  # this loop's last distances: most steps need no new ones
        self._factor: tuple[np.ndarray | None, np.ndarray | None] = (None, None)  # the last W and its Cholesky factor
        self._all_finite_change = bool(np.all(np.isfinite(self.max_change)))
        steering_brake = steering_brake or None  # 0 is off, as None: no share of the deceleration to keep
        self.steering_change = None if steering_brake is None else self.max_change * steering_brake
        # _room's vectors of 2 n: the lower side then the upper, the lower one's sign flipped
        twice = lambda v: np.concatenate((v, v))  # noqa: E731
        self._limits, self._sides = np.concatenate((self.lower, self.upper)), np.repeat([-1.0, 1.0], robot.nv)
        self._change2, self._max_step2 = twice(self.max_change), twice(self.max_step)
        self._steering2 = None if steering_brake is None else twice(self.steering_change)
        self._speed_room = frozen(self._max_step2.copy())
        self._k = BoxConstants(2 * robot.nv)
        span = robot.difference(self.lower, self.upper)
        self._far = far_from_limits(self._max_step2, self._change2, span)
        self._steering_far = None if steering_brake is None else far_from_limits(self._max_step2, self._steering2,
                                                                                   span)
        self._stop_free = stop_free(self.max_step, self.max_change)
        self.effort = robot.effort_limit if dt and np.any(np.isfinite(robot.effort_limit)) else None
        self._effort_stop_below = self._effort_stop_reach()

    def on(self, robot: ArmModel) -> Tracker:
        """This step on ``robot``, the same arm with its free base anchored elsewhere (the tracking loop's
        model of the next step); a new tracker, this one unchanged."""
        out = copy.copy(self)
        out.robot = robot
        return out

    def pinv(self, J: np.ndarray, damped: bool | None = None) -> tuple[np.ndarray, np.ndarray, float, bool]:
        """(J^+, row-space basis V (n x m), smallest singular value, damped?).

        ``damped`` forces the choice (None: damped when sigma_min < threshold).
        """
        U, s, Vt = thin_svd(J)
        smin = float(s[-1]) if len(s) else 0.0
        damped = smin < self.threshold if damped is None else damped
        inv = s / (s**2 + self.threshold**2) if damped else 1.0 / s
        return (Vt.T * inv) @ U.T, Vt.T, smin, damped

    def step_bounds(self, q: np.ndarray, dq_prev: np.ndarray | None = None,
                    steps_left: int | None = None, stop_change: np.ndarray | None = None
                    ) -> tuple[np.ndarray, np.ndarray]:
        """Box on dq from the position, braking, velocity and acceleration limits.

        Positions, braking and speeds give a box that contains 0; the acceleration
        box around ``dq_prev`` (the previous step, rad or m) is clipped into it, so
        the position limits win where the two cannot both hold. With ``steps_left``
        (this step included) the speed is also kept low enough to stop by the end
        of the run: |dq| <= acceleration_limit dt^2 steps_left (``stop_change`` in place of
        acceleration_limit dt^2, where the motors' effort brakes more slowly).
        """
        c, finite, n = self.max_change, self._all_finite_change, len(self.max_change)
        room = self._room(q, self._change2, finite, self._far)
        if steps_left is not None and (stop_change is not None or steps_left < self._stop_free):
            both = self._change2 if stop_change is None else np.concatenate((stop_change, stop_change))
            if finite and steps_left > 0:
                stop = both * steps_left
            else:
                with np.errstate(invalid="ignore"):  # an inf limit times the steps left
                    stop = both * steps_left
            room = np.minimum(room, stop)
        if room is not self._speed_room:  # that one is >= 0 already
            room = np.maximum(room, self._k.zero)
        lo, hi = -room[:n], room[n:]
        if dq_prev is None or not finite:
            return lo, hi
        return np.minimum(np.maximum(dq_prev - c, lo), hi), np.minimum(np.maximum(dq_prev + c, lo), hi)

    def steering_bounds(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The box of :meth:`step_bounds` (no acceleration box, no stop by the end) with the braking at
        ``steering_brake`` times the deceleration: where the secondary step ``dq0`` is kept, (lo, hi)."""
        n = len(q)
        room = np.maximum(self._room(q, self._steering2, self._all_finite_change, self._steering_far), self._k.zero)
        return -room[:n], room[n:]

    def _room(self, q: np.ndarray, c2: np.ndarray, finite: bool, far: np.ndarray | None) -> np.ndarray:
        """The room positions, braking at ``c2`` a step (the per-joint change, twice over) and speeds leave the
        step (``finite``: every change is), as (-lo, hi) in one vector of 2 n: both sides in one pass of each
        operation, the lower side's sign flipped, which is exact (max(a, b) = -min(-a, -b)), so the box is that
        of the two sides apart. Where every joint is more than ``far`` from both limits
        (:func:`~pmke.planners.stepbox.far_from_limits`) the speed limit alone binds, and the room is that,
        with no braking computed."""
        # elementwise and exact (max, min, no reordered sums): a hot path, so no np.where, clip or errstate
        # where every acceleration limit is finite, the usual case; flat vectors, as numpy's broadcasting costs
        to = self._sides * self.robot.difference(np.concatenate((q, q)), self._limits)
        if far is not None and (to > far).all():  # rows (q - lower, upper - q)
            return self._speed_room
        if finite:
            k = self._k  # the constants as vectors: numpy converts a Python number at every call
            brake = c2 * (np.sqrt(k.b2 + k.two * np.maximum(to, k.zero) / c2) - k.b)
        else:
            with np.errstate(invalid="ignore", over="ignore"):  # inf limits give inf rooms
                brake = np.where(np.isfinite(c2), c2 * (np.sqrt(2.25 + 2 * np.maximum(to, 0) / c2) - 1.5), np.inf)
        return np.minimum(np.minimum(to, self._max_step2), brake)

    def _effort_stop(self, q: np.ndarray, steps_left: int | None) -> np.ndarray | None:
        """The change per step the effort limits can brake at, ``dt^2 effort / M_jj``, where below the
        acceleration limit's (None elsewhere): so the arm can still stop by the end within them."""
        if self.effort is None or steps_left is None or steps_left >= self._effort_stop_below:
            return None
        with np.errstate(invalid="ignore"):
            brake = self.dt**2 * self.effort / np.diag(self.robot.mass_matrix(q))
        return np.minimum(brake, self.max_change) if np.any(brake < self.max_change) else None

    def _effort_stop_reach(self) -> float:
        """The steps left below which :meth:`_effort_stop` may bind (0: never; inf: always look).

        With ``M_jj(q) <= b_j`` (:func:`~pmke.model.inertia_bound.mass_diagonal_bound`) the effort brakes
        at least ``dt^2 effort_j / b_j`` a step; where that is the acceleration limit's or more, or the
        stop it allows over the steps left is past the speed limit's step, the stop leaves the box as it
        is, so the CRBA it needs is skipped, with the same step."""
        if self.effort is None:
            return 0.0
        bound = mass_diagonal_bound(self.robot.model) if self.robot.model.nv == self.robot.nv else None
        if bound is None:
            return np.inf
        floor = self.dt**2 * self.effort / bound
        slow = floor < self.max_change
        if not slow.any():
            return 0.0
        return float(np.max(self.max_step[slow] / floor[slow])) * (1 + 1e-9) + 1

    def _least(self, J: np.ndarray, e: np.ndarray, d0: np.ndarray | None, damped: bool | None = None):
        """argmin |dq - d0| under J dq = e (damped least squares when damped): (dq, sigma_min, damped)."""
        Jp, V, smin, damped = self.pinv(J, damped)
        dq = Jp @ e
        if d0 is not None:
            dq += d0 - (Jp @ (J @ d0) if damped else V @ (V.T @ d0))
        return dq, smin, damped

    def _weighted(self, J: np.ndarray, e: np.ndarray, d0: np.ndarray | None, W: np.ndarray | None,
                  damped: bool | None = None):
        """:meth:`_least` in the metric W: argmin (dq - d0)^T W (dq - d0) under J dq = e."""
        if W is None:
            return self._least(J, e, d0, damped)
        if self._factor[0] is not W:  # a step's solve and its correction share W(q): one factorisation
            self._factor = (W, cholesky_lower(unit_scaled(W)))
        L = self._factor[1]
        Jt = solve_triangular(L, J.T, lower=True).T  # J L^-T
        u0 = None if d0 is None else L.T @ d0
        if damped is None:  # decided on J itself, as for the Euclidean step
            damped = singular_values(J)[-1] < self.threshold
        u, _, damped = self._least(Jt, e, u0, damped)
        return solve_triangular(L.T, u, lower=False), None, damped

    def solve(self, J: np.ndarray, e: np.ndarray, dq0: np.ndarray | None,
              lo: np.ndarray, hi: np.ndarray, W: np.ndarray | None = None) -> tuple[np.ndarray, float, bool]:
        """dq = argmin of (dq - dq0)'W(dq - dq0) under J dq = e, inside [lo, hi]: (dq, sigma_min of J, damped?).

        W None: the Euclidean step ``J^+ e + (I - J^+ J) dq0``.
        """
        if W is None:
            dq, smin, damped = self._least(J, e, dq0)
        else:
            smin = float(singular_values(J)[-1])
            damped = smin < self.threshold
            dq = self._weighted(J, e, dq0, W, damped)[0]
        if (dq <= hi).all() and (dq >= lo).all():  # the usual case: no joint at a limit
            return dq, smin, damped
        dq = self._clamped(J, e, dq0, lo, hi, W, first=dq)
        # Task first: where the limits leave no room for both, the secondary step is halved until
        # the task holds again (or dropped), rather than the path left behind.
        scale = 1.0
        while dq0 is not None and scale > 1e-2 and np.max(np.abs(J @ dq - e)) > _TASK_SLACK * max(
                np.max(np.abs(e)), 1e-9):
            scale /= 2
            dq = self._clamped(J, e, dq0 * scale if scale > 1e-2 else None, lo, hi, W)
        return dq, smin, damped

    def _clamped(self, J: np.ndarray, e: np.ndarray, dq0: np.ndarray | None,
                 lo: np.ndarray, hi: np.ndarray, W: np.ndarray | None = None,
                 first: np.ndarray | None = None) -> np.ndarray:
        """The clamping loop: hold the worst violator at its bound, re-solve with the others.

        With a metric, the free joints minimise ``(dq_f - d_f)' W_ff (dq_f - d_f)`` with
        ``d_f = d0_f - W_ff^-1 W_fc (dq_c - d0_c)``: the whole quadratic, clamped joints fixed.
        ``first``: the unclamped step of these arguments, already solved (the loop's first pass, every joint
        free, gives it to the bit: its clamped terms are zeros), so it is not solved again.
        """
        n = J.shape[1]
        free = np.ones(n, bool)
        dq = np.zeros(n)
        d0 = np.zeros(n) if dq0 is None else dq0
        for it in range(n + 1):
            if it == 0 and first is not None:
                dq = first.copy()
            else:
                Jf = J[:, free]
                target = None if dq0 is None and W is None else d0[free]
                Wf = None
                if W is not None:
                    Wf = W[np.ix_(free, free)]
                    target = target - solve_vector(Wf, W[np.ix_(free, ~free)] @ (dq[~free] - d0[~free]))
                dq[free] = self._weighted(Jf, e - J[:, ~free] @ dq[~free], target, Wf)[0]
            over = np.where(free, np.maximum(dq - hi, lo - dq), 0.0)
            j = int(np.argmax(over))
            if over[j] <= 0.0:
                break
            dq[j] = min(max(dq[j], lo[j]), hi[j])
            free[j] = False
            if not free.any():
                break
        return np.clip(dq, lo, hi)

    def _solve_in_box(self, q: np.ndarray, J: np.ndarray, e: np.ndarray, dq0: np.ndarray | None,
                      W: np.ndarray | None, lo: np.ndarray, hi: np.ndarray, dq_prev: np.ndarray | None,
                      steps_left: int | None) -> tuple[np.ndarray, float, bool, np.ndarray, np.ndarray]:
        """:meth:`solve` in the box (lo, hi), narrowed to the effort's slower braking to rest where that binds
        and the task can still be met in it: (dq, sigma_min, damped?, the box kept)."""
        stop = self._effort_stop(q, steps_left)
        if stop is not None:
            elo, ehi = self.step_bounds(q, dq_prev, steps_left, stop)
            if not (np.array_equal(elo, lo) and np.array_equal(ehi, hi)):  # else it does not bind: one solve
                dq, smin, damped = self.solve(J, e, dq0, elo, ehi, W)
                if np.max(np.abs(J @ dq - e)) <= _TASK_SLACK * max(np.max(np.abs(e)), 1e-9):
                    return dq, smin, damped, elo, ehi
        return (*self.solve(J, e, dq0, lo, hi, W), lo, hi)

    def step(self, q: np.ndarray, x_next: np.ndarray, dq0: np.ndarray | None = None,
             dq_prev: np.ndarray | None = None, steps_left: int | None = None) -> StepResult:
        """One IK step from ``q`` to the configuration that reaches ``x_next``.

        ``dq_prev``: the previous step (zeros at the start: the arm starts from rest);
        ``steps_left``: steps to the end of the run, this one included (the arm ends at rest).
        """
        if self.memo is not None:  # the step is a function of these inputs alone (and of a free base's anchor)
            key = (q.tobytes(), x_next.tobytes(), None if dq0 is None else dq0.tobytes(),
                   None if dq_prev is None else dq_prev.tobytes(), steps_left, self._anchor())
            if (done := self.memo.get(key)) is None:
                done = self._step(q, x_next, dq0, dq_prev, steps_left)
                if self.records:
                    self.memo[key] = done
            return done
        return self._step(q, x_next, dq0, dq_prev, steps_left)

    def _anchor(self) -> bytes | None:
        """A free base's anchor (its joints and base pose where this step's model is linearised), as bytes."""
        robot = self.robot
        return None if robot.free_base is None else robot.q_anchor.tobytes() + robot.b_anchor.tobytes()

    def _step(self, q: np.ndarray, x_next: np.ndarray, dq0: np.ndarray | None, dq_prev: np.ndarray | None,
              steps_left: int | None) -> StepResult:
        robot = self.robot
        placement, J = robot.kinematics(q)
        x = robot.task_vector(placement)
        lo, hi = self.step_bounds(q, dq_prev, steps_left)
        W = self.metric(q) if self.metric else None
        e = robot.task_error(placement, x_next)
        if dq0 is not None and self.steering_change is not None:
            slo, shi = self.steering_bounds(q)
            dq0 = np.minimum(np.maximum(dq0, slo), shi)
        dq, smin, damped, lo, hi = self._solve_in_box(q, J, e, dq0, W, lo, hi, dq_prev, steps_left)
        relaxed = False
        if self.collision is not None:
            dq, relaxed = avoid(self, q, J, e, dq0, lo, hi, W, dq, damped)
        if self.effort is not None and dq_prev is not None and not relaxed:
            dq = keep_effort(self, q, J, e, dq0, lo, hi, W, dq, dq_prev)
        for _ in range(0 if relaxed else self.corrections):
            placement, J = robot.kinematics(robot.integrate(q, dq))
            e = robot.task_error(placement, x_next)
            if np.abs(e).max() < self.tol:  # the method, not np.max: its wrapper costs more than 3 numbers
                break
            dq = dq + self.solve(J, e, None, lo - dq, hi - dq, W)[0]
        return StepResult(robot.integrate(q, dq), x, smin, damped)
