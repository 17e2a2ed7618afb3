"""Eq. (4)'s window problem: energy gradient and constraint Jacobian against finite differences."""

from __future__ import annotations

import numpy as np
import pytest

import pmke
from pmke.planners.predictive.window import WindowProblem
from pmke.planners.settings import PMKESettings

from helpers import ARMS, ROOT, SLIDE_AND_SPIN, URDF, on_a_free_base


def _problem(source: str, task: str, seed: int, cost: str = "kinetic_energy") -> tuple[WindowProblem, np.ndarray]:
    robot = pmke.load_robot(str(URDF) if source == "space3dof" else source, task=task)
    if not pmke.get_cost(cost).available(robot):
        robot = on_a_free_base(robot)
    rng = np.random.default_rng(seed)
    q0 = rng.uniform(-1.2, 1.2, robot.nv)
    h = 2
    z = np.concatenate([q0 + rng.normal(scale=0.3, size=robot.nv) for _ in range(h)])
    targets = np.array([robot.forward(q0 + rng.normal(scale=0.1, size=robot.nv)) for _ in range(h)])
    return WindowProblem(robot, q0, targets, prediction_step=1.0, cost=cost), z


CASES = [("space3dof", "xy"), ("panda", "xyz"), ("panda", "pose")]


@pytest.mark.parametrize("source,task", CASES)
@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("cost", [n for n, c in pmke.COSTS.items() if c.coupling == 2])  # what the window takes
def test_energy_gradient_matches_finite_differences(source, task, seed, cost):
    problem, z = _problem(source, task, seed, cost)
    _, grad = problem.objective(z)
    eps = 1e-6
    fd = np.array([(problem.objective(z + eps * e)[0] - problem.objective(z - eps * e)[0]) / (2 * eps)
                   for e in np.eye(len(z))])
    np.testing.assert_allclose(grad, fd, rtol=1e-5, atol=1e-9)


@pytest.mark.parametrize("source,task", CASES)
@pytest.mark.parametrize("seed", [0, 1])
def test_constraint_jacobian_matches_finite_differences(source, task, seed):
    problem, z = _problem(source, task, seed)
    jac = problem.constraints_jacobian(z).copy()
    eps = 1e-7
    fd = np.array([(problem.constraints(z + eps * e) - problem.constraints(z - eps * e)) / (2 * eps)
                   for e in np.eye(len(z))]).T
    np.testing.assert_allclose(jac, fd, atol=2e-6)


def test_window_energy_is_the_midpoint_rule_of_the_kinetic_energy():
    problem, z = _problem("space3dof", "xy", 5)
    Q = problem.configurations(z)
    robot = problem.robot
    def kinetic_energy(q, v):
        return 0.5 * v @ robot.mass_matrix(q) @ v

    expected = sum(kinetic_energy(0.5 * (Q[k] + Q[k - 1]), (Q[k] - Q[k - 1]) / problem.dT) * problem.dT
                   for k in (1, 2))
    assert problem.energy(z) == pytest.approx(expected, rel=1e-12)


def test_speed_constraints_bound_the_sample_to_sample_speed():
    problem, z = _problem("panda", "xyz", 4)
    G, b = problem.speed_constraints()
    Q = problem.configurations(z)
    d = np.diff(Q, axis=0)  # signed sample-to-sample differences
    vmax_dT = problem.robot.velocity_limit * problem.dT
    expected = np.concatenate([(vmax_dT - d).ravel(), (vmax_dT + d).ravel()])  # both >= 0 iff |d| / dT <= vmax
    np.testing.assert_allclose(np.sort(G @ z + b), np.sort(expected), atol=1e-12)
    lo, hi = problem.bounds()
    assert lo.shape == z.shape and np.all(lo < hi)


@pytest.mark.parametrize("seed", [0, 1])
def test_clearance_gradient_at_the_samples_and_mid_spans_matches_finite_differences(seed):
    """The window's clearance penalty, at its samples and at the spline's mid-spans (linear in the samples,
    v0 and a0), with a reach wide enough that many of the Panda's pairs count."""
    cfg = pmke.load_config(ARMS / "panda_line.yaml")  # self-collision on, as every Panda run
    robot, rng = cfg.robot, np.random.default_rng(seed)
    q0 = cfg.q_init + rng.uniform(-0.2, 0.2, 7)
    h = 3
    z = np.concatenate([q0 + rng.normal(scale=0.2, size=7) for _ in range(h)])
    targets = np.array([robot.forward(q0) for _ in range(h)])
    problem = WindowProblem(robot, q0, targets, 0.5, v0=rng.normal(scale=0.1, size=7),
                            a0=rng.normal(scale=0.1, size=7))
    problem.clearance.reach = 0.2
    Q = problem.configurations(z)
    g = np.zeros_like(Q)
    assert problem.clearance_terms(Q, g, np.zeros((h + 1, 7, 7))) > problem.clearance.value(Q) > 0
    _, grad = problem.objective(z)
    eps = 1e-6
    fd = np.array([(problem.objective(z + eps * e)[0] - problem.objective(z - eps * e)[0]) / (2 * eps)
                   for e in np.eye(len(z))])
    np.testing.assert_allclose(grad, fd, rtol=1e-5, atol=1e-7)


