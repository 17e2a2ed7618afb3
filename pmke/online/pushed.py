"""The path as it arrives: task-space samples pushed in time order, read back as a path.

:class:`PushedPath` stands where a planner reads a :class:`~pmke.paths.curves.TimedPath`: ``sample(times)``
interpolates the samples pushed so far linearly (within a nanosecond of a pushed time, exactly the value
pushed) and ``duration`` is the run's T, s. A time past the last sample is not there yet: the controller asks
:attr:`PushedPath.until` first (:mod:`pmke.online.controller`).
"""

from __future__ import annotations

import threading

import numpy as np
import pinocchio as pin

from pmke.exceptions import PmkeError

MAX_SAMPLES = 10_000_000  # one run's worth at 1 kHz for almost three hours
SNAP = 1e-9  # s: a time this near a pushed sample's reads that sample


class StreamError(PmkeError):
    """A sample the controller cannot take (malformed, NaN, time going backwards, past the run's end)."""


class PushedPath:
    """Samples ``(t_k, x_k)`` with ``t`` strictly increasing; ``m`` task rows, the run ``duration`` T (s)."""

    def __init__(self, duration: float, m: int) -> None:
        self.duration, self.m = float(duration), m
        self._t = np.empty(1024)
        self._x = np.empty((1024, m))
        self.count = 0
        self._lock = threading.Lock()  # a controller's window worker reads while the tick pushes

    @classmethod
    def of(cls, duration: float, ts: np.ndarray, xs: np.ndarray) -> PushedPath:
        """A path holding the samples ``ts`` (k,) s and ``xs`` (k, m) already checked (a worker's copy)."""
        path = cls(duration, xs.shape[1])
        path._t, path._x, path.count = np.array(ts, float), np.array(xs, float), len(ts)
        return path

    def reads(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Copies of just the samples that reads at ``times`` (s) use, and the last one: a path made of them
        (:meth:`of`) reads the same bits there and has the same ``until``."""
        with self._lock:
            ts, xs, n = self._t, self._x, self.count
        k = np.clip(np.searchsorted(ts[:n], np.asarray(times, float), side="right") - 1, 0, max(n - 2, 0))
        keep = np.unique(np.concatenate([k, np.minimum(k + 1, n - 1), [n - 1]]))
        return ts[keep], xs[keep]

    @property
    def until(self) -> float:
        """The last time pushed, s (-inf before the first sample)."""
        return float(self._t[self.count - 1]) if self.count else -np.inf

    def push(self, t: float, x: np.ndarray, quat: np.ndarray | None = None) -> None:
        """Add the sample at ``t`` (s): ``x`` the task vector (m numbers), or for a pose task its position
        with ``quat`` (x, y, z, w), whose rotation is taken as the task's (``log3``)."""
        t, x = _number("t", t), _vector("x", x)
        if quat is not None:
            if self.m != 6 or len(x) != 3:
                raise StreamError("quat: only a pose task takes a quaternion, with x its 3 position numbers")
            q = _vector("quat", quat)
            if len(q) != 4 or not 0.5 < np.linalg.norm(q) < 2.0:
                raise StreamError(f"quat: expected 4 numbers of a unit quaternion (x, y, z, w), got {q.tolist()}")
            x = np.concatenate([x, pin.log3(pin.Quaternion(q[3], *q[:3]).normalized().toRotationMatrix())])
        if len(x) != self.m:
            raise StreamError(f"x: expected {self.m} numbers (the task's rows), got {len(x)}")
        with self._lock:
            self._append(t, x)

    def _append(self, t: float, x: np.ndarray) -> None:
        if t <= self.until:
            raise StreamError(f"t: {t} s is not after the last sample's {self.until} s")
        if t > self.duration + 1e-9:
            raise StreamError(f"t: {t} s is past the run's end, {self.duration} s")
        if self.count == len(self._t):
            if self.count >= MAX_SAMPLES:
                raise StreamError(f"more than {MAX_SAMPLES:,} samples in one run")
            self._t = np.concatenate([self._t, np.empty(len(self._t))])
            self._x = np.vstack([self._x, np.empty_like(self._x)])
        self._t[self.count], self._x[self.count] = t, x
        self.count += 1

    def sample(self, times: np.ndarray | float) -> tuple[np.ndarray]:
        """The task vector at ``times`` (k,) pushed so far, (k, m): linear between samples, exact at them."""
        t = np.atleast_1d(np.asarray(times, float))
        with self._lock:
            ts, xs = self._t[: self.count], self._x[: self.count]
        n = len(ts)
        if not n or np.any(t > ts[-1] + SNAP) or np.any(t < ts[0] - SNAP):
            raise StreamError(f"the path has samples from {ts[0] if n else None} s to {ts[-1] if n else None} s, "
                              f"not at {t.min()}..{t.max()} s")
        k = np.clip(np.searchsorted(ts, t, side="right") - 1, 0, max(n - 2, 0))
        if n == 1:
            return (np.repeat(xs[:1], len(t), axis=0),)
        span = ts[k + 1] - ts[k]
        w = np.clip((t - ts[k]) / span, 0.0, 1.0)[:, None]
        out = (1 - w) * xs[k] + w * xs[k + 1]
        # within a nanosecond of a pushed time, the value pushed: a window's t0 + k dT is the IK sample time
        # (i + 100 k) dt to the last bits, and must read that sample as a whole path would be read there
        for j in (k, k + 1):
            near = np.abs(t - ts[j]) <= SNAP
            out[near] = xs[j][near]
        return (out,)

    def at(self, t: float) -> np.ndarray:
        """The task vector at one time ``t`` (s), (m,): :meth:`sample`'s value to the bit, without its array
        work (a tick reads one target)."""
        with self._lock:
            ts, xs, n = self._t, self._x, self.count
        if not n or t > ts[n - 1] + SNAP or t < ts[0] - SNAP:
            return self.sample(t)[0][0]  # raises, naming the span pushed
        if n == 1:
            return xs[0].copy()
        k = min(max(int(np.searchsorted(ts[:n], t, side="right")) - 1, 0), n - 2)
        if abs(t - ts[k + 1]) <= SNAP:  # the later sample wins, as in sample()
            return xs[k + 1].copy()
        if abs(t - ts[k]) <= SNAP:
            return xs[k].copy()
        w = min(max((t - ts[k]) / (ts[k + 1] - ts[k]), 0.0), 1.0)
        return (1 - w) * xs[k] + w * xs[k + 1]


def _number(name: str, v: object) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)) or not np.isfinite(v):
        raise StreamError(f"{name}: expected a finite number, got {v!r}"[:200])
    return float(v)


def _vector(name: str, v: object) -> np.ndarray:
    try:
        a = np.asarray(v, float).ravel()
    except (TypeError, ValueError):
        raise StreamError(f"{name}: expected a list of numbers, got {v!r}"[:200]) from None
    if not np.all(np.isfinite(a)):
        raise StreamError(f"{name}: expected finite numbers, got {a.tolist()}"[:200])
    return a
