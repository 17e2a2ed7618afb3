"""GLOBAL's whole-path problem on a free-floating base: the base pose in the state.

On a free base the end effector's place at sample k depends on the base pose
b_k, and the joints' whole history sets it (the angular-momentum constraint is
not integrable): ``b_{k+1} = Phi(b_k, q_k, q_{k+1})``, the base map of
:class:`~pmke.model.floating.FloatingArm` along the straight joint segment, the very
map the tracking planners integrate. The problem is

    min  E(Q)   s.t.  x(b_k, q_k) = x_ref_k,   b_{k+1} = Phi(b_k, q_k, q_{k+1}),   limits,

b_0 and q_0 given. E depends on the joints alone (``H*`` and ``G`` do not depend
on where the base is), so the cost, the limit penalty and their derivatives are
:class:`~pmke.planners.wholepath.trajopt.PathProblem`'s. The constraints now couple
consecutive samples, so there is no per-sample null space: each Newton step
solves the sparse KKT system in ``y_k = (dq_k, db_k)`` (``db`` a base pose's
tangent, ``pin.integrate``'s local twist),

    [W + damping   A^T] [y ]   [-g]
    [A             0  ] [nu] = [ 0],

A banded: path rows ``[Jq_k  Jb_k]`` (Pinocchio's frame Jacobian), base rows
``db_k - Ab db_{k-1} - Aa dq_{k-1} - Aq dq_k`` (the base map's exact
derivatives). W is the Hessian of the Lagrangian, with least-squares
multipliers: the cost's, the path constraints' curvature, and the base rows'
read as two constraints with the same feasible set, the centre of mass held
(its curvature from Pinocchio's centre-of-mass Jacobian, differenced) and the
rotation's map (its curvature from ``d(G^T z)/dq``, exact but for terms a
step's length smaller; SO(3)'s composition terms are left out too). The
damping is Levenberg-Marquardt on the joints; a step whose curvature
``y^T (W + damping) y`` is not positive is taken as a saddle and damped more. Each accepted step is put back on the
constraints by a forward pass: sample by sample, the base integrated from the
previous sample and the joints projected onto the path by Gauss-Newton, so
every iterate is a motion the base map and the path agree on.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from scipy import sparse
from scipy.sparse.linalg import splu

from pmke.costs import Cost
from pmke.model.floating import SEGMENT_QUADRATURE, FloatingArm
from pmke.model.interface import project
from pmke.model.robot import frame_jacobian
from pmke.planners.penalty import ClearancePenalty
from pmke.planners.wholepath.trajopt import PathProblem

_FD = 1e-6  # rad: finite-difference step of the base rows' second derivatives


class FloatingPathProblem(PathProblem):
    """The whole-path problem on a free base (see the module docstring); ``b0`` the base pose at q_0."""

    def __init__(self, model: FloatingArm, x_ref: np.ndarray, dts: np.ndarray, cost: Cost | str,
                 b0: np.ndarray) -> None:
        super().__init__(model, x_ref, dts, cost)
        self.b0, self.nb = np.array(b0, float), model.nb
        self._cache: tuple[bytes, np.ndarray] | None = None

    def _clearance(self, collision) -> ClearancePenalty:  # noqa: ANN001
        """Each sample's clearance where its own base is (its pose is in the state), over its (dq, db) in the
        Newton step (:meth:`_kkt`)."""
        return ClearancePenalty(self.model, collision, bases=self.bases)

    def _penalty_terms(self, Q: np.ndarray, g: np.ndarray, Hd: np.ndarray, B: np.ndarray, B2: np.ndarray) -> None:
        self.limits.add_terms(Q, g, Hd, B, B2)  # the clearance's terms involve the base: _kkt adds them
        if self.effort is not None:
            self.effort.add_terms(Q, g, Hd, B, B2)

    # ---- the base along a motion ---------------------------------------
    def bases(self, Q: np.ndarray) -> np.ndarray:
        """The base pose at every sample of Q (N+1, nqb), integrated along the motion from b_0."""
        key = np.asarray(Q, float).tobytes()
        if self._cache is None or self._cache[0] != key:
            base = [self.b0]
            for k in range(1, len(Q)):
                base.append(self.model.base_from(base[-1], Q[k - 1], Q[k]))
            self._cache = (key, np.array(base))
        return self._cache[1]

    def project(self, Q: np.ndarray, iters: int = 15) -> tuple[np.ndarray, bool]:
        """The forward pass: sample k onto x_ref_k with the base integrated from sample k-1 (a failed sample
        retries from the previous one). Returns the motion and whether every sample reached its point."""
        out, base = np.array(Q, float), [self.b0]
        approximate = self.model.approximate()  # J* converges all the same; the exact one is costlier
        for k in range(1, len(out)):
            model = approximate.moved(out[k - 1], base[-1])  # sample k's base from sample k-1's
            q, ok = project(model, out[k], self.x_ref[k], iters)
            if not ok:
                q, ok = project(model, out[k - 1], self.x_ref[k], 2 * iters)
            if not ok:
                return out, False
            out[k] = q
            base.append(model.base_at(q))
        self._cache = (out.tobytes(), np.array(base))
        return out, True

    def samples(self, Q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Task vectors, smallest singular values of J*, base poses and base twists (own frame, ``G(q) qd``)
        at every sample of a motion Q with joint speeds qd."""
        model, base = self.model, self.bases(Q)
        x, sigma, twist = [], [], []
        for b, q, v in zip(base, Q, qd, strict=True):
            J6, placement = self._frame(b, q)
            G = model.base_velocity_map(q)
            x.append(model.task_vector(placement))
            sigma.append(np.linalg.svd(J6[:, self.nb:] + J6[:, : self.nb] @ G, compute_uv=False)[-1])
            twist.append(G @ v)
        return np.array(x), np.array(sigma), base, np.array(twist)

    def _frame(self, b: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, pin.SE3]:
        """The task rows of the end effector's frame Jacobian (base columns first) and its placement."""
        m = self.model
        J6, placement = frame_jacobian(m.fmodel, m.fdata, m.full(b, q), m.fee)
        return (J6[: m.m] if m.m < 6 else J6), placement

    # ---- the Newton step -------------------------------------------------
    def _kkt(self, Q: np.ndarray):
        """W (sparse), A (sparse), the gradient g over y and the mean joint diagonal of W."""
        N, n, nb, m = self.N, self.n, self.nb, self.model.m
        s = n + nb
        g, Hd, B, B2 = self._energy_terms(Q)
        base = self.bases(Q)
        Jp = np.array([self._frame(base[k], Q[k])[0] for k in range(1, N + 1)])  # (N, m, nb + n)
        Jp = np.concatenate([Jp[:, :, nb:], Jp[:, :, :nb]], axis=2)  # joints first, as in y
        D = [self.model.base_map_jacobians(base[k], Q[k], Q[k + 1]) for k in range(N)]
        Ab, Aa, Aq = (np.array(x) for x in zip(*D, strict=True))
        A = _constraints(Jp, Ab, Aa, Aq, n, nb, m)
        gy = np.zeros((N, s))
        gy[:, :n] = g[1:]
        clear = np.zeros((N, s, s))
        if self.clearance is not None:
            self.clearance.add_terms_full(Q, gy, clear)
        gy = gy.ravel()
        mu = _least_squares_multipliers(A, gy)
        mu = mu.reshape(N, m + nb)
        diag = self._path_curvature(Q, base, mu[:, :m])
        diag[:, :n, :n] += Hd[1:]
        com, nu_turn = self._com_curvature(Q, base, mu[:, m:])
        diag += com + clear
        turn = self._turn_curvature(Q, nu_turn)  # (N, 2n, 2n) over (q_k, q_{k+1})
        diag[:, :n, :n] += turn[:, n:, n:]
        diag[:-1, :n, :n] += turn[1:, :n, :n]
        B[1:] += turn[1:, n:, :n]
        W = _block_matrix(N, s, [(diag, 0)] + [(_pad(B[1:], s), 1)] * (N > 1) + [(_pad(B2[1:], s), 2)] * (N > 2))
        scale = float(np.mean(np.abs(np.einsum("kii->ki", Hd[1:])))) or 1.0
        return W, A, gy, scale

    def _curvature(self, jacobian, b: np.ndarray, q: np.ndarray, lam: np.ndarray) -> np.ndarray:
        """``d2(lam . f(b, q))/dy^2`` (s, s) for the y of one sample (joints first), from forward differences
        of ``jacobian(b, q)`` (f's Jacobian, base columns first in the local twist), symmetrised. A base
        step ``e`` moves the base by ``pin.integrate``; its columns are read back in b's tangent
        (``pin.dIntegrate``)."""
        root, nb = self.model.root, self.nb

        def gradient(b1: np.ndarray, q1: np.ndarray, e: np.ndarray | None = None) -> np.ndarray:
            J = jacobian(b1, q1)
            Jb = J[:, :nb] if e is None else J[:, :nb] @ pin.dIntegrate(root, b, e, pin.ArgumentPosition.ARG1)
            return np.concatenate([J[:, nb:], Jb], axis=1).T @ lam

        cols = [gradient(b, q + e) for e in np.eye(self.n) * _FD]
        cols += [gradient(pin.integrate(root, b, e), q, e) for e in np.eye(nb) * _FD]
        H = (np.array(cols) - gradient(b, q)) / _FD
        return 0.5 * (H + H.T)

    def _path_curvature(self, Q: np.ndarray, base: np.ndarray, lam: np.ndarray) -> np.ndarray:
        """d2(lam_k . x(b_k, q_k))/dy_k^2 (N, s, s): the path constraints' curvature."""
        jacobian = lambda b, q: self._frame(b, q)[0]  # noqa: E731
        return np.array([self._curvature(jacobian, base[k], Q[k], lam[k - 1]) for k in range(1, self.N + 1)])

    def _com_curvature(self, Q: np.ndarray, base: np.ndarray, nu: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The base rows' curvature at each sample's own (dq, db), and the multipliers of the rotation alone.

        A base row's translation part is ``R^T dc + [c]x (rotation row)`` (c the centre of mass: in the
        base frame ``c``, in the world ``c_w``), so the same constraints read: the centre of mass held,
        with multiplier ``R nu_lin``, and the rotation's map, with ``nu_rot + [c]x^T nu_lin``. Returns
        ``d2((R nu_lin) . c_w)/dy^2`` (N, s, s; forward differences of Pinocchio's centre-of-mass
        Jacobian) and those rotation multipliers (N, nb, zero in the translation).
        """
        model, nb = self.model, self.nb
        planar = model.base_spec.kind == "planar"
        t = 2 if planar else 3  # translation rows
        fm, fd = model.fmodel, model.fdata
        jacobian = lambda b, q: pin.jacobianCenterOfMass(fm, fd, model.full(b, q))[:t]  # noqa: E731
        out, turn = np.empty((self.N, self.n + nb, self.n + nb)), np.zeros((self.N, nb))
        for k in range(self.N):
            b, q = base[k + 1], Q[k + 1]
            c = pin.centerOfMass(fm, fd, model.full(pin.neutral(model.root), q))
            if planar:
                R, cross, rot = np.array([[b[2], -b[3]], [b[3], b[2]]]), np.array([[c[1]], [-c[0]]]), slice(2, 3)
            else:
                R, cross, rot = pin.Quaternion(b[3:7]).toRotationMatrix(), pin.skew(c), slice(3, 6)
            turn[k, rot] = nu[k, rot] + cross.T @ nu[k, :t]
            out[k] = self._curvature(jacobian, b, q, R @ nu[k, :t])
        return out, turn

    def _turn_curvature(self, Q: np.ndarray, nu: np.ndarray) -> np.ndarray:
        """The base rotation's share of the base map's curvature, ``-d2(nu_k . tau_k)/d(q_k, q_{k+1})^2``
        (N, 2n, 2n), with ``tau_k = int_0^1 G(q_k + s d) d ds`` (d = q_{k+1} - q_k, Gauss-Legendre).

        Its bilinear part ``sum_i w_i dd^T M_i dp_i``, ``M_i = d(G^T z)/dq`` at the Gauss point (exact,
        :meth:`~pmke.model.floating.FloatingArm.base_map_derivatives`), ``dp_i = (1 - s_i) dq_k + s_i dq_{k+1}``;
        the terms in ``d2G d`` are a step's length smaller and left out, as are SO(3)'s composition
        terms. ``nu``: the rotation's multipliers (:meth:`_com_curvature`).
        """
        model, n, N = self.model, self.n, self.N
        eye = np.eye(n)
        D = np.hstack([-eye, eye])
        out = np.zeros((N, 2 * n, 2 * n))
        for k in range(N):
            z = nu[k]  # the rotation's multipliers (zero in the translation)
            d = Q[k + 1] - Q[k]
            for sk, wk in zip(*SEGMENT_QUADRATURE, strict=True):
                s = (sk + 1) / 2
                M = model.base_map_derivatives(Q[k] + s * d, d, z)[1]
                X = wk * D.T @ M @ np.hstack([(1 - s) * eye, s * eye])
                out[k] -= 0.5 * (X + X.T)
        return out

    def _newton_solver(self, Q: np.ndarray):
        """As :meth:`PathProblem._newton_solver`, from the KKT system over joints and base (the joints' part of
        the step; None where the system is singular or a saddle)."""
        N, n, s = self.N, self.n, self.n + self.nb
        W, A, gy, scale = self._kkt(Q)
        nc = A.shape[0]
        joints = (np.arange(N)[:, None] * s + np.arange(n)).ravel()
        rhs = np.concatenate([-gy, np.zeros(nc)])

        def solve(mu: float) -> tuple[np.ndarray, float] | None:
            damp = sparse.coo_matrix((np.full(len(joints), mu * scale), (joints, joints)), shape=W.shape)
            K = sparse.bmat([[W + damp, A.T], [A, None]], format="csc")
            try:
                y = splu(K).solve(rhs)[: len(gy)]
            except RuntimeError:  # singular
                return None
            Wy = W @ y
            if not np.all(np.isfinite(y)) or y @ Wy + mu * scale * y[joints] @ y[joints] <= 0:
                return None  # a saddle: damp more
            return y.reshape(N, s)[:, :n], -(gy @ y) - 0.5 * y @ Wy

        return solve


def _least_squares_multipliers(A: sparse.csr_matrix, g: np.ndarray) -> np.ndarray:
    """mu minimising |g + A^T mu|; at an exactly singular J* (A A^T singular) with a 1e-10 relative ridge,
    as the fixed-base problem drops such singular values."""
    AA = (A @ A.T).tocsc()
    try:
        return splu(AA).solve(-(A @ g))
    except RuntimeError:
        ridge = 1e-10 * float(np.max(np.abs(AA.diagonal()))) or 1e-10
        return splu((AA + ridge * sparse.identity(AA.shape[0])).tocsc()).solve(-(A @ g))


def _pad(blocks: np.ndarray, s: int) -> np.ndarray:
    """Joint blocks (K, n, n) as y blocks (K, s, s), zero in the base rows and columns."""
    out = np.zeros((len(blocks), s, s))
    n = blocks.shape[1]
    out[:, :n, :n] = blocks
    return out


def _sparse(shape: tuple[int, int], placed: list[tuple[np.ndarray, np.ndarray, np.ndarray]]) -> sparse.csr_matrix:
    """A sparse matrix of dense blocks: each ``(r0, c0, blocks)`` puts blocks[k] (a, b) with its first entry
    at (r0[k], c0[k])."""
    rows, cols, vals = [], [], []
    for r0, c0, blocks in placed:
        i, j = np.meshgrid(np.arange(blocks.shape[1]), np.arange(blocks.shape[2]), indexing="ij")
        rows.append((r0[:, None, None] + i).ravel())
        cols.append((c0[:, None, None] + j).ravel())
        vals.append(np.asarray(blocks).ravel())
    return sparse.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape).tocsr()


def _block_matrix(N: int, s: int, bands: list[tuple[np.ndarray, int]]) -> sparse.csr_matrix:
    """Symmetric sparse matrix of N x N blocks s x s: ``(blocks, j)`` puts blocks[k] at block (k + j, k)
    and its transpose at (k, k + j); j = 0 is the diagonal."""
    placed = []
    for blocks, off in bands:
        k = np.arange(len(blocks)) * s
        placed.append((k + off * s, k, blocks))
        if off:
            placed.append((k, k + off * s, blocks.transpose(0, 2, 1)))
    return _sparse((N * s, N * s), placed)


def _constraints(Jp: np.ndarray, Ab: np.ndarray, Aa: np.ndarray, Aq: np.ndarray, n: int, nb: int, m: int
                 ) -> sparse.csr_matrix:
    """The KKT system's constraint rows over y (see the module docstring): per sample k = 1..N, m path rows
    then nb base rows."""
    N, s, c = len(Jp), n + nb, m + nb
    k = np.arange(N)
    return _sparse((N * c, N * s), [
        (k * c, k * s, Jp),  # path rows of sample k+1 over its (dq, db)
        (k * c + m, k * s + n, np.broadcast_to(np.eye(nb), (N, nb, nb))),
        (k * c + m, k * s, -Aq),  # the segment into sample k+1, in its end's joints
        (k[1:] * c + m, k[:-1] * s + n, -Ab[1:]),
        (k[1:] * c + m, k[:-1] * s, -Aa[1:]),
    ])
