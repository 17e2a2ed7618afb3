"""A window whose optimiser fails from the previous prediction has a second go from the path itself."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import OptimizeResult

import pmke
from pmke.planners.predictive.planner import Predictor

# a random Panda circle (benchmarks/random_panda_torque.py's seed 4, its 11th path): from the previous
# prediction, 4 of its 20 torque windows ended in SLSQP's "positive directional derivative"
PANDA_CIRCLE = {
    "robot": {"name": "panda", "task": "xyz", "gravity": [0.0, 0.0, -9.81],
              "q_init": [-0.33208443441147617, -0.4335386504863652, -0.20683081058133856, -1.985676302483554,
                         -0.21434031264564013, 1.5990078918693293, 1.0505765335960842]},
    "path": {"type": "circle", "duration": 10.0, "radius": 0.04931551087940476,
             "center_direction": [-0.5726618504866308, 0.6369887683402748, 0.5160462324303584],
             "normal": [0.5016696757489999, -0.22556247701036888, 0.8351341840679495]},
    "planner": {"name": "pmke", "pmke": {"cost": "torque"}},
}


def test_a_window_failed_from_the_previous_prediction_is_solved_from_the_path(monkeypatch):
    """Every window after the first fails from its warm start (a stub): each is solved again from the samples
    projected onto the path, which the run keeps, and none is counted failed."""
    cfg = pmke.load_config("configs/paper/sim1.yaml")
    real, warm, second = Predictor._solve, {}, []

    def solve(self, problem, z0):  # fails from a later window's warm start (with its clearance term or without)
        if self.spline is not None and warm.setdefault(id(problem), (problem, z0))[1] is z0:  # kept: ids stay
            return OptimizeResult(x=z0, success=False, message="stub: failed from the warm start")
        if self.spline is not None:
            second.append((problem, z0))
        return real(self, problem, z0)

    monkeypatch.setattr(Predictor, "_solve", solve)
    r = pmke.plan(cfg, "pmke")
    d = r.motion.diagnostics
    assert r.ok, r.status_reason
    assert d["failed_updates"] == 0
    assert d["restarted_updates"] == d["updates"] - 1 == len(second) == 19
    for problem, z0 in second:  # on the path at every sample, to the projection's tolerance
        assert np.max(np.abs(problem.constraints(z0))) < 1e-9


def test_without_a_second_go_the_window_counts_failed(monkeypatch):
    """Where the second go fails too, the window keeps the previous prediction and the status says so."""
    cfg = pmke.load_config("configs/paper/sim1.yaml")
    real = Predictor._solve

    def solve(self, problem, z0):  # the first window as it is, every later one failing from either start
        if self.spline is None:
            return real(self, problem, z0)
        return OptimizeResult(x=z0, success=False, message="stub: no go")

    monkeypatch.setattr(Predictor, "_solve", solve)
    r = pmke.plan(cfg, "pmke")
    assert r.status == "optimiser_failed"
    assert r.motion.diagnostics["failed_updates"] == 19
    assert "restarted_updates" not in r.motion.diagnostics


@pytest.mark.slow
def test_the_panda_circle_under_the_torque_cost_has_no_failed_window():
    cfg = pmke.config_from_dict(PANDA_CIRCLE)
    r = pmke.plan(cfg)
    d = r.motion.diagnostics
    assert r.ok, r.status_reason
    assert d["failed_updates"] == 0 and d["restarted_updates"] >= 1
    assert r.costs["torque"] < min(pmke.plan(cfg, p).costs["torque"] for p in ("lsv", "wpinv"))
