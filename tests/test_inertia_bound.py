"""The inertia diagonal's bound over all configurations, and the CRBA it lets the IK step skip."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
import yaml

import pmke
from pmke.model.inertia_bound import mass_diagonal_bound
from pmke.planners.tracker import Tracker

from helpers import ARMS, PAPER, SLIDE_AND_SPIN, SPACE, URDF, analytic_mass


def _sampled_diagonals(robot, n: int = 300, seed: int = 0) -> np.ndarray:
    """M_jj at n configurations drawn within the limits (angles within +-pi where unlimited)."""
    rng = np.random.default_rng(seed)
    lo, hi = np.maximum(robot.lower, -np.pi), np.minimum(robot.upper, np.pi)
    return np.array([np.diag(robot.mass_matrix(rng.uniform(lo, hi))) for _ in range(n)])


def test_the_planar_arms_bound_is_its_stretched_inertia_in_closed_form():
    """A planar arm whose centres lie on its links has every M_jj largest when stretched: the bound is that."""
    robot = pmke.load_robot(str(URDF), task="xy")
    bound = mass_diagonal_bound(robot.model)
    stretched = np.diag(analytic_mass(np.zeros(3)))
    assert bound == pytest.approx(stretched, rel=1e-8)
    rng = np.random.default_rng(1)
    for q in rng.uniform(-np.pi, np.pi, (200, 3)):
        assert np.all(np.diag(analytic_mass(q)) <= bound)


@pytest.mark.parametrize("config", [ARMS / "panda_line.yaml", ARMS / "ur5_line.yaml", ARMS / "kinova_line.yaml",
                                    SPACE / "panda_free.yaml", SPACE / "sim1_free.yaml"])
def test_no_sampled_configuration_has_a_diagonal_above_the_bound(config):
    """CRBA (on a free base: the joints' inertia with the base unforced) at 300 configurations."""
    robot = pmke.load_config(config).robot
    bound = mass_diagonal_bound(robot.model)
    diagonals = _sampled_diagonals(robot)
    assert np.all(diagonals <= bound)


def test_a_sliding_joints_bound_is_the_mass_it_carries(tmp_path):
    (tmp_path / "arm.urdf").write_text(SLIDE_AND_SPIN)
    robot = pmke.load_robot(str(tmp_path / "arm.urdf"), ee_frame="tool", task="xy")
    bound = mass_diagonal_bound(robot.model)
    assert bound[0] == pytest.approx(2.0 + 0.5 + 0.3, rel=1e-8)
    assert np.all(_sampled_diagonals(robot) <= bound)


def test_a_model_with_a_ball_joint_has_no_bound():
    model = pin.Model()
    model.addJoint(0, pin.JointModelSpherical(), pin.SE3.Identity(), "ball")
    assert mass_diagonal_bound(model) is None


def _panda_tracker(effort: float) -> Tracker:
    cfg = pmke.load_config(ARMS / "panda_line.yaml")
    cfg.robot.set_effort_limit(effort)
    return Tracker(cfg.robot, dt=cfg.dt)


def test_where_the_effort_stop_is_skipped_it_would_have_left_the_box_as_it_was():
    """Every step with at least ``_effort_stop_below`` steps left: the box with the effort's stop (its CRBA
    taken) is the box without it; with one step left it is not, so the comparison can fail."""
    tracker = _panda_tracker(2.0)
    below = tracker._effort_stop_below
    assert 1 < below < 1000
    rng = np.random.default_rng(2)
    robot, differs = tracker.robot, 0
    for _ in range(200):
        q = rng.uniform(robot.lower, robot.upper)
        dq_prev = rng.uniform(-1, 1, robot.nv) * tracker.max_step
        brake = tracker.dt**2 * tracker.effort / np.diag(robot.mass_matrix(q))
        stop = np.minimum(brake, tracker.max_change)
        for steps_left in (int(np.ceil(below)), int(np.ceil(below)) + int(rng.integers(0, 200))):
            with_stop = tracker.step_bounds(q, dq_prev, steps_left, stop)
            assert all(np.array_equal(a, b) for a, b in zip(with_stop, tracker.step_bounds(q, dq_prev, steps_left),
                                                             strict=True))
        last = tracker.step_bounds(q, dq_prev, 1, stop)[1], tracker.step_bounds(q, dq_prev, 1)[1]
        differs += not np.array_equal(*last)
    assert differs > 0


def test_the_paper_arms_ten_newton_metres_never_need_the_stops_crba():
    """10 N m brakes faster than the 5 rad/s^2 acceleration limit at the stretched (largest) inertia."""
    raw = yaml.safe_load((PAPER / "sim1.yaml").read_text())
    raw["robot"]["urdf"] = str(URDF)
    cfg = pmke.config_from_dict(raw)
    tracker = Tracker(cfg.robot, dt=cfg.dt)
    assert tracker._effort_stop_below == 0.0
    assert np.all(10.0 / np.diag(analytic_mass(np.zeros(3))) > cfg.robot.acceleration_limit)
