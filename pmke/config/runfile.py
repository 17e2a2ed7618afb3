"""YAML run configurations: ``robot``, ``path`` and ``planner`` sections.

The ``planner`` section holds the keys every planner shares (``name``, the
planner a plain run uses, and ``dt``) and one subsection per planner with that
planner's own settings, mapped onto its typed settings class
(:mod:`pmke.planners.settings`)::

    planner:
      name: pmke
      dt: 0.01
      pmke: {prediction_step: 1.0, horizon: 2, update_interval: 0.5}
      global: {time_limit: 60}

A planner's settings are never applied to another planner. Everything is
validated before anything runs; each problem raises a
:class:`~pmke.exceptions.ConfigError` whose one-line message names the file
and the field (and, for a setting in the wrong place, where it belongs).
Relative paths resolve against the config file's folder.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path, PurePath
from typing import Any

import numpy as np

from pmke.config.base_section import base_echo, base_section, free_base
from pmke.config.fields import Field, plain, validate_section
from pmke.config.path_files import SAMPLES_KEYS, sampled_duration, sampled_path
from pmke.config.scene_section import attach_collision
from pmke.config.yamlio import read_yaml
from pmke.costs import get_cost
from pmke.evaluate.reach import check_clear_path, check_model, check_reachable
from pmke.exceptions import ConfigError, PmkeError, SettingsError, did_you_mean
from pmke.model import registry
from pmke.model.motors import motors_from_section
from pmke.model.robot import TASK_ROWS, Robot, load_robot
from pmke.paths.curves import TimedPath, build_geometry
from pmke.planners import PLANNERS, SHARED_SETTINGS, TrackerSettings, planner_class
from pmke.planners.settings import whole_multiple

ROBOT_FIELDS = {
    "urdf": Field("str", None),
    "name": Field("str", None),
    "ee_frame": Field("str", None),
    "task": Field("str", "xyz", choices=tuple(TASK_ROWS)),
    "q_init": Field("floats", None),
    "locked_joints": Field("strs", None),
    "max_acceleration": Field("floats", None),
    "max_effort": Field("floats", None),
    "gravity": Field("floats", None),
    "torque_weights": Field("floats", None),
}

PATH_FIELDS = {
    "type": Field("str", choices=("line", "circle", "waypoints", "samples")),
    "duration": Field("float", 10.0),
    "direction": Field("floats", None),
    "length": Field("float", None),
    "radius": Field("float", None),
    "center_offset": Field("floats", None),
    "center_direction": Field("floats", None),
    "normal": Field("floats", None),
    "turns": Field("float", 1.0),
    "clockwise": Field("bool", False),
    "points": Field("points", None),
    "relative": Field("bool", False),
    "file": Field("str", None),
    "rest": Field("bool", True),
}

MAX_STEPS = 1_000_000  # a run beyond this is a typo, not a plan
_NEEDS = {"line": ("direction", "length"), "circle": (), "waypoints": ("points",), "samples": ("file",)}
_DEFAULT_PLANNER = "pmke"
SECTIONS = ("robot", "path", "planner", "motors", "scene")
DEFAULT_GRAVITY = (0.0, 0.0, -9.81)  # m/s^2, Pinocchio's


@dataclass
class Config:
    """A validated run: the loaded robot, the timed path, the start and every planner's settings.

    ``planner`` is the planner a plain run uses; :meth:`settings` gives any
    planner's typed settings (the config's, with every default filled in) and
    :meth:`echo` the resolved config of a run of one planner, as result.json
    records it.
    """

    robot: Robot
    path: TimedPath
    q_init: np.ndarray
    planner: str
    dt: float
    data: dict[str, Any]  # the resolved robot and path sections, and steps
    source: Path | None = None
    sections: dict[str, dict[str, Any]] = field(default_factory=dict)  # validated planner.NAME values

    @property
    def name(self) -> str:
        """The file's stem, printable: a byte that is not UTF-8 becomes U+FFFD (it names folders and tables)."""
        if not self.source:
            return "run"
        return self.source.stem.encode("utf-8", "surrogateescape").decode("utf-8", "replace")

    def settings(self, name: str | None = None) -> TrackerSettings:
        """Typed settings of planner ``name`` (default: the config's planner); ConfigError if they cannot hold."""
        name = name or self.planner
        cls = planner_class(name)
        values = self.sections.get(name, {})
        try:
            settings = cls.Settings(dt=self.dt, **values)
            settings.check_duration(self.path.duration)
        except SettingsError as exc:
            raise ConfigError(f"{_where(name, exc.field)}: {exc.reason}") from None
        return settings

    def with_planner(self, raw: Any) -> Config:
        """This run under another ``planner`` section of the same ``dt``: robot, path and start are reused
        (a sweep's worker plans many settings on one loaded arm)."""
        name, dt, sections = _planner_section(raw)
        if dt != self.dt:
            raise ConfigError(f"planner.dt: {dt} s differs from the {self.dt} s this run's path was checked at")
        cfg = dataclasses.replace(self, planner=name, sections=sections)
        cfg.settings(name)
        reason = PLANNERS[name].supports(cfg.robot)
        if reason:
            raise ConfigError(f"planner.name: {reason}")
        return cfg

    def echo(self, name: str | None = None) -> dict[str, Any]:
        """The resolved config of a run of planner ``name``: every default filled in, only its settings."""
        name = name or self.planner
        own = {k: v for k, v in self.settings(name).as_dict().items() if k not in SHARED_SETTINGS}
        return {"robot": self.data["robot"], "path": self.data["path"], "motors": self.data["motors"],
                "scene": self.data["scene"], "planner": {"name": name, "dt": self.dt, name: own},
                "steps": self.data["steps"]}


