"""Which collision pairs are near an arm's configuration, and their distances' gradients: the rows of the IK
step's dampers (:mod:`pmke.planners.dampers`) and of the windows' clearance penalty (:mod:`pmke.planners.penalty`).

A tracking loop asks at every IK step, and mostly nothing is near. :class:`NearCache` keeps the distances
last computed, at ``q_ref``; by :meth:`pmke.model.collision.CollisionModel.step_bound` no pair's distance can
have fallen by more than ``B(q_ref, q)`` on the way to ``q`` (m), so where ``d_ref - B(q_ref, q)`` keeps every
pair at or beyond the distance asked about, nothing is near and coal is not called, and where it leaves a few
pairs open only those are asked: the same pairs for less (a distance depends on the configuration alone,
:class:`pmke.model.collision.CollisionModel`, so a skipped query changes no later answer). One bound for all
pairs, ``d_min - max_pairs B``, is tried first: one dot product where the per-pair bound takes several calls.
"""

from __future__ import annotations

import numpy as np

# a query of some pairs costs about 1 us a pair against 21 for all 44 of the Panda's: above this share of
# the pairs, every pair is asked (and those distances bound the next queries)
PARTIAL_SHARE = 0.5
_NONE = np.zeros(0, int)


class NearCache:
    """The distances (m) of every pair at the last model configuration they were computed at (one per tracking
    loop: a cache is state, so threads do not share one)."""

    def __init__(self) -> None:
        self.q_ref: np.ndarray | None = None
        self.d_ref = np.zeros(0)
        self.d_min = np.inf  # the nearest pair's distance at q_ref

    def uncertain(self, cm, qpin: np.ndarray, below: float) -> np.ndarray | None:  # noqa: ANN001
        """The pairs (indices, ascending) that may be nearer than ``below`` at ``qpin``: the others surely are not;
        None where there is no last query to bound from, or where so many may be that a query of every pair
        (which then becomes the last one) costs no more than theirs."""
        if self.q_ref is None or len(self.q_ref) != len(qpin):
            return None
        if self.d_min - cm.worst_step_bound(self.q_ref, qpin) >= below:
            return _NONE
        rows = np.flatnonzero(self.d_ref - cm.step_bound(self.q_ref, qpin) < below)
        return rows if len(rows) <= PARTIAL_SHARE * len(self.d_ref) else None

    def seen(self, qpin: np.ndarray, d: np.ndarray) -> None:
        self.q_ref, self.d_ref = qpin.copy(), d
        self.d_min = float(d.min()) if d.size else np.inf


def near_gradients(model, q: np.ndarray, below: float, cache: NearCache | None = None  # noqa: ANN001
                   ) -> tuple[np.ndarray, np.ndarray]:
    """The distances (m) of the pairs of ``model.collision`` nearer than ``below`` at joints ``q``, and their
    gradients with respect to the joints, (k, nv): a free base's motion with them included. ``cache``: skip
    coal where it shows nothing can be near (fixed bases only: a free base's pose is not the joints')."""
    cm = model.collision
    qpin = model.geometry_configuration(q)
    use = cache is not None and model.free_base is None
    rows = cache.uncertain(cm, qpin, below) if use else None
    if rows is None:
        d = cm.distances(qpin)
        if use:
            cache.seen(qpin, d)
        near = np.flatnonzero(d < below)
        d_near = d[near]
    else:  # only the pairs that may be near are asked; the rest surely are not
        d = cm.distances_of(qpin, rows) if rows.size else np.zeros(0)
        close = d < below
        near, d_near = rows[close], d[close]
    if not near.size:
        return np.zeros(0), np.zeros((0, model.nv))
    A = cm.gradients(qpin, near)
    S = model.geometry_velocity_map(q)
    return d_near, (A if S is None else A @ S)
