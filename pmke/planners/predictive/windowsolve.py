"""A structured solver for the PMKE window, eq. (4): SQP on the constraint manifold.

Each iteration linearises the task constraints at every sample, ``A_k dq_k = e_k``
(``A_k = -de_k/dq_k``, ``e_k`` the task error, m), and splits each sample's step
into a range part and a null-space part,

    dq_k = A_k^+ e_k + Z_k z_k        (Z_k: n x r orthonormal basis of ker A_k),

so the linearised constraints hold whatever ``z``. The cost's quadratic model has
a block-tridiagonal Hessian H (each stage couples two samples); the reduced
system ``(Z' H Z) z = -Z' (g + H R)`` has size h r, tiny beside SLSQP's dense
quasi-Newton QP. H is the Hessian of the Lagrangian: the cost's exact Hessian
plus the constraints' curvature weighted by least-squares multipliers, so the
iteration is Newton's and converges quadratically from PMKE's warm starts; it
stops on the KKT conditions, not on a guess of the cost's tolerance. Steps are
accepted on the l1 merit ``E + rho |e|_1`` (rho above the multipliers).

The joint limits are not in this solver: :class:`~pmke.planners.predictive.planner.PMKE`
checks its answer against them and falls back to SLSQP with bounds when one
would be broken.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pmke.linalg import full_svd, solve_vector, try_cholesky
from pmke.planners.predictive.splinecost import spline_terms
from pmke.planners.predictive.window import MIDPOINT, WindowProblem


@dataclass
class WindowSolution:
    """What a window solve returns (the fields of scipy's OptimizeResult that PMKE reads)."""

    x: np.ndarray
    success: bool
    message: str
    nit: int
    fun: float


_FD = 1e-7  # finite-difference step for the constraints' curvature, rad


class _Point:
    """The window's configurations with their constraints, cost terms and null-space bases."""

    def __init__(self, problem: WindowProblem, Q: np.ndarray) -> None:
        p, h, n = problem, problem.h, problem.n
        self.Q = Q
        cons = [p.knot_constraint(k, Q[k + 1]) for k in range(h)]
        self.e = np.array([c[0] for c in cons])
        self.A = [-c[1] for c in cons]
        # E, g (h+1, n) and the Hessian: blocks Hd (h+1, n, n), Hl[k] = d2E / dq_{k+1} dq_k, H2[k] = d2E /
        # dq_{k+2} dq_k (costs of the torques), or a dense Hfull (h n, h n) of the unknowns in their place
        self.Hfull: np.ndarray | None = None
        self._cost_terms(p, Q)
        if p.speed_weight:
            self._speed_terms(p, Q)
        if p.clearance is not None:  # the clearance penalty (window.py), its Gauss-Newton blocks
            Hc = np.zeros((h + 1, n, n))
            self.E += p.clearance_terms(Q, self.g, Hc)
            if self.Hfull is None:
                self.Hd += Hc
            else:
                for k in range(h):
                    self.Hfull[k * n:(k + 1) * n, k * n:(k + 1) * n] += Hc[k + 1]

    def _cost_terms(self, p: WindowProblem, Q: np.ndarray) -> None:
        n = p.n
        if p.on_spline:
            self.E, self.g, H = spline_terms(p.cost, p.robot, Q, p.spans, p.ends["v_before"], p.a0)
            self.Hd = self.Hl = self.H2 = None
            self.Hfull = H[n:, n:].copy()
            return
        t = p.cost.path_terms(p.robot, Q, p.spans, MIDPOINT, batched=False, **p.ends)  # costs of the torques: G-N
        self.E, self.g, self.Hd, self.Hl, self.H2 = t.value, t.g, t.Hd, t.B, t.B2

    def _speed_terms(self, p: WindowProblem, Q: np.ndarray) -> None:
        """Add the window's speed term (:meth:`WindowProblem.speed_terms`) and its Hessian."""
        value, g = p.speed_terms(Q)
        self.E, self.g = self.E + value, self.g + g
        n, eye = p.n, np.eye(p.n)
        for k, c in enumerate(p.speed_hessian_weights()):  # span k joins samples k and k+1
            if self.Hfull is None:
                self.Hd[k] = self.Hd[k] + c * eye
                self.Hd[k + 1] = self.Hd[k + 1] + c * eye
                self.Hl[k] = self.Hl[k] - c * eye
                continue
            b = slice(k * n, (k + 1) * n)  # sample k+1 among the unknowns
            self.Hfull[b, b] += c * eye
            if k:
                a = slice((k - 1) * n, k * n)
                self.Hfull[a, a] += c * eye
                self.Hfull[a, b] -= c * eye
                self.Hfull[b, a] -= c * eye

    def violation(self) -> float:
        return float(np.max(np.abs(self.e)))


def _assemble(problem: WindowProblem, pt: _Point):
    """Range steps R, null-space bases Zf (block diagonal), the cost's Hessian H, the constraints'
    curvature C (least-squares multipliers, finite differences of ``A_k' nu_k``) and the SVDs of A_k."""
    h, n = problem.h, problem.n
    r = n - problem.robot.m
    dense = pt.Hfull is not None  # a dense Hessian stands in for the blocks
    H = pt.Hfull.copy() if dense else np.zeros((h * n, h * n))  # unknowns q_1..q_h; q_0 fixed
    C = np.zeros((h * n, h * n))
    Zf = np.zeros((h * n, h * r))
    R = np.empty(h * n)
    svds = [full_svd(A) for A in pt.A]
    for k, (A, (U, s, Vt)) in enumerate(zip(pt.A, svds, strict=True)):
        m = len(s)
        rows = slice(k * n, (k + 1) * n)
        R[rows] = Vt[:m].T @ ((U.T @ pt.e[k]) / s)
        Zf[rows, k * r:(k + 1) * r] = Vt[m:].T
        nu = U @ ((Vt[:m] @ pt.g[k + 1]) / s)  # A' nu = g in the least-squares sense
        base, q = A.T @ nu, pt.Q[k + 1]
        curv = np.array([base + problem.knot_constraint(k, problem.robot.integrate(q, d))[1].T @ nu
                         for d in np.eye(n) * _FD]) / _FD
        C[rows, rows] = 0.5 * (curv + curv.T)
        if dense:
            continue
        H[rows, rows] = pt.Hd[k + 1]
        if k:
            H[rows, (k - 1) * n:k * n] = pt.Hl[k]
            H[(k - 1) * n:k * n, rows] = pt.Hl[k].T
        if k > 1:
            H[rows, (k - 2) * n:(k - 1) * n] = pt.H2[k - 1]
            H[(k - 2) * n:(k - 1) * n, rows] = pt.H2[k - 1].T
    return R, Zf, H, C, svds


_MAX_STEP = 0.5  # rad: a longer null-space step is damped (a trust region)


def _reduced_solve(Zf: np.ndarray, Hk: np.ndarray, g: np.ndarray, R: np.ndarray,
                   dampings: tuple[float, ...]) -> np.ndarray | None:
    """z of ``(Z' Hk Z + d I) z = -Z' (g + Hk R)`` for the first damping d that is positive
    definite and gives a step of at most _MAX_STEP (the last damping's step in any case)."""
    Hz = Zf.T @ Hk @ Zf
    rhs = -Zf.T @ (g + Hk @ R)
    scale = float(np.mean(np.abs(np.diag(Hz)))) or 1.0
    for d in dampings:
        L = try_cholesky(Hz + d * scale * np.eye(len(Hz)))
        if L is None:  # not positive definite: damp more
            continue
        z = solve_vector(L.T, solve_vector(L, rhs))
        if np.linalg.norm(z) <= _MAX_STEP or d == dampings[-1]:
            return z
    return None


def _reduced_step(problem: WindowProblem, pt: _Point) -> tuple[np.ndarray, float, float]:
    """(dq for the unknowns (h, n), predicted decrease of E, largest multiplier) of one SQP step.

    The Hessian is the Lagrangian's; where it is not positive definite on the null
    spaces (a fast window far from its optimum), it is damped, Levenberg-Marquardt
    fashion, until it is.
    """
    h, n = problem.h, problem.n
    R, Zf, H, C, svds = _assemble(problem, pt)
    H = H + C
    g = pt.g[1:].ravel()
    z = _reduced_solve(Zf, H, g, R, (0.0, 1e-6, 1e-3, 1e-2, 0.1, 1.0, 10.0, 100.0))
    dq = R + Zf @ (z if z is not None else 0.0)
    grad = g + H @ dq  # = sum A_k' nu_k at the QP's solution: its multipliers set the merit's weight
    lam = max(float(np.max(np.abs(U @ ((Vt[: len(s)] @ grad[k * n:(k + 1) * n]) / s))))
              for k, (U, s, Vt) in enumerate(svds))
    decrease = -(g @ dq + 0.5 * dq @ H @ dq)
    return dq.reshape(h, n), float(decrease), lam


def solve_window(problem: WindowProblem, z0: np.ndarray, max_iter: int = 50, tol: float = 1e-9,
                 feasibility: float = 1e-11) -> WindowSolution:
    """Eq. (4) from ``z0`` (the unknowns q_1..q_h stacked): SQP on the constraint manifold.

    Converged when every task error is below ``feasibility`` (m or rad) and the reduced
    Newton step would lower the window cost by less than ``tol`` relative, or after a
    full step that small (the error left is of the order of its square).
    """
    p = problem
    model = p.robot
    pt = _Point(p, p.configurations(np.asarray(z0, float)))
    rho = 0.0
    for it in range(1, max_iter + 1):
        dq, decrease, lam = _reduced_step(p, pt)
        small = decrease <= tol * max(pt.E, 1e-300)
        if small and pt.violation() < feasibility and np.max(np.abs(dq)) < 1e-12:
            return WindowSolution(pt.Q[1:].ravel(), True, "converged", it - 1, pt.E)
        rho = max(rho, 2.0 * lam + 1e-12)
        merit = pt.E + rho * np.sum(np.abs(pt.e))
        step, accepted = 1.0, None
        while step > 1e-4:
            Q1 = pt.Q.copy()
            Q1[1:] = model.integrate(pt.Q[1:], step * dq)
            trial = _Point(p, Q1)
            if trial.E + rho * np.sum(np.abs(trial.e)) <= merit - 1e-4 * step * max(decrease, 0.0) \
                    or step * np.max(np.abs(dq)) < 1e-12:
                accepted = trial
                break
            step *= 0.5
        if accepted is None:
            ok = pt.violation() < 1e-9
            return WindowSolution(pt.Q[1:].ravel(), ok, "no descent along the step", it, pt.E)
        pt = accepted
        if small and step == 1.0 and pt.violation() < feasibility:
            # Newton converges quadratically: after a step this small what is left is of its square
            return WindowSolution(pt.Q[1:].ravel(), True, "converged", it, pt.E)
    ok = pt.violation() < 1e-9
    return WindowSolution(pt.Q[1:].ravel(), ok, "iteration limit", max_iter, pt.E)
