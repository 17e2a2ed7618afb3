"""PMKE online: a streaming controller, one IK step per control tick, on a path pushed as it arrives.

``ctrl = Controller(config, planner="pmke")``; ``ctrl.push(t, x)`` as samples arrive; ``cmd = ctrl.step()``
once a tick gives the next IK step's ``q``, ``qd``, ``qdd`` (rad, rad/s, rad/s^2) and a status. Every local
planner streams (LSV, WPINV, PMKE with either method), on any loadable arm, fixed or free-floating.

**The window never runs in the tick.** PMKE's window for update tick i starts from the arm's state at
t_i, which the ticks before i make. A worker (:mod:`pmke.online.workers`: a forked process, or a thread)
starts it ``lookahead`` s ahead: it replays the ticks from the current one to i on its own arm (its own
Pinocchio data: the same arithmetic, so the same bits), solves the window there and hands the spline over
whole. Tick i then installs it, or, when it
is not ready by the tick's deadline, goes on with the previous spline (the paper's rule for a failed
update) and counts the window *late*. Without a deadline (a run as fast as it can, or a test) the tick
waits: no window is late, and the streamed motion is batch ``pmke.plan``'s, to the bit (docs/online.md).

**The tick need not compute at all.** A step's command depends only on the arm's state, which the step
before makes, and on its target: once the target is pushed (and at an update tick, once its window is
solved) nothing the tick brings can change it. :meth:`Controller.prepare`, called in the gap after a tick,
computes the next command then, and :meth:`Controller.step` hands it out at once: the same bits, with the
tick's latency a read. A target that arrives only at its tick is computed in the tick, as without it.

**A path that is not there yet.** A tick whose target (t_{i+1}) has not been pushed holds the last sample
pushed (status ``degraded``, counted ``starved``). A window whose horizon reaches past the last sample is
cut there (counted ``short``): PMKE works on what it has, as the path's end cuts the improved method's
windows. The limits and the rest at the end hold as in offline planning (the same IK step).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pmke.api import as_config
from pmke.config.runfile import Config
from pmke.exceptions import ConfigError, SettingsError
from pmke.model.interface import ArmModel
from pmke.online.pushed import SNAP, PushedPath, StreamError
from pmke.online.workers import ProcessWorker, StreamPredictor, ThreadWorker, forks, forks_by_default
from pmke.planners import PLANNERS, TrackerSettings, make_planner
from pmke.planners.base import TrackingLoop
from pmke.planners.motion import Motion
from pmke.planners.predictive.planner import PMKE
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


def _ahead(lookahead: float | None, dt: float, every: int) -> int:
    """The lookahead in ticks: 1 .. every - 1 (a window launched before the previous update would start
    from a predictor state without it)."""
    if lookahead is None:
        return max(1, every - 1)
    if not np.isfinite(lookahead) or lookahead <= 0:
        raise ConfigError(f"lookahead: expected a positive time in s, got {lookahead!r}")
    return max(1, min(int(round(lookahead / dt)), every - 1))


def _near(limit: np.ndarray) -> np.ndarray:
    return np.where(np.isfinite(limit), 1e-9 + 1e-5 * np.abs(limit), -1.0)


class Controller:
    """A streaming controller (see the module docstring).

    Args:
        config: a run file's path, a mapping like one or a loaded :class:`Config` (the arm, the start, the
            run's duration T and the settings; its path is not used: samples come by :meth:`push`).
        planner: ``lsv``, ``wpinv``, ``pmke`` or ``pmke_paper`` (default: the config's, or the settings').
        model, q_init, duration, settings: instead of a config, as the lower API takes them: any loaded arm
            (:func:`pmke.load_robot`, fixed or free base), its start (rad), T (s) and typed settings
            (:class:`pmke.PMKESettings` and the others; their ``dt`` is the tick's step).
        background: where PMKE's windows are solved: ``"process"`` (a worker process forked now, which owns the
            arm as it is and never shares the interpreter lock with the tick), ``"thread"`` (a worker thread on
            a copy of the arm), True (the default: a process on Linux from a process with no other thread,
            else a thread) or False (in the tick).
        lookahead: how far ahead of an update tick its window may start, s (default and at most: the update
            interval less one tick, so the worker has the whole interval once the samples are there).
    """

    def __init__(self, config: Config | dict | str | Path | None = None, planner: str | None = None, *,
                 model: ArmModel | None = None, q_init: np.ndarray | None = None, duration: float | None = None,
                 settings: TrackerSettings | None = None, background: bool | str = True,
                 lookahead: float | None = None) -> None:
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
        self.starved, self.late, self.ticks = 0, 0, 0
        self._prepared: Command | None = None  # the next tick's, made by prepare()
        self._deadline: float | None = None  # the current tick's (step's argument)
        self.predictor = None
        if isinstance(self.planner, PMKE):
            self.predictor = StreamPredictor(settings, robot, self.path)
        secondary = self.predictor.secondary if self.predictor else None
        self.loop = TrackingLoop(robot, q0, self.dt, self.planner.tracker(robot), self.n_steps, secondary)
        lo, hi = self.loop.tracker.lower, self.loop.tracker.upper
        # np.isclose(q, limit, atol=1e-9) without its per-call cost; an infinite limit is never near
        self._lo, self._hi, self._lo_tol, self._hi_tol = lo, hi, _near(lo), _near(hi)
        self._worker = None
        if background not in (True, False, "process", "thread"):
            raise ConfigError(f"background: {background!r} is not one of True, False, 'process', 'thread'")
        if background and self.predictor is not None:
            if background == "process" and not forks():
                raise ConfigError("background: 'process' needs fork (Linux); use 'thread' here")
            kind = ProcessWorker if background == "process" or (background is True and forks_by_default()) \
                else ThreadWorker
            self.predictor.owner = self
            self._worker = kind(self, _ahead(lookahead, self.dt, self.predictor.every))
        if self.predictor is not None:  # the tick plays intervals out itself only without a worker
            self.predictor.play_with(self.loop.tracker, self.n_steps, memo=self._worker is None)

    # ---- the tick -------------------------------------------------------
    def push(self, t: float, x: np.ndarray, quat: np.ndarray | None = None) -> None:
        """Add the path sample at ``t`` (s): the task vector, or a pose's position and quaternion (x, y, z, w)."""
        self.path.push(t, x, quat)

    def step(self, deadline: float | None = None) -> Command:
        """The next tick's command: the one :meth:`prepare` made between ticks if there is one (then the tick
        computes nothing), else the IK step computed now. ``deadline`` (a :func:`time.perf_counter` value):
        past it, a window not ready is late; None waits for it (a run as fast as it can)."""
        if self.ticks >= self.n_steps:
            raise StreamError(f"the run is over: all {self.n_steps} steps of {self.duration} s are done")
        if self._prepared is not None:
            cmd, self._prepared = self._prepared, None
        else:
            self._launch(self.loop.i)
            cmd = self._advance(deadline)
        self.ticks += 1
        return cmd

    def prepare(self) -> bool:
        """Compute the next tick's command now, between ticks, where nothing the tick could bring would change
        it: its target is pushed, and at a PMKE update tick the worker's window is ready. :meth:`step` then
        returns it at once; the motion is the same bits either way. True: a command is waiting."""
        i = self.loop.i
        if self._prepared is not None or i >= self.n_steps:
            return self._prepared is not None
        self._launch(i)
        if self._settled(i):
            self._prepared = self._advance(None)
        return self._prepared is not None

    def _launch(self, i: int) -> None:
        if self._worker is not None:  # before step i, in the gap where prepare() runs, or else in its tick
            self._worker.launch_ahead(i)

    def _settled(self, i: int) -> bool:
        if self.path.until < (i + 1) * self.dt - SNAP:
            return False  # its target can still come: the tick reads it
        if self.predictor is None or not self.predictor.updates_at(i):
            return True
        return self._worker is not None and self._worker.ready(i)  # in the tick, a window sees what it has

    def _advance(self, deadline: float | None) -> Command:
        """IK step ``loop.i``: the command at t_{i+1} (its window launched by the caller)."""
        i = self.loop.i
        self._deadline = deadline
        t_next = (i + 1) * self.dt
        degraded = self.path.until < t_next - SNAP
        if degraded:
            if not self.path.count:
                raise StreamError("no path sample pushed yet: push at least the start before the first step")
            self.starved += 1
        x_next = self.path.at(min(t_next, self.path.until))
        r = self.loop.step(x_next)
        q, qd = self.loop.q, self.loop.qd
        qdd = (qd[i] - (qd[i - 1] if i else 0.0)) / self.dt
        at_limit = ((np.abs(r.q - self._lo) <= self._lo_tol) | (np.abs(r.q - self._hi) <= self._hi_tol)).any()
        status = "degraded" if degraded else "singular" if r.damped else "limit" if at_limit else "ok"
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
        return self.ticks >= self.n_steps

    def motion(self) -> Motion:
        """The motion streamed, once every step is done, with its diagnostics."""
        if not self.done:
            raise StreamError(f"the run is not over: {self.ticks} of {self.n_steps} steps done")
        t = np.arange(self.n_steps + 1) * self.dt
        motion = self.loop.motion(t, self.path.sample(np.minimum(t, self.path.until))[0])
        motion.diagnostics = self.counts()
        return motion

    def counts(self) -> dict:
        """What the stream counted: ticks that held a target, late and short windows, and PMKE's own. ``ticks``
        are the commands handed out; the others include a step :meth:`prepare` made and not handed out yet
        (its window installed, or counted late)."""
        out = {"ticks": self.ticks, "starved_ticks": self.starved, "late_windows": self.late,
               "short_windows": self.predictor.short if self.predictor else 0}
        if self.predictor is not None:
            out.update(self.predictor.diagnostics())
        return out

    def close(self) -> None:
        """Stop the window worker (or use the controller as a context manager; the worker is a daemon, so an
        unclosed controller does not keep Python alive)."""
        if self._worker is not None:
            self._worker.stop()

    def __enter__(self) -> Controller:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
