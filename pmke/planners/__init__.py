"""The planners, by name: LSV, PMKE and the global optimum share one interface."""

from __future__ import annotations

from ..exceptions import ConfigError, did_you_mean
from ..robot import Robot
from ..schema import Field
from .base import COMMON_FIELDS, Planner, Tracker, run_tracking
from .global_opt import GlobalOptimum
from .lsv import LSV
from .pmke import PMKE

PLANNERS: dict[str, type] = {"lsv": LSV, "pmke": PMKE, "global": GlobalOptimum}


def planner_fields() -> dict[str, Field]:
    """Every key the ``planner`` section accepts: the common ones and each planner's."""
    fields = dict(COMMON_FIELDS)
    for cls in PLANNERS.values():
        fields.update(cls.FIELDS)
    return fields


def check_name(name: str) -> type:
    """The planner class called ``name``, or a ConfigError with the nearest name."""
    if name not in PLANNERS:
        hint = did_you_mean(name, PLANNERS)
        raise ConfigError(f"planner.name: unknown planner '{name}'{hint}; known: {', '.join(PLANNERS)}")
    return PLANNERS[name]


def check_params(name: str, params: dict, duration: float) -> None:
    """Load-time checks of the planner section for planner ``name`` (and the planners it runs)."""
    cls = check_name(name)
    for c in (cls, *getattr(cls, "USES", ())):
        if hasattr(c, "check"):
            c.check(params, duration)


def unsupported(name: str, robot: Robot) -> str | None:
    """Why planner ``name`` cannot run on ``robot`` (its task included), or None."""
    cls = check_name(name)
    return cls.supports(robot) if hasattr(cls, "supports") else None


def make_planner(name: str, params: dict) -> Planner:
    """An instance of the planner ``name`` configured from the ``planner`` section."""
    cls = check_name(name)
    return cls(**{k: v for k, v in params.items() if k != "name"})


__all__ = ["PLANNERS", "Planner", "Tracker", "check_name", "check_params", "make_planner", "planner_fields",
           "run_tracking", "unsupported"]
