"""The streaming controller: the stream is batch planning when no window is late, on every local planner and
on fixed and free bases; late windows, late samples and bursts are counted and stay valid; bad samples are
refused in one line and the controller goes on. No verdict depends on the clock: a late window is made
late by holding the worker, not by timing it."""

from __future__ import annotations

import multiprocessing

import numpy as np
import pytest

import pmke
from pmke.online import Controller, StreamError, workers

from helpers import ARMS, PAPER, space_config

# benchmarks/realtime.py's Panda path 17 (random_panda.py, seed 1): a circle that brings the hand within 1 cm of
# the arm's own links. Before coal's warm start was turned off, the worker's replay of its windows asked coal in
# another order than batch planning and departed from it by 3e-7 rad.
NEAR_ITSELF = {
    "robot": {"name": "panda", "task": "xyz", "q_init": [
        0.17389738088498774, -0.9643475887238778, -0.2926928199025734, -2.7194002554635874, -0.2601315696819011,
        1.3241389733788531, 0.8149756636574341]},
    "path": {"type": "circle", "radius": 0.08304550920570253, "duration": 10.0,
             "center_direction": [-0.8097659387788692, -0.5286298309011859, 0.2546166260772463],
             "normal": [-0.16720644384595443, -0.20804955957595025, -0.9637205953473459]},
    "planner": {"name": "pmke"}}


def _path(config):
    cfg = config if isinstance(config, pmke.Config) else pmke.load_config(config)
    t = np.arange(cfg.path.steps(cfg.dt) + 1) * cfg.dt
    return cfg, t, cfg.path.sample(t)[0]


def _stream(ctrl: Controller, t, x, upto: float = np.inf) -> list:
    for ti, xi in zip(t, x, strict=True):
        if ti <= upto and ti > ctrl.path.until:
            ctrl.push(ti, xi)
    return [ctrl.step() for _ in range(ctrl.n_steps - ctrl.loop.i)]


@pytest.mark.parametrize("config,planner", [
    (PAPER / "sim1.yaml", "lsv"), (PAPER / "sim1.yaml", "wpinv"), (PAPER / "sim1.yaml", "pmke"),
    (PAPER / "sim1.yaml", "pmke_paper"), (ARMS / "panda_line.yaml", "lsv"), (ARMS / "panda_line.yaml", "wpinv"),
    (ARMS / "panda_line.yaml", "pmke"), (ARMS / "panda_line.yaml", "pmke_paper"), ("sim2_free small", "pmke"),
    ("panda near itself", "pmke_paper")])
def test_the_stream_is_batch_planning_when_no_window_is_late(config, planner):
    if config == "sim2_free small":  # a free base, on 200 IK steps: the same claim on any path
        config = space_config("sim2_free", small=True)
    if config == "panda near itself":  # its windows' clearance terms ask coal the most (they once read other bits)
        config = pmke.config_from_dict(NEAR_ITSELF)
    _, t, x = _path(config)
    batch = pmke.plan(config, planner).motion
    with Controller(config, planner) as ctrl:
        commands = _stream(ctrl, t, x)
        motion = ctrl.motion()
    np.testing.assert_allclose(motion.q, batch.q, atol=1e-9, rtol=0)
    assert ctrl.late == 0 and ctrl.starved == 0 and all(c.status in ("ok", "limit") for c in commands)
    np.testing.assert_allclose([c.qd for c in commands], batch.qd[:-1], atol=1e-7, rtol=0)
    assert motion.diagnostics["late_windows"] == 0


@pytest.mark.parametrize("background", [pytest.param("process", marks=pytest.mark.slow), "thread"])
def test_a_late_window_keeps_the_previous_spline_and_is_counted(monkeypatch, background):
    """The worker held until the run's end: every window after the first is late (deadline passed), the
    ticks go on with the spline they have, and the motion is valid and never a NaN."""
    config = PAPER / "sim1.yaml"
    cfg, t, x = _path(config)
    hold, solve = multiprocessing.get_context("fork").Event(), workers.Solver.solve  # seen by a forked worker

    def held(self, job):
        if job.i > 0:
            hold.wait(timeout=60)
        return solve(self, job)

    monkeypatch.setattr(workers.Solver, "solve", held)
    with Controller(config, "pmke", background=background) as ctrl:
        for ti, xi in zip(t, x, strict=True):
            ctrl.push(ti, xi)
        commands = [ctrl.step(deadline=None if ctrl.loop.i == 0 else -np.inf) for _ in range(ctrl.n_steps)]
        hold.set()
        motion = ctrl.motion()
    batch = pmke.plan(config, "pmke")
    assert ctrl.late == batch.motion.diagnostics["updates"] - 1 > 0  # every window but the first
    result = pmke.api.judge(cfg, "pmke", motion, 0.0)
    assert np.all(np.isfinite(motion.q)) and result.ok, result.status_reason
    assert result.kinetic_energy_integral > batch.kinetic_energy_integral
    assert len(commands) == ctrl.n_steps


