"""interval_check: each window's update interval is played out before its prediction steers the arm."""

from __future__ import annotations

import numpy as np
import pytest

import pmke
from pmke.evaluate.metrics import tracking_errors
from pmke.evaluate.validate import TRACKING_TOL
from pmke.online import Controller
from pmke.planners import make_planner
from pmke.planners.predictive import lookahead, planner
from pmke.planners.settings import PMKESettings
from pmke.planners.tracker import Tracker

from helpers import ARMS, PAPER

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
    assert played == np.max(tracking_errors(cfg.robot, motion)[i + 1:i + steps + 1])


@pytest.mark.parametrize("config", [PAPER / "sim1.yaml", ARMS / "panda_line.yaml"])
def test_where_every_interval_keeps_the_path_the_check_changes_nothing(config, monkeypatch):
    """The run's steps are the played ones (taken from the play, not computed again): the motion is the one
    planned without the check, to the bit, and no step of the run was solved twice."""
    cfg = pmke.load_config(config)
    solved = []
    real = Tracker._step
    monkeypatch.setattr(Tracker, "_step", lambda self, *a: solved.append(1) or real(self, *a))
    on = make_planner("pmke", PMKESettings(dt=cfg.dt, interval_check=True)).plan(cfg.robot, cfg.path, cfg.q_init)
    played = len(solved)
    off = make_planner("pmke", PMKESettings(dt=cfg.dt, interval_check=False)).plan(cfg.robot, cfg.path, cfg.q_init)
    assert "rejected_updates" not in on.diagnostics
    assert np.array_equal(on.q, off.q)
    assert played == len(solved) - played == len(on.t) - 1  # the plays' steps; the run took them all from there


def test_windows_whose_intervals_all_miss_leave_the_inertia_weighted_step(monkeypatch):
    """Played out, every steered interval misses and the unsteered one keeps the path (a stub): PMKE then steers
    nowhere, and its motion is WPINV's, to the bit (the improved method steers in the inertia metric)."""
    monkeypatch.setattr(planner, "played_error", lambda *a: 0.0 if a[-1] is None else 1.0)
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
        return 0.0 if len(calls) == 1 or len(calls) % 2 == 1 else 1.0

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
    np.testing.assert_allclose(streamed.q, on.motion.q, atol=1e-9, rtol=0)
    assert streamed.diagnostics["rejected_updates"] == on.motion.diagnostics["rejected_updates"]