def _where(planner: str, key: str) -> str:
    return f"planner.{key}" if key in SHARED_SETTINGS else f"planner.{planner}.{key}"


def load_config(path: str | Path) -> Config:
    """Read, validate and load a YAML run file."""
    if not isinstance(path, (str, PurePath)):
        raise ConfigError(f"load_config: expected the path of a YAML run file (str or Path), got "
                          f"{type(path).__name__}; for a mapping use config_from_dict")
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: no such config file")
    raw = read_yaml(path)
    try:
        return config_from_dict(raw, base=path.parent, source=path)
    except PmkeError as exc:
        raise type(exc)(f"{path}: {exc}") from None


def config_from_dict(raw: Any, base: Path | None = None, source: Path | None = None) -> Config:
    """Validate a configuration given as a mapping (as parsed from YAML, or written in Python: numpy
    arrays, tuples, numpy scalars and paths are taken for the lists, numbers and strings they stand for)."""
    raw = plain(raw)
    if not isinstance(raw, dict):
        raise ConfigError("the file must hold a mapping with robot, path and planner sections")
    for key in raw:
        if key not in SECTIONS:
            raise ConfigError(f"{key}: unknown section{did_you_mean(key, SECTIONS)}; a config has "
                              f"{', '.join(SECTIONS)}")
    robot_raw = raw.get("robot")
    for key in ("max_acceleration", "max_effort"):  # one number for every joint
        if isinstance(robot_raw, dict) and isinstance(robot_raw.get(key), (int, float)) \
                and not isinstance(robot_raw.get(key), bool):
            robot_raw = dict(robot_raw, **{key: [robot_raw[key]]})
    robot_raw = dict(robot_raw) if isinstance(robot_raw, dict) else robot_raw
    bsec = base_section(robot_raw.pop("base")) if isinstance(robot_raw, dict) and "base" in robot_raw else None
    raw_collision = robot_raw.pop("collision", None) if isinstance(robot_raw, dict) else None
    rsec = validate_section("robot", robot_raw, ROBOT_FIELDS)
    psec = validate_section("path", raw.get("path"), PATH_FIELDS)
    if psec["type"] == "samples":
        psec["duration"] = sampled_duration(raw["path"], psec, base)
    if not psec["duration"] > 0:
        raise ConfigError(f"path.duration: must be > 0 (got {psec['duration']})")
    name, dt, sections = _planner_section(raw.get("planner"))
    if psec["duration"] / dt > MAX_STEPS:
        raise ConfigError(f"planner.dt: {dt} s over {psec['duration']} s is more than {MAX_STEPS:,} IK steps")
    n_steps = _whole_steps(psec["duration"], dt)
    robot = _robot(rsec, base)
    set_dynamics(robot, rsec, raw.get("motors"))
    q_init = _q_init(rsec, robot)
    if bsec is not None:
        robot = free_base(bsec, robot, rsec["gravity"]).at_start(q_init)
    check_model(robot, q_init)
    collision_echo = attach_collision(robot, raw_collision, raw.get("scene"), base, q_init, _default_srdf(rsec))
    path = sampled_path(psec, robot, q_init) if psec["type"] == "samples" else _path(psec, robot, q_init)
    cfg = Config(robot, path, q_init, name, dt, {}, source, sections)
    own = cfg.settings(name)  # the config's own planner must be runnable as written
    cost = getattr(own, "cost", None)
    if cost is not None and not get_cost(cost).available(robot):
        kind = "a free" if robot.free_base is not None else "a fixed"
        raise ConfigError(f"planner.{name}.cost: {cost} is not available on {robot.name} with {kind} base")
    # on a free base the check's IK steps take J* (cheap; the check is approximate there anyway: each
    # sample's base is reached along a straight joint segment from q_init)
    check_reachable(robot if robot.free_base is None else robot.free_base.approximate(), path, q_init, dt)
    check_clear_path(robot, path, q_init, dt)
    reason = PLANNERS[name].supports(robot)
    if reason:
        raise ConfigError(f"planner.name: {reason}")
    cfg.data = {"robot": {**_robot_echo(rsec, robot, q_init), "collision": collision_echo.get("collision")},
                "path": _path_echo(psec), "steps": n_steps, "motors": robot.motors.as_dict(),
                "scene": collision_echo["scene"]}
    return cfg


