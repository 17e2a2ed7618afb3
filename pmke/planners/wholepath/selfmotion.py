"""Dynamic programming over the self-motion manifold (one degree of redundancy).

At each of a few time knots t_k the set {q in box : x(q) = x_ref(t_k)} is a union
of curves (for a 3R planar arm: both elbow branches); :func:`self_motion_nodes`
samples every branch reached from seeds by predictor-corrector continuation, and
:func:`dp_sweep` finds the cheapest path through the samples, layer by layer.
Transitions cost what a constant speed over the knot interval h costs under the
trapezoid rule, ``h/2 (L(a, v) + L(b, v))``, v = (b - a) / h, for a cost whose
rate is ``1/2 v^T W(q) v`` (:class:`pmke.costs.VelocityMetricCost`); for kinetic
energy ``dq^T (M_a + M_b) dq / (4 h)``, J s. GLOBAL uses the answer as one start.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from scipy.spatial import cKDTree

from pmke.costs import VelocityMetricCost
from pmke.model.collision import avoided
from pmke.model.interface import ArmModel, project_with_jacobian
from pmke.planners import clock


def _length(d: np.ndarray) -> float:
    """``np.linalg.norm(d)`` of a contiguous vector (norm copies a strided one first, and may then sum in
    another order): the same sum and square root, without the wrapper."""
    return math.sqrt(d.dot(d))


def null_vector(J: np.ndarray) -> np.ndarray:
    """Unit null vector of an (n-1) x n matrix: the generalised cross product of its rows."""
    n = J.shape[1]
    if n == 3:  # np.cross's products and differences, written out: np.cross costs 50 us a call in overhead
        a, b = J[0], J[1]
        v = np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])
    else:
        cols = np.array([[c for c in range(n) if c != j] for j in range(n)])
        v = np.linalg.det(np.transpose(J[:, cols], (1, 0, 2))) * (-1.0) ** np.arange(n)
    norm = _length(v)
    return v / norm if norm > 1e-12 else np.linalg.svd(J)[2][-1]


def self_motion_nodes(model: ArmModel, x: np.ndarray, seeds: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                      step: float, cap: int = 5000) -> np.ndarray:
    """Samples, ``step`` apart, of every branch of {q in [lo, hi] : x(q) = x} reached from ``seeds``.

    Each seed is projected onto the manifold; unless it lands on a branch already
    traced, the branch is followed both ways by predictor-corrector continuation
    (step along the null vector of J, Gauss-Newton back) until it closes or leaves the box.
    """
    nodes: list[np.ndarray] = []
    for seed in seeds:
        q0, ok, J0 = project_with_jacobian(model, np.clip(seed, lo, hi), x)
        if not ok or np.any(q0 < lo) or np.any(q0 > hi):
            continue
        if nodes and np.min(np.linalg.norm(model.difference(np.array(nodes), q0), axis=1)) < 1.5 * step:
            continue
        nodes.append(q0)
        for sign in (1.0, -1.0):
            q, Jq, v_prev, closed = q0, J0, None, False
            while len(nodes) < cap:  # J at q from its projection where it has it: the same numbers, one pass less
                v = null_vector(model.jacobian(q) if Jq is None else Jq)
                v = v * (sign if v_prev is None else np.sign(v @ v_prev) or 1.0)
                q1, ok, J1 = project_with_jacobian(model, model.integrate(q, step * v), x, iters=8)
                if not ok or np.any(q1 < lo) or np.any(q1 > hi) or _length(model.difference(q, q1)) > 3 * step:
                    break
                if v_prev is not None and _length(model.difference(q0, q1)) < 0.75 * step:
                    closed = True
                    break
                nodes.append(q1)
                q, Jq, v_prev = q1, J1, v
            if closed:
                break
    return np.array(nodes).reshape(-1, model.nv)


def _transitions(A: np.ndarray, MA: np.ndarray, B: np.ndarray, MB: np.ndarray, h: float, value: np.ndarray,
                 bound: float) -> tuple[np.ndarray, np.ndarray]:
    """Best predecessor and value of every node of B; value inf where every path costs >= bound.

    ``MA``, ``MB``: the cost's metric W at the nodes. Transition cost
    (dq' W_a dq + dq' W_b dq) / (4 h), dq = b - a: constant speed over h, trapezoid
    rule. Only pairs that can stay under ``bound`` are formed: cost >=
    lambda_min |dq|^2 / (2 h) bounds |dq| (a k-d tree finds those pairs).
    """
    lam = min(np.linalg.eigvalsh(MA)[:, 0].min(), np.linalg.eigvalsh(MB)[:, 0].min())
    radius = np.sqrt(2 * h * bound / max(lam, 1e-12))
    pairs = cKDTree(A).sparse_distance_matrix(cKDTree(B), radius, output_type="ndarray")
    a, b = pairs["i"], pairs["j"]
    dq = B[b] - A[a]  # the sweep's nodes live on the Euclidean chart (a k-d tree pairs them)
    cost = value[a] + (np.einsum("pi,pij,pj->p", dq, MA[a], dq) + np.einsum("pi,pij,pj->p", dq, MB[b], dq)) / (4 * h)
    best_val, best_parent = np.full(len(B), np.inf), np.zeros(len(B), int)
    order = np.lexsort((cost, b))
    b_sorted = b[order]
    first = order[np.r_[True, b_sorted[1:] != b_sorted[:-1]]] if len(order) else order
    best_val[b[first]], best_parent[b[first]] = cost[first], a[first]
    best_val[best_val >= bound] = np.inf
    return best_parent, best_val


def knot_energy(model: ArmModel, cost: VelocityMetricCost, Q: np.ndarray, tk: np.ndarray) -> float:
    """Cost of knot configurations Q at times tk (s) under the sweep's constant-speed model."""
    W = [cost.metric(model, q) for q in Q]
    steps = model.difference(Q[:-1], Q[1:])
    return float(sum((d @ (W[k] + W[k + 1]) @ d) / (4 * (tk[k + 1] - tk[k])) for k, d in enumerate(steps)))


