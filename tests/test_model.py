"""Pinocchio's model of space3dof.urdf against an analytic planar 3R model (paper Table 3)."""

from __future__ import annotations

import numpy as np
import pytest

import pmke

from helpers import analytic_fk, analytic_jacobian, analytic_mass


@pytest.fixture
def configurations():
    return np.random.default_rng(7).uniform(-np.pi, np.pi, size=(25, 3))


def test_forward_kinematics_matches_analytic(paper_robot, configurations):
    for q in configurations:
        np.testing.assert_allclose(paper_robot.forward(q), analytic_fk(q), atol=1e-12)


def test_task_jacobian_matches_analytic(paper_robot, configurations):
    for q in configurations:
        np.testing.assert_allclose(paper_robot.jacobian(q), analytic_jacobian(q), atol=1e-12)


def test_mass_matrix_matches_analytic(paper_robot, configurations):
    for q in configurations:
        M = paper_robot.mass_matrix(q)
        np.testing.assert_allclose(M, M.T, atol=0)
        np.testing.assert_allclose(M, analytic_mass(q), rtol=1e-10, atol=1e-12)


def test_q_init_end_effector_is_the_papers_start(paper_robot):
    np.testing.assert_allclose(paper_robot.forward(np.array([0, 0.327, -0.754])), [0.467828, -0.000413], atol=1e-6)


def test_task_jacobian_matches_finite_differences_on_panda():
    robot = pmke.load_robot("panda", task="xyz")
    q = np.array([0.1, -0.6, 0.2, -2.2, 0.1, 1.6, 0.7])
    eps = 1e-7
    fd = np.array([(robot.forward(q + eps * e) - robot.forward(q - eps * e)) / (2 * eps) for e in np.eye(7)]).T
    np.testing.assert_allclose(robot.jacobian(q), fd, atol=1e-7)


def test_panda_fingers_are_locked_by_default():
    assert pmke.load_robot("panda").nv == 7


def test_evaluations_are_values_not_views_of_shared_data(paper_robot):
    """Keeping an answer and asking again must not change the answer kept."""
    q1, q2 = np.array([0.1, 0.2, 0.3]), np.array([-1.0, 0.5, 2.0])
    placement, J = paper_robot.kinematics(q1)
    M = paper_robot.mass_matrix(q1)
    joints = paper_robot.joint_positions(q1)
    paper_robot.kinematics(q2), paper_robot.mass_matrix(q2), paper_robot.joint_positions(q2)
    np.testing.assert_allclose(placement.translation[:2], analytic_fk(q1), atol=1e-12)
    np.testing.assert_allclose(J, analytic_jacobian(q1), atol=1e-12)
    np.testing.assert_allclose(M, analytic_mass(q1), rtol=1e-10)
    np.testing.assert_allclose(joints[-1, :2], analytic_fk(q1), atol=1e-12)


def test_robot_implements_the_model_interface_and_its_arithmetic_round_trips(paper_robot):
    assert isinstance(paper_robot, pmke.ArmModel)
    rng = np.random.default_rng(2)
    Q0, V = rng.uniform(-3, 3, (5, 3)), rng.normal(size=(5, 3))
    np.testing.assert_allclose(paper_robot.difference(Q0, paper_robot.integrate(Q0, V)), V, atol=1e-14)
