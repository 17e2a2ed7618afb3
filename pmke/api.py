"""The Python API, mirroring the command line: load a config, plan, compare."""

from __future__ import annotations

import time
from pathlib import Path, PurePath

import numpy as np

from pmke.config.runfile import Config, config_from_dict, load_config
from pmke.evaluate import metrics, validate
from pmke.exceptions import ConfigError
from pmke.io.result import Result
from pmke.planners import Progress, make_planner
from pmke.planners.motion import Motion


def as_config(config: Config | dict | str | Path) -> Config:
    """A :class:`Config` from a Config, a mapping (:func:`config_from_dict`) or a YAML file's path."""
    if isinstance(config, Config):
        return config
    if isinstance(config, dict):
        return config_from_dict(config)
    if not isinstance(config, (str, PurePath)):
        raise ConfigError(f"config: expected a Config, a mapping or the path of a YAML run file, got "
                          f"{type(config).__name__}")
    return load_config(config)


def plan(config: Config | dict | str | Path, planner: str | None = None, progress: Progress | None = None) -> Result:
    """Run one planner on a configuration (``pmke run``); the result is checked and says so in ``status``.

    Args:
        config: a :class:`Config`, a mapping like a run file's, or the path of a YAML run file.
        planner: planner name (``lsv``, ``pmke``, ``global``); default: the config's.
        progress: called with a line of text now and then on long work (GLOBAL);
            default: silent.
    """
    if planner is not None and not isinstance(planner, str):
        raise ConfigError(f"planner: expected a planner name such as 'pmke', got {type(planner).__name__} "
                          f"{planner!r}"[:200])
    if progress is not None and not callable(progress):
        raise ConfigError(f"progress: expected a function of one line of text, got {type(progress).__name__}")
    config = as_config(config)
    name = planner or config.planner
    solver = make_planner(name, config.settings(name), progress)
    start = time.perf_counter()
    motion = solver.plan(config.robot, config.path, config.q_init)
    return judge(config, name, motion, time.perf_counter() - start)


def judge(config: Config, planner: str, motion: Motion, wall: float) -> Result:
    """The checked result of ``planner``'s ``motion`` on ``config`` (metrics, verdict), ``wall`` s to make it."""
    with np.errstate(over="ignore", invalid="ignore"):  # an overflow is the verdict's numerical_error
        s = metrics.series(config.robot, motion)
        summary = metrics.summary(config.robot, motion, s)
    verdict = validate.check(config.robot, motion, summary, config.settings(planner).singular_threshold)
    return Result(planner, config.robot.name, motion, summary, s, config.echo(planner), wall, verdict.status,
                  verdict.reason)
