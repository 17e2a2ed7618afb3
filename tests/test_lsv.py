"""LSV against the paper's reported joint speeds and singular time (SCENARIOS.md)."""

from __future__ import annotations

import numpy as np
import pytest

# (sim, joint index, paper's peak speed in rad/s)
PAPER_PEAKS = [
    ("sim1", 0, 0.063), ("sim1", 2, 0.197),
    ("sim2", 0, 0.196), ("sim2", 2, 0.529),
    ("sim4", 0, 0.512),
]


@pytest.mark.parametrize("sim,joint,paper", PAPER_PEAKS)
def test_lsv_peak_joint_speeds_match_the_paper(sim, joint, paper, result):
    peak = result(sim, "lsv").peak_joint_speed[joint]
    assert peak == pytest.approx(paper, rel=0.10)


@pytest.mark.parametrize("sim", ["sim1", "sim2", "sim4"])
def test_lsv_tracks_and_is_regular(sim, result):
    r = result(sim, "lsv")
    assert r.max_tracking_error < 1e-5
    assert not r.motion.singular


def test_lsv_sim3_hits_the_singularity_near_6_5_s(result):
    r = result("sim3", "lsv")
    assert r.motion.singular
    assert 6.3 <= r.motion.singular_time <= 6.7
    # before it, joint 1 peaks at the paper's 0.186 rad/s
    before = r.motion.t < 6.3
    assert np.max(np.abs(r.motion.qd[before, 0])) == pytest.approx(0.186, rel=0.10)
    assert r.to_json()["singular_time"] == r.motion.singular_time


def test_lsv_sim4_spectral_radius_is_smallest_near_5_71_s(result):
    assert result("sim4", "lsv").metrics["spectral_radius_min_time"] == pytest.approx(5.71, abs=0.1)


@pytest.mark.parametrize("arm", ["panda_line", "ur5_circle"])
def test_lsv_on_real_arms_tracks(arm, result):
    r = result(arm, "lsv")
    assert r.max_tracking_error < 1e-5
    assert np.all(np.isfinite(r.motion.q))


def test_energy_integral_equals_the_sum_of_its_definition(result, config):
    """Recompute sum 1/2 qd^T M qd dt from the motion with an independent loop."""

    r, robot = result("sim1", "lsv"), config("sim1").robot
    m = r.motion
    e = sum(0.5 * m.qd[i] @ robot.mass_matrix(m.q[i]) @ m.qd[i] * m.dt for i in range(len(m.t) - 1))
    assert r.kinetic_energy_integral == pytest.approx(e, rel=1e-12)
    assert r.series["energy_integral"][-1] == pytest.approx(e, rel=1e-12)
    np.testing.assert_allclose(np.diff(m.q, axis=0) / m.dt, m.qd[:-1], atol=1e-12)


def test_the_steering_brakes_toward_a_limit_at_its_share_of_the_deceleration(paper_robot):
    """``steering_brake`` f: the secondary step toward a limit d away is at most c (sqrt(2.25 + 2 d / c) - 1.5)
    with c = f a_max dt^2, and a joint that takes it and then slows by c a step stops short of the limit."""
    from pmke.planners.tracker import Tracker

    dt, f = 0.01, 0.25
    tracker = Tracker(paper_robot, dt=dt, steering_brake=f)
    d = 0.02
    q = paper_robot.upper - d
    q[1:] = 0.0
    c = f * paper_robot.acceleration_limit[0] * dt**2
    lo, hi = tracker.steering_bounds(q)
    assert hi[0] == pytest.approx(c * (np.sqrt(2.25 + 2 * d / c) - 1.5), rel=1e-12)
    step, travelled = hi[0], 0.0
    while step > 0:
        travelled, step = travelled + step, step - c
    assert travelled <= d
    full = Tracker(paper_robot, dt=dt).step_bounds(q)[1][0]
    assert hi[0] < 0.6 * full  # a quarter of the deceleration: about half the speed