def config_field(dotted: str) -> tuple[Field, str | None]:
    """The schema field a dotted config key names, and the planner it belongs to (None: every planner).

    ``robot.KEY`` and ``path.KEY`` are the sections' keys, ``planner.dt`` the shared step,
    ``planner.NAME.KEY`` planner NAME's own setting. Anything else is a ConfigError naming it.
    """
    parts = str(dotted).split(".")
    tables = {"robot": ROBOT_FIELDS, "path": PATH_FIELDS}
    if parts[0] in tables and len(parts) == 2:
        if parts[1] not in tables[parts[0]]:
            raise ConfigError(f"{dotted}: {parts[0]} has no key '{parts[1]}'{did_you_mean(parts[1], tables[parts[0]])}")
        return tables[parts[0]][parts[1]], None
    if parts == ["planner", "dt"]:
        return Field("float", None), None
    if parts[0] == "planner" and len(parts) == 3:
        if parts[1] not in PLANNERS:
            raise ConfigError(f"{dotted}: unknown planner '{parts[1]}'{did_you_mean(parts[1], PLANNERS)}")
        own = _own_settings(parts[1])
        if parts[2] not in own:
            raise ConfigError(f"{dotted}: not a setting of {parts[1]}{did_you_mean(parts[2], own)}")
        return own[parts[2]], parts[1]
    raise ConfigError(f"{dotted}: not a config key; write robot.KEY, path.KEY, planner.dt or planner.PLANNER.KEY")


def _whole_steps(duration: float, dt: float) -> int:
    k = whole_multiple(duration, dt)
    if k is None:
        raise ConfigError(f"path.duration: {duration} s is not a whole multiple of planner.dt = {dt} s")
    return k


def _own_settings(name: str) -> dict[str, Field]:
    """Schema fields of planner ``name``'s own settings (not the shared ones; types from the annotations)."""
    kinds = {"float": "float", "int": "int", "str": "str", "bool": "bool"}
    return {f.name: Field(kinds[str(f.type).removesuffix(" | None")], None)
            for f in dataclasses.fields(PLANNERS[name].Settings) if f.name not in SHARED_SETTINGS}


