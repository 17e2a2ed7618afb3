"""interval_check: each window's update interval is played out before its prediction steers the arm."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import pmke
from pmke.evaluate.metrics import tracking_errors
from pmke.evaluate.validate import TRACKING_TOL
from pmke.online import Controller
from pmke.planners import make_planner
from pmke.planners.base import TrackingLoop
from pmke.planners.predictive import lookahead, planner
from pmke.planners.settings import PMKESettings
from pmke.planners.tracker import Tracker

from helpers import ARMS, PAPER, space_config

# a random Panda path (benchmarks/random_panda_torque.py's seed 3, its 5th): under the torque cost the window at
# t0 = 4.5 s steered the null space so fast that, within the acceleration limits, the path was missed by 18 mm
PANDA_PATH = {
    "robot": {"name": "panda", "task": "xyz", "gravity": [0.0, 0.0, -9.81],
              "q_init": [0.2969113198348713, -0.9650984984415384, 0.04944777498471192, -2.4364650230956375,
                         0.0903275935219513, 1.328011391817699, 0.5296280326744762]},
    "path": {"type": "line", "direction": [-0.8614706737718802, 0.032250675207168136, -0.506782174291583],
             "length": 0.2802699193207325, "duration": 10.0},
    "planner": {"name": "pmke", "pmke": {"cost": "torque"}},
}


def test_the_tolerance_is_the_verdicts():
    assert lookahead.MISSED == TRACKING_TOL


@pytest.mark.parametrize("cost,on", [("kinetic_energy", False), ("torque", True), ("electrical", True)])
def test_the_check_is_on_for_a_cost_of_the_torques(cost, on):
    assert PMKESettings(cost=cost).interval_check is on
    assert PMKESettings(cost=cost, interval_check=not on).interval_check is (not on)


@pytest.mark.parametrize("i,steps", [(0, 1000), (400, 100), (950, 50)])
def test_the_played_steps_are_the_runs_own(i, steps):
    """From any step of an LSV run (its q_i and last velocity), the played steps are the run's: the same errors,
    to the bit (resumed with the previous step's speed and the steps left to the rest at the end)."""
    cfg = pmke.load_config(PAPER / "sim1.yaml")
    motion = pmke.plan(cfg, "lsv").motion
    tracker = make_planner("lsv", cfg.settings("lsv")).tracker(cfg.robot)
    n = len(motion.t) - 1
    played = lookahead.played_error(tracker, cfg.robot, cfg.path, motion.q[i], motion.qd[i - 1:i], i, steps, n,
                                    cfg.dt, None)
    assert played == (np.max(tracking_errors(cfg.robot, motion)[i + 1:i + steps + 1]), 0.0)


@pytest.mark.parametrize("name", ["sim1_free", "sim2_free"])
def test_on_a_free_base_the_played_steps_are_the_runs_own(name):
    """On a free base the play starts from the run's own model at step i (its anchor and held centre of mass):
    its errors are the run's, to the bit; a loop started afresh at q_i would hold another centre of mass."""
    cfg = space_config(name, small=True)
    tracker = make_planner("lsv", cfg.settings("lsv")).tracker(cfg.robot)
    n = cfg.path.steps(cfg.dt)
    x_ref = cfg.path.sample(np.arange(n + 1) * cfg.dt)[0]
    loop = TrackingLoop(cfg.robot, np.asarray(cfg.q_init, float), cfg.dt, tracker, n)
    i, steps = n // 2, n // 4
    for k in range(i):
        loop.step(x_ref[k + 1])
    model, q_i, qd_prev = loop.model, loop.q[i].copy(), loop.qd[i - 1:i].copy()
    played = lookahead.played_error(tracker, model, cfg.path, q_i, qd_prev, i, steps, n, cfg.dt, None)
    for k in range(i, i + steps):
        loop.step(x_ref[k + 1])
    placement, _ = loop.model.kinematics(loop.q[i + steps])
    x = np.vstack((loop.x[i + 1:i + steps], loop.model.task_vector(placement)))
    assert played == (np.max(np.linalg.norm(x_ref[i + 1:i + steps + 1] - x, axis=1)), 0.0)
    assert played[0] < lookahead.MISSED  # a loop started afresh at q_i: millimetres


def test_a_pose_tasks_play_reads_the_orientation_too():
    """On a pose task the play's orientation error is the verdict's (the angle of the rotation between them)."""
    cfg = pmke.load_config(ARMS / "panda_pose_line.yaml")
    motion = pmke.plan(cfg, "lsv").motion
    tracker = make_planner("lsv", cfg.settings("lsv")).tracker(cfg.robot)
    n, i = len(motion.t) - 1, 100
    played = lookahead.played_error(tracker, cfg.robot, cfg.path, motion.q[i], motion.qd[i - 1:i], i, 50, n,
                                    cfg.dt, None)
    assert played[0] == np.max(tracking_errors(cfg.robot, motion)[i + 1:i + 51])
    rel = [np.linalg.norm(pin.log3(pin.exp3(r).T @ pin.exp3(a)))
           for r, a in zip(motion.x_ref[i + 1:i + 51, 3:], motion.x[i + 1:i + 51, 3:], strict=True)]
    assert played[1] == max(rel)
    assert not lookahead.misses(played) and lookahead.misses((0.0, 2e-6)) and lookahead.misses((2e-6, 0.0))


@pytest.mark.parametrize("config", [PAPER / "sim1.yaml", ARMS / "panda_line.yaml", "sim2_free small"])
def test_where_every_interval_keeps_the_path_the_check_changes_nothing(config, monkeypatch):
    """Every interval is played out (its steps, all of the run's), and the run takes its steps from the plays,
    solving none again, on a free base too: the motion is the one planned without the check, to the bit."""
    cfg = space_config("sim2_free", small=True) if config == "sim2_free small" else pmke.load_config(config)
    solved, played = [], []
    real_step, real_play = Tracker._step, planner.played_error
    monkeypatch.setattr(Tracker, "_step", lambda self, *a: solved.append(self.records) or real_step(self, *a))
    monkeypatch.setattr(planner, "played_error", lambda *a: played.append(a[6]) or real_play(*a))
    on = make_planner("pmke", PMKESettings(dt=cfg.dt, interval_check=True)).plan(cfg.robot, cfg.path, cfg.q_init)
    off = make_planner("pmke", PMKESettings(dt=cfg.dt, interval_check=False)).plan(cfg.robot, cfg.path, cfg.q_init)
    n = len(on.t) - 1
    assert "rejected_updates" not in on.diagnostics
    assert np.array_equal(on.q, off.q)
    assert sum(played) == n  # the plays cover the run
    assert solved[:n] == [True] * n and solved[n:] == [False] * n  # the run solved nothing the plays had


def test_windows_whose_intervals_all_miss_leave_the_inertia_weighted_step(monkeypatch):
    """Played out, every steered interval misses and the unsteered one keeps the path (a stub): PMKE then steers
    nowhere, and its motion is WPINV's, to the bit (the improved method steers in the inertia metric)."""
    monkeypatch.setattr(planner, "played_error", lambda *a: (0.0, 0.0) if a[-1] is None else (1.0, 0.0))
    cfg = pmke.load_config(PAPER / "sim1.yaml")
    settings = PMKESettings(dt=cfg.dt, interval_check=True)
    motion = make_planner("pmke", settings).plan(cfg.robot, cfg.path, cfg.q_init)
    wpinv = pmke.plan(cfg, "wpinv").motion
    d = motion.diagnostics
    assert d["coasted_updates"] == d["rejected_updates"] == d["updates"] == 20
    assert np.array_equal(motion.q, wpinv.q)


def test_a_window_whose_interval_misses_gives_way_to_the_previous_prediction(monkeypatch):
    """Every new window misses, the previous prediction keeps the path (a stub): the first window's spline steers
    the whole run, as when every later window fails."""
    calls = []

    def played(*args):  # the first window's play keeps the path; later, the new one's misses, the previous keeps it
        calls.append(args[5])
        return (0.0 if len(calls) == 1 or len(calls) % 2 == 1 else 1.0), 0.0

    monkeypatch.setattr(planner, "played_error", played)
    cfg = pmke.load_config(PAPER / "sim1.yaml")
    settings = PMKESettings(dt=cfg.dt, interval_check=True)
    checked = make_planner("pmke", settings).plan(cfg.robot, cfg.path, cfg.q_init)
    d = checked.diagnostics
    assert d["rejected_updates"] == d["updates"] - 1 == 19 and "coasted_updates" not in d

    def failing(self, problem, z0):  # every window after the first fails: the paper's rule keeps the first spline
        if self.spline is None:
            return real(self, problem, z0)
        from scipy.optimize import OptimizeResult  # noqa: PLC0415

        return OptimizeResult(x=z0, success=False, message="stub")

    monkeypatch.undo()
    real = planner.Predictor._solve
    monkeypatch.setattr(planner.Predictor, "_solve", failing)
    kept = make_planner("pmke", PMKESettings(dt=cfg.dt)).plan(cfg.robot, cfg.path, cfg.q_init)
    assert np.array_equal(checked.q, kept.q)


@pytest.mark.slow
def test_the_panda_line_stays_on_the_path_with_the_check_and_not_without():
    raw = PANDA_PATH
    off = pmke.plan(pmke.config_from_dict({**raw, "planner": {"name": "pmke", "pmke": {
        "cost": "torque", "interval_check": False}}}))
    assert off.status == "tracking_failed" and off.max_tracking_error > 1e-3
    cfg = pmke.config_from_dict(raw)
    on = pmke.plan(cfg)
    assert on.ok, on.status_reason
    assert on.motion.diagnostics["rejected_updates"] >= 1
    assert on.costs["torque"] < min(pmke.plan(cfg, p).costs["torque"] for p in ("lsv", "wpinv"))
    with Controller(cfg, "pmke") as ctrl:  # the stream plays its intervals out as batch planning does
        t = np.arange(cfg.path.steps(cfg.dt) + 1) * cfg.dt
        for ti, xi in zip(t, cfg.path.sample(t)[0], strict=True):
            ctrl.push(ti, xi)
        for _ in range(ctrl.n_steps):
            ctrl.step()
        streamed = ctrl.motion()
    assert np.array_equal(streamed.q, on.motion.q)
    assert streamed.diagnostics["rejected_updates"] == on.motion.diagnostics["rejected_updates"]


@pytest.mark.parametrize("background", [False, "thread"])
def test_a_torque_stream_plays_its_intervals_out_as_batch_planning_does(background):
    """Under a cost of the torques (the check on by default) the stream's motion is the plan's, to the bit:
    without a worker the tick plays each interval and takes its steps from the play; with one, the worker plays."""
    cfg = pmke.load_config("configs/costs/sim1_torque.yaml")
    batch = pmke.plan(cfg, "pmke").motion
    t = np.arange(cfg.path.steps(cfg.dt) + 1) * cfg.dt
    with Controller(cfg, "pmke", background=background) as ctrl:
        for ti, xi in zip(t, cfg.path.sample(t)[0], strict=True):
            ctrl.push(ti, xi)
        while not ctrl.done:
            ctrl.step()
        streamed = ctrl.motion()
        memo = ctrl.loop.tracker.memo
    assert cfg.settings("pmke").interval_check
    assert np.array_equal(streamed.q, batch.q)
    assert (memo is None) == bool(background)  # the tick keeps a memo only where it plays itself


def test_a_free_bases_memo_tells_its_anchors_apart():
    """The same step inputs on the same arm anchored elsewhere are another step: the memo keeps both apart."""
    cfg = space_config("sim2_free", small=True)
    n = cfg.path.steps(cfg.dt)
    x_ref = cfg.path.sample(np.arange(n + 1) * cfg.dt)[0]
    tracker = make_planner("lsv", cfg.settings("lsv")).tracker(cfg.robot)
    loop = TrackingLoop(cfg.robot, np.asarray(cfg.q_init, float), cfg.dt, tracker, n)
    for k in range(n // 2):
        loop.step(x_ref[k + 1])
    start, later = TrackingLoop(cfg.robot, np.asarray(cfg.q_init, float), cfg.dt, tracker, n).tracker, loop.tracker
    q, x_next, dq_prev = loop.q[n // 2], x_ref[n // 2 + 1], loop.qd[n // 2 - 1] * cfg.dt
    fresh = [tr.step(q, x_next, None, dq_prev, n - n // 2).q for tr in (start, later)]
    assert not np.array_equal(*fresh)  # the anchor matters
    start.memo = later.memo = {}
    start.records = later.records = True
    kept = [tr.step(q, x_next, None, dq_prev, n - n // 2).q for tr in (start, later)]
    assert np.array_equal(kept[0], fresh[0]) and np.array_equal(kept[1], fresh[1])


def test_each_play_starts_from_an_empty_memo(monkeypatch):
    """The memo holds one window's plays at most: it is emptied before each window's first play."""
    cfg = pmke.load_config("configs/costs/sim1_torque.yaml")
    at_first_play, last_i = [], [None]
    real_play = planner.played_error

    def play(*a):
        if a[5] != last_i[0]:
            at_first_play.append(len(a[0].memo))
            last_i[0] = a[5]
        return real_play(*a)

    monkeypatch.setattr(planner, "played_error", play)
    pmke.plan(cfg, "pmke")
    assert len(at_first_play) == 20 and set(at_first_play) == {0}