def test_samples_pushed_late_or_in_bursts_degrade_gracefully():
    """Only the first 2 s pushed for the first 3 s of ticks: 100 ticks hold the last sample (degraded,
    counted) and the windows are cut at 2 s (short, counted); then the rest arrives in bursts of 1 s.
    Nothing is a NaN, every command is inside the joint limits."""
    config = PAPER / "sim1.yaml"
    cfg, t, x = _path(config)
    with Controller(config, "pmke") as ctrl:
        for ti, xi in zip(t, x, strict=True):
            if ti <= 2.0:
                ctrl.push(ti, xi)
        early = [ctrl.step() for _ in range(300)]
        for burst in np.arange(3.0, 11.0, 1.0):
            for ti, xi in zip(t, x, strict=True):
                if ctrl.path.until < ti <= burst:
                    ctrl.push(ti, xi)
            while ctrl.loop.i < min(ctrl.n_steps, int(round(burst / cfg.dt)) - 100):
                ctrl.step()
        while not ctrl.done:
            ctrl.step()
        motion = ctrl.motion()
    assert ctrl.starved == 100 and sum(c.status == "degraded" for c in early) == 100
    assert motion.diagnostics["short_windows"] > 0
    assert np.all(np.isfinite(motion.q)) and np.all(np.isfinite(motion.qd))
    assert np.all(motion.q >= cfg.robot.lower - 1e-9) and np.all(motion.q <= cfg.robot.upper + 1e-9)


@pytest.mark.parametrize("background", [False, "thread"])
def test_samples_that_lead_by_less_than_a_prediction_step_leave_every_window_cut_and_no_crash(background):
    """Each sample pushed 0.3 s before its tick, dT 1 s: no window has a sample ahead of its start, so none is
    solved (each counted short) and the arm steps as the inertia-weighted step does, to the bit."""
    cfg, t, x = _path(PAPER / "sim1.yaml")
    with Controller(cfg, "pmke", background=background) as ctrl:
        k = 0
        while not ctrl.done:
            while k < len(t) and t[k] <= ctrl.loop.i * cfg.dt + 0.3 + 1e-9:
                ctrl.push(t[k], x[k])
                k += 1
            ctrl.step()
        motion = ctrl.motion()
    assert motion.diagnostics["short_windows"] == 20 and motion.diagnostics["updates"] == 0
    assert np.array_equal(motion.q, pmke.plan(cfg, "wpinv").motion.q)


