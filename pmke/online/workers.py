"""PMKE's window worker for the streaming controller: off the tick, in a forked process or a thread.

The window of update tick i starts from the arm's state at t_i, which the ticks before i make. Launched
at tick j (at most ``ahead`` ticks before i), a *job* carries what the worker needs and nothing else: the
arm's state at j, the pushed samples its reads use (the replay's targets, the window's), and the
predictor's running state (its spline and
counts). The worker replays ticks j..i on its own arm (its own Pinocchio data: the same arithmetic, so the
same bits), solves the window and sends the predictor's state back whole.

- :class:`ProcessWorker` (Linux, the default): a process forked when the controller is made, so it owns
  the arm as it was then without pickling it, and it never shares Python's interpreter lock with the
  tick. A job and its answer cross a pipe (a few kB).
- :class:`ThreadWorker`: a thread on a deep copy of the arm, where ``fork`` is not to be had. It takes
  turns with the tick for the interpreter lock.
"""

from __future__ import annotations

import copy
import gc
import multiprocessing as mp
import os
import queue
import sys
import threading
import time
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any

import numpy as np

from pmke.online.pushed import SNAP, PushedPath
from pmke.planners.base import TrackingLoop
from pmke.planners.predictive.planner import Predictor

STATE = ("spline", "pred", "pred_from", "times_ms", "failed", "messages", "short", "clearance_dropped")
FAILED = "failed"  # a window whose worker raised: late, as one not there in time
TAIL = 2  # the last velocities a replay reads (the step's and the window's start acceleration)
BACKLOG = 2  # windows handed over and not answered yet, at most: a pipe's buffer holds them, so a send never blocks


class StreamPredictor(Predictor):
    """PMKE's predictor on pushed samples: windows cut at the last sample; on the tick's side, windows
    taken from the worker (``owner`` given) instead of solved."""

    def __init__(self, cfg, robot, path: PushedPath, owner=None) -> None:  # noqa: ANN001
        super().__init__(cfg, robot, path)
        self.owner, self.short = owner, 0

    def _window_times(self, t0: float) -> np.ndarray:
        times = super()._window_times(t0)
        inside = times[times <= self.path.until + SNAP]
        if len(inside) < len(times):
            self.short += 1
        return inside

    def _update(self, t0: float, q: np.ndarray, qd_hist: np.ndarray, robot) -> None:  # noqa: ANN001
        if self.path.until <= t0 + SNAP:  # no sample ahead to aim at: the spline goes on
            return
        if self.owner is None:
            return super()._update(t0, q, qd_hist, robot)
        done = self.owner.window_result(round(t0 / self.cfg.dt))
        if done is not None:  # the worker's predictor after this window: its spline and its counts
            self.spline, self.pred = done["spline"], self.pred[:0]
            self.times_ms, self.failed, self.messages = done["times_ms"], done["failed"], done["messages"]
            self.short, self.clearance_dropped = done["short"], done["clearance_dropped"]
        # else late: the previous spline goes on

    def state(self) -> dict[str, Any]:
        """The running state a window reads and writes (copies: the tick's own goes on)."""
        out = {k: getattr(self, k) for k in STATE}
        out["pred"], out["times_ms"], out["messages"] = self.pred.copy(), list(self.times_ms), list(self.messages)
        return out


@dataclass
class Job:
    """Update tick ``i``'s window, launched at tick ``j``: q_j, the last velocities, a free base's anchor, the
    pushed samples its reads use (times s, task vectors) and the tick's predictor state."""

    i: int
    j: int
    q: np.ndarray
    qd: np.ndarray
    anchor: tuple[np.ndarray, np.ndarray] | None
    ts: np.ndarray
    xs: np.ndarray
    state: dict[str, Any]


