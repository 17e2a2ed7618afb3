"""Whole-path optimisation of a cost: the banded problem and its local solver.

Unknowns: the samples q_1..q_N of a motion (q_0 fixed), steps dt_k (s). Problem:

    min  E(Q) = sum_{k=0}^{N-1} S_k(q_k, q_{k+1})      (the cost's unit; J s for kinetic energy)
    s.t. x(q_i) = x_ref_i  (i = 1..N),   lower <= q_i <= upper

with S_k the cost's stage term by the left rule (:func:`pmke.costs.stage`,
qd_k = difference(q_k, q_{k+1}) / dt_k held over step k): exactly the integral
:mod:`pmke.evaluate.metrics` reports. For kinetic energy S_k = 1/(2 dt_k) d_k^T M(q_k) d_k.
Each term couples only q_k and q_{k+1}, so the Hessian is block tridiagonal.

Local solver (:meth:`PathProblem.polish`): Newton on the constraint manifold with
Levenberg-Marquardt damping. Each q_i moves in the null space of its task
Jacobian, q_i + Z_i z_i (Z_i n x r orthonormal, r = n - m), and is projected back
onto x(q) = x_ref_i by Gauss-Newton (the retraction). The quadratic model of E in
z uses the Hessian of the Lagrangian, W = d2E - sum_i lambda_i . d2x(q_i) with
least-squares multipliers lambda_i, reduced to Z: a symmetric (N r) x (N r)
matrix with bandwidth 2r - 1, solved by banded Cholesky in O(N r^3).

Joint limits (positions, speeds and accelerations, the arm at rest before the
first sample and after the last) enter as an exterior quadratic penalty P
(:mod:`pmke.planners.penalty`) that starts a small margin inside each limit,
weighted far above the cost; where a polished motion still breaks a limit the
weight is raised a hundredfold and the polish goes on, up to three times. A motion
that breaks a limit is never reported as converged.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.linalg import solveh_banded

from pmke.costs import Cost, get_cost
from pmke.model.collision import avoided
from pmke.model.interface import ArmModel, project, project_rows
from pmke.planners import clock
from pmke.planners.penalty import ClearancePenalty, EffortPenalty, LimitPenalty

_FD = 1e-6  # finite-difference step for second derivatives, rad
_PENALTY = 100.0  # limit penalty weight in units of the stiffness (cost curvature)/dt of one step
_CLEANUP, _CLEANUPS = 10, 2  # iterations and raises left for a motion at the cap still outside a limit
_RAISES = 3  # times the penalty is raised a hundredfold when a polished motion still breaks a limit


@dataclass
class PolishResult:
    Q: np.ndarray
    energy: float
    iterations: int
    converged: bool
    message: str

    @property
    def timed_out(self) -> bool:
        """Whether the deadline stopped it, whatever else the message says ("limits violated (time limit)")."""
        return "time limit" in self.message


class PathProblem:
    """The whole-path problem on one time grid.

    Args:
        model: the arm.
        x_ref: reference task vectors at the samples, (N+1, m); row 0 is q_0's.
        dts: step lengths, s, (N,).
        cost: the cost minimised (a name or a :class:`~pmke.costs.Cost`).
    """

    def __init__(self, model: ArmModel, x_ref: np.ndarray, dts: np.ndarray,
                 cost: Cost | str = "kinetic_energy") -> None:
        self.model, self.cost = model, get_cost(cost)
        self.x_ref, self.dts = np.asarray(x_ref, float), np.asarray(dts, float)
        self.N, self.n, self.r = len(self.dts), model.nv, model.nv - model.m
        self.limits = LimitPenalty(model, self.dts)  # its weight is set by polish()
        self.effort = EffortPenalty(model, self.dts) if np.isfinite(model.effort_limit).any() else None
        cm = avoided(model)
        self.clearance = self._clearance(cm) if cm is not None else None

    def _clearance(self, collision) -> ClearancePenalty:  # noqa: ANN001
        """Collisions as a penalty at the samples, the base where the model puts it."""
        return ClearancePenalty(self.model, collision)

    # ---- values -----------------------------------------------------
    def energy(self, Q: np.ndarray) -> float:
        """E(Q), in the cost's unit: the smoothed figure the polish minimises, where the cost has one."""
        return self.cost.path_integral(self.model, Q, self.dts, smooth=True)

    def exact_energy(self, Q: np.ndarray) -> float:
        """E(Q) as the results report it (the exact rate, where the polish sees a smoothed one)."""
        return self.cost.path_integral(self.model, Q, self.dts)

    def _penalties(self) -> list:
        return [p for p in (self.limits, self.effort, self.clearance) if p is not None]

    def violation(self, Q: np.ndarray) -> float:
        """Largest excursion past a limit (:meth:`LimitPenalty.violation`, the efforts' relative
        :meth:`EffortPenalty.violation`), or the deepest penetration at a sample (m,
        :meth:`ClearancePenalty.violation`); 0 inside and clear."""
        return max(p.violation(Q) for p in self._penalties())

    def penalty(self, Q: np.ndarray) -> float:
        """The limit penalty P(Q), cost unit (:class:`~pmke.planners.penalty.LimitPenalty`), the efforts' and the
        clearance's."""
        return sum(p.value(Q) for p in self._penalties())

    def project(self, Q: np.ndarray, iters: int = 15) -> tuple[np.ndarray, bool]:
        """Every row 1..N onto its constraint; a failed row retries from the previous row."""
        out = np.array(Q, float)
        out[1:], good = project_rows(self.model, out[1:], self.x_ref[1:], iters)
        ok = True
        for i in np.flatnonzero(~good) + 1:
            out[i], retry = project(self.model, out[i - 1], self.x_ref[i], 2 * iters)
            ok = ok and retry
        return out, ok

    # ---- Newton model -----------------------------------------------
    def _energy_terms(self, Q: np.ndarray):
        """Gradient (N+1, n) and Hessian blocks of E + P: diagonal (N+1, n, n), B_k = d2/dq_{k+1}dq_k (N, n, n)
        and B2_k = d2/dq_{k+2}dq_k (N-1, n, n; the acceleration penalty's).

        The cost's own terms (:meth:`pmke.costs.Cost.path_terms`) and the penalties'; q_0 is fixed, so
        its rows (and B_0) are never read.
        """
        t = self.cost.path_terms(self.model, Q, self.dts)  # costs of the torques: Gauss-Newton blocks
        g, Hd, B, B2 = t.g, t.Hd, t.B, t.B2
        self._penalty_terms(Q, g, Hd, B, B2)
        return g, Hd, B, B2

    def _penalty_terms(self, Q: np.ndarray, g: np.ndarray, Hd: np.ndarray, B: np.ndarray, B2: np.ndarray) -> None:
        self.limits.add_terms(Q, g, Hd, B, B2)
        if self.effort is not None:
            self.effort.add_terms(Q, g, Hd, B, B2)
        if self.clearance is not None:
            self.clearance.add_terms(Q, g, Hd)

    def _reduced_model(self, Q: np.ndarray):
        """Null-space bases Z (N, n, r), reduced gradient (N r,) and banded reduced Hessian."""
        model, n, r = self.model, self.n, self.r
        g, Hd, B, B2 = self._energy_terms(Q)
        J = np.array([model.jacobian(q) for q in Q[1:]])  # (N, m, n)
        U, S, Vt = np.linalg.svd(J)
        Z = Vt[:, n - r:].transpose(0, 2, 1)
        # least-squares multipliers lam = pinv(J^T) g, singular values below 1e-10 of the largest dropped
        inv = np.where(S > 1e-10 * S[:, :1], 1.0 / np.where(S > 0, S, 1.0), 0.0)
        lam = np.einsum("kms,ks,ksn,kn->km", U, inv, Vt[:, : model.m], g[1:])
        # d(J^T lam)/dq by forward differences, one Jacobian per joint per sample
        Jp = np.array([[model.jacobian(model.integrate(q, e)) for e in np.eye(n) * _FD] for q in Q[1:]])
        L = np.einsum("kemi,km->kei", Jp - J[:, None], lam) / _FD
        Hd[1:] -= 0.5 * (L + L.transpose(0, 2, 1))
        gz = np.einsum("kir,ki->kr", Z, g[1:]).ravel()
        Hz = np.einsum("kia,kij,kjb->kab", Z, Hd[1:], Z)
        Hu = np.einsum("kia,kji,kjb->kab", Z[:-1], B[1:], Z[1:])  # upper blocks: q_k rows, q_{k+1} cols
        Hu2 = np.einsum("kia,kji,kjb->kab", Z[:-2], B2[1:], Z[2:])  # q_k rows, q_{k+2} cols
        return Z, gz, _banded(Hz, Hu, Hu2)

    # ---- local solver -----------------------------------------------
    def polish(self, Q: np.ndarray, max_iter: int = 60, deadline: float = np.inf,
               report: Callable[[str], None] | None = None, tol: float = 1e-10,
               abandon: Callable[[int, np.ndarray, float], str | None] | None = None) -> PolishResult:
        """Damped Newton on the constraint manifold from a Q (N+1, n) on the path.

        Minimises F = E + P (:meth:`penalty`), so starts outside the limits are pulled
        back in. Stops when an iteration gains less than ``tol`` (relative), or when
        ``abandon(iteration, Q, E)`` gives a reason (a start not worth finishing): the
        message is then ``abandoned: <reason>``.
        A motion left outside a limit gets the penalty raised (see the module docstring).
        """
        self.limits.weight = _PENALTY * self.cost.stiffness(self.model, Q[0], float(np.mean(self.dts)))
        if self.clearance is not None:  # per m^2 as the limits' per rad^2: a metre of lever
            self.clearance.weight = self.limits.weight
        if self.effort is not None:  # per s of the relative excess: 1 % past a limit weighs like 10 mrad
            self.effort.weight = self.limits.weight / float(np.mean(self.dts))
        total, cleanups = 0, 0
        for _ in range(_RAISES + 1):
            # past the cap, a motion still outside a limit gets _CLEANUP more iterations a raise
            budget = max_iter - total if total < max_iter else _CLEANUP
            cleanups += total >= max_iter
            res = self._polish(Q, budget, deadline, report, tol, abandon)
            total += res.iterations
            Q = res.Q
            if self.violation(Q) <= 1e-9 or res.message == "time limit" or res.message.startswith("abandoned") \
                    or cleanups >= _CLEANUPS:
                break
            # raise only the penalty whose constraint still breaks: raising both stiffens the other for nothing
            if self.limits.violation(Q) > 1e-9:
                self.limits.weight *= 100.0
            if self.clearance is not None and self.clearance.violation(Q) > 1e-9:
                self.clearance.weight *= 100.0
            if self.effort is not None and self.effort.violation(Q) > 1e-9:
                self.effort.weight *= 100.0
        if self.violation(Q) > 1e-9:
            return PolishResult(Q, res.energy, total, False, f"limits violated ({res.message})")
        return PolishResult(Q, res.energy, total, res.converged, res.message)

    def _polish(self, Q: np.ndarray, max_iter: int, deadline: float, report: Callable[[str], None] | None,
                tol: float, abandon: Callable[[int, np.ndarray, float], str | None] | None) -> PolishResult:
        E = self.energy(Q)
        F, mu, it = E + self.penalty(Q), 1e-8, 0
        converged, message = False, "iteration limit"
        last = 0.0  # the previous iteration's duration: no iteration starts that would end past the deadline
        while it < max_iter:
            began = clock.now()
            if began + last > deadline:
                message = "time limit"
                break
            it += 1
            trial = self._damped_step(Q, F, mu, tol)
            last = clock.now() - began
            if trial is None:
                converged, message = True, "converged"
                break
            Q, E, F1, mu = trial
            gain, F = F - F1, F1
            if report:
                report(f"iteration {it}: cost {E:.6e} {self.cost.unit}, limit penalty {F - E:.2e}")
            if gain < tol * F:
                converged, message = True, "converged"
                break
            reason = abandon(it, Q, E) if abandon else None
            if reason:
                message = f"abandoned: {reason}"
                break
        return PolishResult(Q, E, it, converged, message)

    def _damped_step(self, Q: np.ndarray, F: float, mu: float, tol: float):
        """One accepted Levenberg-Marquardt step: (Q, E, F, mu), or None when none gains more than tol F.

        The damping mu (relative to the mean diagonal of the Newton system) grows
        tenfold after a rejected trial or a system that is not positive definite, and
        shrinks fivefold after a very good step. The loop is every problem's; the system
        is its own (:meth:`_newton_solver`).
        """
        solve = self._newton_solver(Q)
        while mu < 1e6:
            out = solve(mu)
            if out is None:  # not positive definite: more damping
                mu *= 10
                continue
            step, pred = out
            if pred <= tol * F:
                return None
            accepted = self._trial(Q, step, F, pred, mu)
            if accepted:
                return accepted
            mu *= 10
        return None

    def _newton_solver(self, Q: np.ndarray) -> Callable[[float], tuple[np.ndarray, float] | None]:
        """``mu -> (step on samples 1..N (N, n), predicted decrease)`` of the reduced Newton system damped by
        mu, or None where it is not positive definite."""
        Z, gz, ab = self._reduced_model(Q)
        scale = float(np.mean(np.abs(ab[-1]))) or 1.0

        def solve(mu: float) -> tuple[np.ndarray, float] | None:
            z = _solve(ab, gz, mu * scale)
            if z is None:
                return None
            pred = -(gz @ z) - 0.5 * z @ _banded_matvec(ab, z)
            return np.einsum("kir,kr->ki", Z, z.reshape(-1, self.r)), pred

        return solve

    def _trial(self, Q: np.ndarray, step: np.ndarray, F: float, pred: float, mu: float):
        """The step (N, n) on samples 1..N, put back on the path: (Q, E, F, mu) when it gains at least a
        tenth of the predicted ``pred`` (mu shrunk fivefold when it gains half), else None."""
        Q1, ok = self.project(self.model.integrate(Q, np.vstack([np.zeros(self.n), step])))
        if not ok:
            return None
        E1 = self.energy(Q1)
        F1 = E1 + self.penalty(Q1)
        rho = (F - F1) / pred
        if rho <= 0.1:
            return None
        return Q1, E1, F1, max(mu / 5, 1e-12) if rho > 0.5 else mu


