"""Sweep files: base configs, a grid and random samples over config keys, planners; expanded into tasks.

A sweep file (YAML)::

    configs: [../paper/sim*.yaml]          # run files or globs, relative to this file
    planners: [lsv, wpinv, pmke, global]
    baseline: lsv                          # the planner energies are compared with
    cost: kinetic_energy                   # the cost compared (every row holds them all)
    grid:                                  # every combination, keys by dotted name
      planner.pmke.prediction_step: [0.5, 1.0, 2.0]
      planner.pmke.update_interval: [0.5, 1.0]
    samples:                               # random draws, crossed with the grid
      count: 4
      seed: 1
      keys:
        path.duration: {uniform: [8, 12]}  # s
        robot.q_init: {perturb: 0.05}      # rad, uniform, added to the base config's q_init
    family: {...}                          # random paths: see pmke.sweep.family

A key ``planner.NAME.KEY`` multiplies only planner NAME's tasks (LSV is run once per
base config, not once per PMKE setting); every other key multiplies every planner's.
Each task is one planner on one config with one set of values; its ``task_id`` is a
hash of the config's content, the planner and the values, so a re-run finds it again.

Before anything runs, the tasks are counted (configs x draws x grid combinations x planners, not
expanded): past :data:`MAX_TASKS` the sweep is refused with its count unless ``max_tasks`` (``pmke
sweep --max-tasks N``) allows it. Every swept value (each grid value, each ``choice``, both ends
of a ``uniform`` range) is put into the base configs one at a time and checked as a run file
is (:func:`check_values`): a value that no base config accepts is refused, naming it and the run
file's reason. Values that fail only together run, and their tasks end as error rows.
"""

from __future__ import annotations

import glob
import hashlib
import itertools
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pmke.config.fields import Field, coerce, plain
from pmke.config.runfile import config_field, config_from_dict, load_config
from pmke.config.yamlio import read_yaml
from pmke.costs import COSTS
from pmke.exceptions import ConfigError, PmkeError, SweepError, did_you_mean, expect_path
from pmke.planners import PLANNERS, TrackerSettings
from pmke.sweep.family import Family, family_configs, parse_family, whole

TOP_KEYS = ("configs", "planners", "baseline", "cost", "grid", "samples", "family")
MAX_TASKS = 100_000  # a sweep counted past this is refused unless max_tasks says otherwise
DISTRIBUTIONS = ("uniform", "choice", "perturb")


@dataclass(frozen=True)
class Task:
    """One planner on one config with one set of swept values (``params``, by dotted key)."""

    task_id: str
    config: str  # the config's name: its file stem, or family-NNNN
    planner: str
    params: dict[str, Any]
    sample: int  # index of the random sample, -1 without samples
    raw: dict[str, Any] = field(repr=False)  # the run's config mapping, values applied
    base: str | None = None  # folder that relative paths in ``raw`` resolve against


@dataclass
class Sweep:
    """A validated sweep file: its base configs (name, mapping, folder, identity) and what varies."""

    source: Path | None
    configs: list[tuple[str, dict, str | None, str]]
    planners: list[str]
    baseline: str
    cost: str
    grid: dict[str, list]
    samples: dict[str, Any] | None
    family: Family | None = None
    combos: list[dict[str, Any]] | None = None  # the grid's value combinations, if not all of them
    max_tasks: int = MAX_TASKS
    checked: bool = False  # every swept value checked (check_values)

    def meta(self, tasks: int) -> dict[str, Any]:
        """What the table, the summary and the figures record of the sweep: file, task count, keys,
        baseline and cost."""
        return {"sweep": str(self.source) if self.source else None, "tasks": tasks, "keys": self.keys,
                "baseline": self.baseline, "cost": self.cost}

    @property
    def keys(self) -> list[str]:
        """Every swept dotted key, grid keys first."""
        return [*self.grid, *((self.samples or {}).get("keys", {}))]

    def count(self) -> int:
        """How many tasks :meth:`tasks` gives at most, without expanding them."""
        combos = len(self.combos) if self.combos is not None else int(np.prod([len(v) for v in self.grid.values()]))
        draws = self.samples["count"] if self.samples else 1
        return len(self.configs) * draws * combos * len(self.planners)

    def tasks(self) -> list[Task]:
        """Every task, in order: config, then value combination, then planner; each once."""
        count = self.count()
        if count > self.max_tasks:
            raise SweepError(f"{count:,} tasks, more than {self.max_tasks:,}; sweep fewer values, or allow them "
                             "(--max-tasks N, run_sweep(max_tasks=N))")
        out: dict[str, Task] = {}
        combos = self.combos if self.combos is not None else [
            dict(zip(self.grid, values, strict=True)) for values in itertools.product(*self.grid.values())]
        draws = range(self.samples["count"]) if self.samples else [-1]
        for name, raw, base, ident in self.configs:
            for i in draws:
                drawn = _draw(self.samples, i, raw, name) if i >= 0 else {}
                for combo in combos:
                    values = {**combo, **drawn}
                    for planner in self.planners:
                        params = {k: v for k, v in values.items() if config_field(k)[1] in (None, planner)}
                        task = _task(name, ident, planner, params, i, raw, base)
                        out.setdefault(task.task_id, task)
        return list(out.values())