def _owners(key: str) -> list[str]:
    """The planners that have their own setting called ``key``."""
    return [n for n in PLANNERS if key in _own_settings(n)]


def _planner_section(raw: Any) -> tuple[str, float, dict[str, dict[str, Any]]]:
    """(planner name, shared dt, validated per-planner subsections) of the ``planner`` section."""
    if raw is None:
        raw = {}
    if not isinstance(raw, dict):
        raise ConfigError(f"planner: expected a mapping, got {type(raw).__name__}")
    for key in raw:
        if key in ("name", *SHARED_SETTINGS, *PLANNERS):
            continue
        owners = _owners(key)
        if owners:
            raise ConfigError(f"planner.{key}: a setting of {_join(owners)}, not shared; write it under "
                              f"planner.{owners[0]} (shared keys: {', '.join(SHARED_SETTINGS)})")
        known = {k for n in PLANNERS for k in _own_settings(n)}
        raise ConfigError(f"planner.{key}: unknown key{did_you_mean(key, [*known, 'name', *SHARED_SETTINGS])}")
    top = validate_section("planner", {k: raw[k] for k in ("name", *SHARED_SETTINGS) if k in raw},
                           {"name": Field("str", _DEFAULT_PLANNER), "dt": Field("float", TrackerSettings.dt)})
    name = top["name"]
    if name not in PLANNERS:
        hint = did_you_mean(name, PLANNERS)
        raise ConfigError(f"planner.name: unknown planner '{name}'{hint}; known: {', '.join(PLANNERS)}")
    try:
        TrackerSettings(dt=top["dt"])
    except SettingsError as exc:
        raise ConfigError(f"planner.{exc.field}: {exc.reason}") from None
    sections = {}
    for pname, cls in PLANNERS.items():
        if pname in raw and raw[pname] is not None:
            sections[pname] = _subsection(pname, cls, raw[pname], top["dt"])
    return name, top["dt"], sections


def _join(names: list[str]) -> str:
    return names[0] if len(names) == 1 else f"{', '.join(names[:-1])} and {names[-1]}"


def _subsection(pname: str, cls: type, raw: Any, dt: float) -> dict[str, Any]:
    where = f"planner.{pname}"
    if isinstance(raw, dict):
        for key in raw:
            if key in SHARED_SETTINGS:
                raise ConfigError(f"{where}.{key}: shared by every planner; write it as planner.{key}")
            if key not in _own_settings(pname):
                owners = [o for o in _owners(key) if o != pname]
                hint = (f" (it is a setting of {_join(owners)}: planner.{owners[0]}.{key})" if owners
                        else did_you_mean(key, _own_settings(pname)))
                raise ConfigError(f"{where}.{key}: not a setting of {pname}{hint}")
    values = {k: v for k, v in validate_section(where, raw, _own_settings(pname)).items() if v is not None}
    try:
        cls.Settings(dt=dt, **values)
    except SettingsError as exc:
        raise ConfigError(f"{_where(pname, exc.field)}: {exc.reason}") from None
    return values


def _robot_echo(sec: dict, robot: Robot, q_init: np.ndarray) -> dict[str, Any]:
    """The robot section as resolved: the source given, the frame, task, start and locked joints used."""
    source = {"urdf": sec["urdf"]} if sec["urdf"] is not None else {"name": sec["name"]}
    return {**source, "ee_frame": robot.ee_frame, "task": robot.task, "q_init": q_init.tolist(),
            "locked_joints": list(robot.locked_joints), "max_acceleration": robot.acceleration_limit.tolist(),
            "gravity": robot.gravity.tolist(), "base": base_echo(robot),
            **({"torque_weights": robot.torque_weights.tolist()} if robot.torque_weights is not None else {}),
            **({"max_effort": robot.effort_limit.tolist()} if sec["max_effort"] is not None else {})}


def _path_echo(sec: dict) -> dict[str, Any]:
    """The path section as resolved: keys that do not apply to its type (left null) are dropped.

    A samples path keeps only its own keys (its duration comes from the file)."""
    if sec["type"] == "samples":
        return {k: sec[k] for k in SAMPLES_KEYS}
    return {k: v for k, v in sec.items() if v is not None and k not in ("file", "rest")}


