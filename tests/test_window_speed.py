"""The speed term of a window solved again after it failed (``WindowProblem.speed_weight``, docs/pmke.md).

A cost of the torques can leave a direction of the window all but flat: on pybullet's KUKA iiwa the last link
(0.3 kg, its centre of mass on its axis) turns for free, the window's reduced Hessian has a condition
number near 1e9, and its solvers stall ("Iteration limit reached", "Positive directional derivative").
"""

from __future__ import annotations

import numpy as np
import pytest
from test_windowsolve import _slsqp

import pmke
from pmke.planners.predictive import planner as pmke_planner
from pmke.planners.predictive.window import SPEED_WEIGHT, WindowProblem
from pmke.planners.predictive.windowsolve import _Point, solve_window

from helpers import IIWA_URDF, ROOT


def _window(cost: str, torque_model: str = "spline", seed: int = 0) -> tuple[WindowProblem, np.ndarray]:
    robot = pmke.load_robot("panda", task="xyz")
    robot.set_gravity(np.array([0.0, 0.0, -9.81]))
    rng = np.random.default_rng(seed)
    q0 = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]) + rng.uniform(-0.2, 0.2, 7)
    steps = np.cumsum(rng.normal(scale=0.05, size=(4, 7)), axis=0)
    targets = np.array([robot.forward(q0 + s) for s in steps])
    problem = WindowProblem(robot, q0, targets, 1.0, cost, v0=rng.normal(scale=0.05, size=7),
                            a0=rng.normal(scale=0.05, size=7), torque_model=torque_model)
    return problem, np.concatenate([q0 + s for s in steps])


def _speed_value(problem: WindowProblem, Q: np.ndarray) -> float:
    """The term from its definition, mu/2 sum_k |q_k - q_{k-1}|^2 / dT_k, in the cost's unit (mu is per scale)."""
    return 0.5 * problem.speed_weight / problem.scale * sum(
        float(np.sum((b - a) ** 2)) / dt for a, b, dt in zip(Q[:-1], Q[1:], problem.spans, strict=True))


@pytest.mark.parametrize("cost,model", [("torque", "spline"), ("torque", "samples"), ("kinetic_energy", "spline")])
def test_the_speed_terms_value_gradient_and_hessian_match_their_definition(cost, model):
    """What the speed term adds to the structured solver's value, gradient and Hessian (dense for the spline's
    torques, blocks otherwise) against the definition and its finite differences."""
    problem, z = _window(cost, model)
    Q = problem.configurations(z)
    plain = _Point(problem, Q)
    problem.speed_weight = 0.3  # far above SPEED_WEIGHT, so the term stands out of the rest
    point = _Point(problem, Q)
    assert point.E - plain.E == pytest.approx(_speed_value(problem, Q), rel=1e-9)
    eps, n = 1e-6, problem.n
    g_fd = np.zeros_like(Q)
    for i in range(1, len(Q)):
        for j in range(n):
            d = np.zeros_like(Q)
            d[i, j] = eps
            g_fd[i, j] = (_speed_value(problem, Q + d) - _speed_value(problem, Q - d)) / (2 * eps)
    np.testing.assert_allclose((point.g - plain.g)[1:], g_fd[1:], rtol=1e-6, atol=1e-9 * np.abs(g_fd).max())

    def hessian(p):  # the unknowns' Hessian as the solver assembles it
        if p.Hfull is not None:
            return p.Hfull
        h, H = problem.h, np.zeros((problem.h * n, problem.h * n))
        for k in range(h):
            rows = slice(k * n, (k + 1) * n)
            H[rows, rows] = p.Hd[k + 1]
            if k:
                H[rows, (k - 1) * n:k * n] = p.Hl[k]
                H[(k - 1) * n:k * n, rows] = p.Hl[k].T
        return H

    w = problem.speed_weight / problem.scale / problem.spans
    expected = np.zeros((problem.h * n, problem.h * n))  # d2/dq2 of the definition: a chain of springs
    for k in range(problem.h):
        b = slice(k * n, (k + 1) * n)
        expected[b, b] += w[k] * np.eye(n)
        if k:
            a = slice((k - 1) * n, k * n)
            expected[a, a] += w[k] * np.eye(n)
            expected[a, b] -= w[k] * np.eye(n)
            expected[b, a] -= w[k] * np.eye(n)
    np.testing.assert_allclose(hessian(point) - hessian(plain), expected, atol=1e-9 * np.abs(expected).max())


