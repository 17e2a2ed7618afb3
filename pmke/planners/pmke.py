"""PMKE: Predictive Minimization of Kinetic Energy (paper Table 1).

Every ``update_interval`` I (s), from the arm's current state at t0:

4-5. solve eq. (4) on the window t0, t0 + dT, ..., t0 + h dT
     (:class:`~pmke.planners.window.WindowProblem`, SLSQP, warm-started from the
     previous prediction) for the predicted configurations;
6.   fit the prediction spline (:func:`~pmke.spline.fit_prediction_spline`)
     through them, matching the arm's velocity and acceleration at t0;
7.   at each IK step of the interval apply eq. (2) with the null-space vector
     ``qd0 = (q_prediction(t_{i+1}) - q_i) / dt``;
8-10. repeat until the time left equals the prediction window h dT; the last
     steps follow the last prediction.

A window whose optimiser fails (or returns an infeasible point) keeps the
previous prediction; the motion's info counts such windows.
"""

from __future__ import annotations

import time
from typing import ClassVar

import numpy as np
from scipy.optimize import Bounds, minimize

from ..exceptions import ConfigError
from ..motion import Motion
from ..paths import TimedPath
from ..robot import Robot
from ..schema import Field, at_least_one, positive
from ..spline import fit_prediction_spline
from .base import Tracker, needs_redundancy, run_tracking, whole_multiple
from .window import WindowProblem

MAX_HORIZON = 50  # window NLP size grows as h^2 n; beyond this a typo, not a plan


class PMKE:
    """The paper's planner, defaults from its Table 2.

    Args:
        dt: IK step, s (0.01).
        prediction_step: dT, spacing of the predicted samples, s (1.0).
        horizon: h, number of predicted samples (2); prediction window h dT.
        update_interval: I, time between window optimisations, s (0.5).
        max_iterations: SLSQP iteration cap per window.
        singular_threshold, corrections: as for the tracker (see LSV).
    """

    name: ClassVar[str] = "pmke"
    FIELDS: ClassVar[dict[str, Field]] = {
        "prediction_step": Field("float", 1.0, positive),
        "horizon": Field("int", 2, lambda v: None if 1 <= v <= MAX_HORIZON else f"must be between 1 and {MAX_HORIZON}"),
        "update_interval": Field("float", 0.5, positive),
        "max_iterations": Field("int", 200, at_least_one),
    }

    def __init__(
        self,
        dt: float = 0.01,
        prediction_step: float = 1.0,
        horizon: int = 2,
        update_interval: float = 0.5,
        max_iterations: int = 200,
        singular_threshold: float = 1e-2,
        corrections: int = 1,
        **_: object,
    ) -> None:
        self.dt, self.prediction_step, self.horizon = dt, prediction_step, horizon
        self.update_interval, self.max_iterations = update_interval, max_iterations
        self.singular_threshold, self.corrections = singular_threshold, corrections

    @classmethod
    def check(cls, params: dict, duration: float) -> None:
        """Load-time checks: I and dT whole multiples of dt, h >= 1."""
        whole_multiple(params["update_interval"], params["dt"], "planner.update_interval")
        whole_multiple(params["prediction_step"], params["dt"], "planner.prediction_step")

    @staticmethod
    def supports(robot: Robot) -> str | None:
        """Why PMKE cannot run on this robot and task, or None: it needs redundancy."""
        return needs_redundancy("pmke", robot)

    def plan(self, robot: Robot, path: TimedPath, q_init: np.ndarray) -> Motion:
        reason = self.supports(robot)
        if reason:
            raise ConfigError(reason)
        state = _Predictor(self, robot, path)
        tracker = Tracker(robot, self.singular_threshold, self.corrections, dt=self.dt)
        motion = run_tracking(robot, path, np.asarray(q_init, float), self.dt, tracker, state.secondary)
        motion.info = state.info()
        return motion


