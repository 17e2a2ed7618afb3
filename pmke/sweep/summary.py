"""A sweep's table read back: each run's cost relative to the baseline planner's, and ``summary.md``.

A run is compared with the baseline planner's run on the same config, sample and values
of the keys every planner shares (``path.duration``, ``robot.q_init``, ...): the ratio of
their costs, the sweep's ``cost``. Only valid runs (status ``ok``) are compared; any other
row has no ratio, so it is never ranked.
"""

from __future__ import annotations

import itertools
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from pmke.config.runfile import config_field
from pmke.io.staging import write_text_atomic


def shared_keys(keys: list[str]) -> list[str]:
    """The swept keys that apply to every planner."""
    return [k for k in keys if config_field(k)[1] is None]


def with_ratios(rows: pd.DataFrame, keys: list[str], baseline: str, cost: str) -> pd.DataFrame:
    """``rows`` plus ``ratio``: the run's ``cost`` over the baseline's on the same problem (NaN: either invalid)."""
    rows = rows.copy()
    col = f"cost.{cost}"
    group = ["config", "sample", *shared_keys(keys)]
    key = rows[group].astype(str).agg("|".join, axis=1)
    ok = rows["status"] == "ok"
    base = rows[ok & (rows["planner"] == baseline)]
    reference = dict(zip(key[base.index], base[col], strict=True))
    rows["ratio"] = np.where(ok, rows[col] / key.map(reference).astype(float), np.nan)
    return rows


def swept_pairs(keys: list[str], planners: list[str]) -> list[tuple[str, str, str]]:
    """(planner, key a, key b) for every two swept keys that both change one planner's runs."""
    out = []
    keys = [k for k in keys if config_field(k)[0].kind in ("float", "int", "bool", "str")]  # a list is no axis
    for a, b in itertools.combinations(keys, 2):
        owners = {config_field(a)[1], config_field(b)[1]} - {None}
        if len(owners) > 1:  # settings of two planners never vary together
            continue
        out += [(p, a, b) for p in (sorted(owners) or planners) if p in planners]
    return out


def heat_table(rows: pd.DataFrame, planner: str, a: str, b: str) -> pd.DataFrame:
    """Median ratio of ``planner``'s runs for each value of ``a`` (rows) and ``b`` (columns)."""
    sel = rows[rows["planner"] == planner]
    return sel.pivot_table(index=a, columns=b, values="ratio", aggfunc="median")


def write_summary(out: str | Path, rows: pd.DataFrame, meta: dict[str, Any], figures: list[str] = ()) -> Path:
    """``summary.md``: the counts, each planner's ratios to the baseline, a table per swept pair, errors."""
    keys, baseline, cost = meta["keys"], meta["baseline"], meta["cost"]
    rows = with_ratios(rows, keys, baseline, cost)
    status = rows["status"]
    lines = [f"# Sweep: {meta.get('sweep') or 'from the API'}", "",
             f"{len(rows)} of {meta['tasks']} tasks in the table: {int((status == 'ok').sum())} valid, "
             f"{int(((status != 'ok') & (status != 'error')).sum())} not valid, {int((status == 'error').sum())} "
             f"errors.", "", f"Cost compared: `{cost}`, as a ratio to `{baseline}` on the same problem "
             "(valid runs only; below 1 is better).", "",
             "| planner | runs | valid | median ratio | best | worst | median wall time [s] |",
             "|---|---|---|---|---|---|---|"]
    for planner, sel in rows.groupby("planner", sort=False):
        r = sel["ratio"].dropna()
        cells = [f"{v:.4f}" for v in (r.median(), r.min(), r.max())] if len(r) else ["-", "-", "-"]
        lines.append(f"| {planner} | {len(sel)} | {int((sel['status'] == 'ok').sum())} | {' | '.join(cells)} | "
                     f"{sel['wall_time'].median():.3g} |")
    for planner, a, b in swept_pairs(keys, sorted(set(rows["planner"]))):
        heat = heat_table(rows, planner, a, b)
        if heat.empty:
            continue
        lines += ["", f"## {planner}: median ratio, `{a}` (rows) by `{b}` (columns)", "",
                  "| " + " | ".join([a, *map(str, heat.columns)]) + " |", "|---" * (len(heat.columns) + 1) + "|"]
        lines += ["| " + " | ".join([str(i), *(f"{v:.4f}" if np.isfinite(v) else "-" for v in r)]) + " |"
                  for i, r in zip(heat.index, heat.to_numpy(), strict=True)]
    errors = rows[status == "error"]
    if len(errors):
        lines += ["", "## Errors", ""]
        lines += [f"- {r.config} / {r.planner}: {r.message}" for r in errors.head(20).itertuples()]
    if figures:
        lines += ["", "## Figures", ""] + [f"![{Path(f).stem}]({f})" for f in figures]
    return write_text_atomic(Path(out) / "summary.md", "\n".join(lines) + "\n")
