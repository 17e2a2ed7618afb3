"""The ``pmke sweep`` and ``pmke tune`` subcommands (added to pmke's parser by :func:`add_parsers`).

They mirror :func:`pmke.sweep.run_sweep` and :func:`pmke.sweep.tune.tune`, draw a
progress bar (tqdm, on stderr) with counts and an ETA, and compose the table with
viz's figures and ``summary.md``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from pmke.cli.args import positive_int
from pmke.io.staging import check_destination


def _floats(text: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}") from None
    if not values:
        raise argparse.ArgumentTypeError("expected at least one number")
    return values


def _ints(text: str) -> list[int]:
    values = _floats(text)
    if any(v != int(v) for v in values):
        raise argparse.ArgumentTypeError(f"expected comma-separated whole numbers, got {text!r}")
    return [int(v) for v in values]


class _Bar:
    """A tqdm bar over the sweep's tasks: done / total, rate, ETA, and the errors so far."""

    def __init__(self) -> None:
        self.bar: Any = None
        self.errors = 0

    def start(self, total: int, already: int, dashboard: str | None) -> None:
        from tqdm import tqdm

        if already:
            print(f"{already} of {total} tasks already in the table: skipped", file=sys.stderr)
        if dashboard:
            print(f"Dask dashboard: {dashboard}", file=sys.stderr)
        self.bar = tqdm(total=total, initial=already, unit="task", desc="sweep", file=sys.stderr, dynamic_ncols=True)

    def update(self, row: dict[str, Any]) -> None:
        self.errors += row.get("status") == "error"
        self.bar.set_postfix(errors=self.errors, refresh=False)
        self.bar.update(1)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _artifacts(out: Path, rows: Any, meta: dict) -> list[str]:
    from pmke.sweep.summary import write_summary
    from pmke_viz.sweepplots import write_sweep_figures

    figures = write_sweep_figures(out, rows, meta)
    write_summary(out, rows, meta, figures)
    return figures


def _cmd_sweep(args: argparse.Namespace) -> None:
    from pmke.sweep import load_sweep, run_sweep

    sweep = load_sweep(args.sweep, args.max_tasks)  # every problem of the file before anything is written
    out = check_destination(args.out)
    run = run_sweep(sweep, out, scheduler=args.scheduler, workers=args.workers, keep_motions=args.keep_motions,
                    progress=_Bar())
    _artifacts(out, run.rows, run.meta)
    print(f"{run.ran} tasks run, {run.skipped} already in the table, {run.errors} errors")
    print(f"wrote {out}/results.parquet ({len(run.rows)} rows; pandas.read_parquet reads it) and {out}/summary.md")


def _cmd_tune(args: argparse.Namespace) -> None:
    from pmke.sweep.tune import tune

    ranges = {k: v for k, v in (("prediction_step", args.prediction_step), ("horizon", args.horizon),
                                ("update_interval", args.update_interval)) if v}
    out = check_destination(args.out)
    t = tune(args.config, out, ranges, with_global=not args.no_global, scheduler=args.scheduler,
             workers=args.workers, progress=_Bar())
    _artifacts(out, t.run.rows, t.run.meta)
    over = f" (medians over {t.paths} paths)" if t.paths > 1 else ""
    print("tuned PMKE: " + ", ".join(f"{k} {v:g}" for k, v in t.settings.items()) + f"; {t.cost} {t.energy:.4e}{over}")
    for name, rel in t.references.items():
        print(f"  against {name:10} " + ("no valid run" if rel is None else f"{100 * rel:+.2f} %"))
    print(f"wrote {t.config}, {out}/results.parquet and {out}/summary.md")


def add_parsers(sub: Any) -> None:
    s = sub.add_parser("sweep", help="many runs over configs, grids of settings and random paths, on Dask")
    s.add_argument("sweep", help="a sweep file (YAML: configs, planners, grid, samples, family)")
    _common(s, "folder of the table (results.parquet), summary.md and figures")
    s.add_argument("--keep-motions", action="store_true", help="also save every run's result folder in OUT/motions")
    s.add_argument("--max-tasks", type=positive_int, default=100_000,
                   help="refuse a sweep of more tasks than this (default 100000), counted before any runs")
    s.set_defaults(func=_cmd_sweep)

    t = sub.add_parser("tune", help="sweep PMKE's prediction step, horizon and update interval on a config")
    t.add_argument("config", help="a run file, or a sweep file whose configs and family are the paths")
    _common(t, "folder of tuned.yaml, the table and summary.md")
    t.add_argument("--prediction-step", type=_floats, help="dT values, s (default 0.25,0.5,1,2)")
    t.add_argument("--horizon", type=_ints, help="h values (default 2,4,6,8)")
    t.add_argument("--update-interval", type=_floats, help="I values, s (default 0.25,0.5,1)")
    t.add_argument("--no-global", action="store_true", help="leave GLOBAL out of the references")
    t.set_defaults(func=_cmd_tune)


def _common(p: argparse.ArgumentParser, out_help: str) -> None:
    p.add_argument("--out", required=True, help=out_help)
    p.add_argument("--scheduler", help="address of a running Dask scheduler (default: a local cluster)")
    p.add_argument("--workers", type=positive_int, help="local worker processes (default: one per core)")

