"""Figures of a sweep's table: where people would rather look than read its rows.

- ``ratios``: each planner's distribution of cost ratios to the baseline planner (a box per
  planner, every run a dot), valid runs only, a line at 1;
- ``heat_PLANNER_A_B``: for every two swept keys that change one planner's runs, the
  median ratio over the grid of their values (the numbers are written in the cells).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from pmke.sweep.summary import heat_table, swept_pairs, with_ratios
from pmke_viz.style import run_color


def write_sweep_figures(out: str | Path, rows: pd.DataFrame, meta: dict) -> list[str]:
    """Write the figures as PNG into ``out/figures``; their paths, relative to ``out``."""
    rows = with_ratios(rows, meta["keys"], meta["baseline"], meta["cost"])
    folder = Path(out) / "figures"
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    fig = ratio_figure(rows, meta["baseline"], meta["cost"])
    if fig is not None:
        fig.savefig(folder / "ratios.png", dpi=110)
        written.append("figures/ratios.png")
    for planner, a, b in swept_pairs(meta["keys"], sorted(set(rows["planner"]))):
        heat = heat_table(rows, planner, a, b)
        if heat.empty:
            continue
        name = re.sub(r"[^A-Za-z0-9]+", "_", f"heat_{planner}_{a}_{b}") + ".png"
        heat_figure(heat, planner, a, b, meta["baseline"]).savefig(folder / name, dpi=110)
        written.append(f"figures/{name}")
    return written


def ratio_figure(rows: pd.DataFrame, baseline: str, cost: str) -> Figure | None:
    """A box and the dots of each planner's ratios; None when no run has one."""
    planners = [p for p in dict.fromkeys(rows["planner"]) if rows.loc[rows["planner"] == p, "ratio"].notna().any()]
    if not planners:
        return None
    fig = Figure(figsize=(1.6 + 1.3 * len(planners), 3.6), layout="constrained")
    ax = fig.add_subplot()
    data = [rows.loc[rows["planner"] == p, "ratio"].dropna().to_numpy() for p in planners]
    ax.boxplot(data, showfliers=False)
    ax.set_xticks(range(1, len(planners) + 1), planners)
    rng = np.random.default_rng(0)
    for i, d in enumerate(data):
        ax.scatter(i + 1 + rng.uniform(-0.12, 0.12, len(d)), d, s=10, color=run_color(i), alpha=0.7, zorder=3)
    ax.axhline(1.0, color="0.4", lw=0.8, ls="--")
    ax.set_ylabel(f"{cost} / {baseline}'s")
    ax.set_title(f"cost relative to {baseline} (valid runs; below 1 is better)", fontsize=9)
    return fig


def heat_figure(heat: pd.DataFrame, planner: str, a: str, b: str, baseline: str) -> Figure:
    """The median ratio over two swept keys, as coloured cells with their values."""
    fig = Figure(figsize=(1.8 + 0.9 * heat.shape[1], 1.4 + 0.55 * heat.shape[0]), layout="constrained")
    ax = fig.add_subplot()
    values = heat.to_numpy(dtype=float)
    im = ax.imshow(values, cmap="viridis_r", aspect="auto")
    ax.set_xticks(range(heat.shape[1]), [f"{c:g}" if isinstance(c, float) else str(c) for c in heat.columns])
    ax.set_yticks(range(heat.shape[0]), [f"{i:g}" if isinstance(i, float) else str(i) for i in heat.index])
    ax.set_xlabel(b)
    ax.set_ylabel(a)
    for (i, j), v in np.ndenumerate(values):
        if np.isfinite(v):
            ax.text(j, i, f"{v:.4g}", ha="center", va="center", fontsize=8,
                    color="white" if v > np.nanmean(values) else "black")
    fig.colorbar(im, ax=ax, label=f"median / {baseline}")
    ax.set_title(planner, fontsize=9)
    return fig
