"""pmke: energy-optimal redundancy resolution (Predictive Minimization of Kinetic Energy).

Data flows one way: config -> robot, path, planner -> motion -> metrics ->
report, plots, replay.
"""

from .api import plan
from .bench import bench
from .compare import format_table, run_compare
from .config import Config, config_from_dict, load_config
from .costs import COSTS, Cost, get_cost
from .exceptions import (
    ConfigError,
    PathError,
    PlannerError,
    PmkeError,
    ResultError,
    RobotError,
    SettingsError,
    SweepError,
)
from .export import export, trajectory
from .model import ArmModel
from .planners import PLANNERS, GlobalSettings, LSVSettings, PMKESettings, make_planner
from .result import Result, load_result
from .robot import Robot, load_robot

__all__ = [
    "COSTS", "PLANNERS", "ArmModel", "Config", "ConfigError", "Cost", "GlobalSettings", "LSVSettings",
    "PMKESettings", "PathError", "PlannerError", "PmkeError", "Result", "ResultError", "Robot", "RobotError",
    "SettingsError", "SweepError", "bench", "config_from_dict", "export", "format_table", "get_cost",
    "load_config", "load_result",
    "load_robot", "load_sweep", "make_planner", "plan", "run_compare", "run_sweep", "trajectory", "tune",
]

_LAZY = {"run_sweep": "pmke.sweep", "load_sweep": "pmke.sweep", "tune": "pmke.sweep.tune"}


def __getattr__(name: str):
    """``pmke.run_sweep``, ``pmke.load_sweep`` and ``pmke.tune``, imported on first use (Dask, Arrow
    and pandas are not loaded by a plain ``pmke run``)."""
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'pmke' has no attribute {name!r}")
