"""WPINV, the cost-weighted pseudoinverse: against a Lagrange solve on the analytic planar arm,
against finite differences of the kinetic energy, and as a planner beside LSV."""

from __future__ import annotations

import numpy as np
import pytest

import pmke
from pmke.exceptions import SettingsError
from pmke.planners import Tracker, WPinvSettings

from helpers import analytic_jacobian, analytic_mass


def _lagrange_step(M: np.ndarray, J: np.ndarray, xd: np.ndarray) -> np.ndarray:
    """argmin 1/2 qd'M qd under J qd = xd from the KKT system [[M, J'], [J, 0]]."""
    n, m = M.shape[0], J.shape[0]
    kkt = np.block([[M, J.T], [J, np.zeros((m, m))]])
    return np.linalg.solve(kkt, np.concatenate([np.zeros(n), xd]))[:n]


@pytest.mark.parametrize("seed", range(5))
def test_weighted_step_is_the_lagrange_minimiser_on_the_analytic_arm(paper_robot, seed):
    rng = np.random.default_rng(seed)
    q = rng.uniform(-1.5, 1.5, 3)
    q[1:] += 0.5  # keep away from the straight-arm singularity
    xd = rng.normal(size=2) * 0.01
    M, J = analytic_mass(q), analytic_jacobian(q)
    tracker = Tracker(paper_robot, singular_threshold=1e-6)
    big = np.full(3, np.inf)
    dq, _, damped = tracker.solve(J, xd, None, -big, big, W=M)
    assert not damped
    np.testing.assert_allclose(dq, _lagrange_step(M, J, xd), rtol=1e-10, atol=1e-15)
    # the closed form of the issue, W^-1 J' (J W^-1 J')^-1 xd
    Mi = np.linalg.inv(M)
    np.testing.assert_allclose(dq, Mi @ J.T @ np.linalg.solve(J @ Mi @ J.T, xd), rtol=1e-10, atol=1e-15)


Q_TEST, XD_TEST = np.array([0.3, 0.8, -1.1]), np.array([-0.01, 0.004])


def _inertia_step(robot, lo=None, hi=None):
    """(M, J, dq): the inertia-weighted step at Q_TEST toward XD_TEST inside [lo, hi] (default: no box)."""
    M, J = robot.mass_matrix(Q_TEST), robot.jacobian(Q_TEST)
    big = np.full(3, np.inf)
    lo, hi = (-big, big) if lo is None else (lo, hi)
    return M, J, Tracker(robot, singular_threshold=1e-6).solve(J, XD_TEST, None, lo, hi, W=M)[0]


def test_weighted_step_minimises_the_kinetic_energy_along_the_null_space(paper_robot):
    q, xd = Q_TEST, XD_TEST
    M, J, dq = _inertia_step(paper_robot)
    z = np.linalg.svd(J)[2][-1]  # the null-space direction
    energy = lambda v: 0.5 * v @ paper_robot.mass_matrix(q) @ v  # noqa: E731
    eps = 1e-4
    slope = (energy(dq + eps * z) - energy(dq - eps * z)) / (2 * eps)
    assert abs(slope) < 1e-12  # stationary along the null space: finite differences
    assert energy(dq + eps * z) > energy(dq) and energy(dq - eps * z) > energy(dq)
    np.testing.assert_allclose(J @ dq, xd, atol=1e-15)


def test_clamped_weighted_step_is_the_constrained_minimiser(paper_robot):
    """With joint 1 held at a bound, the others minimise the whole quadratic (a KKT solve checks it)."""
    xd = XD_TEST
    _, _, dq_free = _inertia_step(paper_robot)
    hi = np.full(3, np.inf)
    hi[0] = 0.5 * abs(dq_free[0])
    M, J, dq = _inertia_step(paper_robot, -hi, hi)
    assert abs(dq[0]) == pytest.approx(hi[0])
    # oracle: KKT with the extra equality dq_0 = its bound
    E = np.zeros((1, 3))
    E[0, 0] = 1.0
    A = np.vstack([J, E])
    kkt = np.block([[M, A.T], [A, np.zeros((3, 3))]])
    oracle = np.linalg.solve(kkt, np.concatenate([np.zeros(3), xd, [dq[0]]]))[:3]
    np.testing.assert_allclose(dq, oracle, rtol=1e-9, atol=1e-15)


def test_wpinv_with_the_joint_speed_cost_is_lsv(config):
    cfg = config("sim1")
    lsv = pmke.make_planner("lsv", cfg.settings("lsv")).plan(cfg.robot, cfg.path, cfg.q_init)
    w = pmke.make_planner("wpinv", WPinvSettings(dt=cfg.settings("lsv").dt, cost="joint_speed"))
    np.testing.assert_allclose(w.plan(cfg.robot, cfg.path, cfg.q_init).q, lsv.q, atol=1e-10)


@pytest.mark.parametrize("sim", ["sim1", "sim2", "sim4"])
def test_wpinv_tracks_and_spends_less_than_lsv(sim, result):
    w, lsv = result(sim, "wpinv"), result(sim, "lsv")
    assert w.ok, w.status_reason
    assert w.kinetic_energy_integral < lsv.kinetic_energy_integral


def test_wpinv_issue_figure_on_sim2(result):
    """The issue measured the inertia-weighted step at 2.8186e-3 J s on sim 2."""
    assert result("sim2", "wpinv").kinetic_energy_integral == pytest.approx(2.8186e-3, rel=2e-4)


def test_wpinv_refuses_a_cost_without_a_metric(monkeypatch):
    from pmke import costs

    class Odd(costs.Cost):
        name, unit, rate_unit = "odd", "x", "x"

        def rate(self, model, q, v):
            return float(np.sum(v**4))

        def derivatives(self, model, q, v, hessian=False, qq=True):
            raise NotImplementedError

    monkeypatch.setitem(costs.COSTS, "odd", Odd())
    with pytest.raises(SettingsError, match="no instantaneous weighting"):
        WPinvSettings(cost="odd")


def test_the_task_comes_first_when_the_limits_leave_no_room_for_the_steering(paper_robot):
    """A strong null-space step against a tight box: clamped as it is, it breaks J dq = e; the step
    taken meets the task inside the box, the steering cut down until it fits (oracle: the residual)."""
    q = np.array([0.3, 0.8, 0.6])
    J = analytic_jacobian(q)
    e = J @ np.array([0.004, -0.002, 0.003])
    task = np.linalg.pinv(J) @ e
    hi = 1.02 * np.abs(task) + 1e-6  # room for the task step and little else
    lo = -hi
    null = np.linalg.svd(J)[2][-1]
    dq0 = 50 * hi.max() * null
    tracker = Tracker(paper_robot, singular_threshold=1e-6)
    steered = tracker._clamped(J, e, dq0, lo, hi)
    assert np.max(np.abs(J @ steered - e)) > 1e-3 * np.max(np.abs(e))  # the old step left the path
    dq, _, _ = tracker.solve(J, e, dq0, lo, hi)
    np.testing.assert_allclose(J @ dq, e, rtol=0, atol=1e-6 * np.max(np.abs(e)))
    assert np.all(dq <= hi + 1e-15) and np.all(dq >= lo - 1e-15)
