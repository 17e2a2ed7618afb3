"""A motion's clearance: every collision pair's signed distance at its samples, and between them.

At every sample every pair's distance is computed by coal; between two samples the step bound of
:meth:`pmke.model.collision.CollisionModel.step_bound` shows most pairs clear, and the rest have their
step bisected. The verdict (:mod:`pmke.evaluate`) reads the minimum, its pair and time, and the first
contact.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from pmke.model.collision import CollisionModel

MAX_BISECTIONS = 8  # a step is split at most into 2^8 pieces before its ends' distances are trusted


@dataclass
class Clearance:
    """What :func:`clearance` finds along a motion: the smallest signed distance (m), its pair and time (s),
    the first contact (distance below 0: its time and pair, and the motion's deepest penetration, m) or None,
    and the per-sample minimum (m)."""

    min_distance: float
    pair: tuple[str, str]
    time: float
    series: np.ndarray
    contact: tuple[float, tuple[str, str], float] | None = None
    pairs: int = 0

    def as_dict(self) -> dict:
        out = {"min_distance": self.min_distance, "min_distance_pair": list(self.pair),
               "min_distance_time": self.time, "collision_pairs": self.pairs}
        if self.contact is not None:
            when, pair, depth = self.contact
            out["collision"] = {"time": when, "pair": list(pair), "depth": depth}
        return out


def clearance(cm: CollisionModel, configs: np.ndarray, t: np.ndarray) -> Clearance:
    """The signed distances along a motion given as model configurations ``configs`` (K, nq) at times ``t``.

    At every sample every pair's distance is computed; between two samples a pair is safe when
    ``d_0 + d_1 > B``, ``B`` the bound of :meth:`CollisionModel.step_bound` on how much the distance can
    fall in between (both distances can fall at most by ``B`` together, so the minimum on the way is at
    least ``(d_0 + d_1 - B) / 2``); a pair not shown safe has its step bisected (Pinocchio's interpolation),
    up to :data:`MAX_BISECTIONS` times, and the distances met on the way count as the motion's own.
    """
    D = np.array([cm.distances(c) for c in configs])
    series = D.min(axis=1)
    best = (float(series.min()), int(np.argmin(series)))
    k_best = int(np.argmin(D[best[1]]))
    found: list[tuple[float, float, int]] = []  # (time, distance, pair) of distances found between samples
    for i in range(len(configs) - 1):
        bound = cm.step_bound(configs[i], configs[i + 1])
        # a pair already touching at an end is a contact found: no need to look between
        unsure = np.flatnonzero((D[i] + D[i + 1] <= bound) & (D[i] >= 0) & (D[i + 1] >= 0))
        if unsure.size:
            _bisect(cm, configs[i], configs[i + 1], t[i], t[i + 1], D[i], D[i + 1], bound, unsure, 0, found)
    for when, d, k in found:
        if d < best[0]:
            best, k_best = (d, -1), k
            best_time = when
    time_of_min = float(t[best[1]]) if best[1] >= 0 else best_time
    contacts = [(float(t[i]), float(D[i, k]), int(k)) for i, k in zip(*np.nonzero(D < 0), strict=True)]
    contacts += [c for c in found if c[1] < 0]
    contact = None
    if contacts:  # the first contact's time and pair, the deepest penetration of the motion
        when, _, k = min(contacts)
        contact = (when, cm.names[k], min(best[0], min(c[1] for c in contacts)))
    return Clearance(best[0], cm.names[k_best], time_of_min, series, contact, len(cm))


def _bisect(cm: CollisionModel, c0: np.ndarray, c1: np.ndarray, t0: float, t1: float, d0: np.ndarray,
            d1: np.ndarray, bound: np.ndarray, unsure: np.ndarray, depth: int, found: list) -> None:
    if depth >= MAX_BISECTIONS:
        return
    cm_mid = pin.interpolate(cm.pmodel, c0, c1, 0.5)
    dm = cm.distances(cm_mid)
    tm = 0.5 * (t0 + t1)
    k = unsure[int(np.argmin(dm[unsure]))]
    found.append((tm, float(dm[k]), int(k)))
    half = bound / 2
    for ca, cb, ta, tb, da, db in ((c0, cm_mid, t0, tm, d0, dm), (cm_mid, c1, tm, t1, dm, d1)):
        left = unsure[(da[unsure] + db[unsure] <= half[unsure]) & (da[unsure] >= 0) & (db[unsure] >= 0)]
        if left.size:
            _bisect(cm, ca, cb, ta, tb, da, db, half, left, depth + 1, found)