def clear_nodes(model: ArmModel, nodes: np.ndarray) -> np.ndarray:
    """The nodes clear of every collision pair by the model's margin (all of them without collision geometry):
    a branch blocked by an obstacle is not swept."""
    cm = avoided(model)
    if cm is None or not len(nodes):
        return nodes
    clear = [float(np.min(cm.distances(model.geometry_configuration(q)))) >= cm.margin for q in nodes]
    return nodes[np.array(clear, bool)]


def dp_sweep(model: ArmModel, cost: VelocityMetricCost, tk: np.ndarray, xk: np.ndarray, q_init: np.ndarray,
             lo: np.ndarray, hi: np.ndarray, step: float, bound: float = np.inf, deadline: float = np.inf,
             report: Callable[[str], None] | None = None, seeds: int = 12) -> tuple[np.ndarray, float] | None:
    """Shortest path through the self-motion samples at the knots ``tk`` (s), targets ``xk``.

    Layer 0 is q_init; layer k holds the samples of the manifold x(q) = xk[k]
    (:func:`self_motion_nodes`), seeded from the live nodes of layer k-1 and from
    random points of the box. Paths costing ``bound`` (J s) or more are pruned.
    Returns the best knot configurations (K+1, n) and their energy under the
    constant-speed model of :func:`_transitions`, or None (deadline, or all pruned).
    """
    rng = np.random.default_rng(1)
    prev, Mprev, value = q_init[None, :], cost.metric(model, q_init)[None], np.zeros(1)
    parents, layers = [], [prev]
    for k in range(1, len(tk)):
        live = prev[np.isfinite(value)]
        if clock.now() > deadline or len(live) == 0:
            return None
        seed_pts = np.vstack([live[:: max(1, len(live) // seeds)], rng.uniform(lo, hi, size=(seeds // 3, len(lo)))])
        nodes = clear_nodes(model, self_motion_nodes(model, xk[k], seed_pts, lo, hi, step))
        if len(nodes) == 0:
            return None
        Mn = np.array([cost.metric(model, q) for q in nodes])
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
