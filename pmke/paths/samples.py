"""User paths from timestamped samples: ``path: {type: samples, file: PATH}``.

A samples file comes from CAD/CAM, a teach pendant or a perception stack. It holds
one row per sample, with columns

    t, x, y             (s, m)   for an ``xy`` task
    t, x, y, z          (s, m)   for ``xyz``, and for ``pose`` with the orientation held
    t, x, y, z, qx, qy, qz, qw   for ``pose``: a unit quaternion, scalar last (ROS order)

as a CSV file with that header, a ``.npy`` array with those columns in that order, or
a ``.npz`` archive with one 1-D array per column name. Times must rise strictly; the
run lasts from the first time to the last (shifted to start at 0).

Positions are interpolated by a cubic spline (scipy's ``CubicSpline``), so the
reference has continuous velocity and acceleration. With ``rest: true`` (the
default) the spline is clamped, the velocity zero at both ends, as every planner's
motion starts and ends at rest; with ``rest: false`` the end velocities are those
the samples imply (not-a-knot). Orientations are interpolated the same way in the
rotation vector relative to the first sample, ``r(t)`` with ``exp(r) = R(t) R_0^T``,
unwrapped by continuity: of the rotation vectors of one rotation (``log`` and its
``2 pi`` shifts along the axis) each sample takes the one nearest the previous sample's,
so a tool may turn past pi rad from where it started without the interpolation jumping
across the wrap. A file that turns 2 pi - 0.01 rad or more from its first sample is
refused (split it). Only the reference positions (and orientations) reach the
planners; the velocity and acceleration :meth:`SampledPath.sample` also gives are the
spline's (angular ones by the SO(3) left Jacobian and a central difference).

With ``relative: true`` the positions are offsets from the end effector at
``q_init``; otherwise the first sample must be where the end effector is (1e-6 m).
Every malformed file is one :class:`~pmke.exceptions.PathError` line that names
the file and the row.
"""

from __future__ import annotations

import csv
import zipfile
from pathlib import Path

import numpy as np
import pinocchio as pin
from scipy.interpolate import CubicSpline

from pmke.exceptions import PathError

COLUMNS = {2: ("t", "x", "y"), 3: ("t", "x", "y", "z")}
QUATERNION = ("qx", "qy", "qz", "qw")
MAX_ROWS = 1_000_000
MAX_TURN = 2 * np.pi - 1e-2  # rad from the first sample's orientation: beyond, exp's Jacobian is near singular
START_TOLERANCE = 1e-6  # m: how far the first sample may be from the end effector at q_init