def load_sweep(path: str | Path, max_tasks: int = MAX_TASKS) -> Sweep:
    """Read and validate a sweep file; every problem is a one-line SweepError naming the key."""
    path = Path(expect_path("sweep", path, SweepError))
    if not path.is_file():
        raise SweepError(f"{path}: no such sweep file")
    if isinstance(max_tasks, bool) or not isinstance(max_tasks, int) or max_tasks < 1:
        raise SweepError(f"max_tasks: expected a whole number >= 1 (got {max_tasks!r})")
    try:
        sweep = sweep_from_dict(read_yaml(path), path.parent, path)
        sweep.max_tasks = max_tasks
        sweep.tasks()  # the count, and a perturbation with nothing to perturb, before anything runs
        check_values(sweep)
        return sweep
    except (SweepError, ConfigError) as exc:
        raise SweepError(f"{path}: {exc}") from None


def check_values(sweep: Sweep) -> None:
    """Each swept value in the base configs, as a run file is checked: a value no base config accepts, alone
    or beside any one value of another grid key (``planner.dt`` with an update interval), is a SweepError
    naming it and the first config's reason (see the module docstring)."""
    candidates = [(f"grid.{k}[{i}]", k, v) for k, values in sweep.grid.items() for i, v in enumerate(values)]
    for key, (kind, arg) in ((sweep.samples or {}).get("keys") or {}).items():
        if kind in ("uniform", "choice"):
            ends = arg if kind == "choice" else [int(round(a)) if config_field(key)[0].kind == "int" else a
                                                 for a in arg]
            candidates += [(f"samples.keys.{key}.{kind}[{i}]", key, v) for i, v in enumerate(ends)]
    for where, key, value in candidates:
        alone = [{key: value}]
        beside = [{key: value, k: w} for k, values in sweep.grid.items() if k != key for w in values]
        first = None
        for params in alone + beside:
            refused = _refusal(sweep, params)
            if refused is None:
                break
            first = first or refused
        else:
            raise SweepError(f"{where}: {value!r} is refused by every base config: {first}")
    sweep.checked = True


def _refusal(sweep: Sweep, params: dict[str, Any]) -> PmkeError | None:
    """None if some base config accepts ``params`` as a run file would; else the first config's error."""
    first = None
    owners = {config_field(k)[1] for k in params} - {None}
    for name, raw, base, ident in sweep.configs:
        run = _task(name, ident, next(iter(owners), sweep.planners[0]), params, -1, raw, base).raw
        folder = Path(base) if base else None
        try:
            config_from_dict(run, base=folder, source=folder / f"{name}.yaml" if folder else None)
            return None
        except PmkeError as exc:
            first = first or exc
    return first


