"""Typed settings, one frozen dataclass per planner; every default is written here once.

Each field's metadata gives its unit and its check; construction checks every
value (:class:`~pmke.exceptions.SettingsError` names the field), so settings
made in Python are held to the same rules as settings read from a file.
Nothing here knows of config files: the config layer maps a file's
``planner.NAME`` section onto these classes and adds where a bad value stands.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pmke.costs import COSTS, UnknownCost, get_cost
from pmke.exceptions import SettingsError

MAX_HORIZON = 50  # window NLP size grows as h^2 n; beyond this a typo, not a plan


def _positive(v: float) -> str | None:
    return None if v > 0 else f"must be > 0 (got {v})"


def _at_least(k: int):
    return lambda v: None if v >= k else f"must be >= {k} (got {v})"


def _between(lo: int, hi: int):
    return lambda v: None if lo <= v <= hi else f"must be between {lo} and {hi} (got {v})"


def _fraction(v: float) -> str | None:
    return None if 0 < v <= 1 else f"must be above 0 and at most 1 (got {v})"


def _share(v: float) -> str | None:
    return None if 0 <= v <= 1 else f"must be at least 0 and at most 1 (got {v})"


def _margin(v: float) -> str | None:
    return None if 0 <= v < 0.5 else f"must be at least 0 and below 0.5 (got {v})"


def _named_cost(v: str) -> str | None:
    if v in COSTS:
        return None
    if "+" in v or "*" in v:  # a weighted sum of costs of the velocities
        try:
            get_cost(v)
        except UnknownCost as exc:
            return str(exc)
        return None
    return f"'{v}' is not one of {', '.join(COSTS)} (or a weighted sum, e.g. kinetic_energy + 10 * base_rate)"


def _known_cost(v: str) -> str | None:
    problem = _named_cost(v)
    if problem is None:
        c = get_cost(v).as_metric()
        if c is not None and not c.definite:
            return (f"'{v}' is only semidefinite (joint motions that do not turn the base cost nothing): add a "
                    f"definite cost, e.g. kinetic_energy + 10 * base_rate")
    return problem


def _metric_cost(v: str) -> str | None:
    known = _known_cost(v)
    if known or get_cost(v).as_metric() is not None:
        return known
    metric = [k for k, c in COSTS.items() if c.as_metric() is not None]
    return f"'{v}' has no instantaneous weighting (its rate is not 1/2 qd'W(q)qd); wpinv takes {', '.join(metric)}"


def whole_multiple(value: float, step: float) -> int | None:
    """``value / step`` when it is a whole number of at least 1 (to 1e-6), else None."""
    k = value / step
    if not np.isfinite(k):  # a value so large that the ratio overflows is no whole number of steps either
        return None
    return int(round(k)) if abs(k - round(k)) <= 1e-6 and round(k) >= 1 else None


def setting(default: Any, unit: str, doc: str, check=None) -> Any:
    """A settings field with its unit, one line of documentation and an optional check."""
    return field(default=default, metadata={"unit": unit, "doc": doc, "check": check})


@dataclass(frozen=True)
class TrackerSettings:
    """The IK step of eq. (2), which every planner tracks the path with."""

    dt: float = setting(0.01, "s", "IK step (shared by all planners of a config)", _positive)
    singular_threshold: float = setting(
        1e-2, "m/rad", "smallest singular value of J below which a step is damped and the run flagged singular",
        _positive)
    corrections: int = setting(1, "", "Gauss-Newton corrections per IK step", _between(0, 10))

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            check = f.metadata.get("check")
            problem = check(getattr(self, f.name)) if check else None
            if problem:
                raise SettingsError(f.name, problem)

    def check_duration(self, duration: float) -> None:
        """Checks that need the path's duration T (s): step sizes that are whole multiples of dt."""

    def whole_steps(self, name: str) -> int:
        """Setting ``name`` (s) as a whole number of IK steps, or a SettingsError."""
        value = getattr(self, name)
        k = whole_multiple(value, self.dt)
        if k is None:
            raise SettingsError(name, f"{value} s is not a whole multiple of dt = {self.dt} s")
        return k

    def as_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class LSVSettings(TrackerSettings):
    """LSV: the plain pseudoinverse; only the IK step's settings."""


@dataclass(frozen=True)
class WPinvSettings(TrackerSettings):
    """WPINV: the cost-weighted pseudoinverse (the inertia-weighted one for kinetic energy)."""

    cost: str = setting("kinetic_energy", "", "the cost whose rate each step minimises (a velocity metric)",
                        _metric_cost)


# of each joint's range: a torque window's samples kept off the position limits, where gravity loads the
# arm least and the IK step would have no room left to brake and take over the task (docs/pmke.md)
TORQUE_LIMIT_MARGIN = 0.05
TORQUE_STEERING_BRAKE = 0.25  # of the deceleration: the same room, left by the steering (docs/pmke.md)
_COST = setting("kinetic_energy", "", "the cost minimised (see pmke.costs)", _known_cost)


def _one_of(*choices: str):
    return lambda v: None if v in choices else f"'{v}' is not one of {', '.join(choices)}"


def _optional(check):
    return lambda v: None if v is None else check(v)


# What method: paper and method: improved mean where a PMKE setting is left out (None).
PMKE_METHODS: dict[str, dict[str, Any]] = {
    "paper": {"prediction_step": 1.0, "horizon": 2, "update_interval": 0.5, "steering": "euclidean",
              "receding_end": False},
    "improved": {"prediction_step": 1.0, "horizon": 6, "update_interval": 0.5, "steering": "metric",
                 "receding_end": True},
}


