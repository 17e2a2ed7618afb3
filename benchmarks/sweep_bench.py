"""``pmke sweep`` against itself and a plain loop, side by side in one process (a benchmark, not a test).

The same 40 tasks (the four paper sims, PMKE over prediction step x horizon) three ways:
a plain loop of ``pmke.plan`` calls on each task's config, ``run_sweep`` on a LocalCluster
of 1 worker, and of 2 workers. It prints the wall times and the issue's two ratios:
speed-up of 2 workers over 1 (goal: at least 1.7 on this 2-core machine) and the overhead
of one worker over the plain loop (goal: at most 10 % slower). Cluster start-up counts; a
fourth column runs the sweep on a cluster already up, its one worker's imports done, so
what is left is the cost per task.

    python benchmarks/sweep_bench.py [REPEATS]
"""

from __future__ import annotations

import statistics
import sys
import tempfile
import time
from pathlib import Path

from dask.distributed import Client, LocalCluster

import pmke
from pmke.sweep import run_sweep, sweep_from_dict

ROOT = Path(__file__).resolve().parents[1]
SWEEP = {"configs": [str(ROOT / "configs" / "paper" / "sim*.yaml")], "planners": ["pmke"],
         "grid": {"planner.pmke.prediction_step": [0.5, 1.0], "planner.pmke.horizon": [2, 3, 4, 5, 6]}}


def plain_loop(tasks: list) -> float:
    start = time.perf_counter()
    for t in tasks:
        pmke.plan(pmke.config_from_dict(t.raw, base=Path(t.base)), t.planner)
    return time.perf_counter() - start


def swept(workers: int, scheduler: str | None = None) -> float:
    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        run = run_sweep(sweep_from_dict(SWEEP), out, workers=workers, scheduler=scheduler)
        elapsed = time.perf_counter() - start
    assert run.errors == 0 and run.ran == 40, (run.errors, run.ran)
    return elapsed


def main(repeats: int = 1) -> None:
    tasks = sweep_from_dict(SWEEP).tasks()
    assert len(tasks) == 40, len(tasks)
    times: dict[str, list[float]] = {"loop": [], "1 worker": [], "2 workers": [], "1 warm": []}
    with LocalCluster(n_workers=1, threads_per_worker=1, env={"OPENBLAS_NUM_THREADS": "2"}) as warm, \
            Client(warm) as client:
        client.run(lambda: __import__("pmke.sweep"))  # the imports done, the worker waiting
        for r in range(repeats):
            for name, fn in (("loop", lambda: plain_loop(tasks)), ("1 worker", lambda: swept(1)),
                             ("2 workers", lambda: swept(2)), ("1 warm", lambda: swept(1, warm.scheduler_address))):
                times[name].append(fn())
                print(f"[{r + 1}/{repeats}] {name}: {times[name][-1]:.1f} s", file=sys.stderr, flush=True)
    med = {k: statistics.median(v) for k, v in times.items()}

    def ratio(a: str, b: str) -> float:  # paired within a round: this machine's speed drifts between rounds
        return statistics.median(x / y for x, y in zip(times[a], times[b], strict=True))

    print(f"40 tasks (paper sims x PMKE prediction step x horizon), {repeats} rounds; median times:")
    for k, v in med.items():
        print(f"  {k:10} {v:6.1f} s")
    print("ratios within a round, median over the rounds:")
    print(f"  speed-up, 2 workers over 1: {ratio('1 worker', '2 workers'):.2f}x (goal >= 1.7)")
    print(f"  overhead, 1 worker over the plain loop: {100 * (ratio('1 worker', 'loop') - 1):+.1f} % (goal <= +10 %)")
    print("  of which per task (a worker already up, on a running cluster): "
          f"{100 * (ratio('1 warm', 'loop') - 1):+.1f} %")

if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:2]))
