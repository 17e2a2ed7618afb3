"""Torque costs: Pinocchio's torques against an analytic planar 3R arm, the integral's derivatives against
finite differences."""

from __future__ import annotations

import numpy as np
import pytest

import pmke
from pmke.costs import COSTS, sample_integral, sample_terms
from pmke.costs.dynamic import sample_motion

from helpers import COM, LENGTH, MASS, URDF, absolute_angles, analytic_mass

G = 9.81


def _com_jacobian(q, i):
    a = absolute_angles(q)
    Jc = np.zeros((2, 3))
    for j in range(i + 1):
        lengths = np.concatenate([LENGTH[j:i], [COM[i]]])
        Jc[0, j] = -np.sum(lengths * np.sin(a[j:i + 1]))
        Jc[1, j] = np.sum(lengths * np.cos(a[j:i + 1]))
    return Jc


def analytic_torques(q, v, a):
    """tau = M(q) a + c(q, v) + g(q) for the planar arm with gravity -9.81 along y (in its plane).

    c from the Christoffel symbols of the analytic M (its derivatives by central differences),
    g = d/dq of the links' potential energy sum_i m_i G y_ci(q).
    """
    e = 1e-6
    dM = np.array([(analytic_mass(q + e * d) - analytic_mass(q - e * d)) / (2 * e) for d in np.eye(3)])  # k, i, j
    c = np.array([sum(0.5 * (dM[j, k, i] + dM[i, k, j] - dM[k, i, j]) * v[i] * v[j]
                      for i in range(3) for j in range(3)) for k in range(3)])
    g = sum(MASS[i] * G * _com_jacobian(q, i)[1] for i in range(3))
    return analytic_mass(q) @ a + c + g


@pytest.fixture
def upright_arm():
    """The paper's arm with gravity in its plane, so that gravity loads its joints."""
    robot = pmke.load_robot(str(URDF), ee_frame="ee", task="xy")
    robot.set_gravity([0.0, -G, 0.0])
    return robot


def test_rnea_torques_match_the_analytic_arm(upright_arm):
    rng = np.random.default_rng(11)
    for _ in range(20):
        q, v, a = rng.uniform(-np.pi, np.pi, 3), rng.normal(size=3), rng.normal(size=3)
        np.testing.assert_allclose(upright_arm.torques(q, v, a), analytic_torques(q, v, a), rtol=1e-7, atol=1e-9)


def test_the_torque_integral_is_the_sum_over_samples_from_rest_to_rest(upright_arm):
    rng = np.random.default_rng(12)
    dt, Q = 0.05, np.cumsum(rng.normal(scale=0.02, size=(21, 3)), axis=0)
    qd = np.vstack([np.diff(Q, axis=0) / dt, np.zeros((1, 3))])
    qdd = np.diff(np.vstack([np.zeros((1, 3)), qd]), axis=0) / dt  # rest before t_0; qd_N = 0: rest after
    want = dt * sum(np.sum(analytic_torques(q, v, a) ** 2) for q, v, a in zip(Q, qd, qdd, strict=True))
    got = sample_integral(COSTS["torque"], upright_arm, Q, np.full(20, dt))
    assert got == pytest.approx(want, rel=1e-7)


def _random_motion(robot, n_steps=8, seed=3):
    rng = np.random.default_rng(seed)
    Q = rng.uniform(-1, 1, robot.nv) + np.cumsum(rng.normal(scale=0.05, size=(n_steps + 1, robot.nv)), axis=0)
    return Q, rng.uniform(0.05, 0.1, n_steps)


@pytest.mark.parametrize("name", [n for n, c in COSTS.items() if c.coupling == 3])
def test_sample_terms_gradient_matches_finite_differences(name):
    robot = pmke.load_robot("panda", task="xyz")  # with gravity
    cost, (Q, dts) = COSTS[name], _random_motion(pmke.load_robot("panda", task="xyz"))
    value, g, *_ = sample_terms(cost, robot, Q, dts)
    assert value == pytest.approx(sample_integral(cost, robot, Q, dts, exact=False), rel=1e-12)
    e, fd = 1e-6, np.zeros_like(Q)
    for i in range(len(Q)):
        for j in range(Q.shape[1]):
            d = np.zeros_like(Q)
            d[i, j] = e
            fd[i, j] = (sample_integral(cost, robot, Q + d, dts, False) - sample_integral(cost, robot, Q - d, dts,
                                                                                           False)) / (2 * e)
    np.testing.assert_allclose(g, fd, rtol=1e-5, atol=1e-7 * np.max(np.abs(fd)))


