"""PMKE against LSV and WPINV under the torque cost on random paths of other arms, gravity on (a benchmark,
not a test).

``random_panda_torque.py``'s kind of paths (lines and circles, 5-30 cm, 10 s, from random poses within
0.4 rad of a working pose) on the UR5, Kinova's arm and the xArm 7 of example-robot-data, and on pybullet's
KUKA iiwa (``iiwa``: read from ``$PMKE_THIRD_PARTY_URDFS``, pybullet_data's folder; pybullet is not a
dependency). PMKE and LSV under ``cost: torque``; WPINV is the inertia-weighted step (a cost of the velocities:
it has no torque-weighted step). It prints every run, PMKE/LSV at the median and at worst, how often PMKE is
below WPINV, and every motion that is not valid, with its reason.

    python benchmarks/random_arms_torque.py ARM [N] [SEED]      # ARM: ur5, kinova, xarm7 or iiwa
"""

from __future__ import annotations

import os
import statistics
import sys
from pathlib import Path

import numpy as np

import pmke

sys.path.insert(0, str(Path(__file__).parent))
from random_panda import random_path  # noqa: E402  (a sibling script, not a package)

POSES = {"ur5": [0.0, -1.3, 1.6, -1.87, -1.57, 0.0],
         "kinova": [1.5707, 2.618, 4.712485, 3.1415, 2.618, 0.0],
         "xarm7": [0.0, 0.3, 0.0, 1.2, 0.0, 0.9, 0.0],
         "iiwa": [0.0, 0.6, 0.0, -1.2, 0.0, 0.8, 0.0]}
PLANNERS = ("lsv", "wpinv", "pmke")


def _robot(arm: str) -> dict:
    if arm != "iiwa":
        return {"name": arm}
    urdf = Path(os.environ.get("PMKE_THIRD_PARTY_URDFS", "/nonexistent")) / "kuka_iiwa" / "model.urdf"
    if not urdf.is_file():
        sys.exit("iiwa: set PMKE_THIRD_PARTY_URDFS to pybullet_data's folder (pip install pybullet in a scratch venv)")
    return {"urdf": str(urdf), "ee_frame": "lbr_iiwa_link_7"}


def random_configs(arm: str, rng: np.random.Generator, n: int):
    """``n`` reachable random runs on ``arm``, as {planner: Config}, numbered from 1 (unreachable draws skipped)."""
    pose, robot, done = np.array(POSES[arm]), _robot(arm), 0
    while done < n:
        q0 = pose + rng.uniform(-0.4, 0.4, len(pose))
        raw = {"robot": {**robot, "task": "xyz", "q_init": q0.tolist(), "gravity": [0, 0, -9.81]},
               "path": {**random_path(rng), "duration": 10.0}}
        try:
            configs = {p: pmke.config_from_dict({**raw, "planner": {"name": p, **(
                {p: {"cost": "torque"}} if p == "pmke" else {})}}) for p in PLANNERS}
        except pmke.PmkeError:  # the path leaves the arm's reach: another draw
            continue
        done += 1
        yield done, configs


def main(arm: str, n: int = 10, seed: int = 1) -> None:
    torque: dict[str, list[float]] = {p: [] for p in PLANNERS}
    bad = []
    for done, configs in random_configs(arm, np.random.default_rng(seed), n):
        line = []
        for p, cfg in configs.items():
            r = pmke.plan(cfg, p)
            torque[p].append(r.costs["torque"])
            line.append(f"{p} {r.costs['torque']:.0f} {r.status}")
            if not r.ok:
                bad.append((done, p, r.status, r.status_reason))
        print(f"[{done}/{n}] " + ", ".join(line), file=sys.stderr, flush=True)
    e = {k: np.array(v) for k, v in torque.items()}
    r = e["pmke"] / e["lsv"]
    print(f"random {arm} xyz paths under the torque cost, gravity on: {n} (seed {seed}), N^2 m^2 s")
    print(f"  PMKE/LSV: median {statistics.median(r):.3f}, worst {r.max():.3f}")
    print(f"  PMKE below WPINV on {int(np.sum(e['pmke'] < e['wpinv']))} of {n}")
    print(f"  motions not valid: {len(bad)}")
    for b in bad:
        print(f"    path {b[0]}, {b[1]}: {b[2]} ({b[3]})")


if __name__ == "__main__":
    main(sys.argv[1], *(int(a) for a in sys.argv[2:4]))
