"""Speed benchmark (not a test): PMKE per window and per run, and GLOBAL, against LSV.

Everything is measured side by side in one process, interleaved, and reported as
medians of ``repeat`` runs, so the ratios hold whatever the machine's speed.
Targets from the issues: a mean window time of the paper's PMKE at most 10 LSV IK
steps, a paper-PMKE run at most 1.3 LSV runs, an improved-PMKE run at most 2, a GLOBAL run
at most 20 LSV runs (30 on sim 4, whose sweep is the longest), an LSV IK step at most twice
the *floor*: a bare loop, in this process, of what any IK step must do
with Pinocchio from Python (the frame's Jacobian with the forward kinematics, its
placement, the task error, a pseudoinverse step and Pinocchio's integrate). The
paper reports about 2.1 ms per window and 0.9 s per run (Matlab with a C optimiser).
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

from pmke.config.runfile import Config, load_config
from pmke.planners import make_planner

GLOBAL_GOALS = {"sim4": 30}  # LSV runs a GLOBAL run may take, where not 20 (issue 26's targets)


def _timed(fn):
    start = time.perf_counter()
    out = fn()
    return time.perf_counter() - start, out


def floor_run(cfg: Config) -> tuple[float, float] | None:
    """Seconds of the bare Pinocchio loop (module docstring) over the config's IK steps, and the largest task
    error it left after a step (m or rad: a real IK loop tracks the path); None on a free base."""
    robot = cfg.robot
    if robot.free_base is not None:
        return None
    model, data, fid, m = robot.model, robot.model.createData(), robot.frame_id, robot.m
    x_ref = cfg.path.sample(np.arange(cfg.path.steps(cfg.dt) + 1) * cfg.dt)[0]
    qs = [robot.to_pin(np.asarray(cfg.q_init, float))]
    start = time.perf_counter()
    for x in x_ref[1:]:
        q = qs[-1]
        J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
        pin.updateFramePlacement(model, data, fid)
        e = robot.task_error(data.oMf[fid], x)
        qs.append(pin.integrate(model, q, np.linalg.pinv(J[:m] if m < 6 else J) @ e))
    seconds = time.perf_counter() - start
    errors = []  # after the clock: the check is not part of the floor
    for q, x in zip(qs[1:], x_ref[1:], strict=True):
        pin.framesForwardKinematics(model, data, q)
        errors.append(np.max(np.abs(robot.task_error(data.oMf[fid], x))))
    return seconds, float(np.max(errors))


def bench(config: Config | str | Path, repeat: int = 7, with_global: bool = False) -> dict:
    """Median wall times of LSV, WPINV, the paper's and the improved PMKE, their windows, and
    optionally GLOBAL (one run), on one config."""
    cfg = config if isinstance(config, Config) else load_config(config)
    names = ["lsv", "wpinv", "pmke_paper", "pmke"]
    planners = {n: make_planner(n, cfg.settings(n)) for n in names}
    args = (cfg.robot, cfg.path, cfg.q_init)
    for p in planners.values():
        p.plan(*args)  # warm caches before timing
    runs: dict[str, list[float]] = {n: [] for n in names}
    windows: dict[str, list[float]] = {"pmke_paper": [], "pmke": []}
    floors: list[float] = []
    motions = {}
    for _ in range(repeat):  # interleaved, so all see the same machine load
        floor = floor_run(cfg)
        if floor is not None:
            floors.append(floor[0])
        for n, p in planners.items():
            seconds, motions[n] = _timed(lambda p=p: p.plan(*args))
            runs[n].append(seconds)
            if n in windows:
                windows[n].append(motions[n].diagnostics["update_time_ms"]["mean"])
    med = statistics.median
    steps = len(motions["lsv"].t) - 1
    out = {
        "config": cfg.name, "repeat": repeat, "steps": steps,
        "run_s": {n: med(v) for n, v in runs.items()},
        "over_lsv": {n: med(a / b for a, b in zip(v, runs["lsv"], strict=True)) for n, v in runs.items()},
        "window_ms": {n: med(v) for n, v in windows.items()},
        "window_over_lsv_step": {n: med(w * 1e-3 / (t / steps) for w, t in zip(v, runs["lsv"], strict=True))
                                 for n, v in windows.items()},
        "updates": {n: motions[n].diagnostics["updates"] for n in windows},
        "floor_s": med(floors) if floors else None,
        "lsv_over_floor": med(a / b for a, b in zip(runs["lsv"], floors, strict=True)) if floors else None,
    }
    if with_global:
        seconds, _ = _timed(lambda: make_planner("global", cfg.settings("global")).plan(*args))
        lsv_s, _ = _timed(lambda: planners["lsv"].plan(*args))
        out["global_s"], out["global_over_lsv"] = seconds, seconds / lsv_s
    return out


def format_bench(b: dict) -> str:
    goal = lambda ok, text: f"[{'meets' if ok else 'misses'} goal: {text}]"  # noqa: E731
    r, w = b["over_lsv"], b["window_over_lsv_step"]
    lines = [
        f"benchmark on {b['config']} (median of {b['repeat']} interleaved runs, {b['steps']} IK steps)",
        f"  LSV run {b['run_s']['lsv']:.3f} s ({1e3 * b['run_s']['lsv'] / b['steps']:.3f} ms per IK step); "
        f"WPINV run {b['run_s']['wpinv']:.3f} s ({r['wpinv']:.2f} LSV runs)",
    ]
    if b.get("floor_s") is not None:
        lines.append(f"  floor (bare Pinocchio loop) {1e3 * b['floor_s'] / b['steps']:.3f} ms per IK step; LSV step = "
                     f"{b['lsv_over_floor']:.2f} floors {goal(b['lsv_over_floor'] <= 2, 'at most 2')}")
    for n, label in (("pmke_paper", "paper PMKE"), ("pmke", "improved PMKE")):
        lines.append(f"  {label}: window {b['window_ms'][n]:.2f} ms = {w[n]:.1f} LSV IK steps "
                     f"({b['updates'][n]} windows); run {b['run_s'][n]:.3f} s = {r[n]:.2f} LSV runs")
    lines.append(f"  paper PMKE window {goal(w['pmke_paper'] <= 10, 'at most 10 LSV IK steps')}; "
                 f"paper PMKE run {goal(r['pmke_paper'] <= 1.3, 'at most 1.3 LSV runs')}; "
                 f"improved PMKE run {goal(r['pmke'] <= 2, 'at most 2 LSV runs')}")
    if "global_s" in b:
        most = GLOBAL_GOALS.get(b["config"], 20)
        lines.append(f"  GLOBAL run {b['global_s']:.2f} s = {b['global_over_lsv']:.1f} LSV runs "
                     f"{goal(b['global_over_lsv'] <= most, f'at most {most}')}")
    return "\n".join(lines)
