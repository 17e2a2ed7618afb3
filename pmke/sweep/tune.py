"""``pmke tune``: PMKE's prediction step, horizon and update interval, swept on one config's path.

Every combination of the ranges that PMKE's settings accept on the config (the update
interval and prediction step whole multiples of dt, ...) is one task; so are the paper's
PMKE (its Table 2 defaults), WPINV where the cost has a metric, and GLOBAL (the best a
motion can do). The tuned setting is the valid PMKE run of least cost; ``tuned.yaml`` is
the config with those settings, ``results.parquet`` and ``summary.md`` the sweep's.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd
import yaml

from pmke.config.runfile import config_field, config_from_dict, load_config
from pmke.config.yamlio import read_yaml
from pmke.exceptions import ConfigError, SettingsError, SweepError, did_you_mean, expect_path
from pmke.io.staging import write_text_atomic
from pmke.planners import PLANNERS
from pmke.sweep.run import SweepRun, run_sweep
from pmke.sweep.spec import TOP_KEYS, Sweep, load_sweep, sweep_from_dict

RANGES: dict[str, list] = {"prediction_step": [0.25, 0.5, 1.0, 2.0], "horizon": [2, 4, 6, 8],
                           "update_interval": [0.25, 0.5, 1.0]}


@dataclass
class Tuned:
    """The tuned settings; the tuned PMKE's cost (the median over the paths of a family) and its relative
    difference to each reference, ``tuned / reference - 1`` (the median over the paths; None: no valid pair)."""

    settings: dict[str, Any]
    cost: str
    energy: float
    references: dict[str, float | None]
    paths: int
    config: Path
    run: SweepRun


def tune(source: str | Path, out: str | Path, ranges: dict[str, list] | None = None, with_global: bool = True,
         **run: Any) -> Tuned:
    """Sweep PMKE's window settings (``pmke tune``); ``run`` goes to :func:`run_sweep`.

    ``source`` is a run file, or a sweep file whose ``configs`` and ``family`` give the paths
    (its grid and planners are not used). On several paths a setting's score is the median,
    over the paths, of its cost over the best setting's on that path; settings valid on more
    paths rank first.
    """
    _check_arguments(source, out, ranges, with_global)
    path = Path(source)
    base = _paths(path)
    cfgs = [config_from_dict(raw, base=Path(b) if b else None) for _, raw, b, _ in base.configs]
    ranges = {**RANGES, **(ranges or {})}
    cost = cfgs[0].settings("pmke").cost
    combos = [c for c in _combos(ranges) if all(_accepted(cfg, c) for cfg in cfgs)]
    if not combos:
        raise SweepError("tune: no combination of the ranges is a valid PMKE setting on every path")
    refs = ["pmke_paper", *(["wpinv"] if _wpinv_minimises(cfgs[0], cost) else []),
            *(["global"] if with_global and not PLANNERS["global"].supports(cfgs[0].robot) else [])]
    keys = [f"planner.pmke.{k}" for k in ranges]
    sweep = dataclasses.replace(base, source=path, planners=["pmke", *refs], baseline="pmke_paper", cost=cost,
                                samples=None,
                                grid={k: ranges[k.removeprefix("planner.pmke.")] for k in keys},
                                combos=[{f"planner.pmke.{k}": v for k, v in c.items()} for c in combos])
    res = run_sweep(sweep, out, **run)
    best, tuned_costs = _best(res.rows, keys, cost, Path(out) / "results.parquet")
    settings = {k.removeprefix("planner.pmke."): _plain(k, v) for k, v in zip(keys, best, strict=True)}
    references = {p: _relative(res.rows, tuned_costs, p, cost) for p in refs}
    # A run file gets its tuned copy; many paths, the planner section to merge into their configs.
    raw = _tuned_raw(path, settings) if base.source is None else {"planner": {"pmke": settings}}
    tuned = write_text_atomic(Path(out) / "tuned.yaml", yaml.safe_dump(raw, sort_keys=False))
    return Tuned(settings, cost, float(tuned_costs.median()), references, len(cfgs), tuned, res)


def _check_arguments(source: Any, out: Any, ranges: Any, with_global: Any) -> None:
    """The API's arguments refused as the command line refuses them (SweepError, one line)."""
    for name, value in (("source", source), ("out", out)):
        expect_path(f"tune: {name}", value, SweepError)
    if not isinstance(with_global, bool):
        raise SweepError(f"tune: with_global: expected true or false, got {with_global!r}")
    if ranges is None:
        return
    if not isinstance(ranges, dict):
        raise SweepError(f"tune: ranges: expected a mapping of {', '.join(RANGES)} to lists of values")
    for key, values in ranges.items():
        if key not in RANGES:
            raise SweepError(f"tune: ranges.{key}: not one of {', '.join(RANGES)}{did_you_mean(key, RANGES)}")
        numbers = isinstance(values, list) and values and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)
        if not numbers or (key == "horizon" and any(v != int(v) for v in values)):
            kind = "whole numbers" if key == "horizon" else "numbers"
            raise SweepError(f"tune: ranges.{key}: expected a non-empty list of {kind}, got {values!r}"[:200])


def _paths(path: Path) -> Sweep:
    """The paths to tune on: a sweep file's configs and family, or one run file."""
    if not path.is_file():
        raise SweepError(f"{path}: no such config or sweep file")
    raw = read_yaml(path)
    if isinstance(raw, dict) and raw and set(raw) <= set(TOP_KEYS) and not set(raw) & {"robot", "path"}:
        return load_sweep(path)
    load_config(path)  # a run file's own problems, named as pmke run names them
    return sweep_from_dict({"configs": [str(path.resolve())]})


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


def _best(rows: Any, keys: list[str], cost: str, table: Path) -> tuple[tuple, Any]:
    """The best setting's values, and its cost on each path (a Series indexed by config)."""
    pm = rows[(rows["planner"] == "pmke") & (rows["status"] == "ok")].copy()
    if pm.empty:
        raise SweepError(f"tune: no PMKE setting gave a valid motion; {table} has each run's status and message")
    col = f"cost.{cost}"
    pm["score"] = pm[col] / pm.groupby("config")[col].transform("min")
    ranked = pm.groupby(keys).agg(valid=("score", "size"), score=("score", "median"))
    ranked = ranked.sort_values(["valid", "score"], ascending=[False, True])
    best = ranked.index[0] if isinstance(ranked.index[0], tuple) else (ranked.index[0],)
    mine = pm[(pm[keys] == pd.Series(best, index=keys)).all(axis=1)]
    return best, mine.set_index("config")[col]


def _relative(rows: Any, tuned: Any, planner: str, cost: str) -> float | None:
    """Median over the paths of tuned / reference - 1 (paths where both are valid)."""
    ref = rows[(rows["planner"] == planner) & (rows["status"] == "ok")].set_index("config")[f"cost.{cost}"]
    both = tuned.index.intersection(ref.index)
    return float((tuned[both] / ref[both] - 1).median()) if len(both) else None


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

