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
import signal
import sys
import threading
import time
import weakref
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any

import numpy as np

from pmke.online.pushed import SNAP, PushedPath
from pmke.planners.base import TrackingLoop
from pmke.planners.predictive.planner import Predictor

FAILED, TAKEN = "failed", "taken"  # results: a window whose worker raised (late); one installed already
# a window's additions to the predictor's counts
COUNTS = ("failed", "short", "clearance_dropped", "restarted", "regularized", "rejected", "coasted")
TAIL = 2  # the last velocities a replay reads (the step's and the window's start acceleration)
BACKLOG = 2  # jobs handed over and not answered yet, at most: a pipe's buffer holds them, so a send never blocks
_PARENT_ENDS: set = set()  # the tick's ends of the live workers' pipes: a forked worker closes its copies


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

    def _played_steps(self, i: int, n_steps: int, end: float) -> int:  # those whose targets are pushed
        pushed = int(np.floor((self.path.until + SNAP) / self.cfg.dt)) - i
        return max(0, min(super()._played_steps(i, n_steps, end), pushed))

    def _update(self, t0: float, q: np.ndarray, qd_hist: np.ndarray, robot) -> None:  # noqa: ANN001
        if self.path.until <= t0 + SNAP:  # no sample ahead to aim at: the spline goes on
            return
        if self.owner is None:
            return super()._update(t0, q, qd_hist, robot)
        done = self.owner.window_result(round(t0 / self.cfg.dt))
        if done is not None:  # the worker's window: its spline, and what it adds to the counts
            self.spline, self.pred, self.coast_to = done["spline"], self.pred[:0], done["coast_to"]
            self.times_ms += done["times_ms"]
            self.messages += done["messages"]
            for k in COUNTS:
                setattr(self, k, getattr(self, k) + done[k])
        # else late: the previous spline goes on


@dataclass
class Job:
    """Update tick ``i``'s window, launched at tick ``j``: q_j, the last velocities, a free base's anchor, the
    pushed samples its reads use (times s, task vectors) and the tick's spline then. Its size does not grow
    with the run."""

    i: int
    j: int
    q: np.ndarray
    qd: np.ndarray
    anchor: tuple[np.ndarray, np.ndarray] | None
    ts: np.ndarray
    xs: np.ndarray
    spline: Any
    coast_to: int = -1


class Solver:
    """The worker's side: its own arm, tracker, predictor and loop; :meth:`solve` replays a job's ticks and
    solves its window."""

    def __init__(self, owner, robot) -> None:  # noqa: ANN001 - owner: the Controller (its settings, T, dt)
        self.dt, self.T = owner.dt, owner.duration
        self.pred = StreamPredictor(owner.settings, robot, PushedPath(self.T, robot.m))
        # one loop for every job: a replay writes the rows it steps over and reads only q_j and the last qd
        self.loop = TrackingLoop(robot, owner.q_init, owner.dt, owner.planner.tracker(robot), owner.n_steps,
                                 self.pred.secondary)
        self.pred.play_with(self.loop.tracker, owner.n_steps)

    def solve(self, job: Job) -> dict[str, Any]:
        pred, loop, dt = self.pred, self.loop, self.dt
        pred.path = PushedPath.of(self.T, job.ts, job.xs)
        # the spline evaluated afresh where the tick used a cached evaluation: the same times, the same bits
        pred.spline, pred.pred, pred.pred_from, pred.coast_to = job.spline, pred.pred[:0], 0, job.coast_to
        pred.times_ms, pred.messages = [], []
        for k in COUNTS:
            setattr(pred, k, 0)
        anchored = SimpleNamespace(q_anchor=job.anchor[0], b_anchor=job.anchor[1]) if job.anchor else None
        loop.resume(job.j, job.q, job.qd, anchored)  # on the worker's own arm, anchored where the tick's is
        for k in range(job.j, job.i):
            loop.step(pred.path.at((k + 1) * dt))
        pred._update(job.i * dt, loop.q[job.i], loop.qd[: job.i], loop.model)
        return {"spline": pred.spline, "coast_to": pred.coast_to, "times_ms": pred.times_ms, "messages": pred.messages,
                **{k: getattr(pred, k) for k in COUNTS}}