def _banded(Hz: np.ndarray, Hu: np.ndarray, Hu2: np.ndarray) -> np.ndarray:
    """Upper banded storage (solveh_banded) of a block-pentadiagonal symmetric matrix.

    Hz: diagonal blocks (N, r, r); Hu: first upper blocks (N-1, r, r); Hu2: second upper blocks (N-2, r, r).
    """
    N, r = Hz.shape[:2]
    u = 3 * r - 1
    ab = np.zeros((u + 1, N * r))
    base = np.arange(N) * r
    for a in range(r):
        for b in range(a, r):
            ab[u + a - b, base + b] = Hz[:, a, b]
        for b in range(r):
            ab[u - (r + b - a), base[1:] + b] = Hu[:, a, b]
            if N > 2:
                ab[u - (2 * r + b - a), base[2:] + b] = Hu2[:, a, b]
    return ab


def _banded_matvec(ab: np.ndarray, z: np.ndarray) -> np.ndarray:
    """H z for H in upper banded storage."""
    u = ab.shape[0] - 1
    out = ab[u] * z
    for off in range(1, u + 1):
        band = ab[u - off, off:]
        out[:-off] += band * z[off:]
        out[off:] += band * z[:-off]
    return out


def _solve(ab: np.ndarray, gz: np.ndarray, damping: float) -> np.ndarray | None:
    """z = -(H + damping I)^-1 gz, or None when H + damping I is not positive definite."""
    a = ab.copy()
    a[-1] += damping
    try:
        z = solveh_banded(a, -gz, lower=False, check_finite=False)
    except np.linalg.LinAlgError:
        return None
    return z if np.all(np.isfinite(z)) else None
