"""``pmke tune``: PMKE's prediction step, horizon and update interval, swept on one config's path.

Every combination of the ranges that PMKE's settings accept on the config (the update
interval and prediction step whole multiples of dt, ...) is one task; so are the paper's
PMKE (its Table 2 defaults), WPINV where the cost has a metric, and GLOBAL (the best a
motion can do). The tuned setting is the valid PMKE run of least cost; ``tuned.yaml`` is
the config with those settings, ``results.parquet`` and ``summary.md`` the sweep's.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from ..config import config_field, load_config
from ..exceptions import ConfigError, SettingsError, SweepError
from ..output import write_text_atomic
from ..planners import PLANNERS
from ..yamlio import read_yaml
from .run import SweepRun, run_sweep
from .spec import sweep_from_dict
from .summary import with_ratios

RANGES: dict[str, list] = {"prediction_step": [0.25, 0.5, 1.0, 2.0], "horizon": [2, 4, 6, 8],
                           "update_interval": [0.25, 0.5, 1.0]}


@dataclass
class Tuned:
    """The tuned settings, their cost, and the references' costs (None: no valid run)."""

    settings: dict[str, Any]
    cost: str
    energy: float
    references: dict[str, float | None]
    config: Path
    run: SweepRun


def tune(config: str | Path, out: str | Path, ranges: dict[str, list] | None = None, with_global: bool = True,
         **run: Any) -> Tuned:
    """Sweep PMKE's window settings on ``config`` (``pmke tune``); ``run`` goes to :func:`run_sweep`."""
    path = Path(config)
    cfg = load_config(path)
    ranges = {**RANGES, **(ranges or {})}
    cost = cfg.settings("pmke").cost
    combos = [c for c in _combos(ranges) if _accepted(cfg, c)]
    if not combos:
        raise SweepError("tune: no combination of the ranges is a valid PMKE setting on this config")
    refs = ["pmke_paper", *(["wpinv"] if _wpinv_minimises(cfg, cost) else []), *(["global"] if with_global else [])]
    sweep = sweep_from_dict({"configs": [str(path.resolve())], "planners": ["pmke", *refs], "baseline": "pmke",
                             "cost": cost, "grid": {f"planner.pmke.{k}": v for k, v in ranges.items()}})
    sweep.combos = [{f"planner.pmke.{k}": v for k, v in c.items()} for c in combos]
    res = run_sweep(sweep, out, **run)
    rows = with_ratios(res.rows, sweep.keys, "pmke", cost)
    best = _best(rows, cost)
    settings = {k.removeprefix("planner.pmke."): _plain(k, best[k]) for k in sweep.keys}
    references = {p: _least(rows, p, cost) for p in refs}
    tuned = write_text_atomic(Path(out) / "tuned.yaml", yaml.safe_dump(_tuned_raw(path, settings), sort_keys=False))
    return Tuned(settings, cost, float(best[f"cost.{cost}"]), references, tuned, res)


def _combos(ranges: dict[str, list]) -> list[dict[str, Any]]:
    out: list[dict[str, Any]] = [{}]
    for key, values in ranges.items():
        out = [{**c, key: v} for c in out for v in values]
    return out


def _accepted(cfg: Any, combo: dict[str, Any]) -> bool:
    try:
        cfg.with_planner({"name": "pmke", "dt": cfg.dt, "pmke": combo}).settings("pmke").check_duration(
            cfg.path.duration)
    except (ConfigError, SettingsError):
        return False
    return True


def _wpinv_minimises(cfg: Any, cost: str) -> bool:
    """Whether the config's WPINV weights its step by ``cost`` (a cost without a metric has no WPINV)."""
    try:
        return cfg.settings("wpinv").cost == cost and not PLANNERS["wpinv"].supports(cfg.robot)
    except ConfigError:
        return False


def _best(rows: Any, cost: str) -> Any:
    sel = rows[(rows["planner"] == "pmke") & (rows["status"] == "ok")]
    if sel.empty:
        raise SweepError("tune: no PMKE setting gave a valid motion; see summary.md")
    return sel.loc[sel[f"cost.{cost}"].idxmin()]


def _least(rows: Any, planner: str, cost: str) -> float | None:
    sel = rows[(rows["planner"] == planner) & (rows["status"] == "ok")]
    return float(sel[f"cost.{cost}"].min()) if len(sel) else None


def _plain(key: str, v: Any) -> Any:
    """A table value as the config writes it (pandas makes a nullable whole-number column float)."""
    v = v.item() if hasattr(v, "item") else v
    return int(v) if config_field(key)[0].kind == "int" else v


def _tuned_raw(path: Path, settings: dict[str, Any]) -> dict[str, Any]:
    """The config file's mapping with the tuned PMKE settings, its relative files made absolute."""
    raw = read_yaml(path)
    for section, key in (("robot", "urdf"), ("path", "file")):
        sec = raw.get(section) or {}
        if isinstance(sec.get(key), str) and not Path(sec[key]).is_absolute():
            sec[key] = str((path.parent / sec[key]).resolve())
    planner = raw.setdefault("planner", {}) or {}
    raw["planner"] = planner
    planner["name"] = "pmke"
    planner["pmke"] = {**(planner.get("pmke") or {}), **settings}
    return raw

