"""End-effector reference paths, timed by eq. (5).

Every path starts at the end effector of ``q_init`` (``start``) and is a
function of the curvilinear abscissa s (m); :class:`TimedPath` composes it
with the timing law to give the reference position (m), velocity (m/s) and
acceleration (m/s^2) analytically. For ``pose`` tasks the orientation is held
at its initial value (rotation vector, rad; zero rate).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pmke.exceptions import PathError
from pmke.paths.timing import abscissa


class Geometry:
    """A curve p(s) with p(0) = start; ``length`` in m."""

    length: float
    start: np.ndarray

    def point(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """p, dp/ds, d2p/ds2 for abscissae ``s`` (shape (k,) -> (k, dim))."""
        raise NotImplementedError


@dataclass
class Line(Geometry):
    """Straight segment from ``start`` along unit ``direction`` for ``length`` m."""

    start: np.ndarray
    direction: np.ndarray
    length: float

    def point(self, s):
        s = np.atleast_1d(s)[:, None]
        u = self.direction[None, :]
        return self.start + s * u, np.broadcast_to(u, s.shape[:1] + u.shape[1:]), np.zeros((len(s), len(u[0])))


@dataclass
class Circle(Geometry):
    """Circle through ``start`` about ``center``, in the plane normal to ``normal``.

    ``turns`` full turns (length 2 pi r turns); counter-clockwise about the normal
    unless ``clockwise``. Planar (2D) circles use the normal +z.
    """

    start: np.ndarray
    center: np.ndarray
    normal: np.ndarray
    turns: float = 1.0
    clockwise: bool = False

    def __post_init__(self):
        r = self.start - self.center
        self.radius = float(np.linalg.norm(r))
        self.length = 2 * np.pi * self.radius * self.turns
        e1 = _lift(r) / self.radius
        e2 = np.cross(self.normal, e1)
        dim = len(self.start)
        self._e1, self._e2 = e1[:dim], e2[:dim]
        self._sign = -1.0 if self.clockwise else 1.0

    def point(self, s):
        s = np.atleast_1d(s)
        th = self._sign * s / self.radius
        c, sn = np.cos(th)[:, None], np.sin(th)[:, None]
        e1, e2, r, k = self._e1, self._e2, self.radius, self._sign / self.radius
        p = self.center + r * (c * e1 + sn * e2)
        dp = r * k * (-sn * e1 + c * e2)
        ddp = -r * k * k * (c * e1 + sn * e2)
        return p, dp, ddp


@dataclass
class Waypoints(Geometry):
    """Polyline from ``start`` through ``points``; timed by arc length."""

    start: np.ndarray
    points: np.ndarray

    def __post_init__(self):
        self._nodes = np.vstack([self.start, self.points])
        seg = np.diff(self._nodes, axis=0)
        self._seg_len = np.linalg.norm(seg, axis=1)
        if np.any(self._seg_len <= 1e-12):
            raise PathError("path.points: two consecutive waypoints coincide")
        self._dirs = seg / self._seg_len[:, None]
        self._cum = np.concatenate([[0.0], np.cumsum(self._seg_len)])
        self.length = float(self._cum[-1])

    def point(self, s):
        s = np.atleast_1d(s)
        i = np.clip(np.searchsorted(self._cum, s, side="right") - 1, 0, len(self._seg_len) - 1)
        d = self._dirs[i]
        return self._nodes[i] + (s - self._cum[i])[:, None] * d, d, np.zeros_like(d)


def _lift(v: np.ndarray) -> np.ndarray:
    return np.concatenate([v, np.zeros(3 - len(v))]) if len(v) < 3 else v


@dataclass
class TimedPath:
    """A geometry timed by eq. (5) over ``duration`` s; ``orientation`` for pose tasks."""

    geometry: Geometry
    duration: float
    orientation: np.ndarray | None = None

    def steps(self, dt: float) -> int:
        """Number of IK steps N = T / dt (the config checks it is whole)."""
        return int(round(self.duration / dt))

    def sample(self, t: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Task-space reference x, xd, xdd at times ``t`` (s); shapes (k, m)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        s, sd, sdd = abscissa(t, self.geometry.length, self.duration)
        p, dp, ddp = self.geometry.point(s)
        x = p
        xd = dp * sd[:, None]
        xdd = ddp * (sd**2)[:, None] + dp * sdd[:, None]
        if self.orientation is not None:
            k = len(t)
            x = np.hstack([x, np.tile(self.orientation, (k, 1))])
            xd = np.hstack([xd, np.zeros((k, 3))])
            xdd = np.hstack([xdd, np.zeros((k, 3))])
        return x, xd, xdd


def _vector(spec: dict, key: str, dim: int, where: str) -> np.ndarray:
    v = np.asarray(spec[key], dtype=float)
    if v.shape != (dim,):
        raise PathError(f"{where}.{key}: expected {dim} numbers, got {len(np.atleast_1d(v))}")
    if not np.all(np.isfinite(v)):
        raise PathError(f"{where}.{key}: must be finite numbers")
    return v


def _unit(v: np.ndarray, field: str) -> np.ndarray:
    n = float(np.linalg.norm(v))
    if n < 1e-12:
        raise PathError(f"{field}: must not be the zero vector")
    return v / n


def build_geometry(spec: dict, start: np.ndarray, where: str = "path") -> Geometry:
    """A geometry from a validated ``path`` section, starting at ``start`` (m)."""
    dim, kind = len(start), spec["type"]
    if kind == "line":
        u = _unit(_vector(spec, "direction", dim, where), f"{where}.direction")
        if not spec["length"] > 0:
            raise PathError(f"{where}.length: must be > 0 (got {spec['length']})")
        return Line(start, u, float(spec["length"]))
    if kind == "circle":
        return _circle(spec, start, dim, where)
    raw = spec["points"]
    if not raw or any(len(np.atleast_1d(p)) != dim for p in raw):
        raise PathError(f"{where}.points: expected a list of points with {dim} coordinates each")
    pts = np.asarray(raw, dtype=float)
    if not np.all(np.isfinite(pts)):
        raise PathError(f"{where}.points: must be finite numbers")
    return Waypoints(start, start + pts if spec.get("relative") else pts)


def _circle(spec: dict, start: np.ndarray, dim: int, where: str) -> Circle:
    given = spec.get("normal")
    normal = _unit(_vector(spec, "normal", 3, where) if given is not None else np.array([0.0, 0, 1]), f"{where}.normal")
    if dim == 2 and not np.allclose(np.abs(normal), [0, 0, 1]):
        raise PathError(f"{where}.normal: a planar (xy) circle lies in the plane normal to z")
    has_off, has_dir = spec.get("center_offset") is not None, spec.get("center_direction") is not None
    if has_off == has_dir:
        raise PathError(f"{where}: give exactly one of center_offset or center_direction")
    radius = spec.get("radius")
    if has_off:
        off = _vector(spec, "center_offset", dim, where)
        if radius is None:
            radius = float(np.linalg.norm(off))
        elif abs(np.linalg.norm(off) - radius) > 1e-9 * max(1.0, radius):
            raise PathError(f"{where}.center_offset: its length {np.linalg.norm(off):.6g} differs from radius {radius}")
    else:
        if radius is None:
            raise PathError(f"{where}.radius: required with center_direction")
        off = _unit(_vector(spec, "center_direction", dim, where), f"{where}.center_direction") * radius
    if not radius > 0 or not np.isfinite(radius):
        raise PathError(f"{where}.radius: must be > 0 (got {radius})")
    if abs(float(np.dot(_lift(off), normal))) > 1e-9 * radius:
        raise PathError(f"{where}.normal: the centre offset must be perpendicular to the plane normal")
    turns = float(spec.get("turns", 1.0))
    if not turns > 0:
        raise PathError(f"{where}.turns: must be > 0 (got {turns})")
    return Circle(start, start + off, normal, turns, bool(spec.get("clockwise", False)))
