"""The streaming controller at wall-clock pace (a benchmark, not a test): tick latency and late windows.

At 100 Hz ticks (each sim's dt) on the paper's four sims and ``N`` random Panda paths
(``random_panda.py``'s, seed 1), for both PMKE methods (I = 0.5 s), it streams every run at wall-clock
pace (``pmke stream --realtime``) and prints each run's tick latency (p50, p99, max), its worst tick, its
late windows and its energy against batch PMKE, then the totals against issue 24's targets: p99 at most
1 ms, max at most 5 ms, 0 late windows, the stream's energy batch's. The first tick waits for the first
window (the run starts once the first prediction is there) and is reported apart.

    python benchmarks/realtime.py [N]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from pmke.online.stream import run_stream

sys.path.insert(0, str(Path(__file__).parent))
from random_panda import random_config  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def runs(n_panda: int) -> list[tuple[str, object]]:
    out: list[tuple[str, object]] = [(f"sim{k}", ROOT / "configs" / "paper" / f"sim{k}.yaml") for k in range(1, 5)]
    rng = np.random.default_rng(1)
    while len(out) < 4 + n_panda:
        raw = random_config(rng)
        if raw is not None:
            out.append((f"panda{len(out) - 3}", raw))
    return out


def main(n_panda: int = 20) -> None:
    worst = {"p99": 0.0, "max": 0.0, "late": 0, "energy": 0.0}
    for label, config in runs(n_panda):
        for planner in ("pmke", "pmke_paper"):
            run = run_stream(config, planner, realtime=True)
            ms = run.latency * 1e3
            rest = ms[1:]
            rel = abs(run.result.kinetic_energy_integral / run.batch_energy - 1)
            k = int(np.argmax(rest)) + 1
            print(f"{label:8} {planner:10} p50 {np.percentile(rest, 50):.3f} p99 {np.percentile(rest, 99):.3f} "
                  f"max {rest.max():.3f} ms (tick {k}, {k % 50} past an update); first tick "
                  f"{ms[0]:.2f} ms; late {run.counts['late_windows']}; energy vs batch {rel:.1e}", flush=True)
            worst["p99"] = max(worst["p99"], float(np.percentile(rest, 99)))
            worst["max"] = max(worst["max"], float(rest.max()))
            worst["late"] += run.counts["late_windows"]
            worst["energy"] = max(worst["energy"], rel)
    print(f"\nworst over all runs: p99 {worst['p99']:.3f} ms (target 1), max {worst['max']:.3f} ms (target 5), "
          f"late windows {worst['late']} (target 0), energy against batch {worst['energy']:.1e} (target 0)")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 20)
