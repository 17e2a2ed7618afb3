"""Human-readable text: run summaries, robot descriptions, comparison tables."""

from __future__ import annotations

import numpy as np

from pmke.io.result import Result
from pmke.model.robot import Robot


def number(value: float, spec: str = ".3g") -> str:
    """``value`` formatted, with IEEE's negative zero shown as 0 (a sigma_min of -0.000e+00 reads as a sign error)."""
    return format(value + 0.0 if value == 0 else value, spec)


def run_summary(result: Result) -> str:
    """A few lines: energy, peaks, tracking, singularity, time."""
    m = result.metrics
    peaks = ", ".join(number(v) for v in m["peak_joint_speed"])
    sing = f"yes, first at t = {result.motion.singular_time:.2f} s" if result.motion.singular else "no"
    lines = [
        f"{result.planner} on {result.robot}: {result.status}" + ("" if result.ok else f" ({result.status_reason})"),
        f"  kinetic-energy integral  {m['kinetic_energy_integral']:.4e} J s",
        f"  peak joint speeds        [{peaks}] rad/s",
        f"  peak joint accelerations [{', '.join(number(v) for v in m['peak_joint_acceleration'])}] rad/s^2",
        f"  max tracking error       {number(m['max_tracking_error'], '.2e')} m",
        f"  min singular value of J  {number(m['min_singular_value'], '.3e')}",
        f"  singular                 {sing}",
        f"  wall time                {result.wall_time:.3f} s",
    ]
    for key, value in result.motion.diagnostics.items():
        if isinstance(value, dict):
            value = ", ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}" for k, v in value.items())
        lines.append(f"  {key:24} {value}")
    return "\n".join(lines)


def describe_robot(robot: Robot) -> str:
    """Joints with limits, frames, DOF and redundancy per task space."""
    d = robot.describe()
    rows = [("joint", "type", "position limits", "velocity", "acceleration")]
    for j in robot.joints:
        lim = "continuous" if j.continuous else ("unlimited" if not np.isfinite(j.lower)
                                                 else f"[{j.lower:+.4f}, {j.upper:+.4f}]")
        rows.append((j.name, j.kind, lim, number(j.velocity) if np.isfinite(j.velocity) else "-",
                     number(j.acceleration)))
    rows += [(mimic, "mimic", f"follows {primary}", "", "") for mimic, primary in robot.mimics.items()]
    w = [max(len(r[i]) for r in rows) for i in range(5)]
    table = [f"  {a:{w[0]}}  {b:{w[1]}}  {c:{w[2]}}  {v:>{w[3]}}  {x:>{w[4]}}".rstrip() for a, b, c, v, x in rows]
    lines = [f"{d['name']}: {d['dof']} DOF, end-effector frame '{d['ee_frame']}'",
             "joints (positions in rad or m, velocities per s, accelerations per s^2):", *table]
    red = ", ".join(f"{t}: {r}" if r > 0 else f"{t}: none ({d['dof']} joints for {d['dof'] - r} task rows)"
                    for t, r in d["redundancy"].items())
    lines.append(f"redundancy per task space: {red}")
    lines.append(f"frames ({len(d['frames'])}): {', '.join(d['frames'])}")
    return "\n".join(lines)
