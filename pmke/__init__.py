"""pmke: energy-optimal redundancy resolution (Predictive Minimization of Kinetic Energy).

Data flows one way: config -> robot, path, planner -> motion -> metrics ->
report, plots, replay.
"""

from .api import plan
from .bench import bench
from .compare import format_table, run_compare
from .config import Config, config_from_dict, load_config
from .exceptions import ConfigError, PathError, PmkeError, ResultError, RobotError
from .result import Result, load_result
from .robot import Robot, load_robot

__all__ = [
    "Config", "ConfigError", "PathError", "PmkeError", "Result", "ResultError", "Robot", "RobotError",
    "bench", "config_from_dict", "format_table", "load_config", "load_result", "load_robot", "plan", "run_compare",
]
