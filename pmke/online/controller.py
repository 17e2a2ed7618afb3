"""PMKE online: a streaming controller, one IK step per control tick, on a path pushed as it arrives.

``ctrl = Controller(config, planner="pmke")``; ``ctrl.push(t, x)`` as samples arrive; ``cmd = ctrl.step()``
once a tick gives the next IK step's ``q``, ``qd``, ``qdd`` (rad, rad/s, rad/s^2) and a status. Every local
planner streams (LSV, WPINV, PMKE with either method), on any loadable arm, fixed or free-floating.

**The window never runs in the tick.** PMKE's window for update tick i starts from the arm's state at
t_i, which the ticks before i make. A worker thread starts ``lookahead`` s ahead: it replays the ticks
from the current one to i on its own copy of the arm (its own Pinocchio data: the same arithmetic, so the
same bits), solves the window there and hands the spline over whole. Tick i then installs it, or, when it
is not ready by the tick's deadline, goes on with the previous spline (the paper's rule for a failed
update) and counts the window *late*. Without a deadline (a run as fast as it can, or a test) the tick
waits: no window is late, and the streamed motion is batch ``pmke.plan``'s, to the bit.

**A path that is not there yet.** A tick whose target (t_{i+1}) has not been pushed holds the last sample
pushed (status ``degraded``, counted ``starved``). A window whose horizon reaches past the last sample is
cut there (counted ``short``): PMKE works on what it has, as the path's end cuts the improved method's
windows. The limits and the rest at the end hold as in offline planning (the same IK step).
"""

from __future__ import annotations

import copy
import queue
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pmke.api import as_config
from pmke.config.runfile import Config
from pmke.exceptions import ConfigError, SettingsError
from pmke.model.interface import ArmModel
from pmke.online.pushed import SNAP, PushedPath, StreamError
from pmke.planners import PLANNERS, TrackerSettings, make_planner
from pmke.planners.base import TrackingLoop
from pmke.planners.motion import Motion
from pmke.planners.predictive.planner import PMKE, Predictor
from pmke.planners.settings import whole_multiple

STREAMED = ("lsv", "wpinv", "pmke", "pmke_paper")


@dataclass(frozen=True)
class Command:
    """One tick's command: the configuration at ``t`` (s) and the speed and acceleration of the step to it."""

    t: float
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    status: str  # ok | degraded (a target held, not pushed yet) | singular (a damped step) | limit (a joint at one)


def _streams(name: str) -> None:
    if name not in STREAMED:
        raise ConfigError(f"planner: {name!r} does not stream; a controller runs {', '.join(STREAMED)}")


class _StreamPredictor(Predictor):
    """PMKE's predictor on pushed samples: windows cut at the last sample; on the tick thread, windows taken
    from the worker (``solve_here`` False) instead of solved."""

    def __init__(self, cfg, robot, path: PushedPath, owner: Controller | None) -> None:  # noqa: ANN001
        super().__init__(cfg, robot, path)
        self.owner, self.solve_here, self.short = owner, owner is None, 0

    def _window_times(self, t0: float) -> np.ndarray:
        times = super()._window_times(t0)
        inside = times[times <= self.path.until + SNAP]
        if len(inside) < len(times):
            self.short += 1
        return inside

    def _update(self, t0: float, q: np.ndarray, qd_hist: np.ndarray, robot) -> None:  # noqa: ANN001
        if self.path.until <= t0 + SNAP:  # no sample ahead to aim at: the spline goes on
            return
        if not self.solve_here:
            done = self.owner.window_result(round(t0 / self.cfg.dt))
            if done is not None:  # the worker's predictor after this window: its spline and its counts
                self.spline, self.pred = done.spline, self.pred[:0]
                self.times_ms, self.failed, self.messages = done.times_ms, done.failed, done.messages
                self.short, self.clearance_dropped = done.short, done.clearance_dropped
            return  # else late: the previous spline goes on
        super()._update(t0, q, qd_hist, robot)