class SampledPath:
    """The timed reference through a file's samples (same interface as :class:`pmke.paths.TimedPath`)."""

    def __init__(self, t: np.ndarray, p: np.ndarray, rot: np.ndarray | None, rest: bool) -> None:
        self.duration = float(t[-1])
        bc = "clamped" if rest else "not-a-knot"
        self._p = CubicSpline(t, p, axis=0, bc_type=bc)
        self._R0 = rot[0] if rot is not None else None
        if rot is not None:
            self._r = CubicSpline(t, relative_rotations(rot), axis=0, bc_type=bc)
        self.orientation = None if rot is None else pin.log3(rot[0])

    def steps(self, dt: float) -> int:
        """Number of IK steps N = T / dt."""
        return int(round(self.duration / dt))

    def sample(self, t: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Task-space reference x, xd, xdd at times ``t`` (s); rows clipped to [0, T]."""
        t = np.clip(np.atleast_1d(np.asarray(t, dtype=float)), 0.0, self.duration)
        x, xd, xdd = self._p(t), self._p(t, 1), self._p(t, 2)
        if self._R0 is None:
            return x, xd, xdd
        rot, omega = self._rotation(t)
        h = 1e-5
        alpha = (self._rotation(t + h)[1] - self._rotation(t - h)[1]) / (2 * h)
        return np.hstack([x, rot]), np.hstack([xd, omega]), np.hstack([xdd, alpha])

    def _rotation(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Rotation vectors log3(R(t)) and world angular rates (rad/s); R(t) = exp(r(t)) R_0."""
        r, rd = self._r(t), self._r(t, 1)
        rot = np.array([pin.log3(pin.exp3(ri) @ self._R0) for ri in r])
        omega = np.array([pin.Jexp3(ri).T @ vi for ri, vi in zip(r, rd, strict=True)])  # left Jacobian
        return rot, omega


def load_samples(file: Path, dim: int, pose: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Times (K,), positions (K, dim) and rotation matrices (K, 3, 3) or None, checked row by row."""
    names, data = _read(file)
    where = f"path.file {file.name}"
    allowed = [COLUMNS[dim]] + ([COLUMNS[3] + QUATERNION] if pose else [])
    if names is None:  # .npy: the columns by count
        names = next((c for c in allowed if len(c) == data.shape[1]), None)
        if names is None:
            raise PathError(f"{where}: {data.shape[1]} columns; expected {' or '.join(str(len(c)) for c in allowed)} "
                            f"({' | '.join(', '.join(c) for c in allowed)})")
    if tuple(names) not in allowed:
        raise PathError(f"{where}: columns {', '.join(names)}; expected {' | '.join(', '.join(c) for c in allowed)}")
    _check_rows(data, where)
    rot = _rotations(data[:, 4:8], where) if len(names) == 8 else None
    return data[:, 0] - data[0, 0], data[:, 1:1 + dim], rot


def sample_times(file: Path) -> np.ndarray:
    """The file's times (s, from 0), checked: what the config needs before the robot is known."""
    names, data = _read(file)
    where = f"path.file {file.name}"
    if names is not None and names[:1] != ["t"]:
        raise PathError(f"{where}: the first column must be t (s), got {', '.join(names)}")
    _check_rows(data, where)
    return data[:, 0] - data[0, 0]


def _check_rows(data: np.ndarray, where: str) -> None:
    """At least 2 rows, at most MAX_ROWS, every value finite, times strictly rising."""
    if len(data) < 2:
        raise PathError(f"{where}: {len(data)} row(s); a path needs at least 2 samples")
    if len(data) > MAX_ROWS:
        raise PathError(f"{where}: {len(data):,} rows, more than {MAX_ROWS:,}")
    bad = np.flatnonzero(~np.all(np.isfinite(data), axis=1))
    if bad.size:
        raise PathError(f"{where}, row {bad[0] + 1}: not a finite number")
    t = data[:, 0]
    steps = np.flatnonzero(np.diff(t) <= 0)
    if steps.size:
        k = steps[0] + 1
        word = "repeats" if t[k] == t[k - 1] else "is before"
        raise PathError(f"{where}, row {k + 1}: time {t[k]:g} s {word} the previous row's {t[k - 1]:g} s")


def _rotations(quat: np.ndarray, where: str) -> np.ndarray:
    norms = np.linalg.norm(quat, axis=1)
    bad = np.flatnonzero(np.abs(norms - 1.0) > 1e-6)
    if bad.size:
        raise PathError(f"{where}, row {bad[0] + 1}: quaternion norm {norms[bad[0]]:.6g}, not a unit quaternion")
    rot = np.array([pin.Quaternion(q[3], q[0], q[1], q[2]).normalized().matrix() for q in quat])
    turn = np.linalg.norm(relative_rotations(rot), axis=1)
    far = np.flatnonzero(turn >= MAX_TURN)
    if far.size:
        raise PathError(f"{where}, row {far[0] + 1}: the orientation has turned {turn[far[0]]:.3f} rad from the "
                        f"first sample's, {MAX_TURN:.2f} rad at most; split the path")
    return rot


def relative_rotations(rot: np.ndarray) -> np.ndarray:
    """Rotation vectors ``r_k`` (K, 3), ``exp(r_k) = R_k R_0^T``, unwrapped by continuity (module docstring)."""
    out = [np.zeros(3)]
    for R in rot[1:]:
        r = pin.log3(R @ rot[0].T)
        angle = np.linalg.norm(r)
        if angle > 1e-9:  # the same rotation: r + 2 pi k r / |r|
            axis = r / angle
            r = min((r + 2 * np.pi * k * axis for k in (-2, -1, 0, 1, 2)), key=lambda c: np.linalg.norm(c - out[-1]))
        out.append(r)
    return np.array(out)


def _read(file: Path) -> tuple[list[str] | None, np.ndarray]:
    """Column names (None for .npy) and a float array (K, columns)."""
    where = f"path.file {file.name}"
    if not file.is_file():
        raise PathError(f"{where}: no such file ({file})")
    suffix = file.suffix.lower()
    _check_size(file, suffix, where)
    try:
        if suffix == ".npy":
            data = np.load(file, allow_pickle=False)
            if data.ndim != 2:
                raise PathError(f"{where}: expected a 2-D array (rows of t, x, y, ...), got shape {data.shape}")
            return None, np.asarray(data, float)
        if suffix == ".npz":
            with np.load(file, allow_pickle=False) as z:
                names = list(z.files)
                cols = [np.asarray(z[n], float) for n in names]
            if any(c.ndim != 1 or len(c) != len(cols[0]) for c in cols):
                raise PathError(f"{where}: every array must be 1-D and of one length (one per column)")
            order = [n for n in ("t", "x", "y", "z", *QUATERNION) if n in names]
            if sorted(order) != sorted(names):
                raise PathError(f"{where}: unknown arrays {', '.join(sorted(set(names) - set(order)))}")
            return order, np.column_stack([cols[names.index(n)] for n in order])
    except (OSError, ValueError) as exc:
        raise PathError(f"{where}: cannot read: {exc}") from None
    if suffix != ".csv":
        raise PathError(f"{where}: unknown format '{suffix}'; use .csv, .npy or .npz")
    return _read_csv(file, where)


def _check_size(file: Path, suffix: str, where: str) -> None:
    """Refuse a file of more than MAX_ROWS rows before it is parsed whole: a CSV's lines counted in 1 MiB
    chunks, an array's length read from its header (a .npz's members by their unpacked sizes)."""
    rows = 0
    try:
        if suffix == ".csv":
            with file.open("rb") as fh:
                while rows <= MAX_ROWS + 1 and (chunk := fh.read(1 << 20)):
                    rows += chunk.count(b"\n")
            rows -= 1  # the header
        elif suffix == ".npy":
            shape = np.load(file, mmap_mode="r", allow_pickle=False).shape
            rows = shape[0] if shape else 0
        elif suffix == ".npz":
            with zipfile.ZipFile(file) as z:
                rows = max((i.file_size - 128) // 8 for i in z.infolist()) if z.infolist() else 0
    except (OSError, ValueError, TypeError, zipfile.BadZipFile) as exc:
        raise PathError(f"{where}: cannot read: {exc}") from None
    if rows > MAX_ROWS:
        raise PathError(f"{where}: more than {MAX_ROWS:,} rows")


def _read_csv(file: Path, where: str) -> tuple[list[str], np.ndarray]:
    try:
        with file.open(newline="", encoding="utf-8-sig") as fh:  # a spreadsheet's byte-order mark is read
            rows = list(csv.reader(fh))
    except (OSError, UnicodeDecodeError) as exc:
        raise PathError(f"{where}: cannot read: {exc}") from None
    rows = [r for r in rows if r and not r[0].lstrip().startswith("#")]
    if not rows:
        raise PathError(f"{where}: empty; expected a header (t, x, y[, z][, qx, qy, qz, qw]) and rows")
    names = [c.strip() for c in rows[0]]
    values = np.empty((len(rows) - 1, len(names)))
    for k, row in enumerate(rows[1:]):
        if len(row) != len(names):
            raise PathError(f"{where}, row {k + 1}: {len(row)} values for {len(names)} columns")
        try:
            values[k] = [float(v) for v in row]
        except ValueError:
            raise PathError(f"{where}, row {k + 1}: not a number: {','.join(row)[:80]}") from None
    return names, values
