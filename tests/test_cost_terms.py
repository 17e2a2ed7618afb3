"""Costs bring their own terms: path terms against finite differences of the integral, the composed weighted
sum against the closed form M(q) + w I, and each sample's share adding up to the integral."""

from __future__ import annotations

import numpy as np
import pytest

import pmke
from pmke.costs import COSTS, UnknownCost, get_cost

from helpers import URDF, analytic_mass


@pytest.fixture(scope="module")
def arm():
    return pmke.load_robot(str(URDF), task="xy")


def _samples(robot, n=6, seed=4):
    """n samples of a wandering motion from sim 1's start (rad)."""
    steps = np.random.default_rng(seed).normal(scale=0.05, size=(n, robot.nv))
    return np.array([0.0, 0.327, -0.754]) + np.cumsum(steps, axis=0)


@pytest.mark.parametrize("name", list(COSTS))
@pytest.mark.parametrize("a", [0.0, 0.5])
def test_path_terms_are_the_integral_and_its_gradient(arm, name, a):
    cost, Q = COSTS[name], _samples(arm)
    if not cost.available(arm):
        pytest.skip(f"{name} needs a free base")
    dts = np.full(len(Q) - 1, 0.1)
    a = 0.0 if cost.of_torques else a  # a cost of the torques sits on the samples
    t = cost.path_terms(arm, Q, dts, a)
    assert t.value == pytest.approx(cost.path_integral(arm, Q, dts, a, smooth=True), rel=1e-12)
    eps = 1e-6
    fd = np.zeros_like(Q)
    for i in range(Q.shape[0]):
        for j in range(Q.shape[1]):
            E = np.zeros_like(Q)
            E[i, j] = eps
            fd[i, j] = (cost.path_integral(arm, Q + E, dts, a, smooth=True)
                        - cost.path_integral(arm, Q - E, dts, a, smooth=True)) / (2 * eps)
    np.testing.assert_allclose(t.g, fd, rtol=1e-5, atol=1e-9 * max(1.0, np.abs(fd).max()))
    one = cost.path_terms(arm, Q, dts, a, batched=False)
    for x, y in zip((t.g, t.Hd, t.B, t.B2), (one.g, one.Hd, one.B, one.B2), strict=True):
        np.testing.assert_allclose(x, y, rtol=1e-9, atol=1e-12)
    grad_only = cost.path_terms(arm, Q, dts, a, hessian=False)
    assert grad_only.Hd is None and np.allclose(grad_only.g, t.g, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("name", list(COSTS))
def test_each_samples_share_adds_up_to_the_integral(arm, name):
    cost, Q = COSTS[name], _samples(arm)
    if not cost.available(arm):
        pytest.skip(f"{name} needs a free base")
    dts = np.full(len(Q) - 1, 0.1)
    shares = cost.step_terms(arm, Q, dts)
    assert shares.shape == (len(Q),)
    assert np.sum(shares) == pytest.approx(cost.path_integral(arm, Q, dts), rel=1e-12)


def test_a_composed_sum_is_the_closed_form_and_equals_its_string(arm):
    composed = COSTS["kinetic_energy"] + 2.5 * COSTS["joint_speed"]
    written = get_cost("kinetic_energy + 2.5 * joint_speed")
    assert composed.name == written.name == "1 * kinetic_energy + 2.5 * joint_speed"
    q = np.array([0.3, -0.7, 1.1])
    closed = analytic_mass(q) + 2.5 * np.eye(3)  # 1/2 v'Mv + 2.5 * 1/2 |v|^2
    np.testing.assert_allclose(composed.metric(arm, q), closed, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(written.metric(arm, q), closed, rtol=1e-9, atol=1e-12)
    assert composed.as_metric() is composed
    nested = composed + 3 * COSTS["joint_speed"]
    assert [w for w, _ in nested.terms] == [1.0, 2.5, 3.0]


@pytest.mark.parametrize("bad", [lambda: COSTS["kinetic_energy"] + COSTS["torque"],
                                 lambda: -1.0 * COSTS["kinetic_energy"],
                                 lambda: float("nan") * COSTS["joint_speed"]])
def test_a_sum_of_a_torque_cost_or_a_bad_weight_is_refused(bad):
    with pytest.raises(UnknownCost):
        bad()
    assert COSTS["torque"].as_metric() is None and COSTS["electrical"].as_metric() is None


def test_a_cost_instance_holds_its_own_weights_and_motors(arm):
    """Torque(weights=...) and Electrical(motors=...) give the integrals the registered costs give on a model
    that carries the same parameters, and leave the model alone."""
    from pmke.costs import Electrical, Torque
    from pmke.model.motors import motors_from_section

    Q, dts = _samples(arm), np.full(5, 0.1)
    w = np.array([1.0, 4.0, 0.5])
    motors = motors_from_section({"torque_constant": 0.2, "gear_ratio": [50.0, 80.0, 100.0]},
                                 [j.name for j in arm.joints])
    own = (Torque(weights=w).path_integral(arm, Q, dts), Electrical(motors=motors).path_integral(arm, Q, dts))
    kept = arm.torque_weights, arm.motors
    try:
        arm.torque_weights, arm.motors = w, motors
        carried = (COSTS["torque"].path_integral(arm, Q, dts), COSTS["electrical"].path_integral(arm, Q, dts))
    finally:
        arm.torque_weights, arm.motors = kept
    assert own == pytest.approx(carried, rel=1e-12)
    assert own[0] != pytest.approx(COSTS["torque"].path_integral(arm, Q, dts), rel=1e-3)  # the weights matter
    with pytest.raises(pmke.ConfigError, match="2 values for the 3 joints"):
        Torque(weights=[1.0, 2.0]).path_integral(arm, Q, dts)
