"""Is a motion valid? Every planner's answer is checked here before it is reported.

A motion is ``ok`` when it

- is finite;
- never met a singularity (no damped step);
- tracks the path: position error at most :data:`TRACKING_TOL` m (orientation
  at most :data:`ORIENTATION_TOL` rad for pose tasks) at every sample;
- keeps every joint within its position, speed and acceleration limits, with
  accelerations ``(qd_i - qd_{i-1}) / dt`` for i = 0..N taken with the arm at
  rest before t_0 and after t_N (``qd_{-1} = qd_N = 0``), so it starts and ends
  at rest: no step faster than ``acceleration_limit dt``;
- asks no joint for more torque than its effort limit (:mod:`pmke.evaluate.effort`);
- touches nothing: with collision geometry, no pair's signed distance falls below 0 at a sample
  or between two (:func:`pmke.model.clearance.clearance`);
- and its planner reported no trouble of its own (a failed window, a time limit).

Otherwise its ``status`` names the first problem, in this order: ``numerical_error``,
``collision``, ``singular``, ``tracking_failed``, ``limits_violated``, then the planner's own
(``optimiser_failed``, ``time_limit``); ``reason`` says what, where and when, in one
line, and lists the other problems found.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pmke.model.interface import ArmModel
from pmke.planners.motion import Motion

TRACKING_TOL = 1e-6  # m
ORIENTATION_TOL = 1e-6  # rad
LIMIT_TOL = 1e-6  # relative slack on a limit (rounding, not violation)
STATUSES = ("ok", "numerical_error", "collision", "singular", "tracking_failed", "limits_violated", "optimiser_failed",
            "time_limit")


@dataclass(frozen=True)
class Verdict:
    """A motion's ``status`` (one of :data:`STATUSES`) and a one-line ``reason``."""

    status: str
    reason: str

    @property
    def ok(self) -> bool:
        return self.status == "ok"


def accelerations(motion: Motion) -> np.ndarray:
    """Joint accelerations (N+1, n), rad/s^2 or m/s^2, with rest before t_0 and after t_N."""
    return step_accelerations(motion.qd, motion.dt)


def step_accelerations(qd: np.ndarray, dt: float) -> np.ndarray:
    """``(qd_i - qd_{i-1}) / dt`` for the step speeds ``qd`` (N+1, n), at rest before the first and after the last."""
    qd = np.vstack([np.zeros((1, qd.shape[1])), qd])
    qd[-1] = 0.0  # qd[N] is 0 by definition: the arm is at rest after the run
    return np.diff(qd, axis=0) / dt


def _limit_problem(model: ArmModel, motion: Motion) -> str | None:
    """The worst limit excursion, as 'joint NAME at t = T s: what', or None."""
    q, t = motion.q, motion.t
    names = [j.name for j in getattr(model, "joints", [])] or [f"#{k}" for k in range(model.nv)]
    checks = []
    with np.errstate(invalid="ignore"):
        checks.append(("position", q, model.lower, model.upper, "rad or m"))
        checks.append(("speed", np.abs(motion.qd), None, model.velocity_limit, "rad/s or m/s"))
        checks.append(("acceleration", np.abs(accelerations(motion)), None, model.acceleration_limit, "rad/s^2"))
        worst = None
        for what, values, lo, hi, unit in checks:
            over = values - hi - LIMIT_TOL * (np.abs(hi) + 1e-3)
            if lo is not None:
                over = np.maximum(over, lo - values - LIMIT_TOL * (np.abs(lo) + 1e-3))
            over = np.nan_to_num(over, nan=-np.inf)
            i, j = np.unravel_index(int(np.argmax(over)), over.shape)
            if over[i, j] > 0 and (worst is None or over[i, j] / _scale(hi[j]) > worst[0]):
                value = values[i, j]
                bound = f"[{lo[j]:.4g}, {hi[j]:.4g}]" if lo is not None else f"{hi[j]:.4g}"
                worst = (over[i, j] / _scale(hi[j]), f"joint {names[j]} {what} {value:.4g} at t = {t[i]:.2f} s "
                                                     f"beyond its limit {bound} {unit}")
    return worst[1] if worst else None


def _scale(limit: float) -> float:
    return abs(limit) if np.isfinite(limit) and limit != 0 else 1.0


def check(model: ArmModel, motion: Motion, metrics: dict, singular_threshold: float | None = None) -> Verdict:
    """The verdict on ``motion`` (see the module docstring); ``metrics`` as
    :func:`pmke.evaluate.metrics.summary` gives."""
    problems: list[tuple[str, str]] = []
    if not (np.all(np.isfinite(motion.q)) and np.all(np.isfinite(motion.qd))):
        problems.append(("numerical_error", "the motion has non-finite joint values"))
    else:
        if motion.singular:
            below = f" below {singular_threshold:g}" if singular_threshold else ""
            problems.append(("singular", f"the task Jacobian became singular (sigma_min "
                                         f"{metrics['min_singular_value']:.2e}{below}) at t = "
                                         f"{motion.singular_time:.2f} s; the steps there were damped"))
        err = metrics["max_tracking_error"]
        if err > TRACKING_TOL:
            i = int(np.argmax(np.linalg.norm((motion.x_ref - motion.x)[:, :3], axis=1)))
            problems.append(("tracking_failed", f"the end effector misses the path by up to {err:.3g} m "
                                                f"(at t = {motion.t[i]:.2f} s)"))
        if metrics.get("max_orientation_error", 0.0) > ORIENTATION_TOL:
            problems.append(("tracking_failed", f"the orientation misses by up to "
                                                f"{metrics['max_orientation_error']:.3g} rad"))
        hit = metrics.get("collision")
        if hit:
            a, b = hit["pair"]
            problems.append(("collision", f"{a} and {b} collide from t = {hit['time']:.2f} s; the motion "
                                          f"goes {-hit['depth'] * 1e3:.3g} mm deep"))
        limit = _limit_problem(model, motion)
        if limit:
            problems.append(("limits_violated", limit))
        if (metrics.get("peak_torque_ratio") or 0.0) > 1 + LIMIT_TOL:
            m = metrics
            problems.append(("limits_violated", f"joint {m['peak_torque_joint']} needs {m['peak_torque']:.4g} N m "
                                                f"at t = {m['peak_torque_time']:.2f} s, {m['peak_torque_ratio']:.3g} "
                                                "times its effort limit"))
    bad = _non_finite(metrics)
    if bad:
        problems.append(("numerical_error", f"{bad[0]} is not finite ({bad[1]}): it overflowed; check the inputs "
                                            "it is computed from (the motors' constants, the masses)"))
    problems += [(s, r) for s, r in motion.trouble]
    if not problems:
        return Verdict("ok", "valid: tracks the path, within every limit, from rest to rest")
    problems.sort(key=lambda p: STATUSES.index(p[0]))
    status, reason = problems[0]
    others = "; ".join(r for _, r in problems[1:])
    return Verdict(status, reason + (f"; also: {others}" if others else ""))


def _non_finite(metrics: dict, prefix: str = "") -> tuple[str, float] | None:
    """The first metric (dotted name, value) that is a NaN or an infinity, or None."""
    for key, value in metrics.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            found = _non_finite(value, f"{name}.")
            if found:
                return found
        elif isinstance(value, (float, np.floating)) and not np.isfinite(value):
            return name, float(value)
    return None