@dataclass(frozen=True)
class PMKESettings(TrackerSettings):
    """PMKE. ``method: paper`` is the paper's Table 1 with its Table 2's defaults;
    ``method: improved`` (the default) changes the defaults marked "by method" (see docs/pmke.md).

    A setting given explicitly wins over its method's default.
    """

    cost: str = _COST
    method: str = setting("improved", "", "improved (the default) or paper (the paper's Table 1 and 2 exactly)",
                          _one_of(*PMKE_METHODS))
    prediction_step: float | None = setting(None, "s", "dT, spacing of the predicted samples (by method: 1)",
                                            _optional(_positive))
    horizon: int | None = setting(None, "", "h, number of predicted samples; prediction window h dT "
                                  "(by method: paper 2, improved 6)", _optional(_between(1, MAX_HORIZON)))
    update_interval: float | None = setting(None, "s", "I, time between window optimisations (by method: 0.5)",
                                            _optional(_positive))
    steering: str | None = setting(
        None, "", "null-space steering toward the prediction in the cost's metric (metric) or in joint space "
        "(euclidean, the paper's eq. 2) (by method: paper euclidean, improved metric)",
        _optional(_one_of("metric", "euclidean")))
    receding_end: bool | None = setting(
        None, "", "keep updating to the end of the path, the window cut at T (true), or follow the last "
        "prediction once the time left is the window (false, the paper) (by method: paper false, improved true)")
    steering_brake: float | None = setting(
        None, "", "the steering brakes toward a position limit at this fraction of the acceleration limit, "
        f"leaving the rest to the task (0: the IK step's own braking alone; default: {TORQUE_STEERING_BRAKE} "
        "for a cost of the torques, 0 otherwise; docs/pmke.md)", _optional(_share))
    limit_margin: float | None = setting(
        None, "", "the window's samples stay this fraction of each joint's range inside its position limits "
        f"(default: {TORQUE_LIMIT_MARGIN} for a cost of the torques, 0 otherwise; docs/pmke.md)",
        _optional(_margin))
    interval_check: bool | None = setting(
        None, "", "play each window's update interval out before its prediction steers the arm, and where it "
        "misses the path let the previous prediction go on (default: true for a cost of the torques, false "
        "otherwise; docs/pmke.md)")
    solver: str = setting("newton", "", "window solver: newton (structured SQP) or slsqp (scipy)",
                          _one_of("newton", "slsqp"))
    max_iterations: int = setting(200, "", "iteration cap per window optimisation", _at_least(1))
    torque_window: str = setting(
        "spline", "", "a cost of the torques in the window: on the prediction spline the tracker follows "
        "(spline) or on the samples' second differences (samples, the first version)",
        _one_of("spline", "samples"))

    def __post_init__(self) -> None:
        super().__post_init__()
        for name, value in PMKE_METHODS[self.method].items():
            if getattr(self, name) is None:
                object.__setattr__(self, name, value)  # frozen: resolved once, here
        torques = get_cost(self.cost).of_torques
        if self.limit_margin is None:
            object.__setattr__(self, "limit_margin", TORQUE_LIMIT_MARGIN if torques else 0.0)
        if self.steering_brake is None:
            object.__setattr__(self, "steering_brake", TORQUE_STEERING_BRAKE if torques else 0.0)
        if self.interval_check is None:
            object.__setattr__(self, "interval_check", torques)

    def check_duration(self, duration: float) -> None:
        self.whole_steps("update_interval")
        self.whole_steps("prediction_step")


@dataclass(frozen=True)
class PaperPMKESettings(PMKESettings):
    """PMKE as the paper has it: ``method: paper`` by default (Table 1, Table 2's values)."""

    method: str = setting("paper", "", "paper (the default here) or improved", _one_of(*PMKE_METHODS))


@dataclass(frozen=True)
class GlobalSettings(TrackerSettings):
    """GLOBAL, the multi-start whole-path optimum (see docs/global.md)."""

    cost: str = _COST
    time_limit: float = setting(60.0, "s", "wall-clock cap; past it the best motion so far is returned", _positive)
    dp_knots: int = setting(40, "", "coarse time intervals of the self-motion sweep", _at_least(1))
    dp_step: float = setting(0.05, "rad", "spacing of the sweep's self-motion samples", _positive)
    dp_span: float = setting(2 * np.pi, "rad", "half-width of the joint box around q_init the sweep samples",
                             _positive)
    coarse_factor: int = setting(5, "", "the coarse polishing grid keeps every k-th IK sample", _at_least(1))
    random_starts: int = setting(4, "", "random null-space drift starts", _at_least(0))
    polish_iterations: int | None = setting(
        None, "", "Newton iteration cap per polish (by cost: 60 for a velocity metric, 200 for a cost of the "
        "torques, whose Gauss-Newton steps converge more slowly)", _optional(_at_least(1)))

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.polish_iterations is None:
            metric = get_cost(self.cost).as_metric() is not None
            object.__setattr__(self, "polish_iterations", 60 if metric else 200)


def settings_fields(cls: type[TrackerSettings]) -> list[dataclasses.Field]:
    """The settings of a planner's settings class, in declaration order."""
    return list(dataclasses.fields(cls))
