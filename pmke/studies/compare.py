"""Run several planners on several configs and tabulate them like the paper's Table 5.

For each config, each planner's kinetic-energy integral and its difference
relative to PMKE, ``100 (E - E_pmke) / E_pmke`` %, PMKE's compute time and
which runs met a singularity.
"""

from __future__ import annotations

import sysconfig
from collections.abc import Callable
from pathlib import Path

from pmke.api import as_config, plan
from pmke.config.runfile import Config
from pmke.costs import get_cost
from pmke.exceptions import ConfigError, PmkeError, expect_path
from pmke.io.result import Result, write_folder
from pmke.io.staging import staged
from pmke.planners import Progress, planner_class

Artifacts = Callable[[Path, dict, dict[str, dict[str, Result]]], list[str] | None]  # returns the problems

REFERENCE = "pmke"
# PMKE's window counts a row carries (docs/planners.md)
WINDOW_COUNTS = ("updates", "failed_updates", "restarted_updates", "regularized_updates", "rejected_updates",
                 "coasted_updates")


def default_configs() -> list[Path]:
    """The paper's four configs: from ./configs/paper, the source tree, or the installed copy."""
    here = Path(__file__).resolve().parents[1]  # pmke/
    for folder in (Path.cwd() / "configs" / "paper", here.parent / "configs" / "paper",
                   Path(sysconfig.get_path("data")) / "share" / "pmke" / "configs" / "paper"):
        found = sorted(folder.glob("sim*.yaml"))
        if found:
            return found
    raise ConfigError("no config given and the paper's configs/paper/*.yaml were not found")


def run_compare(
    configs: list[str | Path | Config | dict] | str | Path | Config,
    planners: list[str] | str | None = None,
    out: str | Path | None = None,
    progress: Progress | None = None,
    artifacts: Artifacts | None = None,
    cost: str = "kinetic_energy",
) -> dict:
    """Run every planner on every config (``pmke compare``); return (and optionally write) the table.

    All configs, and every planner's settings in each, are validated before the
    first plan runs. With ``out``, writes ``compare.json``, ``compare.md`` and each
    run's result folder ``out/CONFIG/PLANNER``, plus whatever ``artifacts(folder,
    table, results)`` adds (the command line adds the figures and replays), all
    of it at once. ``progress`` is called with a line per run (default: silent).
    """
    planners = planner_names(planners) if planners is not None else ["lsv", "pmke"]  # as the CLI: [] is refused
    unit = get_cost(cost).unit  # the cost tabulated (every result reports every cost)
    for name in planners:
        planner_class(name)
    if isinstance(configs, (str, Path, Config, dict)):
        configs = [configs]
    if not isinstance(configs, (list, tuple)) or not configs:
        raise ConfigError(f"configs: expected run files, Configs or mappings (one or a non-empty list), got "
                          f"{type(configs).__name__}")
    if out is not None:
        expect_path("out", out, ConfigError)
    loaded = [as_config(c) for c in configs]
    for cfg in loaded:
        for name in planners:
            cfg.settings(name)
        if not get_cost(cost).available(cfg.robot):  # refused before any planning: e.g. base_rate on a fixed base
            where = f"{cfg.source}: " if cfg.source else ""
            raise ConfigError(f"{where}--cost {cost}: not available on {cfg.robot.name} with this base "
                              f"({'a free' if cfg.robot.free_base is not None else 'a fixed'} one)")
    names = _unique_names(loaded)
    rows, results = [], {}
    total, done = len(loaded) * len(planners), 0
    for cfg, cfg_name in zip(loaded, names, strict=True):
        per: dict[str, Result | str] = {}
        for name in planners:
            done += 1
            reason = planner_class(name).supports(cfg.robot)
            if reason:
                per[name] = reason
                if progress:
                    progress(f"[{done}/{total}] {cfg_name}: {name} skipped: {reason}")
                continue
            if progress:
                progress(f"[{done}/{total}] {cfg_name}: {name} ...")
            per[name] = plan(cfg, name, progress=(lambda msg, n=name: progress(f"  {n}: {msg}")) if progress else None)
            if progress:
                progress(f"[{done}/{total}] {cfg_name}: {name} done in {per[name].wall_time:.2f} s")
        results[cfg_name] = per
        rows.append(_row(cfg_name, per, cost))
    table = {"planners": planners, "reference": REFERENCE if REFERENCE in planners else planners[0], "rows": rows,
             "cost": cost, "unit": unit}
    if out is not None:
        write_compare(out, table, results, artifacts)
    return table


def planner_names(planners: str | list[str] | tuple[str, ...]) -> list[str]:
    """Planner names from a list or a comma-separated string (``"lsv,pmke"``)."""
    if isinstance(planners, str):
        planners = planners.split(",")
    if not isinstance(planners, (list, tuple)) or not all(isinstance(p, str) for p in planners):
        raise ConfigError(f"planners: expected a list of names or a comma-separated string, got {planners!r}"[:200])
    names = [p.strip() for p in planners if p.strip()]
    if not names:
        raise ConfigError("planners: no planner named")
    return names


def _unique_names(configs: list) -> list[str]:
    """Config names for the table and folders: file stems, with the folder where stems repeat."""
    stems = [c.name for c in configs]
    names = [f"{c.source.parent.name}-{c.name}" if c.source and stems.count(c.name) > 1 else c.name
             for c in configs]
    return [n if names.count(n) == 1 else f"{n}-{i + 1}" for i, n in enumerate(names)]


