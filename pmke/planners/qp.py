"""The IK step's small QP's: ``argmin 1/2 x'Hx + f'x`` over a box and blocks of rows, solved by daqp.

daqp is a dual active-set solver for small dense problems; a block's rows are equalities, two-sided
inequalities or soft inequalities (their violation weighed far above the objective, so where nothing
meets them the answer comes as near to them as the rest allows). Used by the collision dampers
(:mod:`pmke.planners.dampers`) and the effort limits (:mod:`pmke.planners.effort`).
"""

from __future__ import annotations

from typing import NamedTuple

import daqp
import numpy as np

INF = 1e30  # daqp's infinity
_SENSE = {"inequality": 0, "equality": 5, "soft": 8}


class Rows(NamedTuple):
    """``lower <= A x <= upper``, of one ``kind``: ``inequality``, ``equality`` (lower = upper) or ``soft``."""

    A: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    kind: str = "inequality"


def equal(A: np.ndarray, b: np.ndarray) -> Rows:
    """``A x = b``."""
    return Rows(A, b, b, "equality")


def at_least(A: np.ndarray, b: np.ndarray, soft: bool = False) -> Rows:
    """``A x >= b`` (soft: as near as the rest allows)."""
    return Rows(A, b, np.full(len(b), INF), "soft" if soft else "inequality")


def unit_scaled(W: np.ndarray) -> np.ndarray:
    """``W`` scaled to a unit mean diagonal: the same minimiser, numbers near 1 whatever the arm's inertia units."""
    # trace / n is np.mean(np.diag(W)) to the bit (the same sum over the diagonal), without mean's wrapper
    return W / (W.trace() / len(W))


def step_metric(W: np.ndarray | None, dq0: np.ndarray | None, n: int) -> tuple[np.ndarray, np.ndarray]:
    """The IK step's objective ``(dq - d0)' Wn (dq - d0)`` as the QP's take it: ``Wn`` the step's metric scaled to a
    unit mean diagonal (the identity without one) and ``d0`` the secondary step (zeros without one)."""
    return (np.eye(n) if W is None else unit_scaled(W)), (np.zeros(n) if dq0 is None else dq0)


def solve_qp(H: np.ndarray, f: np.ndarray, lo: np.ndarray, hi: np.ndarray, *blocks: Rows) -> np.ndarray | None:
    """``argmin 1/2 x'Hx + f'x`` under ``lo <= x <= hi`` and every block's rows; None if daqp finds none."""
    sense = np.zeros(len(lo) + sum(len(r.lower) for r in blocks), dtype=np.int32)
    at = len(lo)
    for r in blocks:
        sense[at: at + len(r.lower)] = _SENSE[r.kind]
        at += len(r.lower)
    x, _, flag, _ = daqp.solve(np.ascontiguousarray(H), np.ascontiguousarray(f),
                               np.ascontiguousarray(np.vstack([r.A for r in blocks])),
                               np.concatenate([hi, *(r.upper for r in blocks)]),
                               np.concatenate([lo, *(r.lower for r in blocks)]), sense, rho_soft=1e-8)
    return np.array(x) if flag >= 1 and np.all(np.isfinite(x)) else None