class Solver:
    """The worker's side: its own arm, tracker and predictor; :meth:`solve` replays a job's ticks and
    solves its window."""

    def __init__(self, owner, robot) -> None:  # noqa: ANN001 - owner: the Controller (its settings, T, dt)
        self.robot, self.q_init, self.dt, self.n_steps, self.T = robot, owner.q_init, owner.dt, owner.n_steps, \
            owner.duration
        self.tracker = owner.planner.tracker(robot)
        self.pred = StreamPredictor(owner.settings, robot, PushedPath(self.T, robot.m))

    def solve(self, job: Job) -> dict[str, Any]:
        pred, robot, dt = self.pred, self.robot, self.dt
        pred.path = PushedPath.of(self.T, job.ts, job.xs)
        for k, v in job.state.items():
            setattr(pred, k, v)
        loop = TrackingLoop(robot, self.q_init, dt, self.tracker, self.n_steps, pred.secondary)
        q = np.full((job.j + 1, len(job.q)), np.nan)  # the history a replay never reads, NaN
        qd = np.full((job.j, robot.nv), np.nan)
        q[job.j] = job.q
        if job.j:
            qd[-len(job.qd):] = job.qd
        anchored = SimpleNamespace(q_anchor=job.anchor[0], b_anchor=job.anchor[1]) if job.anchor else None
        loop.resume(q, qd, anchored)  # on the worker's own arm, anchored where the tick's is
        for k in range(job.j, job.i):
            loop.step(pred.path.at((k + 1) * dt))
        pred._update(job.i * dt, loop.q[job.i], loop.qd[: job.i], loop.model)
        return {k: getattr(pred, k) for k in STATE}


