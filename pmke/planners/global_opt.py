"""GLOBAL: the lowest kinetic-energy motion over the whole trajectory.

Problem (J s), on the IK grid t_i = i dt, i = 0..N:

    min  sum_{i=0}^{N-1} 1/2 qd_i^T M(q_i) qd_i dt,   qd_i = (q_{i+1} - q_i) / dt
    s.t. x(q_i) = x_ref(t_i) for i = 1..N,  q_0 = q_init,  lower <= q <= upper,

the end free; the very figure :mod:`pmke.metrics` reports. Method, in three stages:

1. starts: LSV, PMKE, the inertia-weighted pseudoinverse (instantaneous minimum
   kinetic energy), ``random_starts`` motions drifting in the null space toward
   random configurations, and, for one degree of redundancy, a dynamic-programming
   sweep over the self-motion manifold on ``dp_knots`` coarse time knots (every
   branch, e.g. both elbows, is sampled, so the sweep can pass between them);
2. every start is polished on a coarse grid (every ``coarse_factor``-th sample) by
   the banded manifold Newton method of :mod:`pmke.planners.trajopt`;
3. the best coarse optimum is interpolated to the full grid and polished there.

``motion.info`` tells how many starts ran, which won and every start's coarse
energy before and after polishing.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import ClassVar

import numpy as np
from scipy.interpolate import CubicSpline, PchipInterpolator
from scipy.spatial import cKDTree

from ..exceptions import ConfigError
from ..motion import Motion
from ..paths import TimedPath
from ..robot import Robot
from ..schema import Field, at_least_one, positive
from .base import Tracker, needs_redundancy, run_tracking
from .pmke import PMKE
from .trajopt import Kinematics, PathProblem


def _non_negative(v: int) -> str | None:
    return None if v >= 0 else f"must be >= 0 (got {v})"


class GlobalOptimum:
    """Multi-start whole-path optimiser (see the module docstring).

    Args:
        dt: IK step, s.
        time_limit: wall-clock cap, s; past it, the best motion so far is returned.
        dp_knots: number of coarse time intervals of the dynamic-programming sweep.
        dp_step: spacing of the self-motion samples of the sweep, rad (or m).
        dp_span: half-width of the joint box around q_init the sweep samples, rad.
        coarse_factor: the coarse polishing grid takes every k-th IK sample.
        random_starts: how many random null-space drift starts to add.
        polish_iterations: Newton iteration cap per polish.
        progress: print a progress line to stderr every few seconds.
        singular_threshold: sigma_min of J below which the motion is flagged singular.
        Other keys (PMKE's prediction_step, horizon, ...) configure the PMKE start.
    """

    name: ClassVar[str] = "global"
    USES: ClassVar[tuple[type, ...]] = (PMKE,)  # its PMKE start reads the PMKE keys
    FIELDS: ClassVar[dict[str, Field]] = {
        "time_limit": Field("float", 60.0, positive),
        "dp_knots": Field("int", 40, at_least_one),
        "dp_step": Field("float", 0.05, positive),
        "dp_span": Field("float", 2 * np.pi, positive),
        "coarse_factor": Field("int", 5, at_least_one),
        "random_starts": Field("int", 4, _non_negative),
        "polish_iterations": Field("int", 60, at_least_one),
        "progress": Field("bool", True),
    }

    def __init__(self, dt: float = 0.01, time_limit: float = 60.0, dp_knots: int = 40, dp_step: float = 0.05,
                 dp_span: float = 2 * np.pi, coarse_factor: int = 5, random_starts: int = 4,
                 polish_iterations: int = 60, progress: bool = True, singular_threshold: float = 1e-2,
                 corrections: int = 1, progress_callback: Callable[[str], None] | None = None,
                 **others: object) -> None:
        self.dt, self.time_limit, self.dp_knots, self.dp_step, self.dp_span = dt, time_limit, dp_knots, dp_step, dp_span
        self.coarse_factor, self.random_starts, self.polish_iterations = coarse_factor, random_starts, polish_iterations
        self.singular_threshold, self.corrections = singular_threshold, corrections
        self.pmke_params = {k: v for k, v in others.items() if k in PMKE.FIELDS}
        self.report = progress_callback or (_stderr if progress else None)

    @staticmethod
    def supports(robot: Robot) -> str | None:
        """Why the global planner cannot run on this robot and task, or None: it needs redundancy."""
        return needs_redundancy("global", robot)

    def plan(self, robot: Robot, path: TimedPath, q_init: np.ndarray) -> Motion:
        reason = self.supports(robot)
        if reason:
            raise ConfigError(reason)
        return _Run(self, robot, path, np.asarray(q_init, float)).solve()


def _stderr(msg: str) -> None:
    print(f"global: {msg}", file=sys.stderr, flush=True)


class _Run:
    """One plan: the grids, the starts and the bookkeeping."""

    def __init__(self, cfg: GlobalOptimum, robot: Robot, path: TimedPath, q_init: np.ndarray) -> None:
        self.cfg, self.robot, self.path, self.q_init = cfg, robot, path, q_init
        self.t0 = time.perf_counter()
        self.deadline = self.t0 + cfg.time_limit
        self.N = path.steps(cfg.dt)
        self.t = np.arange(self.N + 1) * cfg.dt
        self.x_ref = path.sample(self.t)[0]
        # The coarse grid keeps every k-th sample, but never fewer than 100 steps.
        self.k = max(1, min(cfg.coarse_factor, self.N // 100))
        idx = np.arange(0, self.N + 1, self.k)
        self.idx = idx if idx[-1] == self.N else np.append(idx, self.N)
        self.coarse = PathProblem(robot, self.x_ref[self.idx], np.diff(self.t[self.idx]))
        self._last_report = -np.inf
        self.notes: list[str] = []
        self.best: list[tuple[tuple[bool, float], str, np.ndarray]] = []  # (rank key, start, coarse Q)

    def say(self, msg: str, force: bool = False) -> None:
        now = time.perf_counter()
        if self.cfg.report and (force or now - self._last_report >= 2.0):
            self._last_report = now
            self.cfg.report(f"[{now - self.t0:5.1f} s] {msg}")

    # ---- starts ---------------------------------------------------------
    def _tracked(self, secondary: Callable | None = None) -> np.ndarray:
        tracker = Tracker(self.robot, self.cfg.singular_threshold, self.cfg.corrections, dt=self.cfg.dt)
        return run_tracking(self.robot, self.path, self.q_init, self.cfg.dt, tracker, secondary).q

    def _weighted(self, i: int, q: np.ndarray, _hist: np.ndarray) -> np.ndarray:
        """Null-space term turning the LSV step into the inertia-weighted one, M^-1 J'(J M^-1 J')^-1 e."""
        kin = self.coarse.kin
        e, J = kin.err_jac(q, self.x_ref[i + 1])
        W = np.linalg.inv(kin.mass(q))
        dq_w = W @ J.T @ np.linalg.lstsq(J @ W @ J.T, e, rcond=1e-10)[0]
        return dq_w - np.linalg.lstsq(J, e, rcond=1e-10)[0]

    def _drift(self, target: np.ndarray) -> Callable:
        """Null-space drift toward ``target`` with time constant T/3: a differently shaped start."""
        rate = 3.0 * self.cfg.dt / self.path.duration

        def secondary(i: int, q: np.ndarray, _hist: np.ndarray) -> np.ndarray:
            return rate * (target - q)

        return secondary

    def starts(self) -> list[tuple[str, Callable[[], np.ndarray | None]]]:
        """(name, maker) pairs; a maker returns a full-grid or coarse-grid joint trajectory."""
        cfg, robot = self.cfg, self.robot
        pmke = PMKE(cfg.dt, singular_threshold=cfg.singular_threshold, corrections=cfg.corrections, **cfg.pmke_params)
        out = [("lsv", self._tracked), ("pmke", lambda: pmke.plan(robot, self.path, self.q_init).q)]
        if robot.nv - robot.m == 1:
            out.append(("dp", self._dp))
        out.append(("weighted", lambda: self._tracked(self._weighted)))
        lo, hi = self.box()
        targets = np.random.default_rng(0).uniform(lo, hi, size=(cfg.random_starts, robot.nv))
        out += [(f"random{k + 1}", lambda g=g: self._tracked(self._drift(g))) for k, g in enumerate(targets)]
        return out

    def box(self) -> tuple[np.ndarray, np.ndarray]:
        span = self.cfg.dp_span
        return np.maximum(self.robot.lower, self.q_init - span), np.minimum(self.robot.upper, self.q_init + span)

    def _dp(self) -> np.ndarray | None:
        cfg, kin = self.cfg, self.coarse.kin
        tk = self.t[np.unique(np.round(np.linspace(0, self.N, min(cfg.dp_knots, self.N) + 1)).astype(int))]
        # Keep only DP paths cheaper, in the sweep's own model, than the best start so far; the slack
        # covers the sweep's sampling error (up to ~20 % on short, slow motions).
        bound = np.inf
        if self.best:
            Qb = CubicSpline(self.t[self.idx], self.best[0][2], axis=0)(tk)
            bound = 1.5 * knot_energy(kin, Qb, tk)
        lo, hi = self.box()
        out = dp_sweep(kin, tk, self.path.sample(tk)[0], self.q_init, lo, hi, cfg.dp_step, bound,
                       self.t0 + 0.5 * cfg.time_limit, lambda msg: self.say(f"dp: {msg}"))
        if out is None:
            self.notes.append("dp sweep: time budget reached or no path below the bound")
            return None
        knots, energy = out
        self.say(f"dp: path energy {energy:.4e} J s (sweep model)", force=True)
        return PchipInterpolator(tk, knots, axis=0)(self.t[self.idx])

    # ---- solve ----------------------------------------------------------
    def _polish_start(self, name: str, make: Callable, initial: dict, polished: dict, until: float) -> None:
        P = self.coarse
        Q = make()
        if Q is None:
            return
        Q = np.array(Q[self.idx] if len(Q) == self.N + 1 else Q, float)
        Q[0] = self.q_init
        Q, ok = P.project(Q)
        if not ok or not np.all(np.isfinite(Q)):
            self.notes.append(f"start {name}: could not be projected onto the path")
            return
        initial[name] = P.energy(Q)
        best = min((b[0][1] for b in self.best if not b[0][0]), default=np.inf)
        res = P.polish(Q, self.cfg.polish_iterations, until, lambda s: self.say(f"start {name}: {s}"), tol=1e-8,
                       cutoff=1.5 * best)
        polished[name] = res.energy
        self.say(f"start {name}: {initial[name]:.4e} -> {res.energy:.4e} J s ({res.message})", force=True)
        self.best.append(((P.violation(res.Q) > 1e-9, res.energy), name, res.Q))
        self.best.sort(key=lambda b: b[0])

    def solve(self) -> Motion:
        until = self.t0 + 0.6 * self.cfg.time_limit
        self.say(f"{self.N} steps, redundancy {self.robot.nv - self.robot.m}, time limit {self.cfg.time_limit:g} s",
                 force=True)
        initial: dict[str, float] = {}
        polished: dict[str, float] = {}
        for name, make in self.starts():
            if initial and time.perf_counter() > until:  # the first start always runs
                self.notes.append(f"time limit reached before start {name}")
                break
            try:
                self._polish_start(name, make, initial, polished, until)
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
            if not bad and e <= 1.02 * e0 and len(out) < 3 and all(np.max(np.abs(Q - q)) > 0.05 for _, q in out):
                out.append((name, Q))
        return out

    def _fine(self, initial: dict, polished: dict) -> Motion:
        cfg = self.cfg
        fine = PathProblem(self.robot, self.x_ref, np.full(self.N, cfg.dt))
        results = []
        for name, Qc in self._finalists():
            Q0, ok = fine.project(CubicSpline(self.t[self.idx], Qc, axis=0)(self.t)) if self.k > 1 else (Qc, True)
            if not ok:
                continue
            res = fine.polish(Q0, cfg.polish_iterations, self.deadline, lambda s: self.say(f"full grid: {s}"))
            self.say(f"full grid, start {name}: {res.energy:.4e} J s ({res.message})", force=True)
            results.append(((fine.violation(res.Q) > 1e-9, res.energy), name, res))
        if results:
            _, name, res = min(results, key=lambda r: r[0])
            Q, extra = res.Q, {"full_grid_iterations": res.iterations, "message": res.message}
        else:  # no start survived: fall back on LSV
            Q, name, extra = self._tracked(), "lsv (fallback)", {"message": "no start could be polished"}
        info = {"starts": len(initial), "best_start": name,
                "start_energies": {k: float(v) for k, v in polished.items()},
                "start_initial_energies": {k: float(v) for k, v in initial.items()},
                "coarse_step": float(self.k * cfg.dt), **extra, "limit_violation": fine.violation(Q),
                "optimisation_time_s": time.perf_counter() - self.t0}
        if info["limit_violation"] > 1e-9:
            self.notes.append("no start found a tracking motion inside the joint limits")
        if self.notes:
            info["notes"] = self.notes
        return self._motion(Q, info)

    def _motion(self, Q: np.ndarray, info: dict) -> Motion:
        kin, dt = self.coarse.kin, self.cfg.dt
        qd = np.zeros_like(Q)
        qd[:-1] = np.diff(Q, axis=0) / dt
        sigma = np.array([np.linalg.svd(kin.jac(q), compute_uv=False)[-1] for q in Q])
        x = np.array([self.robot.forward(q) for q in Q])
        low = np.flatnonzero(sigma < self.cfg.singular_threshold)
        when = float(self.t[low[0]]) if low.size else None
        return Motion(self.t, Q, qd, x, self.x_ref, sigma, when is not None, when, info)


# ---- dynamic programming over the self-motion manifold (one degree of redundancy) ----
def null_vector(J: np.ndarray) -> np.ndarray:
    """Unit null vector of an (n-1) x n matrix: the generalised cross product of its rows."""
    n = J.shape[1]
    if n == 3:
        v = np.cross(J[0], J[1])
    else:
        cols = np.array([[c for c in range(n) if c != j] for j in range(n)])
        v = np.linalg.det(np.transpose(J[:, cols], (1, 0, 2))) * (-1.0) ** np.arange(n)
    norm = float(np.linalg.norm(v))
    return v / norm if norm > 1e-12 else np.linalg.svd(J)[2][-1]


def self_motion_nodes(kin: Kinematics, x: np.ndarray, seeds: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                      step: float, cap: int = 5000) -> np.ndarray:
    """Samples, ``step`` apart, of every branch of {q in [lo, hi] : x(q) = x} reached from ``seeds``.

    Each seed is projected onto the manifold; unless it lands on a branch already
    traced, the branch is followed both ways by predictor-corrector continuation
    (step along the null vector of J, Gauss-Newton back) until it closes or leaves the box.
    """
    nodes: list[np.ndarray] = []
    for seed in seeds:
        q0, ok = kin.project(np.clip(seed, lo, hi), x)
        if not ok or np.any(q0 < lo) or np.any(q0 > hi):
            continue
        if nodes and np.min(np.linalg.norm(np.array(nodes) - q0, axis=1)) < 1.5 * step:
            continue
        nodes.append(q0)
        for sign in (1.0, -1.0):
            q, v_prev, closed = q0, None, False
            while len(nodes) < cap:
                v = null_vector(kin.jac(q))
                v = v * (sign if v_prev is None else np.sign(v @ v_prev) or 1.0)
                q1, ok = kin.project(q + step * v, x, iters=8)
                if not ok or np.any(q1 < lo) or np.any(q1 > hi) or np.linalg.norm(q1 - q) > 3 * step:
                    break
                if v_prev is not None and np.linalg.norm(q1 - q0) < 0.75 * step:
                    closed = True
                    break
                nodes.append(q1)
                q, v_prev = q1, v
            if closed:
                break
    return np.array(nodes).reshape(-1, kin.n)


def _transitions(A: np.ndarray, MA: np.ndarray, B: np.ndarray, MB: np.ndarray, h: float, value: np.ndarray,
                 bound: float) -> tuple[np.ndarray, np.ndarray]:
    """Best predecessor and value of every node of B; value inf where every path costs >= bound.

    Transition cost (dq' M_a dq + dq' M_b dq) / (4 h), dq = b - a: constant speed over h,
    mean inertia. Only pairs that can stay under ``bound`` are formed: cost >=
    lambda_min |dq|^2 / (2 h) bounds |dq| (a k-d tree finds those pairs).
    """
    lam = min(np.linalg.eigvalsh(MA)[:, 0].min(), np.linalg.eigvalsh(MB)[:, 0].min())
    radius = np.sqrt(2 * h * bound / max(lam, 1e-12))
    pairs = cKDTree(A).sparse_distance_matrix(cKDTree(B), radius, output_type="ndarray")
    a, b = pairs["i"], pairs["j"]
    dq = B[b] - A[a]
    cost = value[a] + (np.einsum("pi,pij,pj->p", dq, MA[a], dq) + np.einsum("pi,pij,pj->p", dq, MB[b], dq)) / (4 * h)
    best_val, best_parent = np.full(len(B), np.inf), np.zeros(len(B), int)
    order = np.lexsort((cost, b))
    b_sorted = b[order]
    first = order[np.r_[True, b_sorted[1:] != b_sorted[:-1]]] if len(order) else order
    best_val[b[first]], best_parent[b[first]] = cost[first], a[first]
    best_val[best_val >= bound] = np.inf
    return best_parent, best_val


def knot_energy(kin: Kinematics, Q: np.ndarray, tk: np.ndarray) -> float:
    """Energy (J s) of knot configurations Q at times tk under the sweep's constant-speed model."""
    M = [kin.mass(q) for q in Q]
    return float(sum((d @ (M[k] + M[k + 1]) @ d) / (4 * (tk[k + 1] - tk[k])) for k, d in enumerate(np.diff(Q, axis=0))))


