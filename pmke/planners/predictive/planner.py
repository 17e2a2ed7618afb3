"""PMKE: Predictive Minimization of Kinetic Energy (paper Table 1), and its improved form.

Every ``update_interval`` I (s), from the arm's current state at t0:

4-5. solve eq. (4) on the window t0, t0 + dT, ..., t0 + h dT
     (:class:`~pmke.planners.predictive.window.WindowProblem`, by the structured SQP of
     :mod:`~pmke.planners.predictive.windowsolve` or by SLSQP, warm-started from the
     previous prediction) for the predicted configurations;
6.   fit the prediction spline (:func:`~pmke.planners.predictive.spline.fit_prediction_spline`)
     through them, matching the arm's velocity and acceleration at t0;
7.   at each IK step of the interval apply eq. (2) with the null-space vector
     ``qd0 = (q_prediction(t_{i+1}) - q_i) / dt``;
8-10. repeat until the time left equals the prediction window h dT; the last
     steps follow the last prediction.

``method: improved`` (the default) differs in three ways, each measured in
docs/pmke.md: the step of 7 is taken in the cost's metric (``steering:
metric``: the tracker minimises ``(dq - dq0)' M (dq - dq0)``, so with no
prediction it is the inertia-weighted step); the window is longer (h = 6,
6 s); and the updates go on to the end of the path with the window cut at T
(``receding_end``), its last span shorter, so the spline's rest at the window's
end is the path's own rest. Each window still uses the path only up to
``t0 + h dT``: the planner stays online.

A window whose optimiser fails (or returns an infeasible point) from the previous
prediction is solved once more from the first window's start, the path followed from
the arm's state (``restarted_updates``); one that fails from both keeps the previous
prediction, and the motion's diagnostics count such windows (``failed_updates``).
"""

from __future__ import annotations

import time

import numpy as np
from scipy.optimize import Bounds, minimize

from pmke.costs import get_cost
from pmke.model.interface import ArmModel, project
from pmke.paths.curves import TimedPath
from pmke.planners.base import Planner, run_tracking
from pmke.planners.motion import Motion
from pmke.planners.predictive.lookahead import misses, played_error
from pmke.planners.predictive.spline import fit_prediction_spline
from pmke.planners.predictive.window import SPEED_WEIGHT, WindowProblem
from pmke.planners.predictive.windowsolve import solve_window
from pmke.planners.settings import PaperPMKESettings, PMKESettings
from pmke.planners.tracker import Tracker

SHORTEST_SPAN = 0.25  # receding_end: a window's last span, and the last window, are at least this times dT
# rad or m: a warm start this near a position limit, on either side, holds the joint there (a bounded answer's
# joint sits on its bound to the last bits; a spline that overshoots a limit by more is no such sign)
AT_LIMIT = 1e-6


class PMKE(Planner):
    """The paper's planner (settings: :class:`~pmke.planners.settings.PMKESettings`, Table 2's defaults)."""

    name = "pmke"
    Settings = PMKESettings
    needs_redundancy = True

    def tracker(self, model: ArmModel) -> Tracker:
        s = self.settings
        cost = get_cost(s.cost)
        # costs of the torques have no metric of their own: they steer in the inertia metric
        metric = cost.as_metric() or get_cost("kinetic_energy")
        return super().tracker(model, metric if s.steering == "metric" else None, s.steering_brake)

    def _plan(self, model: ArmModel, path: TimedPath, q_init: np.ndarray) -> Motion:
        state, tracker = Predictor(self.settings, model, path), self.tracker(model)
        state.play_with(tracker, path.steps(self.settings.dt))
        motion = run_tracking(model, path, q_init, self.settings.dt, tracker, state.secondary, self.deadline)
        motion.diagnostics = state.diagnostics()
        if state.failed:
            first = state.messages[0] if state.messages else ""
            motion.trouble.append(("optimiser_failed", f"{state.failed} of {len(state.times_ms)} window optimisations "
                                                       f"failed and kept the previous prediction (first: {first})"))
        return motion