class _Worker:
    """The tick's side: when to launch a window, the job, and its answer (``results[i]``: None while it
    is solved, then the predictor state, or FAILED)."""

    def __init__(self, owner, ahead: int) -> None:  # noqa: ANN001
        self.owner, self.ahead, self.every = owner, ahead, owner.predictor.every
        self.results: dict[int, Any] = {}

    def launch_ahead(self, j: int, now: bool = False) -> None:
        """Before step j: start the next update tick's window if it is at most ``ahead`` ticks away and the
        samples it reads are pushed, up to the window's end (``now``, at the update tick itself: whatever
        is there past its start; the window is cut at the last sample)."""
        owner = self.owner
        pred, dt, path, loop = owner.predictor, owner.dt, owner.path, owner.loop
        i = -(-j // self.every) * self.every
        if i in self.results or i - j > self.ahead or i >= owner.n_steps:
            return
        if i * dt > pred.last_start + 1e-9 and pred.spline is not None:
            return  # past the last update
        window = Predictor._window_times(pred, i * dt)
        if path.until <= i * dt + SNAP or (not now and path.until < window[-1] - SNAP):
            return  # not yet: a window launched with part of its samples would be cut short for nothing
        if sum(v is None for v in self.results.values()) >= BACKLOG:
            return  # the worker is behind: this window will be late; the tick must never wait to hand it over
        ts, xs = path.reads(np.concatenate([np.arange(j + 1, i + 1) * dt, window]))
        anchor = (loop.model.q_anchor, loop.model.b_anchor) if loop.floating else None
        job = Job(i, j, loop.q[j].copy(), loop.qd[max(0, j - TAIL):j].copy(), anchor, ts, xs, pred.state())
        self.results[i] = None
        self._send(job)

    def ready(self, i: int) -> bool:
        """Tick i's window is solved (or failed: a late one either way)."""
        self._drain()
        return self.results.get(i) is not None

    def collect(self, i: int, deadline: float | None) -> dict[str, Any] | None:
        """Tick i's window (the tick is at i now), waiting for it until ``deadline`` (None: as long as it takes);
        one its lookahead could not start (its samples came late) starts now."""
        if i not in self.results:
            self.launch_ahead(i, now=True)
        if i not in self.results:
            return None
        self._wait(i, deadline)
        out = self.results.get(i)
        return out if isinstance(out, dict) else None  # None: still solving; a str: FAILED

    def _drain(self) -> None:
        pass

    def _send(self, job: Job) -> None:
        raise NotImplementedError

    def _wait(self, i: int, deadline: float | None) -> None:
        raise NotImplementedError

    def stop(self) -> None:
        raise NotImplementedError


class ThreadWorker(_Worker):
    """The window worker as a thread, on a deep copy of the arm (Pinocchio's data is not shared)."""

    def __init__(self, owner, ahead: int) -> None:  # noqa: ANN001
        super().__init__(owner, ahead)
        self.solver = Solver(owner, copy.deepcopy(owner.robot))
        self.jobs: queue.Queue = queue.Queue()
        self.done = threading.Condition()
        self.thread = threading.Thread(target=self._run, name="pmke-window", daemon=True)
        self.thread.start()

    def _send(self, job: Job) -> None:
        self.jobs.put(job)

    def _wait(self, i: int, deadline: float | None) -> None:
        with self.done:
            left = None if deadline is None else max(0.0, deadline - time.perf_counter())
            self.done.wait_for(lambda: self.results.get(i) is not None, left)

    def _run(self) -> None:
        while (job := self.jobs.get()) is not None:
            out = _solve(self.solver, job)
            with self.done:
                self.results[job.i] = out
                self.done.notify_all()

    def stop(self) -> None:
        self.jobs.put(None)


class ProcessWorker(_Worker):
    """The window worker as a process forked from the controller's: the arm as it was then, its own."""

    def __init__(self, owner, ahead: int) -> None:  # noqa: ANN001
        super().__init__(owner, ahead)
        ctx = mp.get_context("fork")
        self.conn, child = ctx.Pipe()
        self.proc = ctx.Process(target=_serve, args=(child, self.conn, owner), name="pmke-window", daemon=True)
        self.proc.start()
        child.close()

    def _send(self, job: Job) -> None:
        try:
            self.conn.send(job)
        except OSError:  # the worker is gone: every window from now on is late
            self._gone()

    def _drain(self) -> None:
        try:
            while self.conn.poll():
                i, out = self.conn.recv()
                self.results[i] = out
        except (EOFError, OSError):
            self._gone()

    def _gone(self) -> None:
        for i, out in self.results.items():
            if out is None:
                self.results[i] = FAILED

    def _wait(self, i: int, deadline: float | None) -> None:
        while True:
            self._drain()
            if self.results.get(i) is not None:
                return
            left = None if deadline is None else deadline - time.perf_counter()
            if left is not None and left <= 0:
                return
            if not self.proc.is_alive():
                self._gone()
                return
            try:
                self.conn.poll(left if left is not None else 1.0)
            except OSError:
                self._gone()

    def stop(self) -> None:
        try:
            self.conn.send(None)
        except OSError:  # gone already
            pass
        self.proc.join(timeout=5)
        if self.proc.is_alive():
            self.proc.terminate()
        self.conn.close()


def _solve(solver: Solver, job: Job) -> Any:
    try:
        return solver.solve(job)
    except Exception:  # noqa: BLE001 - a failed window is a late one: the tick keeps its spline
        return FAILED


def _serve(conn, parent_end, owner) -> None:  # noqa: ANN001 - runs in the forked child
    parent_end.close()
    gc.freeze()  # the parent's objects, inherited: out of the collector's passes (and its copy-on-write)
    solver, parent = Solver(owner, owner.robot), os.getppid()
    while True:
        if not conn.poll(1.0):
            if os.getppid() != parent:
                return  # the controller's process is gone
            continue
        try:
            job = conn.recv()
        except EOFError:
            return
        if job is None:
            return
        conn.send((job.i, _solve(solver, job)))


def forks() -> bool:
    """Whether a worker process can be forked here (Linux; elsewhere ``fork`` is missing or unsafe)."""
    return sys.platform.startswith("linux") and "fork" in mp.get_all_start_methods()