@pytest.fixture(scope="module")
def torque_windows() -> list[tuple[WindowProblem, np.ndarray]]:
    """Three windows (problem, warm start) of sim 1's torque run, as the planner poses them (planned once)."""
    windows = []
    solve = pmke_planner.Predictor._solve

    def spy(self, problem, z0):
        windows.append((problem, z0.copy()))
        return solve(self, problem, z0)

    with pytest.MonkeyPatch.context() as m:
        m.setattr(pmke_planner.Predictor, "_solve", spy)
        assert pmke.plan(ROOT / "configs" / "costs" / "sim1_torque.yaml", "pmke").ok
    return windows[1:16:5]


def test_newton_and_slsqp_find_the_same_optimum_with_the_speed_term(torque_windows):
    """The structured solver's Hessian and the objective SLSQP reads agree once the term is in."""
    for problem, z0 in torque_windows[:1]:
        problem.speed_weight = SPEED_WEIGHT
        new = solve_window(problem, z0)
        assert new.success and np.max(np.abs(problem.constraints(new.x))) < 1e-10
        z_p = _slsqp(problem, new.x)  # SLSQP from Newton's answer: no lower point of the same objective nearby
        assert np.max(np.abs(problem.constraints(z_p))) < 1e-9
        assert problem.objective(z_p)[0] >= problem.objective(new.x)[0] * (1 - 1e-9)
        assert np.max(np.abs(z_p - new.x)) < 1e-4


def test_the_speed_term_biases_a_well_posed_window_by_a_few_percent_at_most(torque_windows):
    """It is a bias, and it is used only where the window fails without it: on sim 1's torque windows, which
    converge without it, it moves the answer by centiradians and raises the window's torque integral by 0.15
    to 2.2 % (measured 2026-12-25)."""
    for problem, z0 in torque_windows:
        problem.speed_weight = 0.0
        plain = solve_window(problem, z0)
        problem.speed_weight = SPEED_WEIGHT
        with_term = solve_window(problem, z0)
        assert plain.success and with_term.success
        assert np.max(np.abs(with_term.x - plain.x)) < 0.05
        assert problem.energy(plain.x) <= problem.energy(with_term.x) < 1.05 * problem.energy(plain.x)


# path 1 of `benchmarks/random_arms_torque.py iiwa 10 1`: its first window failed from both starts
IIWA_CIRCLE = {
    "robot": {"ee_frame": "lbr_iiwa_link_7", "task": "xyz", "gravity": [0.0, 0.0, -9.81],
              "q_init": [-0.03720168841547877, 0.30723335779773175, -0.07750961084229663, -1.4372358074590803,
                         -0.1901493276465204, 1.0002917381040421, -0.17567299361116806]},
    "path": {"type": "circle", "radius": 0.07706582839779447,
             "center_direction": [0.40843349128597645, 0.3177431609538091, -0.855699343731798],
             "normal": [0.5828784760635383, 0.6306437345003573, 0.5123877069927519], "duration": 10.0}}


@pytest.mark.slow
@pytest.mark.skipif(IIWA_URDF is None, reason="no KUKA iiwa: set PMKE_THIRD_PARTY_URDFS to pybullet_data")
def test_a_torque_run_on_the_iiwa_whose_windows_stalled_is_valid_and_below_lsv():
    """Before the speed term this motion was ``optimiser_failed`` (2 of 20 windows kept the previous prediction,
    the first at t0 = 0 with no previous one); its windows are now all predictions, the motion is valid,
    and it spends less than LSV's (an independent baseline)."""
    raw = {**IIWA_CIRCLE, "robot": {**IIWA_CIRCLE["robot"], "urdf": str(IIWA_URDF)}}
    pm = pmke.plan(pmke.config_from_dict({**raw, "planner": {"name": "pmke", "pmke": {"cost": "torque"}}}), "pmke")
    lsv = pmke.plan(pmke.config_from_dict({**raw, "planner": {"name": "lsv"}}), "lsv")
    d = pm.motion.diagnostics
    assert pm.ok, pm.status_reason
    assert d["failed_updates"] == 0 and d.get("regularized_updates", 0) >= 1
    assert pm.costs["torque"] < lsv.costs["torque"]
