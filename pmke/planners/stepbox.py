"""What the IK step's box of limits (:meth:`pmke.planners.tracker.Tracker.step_bounds`) precomputes once a run.

The box is computed at every IK step from the joint positions, the braking room to each position limit,
the speed limit and the acceleration limit. Most steps are far from every limit and far from the end of the
run; there the braking room and the stop by the end cannot bind, and the box is the speed limit's and the
acceleration's alone. The thresholds here say where, with a margin that keeps the box the same to the bit.
"""

from __future__ import annotations

import numpy as np


class BoxConstants:
    """The numbers of the braking room (:meth:`~pmke.planners.tracker.Tracker._room`) as vectors of its
    length: the same bits as the Python numbers, without numpy's conversion of a number at every call."""

    def __init__(self, size: int) -> None:
        self.zero, self.two = frozen(np.zeros(size)), frozen(np.full(size, 2.0))
        self.b, self.b2 = frozen(np.full(size, 1.5)), frozen(np.full(size, 2.25))


def far_from_limits(max_step: np.ndarray, c: np.ndarray, span: np.ndarray) -> np.ndarray | None:
    """How far (rad or m) from a position limit a joint must be for its braking room, ``c (sqrt(2.25 + 2 d / c)
    - 1.5)`` at distance ``d``, to exceed its speed limit's step ``max_step``: past ``d* = max_step^2 / (2 c) +
    1.5 max_step`` (1 % and 1e-9 beyond, so rounding cannot bring the computed room below the step, and the
    box is the same to the bit). None where some ``c`` or step is not finite, or where no position in a joint's
    ``span`` (upper - lower) is that far from both limits: the shortcut would never apply."""
    if not (np.all(np.isfinite(c)) and np.all(np.isfinite(max_step)) and np.all(c > 0)):
        return None
    far = 1.01 * (max_step**2 / (2 * c) + 1.5 * max_step) + 1e-9
    n = len(span)
    return None if np.any(far[:n] + far[n:] >= span) else frozen(far)


def stop_free(max_step: np.ndarray, c: np.ndarray) -> float:
    """The steps left from which stopping by the end binds no joint: ``c k >= max_step`` for all (inf: never)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        k = max_step / c
    if not np.all(np.isfinite(k)):
        return np.inf
    return float(np.max(k)) * (1 + 1e-9) + 1


def frozen(a: np.ndarray) -> np.ndarray:
    """``a``, read-only: a box shared by many steps, which no caller may write into."""
    a.setflags(write=False)
    return a