def dp_sweep(kin: Kinematics, tk: np.ndarray, xk: np.ndarray, q_init: np.ndarray, lo: np.ndarray, hi: np.ndarray,
             step: float, bound: float = np.inf, deadline: float = np.inf,
             report: Callable[[str], None] | None = None, seeds: int = 12) -> tuple[np.ndarray, float] | None:
    """Shortest path through the self-motion samples at the knots ``tk`` (s), targets ``xk``.

    Layer 0 is q_init; layer k holds the samples of the manifold x(q) = xk[k]
    (:func:`self_motion_nodes`), seeded from the live nodes of layer k-1 and from
    random points of the box. Paths costing ``bound`` (J s) or more are pruned.
    Returns the best knot configurations (K+1, n) and their energy under the
    constant-speed model of :func:`_transitions`, or None (deadline, or all pruned).
    """
    rng = np.random.default_rng(1)
    prev, Mprev, value = q_init[None, :], kin.mass(q_init)[None], np.zeros(1)
    parents, layers = [], [prev]
    for k in range(1, len(tk)):
        live = prev[np.isfinite(value)]
        if time.perf_counter() > deadline or len(live) == 0:
            return None
        seed_pts = np.vstack([live[:: max(1, len(live) // seeds)], rng.uniform(lo, hi, size=(seeds // 3, len(lo)))])
        nodes = self_motion_nodes(kin, xk[k], seed_pts, lo, hi, step)
        if len(nodes) == 0:
            return None
        Mn = np.array([kin.mass(q) for q in nodes])
        alive = np.flatnonzero(np.isfinite(value))
        parent, value = _transitions(prev[alive], Mprev[alive], nodes, Mn, tk[k] - tk[k - 1], value[alive], bound)
        parents.append(alive[parent])
        prev, Mprev = nodes, Mn
        layers.append(nodes)
        if report:
            report(f"knot {k}/{len(tk) - 1}: {len(nodes)} samples, {int(np.isfinite(value).sum())} live")
    if not np.any(np.isfinite(value)):
        return None
    j = int(np.argmin(value))
    path = [layers[-1][j]]
    for k in range(len(layers) - 1, 0, -1):
        j = parents[k - 1][j]
        path.append(layers[k - 1][j])
    return np.array(path[::-1]), float(value.min())