def sweep_from_dict(raw: Any, base: Path | None = None, source: Path | None = None) -> Sweep:
    """A :class:`Sweep` from a mapping like a sweep file's (relative paths against ``base``)."""
    raw = plain(raw)
    if not isinstance(raw, dict):
        raise SweepError("a sweep file holds a mapping (configs, planners, grid, samples, family)")
    for key in raw:
        if key not in TOP_KEYS:
            raise SweepError(f"{key}: unknown key{did_you_mean(key, TOP_KEYS)}; a sweep has {', '.join(TOP_KEYS)}")
    base = base or Path.cwd()
    family = parse_family(raw["family"], base) if raw.get("family") is not None else None
    configs = _configs(raw.get("configs"), base) + (family_configs(family) if family else [])
    if not configs:
        raise SweepError("configs: give run files (or globs), or a family of random paths")
    planners = _planners(raw.get("planners", ["lsv", "pmke"]))
    baseline = raw.get("baseline", planners[0])
    if not isinstance(baseline, str) or baseline not in planners:
        raise SweepError(f"baseline: '{baseline}' is not one of the sweep's planners ({', '.join(planners)})")
    cost = raw.get("cost", "kinetic_energy")
    if not isinstance(cost, str) or cost not in COSTS:
        raise SweepError(f"cost: unknown cost '{cost}'{did_you_mean(cost, COSTS)}; known: {', '.join(COSTS)}")
    if "grid" in raw and not raw["grid"]:
        raise SweepError("grid: expected at least one dotted config key with its values")
    grid = _grid(raw.get("grid"))
    samples = _samples(raw.get("samples"))
    both = set(grid) & set((samples or {}).get("keys", {}))
    if both:
        raise SweepError(f"samples.keys.{sorted(both)[0]}: already in the grid; sweep a key one way")
    for key in [*grid, *(samples or {}).get("keys", {})]:
        owner = config_field(key)[1]
        if owner is not None and owner not in planners:
            raise SweepError(f"{key}: a setting of {owner}, which is not one of the sweep's planners")
        if owner == baseline:  # the ratios need one baseline run per problem
            raise SweepError(f"baseline: {baseline}'s own settings are swept ({key}); compare with a planner "
                             "whose runs the sweep does not multiply")
    return Sweep(source, configs, planners, baseline, cost, grid, samples, family)


def _configs(raw: Any, base: Path) -> list[tuple[str, dict, str | None, str]]:
    if raw is None:
        return []
    patterns = [raw] if isinstance(raw, str) else raw
    if not isinstance(patterns, list) or not all(isinstance(p, str) and p for p in patterns):
        raise SweepError("configs: expected a run file, a glob, or a list of them")
    out, seen = [], set()
    for pattern in patterns:
        full = pattern if Path(pattern).is_absolute() else str(base / pattern)
        files = sorted(glob.glob(full)) if glob.has_magic(pattern) else [full]
        if not files or not all(Path(f).is_file() for f in files):
            raise SweepError(f"configs: {pattern}: no such run file")
        for f in map(Path, files):
            if f.resolve() in seen:
                continue
            seen.add(f.resolve())
            raw = read_yaml(f)
            try:
                load_config(f)  # a run file, whole: not a sweep file, nothing out of reach
            except PmkeError as exc:
                raise SweepError(f"configs: {exc}") from None
            # The content, not the place: a moved clone finds its rows, an edited value runs again.
            ident = f"{f.stem}:{hashlib.sha1(json.dumps(raw, sort_keys=True).encode()).hexdigest()}"
            out.append((f.stem, raw, str(f.parent), ident))
    names = [c[0] for c in out]
    if len(set(names)) < len(names):
        dup = next(n for n in names if names.count(n) > 1)
        raise SweepError(f"configs: two run files are called {dup}; rows name configs by file stem")
    return out


def _planners(raw: Any) -> list[str]:
    names = raw.split(",") if isinstance(raw, str) else raw
    if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
        raise SweepError("planners: expected a non-empty list of planner names")
    for n in names:
        if n not in PLANNERS:
            raise SweepError(f"planners: unknown planner '{n}'{did_you_mean(n, PLANNERS)}; "
                             f"known: {', '.join(PLANNERS)}")
    return list(dict.fromkeys(names))


def _grid(raw: Any) -> dict[str, list]:
    if raw is None:
        return {}
    if not isinstance(raw, dict):
        raise SweepError("grid: expected a mapping of dotted config keys to lists of values")
    grid = {}
    for key, values in raw.items():
        fld = _field(f"grid.{key}", key)
        if not isinstance(values, list) or not values:
            raise SweepError(f"grid.{key}: expected a non-empty list of values")
        grid[key] = [_value(f"grid.{key}[{i}]", fld, v) for i, v in enumerate(values)]
    return grid


