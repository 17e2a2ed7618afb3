"""The streaming controller at wall-clock pace (a benchmark, not a test): tick latency and late windows.

At 100 Hz ticks (each sim's dt) on the paper's four sims and ``N`` random Panda paths
(``random_panda.py``'s, seed 1), for both PMKE methods (I = 0.5 s), it streams every run at wall-clock
pace (``pmke stream --realtime``) and prints each run's tick latency (p50, p99, max), its worst tick, its
late windows and its energy against batch PMKE, then the totals against issue 24's targets: p99 at most
1 ms, max at most 5 ms, 0 late windows, the stream's energy batch's. The first tick waits for the first
window (the run starts once the first prediction is there) and is reported apart.

    python benchmarks/realtime.py [N] [--at-tick]

By default the runner prepares each tick's IK step in the gap before it once its target is pushed
(:meth:`pmke.Controller.prepare`), so the tick hands out a command made already; ``--at-tick`` computes
each step in its tick. Both print the IK step's own compute time too: a target pushed only at its tick
waits that long.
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


def main(n_panda: int = 20, at_tick: bool = False) -> None:
    worst = {"p99": 0.0, "max": 0.0, "late": 0, "energy": 0.0, "c99": 0.0, "cmax": 0.0}
    for label, config in runs(n_panda):
        for planner in ("pmke", "pmke_paper"):
            run = run_stream(config, planner, realtime=True, at_tick=at_tick)
            ms, cs = run.latency * 1e3, run.compute[1:] * 1e3
            rest = ms[1:]
            rel = abs(run.result.kinetic_energy_integral / run.batch_energy - 1)
            k = int(np.argmax(rest)) + 1
            print(f"{label:8} {planner:10} tick p50 {np.percentile(rest, 50):.3f} p99 {np.percentile(rest, 99):.3f} "
                  f"max {rest.max():.3f} ms (tick {k}, {k % 50} past an update); first tick {ms[0]:.2f} ms; "
                  f"{run.prepared} prepared; compute p99 {np.percentile(cs, 99):.3f} max {cs.max():.3f} ms; "
                  f"late {run.counts['late_windows']}; energy vs batch {rel:.1e}; {run.result.status}", flush=True)
            worst["p99"] = max(worst["p99"], float(np.percentile(rest, 99)))
            worst["max"] = max(worst["max"], float(rest.max()))
            worst["c99"] = max(worst["c99"], float(np.percentile(cs, 99)))
            worst["cmax"] = max(worst["cmax"], float(cs.max()))
            worst["late"] += run.counts["late_windows"]
            worst["energy"] = max(worst["energy"], rel)
    mode = "each IK step in its tick" if at_tick else "each IK step prepared in the gap once its target is there"
    print(f"\n{mode}; worst over all runs: tick p99 {worst['p99']:.3f} ms (target 1), max {worst['max']:.3f} ms "
          f"(target 5), late windows {worst['late']} (target 0), energy against batch {worst['energy']:.1e} "
          f"(target 0); the IK step's own compute p99 {worst['c99']:.3f} ms, max {worst['cmax']:.3f} ms")


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if a != "--at-tick"]
    main(int(args[0]) if args else 20, at_tick="--at-tick" in sys.argv)