class _Predictor:
    """The running state of one PMKE plan: current spline, counters, timings."""

    def __init__(self, cfg: PMKE, robot: Robot, path: TimedPath) -> None:
        self.cfg, self.robot, self.path = cfg, robot, path
        self.every = int(round(cfg.update_interval / cfg.dt))
        self.window = cfg.horizon * cfg.prediction_step
        self.last_start = path.duration - self.window
        self.spline = None
        self.pred, self.pred_from = np.zeros((0, robot.nv)), 0
        self.times_ms: list[float] = []
        self.failed = 0
        self.messages: list[str] = []

    def secondary(self, i: int, q: np.ndarray, qd_hist: np.ndarray) -> np.ndarray | None:
        dt = self.cfg.dt
        t = i * dt
        if i % self.every == 0 and (t <= self.last_start + 1e-9 or self.spline is None):
            self._update(t, q, qd_hist)
        if self.spline is None:
            return None
        if i - self.pred_from >= len(self.pred):
            self._evaluate(i)
        return self.pred[i - self.pred_from] - q

    def _evaluate(self, i: int) -> None:
        """The spline at t_{i+1} .. t_{i+every}, at once (one call, not one per step)."""
        dt = self.cfg.dt
        times = np.minimum((i + 1 + np.arange(self.every)) * dt, self.spline.x[-1])
        self.pred, self.pred_from = self.spline(times), i

    def _update(self, t0: float, q: np.ndarray, qd_hist: np.ndarray) -> None:
        cfg, robot = self.cfg, self.robot
        start = time.perf_counter()
        v0 = qd_hist[-1] if len(qd_hist) else np.zeros(robot.nv)
        a0 = (qd_hist[-1] - qd_hist[-2]) / cfg.dt if len(qd_hist) > 1 else np.zeros(robot.nv)
        times = t0 + cfg.prediction_step * np.arange(cfg.horizon + 1)
        targets = self.path.sample(times[1:])[0]
        problem = WindowProblem(robot, q, targets, cfg.prediction_step)
        res = self._solve(problem, self._warm_start(q, times[1:], targets))
        feasible = np.all(np.isfinite(res.x)) and np.max(np.abs(problem.constraints(res.x))) < 1e-6
        if res.success and feasible:
            knots = problem.configurations(res.x)
            self.spline = fit_prediction_spline(times, knots, v0, a0)
            self.pred = self.pred[:0]
        else:
            self.failed += 1
            self.messages.append(f"t0 = {t0:.2f} s: {res.message}")
        self.times_ms.append((time.perf_counter() - start) * 1e3)

    def _solve(self, problem: WindowProblem, z0: np.ndarray):
        """SLSQP on eq. (4). The limits are rarely active, so solve without them first and
        add the bounds and speed inequalities only when that answer breaks one."""
        eq = {"type": "eq", "fun": problem.constraints, "jac": problem.constraints_jacobian}
        options = {"maxiter": self.cfg.max_iterations, "ftol": 1e-10}
        res = minimize(problem.cost, z0, jac=True, method="SLSQP", constraints=[eq], options=options)
        lo, hi = problem.bounds()
        speed = problem.speed_constraints()
        inside = np.all(res.x >= lo) and np.all(res.x <= hi)
        if speed is not None:
            G, b = speed
            inside = inside and np.all(G @ res.x + b >= 0)
        if res.success and inside:
            return res
        cons = [eq] + ([{"type": "ineq", "fun": lambda z: G @ z + b, "jac": lambda z: G}] if speed else [])
        return minimize(problem.cost, np.clip(z0, lo, hi), jac=True, method="SLSQP", bounds=Bounds(lo, hi),
                        constraints=cons, options=options)

    def _warm_start(self, q: np.ndarray, times: np.ndarray, targets: np.ndarray) -> np.ndarray:
        """Previous prediction at the new sample times, projected onto the path."""
        guesses, prev = [], q
        for t, x in zip(times, targets, strict=True):
            guess = self.spline(min(t, self.spline.x[-1])) if self.spline is not None else prev
            prev = self.robot.project(guess, x, iters=8, tol=1e-10)[0]  # a guess: SLSQP finishes the job
            guesses.append(prev)
        return np.concatenate(guesses)

    def info(self) -> dict:
        ms = np.array(self.times_ms) if self.times_ms else np.zeros(1)
        out = {
            "updates": len(self.times_ms),
            "failed_updates": self.failed,
            "update_time_ms": {"mean": float(ms.mean()), "max": float(ms.max())},
        }
        if self.messages:
            out["failed_update_messages"] = self.messages[:10]
        return out