def _row(name: str, per: dict[str, Result | str], cost: str = "kinetic_energy") -> dict:
    """One config's row, of the integral of ``cost``. Only valid results (status ok) get a difference to the
    reference: an invalid motion is shown with its status, never ranked."""
    ran = [p for p, r in per.items() if isinstance(r, Result) and r.ok]
    ref = REFERENCE if REFERENCE in ran else (ran[0] if ran else None)
    e_ref = per[ref].metrics["costs"][cost] if ref else None
    row = {"config": name, "reference": ref, "planners": {}}
    for pname, r in per.items():
        if not isinstance(r, Result):
            row["planners"][pname] = {"skipped": r}
            continue
        e = r.metrics["costs"][cost]
        row["planners"][pname] = {
            "kinetic_energy_integral": r.metrics["kinetic_energy_integral"],
            "cost_integral": e,
            "costs": r.metrics["costs"],
            "status": r.status,
            "status_reason": r.status_reason,
            "relative_to_reference_percent": 100.0 * (e - e_ref) / e_ref if e_ref and r.ok else None,
            "singular": bool(r.motion.singular),
            "singular_time": r.motion.singular_time,
            "max_tracking_error": r.metrics["max_tracking_error"],
            **({"min_distance": r.metrics["min_distance"]} if "min_distance" in r.metrics else {}),
            "wall_time": r.wall_time,
            **({k: r.motion.diagnostics[k] for k in WINDOW_COUNTS if k in r.motion.diagnostics}),
        }
    return row


def _cell(d: dict, is_reference: bool) -> str:
    if "skipped" in d:
        return "n/a"
    e = d.get("cost_integral", d["kinetic_energy_integral"])
    if d["status"] != "ok":
        return f"{e:.3e} [{d['status']}]"
    rel = d["relative_to_reference_percent"]
    return f"{e:.3e}" + ("" if is_reference or rel is None else f" ({rel:+.1f} %)")


def format_table(table: dict, markdown: bool = False) -> str:
    """The Table 5 layout as aligned text (or Markdown)."""
    planners, ref = table["planners"], table["reference"]
    order = [ref] + [p for p in planners if p != ref]
    unit = table.get("unit", "J s")
    clear = any("min_distance" in d for row in table["rows"] for d in row["planners"].values())
    head = (["config"] + [f"{p.upper()} [{unit}]" for p in order] + ["worst tracking [m]"]
            + ([f"closest [mm] ({' / '.join(order)})"] if clear else [])
            + [f"time [s] ({' / '.join(order)})", "not valid"])
    body = []
    for row in table["rows"]:
        cells = [row["config"]]
        for p in order:
            cells.append(_cell(row["planners"][p], p == row["reference"]))
        ran = [row["planners"][p] for p in order if "skipped" not in row["planners"][p]]
        cells.append(f"{max(d['max_tracking_error'] for d in ran):.1e}" if ran else "-")
        if clear:  # the smallest signed distance of each planner's motion (docs/collisions.md)
            cells.append(" / ".join(f"{row['planners'][p]['min_distance'] * 1e3:.1f}"
                                    if "min_distance" in row["planners"][p] else "-" for p in order))
        cells.append(" / ".join(f"{row['planners'][p]['wall_time']:.2f}" if "skipped" not in row["planners"][p]
                                else "-" for p in order))
        bad = [f"{p}: {d['status_reason'].split(';')[0]}" for p, d in row["planners"].items()
               if d.get("status", "ok") != "ok"]
        cells.append("; ".join(bad) or "none")
        body.append(cells)
    if markdown:
        lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        return "\n".join(lines + ["| " + " | ".join(c) + " |" for c in body]) + "\n"
    widths = [max(len(r[i]) for r in [head] + body) for i in range(len(head))]
    fmt = "  ".join(f"{{:{w}}}" for w in widths)
    return "\n".join([fmt.format(*head), fmt.format(*["-" * w for w in widths])] + [fmt.format(*c) for c in body])


def write_compare(out: str | Path, table: dict, results: dict[str, dict[str, Result | str]],
                  artifacts: Artifacts | None = None) -> None:
    """compare.json, compare.md, every run's result folder and the ``artifacts`` under ``out``, at once."""
    what = table.get("cost", "kinetic_energy").replace("_", " ")
    md = f"# Integral of {what} per planner (paper Table 5 layout)\n\n" + format_table(table, markdown=True)
    ran = {c: {p: r for p, r in per.items() if isinstance(r, Result)} for c, per in results.items()}
    with staged(out) as tmp:  # the whole comparison lands at once, or nothing does
        for cfg_name, per in ran.items():
            for pname, r in per.items():
                r.save(tmp / cfg_name / pname)
        if artifacts is not None:
            try:
                problems = artifacts(tmp, table, ran) or []
            except (PmkeError, OSError, ValueError) as exc:  # the planned results are kept whatever happens here
                problems = [f"figures and replays not written: {str(exc).splitlines()[0] if str(exc) else exc!r}"]
            if problems:
                table["artifact_problems"] = problems
                md += "\n" + "".join(f"- {p}\n" for p in problems)
        write_folder(tmp, {"compare.json": table}, texts={"compare.md": md})
