"""The structured window solver against SLSQP: the same optimum of eq. (4)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize

import pmke
from pmke.planners.predictive import planner as pmke_planner
from pmke.planners.predictive.window import WindowProblem
from pmke.planners.predictive.windowsolve import solve_window

from helpers import URDF


def _slsqp(problem: WindowProblem, z0: np.ndarray) -> np.ndarray:
    eq = {"type": "eq", "fun": problem.constraints, "jac": problem.constraints_jacobian}
    res = minimize(problem.objective, z0, jac=True, method="SLSQP", constraints=[eq],
                   options={"maxiter": 500, "ftol": 1e-16})
    return res.x


def _same_optimum(problem: WindowProblem, z0: np.ndarray) -> None:
    """Newton's answer is feasible, no worse than SLSQP's from the same start, and SLSQP started
    at Newton's answer cannot lower it by more than 1e-9 (relative): the same local optimum."""
    new = solve_window(problem, z0)
    assert new.success, new.message
    assert np.max(np.abs(problem.constraints(new.x))) < 1e-10
    e_new = problem.energy(new.x)
    z_s = _slsqp(problem, z0)
    if np.max(np.abs(problem.constraints(z_s))) < 1e-9:
        assert e_new <= problem.energy(z_s) * (1 + 1e-9)
    z_p = _slsqp(problem, new.x)
    assert np.max(np.abs(problem.constraints(z_p))) < 1e-9
    assert problem.energy(z_p) >= e_new * (1 - 1e-9)


@pytest.mark.parametrize("source,task", [("space3dof", "xy"), ("panda", "xyz"), ("kinova", "xyz")])
@pytest.mark.parametrize("seed", range(4))
def test_newton_matches_slsqp_on_random_windows(source, task, seed):
    robot = pmke.load_robot(str(URDF) if source == "space3dof" else source, task=task)
    rng = np.random.default_rng(seed)
    q0 = np.clip(rng.uniform(-1.0, 1.0, robot.nv), robot.lower + 0.1, robot.upper - 0.1)
    h = int(rng.integers(2, 7))
    steps = np.cumsum(rng.normal(scale=0.05, size=(h, robot.nv)), axis=0)
    targets = np.array([robot.forward(q0 + s) for s in steps])
    problem = WindowProblem(robot, q0, targets, prediction_step=float(rng.uniform(0.3, 1.0)))
    z0 = np.concatenate([q0 + s + rng.normal(scale=0.01, size=robot.nv) for s in steps])
    _same_optimum(problem, z0)


@pytest.mark.parametrize("sim", ["sim1", "sim2", "sim3", "sim4"])
def test_newton_matches_slsqp_on_every_window_of_the_paper_sims(sim, config, monkeypatch):
    windows = []
    solve = pmke_planner.Predictor._solve

    def spy(self, problem, z0):
        windows.append((problem, z0))
        return solve(self, problem, z0)

    monkeypatch.setattr(pmke_planner.Predictor, "_solve", spy)
    cfg = config(sim)
    pmke.make_planner("pmke_paper", cfg.settings("pmke_paper")).plan(cfg.robot, cfg.path, cfg.q_init)
    assert len(windows) == 17
    for problem, z0 in windows:
        _same_optimum(problem, z0)