@pytest.mark.parametrize("where", ["inside", "on", "past"])
def test_a_warm_start_on_a_position_limit_goes_to_the_bounded_solve_alone(monkeypatch, where):
    """A window whose warm start holds a Panda joint on its limit is solved with the limits as bounds, the solve the
    answer without them would end in: one solve, from the same start. Elsewhere, and where the start is well past a
    limit (a spline's overshoot, no sign of a held joint: random Panda path 86 failed its windows so), the
    structured SQP goes first."""
    import pmke.planners.predictive.planner as pp

    problem, z = _problem("panda", "xyz", 4)
    lo, hi = problem.bounds()
    z = np.clip(z, lo + 0.05, hi - 0.05)
    at_limit = where == "on"
    if where != "inside":  # the fourth joint of the first sample, on its upper limit or 0.3 rad past it
        z[3] = hi[3] + (0.3 if where == "past" else 0.0)
    calls = []
    solve_window, minimize = pp.solve_window, pp.minimize
    monkeypatch.setattr(pp, "solve_window", lambda *a, **k: calls.append("newton") or solve_window(*a, **k))
    monkeypatch.setattr(pp, "minimize", lambda *a, **k: calls.append("bounded" if k.get("bounds") else "slsqp")
                        or minimize(*a, **k))
    cfg = pmke.load_config(ARMS / "panda_line.yaml")
    predictor = pp.Predictor(cfg.settings("pmke"), problem.robot, cfg.path)
    res = predictor._solve(problem, z)
    if not at_limit:
        assert calls[0] == "newton"
        return
    assert calls == ["bounded"] and np.all(res.x >= lo) and np.all(res.x <= hi)
    speed = problem.speed_constraints()
    eq = {"type": "eq", "fun": problem.constraints, "jac": problem.constraints_jacobian}
    rows = {"type": "ineq", "fun": lambda x: speed[0] @ x + speed[1], "jac": lambda x: speed[0]}
    alone = minimize(problem.objective, np.clip(z, lo, hi), jac=True, method="SLSQP", bounds=pp.Bounds(lo, hi),
                     constraints=[eq, rows], options={"maxiter": predictor.cfg.max_iterations, "ftol": 1e-10})
    assert np.array_equal(res.x, alone.x)  # the solve the old path ended in, from the same start


def test_the_limit_margin_insets_every_sample_by_its_share_of_the_joint_range():
    robot = pmke.load_robot("panda", task="xyz")
    q0 = robot.lower + 0.5 * (robot.upper - robot.lower)
    targets = np.tile(robot.forward(q0), (3, 1))
    lo, hi = WindowProblem(robot, q0, targets, 1.0, cost="torque", limit_margin=0.05).bounds()
    span = robot.upper - robot.lower  # the closed form: lower + 5 % of the range, upper - 5 %
    np.testing.assert_allclose(lo, np.tile(robot.lower + 0.05 * span, 3), rtol=0, atol=1e-15)
    np.testing.assert_allclose(hi, np.tile(robot.upper - 0.05 * span, 3), rtol=0, atol=1e-15)
    plain = WindowProblem(robot, q0, targets, 1.0, cost="torque").bounds()
    np.testing.assert_array_equal(plain[0], np.tile(robot.lower, 3))  # the default of the problem: none


@pytest.mark.parametrize("cost,margin,brake", [("torque", 0.05, 0.25), ("electrical", 0.05, 0.25),
                                               ("kinetic_energy", 0.0, 0.0), ("joint_speed", 0.0, 0.0)])
def test_the_limit_margin_and_the_steering_brake_default_by_cost(cost, margin, brake):
    assert PMKESettings(cost=cost).limit_margin == margin and PMKESettings(cost=cost).steering_brake == brake
    assert PMKESettings(cost=cost, limit_margin=0.1).limit_margin == 0.1
    assert PMKESettings(cost=cost, steering_brake=0.0).steering_brake == 0.0  # given: it wins, 0 is off
    tracker = pmke.make_planner("pmke", PMKESettings(cost=cost)).tracker(pmke.load_robot(str(URDF), task="xy"))
    assert (tracker.steering_change is None) == (brake == 0.0)  # the IK step brakes the steering or not


def test_every_torque_window_keeps_its_samples_inside_the_limit_margin(monkeypatch):
    """On the Panda's torque line the windows would hold joints on their limits, where gravity loads the arm
    least (docs/pmke.md); with the default margin every predicted sample stays 5 % of the range inside."""
    import pmke.planners.predictive.planner as predictive

    knots = []
    fit = predictive.fit_prediction_spline
    monkeypatch.setattr(predictive, "fit_prediction_spline",
                        lambda times, k, v0, a0: knots.append(k[1:]) or fit(times, k, v0, a0))
    config = pmke.load_config(ROOT / "configs" / "costs" / "panda_line_torque.yaml")
    result = pmke.plan(config, "pmke")
    robot, K = config.robot, np.vstack(knots)
    inset = 0.05 * (robot.upper - robot.lower)
    assert result.ok and len(knots) == result.motion.diagnostics["updates"]
    assert np.all(K >= robot.lower + inset - 1e-9) and np.all(K <= robot.upper - inset + 1e-9)
    assert np.any(np.minimum(K - robot.lower, robot.upper - K) < inset + 1e-6)  # the margin binds somewhere


def test_the_limit_margin_leaves_a_continuous_joint_free_and_insets_a_sliding_one_in_metres(tmp_path):
    urdf = tmp_path / "slide_and_spin.urdf"
    urdf.write_text(SLIDE_AND_SPIN)
    robot = pmke.load_robot(str(urdf), task="xy")
    q0 = np.zeros(robot.nv)
    lo, hi = WindowProblem(robot, q0, robot.forward(q0)[None], 1.0, cost="torque", limit_margin=0.1).bounds()
    span = robot.upper - robot.lower
    finite = np.isfinite(span)
    assert not finite.all()  # the continuous joint: no limit, none made
    np.testing.assert_array_equal(lo[~finite], robot.lower[~finite])
    np.testing.assert_allclose(lo[finite], robot.lower[finite] + 0.1 * span[finite], rtol=0, atol=1e-15)
    np.testing.assert_allclose(hi[finite], robot.upper[finite] - 0.1 * span[finite], rtol=0, atol=1e-15)