class _Worker:
    """The tick's side: when to launch a window, the job, and its answer (``results[i]``: None while it
    is solved, then its answer, FAILED, or TAKEN once installed)."""

    def __init__(self, owner, ahead: int) -> None:  # noqa: ANN001
        self.owner, self.ahead, self.every = owner, ahead, owner.predictor.every
        self.results: dict[int, Any] = {}
        self.in_flight, self.dead = 0, False  # jobs handed over and not answered; the worker gone
        self._window: tuple[int, np.ndarray | None] = (-1, None)  # the next update tick's window times

    def launch_ahead(self, j: int, now: bool = False) -> None:
        """Before step j: start the next update tick's window if it is at most ``ahead`` ticks away and the
        samples it reads are pushed, up to the window's end (``now``, at the update tick itself: whatever
        is there past its start; the window is cut at the last sample)."""
        self._drain()
        for k in [k for k in self.results if k < j]:  # their ticks are past: late or installed
            del self.results[k]
        owner = self.owner
        pred, dt, path, loop = owner.predictor, owner.dt, owner.path, owner.loop
        i = -(-j // self.every) * self.every
        if i in self.results or i - j > self.ahead or i >= owner.n_steps or not pred.updates_at(i):
            return
        if self._window[0] != i:  # the same times each tick until it launches
            self._window = (i, Predictor._window_times(pred, i * dt))
        window = self._window[1]
        if path.until <= i * dt + SNAP or (not now and path.until < window[-1] - SNAP):
            return  # not yet: a window launched with part of its samples would be cut short for nothing
        if self.dead or self.in_flight >= BACKLOG:
            return  # the worker is behind: this window will be late; the tick must never wait to hand it over
        played = np.arange(i + 1, i + 1 + pred._played_steps(i, owner.n_steps, window[-1])) * dt if pred.player \
            else np.zeros(0)
        ts, xs = path.reads(np.concatenate([np.arange(j + 1, i + 1) * dt, window, played]))
        anchor = (loop.model.q_anchor, loop.model.b_anchor) if loop.floating else None
        job = Job(i, j, loop.q[j].copy(), loop.qd[max(0, j - TAIL):j].copy(), anchor, ts, xs, pred.spline,
                  pred.coast_to)
        self.results[i] = None
        self.in_flight += 1
        self._send(job)

    def ready(self, i: int) -> bool:
        """Tick i's window is solved (or failed: a late one either way)."""
        self._drain()
        return self.results.get(i) is not None

    def collect(self, i: int, deadline: float | None) -> dict[str, Any] | None:
        """Tick i's window (the tick is at i now), waiting for it until ``deadline`` (None: as long as it takes);
        one its lookahead could not start (its samples came late) starts now."""
        self._drain()
        while i not in self.results and self.in_flight >= BACKLOG and not self._past(deadline):
            if (got := self._receive(self._left(deadline))) is not None:  # the tick waits its deadline out
                self._answer(*got)
        if i not in self.results:
            self.launch_ahead(i, now=True)
        if i not in self.results:
            return None
        self._wait(i, deadline)
        out = self.results.get(i)
        if out is not None:
            self.results[i] = TAKEN
        return out if isinstance(out, dict) else None  # None: still solving; a str: FAILED

    def _answer(self, i: int, out: Any) -> None:
        self.in_flight -= 1
        if self.results.get(i, TAKEN) is None:  # else its tick is past: nobody reads it
            self.results[i] = out

    def _drain(self) -> None:
        while not self.dead and (got := self._receive(0.0)) is not None:
            self._answer(*got)

    def _wait(self, i: int, deadline: float | None) -> None:
        while not self.dead:
            self._drain()
            if self.results.get(i) is not None or self._past(deadline):
                return
            if (got := self._receive(self._left(deadline))) is not None:
                self._answer(*got)

    @staticmethod
    def _left(deadline: float | None) -> float | None:
        return None if deadline is None else max(0.0, deadline - time.perf_counter())

    def _past(self, deadline: float | None) -> bool:
        return self.dead or (deadline is not None and time.perf_counter() >= deadline)

    def _gone(self) -> None:
        """The worker is gone: every window in flight, and every one from now on, is late."""
        self.dead, self.in_flight = True, 0
        for i, out in self.results.items():
            if out is None:
                self.results[i] = FAILED

    def _send(self, job: Job) -> None:
        raise NotImplementedError

    def _receive(self, timeout: float | None) -> tuple[int, Any] | None:
        """The next answer, waiting up to ``timeout`` s for it (None: as long as it takes)."""
        raise NotImplementedError

    def stop(self) -> None:
        raise NotImplementedError


class ThreadWorker(_Worker):
    """The window worker as a thread, on a deep copy of the arm (Pinocchio's data is not shared). The
    thread touches nothing of the tick's: jobs and answers cross two queues."""

    def __init__(self, owner, ahead: int) -> None:  # noqa: ANN001
        super().__init__(owner, ahead)
        self.solver = Solver(owner, copy.deepcopy(owner.robot))
        self.jobs: queue.Queue = queue.Queue()
        self.answers: queue.Queue = queue.Queue()
        self.thread = threading.Thread(target=self._run, name="pmke-window", daemon=True)
        self.thread.start()

    def _send(self, job: Job) -> None:
        self.jobs.put(job)

    def _receive(self, timeout: float | None) -> tuple[int, Any] | None:
        try:
            return self.answers.get(timeout=timeout) if timeout != 0.0 else self.answers.get_nowait()
        except queue.Empty:
            return None

    def _run(self) -> None:
        while (job := self.jobs.get()) is not None:
            self.answers.put((job.i, _solve(self.solver, job)))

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
        _PARENT_ENDS.add(self.conn)
        # a controller dropped without close() stops its worker when it is collected (or at exit)
        self._finalizer = weakref.finalize(self, _shutdown, self.proc, self.conn, False)

    def _send(self, job: Job) -> None:
        try:
            self.conn.send(job)
        except OSError:
            self._gone()

    def _receive(self, timeout: float | None) -> tuple[int, Any] | None:
        try:
            return self.conn.recv() if self.conn.poll(timeout) else None
        except (EOFError, OSError):  # the worker died
            self._gone()
            return None

    def stop(self) -> None:
        """Stop the worker: at once if it is solving windows nobody will read, else once it has read its last
        job (and joined either way: no zombie left)."""
        if self._finalizer.detach() is not None:
            _shutdown(self.proc, self.conn, self.in_flight == 0 and not self.dead)


def _shutdown(proc, conn, patient: bool) -> None:  # noqa: ANN001
    _PARENT_ENDS.discard(conn)
    if patient:
        try:
            conn.send(None)
            proc.join(timeout=5)
        except OSError:  # gone already
            pass
    if proc.is_alive():
        proc.terminate()
        proc.join(timeout=5)
    if proc.is_alive():
        proc.kill()
    proc.join()
    conn.close()


def _solve(solver: Solver, job: Job) -> Any:
    try:
        return solver.solve(job)
    except Exception:  # noqa: BLE001 - a failed window is a late one: the tick keeps its spline
        return FAILED


def _serve(conn, parent_end, owner) -> None:  # noqa: ANN001 - runs in the forked child
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the controller's to handle; it stops this worker
    parent_end.close()
    for other in list(_PARENT_ENDS):  # other workers' pipes, inherited: their workers see their ends close
        other.close()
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


def forks_by_default() -> bool:
    """Fork the worker unless asked: where it can, and only from a process with no other thread (a fork
    copies the locks other threads hold, and a lock held then is held for ever in the child)."""
    return forks() and threading.active_count() == 1
