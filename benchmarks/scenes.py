"""What safety costs on configs/scenes, and what self-collision costs in time (a benchmark, not a test).

For every scene it plans each planner collision-blind (``robot.collision.avoid: false``) and aware,
and prints a Markdown table of status, kinetic energy integral (J s) and ``min_distance`` (m);
docs/collisions.md shows its output. Then, on configs/arms/panda_line.yaml, it times PMKE and GLOBAL
with self-collision on and off, side by side in this process, and prints the ratios and the pairs
checked (issue 23's targets: at most 1.5 times for PMKE, 2 times for GLOBAL).

    python benchmarks/scenes.py [--global] [--speed-only] [--scene NAME]
"""

from __future__ import annotations

import copy
import sys
import time
from pathlib import Path

import pmke
from pmke.config.yamlio import read_yaml

ROOT = Path(__file__).resolve().parents[1]
SCENES = ROOT / "configs" / "scenes"


def config(path: Path, **collision) -> pmke.Config:
    raw = copy.deepcopy(read_yaml(path))
    raw["robot"].setdefault("collision", {}).update(collision)
    return pmke.config_from_dict(raw, base=path.parent, source=path)


def cell(r: pmke.Result) -> str:
    d = r.metrics.get("min_distance", float("nan"))
    return f"{r.status} {r.kinetic_energy_integral:.4e} / {d:+.4f}"


def scenes_table(with_global: bool, only: str | None = None) -> None:
    planners = ["lsv", "wpinv", "pmke"] + (["global"] if with_global else [])
    print("| run | mode | " + " | ".join(planners) + " |")
    print("|---|---|" + "---|" * len(planners))
    for path in sorted(SCENES.glob(f"{only or '*'}.yaml")):
        for mode in ("blind", "aware"):
            cfg = config(path, avoid=mode == "aware")
            cells = [cell(pmke.plan(cfg, p)) for p in planners]
            print(f"| {path.stem} | {mode} | " + " | ".join(cells) + " |", flush=True)


def timed(cfg: pmke.Config, planner: str) -> float:
    began = time.perf_counter()
    pmke.plan(cfg, planner)
    return time.perf_counter() - began


def speed(rounds: int = 2) -> None:
    path = ROOT / "configs" / "arms" / "panda_line.yaml"
    on, off = config(path), config(path, self=False)
    print(f"\npanda_line: {len(on.robot.collision)} pairs checked with self-collision on, "
          f"{0 if off.robot.collision is None else len(off.robot.collision)} off")
    for planner in ("lsv", "pmke", "global"):
        ratios = []
        for _ in range(rounds):  # paired within a round: the machine's speed drifts
            t_off, t_on = timed(off, planner), timed(on, planner)
            ratios.append(t_on / t_off)
        print(f"{planner}: self-collision on / off = {', '.join(f'{x:.2f}' for x in ratios)} "
              f"(last round {t_on:.2f} s / {t_off:.2f} s)", flush=True)


if __name__ == "__main__":
    only = sys.argv[sys.argv.index("--scene") + 1] if "--scene" in sys.argv else None
    if "--speed-only" not in sys.argv:
        scenes_table("--global" in sys.argv, only)
    if only is None:
        speed()