def test_torque_gauss_newton_blocks_are_twice_jt_w_j():
    """The banded blocks against 2 sum_i hb_i J_i^T J_i, J_i the finite-difference Jacobian of tau_i in all samples."""
    robot = pmke.load_robot("panda", task="xyz")
    Q, dts = _random_motion(robot, n_steps=5)
    _, _, Hd, B, B2 = sample_terms(COSTS["torque"], robot, Q, dts)
    N1, n = Q.shape

    def taus(Qx):
        V, A, _ = sample_motion(robot, Qx, dts)
        return np.concatenate([robot.torques(q, v, a) for q, v, a in zip(Qx, V, A, strict=True)])

    e, J = 1e-6, np.zeros((N1 * n, N1 * n))
    for k in range(N1 * n):
        d = np.zeros(N1 * n)
        d[k] = e
        J[:, k] = (taus(Q + d.reshape(N1, n)) - taus(Q - d.reshape(N1, n))) / (2 * e)
    hb = sample_motion(robot, Q, dts)[2]
    H = 2 * J.T @ np.diag(np.repeat(hb, n)) @ J
    blocks = lambda r, c: H[r * n:(r + 1) * n, c * n:(c + 1) * n]  # noqa: E731
    scale = np.max(np.abs(H))
    for i in range(N1):
        np.testing.assert_allclose(Hd[i], blocks(i, i), atol=1e-6 * scale)
    for i in range(N1 - 1):
        np.testing.assert_allclose(B[i], blocks(i + 1, i), atol=1e-6 * scale)
    for i in range(N1 - 2):
        np.testing.assert_allclose(B2[i], blocks(i + 2, i), atol=1e-6 * scale)
    assert np.allclose(H[:n * 1, 3 * n:], 0)  # nothing couples samples three apart


def _motors(robot, **kw):
    from pmke.model.motors import motors_from_section

    return motors_from_section(kw, [j.name for j in robot.joints])


def test_electrical_energy_is_copper_losses_plus_unrecovered_mechanical_work(upright_arm):
    upright_arm.motors = _motors(upright_arm, torque_constant=0.05, resistance=[1.0, 2.0, 3.0], gear_ratio=50,
                                 viscous=0.01, coulomb=0.02, regeneration=False)
    rng = np.random.default_rng(13)
    dt, Q = 0.05, np.cumsum(rng.normal(scale=0.03, size=(21, 3)), axis=0)
    qd = np.vstack([np.diff(Q, axis=0) / dt, np.zeros((1, 3))])
    qdd = np.diff(np.vstack([np.zeros((1, 3)), qd]), axis=0) / dt
    r = np.array([1.0, 2.0, 3.0]) / (0.05 * 50) ** 2
    want = 0.0
    for q, v, a in zip(Q, qd, qdd, strict=True):
        u = analytic_torques(q, v, a) + 0.01 * v + 0.02 * np.sign(v)
        want += dt * np.sum(r * u**2 + np.maximum(u * v, 0))
    assert sample_integral(COSTS["electrical"], upright_arm, Q, np.full(20, dt)) == pytest.approx(want, rel=1e-7)
    # the smoothed figure the optimisers see is close to it, and regeneration recovers the braking work
    smooth = sample_integral(COSTS["electrical"], upright_arm, Q, np.full(20, dt), exact=False)
    assert smooth == pytest.approx(want, rel=1e-2)
    upright_arm.motors = _motors(upright_arm, torque_constant=0.05, resistance=[1.0, 2.0, 3.0], gear_ratio=50,
                                 viscous=0.01, coulomb=0.02)
    assert sample_integral(COSTS["electrical"], upright_arm, Q, np.full(20, dt)) < want


def test_electrical_gradient_without_regeneration_and_with_friction():
    robot = pmke.load_robot("panda", task="xyz")
    robot.motors = _motors(robot, viscous=0.5, coulomb=0.3, regeneration=False)
    Q, dts = _random_motion(robot, n_steps=6, seed=5)
    cost = COSTS["electrical"]
    _, g, *_ = sample_terms(cost, robot, Q, dts)
    e = 1e-7
    for i, j in [(0, 0), (2, 3), (4, 6), (6, 1)]:
        d = np.zeros_like(Q)
        d[i, j] = e
        up, down = (sample_integral(cost, robot, Q + s * d, dts, False) for s in (1, -1))
        fd = (up - down) / (2 * e)
        assert g[i, j] == pytest.approx(fd, rel=1e-4, abs=1e-6)


MOTOR_CASES = {
    "missing_joint": ({"resistance": {"joint1": 1.0, "joint2": 1.0}}, "motors.resistance", "joint3 is missing"),
    "negative_resistance": ({"resistance": [1.0, -2.0, 1.0]}, "motors.resistance", "joint2 has -2", "> 0"),
    "wrong_length": ({"gear_ratio": [100, 100]}, "motors.gear_ratio", "2 values for 3 joints"),
    "unknown_key": ({"resistence": 1.0}, "motors.resistence", "did you mean 'resistance'"),
    "negative_friction": ({"coulomb": -0.1}, "motors.coulomb", ">= 0"),
    "regeneration_type": ({"regeneration": "no"}, "motors.regeneration", "true or false"),
}


@pytest.mark.parametrize("case", list(MOTOR_CASES))
def test_a_malformed_motors_section_is_one_line(case, tmp_path, cli, one_line_error):
    import yaml
    from conftest import PAPER

    section, *needles = MOTOR_CASES[case]
    raw = yaml.safe_load((PAPER / "sim1.yaml").read_text())
    raw["robot"]["urdf"] = str(URDF)
    raw["motors"] = section
    (tmp_path / "run.yaml").write_text(yaml.safe_dump(raw))
    one_line_error(cli("run", str(tmp_path / "run.yaml"), "--out", str(tmp_path / "out")), *needles)
    assert not (tmp_path / "out").exists()