class Controller:
    """A streaming controller (see the module docstring).

    Args:
        config: a run file's path, a mapping like one or a loaded :class:`Config` (the arm, the start, the
            run's duration T and the settings; its path is not used: samples come by :meth:`push`).
        planner: ``lsv``, ``wpinv``, ``pmke`` or ``pmke_paper`` (default: the config's, or the settings').
        model, q_init, duration, settings: instead of a config, as the lower API takes them: any loaded arm
            (:func:`pmke.load_robot`, fixed or free base), its start (rad), T (s) and typed settings
            (:class:`pmke.PMKESettings` and the others; their ``dt`` is the tick's step).
        background: solve PMKE's windows off the tick, in a worker thread on a copy of the arm (default True).
        lookahead: how far ahead of an update tick its window starts, s (default 0.1).
    """

    def __init__(self, config: Config | dict | str | Path | None = None, planner: str | None = None, *,
                 model: ArmModel | None = None, q_init: np.ndarray | None = None, duration: float | None = None,
                 settings: TrackerSettings | None = None, background: bool = True, lookahead: float = 0.1) -> None:
        if config is not None:
            cfg = as_config(config)
            name = planner or cfg.planner
            _streams(name)
            robot, q0, T, settings = cfg.robot, cfg.q_init, cfg.path.duration, cfg.settings(name)
        else:
            if model is None or q_init is None or duration is None or settings is None:
                raise ConfigError("Controller: give a config, or a model with q_init, duration and settings")
            name = planner or next((n for n, c in PLANNERS.items() if type(settings) is c.Settings), "")
            _streams(name)
            robot, q0, T = model, np.asarray(q_init, float), float(duration)
            try:
                settings.check_duration(T)
            except SettingsError as exc:
                raise ConfigError(f"settings.{exc.field}: {exc.reason}") from None
        self.name, self.settings, self.robot, self.q_init, self.dt = name, settings, robot, q0, settings.dt
        self.n_steps = whole_multiple(T, self.dt)
        if self.n_steps is None:
            raise ConfigError(f"duration: {T} s is not a whole multiple of the step dt = {self.dt} s")
        self.duration = T
        self.path = PushedPath(T, robot.m)
        self.planner = make_planner(name, settings)
        self.starved, self.late = 0, 0
        self._deadline: float | None = None  # the current tick's (step's argument)
        self.predictor = None
        if isinstance(self.planner, PMKE):
            self.predictor = _StreamPredictor(settings, robot, self.path, None)
        secondary = self.predictor.secondary if self.predictor else None
        self.loop = TrackingLoop(robot, q0, self.dt, self.planner.tracker(robot), self.n_steps, secondary)
        self._worker = None
        if background and self.predictor is not None:
            self._worker = _Worker(self, copy.deepcopy(robot), max(1, int(round(lookahead / self.dt))))
            self.predictor.owner, self.predictor.solve_here = self, False

    # ---- the tick -------------------------------------------------------
    def push(self, t: float, x: np.ndarray, quat: np.ndarray | None = None) -> None:
        """Add the path sample at ``t`` (s): the task vector, or a pose's position and quaternion (x, y, z, w)."""
        self.path.push(t, x, quat)

    def step(self, deadline: float | None = None) -> Command:
        """The next IK step's command. ``deadline`` (a :func:`time.perf_counter` value): past it, a window not
        ready is late; None waits for it (a run as fast as it can)."""
        i = self.loop.i
        if i >= self.n_steps:
            raise StreamError(f"the run is over: all {self.n_steps} steps of {self.duration} s are done")
        self._deadline = deadline
        t_next = (i + 1) * self.dt
        degraded = self.path.until < t_next - SNAP
        if degraded:
            if not self.path.count:
                raise StreamError("no path sample pushed yet: push at least the start before the first step")
            self.starved += 1
        x_next = self.path.sample(min(t_next, self.path.until))[0][0]
        r = self.loop.step(x_next)
        q, qd = self.loop.q, self.loop.qd
        qdd = (qd[i] - (qd[i - 1] if i else 0.0)) / self.dt
        lo, hi = self.loop.tracker.lower, self.loop.tracker.upper
        at_limit = np.any(np.isclose(r.q, lo, atol=1e-9) | np.isclose(r.q, hi, atol=1e-9))
        status = "degraded" if degraded else "singular" if r.damped else "limit" if at_limit else "ok"
        if self._worker is not None:  # after the step: the worker has the gap until the next tick to itself
            self._worker.launch_ahead(self.loop.i)
        return Command(t_next, q[i + 1].copy(), qd[i].copy(), qdd, status)

    def window_result(self, i: int):  # noqa: ANN201
        """The worker's window for update tick i (None: late, counted)."""
        done = self._worker.collect(i, self._deadline)
        if done is None:
            self.late += 1
        return done

    # ---- after the run --------------------------------------------------
    @property
    def done(self) -> bool:
        return self.loop.i >= self.n_steps

    def motion(self) -> Motion:
        """The motion streamed, once every step is done, with its diagnostics."""
        if not self.done:
            raise StreamError(f"the run is not over: {self.loop.i} of {self.n_steps} steps done")
        t = np.arange(self.n_steps + 1) * self.dt
        motion = self.loop.motion(t, self.path.sample(np.minimum(t, self.path.until))[0])
        motion.diagnostics = self.counts()
        return motion

    def counts(self) -> dict:
        """What the stream counted: ticks that held a target, late and short windows, and PMKE's own."""
        out = {"ticks": self.loop.i, "starved_ticks": self.starved, "late_windows": self.late,
               "short_windows": self.predictor.short if self.predictor else 0}
        if self.predictor is not None:
            out.update(self.predictor.diagnostics())
        return out

    def close(self) -> None:
        """Stop the worker thread (or use the controller as a context manager; the thread is a daemon, so an
        unclosed controller does not keep the process alive)."""
        if self._worker is not None:
            self._worker.stop()

    def __enter__(self) -> Controller:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class _Worker:
    """The window worker: replays the ticks up to an update tick on its own arm and solves its window."""

    def __init__(self, owner: Controller, robot: ArmModel, ahead: int) -> None:
        self.owner, self.robot, self.ahead = owner, robot, ahead  # its own arm: Pinocchio's data is not shared
        self.tracker = owner.planner.tracker(robot)
        self.every = owner.predictor.every
        self.jobs: queue.Queue = queue.Queue()
        self.results: dict[int, tuple[threading.Event, list]] = {}
        self.thread = threading.Thread(target=self._run, name="pmke-window", daemon=True)
        self.thread.start()

    def launch_ahead(self, j: int) -> None:
        """At tick j: start the next update tick's window if it is at most ``ahead`` ticks away and its replay's
        targets are pushed."""
        pred, dt = self.owner.predictor, self.owner.dt
        i = -(-j // self.every) * self.every
        if i in self.results or i - j > self.ahead or i >= self.owner.n_steps:
            return
        if i * dt > pred.last_start + 1e-9 and pred.spline is not None:
            return  # past the last update
        if self.owner.path.until < i * dt - SNAP:
            return  # the ticks before it are not pushed yet
        loop = self.owner.loop
        state = (j, loop.q[: j + 1].copy(), loop.qd[:j].copy(), loop.model, copy.copy(pred), pred.pred.copy())
        event = threading.Event()
        self.results[i] = (event, [])
        self.jobs.put((i, state))

    def collect(self, i: int, deadline: float | None):  # noqa: ANN201
        """Tick i's window (the tick is at i now), waiting for it until ``deadline`` (None: as long as it takes);
        one its lookahead could not start (its samples came late) starts now."""
        if i not in self.results:
            self.launch_ahead(i)
        if i not in self.results:
            return None
        event, out = self.results[i]
        if deadline is None:
            event.wait()
        elif not event.wait(max(0.0, deadline - time.perf_counter())):
            return None
        return out[0] if out else None

    def _run(self) -> None:
        while True:
            job = self.jobs.get()
            if job is None:
                return
            i, state = job
            event, out = self.results[i]
            try:
                out.append(self._replay(i, *state))
            except Exception:  # noqa: BLE001 - a failed window is a late one: the tick keeps the spline
                pass
            event.set()

    def _replay(self, i: int, j: int, q: np.ndarray, qd: np.ndarray, model, pred: Predictor,  # noqa: ANN001
                cached: np.ndarray) -> Predictor:
        owner, robot = self.owner, self.robot
        pred.pred, pred.solve_here, pred.times_ms, pred.messages = cached, True, list(pred.times_ms), \
            list(pred.messages)
        loop = TrackingLoop(robot, owner.q_init, owner.dt, self.tracker, owner.n_steps, pred.secondary)
        loop.resume(q, qd, model)  # on the worker's own arm, anchored where the tick's is
        for k in range(j, i):
            loop.step(owner.path.sample((k + 1) * owner.dt)[0][0])
        pred._update(i * owner.dt, loop.q[i], loop.qd[:i], loop.model)
        return pred

    def stop(self) -> None:
        self.jobs.put(None)
