"""pmke: energy-optimal redundancy resolution (Predictive Minimization of Kinetic Energy).

Data flows one way: config -> robot, path, planner -> motion -> metrics ->
report, plots, replay.
"""

from .api import plan
from .bench import bench
from .compare import format_table, run_compare
from .config import Config, config_from_dict, load_config
from .costs import COSTS, Cost, get_cost
from .exceptions import ConfigError, PathError, PlannerError, PmkeError, ResultError, RobotError, SettingsError
from .export import export, trajectory
from .model import ArmModel
from .planners import PLANNERS, GlobalSettings, LSVSettings, PMKESettings, make_planner
from .result import Result, load_result
from .robot import Robot, load_robot

__all__ = [
    "COSTS", "PLANNERS", "ArmModel", "Config", "ConfigError", "Cost", "GlobalSettings", "LSVSettings",
    "PMKESettings", "PathError", "PlannerError", "PmkeError", "Result", "ResultError", "Robot", "RobotError",
    "SettingsError", "bench", "config_from_dict", "export", "format_table", "get_cost", "load_config", "load_result",
    "load_robot", "make_planner", "plan", "run_compare", "trajectory",
]
