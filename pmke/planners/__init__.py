"""The planners, by name. Registering a planner is one line in :data:`PLANNERS`.

Each planner is a :class:`~pmke.planners.base.Planner` with a typed settings
class (:mod:`pmke.planners.settings`): ``PLANNERS[name](settings).plan(model, path, q_init)``.
"""

from __future__ import annotations

from pmke.exceptions import PlannerError, did_you_mean, expect_name
from pmke.planners.base import Planner, Progress, Tracker, run_tracking
from pmke.planners.lsv import LSV
from pmke.planners.predictive.planner import PMKE, PaperPMKE
from pmke.planners.settings import GlobalSettings, LSVSettings, PMKESettings, TrackerSettings, WPinvSettings
from pmke.planners.wholepath.planner import GlobalOptimum
from pmke.planners.wpinv import WeightedPinv

PLANNERS: dict[str, type[Planner]] = {cls.name: cls for cls in (LSV, WeightedPinv, PMKE, PaperPMKE, GlobalOptimum)}

SHARED_SETTINGS = ("dt",)  # one value for every planner of a config: they plan on one time grid


def planner_class(name: str) -> type[Planner]:
    """The planner class called ``name``, or a PlannerError with the nearest name."""
    if expect_name("planner", name, PlannerError) not in PLANNERS:
        raise PlannerError(f"unknown planner '{name}'{did_you_mean(name, PLANNERS)}; known: {', '.join(PLANNERS)}")
    return PLANNERS[name]


def make_planner(name: str, settings: TrackerSettings | None = None, progress: Progress | None = None) -> Planner:
    """An instance of planner ``name`` with ``settings`` (default: its defaults)."""
    return planner_class(name)(settings, progress)


__all__ = ["PLANNERS", "SHARED_SETTINGS", "GlobalOptimum", "GlobalSettings", "LSV", "LSVSettings", "PMKE",
           "PMKESettings", "PaperPMKE", "Planner", "Progress", "Tracker", "TrackerSettings", "WPinvSettings",
           "WeightedPinv", "make_planner", "planner_class", "run_tracking"]
