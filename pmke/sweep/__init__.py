"""Sweeps: many planner runs over configs, grids of settings and random paths, on Dask, into one table."""

from pmke.sweep.run import SweepRun, run_sweep, run_task
from pmke.sweep.spec import Sweep, Task, load_sweep, sweep_from_dict

__all__ = ["Sweep", "SweepRun", "Task", "load_sweep", "run_sweep", "run_task", "sweep_from_dict"]
