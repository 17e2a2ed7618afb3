"""Every registered cost: rates, gradients and Hessian blocks against finite differences and closed forms."""

from __future__ import annotations

import numpy as np
import pytest

import pmke
from pmke.costs import COSTS, stage, stage_derivatives, stage_derivatives_rows

from helpers import URDF, on_a_free_base

ROBOTS = [(str(URDF), "xy"), ("panda", "xyz"), ("ur5", "pose")]
RATES = [name for name, c in COSTS.items() if c.coupling == 2]  # rates of (q, v); torque costs: test_torque.py


def _robot(source, task, name=None):
    robot = pmke.load_robot(source, task=task)
    return on_a_free_base(robot) if name and not COSTS[name].available(robot) else robot


def _numeric_grad(f, x, eps=1e-6):
    return np.array([(f(x + eps * e) - f(x - eps * e)) / (2 * eps) for e in np.eye(len(x))])


@pytest.mark.parametrize("source,task", ROBOTS)
@pytest.mark.parametrize("name", RATES)
def test_rate_derivatives_match_finite_differences(source, task, name):
    robot, cost = _robot(source, task, name), COSTS[name]
    rng = np.random.default_rng(3)
    for _ in range(3):
        _check_rate(robot, cost, rng.uniform(-1.5, 1.5, robot.nv), rng.normal(size=robot.nv))


def _check_rate(robot, cost, q, v):
    n = robot.nv
    d = cost.derivatives(robot, q, v, hessian=True)
    assert d.value == pytest.approx(cost.rate(robot, q, v), rel=1e-12)
    np.testing.assert_allclose(d.q, _numeric_grad(lambda x: cost.rate(robot, x, v), q), rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(d.v, _numeric_grad(lambda x: cost.rate(robot, q, x), v), rtol=1e-6, atol=1e-9)
    vv = np.array([_numeric_grad(lambda x, i=i: cost.derivatives(robot, q, x).v[i], v) for i in range(n)])
    np.testing.assert_allclose(d.vv, vv, rtol=1e-5, atol=1e-8)
    qv = np.array([_numeric_grad(lambda x, i=i: cost.derivatives(robot, x, v).v[i], q) for i in range(n)]).T
    np.testing.assert_allclose(d.qv, qv, rtol=1e-5, atol=1e-8)
    qq = np.array([_numeric_grad(lambda x, i=i: cost.derivatives(robot, x, v).q[i], q) for i in range(n)])
    np.testing.assert_allclose(d.qq, qq, rtol=2e-4, atol=2e-6)


@pytest.mark.parametrize("a", [0.0, 0.5])
@pytest.mark.parametrize("name", RATES)
def test_stage_derivatives_match_finite_differences(name, a):
    robot, cost = _robot("panda", "xyz", name), COSTS[name]
    rng = np.random.default_rng(5)
    q0 = rng.uniform(-1, 1, 7)
    q1 = q0 + rng.normal(scale=0.1, size=7)
    h = 0.05
    d = stage_derivatives(cost, robot, q0, q1, h, a, hessian=True)
    assert d.value == pytest.approx(stage(cost, robot, q0, q1, h, a), rel=1e-12)
    np.testing.assert_allclose(d.g0, _numeric_grad(lambda x: stage(cost, robot, x, q1, h, a), q0), rtol=1e-5, atol=1e-8)
    np.testing.assert_allclose(d.g1, _numeric_grad(lambda x: stage(cost, robot, q0, x, h, a), q1), rtol=1e-5, atol=1e-8)

    def grads(x0, x1):
        s = stage_derivatives(cost, robot, x0, x1, h, a)
        return s.g0, s.g1

    h00 = np.array([_numeric_grad(lambda x, i=i: grads(x, q1)[0][i], q0) for i in range(7)])
    h11 = np.array([_numeric_grad(lambda x, i=i: grads(q0, x)[1][i], q1) for i in range(7)])
    h10 = np.array([_numeric_grad(lambda x, i=i: grads(x, q1)[1][i], q0) for i in range(7)])
    scale = np.max(np.abs(d.h11))
    for got, want in ((d.h00, h00), (d.h11, h11), (d.h10, h10)):
        np.testing.assert_allclose(got, want, rtol=1e-4, atol=1e-5 * scale)


@pytest.mark.parametrize("a", [0.0, 0.5])
@pytest.mark.parametrize("name", RATES)
def test_batched_stage_derivatives_match_the_stage_by_stage_ones(name, a):
    """The whole-path solver's one-pass derivatives: the same numbers as the checked single-stage function."""
    robot, cost = _robot("panda", "xyz", name), COSTS[name]
    rng = np.random.default_rng(7)
    Q = rng.uniform(-1, 1, 7) + np.cumsum(rng.normal(scale=0.1, size=(6, 7)), axis=0)
    dts = rng.uniform(0.01, 0.1, 5)
    rows = stage_derivatives_rows(cost, robot, Q, dts, a)
    for k, h in enumerate(dts):
        one = stage_derivatives(cost, robot, Q[k], Q[k + 1], h, a, hessian=True)
        for field in ("value", "g0", "g1", "h00", "h11", "h10"):
            want = getattr(one, field)
            np.testing.assert_allclose(getattr(rows, field)[k], want, rtol=1e-8, atol=1e-10 * np.max(np.abs(want)))


def test_kinetic_energy_is_half_qd_m_qd_and_joint_speed_half_qd_squared(paper_robot):
    q, v = np.array([0.2, -0.4, 1.1]), np.array([0.3, -0.2, 0.5])
    assert COSTS["kinetic_energy"].rate(paper_robot, q, v) == pytest.approx(0.5 * v @ paper_robot.mass_matrix(q) @ v)
    assert COSTS["joint_speed"].rate(paper_robot, q, v) == pytest.approx(0.5 * v @ v)
    assert COSTS["kinetic_energy"].unit == "J s" and COSTS["joint_speed"].unit == "rad^2/s"


def test_every_result_reports_every_cost_consistently(result):
    r = result("sim1", "lsv")
    assert set(r.metrics["costs"]) == set(COSTS) - {"base_rate"}  # a fixed base: every cost but the base's
    assert r.metrics["costs"]["kinetic_energy"] == r.kinetic_energy_integral
    qd = r.motion.qd[:-1]
    assert r.metrics["costs"]["joint_speed"] == pytest.approx(0.5 * np.sum(qd**2) * r.motion.dt, rel=1e-12)


def test_an_unknown_cost_is_named():
    with pytest.raises(pmke.PmkeError, match="did you mean 'joint_speed'"):
        pmke.get_cost("joint_sped")
