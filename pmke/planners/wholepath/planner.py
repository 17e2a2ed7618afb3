"""GLOBAL: the lowest-cost motion over the whole trajectory (the yardstick).

Problem, on the IK grid t_i = i dt, i = 0..N, for the chosen cost (J s for kinetic energy):

    min  sum_{i=0}^{N-1} dt L(q_i, qd_i),   qd_i = difference(q_i, q_{i+1}) / dt
    s.t. x(q_i) = x_ref(t_i) for i = 1..N,  q_0 = q_init,  lower <= q <= upper,

the end free; the very figure :mod:`pmke.evaluate.metrics` reports. This module
orchestrates three stages:

1. starts: LSV, PMKE (improved), WPINV (the cost-weighted pseudoinverse, for
   kinetic energy the inertia-weighted one, the instantaneous minimum), ``random_starts`` motions
   drifting in the null space toward random configurations, and, for one degree of
   redundancy, the self-motion sweep of :mod:`pmke.planners.wholepath.selfmotion`;
2. every start is polished on a coarse grid (every ``coarse_factor``-th sample) by
   the banded manifold Newton method of :mod:`pmke.planners.wholepath.trajopt`;
3. the best coarse optimum is interpolated to the full grid and polished there.

On a free-floating base the problem also holds the base pose at every sample
(:mod:`pmke.planners.wholepath.floatpath`), and the self-motion sweep is left out.

``motion.diagnostics`` tells how many starts ran, which won and every start's
coarse cost before and after polishing.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable

import numpy as np
from scipy.interpolate import CubicSpline, PchipInterpolator

from pmke.costs import Cost, get_cost
from pmke.exceptions import PlannerError
from pmke.model.interface import ArmModel, redundancy
from pmke.paths.curves import TimedPath
from pmke.planners import clock
from pmke.planners.base import DeadlineReached, Planner, Tracker, run_tracking
from pmke.planners.motion import Motion
from pmke.planners.predictive.planner import PMKE
from pmke.planners.settings import GlobalSettings, PMKESettings, WPinvSettings
from pmke.planners.wholepath.floatpath import FloatingPathProblem
from pmke.planners.wholepath.selfmotion import dp_sweep, knot_energy
from pmke.planners.wholepath.trajopt import PathProblem, PolishResult
from pmke.planners.wpinv import WeightedPinv

_SAME_ENERGY = 0.02  # relative: coarse optima this close in cost may still be different finalists
# s, samples, share: the second PMKE start of a cost of the torques, its steering braked so that it stays on the path
FINE_WINDOW = {"prediction_step": 0.5, "horizon": 6, "steering_brake": 0.25}
SHARPENINGS = 2  # full-grid polishes with a smoothed cost's smoothing narrowed tenfold each (see _sharpened)


def _different(Q: np.ndarray, Qb: np.ndarray) -> bool:
    """Two motions are different when some joint is more than 0.05 rad apart at some sample."""
    return bool(np.max(np.abs(Q - Qb)) > 0.05)


class GlobalOptimum(Planner):
    """Multi-start whole-path optimiser (settings: :class:`~pmke.planners.settings.GlobalSettings`).

    Progress lines (a few a second at most) go to the ``progress`` callback.
    """

    name = "global"
    Settings = GlobalSettings
    needs_redundancy = True

    def _plan(self, model: ArmModel, path: TimedPath, q_init: np.ndarray) -> Motion:
        return _Run(self.settings, model, path, q_init, self.progress).solve()


class _Run:
    """One plan: the grids, the starts and the bookkeeping."""

    def __init__(self, cfg: GlobalSettings, robot: ArmModel, path: TimedPath, q_init: np.ndarray,
                 report: Callable[[str], None] | None) -> None:
        self.cfg, self.robot, self.path, self.q_init, self.report = cfg, robot, path, q_init, report
        self.cost = get_cost(cfg.cost)
        self.t0 = clock.now()  # the limits' clock; optimisation_time_s is measured on the real one
        self.started = time.perf_counter()
        self.N = path.steps(cfg.dt)
        self.t = np.arange(self.N + 1) * cfg.dt
        self.x_ref = path.sample(self.t)[0]
        # Time kept back for assembling the motion at the end, then the searches' deadlines.
        self.reserve = self._assembly_time()
        self.deadline = self.t0 + cfg.time_limit - self.reserve
        self.until = self.t0 + 0.6 * cfg.time_limit - self.reserve
        self.fallback: tuple[str, np.ndarray] | None = None  # the first start that tracked the whole path
        self.full_starts: list[tuple[str, np.ndarray]] = []  # every start on the full grid, unpolished
        self.row_time = 0.0  # seconds per sample of a projection onto the path, as measured
        # The coarse grid keeps every k-th sample, but never fewer than 100 steps.
        self.k = max(1, min(cfg.coarse_factor, self.N // 100))
        idx = np.arange(0, self.N + 1, self.k)
        self.idx = idx if idx[-1] == self.N else np.append(idx, self.N)
        self.coarse = self.problem(self.x_ref[self.idx], np.diff(self.t[self.idx]))
        self._last_report = -np.inf
        self.swept = False  # the DP sweep ran to the end
        self.notes: list[str] = []
        self.best: list[tuple[tuple[bool, float], str, np.ndarray]] = []  # (rank key, start, coarse Q)

    def problem(self, x_ref: np.ndarray, dts: np.ndarray, cost: Cost | None = None) -> PathProblem:
        """The whole-path problem on a grid (of ``cost``, default GLOBAL's); on a free base its state holds
        the base pose."""
        cost = self.cost if cost is None else cost
        free = self.robot.free_base
        if free is not None:  # the problem carries the base poses, from where the plan starts
            start = free.at_start(self.q_init)
            return FloatingPathProblem(start, x_ref, dts, cost, start.b_anchor)
        return PathProblem(self.robot, x_ref, dts, cost)

    def say(self, msg: str, force: bool = False) -> None:
        now = clock.now()
        if self.report and (force or now - self._last_report >= 2.0):
            self._last_report = now
            self.report(f"[{now - self.t0:5.1f} s] {msg}")

    # ---- starts ---------------------------------------------------------
    def _tracked(self, secondary: Callable | None = None, deadline: float | None = None) -> np.ndarray:
        cfg = self.cfg
        tracker = Tracker(self.robot, cfg.singular_threshold, cfg.corrections, dt=cfg.dt)
        return run_tracking(self.robot, self.path, self.q_init, cfg.dt, tracker, secondary, deadline).q

    def _pmke_settings(self, **finer: float) -> PMKESettings:
        """PMKE at its defaults (or ``finer`` ones), with GLOBAL's IK step and cost: a PMKE start.

        Its windows keep no margin from the joint limits, its steering no brake but the finer window's, and its
        intervals are not played out first: they keep a PMKE motion trackable, while a start only has to lead the
        polish into a good basin, and the polish keeps the limits itself (with the torque margin's starts, GLOBAL
        ended 16 % higher on a random Panda path, 951 against 820)."""
        cfg = self.cfg
        return PMKESettings(dt=cfg.dt, singular_threshold=cfg.singular_threshold, corrections=cfg.corrections,
                            cost=cfg.cost, **{"limit_margin": 0.0, "steering_brake": 0.0, "interval_check": False,
                                              **finer})

    def _drift(self, target: np.ndarray) -> Callable:
        """Null-space drift toward ``target`` with time constant T/3: a differently shaped start."""
        rate = 3.0 * self.cfg.dt / self.path.duration

        def secondary(i: int, q: np.ndarray, _hist: np.ndarray, _model: ArmModel) -> np.ndarray:
            return rate * self.robot.difference(q, target)

        return secondary

    def starts(self) -> list[tuple[str, Callable[[], np.ndarray | None]]]:
        """(name, maker) pairs; a maker returns a full-grid or coarse-grid joint trajectory."""
        cfg, robot = self.cfg, self.robot
        pmke = PMKE(self._pmke_settings())
        pmke.deadline = self.until
        # The near-optimal starts first: their optima let the later starts be abandoned early.
        out = [("pmke", lambda: pmke.plan(robot, self.path, self.q_init).q)]
        metric = self.cost.as_metric() is not None
        if not metric and self.path.duration >= 2 * FINE_WINDOW["prediction_step"] * FINE_WINDOW["horizon"]:
            # a cost of the torques has basins the default window misses (docs/costs.md): a finer window
            # first, so that the default window's start, when it is far above, is abandoned early
            fine = PMKE(self._pmke_settings(**FINE_WINDOW))
            fine.deadline = self.until
            out.insert(0, ("pmke_fine", lambda: fine.plan(robot, self.path, self.q_init).q))
        if metric:
            wpinv = WeightedPinv(WPinvSettings(dt=cfg.dt, singular_threshold=cfg.singular_threshold,
                                               corrections=cfg.corrections, cost=cfg.cost))
            wpinv.deadline = self.until
            out.append(("wpinv", lambda: wpinv.plan(robot, self.path, self.q_init).q))
        if redundancy(robot) == 1 and metric and robot.free_base is None:
            # on a free base the self-motion manifold of a sample moves with the base: no sweep
            out.append(("dp", self._dp))
        out.append(("lsv", lambda: self._tracked(deadline=self.until)))
        lo, hi = self.box()
        targets = np.random.default_rng(0).uniform(lo, hi, size=(cfg.random_starts, robot.nv))
        out += [(f"random{k + 1}", lambda g=g: self._random(g)) for k, g in enumerate(targets)]
        return out

    def _random(self, target: np.ndarray) -> np.ndarray | None:
        """A drift start, unless the DP sweep has already covered every self-motion branch."""
        if self.swept:
            return None
        return self._tracked(self._drift(target), self.until)

    def box(self) -> tuple[np.ndarray, np.ndarray]:
        span = self.cfg.dp_span
        return np.maximum(self.robot.lower, self.q_init - span), np.minimum(self.robot.upper, self.q_init + span)

    def _dp(self) -> np.ndarray | None:
        cfg, robot = self.cfg, self.robot
        tk = self.t[np.unique(np.round(np.linspace(0, self.N, min(cfg.dp_knots, self.N) + 1)).astype(int))]
        # Keep only DP paths cheaper, in the sweep's own model, than the best start so far; the slack
        # covers the sweep's sampling error (up to ~20 % on short, slow motions).
        bound = np.inf
        if self.best:
            Qb = CubicSpline(self.t[self.idx], self.best[0][2], axis=0)(tk)
            bound = 1.5 * knot_energy(robot, self.cost, Qb, tk)
        lo, hi = self.box()
        budget = self.t0 + 0.5 * cfg.time_limit
        out = dp_sweep(robot, self.cost, tk, self.path.sample(tk)[0], self.q_init, lo, hi, cfg.dp_step, bound,
                       budget, lambda msg: self.say(f"dp: {msg}"))
        if out is None:  # a sweep cut short may have missed the optimum's branch (sim 4's turn): the status says so
            self.notes.append("time limit reached during the dp sweep" if clock.now() > budget
                              else "dp sweep: no path below the bound")
            return None
        knots, energy = out
        self.swept = True
        self.notes.append("random starts skipped: the DP sweep sampled every self-motion branch")
        self.say(f"dp: path energy {energy:.4e} J s (sweep model)", force=True)
        return PchipInterpolator(tk, knots, axis=0)(self.t[self.idx])

    # ---- solve ----------------------------------------------------------
    def _polish_start(self, name: str, make: Callable, initial: dict, polished: dict, until: float) -> None:
        P = self.coarse
        Q = make()
        if Q is None:
            return
        if len(Q) == self.N + 1:
            self.full_starts.append((name, np.array(Q, float)))
            if self.fallback is None:
                self.fallback = self.full_starts[-1]
        Q = np.array(Q[self.idx] if len(Q) == self.N + 1 else Q, float)
        Q[0] = self.q_init
        began = clock.now()
        Q, ok = P.project(Q)
        self.row_time = max(self.row_time, (clock.now() - began) / len(Q))
        if not ok or not np.all(np.isfinite(Q)):
            self.notes.append(f"start {name}: could not be projected onto the path")
            return
        initial[name] = P.energy(Q)
        res = P.polish(Q, self.cfg.polish_iterations, until, lambda s: self.say(f"start {name}: {s}"), tol=1e-8,
                       abandon=self._not_worth_finishing)
        polished[name] = res.energy
        if res.timed_out:  # the start's optimum is not reached: the run's status says so
            self.notes.append(f"time limit reached during start {name}'s polish")
        self.say(f"start {name}: {initial[name]:.4e} -> {res.energy:.4e} {self.cost.unit} ({res.message})", force=True)
        if "joins start" not in res.message:  # a duplicate of a known optimum is no new candidate
            self.best.append(((P.violation(res.Q) > 1e-9, res.energy), name, res.Q))
        self.best.sort(key=lambda b: b[0])

    def _not_worth_finishing(self, it: int, Q: np.ndarray, E: float) -> str | None:
        """Why a start's polish can stop early: it has come to a known optimum, or stays far above the best."""
        valid = [(e, name, Qb) for (bad, e), name, Qb in self.best if not bad]
        for e, name, Qb in valid:
            if E <= (1 + _SAME_ENERGY) * e and not _different(Q, Qb):
                return f"joins start {name}"
        if it >= 8 and valid and E > 1.5 * valid[0][0]:
            return "above the best start"
        return None

    def solve(self) -> Motion:
        self.say(f"{self.N} steps, redundancy {self.robot.nv - self.robot.m}, time limit {self.cfg.time_limit:g} s",
                 force=True)
        initial: dict[str, float] = {}
        polished: dict[str, float] = {}
        for name, make in self.starts():
            if clock.now() > self.until:
                self.notes.append(f"time limit reached before start {name}")
                break
            try:
                self._polish_start(name, make, initial, polished, self.until)
            except DeadlineReached:
                self.notes.append(f"time limit reached during start {name}")
                break
            except (np.linalg.LinAlgError, ValueError, FloatingPointError) as exc:
                self.notes.append(f"start {name} failed: {exc}")
        return self._fine(initial, polished)

    def _finalists(self) -> list[tuple[str, np.ndarray]]:
        """The best coarse optimum and up to two others within 2 % of it that are different motions."""
        if not self.best:
            return []
        (_, e0), name0, Q0 = self.best[0]
        out = [(name0, Q0)]
        for (bad, e), name, Q in self.best[1:]:
            if not bad and e <= (1 + _SAME_ENERGY) * e0 and len(out) < 3 and all(_different(Q, q) for _, q in out):
                out.append((name, Q))
        return out

    def _fine(self, initial: dict, polished: dict) -> Motion:
        cfg = self.cfg
        fine = self.problem(self.x_ref, np.full(self.N, cfg.dt))
        results = []
        for name, Qc in self._finalists():
            # the projection onto the full grid is not interruptible: start it only if it fits
            if clock.now() + 1.5 * self.row_time * (self.N + 1) > self.deadline:
                self.notes.append(f"time limit reached before the full-grid polish of start {name}")
                break
            Q0, ok = fine.project(CubicSpline(self.t[self.idx], Qc, axis=0)(self.t)) if self.k > 1 else (Qc, True)
            if not ok:
                continue
            res = fine.polish(Q0, cfg.polish_iterations, self.deadline, lambda s: self.say(f"full grid: {s}"), tol=1e-8)
            self.say(f"full grid, start {name}: {res.energy:.4e} {self.cost.unit} ({res.message})", force=True)
            results.append(((fine.violation(res.Q) > 1e-9, res.energy), name, res))
        trouble = []
        if results:
            (bad, _), name, res = min(results, key=lambda r: r[0])
            if not bad:
                res = self._sharpened(res, fine)
            Q, extra = res.Q, {"full_grid_iterations": res.iterations, "message": res.message}
            timed_out = any("time limit" in n for n in self.notes) or res.timed_out
            start = self._best_valid_start(fine) if bad else None
            if start is not None:  # every polish broke a limit or touched something: a valid start beats them
                name, Q = start
                self.notes.append(f"every polished motion broke a limit or touched something; the motion is "
                                  f"start {name}'s, unpolished")
        else:
            timed_out = any("time limit" in n for n in self.notes)
            name, Q = self._fallback(timed_out)
            extra = {"message": "no start could be polished on the full grid"}
            if not timed_out:
                trouble.append(("optimiser_failed", f"no start could be polished onto the path; the motion is "
                                                    f"{name}'s"))
        if timed_out:
            trouble.append(("time_limit", f"stopped by the {cfg.time_limit:g} s time limit; the best motion so "
                                          "far may not be the optimum"))
        info = {"starts": len(initial), "best_start": name,
                "start_energies": {k: float(v) for k, v in polished.items()},
                "start_initial_energies": {k: float(v) for k, v in initial.items()},
                "coarse_step": float(self.k * cfg.dt), **extra}
        if fine.violation(Q) > 1e-9:
            self.notes.append("no start found a tracking motion inside the joint limits")
        if self.notes:
            info["notes"] = self.notes
        motion = self._motion(Q, info, fine)
        motion.trouble = trouble
        motion.diagnostics["optimisation_time_s"] = time.perf_counter() - self.started
        return motion

    def _sharpened(self, res: PolishResult, fine: PathProblem) -> PolishResult:
        """Where the optimiser sees a smoothed cost (electrical energy without regeneration: its max(x, 0)),
        the full-grid optimum polished again with the smoothing ten and a hundred times narrower, each from the
        last; the answer is whichever is lowest in the exact cost and inside every limit, its ``iterations``
        those of every polish. The smoothing of 1e-4 W is a tenth of the paper arm's joint power, and its
        optimum sat 1.6 % above the exact one on sim 2 (docs/costs.md). A polish the time limit cuts is kept if
        it is better so far, and the run's status says the limit was reached; none starts unless a projection's
        time is left."""
        cost, best = self.cost, res
        if not cost.smoothed(self.robot) or res.timed_out:
            return res
        exact, iterations = fine.exact_energy(res.Q), res.iterations
        for _ in range(SHARPENINGS):
            if clock.now() + 1.5 * self.row_time * (self.N + 1) > self.deadline:
                self.notes.append("time limit reached before a sharper polish")
                break
            cost = cost.sharpened(10.0)
            problem = self.problem(self.x_ref, np.full(self.N, self.cfg.dt), cost)
            out = problem.polish(best.Q, self.cfg.polish_iterations, self.deadline,
                                 lambda s: self.say(f"full grid, sharper: {s}"), tol=1e-8)
            iterations += out.iterations
            e = fine.exact_energy(out.Q)
            self.say(f"full grid, smoothing {cost.smoothing:.0e} W: {e:.4e} {cost.unit} exact ({out.message})",
                     force=True)
            if fine.violation(out.Q) <= 1e-9 and e < exact:
                best, exact = out, e
            if out.timed_out:
                self.notes.append("time limit reached during a sharper polish")
                break
            if best is not out:  # no lower: a narrower smoothing will not help either
                break
        return dataclasses.replace(best, iterations=iterations)

    def _best_valid_start(self, fine: PathProblem) -> tuple[str, np.ndarray] | None:
        """The lowest-cost start on the full grid inside every limit and clear of every collision, or None."""
        valid = [(fine.energy(Q), name, Q) for name, Q in self.full_starts if fine.violation(Q) <= 1e-9]
        if not valid:
            return None
        _, name, Q = min(valid, key=lambda v: v[0])
        return f"{name} (unpolished)", Q

    def _fallback(self, timed_out: bool) -> tuple[str, np.ndarray]:
        """When no start was polished on the full grid: the first start that tracked the whole path, unpolished,
        else LSV's motion if there is time for it; else PlannerError."""
        if self.fallback is not None:
            name, Q = self.fallback
            return f"{name} (unpolished)", Q
        try:
            return "lsv (fallback)", self._tracked(deadline=None if not timed_out else self.deadline)
        except DeadlineReached:
            raise PlannerError(f"planner global: its {self.cfg.time_limit:g} s time limit ran out before any start "
                               f"tracked the whole path ({self.N:,} IK steps); raise planner.global.time_limit or "
                               "use a longer planner.dt") from None

    def _assembly_time(self) -> float:
        """Seconds :meth:`_motion` will take on the full grid, from a few samples timed now (with a margin)."""
        rows = min(16, self.N + 1)
        began = clock.now()
        self._kinematics(np.tile(self.q_init, (rows, 1)))
        return 2.0 * (clock.now() - began) * (self.N + 1) / rows + 0.01

    def _kinematics(self, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Task vectors and smallest singular values of the Jacobian at every row of Q."""
        placements, jacobians = zip(*(self.robot.kinematics(q) for q in Q), strict=True)
        x = np.array([self.robot.task_vector(p) for p in placements])
        return x, np.linalg.svd(np.array(jacobians), compute_uv=False)[:, -1]

    def _motion(self, Q: np.ndarray, info: dict, fine: PathProblem) -> Motion:
        robot, dt = self.robot, self.cfg.dt
        qd = np.zeros_like(Q)
        qd[:-1] = robot.difference(Q[:-1], Q[1:]) / dt
        floating = isinstance(fine, FloatingPathProblem)
        x, sigma, base, twist = fine.samples(Q, qd) if floating else (*self._kinematics(Q), None, None)
        low = np.flatnonzero(sigma < self.cfg.singular_threshold)
        when = float(self.t[low[0]]) if low.size else None
        motion = Motion(self.t, Q, qd, x, self.x_ref, sigma, when is not None, when, info)
        if floating:
            motion.base, motion.base_velocity = base, twist
        return motion
