"""Trajectories out: a planned motion as a controller reads it (``pmke export``).

Two formats, both with the URDF's joint names:

- ``csv``: a header ``time, position.<joint>..., velocity.<joint>..., acceleration.<joint>...``
  (s, rad or m, rad/s or m/s, rad/s^2 or m/s^2), one row per sample;
- ``json``: the fields of a ROS ``trajectory_msgs/JointTrajectory`` message
  (``header``, ``joint_names``, ``points`` with ``positions``, ``velocities``,
  ``accelerations`` and ``time_from_start: {sec, nanosec}``), so it drops into a
  controller through any ROS bridge.

At the planner's own rate the rows are its samples: ``qd_i = (q_{i+1} - q_i) / dt``
and ``qdd_i = (qd_i - qd_{i-1}) / dt`` with the arm at rest before the first sample
and after the last (what :mod:`pmke.evaluate.validate` checks against the limits). With
``rate`` (Hz) the motion is resampled by a clamped cubic spline through the positions
(scipy's ``CubicSpline``: at rest at both ends), velocities and accelerations its
derivatives, at times ``k / rate`` below T and at T itself: the last row is always the final
sample (at rest, where the motion ends), whatever the rate. A resampled export holds at most
:data:`MAX_ROWS` rows. A motion whose status is not ``ok`` is not exported unless asked.

A motion on a free-floating base (docs/space.md) carries the base's pose too, in the world
frame as position (m) and unit quaternion ``x, y, z, w``: CSV columns ``base.x, base.y,
base.z, base.qx, base.qy, base.qz, base.qw``; JSON ``base_poses``, one ``{translation,
rotation}`` per point (a key beside the JointTrajectory fields; a controller of the arm alone
ignores it). Resampled, the base's position is interpolated linearly and its rotation by
slerp between the planner's samples (10 ms apart by default).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.spatial.transform import Rotation, Slerp

from pmke.evaluate.validate import step_accelerations
from pmke.exceptions import ResultError, expect_path
from pmke.io.result import load_result
from pmke.io.staging import write_text_atomic
from pmke.model.base_pose import xyz_quaternion
from pmke.model.robot import load_robot

FORMATS = ("csv", "json")
MAX_ROWS = 1_000_000  # rows of a resampled export (10 s at 100 kHz): past it, the rate is refused


def resample_times(duration: float, rate: float) -> np.ndarray:
    """``k / rate`` for every k with ``k / rate < duration`` (to 1e-9 s), then ``duration`` itself (s)."""
    if isinstance(rate, bool) or not isinstance(rate, (int, float, np.floating, np.integer)):
        raise ResultError(f"rate: must be a number of samples per second (got {type(rate).__name__} {rate!r})")
    if not rate > 0 or not np.isfinite(rate):
        raise ResultError(f"rate: must be a positive number of samples per second (got {rate})")
    rows = int(np.floor(duration * rate - 1e-9)) + 2
    if rows > MAX_ROWS:
        raise ResultError(f"rate: {rate:g} Hz over {duration:g} s gives {rows} rows, more than {MAX_ROWS}; "
                          "choose a lower rate")
    inside = np.arange(rows - 1) / rate
    inside = inside[inside < duration - 1e-9]
    return np.append(inside, duration)


def trajectory(run_dir: str | Path, rate: float | None = None, allow_invalid: bool = False) -> dict:
    """Joint names, times (K,) and positions, velocities, accelerations (K, n) of a result folder."""
    folder = Path(run_dir)
    meta, arrays = load_result(folder)
    if meta.get("status") != "ok" and not allow_invalid:
        raise ResultError(f"{folder}: the motion is not valid ({meta.get('status')}: {meta.get('status_reason')}); "
                          "not exported (allow_invalid / --allow-invalid to export it anyway)")
    names = _joint_names(meta, folder)  # load_result checked the arrays; here only their width against the robot
    if arrays["q"].shape[1] != len(names):
        raise ResultError(f"{folder}/motion.npz: damaged result: 'q' has {arrays['q'].shape[1]} columns, the robot "
                          f"{len(names)} joints")
    t, q, qd = arrays["t"], arrays["q"], arrays["qd"]
    dt = float(t[1] - t[0])
    qdd = step_accelerations(qd, dt)
    base = xyz_quaternion(arrays["base"]) if "base" in arrays else None
    if rate is not None:
        t_new = resample_times(float(t[-1] - t[0]), rate) + t[0]
        spline = CubicSpline(t, q, axis=0, bc_type="clamped")
        if base is not None:
            position = np.column_stack([np.interp(t_new, t, base[:, k]) for k in range(3)])
            rotation = Slerp(t, Rotation.from_quat(base[:, 3:]))(t_new).as_quat()
            base = np.column_stack([position, rotation])
        t = t_new
        q, qd, qdd = spline(t), spline(t, 1), spline(t, 2)
    out = {"joint_names": names, "t": t, "q": q, "qd": qd, "qdd": qdd}
    return out if base is None else {**out, "base": base}


def _joint_names(meta: dict, folder: Path) -> list[str]:
    sec = meta.get("config") if isinstance(meta.get("config"), dict) else {}
    sec = sec.get("robot") if isinstance(sec.get("robot"), dict) else {}
    source = sec.get("urdf") or sec.get("name")
    if not source or not isinstance(source, str):
        raise ResultError(f"{folder}: result.json has no config.robot with a urdf or a name")
    robot = load_robot(source, sec.get("ee_frame"), sec.get("task", "xyz"), sec.get("locked_joints"), base=folder)
    return [j.name for j in robot.joints]


def to_joint_trajectory(traj: dict) -> dict:
    """The ``trajectory_msgs/JointTrajectory`` fields of a :func:`trajectory`."""
    points = []
    for t, q, v, a in zip(traj["t"], traj["q"], traj["qd"], traj["qdd"], strict=True):
        sec = int(np.floor(t + 1e-12))
        points.append({"positions": q.tolist(), "velocities": v.tolist(), "accelerations": a.tolist(),
                       "effort": [], "time_from_start": {"sec": sec, "nanosec": int(round((t - sec) * 1e9))}})
    out = {"header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""},
           "joint_names": traj["joint_names"], "points": points}
    if "base" in traj:
        out["base_poses"] = [{"translation": b[:3].tolist(), "rotation": b[3:].tolist()} for b in traj["base"]]
    return out


def export(run_dir: str | Path, fmt: str = "csv", out: str | Path | None = None, rate: float | None = None,
           allow_invalid: bool = False) -> Path:
    """Write a result folder's motion as ``fmt`` (csv or json) to ``out`` (default RUN_DIR/trajectory.FMT)."""
    if not isinstance(fmt, str) or fmt not in FORMATS:
        raise ResultError(f"format: {fmt!r} is not one of {', '.join(FORMATS)}")
    expect_path("run_dir", run_dir, ResultError)
    if out is not None:
        expect_path("out", out, ResultError)
    if not Path(run_dir).is_dir():
        raise ResultError(f"{run_dir}: no such result folder")
    target = Path(out) if out is not None else Path(run_dir) / f"trajectory.{fmt}"
    if target.is_dir():
        raise ResultError(f"{target}: is a folder; give a file name to write")
    if not target.parent.is_dir():
        raise ResultError(f"{target}: its folder {target.parent} does not exist")
    traj = trajectory(run_dir, rate, allow_invalid)
    if fmt == "json":
        text = json.dumps(to_joint_trajectory(traj), indent=1)
    else:
        names = traj["joint_names"]
        header = ["time"] + [f"{kind}.{n}" for kind in ("position", "velocity", "acceleration") for n in names]
        columns = [traj["t"], traj["q"], traj["qd"], traj["qdd"]]
        if "base" in traj:
            header += [f"base.{c}" for c in ("x", "y", "z", "qx", "qy", "qz", "qw")]
            columns.append(traj["base"])
        rows = np.column_stack(columns)
        text = ",".join(header) + "\n" + "\n".join(",".join(repr(float(v)) for v in r) for r in rows) + "\n"
    return write_text_atomic(target, text)  # whole or not at all
