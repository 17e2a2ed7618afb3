"""PMKE's window cost of the torques on the prediction spline: against an independent quadrature
of Pinocchio's RNEA along scipy's evaluation of that spline, and against finite differences."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import pmke
from pmke.costs import get_cost
from pmke.planners.predictive.spline import fit_prediction_spline
from pmke.planners.predictive.splinecost import spline_terms
from pmke.planners.predictive.window import WindowProblem

from helpers import URDF


def _window(source: str, seed: int, gravity: bool):
    robot = pmke.load_robot(str(URDF) if source == "space3dof" else source, task="xy" if source == "space3dof"
                            else "xyz")
    if not gravity:
        robot.set_gravity(np.zeros(3))
    rng = np.random.default_rng(seed)
    h = int(rng.integers(2, 6))
    q0 = rng.uniform(-1.0, 1.0, robot.nv)
    Q = q0 + np.cumsum(rng.normal(scale=0.2, size=(h + 1, robot.nv)), axis=0)
    Q[0] = q0
    spans = np.append(np.ones(h - 1), rng.uniform(0.3, 1.0))
    return robot, Q, spans, rng.normal(scale=0.2, size=robot.nv), rng.normal(scale=0.2, size=robot.nv)


@pytest.mark.parametrize("source,gravity", [("space3dof", False), ("panda", True)])
@pytest.mark.parametrize("seed", [0, 1])
def test_window_torque_integral_is_rnea_along_the_spline(source, gravity, seed):
    robot, Q, spans, v0, a0 = _window(source, seed, gravity)
    times = np.concatenate([[0.0], np.cumsum(spans)])
    spline = fit_prediction_spline(times, Q, v0, a0)
    model = pin.Model(robot.model)  # Pinocchio's own RNEA on a copy, with the robot's gravity
    model.gravity = pin.Motion(robot.gravity, np.zeros(3))
    data = model.createData()
    t = np.linspace(0.0, times[-1], 20001)
    q, v, a = spline(t), spline.derivative(1)(t), spline.derivative(2)(t)
    rate = np.array([np.sum(pin.rnea(model, data, *x) ** 2) for x in zip(q, v, a, strict=True)])
    value, _, _ = spline_terms(get_cost("torque"), robot, Q, spans, v0, a0)
    # the quartic pieces' torques are smooth but not polynomial: four Gauss points a span, to 1e-3
    assert value == pytest.approx(np.trapezoid(rate, t), rel=1e-3)


@pytest.mark.parametrize("source,gravity", [("space3dof", False), ("panda", True)])
@pytest.mark.parametrize("cost", ["torque", "electrical"])
def test_window_torque_gradient_matches_finite_differences(source, gravity, cost):
    robot, Q, spans, v0, a0 = _window(source, 3, gravity)
    c = get_cost(cost)
    _, g, H = spline_terms(c, robot, Q, spans, v0, a0)
    eps = 1e-6
    fd = np.zeros_like(Q)
    for j, i in np.ndindex(*Q.shape):
        d = np.zeros_like(Q)
        d[j, i] = eps
        fd[j, i] = (spline_terms(c, robot, Q + d, spans, v0, a0, False)[0]
                    - spline_terms(c, robot, Q - d, spans, v0, a0, False)[0]) / (2 * eps)
    np.testing.assert_allclose(g, fd, rtol=1e-5, atol=1e-7 * np.max(np.abs(g)))
    assert H.shape == (Q.size, Q.size) and np.allclose(H, H.T)


def test_gauss_newton_hessian_is_exact_where_the_torques_are_linear():
    """A gravity-free arm barely moving about one posture: tau ~ M(q0) qdd, linear in the knots,
    so the Gauss-Newton Hessian is the finite difference of the exact gradient."""
    robot, Q, spans, v0, a0 = _window("space3dof", 4, False)
    Q = Q[0] + 1e-4 * (Q - Q[0])
    v0, a0 = 1e-4 * v0, 1e-4 * a0
    c = get_cost("torque")
    _, g, H = spline_terms(c, robot, Q, spans, v0, a0)
    eps = 1e-7
    fd = np.array([(spline_terms(c, robot, Q + eps * e.reshape(Q.shape), spans, v0, a0, False)[1]
                    - spline_terms(c, robot, Q - eps * e.reshape(Q.shape), spans, v0, a0, False)[1]).ravel()
                   / (2 * eps) for e in np.eye(Q.size)])
    np.testing.assert_allclose(H, fd, rtol=1e-3, atol=1e-3 * np.max(np.abs(H)))


def test_window_objective_on_the_spline_matches_finite_differences():
    robot, Q, spans, v0, a0 = _window("panda", 5, True)
    targets = np.array([robot.forward(q) for q in Q[1:]])
    problem = WindowProblem(robot, Q[0], targets, spans, "torque", v0, a0)
    z = Q[1:].ravel()
    _, grad = problem.objective(z)
    eps = 1e-6
    fd = np.array([(problem.objective(z + eps * e)[0] - problem.objective(z - eps * e)[0]) / (2 * eps)
                   for e in np.eye(len(z))])
    np.testing.assert_allclose(grad, fd, rtol=1e-5, atol=1e-9 * np.max(np.abs(grad)))
    samples = WindowProblem(robot, Q[0], targets, spans, "torque", v0, a0, torque_model="samples")
    assert samples.energy(z) != pytest.approx(problem.energy(z), rel=1e-2)  # two different models