def _samples(raw: Any) -> dict[str, Any] | None:
    if raw is None:
        return None
    if not isinstance(raw, dict) or set(raw) - {"count", "seed", "keys"}:
        extra = sorted(set(raw) - {"count", "seed", "keys"}) if isinstance(raw, dict) else []
        raise SweepError(f"samples{'.' + extra[0] if extra else ''}: samples has count, seed and keys")
    count, seed = whole("samples.count", raw.get("count"), 1), whole("samples.seed", raw.get("seed", 0), 0)
    keys = raw.get("keys")
    if not isinstance(keys, dict) or not keys:
        raise SweepError("samples.keys: expected a mapping of dotted config keys to distributions")
    out = {}
    for key, dist in keys.items():
        where = f"samples.keys.{key}"
        fld = _field(where, key)
        if not isinstance(dist, dict) or len(dist) != 1 or next(iter(dist)) not in DISTRIBUTIONS:
            raise SweepError(f"{where}: expected one of {{uniform: [low, high]}}, {{choice: [values]}}, "
                             f"{{perturb: size}}")
        (kind, arg), = dist.items()
        if kind == "uniform":
            ok = fld.kind in ("float", "int") and isinstance(arg, list) and len(arg) == 2
            lo, hi = (_value(f"{where}.uniform", Field("float"), a) for a in arg) if ok else (0, 0)
            if not ok or not lo < hi:
                raise SweepError(f"{where}.uniform: expected [low, high] with low < high, for a number key")
            arg = [lo, hi]
        elif kind == "choice":
            if not isinstance(arg, list) or not arg:
                raise SweepError(f"{where}.choice: expected a non-empty list of values")
            arg = [_value(f"{where}.choice[{i}]", fld, v) for i, v in enumerate(arg)]
        elif fld.kind != "floats" or not (isinstance(arg, (int, float)) and not isinstance(arg, bool) and arg > 0):
            raise SweepError(f"{where}.perturb: expected a size > 0, for a list-of-numbers key such as robot.q_init")
        out[key] = (kind, arg)
    return {"count": count, "seed": seed, "keys": out}


def _field(where: str, key: Any):
    if not isinstance(key, str):
        raise SweepError(f"{where}: a key is a dotted config name such as planner.pmke.horizon")
    if key in ("planner.name", "robot.urdf") or key.startswith("motors"):
        raise SweepError(f"{where}: not sweepable here (planners: list them under planners; robots: one "
                         "base config each)")
    try:
        return config_field(key)[0]
    except ConfigError as exc:
        raise SweepError(f"{where[: -len(key)]}{exc}") from None


def _value(where: str, fld: Any, v: Any) -> Any:
    """A swept value checked as the config would check it: its kind, its choices, its own check."""
    try:
        v = coerce(where, fld.kind, v)
    except ConfigError as exc:
        raise SweepError(str(exc)) from None
    if fld.choices and v not in fld.choices:
        raise SweepError(f"{where}: '{v}' is not one of {', '.join(fld.choices)}{did_you_mean(v, fld.choices)}")
    problem = fld.check(v) if fld.check else None
    if problem:
        raise SweepError(f"{where}: {problem}")
    return v


def _draw(samples: dict, i: int, raw: dict, name: str) -> dict[str, Any]:
    """Sample ``i``'s values: the same draws for every config (a perturbation is added to each one's q_init)."""
    rng = np.random.default_rng([samples["seed"], i])
    out = {}
    for key, (kind, arg) in samples["keys"].items():
        if kind == "uniform":
            v = float(rng.uniform(*arg))
            if key == "path.duration":  # a whole number of IK steps, as every run needs
                dt = float((raw.get("planner") or {}).get("dt", TrackerSettings.dt))
                v = round(round(v / dt) * dt, 9)
            out[key] = int(round(v)) if config_field(key)[0].kind == "int" else v
        elif kind == "choice":
            out[key] = arg[int(rng.integers(len(arg)))]
        else:
            section, leaf = key.split(".")
            start = (raw.get(section) or {}).get(leaf)
            if not isinstance(start, list):
                raise SweepError(f"samples.keys.{key}.perturb: config {name} has no {key} to perturb")
            out[key] = [float(x) + float(d) for x, d in zip(start, rng.uniform(-arg, arg, len(start)), strict=True)]
    return out


def _task(name: str, ident: str, planner: str, params: dict, sample: int, raw: dict, base: str | None) -> Task:
    key = json.dumps({"config": ident, "planner": planner, "params": params, "sample": sample}, sort_keys=True)
    run = json.loads(json.dumps(raw))  # a deep copy of plain data
    for dotted, value in params.items():
        *parents, leaf = dotted.split(".")
        node = run
        for p in parents:
            if not isinstance(node.get(p), dict):
                node[p] = {}
            node = node[p]
        node[leaf] = value
    run.setdefault("planner", {})["name"] = planner
    return Task(hashlib.sha1(key.encode()).hexdigest()[:16], name, planner, params, sample, run, base)
