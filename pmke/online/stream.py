"""``pmke stream``: the controller against a run file's own path, at wall-clock pace or as fast as it can.

The path's samples arrive ``lead`` s ahead of the tick that needs them (the window's horizon, the
worker's lookahead of up to an update interval, and 0.2 s: a path known that far ahead, as the paper
assumes), one tick at a time. Each tick's latency is the time
:meth:`~pmke.online.controller.Controller.step` took. After each tick the runner calls
:meth:`~pmke.online.controller.Controller.prepare`, so the next tick's IK step runs in the gap when its
target is there (``at_tick`` False, the default); ``compute`` is that IK step's own time, wherever it
ran, which is the tick's latency for a target that arrives only at its tick. With ``realtime`` the ticks
keep the rate's wall-clock schedule and a tick's window is late past half a period; as fast as it can,
no window is ever late (the tick waits) and the motion is batch PMKE's.
"""

from __future__ import annotations

import gc
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pmke.api import as_config, judge, plan
from pmke.config.runfile import Config
from pmke.io.result import Result, write_folder
from pmke.online.controller import Controller

SWITCH = 2e-4  # s: the interpreter's thread switch interval while streaming
SPIN = 5e-4  # s: the end of a tick's wait spent spinning, for a punctual start (sleep wakes late by about this)


@dataclass
class StreamRun:
    """A streamed run: its checked result, each tick's latency and its IK step's compute time (s), how many
    ticks were prepared between ticks, the counts, and batch's energy."""

    result: Result
    latency: np.ndarray
    compute: np.ndarray
    prepared: int
    counts: dict
    batch_energy: float
    realtime: bool
    rate: float

    def latency_summary(self) -> dict:
        ms, cs = self.latency * 1e3, self.compute * 1e3
        return {"ticks": int(len(ms)), "rate_hz": self.rate, "realtime": self.realtime,
                "p50_ms": float(np.percentile(ms, 50)), "p99_ms": float(np.percentile(ms, 99)),
                "max_ms": float(ms.max()), "worst_tick": int(np.argmax(ms)), "prepared_ticks": self.prepared,
                "compute_p50_ms": float(np.percentile(cs, 50)), "compute_p99_ms": float(np.percentile(cs, 99)),
                "compute_max_ms": float(cs.max()), **self.counts,
                "energy": self.result.kinetic_energy_integral, "batch_energy": self.batch_energy}

    def report(self) -> str:
        s = self.latency_summary()
        pace = "wall-clock pace" if self.realtime else "as fast as it can"
        return (f"streamed {s['ticks']} ticks at {s['rate_hz']:g} Hz ({pace}): "
                f"tick latency p50 {s['p50_ms']:.3f} ms, p99 {s['p99_ms']:.3f} ms, max {s['max_ms']:.3f} ms "
                f"(tick {s['worst_tick']}); {s['prepared_ticks']} ticks prepared between ticks\n"
                f"IK step compute p50 {s['compute_p50_ms']:.3f} ms, p99 {s['compute_p99_ms']:.3f} ms, "
                f"max {s['compute_max_ms']:.3f} ms; late windows {s['late_windows']}, short {s['short_windows']}, "
                f"starved ticks {s['starved_ticks']}\n"
                f"kinetic energy {s['energy']:.6e} J s, batch {self.result.planner} {s['batch_energy']:.6e} "
                f"({100 * (s['energy'] / s['batch_energy'] - 1):+.4f} %); status {self.result.status}")

    def save(self, out: str | Path) -> Path:
        """The result folder with ``latency.json`` beside ``result.json``, written whole or not at all."""
        r = self.result
        return write_folder(out, {"result.json": r.to_json(), "latency.json": self.latency_summary()},
                            {"motion.npz": r.arrays()})


def run_stream(config: Config | dict | str | Path, planner: str | None = None, realtime: bool = False,
               rate: float | None = None, at_tick: bool = False) -> StreamRun:
    """Stream the config's path through a :class:`Controller` (see the module docstring)."""
    cfg = as_config(config)  # loaded once: the controller and batch planning share it
    ctrl = Controller(cfg, planner)
    rate = rate or 1.0 / ctrl.dt
    period = 1.0 / rate
    t = np.arange(ctrl.n_steps + 1) * ctrl.dt
    x = cfg.path.sample(t)[0]
    s = ctrl.settings
    # the window's samples there by its launch, an update interval ahead of its tick
    lead = getattr(s, "horizon", 0) * getattr(s, "prediction_step", 0.0) + getattr(s, "update_interval", 0.0) + 0.2
    latency, compute, pushed, prepared, ahead = np.empty(ctrl.n_steps), np.empty(ctrl.n_steps), 0, 0, False
    switch = sys.getswitchinterval()
    sys.setswitchinterval(SWITCH)  # a thread worker hands the interpreter back within this, not Python's 5 ms
    gc.collect()
    gc.freeze()  # what is loaded stays out of the collector's passes: a pass over it in a tick took ~10 ms
    start = zero = time.perf_counter()  # zero: the schedule's origin, once the first tick is done
    try:
        for i in range(ctrl.n_steps):
            while pushed < len(t) and t[pushed] <= (i + 1) * ctrl.dt + lead:
                ctrl.push(t[pushed], x[pushed])
                pushed += 1
            due = zero + i * period
            if realtime:
                _wait_until(due)
            began = time.perf_counter()
            # the first tick waits for its window (the run starts once the first prediction is there)
            ctrl.step(deadline=began + period / 2 if realtime and i else None)
            latency[i] = time.perf_counter() - began
            if not i:  # the arm starts once the first prediction is there: the schedule too, else the
                zero = began + latency[0]  # first window's wait would come out of the second window's time
            if not ahead:
                compute[i] = latency[i]
            if i + 1 < ctrl.n_steps and not at_tick:  # after the tick: the gap is the next step's
                began = time.perf_counter()
                ahead = ctrl.prepare()
                if ahead:
                    compute[i + 1], prepared = time.perf_counter() - began, prepared + 1
        motion = ctrl.motion()
    finally:
        ctrl.close()
        sys.setswitchinterval(switch)
        gc.unfreeze()
    result = judge(cfg, ctrl.name, motion, time.perf_counter() - start)
    batch = plan(cfg, ctrl.name)
    return StreamRun(result, latency, compute, prepared, ctrl.counts(), batch.kinetic_energy_integral, realtime,
                     rate)


def _wait_until(due: float) -> None:
    """Sleep until ``SPIN`` s before ``due``, then spin to it."""
    left = due - time.perf_counter()
    if left > SPIN:
        time.sleep(left - SPIN)
    while time.perf_counter() < due:
        pass
