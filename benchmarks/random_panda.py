"""PMKE against the local methods and GLOBAL on random reachable Panda xyz paths (a benchmark, not a test).

For every path it plans LSV, WPINV (the inertia-weighted pseudoinverse), PMKE as
pmke runs it by default (``method: improved``) and the paper's PMKE
(``method: paper``), and GLOBAL on the first ``n_global`` paths; it prints the
counts and medians the issues set as goals: improved PMKE below WPINV on at least
95 of 100 paths and never more than 1 % above it, at most 2 % above GLOBAL at the
median, and no invalid motion.

    python benchmarks/random_panda.py [N] [SEED] [N_GLOBAL]
"""

from __future__ import annotations

import statistics
import sys
from collections.abc import Iterator

import numpy as np

import pmke

DEFAULT_POSE = np.array([0.0, -0.785398, 0.0, -2.35619, 0.0, 1.5707, 0.785398])
PLANNERS = {"lsv": {}, "wpinv": {}, "pmke": {}, "paper": {"method": "paper"}}


def random_path(rng: np.random.Generator) -> dict:
    """A random line (5-30 cm) or circle (a third of that in radius) in a random direction, without its duration."""
    u = rng.normal(size=3)
    u /= np.linalg.norm(u)
    size = rng.uniform(0.05, 0.3)
    if rng.random() < 0.5:
        return {"type": "line", "direction": u.tolist(), "length": float(size)}
    n = np.cross(u, rng.normal(size=3))
    return {"type": "circle", "radius": float(size / 3), "center_direction": u.tolist(),
            "normal": (n / np.linalg.norm(n)).tolist()}


def random_config(rng: np.random.Generator) -> dict | None:
    """A random line or circle from a random pose near the SRDF default; None if unreachable."""
    q0 = DEFAULT_POSE + rng.uniform(-0.4, 0.4, 7)
    path = random_path(rng)
    raw = {"robot": {"name": "panda", "task": "xyz", "q_init": q0.tolist()},
           "path": {**path, "duration": 10.0}, "planner": {"name": "pmke"}}
    try:
        pmke.config_from_dict(raw)
    except pmke.PmkeError:
        return None
    return raw


def random_configs(rng: np.random.Generator, n: int) -> Iterator[tuple[int, dict]]:
    """``n`` reachable random configs, numbered from 1 (unreachable draws skipped, the rng advanced)."""
    done = 0
    while done < n:
        raw = random_config(rng)
        if raw is not None:
            done += 1
            yield done, raw


def _plan(raw: dict, name: str, settings: dict) -> pmke.Result:
    planner = "pmke" if name == "paper" else name
    cfg = pmke.config_from_dict({**raw, "planner": {"name": planner, planner: settings}})
    return pmke.plan(cfg, planner)


def main(n: int = 100, seed: int = 1, n_global: int = 10) -> None:
    rng = np.random.default_rng(seed)
    energy: dict[str, list[float]] = {k: [] for k in [*PLANNERS, "global"]}
    times: dict[str, list[float]] = {k: [] for k in energy}
    bad = []
    for done, raw in random_configs(rng, n):
        names = [*PLANNERS, "global"] if done <= n_global else list(PLANNERS)
        for name in names:
            res = _plan(raw, name, PLANNERS.get(name, {}))
            energy[name].append(res.kinetic_energy_integral)
            times[name].append(res.wall_time)
            if not res.ok:  # validity: tracking, every limit, rest at both ends, no failed window
                bad.append((done, name, res.status))
        ratio = energy["pmke"][-1] / energy["wpinv"][-1]
        print(f"[{done}/{n}] {raw['path']['type']:6} PMKE/WPINV {ratio:.4f}", file=sys.stderr, flush=True)
    report(n, seed, energy, times, bad)


def report(n: int, seed: int, energy: dict, times: dict, bad: list) -> None:
    med = statistics.median
    e = {k: np.array(v) for k, v in energy.items()}
    vs_w = e["pmke"] / e["wpinv"]
    print(f"random Panda xyz paths: {n} (seed {seed})")
    print(f"  improved PMKE below WPINV on {int(np.sum(vs_w < 1))} of {n}, worst {100 * (vs_w.max() - 1):+.2f} %"
          f"  [goal: at least 95 of 100, none above +1 %]")
    print(f"  paper PMKE below WPINV on {int(np.sum(e['paper'] < e['wpinv']))} of {n}")
    saving = {p: 100 * (1 - med(e[p] / e["lsv"])) for p in ("pmke", "wpinv", "paper")}
    print(f"  median saving against LSV: improved PMKE {saving['pmke']:.1f} %, WPINV {saving['wpinv']:.1f} %, "
          f"paper PMKE {saving['paper']:.1f} %")
    k = len(e["global"])
    if k:
        above = {p: 100 * (e[p][:k] / e["global"] - 1) for p in ("pmke", "paper", "wpinv")}
        figures = ", ".join(f"{p} {med(a):.2f} % ({a.max():.2f} %)" for p, a in above.items())
        print(f"  above GLOBAL on the first {k} paths, median (worst): {figures}  [goal: improved PMKE median <= 2 %]")
    print(f"  motions not valid (status): {len(bad)} {bad[:10]}")
    print("  median run time: " + ", ".join(f"{p} {med(t):.3f} s" for p, t in times.items() if t))


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:4]))
