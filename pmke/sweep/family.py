"""Random path families: reachable random lines and circles from random starts (a sweep's ``family``).

::

    family:
      robot: panda            # an example-robot-data name, or {urdf: PATH} (relative to the sweep file)
      task: xyz               # xy, xyz or pose (default xyz)
      count: 20               # paths
      seed: 1
      shapes: [line, circle]  # drawn with equal odds
      size: [0.05, 0.3]       # m: a line's length; a circle's radius is a third of it
      duration: 10            # s
      spread: 0.4             # rad: each joint's start is uniform within this of q_center
      q_center: [...]         # default: the middle of each joint's limits (0 for an endless joint)
      planner: {dt: 0.01}     # optional: the planner section every path starts from

A draw whose path leaves the arm's reach is drawn again, up to 50 times the count. The
same spec and seed always give the same paths (the generator of benchmarks/random_panda.py).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pmke.config.fields import is_number
from pmke.config.runfile import config_from_dict
from pmke.exceptions import ConfigError, PmkeError, SweepError, did_you_mean
from pmke.model.robot import TASK_ROWS, load_robot

KEYS = ("robot", "task", "ee_frame", "count", "seed", "shapes", "size", "duration", "spread", "q_center", "planner")
SHAPES = ("line", "circle")
MAX_DRAWS = 50  # per path asked for


@dataclass(frozen=True)
class Family:
    """A validated ``family`` section."""

    robot: dict[str, Any]  # the robot section every path shares (name or urdf, task, ee_frame)
    count: int
    seed: int
    shapes: tuple[str, ...]
    size: tuple[float, float]
    duration: float
    spread: float
    q_center: tuple[float, ...] | None
    planner: dict[str, Any]

    def ident(self) -> str:
        return json.dumps(self.__dict__, sort_keys=True, default=list)


def parse_family(raw: Any, base: Path) -> Family:
    """Check a ``family`` mapping (one-line SweepError naming ``family.KEY``)."""
    if not isinstance(raw, dict):
        raise SweepError("family: expected a mapping (robot, count, seed, shapes, size, ...)")
    for key in raw:
        if key not in KEYS:
            raise SweepError(f"family.{key}: unknown key{did_you_mean(key, KEYS)}")
    source = raw.get("robot")
    if isinstance(source, dict) and set(source) == {"urdf"} and isinstance(source["urdf"], str):
        robot = {"urdf": str((base / source["urdf"]).resolve())}
    elif isinstance(source, str) and source:
        robot = {"name": source}
    else:
        raise SweepError("family.robot: expected an example-robot-data name or {urdf: PATH}")
    task = raw.get("task", "xyz")
    if task not in TASK_ROWS:
        raise SweepError(f"family.task: expected one of {', '.join(TASK_ROWS)}, got {task!r}")
    robot["task"] = task
    if raw.get("ee_frame") is not None:
        robot["ee_frame"] = _typed("ee_frame", raw["ee_frame"], str)
    count, seed = whole("family.count", raw.get("count", 10), 1), whole("family.seed", raw.get("seed", 0), 0)
    shapes = raw.get("shapes", list(SHAPES))
    if not isinstance(shapes, list) or not shapes or not set(shapes) <= set(SHAPES):
        raise SweepError(f"family.shapes: expected a non-empty list of {', '.join(SHAPES)}")
    size = raw.get("size", [0.05, 0.3])
    if not (isinstance(size, list) and len(size) == 2 and all(is_number(s) for s in size) and 0 < size[0] <= size[1]):
        raise SweepError("family.size: expected [smallest, largest] in m, 0 < smallest <= largest")
    duration, spread = _positive("duration", raw.get("duration", 10.0)), _positive("spread", raw.get("spread", 0.4))
    centre = raw.get("q_center")
    if centre is not None and not (isinstance(centre, list) and all(is_number(c) for c in centre)):
        raise SweepError("family.q_center: expected a list of joint values")
    planner = raw.get("planner") or {}
    if not isinstance(planner, dict):
        raise SweepError("family.planner: expected a planner section (a mapping)")
    return Family(robot, count, seed, tuple(dict.fromkeys(shapes)), (float(size[0]), float(size[1])), duration,
                  spread, tuple(map(float, centre)) if centre is not None else None, planner)


def family_configs(family: Family) -> list[tuple[str, dict, str | None, str]]:
    """The family's paths as (name, config mapping, base folder, identity), ``family-0000`` on."""
    try:
        robot = load_robot(family.robot.get("urdf") or family.robot["name"], family.robot.get("ee_frame"),
                           family.robot["task"])
    except PmkeError as exc:
        raise SweepError(f"family.robot: {exc}") from None
    lower, upper = robot.lower, robot.upper
    finite = np.isfinite(lower) & np.isfinite(upper)
    centre = np.where(finite, (np.where(finite, lower, 0) + np.where(finite, upper, 0)) / 2, 0.0)
    if family.q_center is not None:
        if len(family.q_center) != robot.nv:
            raise SweepError(f"family.q_center: {robot.name} has {robot.nv} joints, q_center has "
                             f"{len(family.q_center)} values")
        centre = np.asarray(family.q_center)
    rng = np.random.default_rng(family.seed)
    out: list[tuple[str, dict, str | None, str]] = []
    for _ in range(MAX_DRAWS * family.count):
        raw = _draw(family, rng, np.clip(centre + rng.uniform(-family.spread, family.spread, robot.nv),
                                         lower, upper))
        try:
            config_from_dict(raw)
        except ConfigError as exc:
            if str(exc).startswith("planner"):  # the family's own planner section, not this draw's reach
                raise SweepError(f"family.{exc}") from None
            continue
        except PmkeError:
            continue
        out.append((f"family-{len(out):04d}", raw, None, f"family:{family.ident()}:{len(out)}"))
        if len(out) == family.count:
            return out
    raise SweepError(f"family: only {len(out)} of {family.count} random paths were reachable in "
                     f"{MAX_DRAWS * family.count} draws; give smaller sizes or another q_center")


def _draw(family: Family, rng: np.random.Generator, q0: np.ndarray) -> dict[str, Any]:
    dim = 2 if family.robot["task"] == "xy" else 3
    u = rng.normal(size=dim)
    u /= np.linalg.norm(u)
    size = float(rng.uniform(*family.size))
    if family.shapes[int(rng.integers(len(family.shapes)))] == "line":
        path: dict[str, Any] = {"type": "line", "direction": u.tolist(), "length": size}
    else:
        path = {"type": "circle", "radius": size / 3, "center_direction": u.tolist()}
        if dim == 3:
            n = np.cross(u, rng.normal(size=3))
            path["normal"] = (n / np.linalg.norm(n)).tolist()
    return {"robot": {**family.robot, "q_init": q0.tolist()}, "path": {**path, "duration": family.duration},
            "planner": json.loads(json.dumps(family.planner))}


def _typed(key: str, v: Any, kind: type) -> Any:
    if not isinstance(v, kind):
        raise SweepError(f"family.{key}: expected a {kind.__name__}, got {v!r}")
    return v


def whole(where: str, v: Any, least: int) -> int:
    """``v`` if it is a whole number >= ``least``, else a SweepError naming ``where``."""
    if not (isinstance(v, int) and not isinstance(v, bool) and v >= least):
        raise SweepError(f"{where}: expected a whole number >= {least}, got {v!r}")
    return v


def _positive(key: str, v: Any) -> float:
    if not (is_number(v) and v > 0):
        raise SweepError(f"family.{key}: expected a number > 0, got {v!r}")
    return float(v)
