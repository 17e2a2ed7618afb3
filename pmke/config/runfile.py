"""YAML run configurations: the whole file, section by section (each in its own module, see
:mod:`pmke.config`), checked before anything runs, onto a :class:`Config`.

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

from pmke.config.base_section import free_base
from pmke.config.fields import Field, plain, validate_section
from pmke.config.path_files import sampled_duration, sampled_path
from pmke.config.path_section import PATH_FIELDS, path_echo, path_from_section
from pmke.config.planner_section import own_settings, planner_section, setting_where
from pmke.config.robot_section import (
    DEFAULT_GRAVITY,
    ROBOT_FIELDS,
    default_srdf,
    q_init_from_section,
    robot_echo,
    robot_from_section,
    set_dynamics,
    split_robot,
)
from pmke.config.scene_section import attach_collision
from pmke.config.yamlio import read_yaml
from pmke.costs import get_cost
from pmke.evaluate.reach import check_clear_path, check_model, check_reachable
from pmke.exceptions import ConfigError, PmkeError, SettingsError, did_you_mean
from pmke.model.robot import Robot
from pmke.paths.curves import TimedPath
from pmke.planners import PLANNERS, SHARED_SETTINGS, TrackerSettings, planner_class
from pmke.planners.settings import whole_multiple

__all__ = ["DEFAULT_GRAVITY", "PATH_FIELDS", "ROBOT_FIELDS", "Config", "config_field", "config_from_dict",
           "load_config", "set_dynamics"]

MAX_STEPS = 1_000_000  # a run beyond this is a typo, not a plan
SECTIONS = ("robot", "path", "planner", "motors", "scene")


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
            raise ConfigError(f"{setting_where(name, exc.field)}: {exc.reason}") from None
        return settings

    def with_planner(self, raw: Any) -> Config:
        """This run under another ``planner`` section of the same ``dt``: robot, path and start are reused
        (a sweep's worker plans many settings on one loaded arm)."""
        name, dt, sections = planner_section(raw)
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
    robot_raw, bsec, raw_collision = split_robot(raw.get("robot"))
    rsec = validate_section("robot", robot_raw, ROBOT_FIELDS)
    psec = validate_section("path", raw.get("path"), PATH_FIELDS)
    if psec["type"] == "samples":
        psec["duration"] = sampled_duration(raw["path"], psec, base)
    if not psec["duration"] > 0:
        raise ConfigError(f"path.duration: must be > 0 (got {psec['duration']})")
    name, dt, sections = planner_section(raw.get("planner"))
    if psec["duration"] / dt > MAX_STEPS:
        raise ConfigError(f"planner.dt: {dt} s over {psec['duration']} s is more than {MAX_STEPS:,} IK steps")
    n_steps = _whole_steps(psec["duration"], dt)
    robot = robot_from_section(rsec, base)
    set_dynamics(robot, rsec, raw.get("motors"))
    q_init = q_init_from_section(rsec, robot)
    if bsec is not None:
        robot = free_base(bsec, robot, rsec["gravity"]).at_start(q_init)
    check_model(robot, q_init)
    collision_echo = attach_collision(robot, raw_collision, raw.get("scene"), base, q_init, default_srdf(rsec))
    path = sampled_path(psec, robot, q_init) if psec["type"] == "samples" else path_from_section(psec, robot, q_init)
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
    cfg.data = {"robot": {**robot_echo(rsec, robot, q_init), "collision": collision_echo.get("collision")},
                "path": path_echo(psec), "steps": n_steps, "motors": robot.motors.as_dict(),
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
        own = own_settings(parts[1])
        if parts[2] not in own:
            raise ConfigError(f"{dotted}: not a setting of {parts[1]}{did_you_mean(parts[2], own)}")
        return own[parts[2]], parts[1]
    raise ConfigError(f"{dotted}: not a config key; write robot.KEY, path.KEY, planner.dt or planner.PLANNER.KEY")


def _whole_steps(duration: float, dt: float) -> int:
    k = whole_multiple(duration, dt)
    if k is None:
        raise ConfigError(f"path.duration: {duration} s is not a whole multiple of planner.dt = {dt} s")
    return k