class PaperPMKE(PMKE):
    """The paper's PMKE under its own name, so ``pmke compare`` can show it beside the improved one."""

    name = "pmke_paper"
    Settings = PaperPMKESettings


def _inside(z: np.ndarray, lo: np.ndarray, hi: np.ndarray, speed: tuple[np.ndarray, np.ndarray] | None) -> bool:
    """Whether the window's unknowns ``z`` keep the position limits and the speed rows ``G z + b >= 0`` (if any)."""
    inside = bool(np.all(z >= lo) and np.all(z <= hi))
    return inside and (speed is None or bool(np.all(speed[0] @ z + speed[1] >= 0)))


class Predictor:
    """The running state of one PMKE plan: current spline, counters, timings."""

    def __init__(self, cfg: PMKESettings, robot: ArmModel, path: TimedPath) -> None:
        self.cfg, self.path = cfg, path
        self.every = int(round(cfg.update_interval / cfg.dt))
        self.window = cfg.horizon * cfg.prediction_step
        # the paper stops updating once the time left is the window; receding_end goes on while a
        # window of at least dT / 4 is left
        self.last_start = path.duration - (SHORTEST_SPAN * cfg.prediction_step if cfg.receding_end else self.window)
        self.spline = None
        self.pred, self.pred_from = np.zeros((0, robot.nv)), 0
        self.times_ms: list[float] = []
        self.failed = self.clearance_dropped = self.restarted = self.regularized = self.rejected = self.coasted = 0
        self.messages: list[str] = []
        self.player: tuple[Tracker, int] | None = None  # the IK step and the run's steps, for interval_check
        self.coast_to = -1  # no steering before this step (interval_check)

    def play_with(self, tracker: Tracker, n_steps: int, memo: bool = True) -> None:
        """The run's IK step and its number of steps: with ``interval_check`` each window's interval is played
        out on a copy of this step before the window is installed (:mod:`~pmke.planners.predictive.lookahead`);
        ``memo``: the run's steps are then taken from the play (one dict, which the step's copies share)."""
        self.player = (tracker, n_steps) if self.cfg.interval_check else None
        if self.player is not None and memo:
            tracker.memo = {}

    def updates_at(self, i: int) -> bool:
        """Whether a window installs at step i: an update tick up to the last start (and any update tick while
        no window has succeeded yet)."""
        return i % self.every == 0 and (i * self.cfg.dt <= self.last_start + 1e-9 or self.spline is None)

    def secondary(self, i: int, q: np.ndarray, qd_hist: np.ndarray, robot: ArmModel) -> np.ndarray | None:
        """The null-space vector of step i (``robot``: the model at this step, a free base anchored at ``q``)."""
        if self.updates_at(i):
            self._update(i * self.cfg.dt, q, qd_hist, robot)
        if self.spline is None or i < self.coast_to:
            return None
        if i - self.pred_from >= len(self.pred):
            self._evaluate(i)
        return robot.difference(q, self.pred[i - self.pred_from])

    def _evaluate(self, i: int) -> None:
        """The spline at t_{i+1} .. t_{i+every}, at once (one call, not one per step)."""
        dt = self.cfg.dt
        times = np.minimum((i + 1 + np.arange(self.every)) * dt, self.spline.x[-1])
        self.pred, self.pred_from = self.spline(times), i

    def _update(self, t0: float, q: np.ndarray, qd_hist: np.ndarray, robot: ArmModel) -> None:
        cfg = self.cfg
        start = time.perf_counter()
        v0 = qd_hist[-1] if len(qd_hist) else np.zeros(robot.nv)
        a0 = (qd_hist[-1] - qd_hist[-2]) / cfg.dt if len(qd_hist) > 1 else np.zeros(robot.nv)
        times = self._window_times(t0)
        if len(times) < 2:  # a stream's window cut at its start: no sample ahead to aim at, the spline goes on
            return
        targets = self.path.sample(times[1:])[0]
        problem = WindowProblem(robot, q, targets, np.diff(times), cfg.cost, v0, a0, cfg.torque_window,
                                cfg.limit_margin)
        res, accepted = self._solved(problem, robot, q, times[1:], targets)
        if accepted:
            knots = problem.configurations(res.x)
            spline = fit_prediction_spline(times, knots, v0, a0)
            if self.player is not None:
                spline = self._played(spline, t0, q, qd_hist, robot)
            self.spline = spline
            self.pred = self.pred[:0]
        else:
            self.failed += 1
            self.messages.append(f"t0 = {t0:.2f} s: {res.message}")
        self.times_ms.append((time.perf_counter() - start) * 1e3)

    def _solved(self, problem: WindowProblem, robot: ArmModel, q: np.ndarray, times: np.ndarray,
                targets: np.ndarray):  # noqa: ANN206 - (scipy's result, whether it is a prediction)
        """The window solved from the warm start, and where that is no prediction, solved again: without the
        clearance term, from the path followed from here, with a small speed term (a cost of the torques)."""
        z0 = self._warm_start(robot, q, times, targets)
        res = self._solve(problem, z0)
        if not res.success and problem.clearance is not None:
            # the clearance term is the window's preference; where it leaves the window unsolvable, the window
            # is solved without it and the IK step's dampers alone keep the motion clear
            problem.clearance = None
            res = self._solve(problem, z0)
            self.clearance_dropped += 1
        accepted = self._accepted(problem, res)
        if not accepted and self.spline is not None:
            # the previous prediction led the optimiser where it could not go on (under a cost of the torques,
            # a joint held on its limit): the start a first window has, the path followed from here, has a go
            again = self._solve(problem, self._warm_start(robot, q, times, targets, from_prediction=False))
            if self._accepted(problem, again):
                res, accepted = again, True
                self.restarted += 1
        if not accepted and problem.cost.of_torques:
            # a cost of the torques can leave a direction flat (a light last link, its centre of mass on its axis,
            # turns for free) where the solvers stall: a small speed term curves it, a bias (docs/pmke.md) taken
            # only where the window has no answer without it
            problem.speed_weight = SPEED_WEIGHT
            again = self._solve(problem, z0)
            if self._accepted(problem, again):
                res, accepted = again, True
                self.regularized += 1
        return res, accepted

    def _played(self, spline, t0: float, q: np.ndarray, qd_hist: np.ndarray, robot: ArmModel):  # noqa: ANN001, ANN201
        """The spline to install at t0 (``interval_check``): the new one where its update interval, played out,
        keeps the path; else the previous one where that keeps it; else the new one with no steering over the
        interval (the cost's metric step alone, ``coast_to``) where that keeps it; else the new one."""
        tracker, n_steps = self.player
        i, dt = round(t0 / self.cfg.dt), self.cfg.dt
        steps = self._played_steps(i, n_steps, spline.x[-1])
        if tracker.memo is not None:  # the last interval's steps: not asked again
            tracker.memo.clear()

        def keeps(s) -> bool:  # noqa: ANN001 - a spline, or None: no steering
            steering = None
            if s is not None:
                pred = s(np.minimum((i + 1 + np.arange(steps)) * dt, s.x[-1]))
                steering = lambda k, _q: pred[k - i]  # noqa: E731
            return not misses(played_error(tracker, robot, self.path, q, qd_hist[-1:], i, steps, n_steps, dt,
                                           steering))

        if keeps(spline):
            return spline
        if self.spline is not None and keeps(self.spline):
            self.rejected += 1
            return self.spline
        if keeps(None):
            self.rejected, self.coasted, self.coast_to = self.rejected + 1, self.coasted + 1, i + steps
        return spline

    def _played_steps(self, i: int, n_steps: int, end: float) -> int:
        """The IK steps from step i to the next update once a window ending at ``end`` (s) is installed at i (the
        run's end, after the last update), and no further than the window: what is played out reads no more
        of the path than the window did."""
        to_next = self.every if (i + self.every) * self.cfg.dt <= self.last_start + 1e-9 else n_steps - i
        return min(to_next, round(end / self.cfg.dt) - i)

    @staticmethod
    def _accepted(problem: WindowProblem, res) -> bool:  # noqa: ANN001
        """Whether a window's answer is a prediction: the optimiser converged to a point on the path."""
        return bool(res.success and np.all(np.isfinite(res.x)) and np.max(np.abs(problem.constraints(res.x))) < 1e-6)

    def _window_times(self, t0: float) -> np.ndarray:
        """t0, t0 + dT, ..., t0 + h dT; with receding_end cut at T (the last span shorter, at least dT / 4)."""
        cfg, T = self.cfg, self.path.duration
        times = t0 + cfg.prediction_step * np.arange(cfg.horizon + 1)
        if not cfg.receding_end or times[-1] <= T + 1e-9:
            return times
        inside = times[1:][times[1:] < T - SHORTEST_SPAN * cfg.prediction_step]
        return np.concatenate([[t0], inside, [T]])

    def _solve(self, problem: WindowProblem, z0: np.ndarray):
        """Eq. (4). The limits are rarely active, so solve without them first (by the structured
        SQP or SLSQP) and, only when that answer breaks one, again by SLSQP with the bounds
        and speed inequalities. Where the warm start holds a joint on a position limit (the previous
        window's answer put it there: torque windows hold the arm where gravity loads it least), the
        answer without them would break it again, so the bounded solve, the same from the same start,
        is the only one (on the Panda's torque line it was every window after the first, and the two
        solves before it took four fifths of the window's time)."""
        eq = {"type": "eq", "fun": problem.constraints, "jac": problem.constraints_jacobian}
        options = {"maxiter": self.cfg.max_iterations, "ftol": 1e-10}
        lo, hi = problem.bounds()
        speed = problem.speed_constraints()
        if not np.any(np.abs(np.minimum(z0 - lo, hi - z0)) <= AT_LIMIT):
            res = solve_window(problem, z0, max_iter=min(self.cfg.max_iterations, 40)) \
                if self.cfg.solver == "newton" else None
            if res is None or not res.success:  # slsqp, or a hard window: SLSQP from the same start before it fails
                res = minimize(problem.objective, z0, jac=True, method="SLSQP", constraints=[eq], options=options)
            if res.success and _inside(res.x, lo, hi, speed):
                return res
        cons = [eq] + ([{"type": "ineq", "fun": lambda z: speed[0] @ z + speed[1], "jac": lambda z: speed[0]}]
                       if speed else [])
        return minimize(problem.objective, np.clip(z0, lo, hi), jac=True, method="SLSQP", bounds=Bounds(lo, hi),
                        constraints=cons, options=options)

    def _warm_start(self, robot: ArmModel, q: np.ndarray, times: np.ndarray, targets: np.ndarray,
                    from_prediction: bool = True) -> np.ndarray:
        """Previous prediction at the new sample times; past its end (and at the first window, or with
        ``from_prediction`` False: a failed window's second start), each sample is the one before projected
        onto the path, so a start never jumps branch.

        The previous prediction is near the path already and is not projected: the
        solvers restore the constraints themselves.
        """
        end = self.spline.x[-1] if from_prediction and self.spline is not None else -np.inf
        guesses, prev = [], q
        for t, x in zip(times, targets, strict=True):
            if t <= end + 1e-9:
                prev = self.spline(t)
            else:
                prev = project(robot, prev, x, iters=10, tol=1e-10)[0]
            guesses.append(prev)
        return np.concatenate(guesses)

    def diagnostics(self) -> dict:
        ms = np.array(self.times_ms) if self.times_ms else np.zeros(1)
        out = {
            "updates": len(self.times_ms),
            "failed_updates": self.failed,
            **({"restarted_updates": self.restarted} if self.restarted else {}),
            **({"regularized_updates": self.regularized} if self.regularized else {}),
            **({"rejected_updates": self.rejected} if self.rejected else {}),
            **({"coasted_updates": self.coasted} if self.coasted else {}),
            **({"clearance_dropped": self.clearance_dropped} if self.clearance_dropped else {}),
            "update_time_ms": {"mean": float(ms.mean()), "max": float(ms.max())},
        }
        if self.messages:
            out["failed_update_messages"] = self.messages[:10]
        return out
