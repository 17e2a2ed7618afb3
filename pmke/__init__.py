"""pmke: energy-optimal redundancy resolution (Predictive Minimization of Kinetic Energy).

Data flows one way: config -> robot, path, planner -> motion -> metrics ->
report, plots, replay.
"""

from pmke import compat
from pmke.api import plan
from pmke.config.runfile import Config, config_from_dict, load_config
from pmke.config.schema import run_file_schema
from pmke.costs import COSTS, Cost, get_cost
from pmke.exceptions import (
    ConfigError,
    PathError,
    PlannerError,
    PmkeError,
    ResultError,
    RobotError,
    SettingsError,
    SweepError,
)
from pmke.io.export import export, trajectory
from pmke.io.result import Result, load_result
from pmke.model.interface import ArmModel
from pmke.model.robot import Robot, load_robot
from pmke.online import Command, Controller, StreamError
from pmke.planners import PLANNERS, GlobalSettings, LSVSettings, PMKESettings, make_planner
from pmke.studies.bench import bench
from pmke.studies.compare import format_table, run_compare

__all__ = [
    "COSTS", "PLANNERS", "ArmModel", "Command", "Config", "ConfigError", "Controller", "Cost", "GlobalSettings",
    "LSVSettings",
    "PMKESettings", "PathError", "PlannerError", "PmkeError", "Result", "ResultError", "Robot", "RobotError",
    "SettingsError", "StreamError", "SweepError", "bench", "config_from_dict", "export", "format_table", "get_cost",
    "load_config", "load_result",
    "load_robot", "load_sweep", "make_planner", "plan", "run_compare", "run_file_schema", "run_sweep", "trajectory",
    "tune",
]

_LAZY = {"run_sweep": "pmke.sweep", "load_sweep": "pmke.sweep", "tune": "pmke.sweep.tune"}


def __getattr__(name: str):
    """``pmke.run_sweep``, ``pmke.load_sweep`` and ``pmke.tune``, imported on first use (Dask, Arrow
    and pandas are not loaded by a plain ``pmke run``)."""
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'pmke' has no attribute {name!r}")


compat.install()  # the module paths of pmke 0.1 for one release (pmke.robot, pmke.config, ...)
