"""PMKE against LSV and GLOBAL under the torque cost on random Panda paths, gravity on (a benchmark, not a test).

The paths of ``random_panda.py`` (lines and circles from random poses near the SRDF default), planned
with ``cost: torque`` by LSV, PMKE as it runs by default (dT = 1 s, h = 6), PMKE with the finer
window and braked steering of ``configs/costs/panda_line_torque.yaml`` (dT = 0.5 s, steering_brake 0.25)
and GLOBAL. It prints PMKE/GLOBAL at the median and at worst, PMKE
against LSV, and every motion that is not valid. GLOBAL takes 1-3 minutes a path here.

    python benchmarks/random_panda_torque.py [N] [SEED]
"""

from __future__ import annotations

import statistics
import sys
from pathlib import Path

import numpy as np

import pmke

sys.path.insert(0, str(Path(__file__).parent))
from random_panda import random_configs  # noqa: E402  (a sibling script, not a package)

PLANNERS = {"lsv": ("lsv", {}), "pmke": ("pmke", {"cost": "torque"}),
            "pmke_fine": ("pmke", {"cost": "torque", "prediction_step": 0.5, "steering_brake": 0.25}),
            "global": ("global", {"cost": "torque", "time_limit": 400})}


def _plan(raw: dict, planner: str, settings: dict) -> pmke.Result:
    raw = {**raw, "robot": {**raw["robot"], "gravity": [0.0, 0.0, -9.81]},
           "planner": {"name": planner, planner: settings}}
    return pmke.plan(pmke.config_from_dict(raw), planner)


def main(n: int = 5, seed: int = 3) -> None:
    rng = np.random.default_rng(seed)
    torque: dict[str, list[float]] = {k: [] for k in PLANNERS}
    bad: list[tuple[int, str, str]] = []
    for done, raw in random_configs(rng, n):
        for name, (planner, settings) in PLANNERS.items():
            res = _plan(raw, planner, settings)
            torque[name].append(res.costs["torque"])
            if not res.ok:
                bad.append((done, name, res.status))
        print(f"[{done}/{n}] " + ", ".join(f"{k} {v[-1]:.1f}" for k, v in torque.items()), file=sys.stderr, flush=True)
    e = {k: np.array(v) for k, v in torque.items()}
    med = statistics.median
    print(f"random Panda xyz paths under the torque cost, gravity on: {n} (seed {seed}), N^2 m^2 s")
    for name in ("pmke", "pmke_fine", "lsv"):
        r = e[name] / e["global"]
        print(f"  {name}/GLOBAL: median {med(r):.3f}, worst {r.max():.3f}")
    print(f"  PMKE below LSV on {int(np.sum(e['pmke'] < e['lsv']))} of {n}")
    print(f"  motions not valid (status): {len(bad)} {bad[:10]}")


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:3]))