BAD = {
    "a NaN": (0.5, [np.nan, 0.1], "finite numbers"),
    "time going backwards": (0.0, [0.5, 0.1], "not after"),
    "the wrong length": (0.5, [0.5, 0.1, 0.2], "2 numbers"),
    "past the run's end": (11.0, [0.5, 0.1], "past the run's end"),
    "not a number": ("soon", [0.5, 0.1], "finite number"),
    "not numbers": (0.5, ["a", "b"], "list of numbers"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_a_bad_sample_is_refused_in_one_line_and_the_controller_goes_on(case):
    config = PAPER / "sim1.yaml"
    _, t, x = _path(config)
    with Controller(config, "lsv") as ctrl:
        ctrl.push(t[0], x[0])
        ctrl.push(t[1], x[1])
        when, value, needle = BAD[case]
        with pytest.raises(StreamError, match=needle) as exc:
            ctrl.push(when, value)
        assert "\n" not in str(exc.value)
        with pytest.raises(StreamError, match="only a pose task"):
            ctrl.push(0.7, [0.4, 0.1], quat=[0, 0, 0, 1])
        _stream(ctrl, t, x)
        assert ctrl.done and np.all(np.isfinite(ctrl.motion().q))
        with pytest.raises(StreamError, match="the run is over"):
            ctrl.step()


def test_a_step_before_any_sample_and_a_planner_that_does_not_stream_are_refused():
    with Controller(PAPER / "sim1.yaml", "lsv") as ctrl, pytest.raises(StreamError, match="no path sample"):
        ctrl.step()
    with pytest.raises(pmke.ConfigError, match="does not stream"):
        Controller(PAPER / "sim1.yaml", "global")


def test_a_pose_task_takes_its_orientation_as_a_quaternion():
    """UR5 along its pose line: the rotation pushed as a quaternion is the task's log3, the stream batch's."""
    config = ARMS / "ur5_pose_line.yaml"
    cfg, t, x = _path(config)
    import pinocchio as pin

    quats = [pin.Quaternion(pin.exp3(xi[3:])).coeffs() for xi in x]
    with Controller(config, "lsv") as ctrl:
        for ti, xi, qi in zip(t, x, quats, strict=True):
            ctrl.push(ti, xi[:3], quat=qi)
        _stream(ctrl, t, x)
        motion = ctrl.motion()
    np.testing.assert_allclose(motion.q, pmke.plan(config, "lsv").motion.q, atol=1e-9, rtol=0)


def test_pmke_stream_writes_a_result_folder_with_its_latency(tmp_path, cli):
    out = tmp_path / "st"
    proc = cli("stream", str(PAPER / "sim1.yaml"), "--planner", "lsv", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    assert "tick latency p50" in proc.stdout and "late windows 0" in proc.stdout and "+0.0000 %" in proc.stdout
    meta, arrays = pmke.load_result(out)
    assert meta["status"] == "ok" and arrays["q"].shape[0] == 1001
    import json

    latency = json.loads((out / "latency.json").read_text())
    assert latency["ticks"] == 1000 and latency["late_windows"] == 0 and latency["p99_ms"] >= latency["p50_ms"]


def test_pmke_stream_refuses_a_planner_that_does_not_stream_in_one_line(tmp_path, cli, one_line_error):
    one_line_error(cli("stream", str(PAPER / "sim1.yaml"), "--planner", "global", "--out", str(tmp_path / "o")),
                   "does not stream")
    assert not (tmp_path / "o").exists()


def test_a_model_and_typed_settings_stream_as_the_lower_api_plans():
    """No config: the Panda loaded by name, its start, T and PMKESettings; the stream is the planner's plan."""
    cfg = pmke.load_config(ARMS / "panda_line.yaml")
    settings = pmke.PMKESettings(dt=cfg.dt)
    batch = pmke.make_planner("pmke", settings).plan(cfg.robot, cfg.path, cfg.q_init)
    t = np.arange(cfg.path.steps(cfg.dt) + 1) * cfg.dt
    with Controller(model=cfg.robot, q_init=cfg.q_init, duration=cfg.path.duration, settings=settings) as ctrl:
        _stream(ctrl, t, cfg.path.sample(t)[0])
        motion = ctrl.motion()
    np.testing.assert_allclose(motion.q, batch.q, atol=1e-9, rtol=0)
    with pytest.raises(pmke.ConfigError, match="whole multiple"):
        Controller(model=cfg.robot, q_init=cfg.q_init, duration=10.005, settings=settings)
    with pytest.raises(pmke.ConfigError, match="give a config, or a model"):
        Controller(model=cfg.robot)


def test_a_ticks_single_target_reads_the_pushed_path_as_sample_does_to_the_bit():
    from pmke.online.pushed import SNAP, PushedPath

    rng = np.random.default_rng(3)
    path = PushedPath(10.0, 3)
    with pytest.raises(StreamError, match="samples from None"):
        path.at(0.0)
    path.push(0.0, rng.normal(size=3))
    assert np.array_equal(path.at(0.0), path.sample(0.0)[0][0])
    for t in np.cumsum(rng.uniform(1e-3, 0.05, 150)):
        path.push(float(t), rng.normal(size=3))
    ts = path._t[: path.count]
    probes = np.concatenate([ts, ts + SNAP / 2, ts - SNAP / 2, ts + 3 * SNAP, rng.uniform(0, ts[-1], 300)])
    for t in probes[(probes >= ts[0] - SNAP) & (probes <= ts[-1] + SNAP)]:
        assert np.array_equal(path.at(float(t)), path.sample(float(t))[0][0]), t
    with pytest.raises(StreamError, match="not at"):
        path.at(float(ts[-1]) + 1e-6)


def test_the_limit_status_is_numpys_isclose_to_the_limits_without_its_cost():
    from pmke.online.controller import _near

    rng = np.random.default_rng(4)
    limit = np.concatenate([rng.uniform(-3, 3, 40), [np.inf, -np.inf, 0.0]])
    tol = _near(limit)
    for scale in (1e-10, 1e-8, 1e-6, 3e-5, 1e-4, 1.0):
        q = np.where(np.isfinite(limit), limit, 0.0) + rng.normal(scale=scale, size=len(limit))
        assert np.array_equal(np.abs(q - limit) <= tol, np.isclose(q, limit, atol=1e-9)), scale


@pytest.mark.parametrize("config,planner", [(PAPER / "sim1.yaml", "pmke"), (ARMS / "panda_line.yaml", "pmke_paper")])
def test_a_step_prepared_between_ticks_is_the_step_the_tick_would_compute(config, planner):
    cfg, t, x = _path(config)
    with Controller(config, planner) as at_tick:
        expected = _stream(at_tick, t, x)
    with Controller(config, planner) as ctrl:
        for ti, xi in zip(t, x, strict=True):
            ctrl.push(ti, xi)
        got, prepared = [], 0
        for _ in range(ctrl.n_steps):
            prepared += ctrl.prepare()
            got.append(ctrl.step())
        assert ctrl.done and not ctrl.prepare()
        motion = ctrl.motion()
    every = ctrl.predictor.every if ctrl.predictor else ctrl.n_steps + 1
    assert prepared >= ctrl.n_steps - ctrl.n_steps // every - 1  # every tick that installs no window
    for a, b in zip(got, expected, strict=True):
        assert a.t == b.t and a.status == b.status
        assert np.array_equal(a.q, b.q) and np.array_equal(a.qd, b.qd) and np.array_equal(a.qdd, b.qdd)
    assert motion.diagnostics["ticks"] == ctrl.n_steps and motion.diagnostics["late_windows"] == 0


def test_a_step_whose_target_is_not_pushed_is_not_prepared_and_a_held_target_stays_the_ticks():
    _, t, x = _path(PAPER / "sim1.yaml")
    with Controller(PAPER / "sim1.yaml", "lsv") as ctrl, Controller(PAPER / "sim1.yaml", "lsv") as ref:
        for c in (ctrl, ref):
            for ti, xi in zip(t[:51], x[:51], strict=True):
                c.push(ti, xi)
        for _ in range(50):
            assert ctrl.prepare()
            ctrl.step(), ref.step()
        assert not ctrl.prepare() and ctrl.counts()["ticks"] == 50  # t = 0.51 s is not there yet
        held = ctrl.step()  # the tick computes it, holding the last sample, as without prepare
        assert held.status == "degraded" and np.array_equal(held.q, ref.step().q)
        for c in (ctrl, ref):
            c.push(t[52], x[52])
        assert ctrl.prepare() and np.array_equal(ctrl.step().q, ref.step().q)


def test_a_worker_process_that_dies_leaves_its_windows_late_and_the_ticks_going():
    config = PAPER / "sim1.yaml"
    cfg, t, x = _path(config)
    with Controller(config, "pmke", background="process") as ctrl:
        for ti, xi in zip(t, x, strict=True):
            ctrl.push(ti, xi)
        for _ in range(120):  # two windows solved
            ctrl.step()
        ctrl._worker.proc.kill()
        ctrl._worker.proc.join(timeout=30)
        while not ctrl.done:
            ctrl.step()  # no deadline: a tick that would wait for ever on a live worker
        motion = ctrl.motion()
    assert ctrl.late > 0 and motion.diagnostics["updates"] < pmke.plan(config, "pmke").motion.diagnostics["updates"]
    result = pmke.api.judge(cfg, "pmke", motion, 0.0)
    assert np.all(np.isfinite(motion.q)) and result.ok, result.status_reason


def test_the_lookahead_is_an_update_interval_less_a_tick_at_most_and_a_bad_one_is_refused():
    with Controller(PAPER / "sim1.yaml", "pmke") as ctrl:  # I = 0.5 s, dt = 0.01 s
        assert ctrl._worker.ahead == 49
    with Controller(PAPER / "sim1.yaml", "pmke", lookahead=30.0) as ctrl:
        assert ctrl._worker.ahead == 49
    with Controller(PAPER / "sim1.yaml", "pmke", lookahead=0.1, background="thread") as ctrl:
        assert ctrl._worker.ahead == 10
    for bad in (0.0, -1.0, np.nan):
        with pytest.raises(pmke.ConfigError, match="lookahead"):
            Controller(PAPER / "sim1.yaml", "pmke", lookahead=bad)
    with pytest.raises(pmke.ConfigError, match="background"):
        Controller(PAPER / "sim1.yaml", "pmke", background="gpu")


def test_two_late_windows_leave_the_next_ones_on_time_without_prepare(monkeypatch):
    """Windows 50 and 100 held until tick 120 and their ticks past their deadlines: those two are late. The
    ticks after 120 wait for their windows (no deadline), so every later window is installed, even with
    the two stale answers arriving meanwhile (a plain step() loop, no prepare())."""
    config = PAPER / "sim1.yaml"
    _, t, x = _path(config)
    hold, solve = multiprocessing.get_context("fork").Event(), workers.Solver.solve

    def held(self, job):
        if job.i in (50, 100):
            hold.wait(timeout=60)
        return solve(self, job)

    monkeypatch.setattr(workers.Solver, "solve", held)
    for background in ("process",):  # the thread worker's bookkeeping is the same code (_Worker)
        hold.clear()
        with Controller(config, "pmke", background=background) as ctrl:
            for ti, xi in zip(t, x, strict=True):
                ctrl.push(ti, xi)
            for k in range(ctrl.n_steps):
                if k == 120:
                    hold.set()
                ctrl.step(deadline=-np.inf if 0 < k < 120 else None)
            motion = ctrl.motion()
            assert len(ctrl._worker.results) <= 2  # the answers of ticks past are let go
        assert ctrl.late == 2, background
        assert motion.diagnostics["updates"] == pmke.plan(config, "pmke").motion.diagnostics["updates"] - 2


def test_a_job_for_the_worker_does_not_grow_with_the_run(monkeypatch):
    import pickle

    sizes, send = [], workers.ProcessWorker._send
    monkeypatch.setattr(workers.ProcessWorker, "_send", lambda self, job: (sizes.append(len(pickle.dumps(job))),
                                                                           send(self, job)))
    _, t, x = _path(ARMS / "panda_line.yaml")
    with Controller(ARMS / "panda_line.yaml", "pmke", background="process") as ctrl:
        _stream(ctrl, t, x)
    # the first has no spline yet; the last windows are shorter (cut at T)
    assert len(sizes) == 20 and max(sizes) <= sizes[1] + 100 < 8000, sizes


def _wait_for_exit(proc, tries: int = 300) -> None:
    for _ in range(tries):  # bounded: 30 s at most
        if not proc.is_alive():
            return
        proc.join(timeout=0.1)


def test_a_worker_process_stops_at_once_when_closed_busy_and_when_its_controller_is_dropped(monkeypatch):
    import gc

    hold, solve = multiprocessing.get_context("fork").Event(), workers.Solver.solve
    monkeypatch.setattr(workers.Solver, "solve", lambda self, job: (hold.wait(timeout=60), solve(self, job))[1])
    config = PAPER / "sim1.yaml"
    _, t, x = _path(config)
    ctrl = Controller(config, "pmke", background="process")
    for ti, xi in zip(t[:200], x[:200], strict=True):
        ctrl.push(ti, xi)
    ctrl.prepare()  # launches window 0, which the worker holds
    proc = ctrl._worker.proc
    ctrl.close()  # a job in flight: terminated, not waited for
    assert not proc.is_alive() and proc.exitcode is not None  # joined: no zombie
    other = Controller(config, "pmke", background="process")  # alive meanwhile: it inherits no pipe of ours
    dropped = Controller(config, "pmke", background="process")
    proc = dropped._worker.proc
    del dropped
    gc.collect()
    _wait_for_exit(proc)
    assert not proc.is_alive()
    other.close()
    hold.set()


def test_process_is_refused_where_fork_is_missing_and_the_default_is_a_thread_beside_other_threads(monkeypatch):
    import threading

    from pmke.online import controller

    monkeypatch.setattr(controller, "forks", lambda: False)
    with pytest.raises(pmke.ConfigError, match="background: 'process' needs fork"):
        Controller(PAPER / "sim1.yaml", "pmke", background="process")
    monkeypatch.undo()
    stop = threading.Event()
    other = threading.Thread(target=stop.wait, daemon=True)
    other.start()
    try:
        with Controller(PAPER / "sim1.yaml", "pmke") as ctrl:
            assert isinstance(ctrl._worker, workers.ThreadWorker)
    finally:
        stop.set()