def _default_srdf(sec: dict) -> str | None:
    """The registry's SRDF of an arm loaded by name (its disabled collision pairs), else None."""
    entry = registry.lookup(sec["name"]) if sec["name"] is not None else None
    return str(registry.robots_dir() / entry.srdf) if entry is not None and entry.srdf else None


def _robot(sec: dict, base: Path | None) -> Robot:
    if (sec["urdf"] is None) == (sec["name"] is None):
        raise ConfigError("robot: give exactly one of urdf (a file) or name (an example-robot-data arm)")
    if sec["urdf"] is not None:
        p = Path(sec["urdf"])
        if not p.is_absolute() and base is not None:
            p = (base / p).resolve()
        sec["urdf"] = source = str(p)
    else:
        source = sec["name"]
    robot = load_robot(source, sec["ee_frame"], sec["task"], sec["locked_joints"], base)
    for key, unit, limit in (("max_acceleration", "rad/s^2 (m/s^2 for sliding joints)", robot.set_acceleration_limit),
                             ("max_effort", "N m (N for sliding joints)", robot.set_effort_limit)):
        values = sec[key]
        if values is None:
            continue
        if len(values) not in (1, robot.nv) or not all(v > 0 for v in values):
            raise ConfigError(f"robot.{key}: give one number or {robot.nv} (one per joint of {robot.name}), each > 0, "
                              f"in {unit}; got {values}")
        limit(values if len(values) == robot.nv else values[0])
    return robot


def set_dynamics(robot: Robot, sec: dict[str, Any], motors: Any = None) -> None:
    """Give ``robot`` the dynamics of a robot section and a ``motors:`` section (a config's, or a result's echo).

    ``gravity`` (m/s^2, world frame; default Pinocchio's -9.81 z), ``torque_weights`` (W of the
    torque cost; default identity) and the motors (:mod:`pmke.model.motors`); each is set, given or not.
    """
    g = sec.get("gravity")
    if g is not None and len(g) != 3:
        raise ConfigError(f"robot.gravity: give 3 numbers (m/s^2, world frame), got {len(g)}")
    robot.set_gravity(DEFAULT_GRAVITY if g is None else g)
    w = sec.get("torque_weights")
    if w is not None and (len(w) not in (1, robot.nv) or not all(x >= 0 for x in w) or not any(x > 0 for x in w)):
        raise ConfigError(f"robot.torque_weights: give one number or {robot.nv} (one per joint of {robot.name}), "
                          f"each >= 0 and not all 0; got {w}")
    robot.torque_weights = None if w is None else np.array(w * robot.nv if len(w) == 1 else w, float)
    robot.motors = motors_from_section(motors, [j.name for j in robot.joints])


def _q_init(sec: dict, robot: Robot) -> np.ndarray:
    if sec["q_init"] is None:
        return np.clip(np.zeros(robot.nv), robot.lower, robot.upper)
    q = np.asarray(sec["q_init"], float)
    if q.shape != (robot.nv,):
        raise ConfigError(f"robot.q_init: {robot.name} has {robot.nv} joints, q_init has {len(q)} values")
    bad = np.flatnonzero((q < robot.lower - 1e-9) | (q > robot.upper + 1e-9))
    if bad.size:
        j = robot.joints[bad[0]]
        raise ConfigError(
            f"robot.q_init[{bad[0]}]: {q[bad[0]]} is outside the limits of {j.name} [{j.lower}, {j.upper}]"
        )
    return q


def _path(sec: dict, robot: Robot, q_init: np.ndarray) -> TimedPath:
    for key in _NEEDS[sec["type"]]:
        if sec[key] is None:
            raise ConfigError(f"path.{key}: required for a {sec['type']} path")
    placement = robot.frame_placement(q_init)
    start = robot.task_vector(placement)[: 2 if robot.task == "xy" else 3]
    geometry = build_geometry(sec, start)
    orientation = robot.task_vector(placement)[3:] if robot.task == "pose" else None
    return TimedPath(geometry, sec["duration"], orientation)
