"""Joint torques on a free-floating base against independent checks: Pinocchio's forward dynamics (ABA)
on the floating model with the base unforced, the base's twist differenced in time, and central
differences of the torques."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import pmke

from helpers import ROOT

SPACE = ROOT / "configs" / "space"


def _state(name: str, seed: int = 0):
    cfg = pmke.load_config(SPACE / f"{name}.yaml")
    rng = np.random.default_rng(seed)
    r = cfg.robot
    return r, cfg.q_init + 0.3 * rng.normal(size=r.nv), rng.normal(size=r.nv), rng.normal(size=r.nv)


@pytest.mark.parametrize("name", ["sim3_free", "panda_free"])
def test_free_base_torques_give_their_accelerations_with_the_base_unforced(name):
    robot, q, v, a = _state(name)
    tau = robot.torques(q, v, a)
    qf = robot.full(pin.neutral(robot.root), q)
    G = robot.base_velocity_map(q)
    acc = pin.aba(robot.fmodel, robot.fmodel.createData(), qf, np.concatenate([G @ v, v]),
                  np.concatenate([np.zeros(robot.nb), tau]))  # no force on the base
    np.testing.assert_allclose(acc[robot.nb:], a, atol=1e-10)
    # the base's acceleration is the time derivative of its twist G(q) qd along q + v t + a t^2 / 2
    h = 1e-5

    def twist(t: float) -> np.ndarray:
        return robot.base_velocity_map(q + v * t + a * t * t / 2) @ (v + a * t)

    np.testing.assert_allclose(acc[: robot.nb], (twist(h) - twist(-h)) / (2 * h), atol=1e-8)
    np.testing.assert_allclose(robot.base_acceleration(q, v, a), acc[: robot.nb], atol=1e-10)
    fixed = robot.arm.torques(q, v, a)  # the same motion on a fixed base needs other torques
    assert np.max(np.abs(tau - fixed)) > 1e-3 * np.max(np.abs(fixed))


@pytest.mark.parametrize("name", ["sim3_free", "panda_free"])
def test_free_base_torque_derivatives_are_central_differences(name):
    robot, q, v, a = _state(name, seed=1)
    tau, dq, dv, M = robot.torque_derivatives(q, v, a)
    np.testing.assert_allclose(tau, robot.torques(q, v, a), atol=1e-12)
    h = 1e-6
    for x, D in ((0, dq), (1, dv), (2, M)):
        fd = []
        for e in np.eye(robot.nv) * h:
            plus, minus = [q, v, a], [q, v, a]
            plus[x], minus[x] = plus[x] + e, minus[x] - e
            fd.append((robot.torques(*plus) - robot.torques(*minus)) / (2 * h))
        np.testing.assert_allclose(D, np.array(fd).T, atol=1e-8 * max(1.0, np.max(np.abs(D))))
    np.testing.assert_allclose(M, robot.mass_matrix(q), atol=1e-12)  # dtau/da is H*
