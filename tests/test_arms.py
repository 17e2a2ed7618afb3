"""Every shipped arm config: plans, tracks, respects the URDF limits; PMKE refuses tasks without redundancy."""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest

import pmke
from pmke.planners import PLANNERS

from helpers import ARMS, PAPER

CONFIGS = sorted(ARMS.glob("*.yaml")) + sorted(PAPER.glob("*.yaml"))


@cache
def planned(path, planner):
    return pmke.plan(pmke.load_config(path), planner)


@pytest.mark.parametrize("path", CONFIGS, ids=lambda p: p.stem)
@pytest.mark.parametrize("planner", ["lsv", "pmke"])
def test_shipped_configs_respect_limits_and_track(path, planner):
    cfg = pmke.load_config(path)
    if PLANNERS[planner].supports(cfg.robot):
        pytest.skip("no redundancy for this task")
    r = planned(path, planner)
    assert r.metrics["max_limit_violation"] == 0.0
    # an independent check of the limits on the motion itself
    assert np.all(r.motion.q >= cfg.robot.lower - 1e-12) and np.all(r.motion.q <= cfg.robot.upper + 1e-12)
    assert np.all(np.abs(r.motion.qd) <= cfg.robot.velocity_limit * (1 + 1e-9))
    if not r.motion.singular:
        assert r.max_tracking_error < 1e-5
    assert r.motion.diagnostics.get("failed_updates", 0) == 0
    assert np.all(np.isfinite(r.motion.q))


def test_arm_configs_cover_panda_ur5_kinova_in_xyz_and_pose():
    seen = {(pmke.load_config(p).robot.name, pmke.load_config(p).robot.task) for p in ARMS.glob("*.yaml")}
    assert {("panda", "xyz"), ("panda", "pose"), ("ur5", "xyz"), ("ur5", "pose"), ("kinova", "xyz")} <= seen


def test_ur5_pose_has_no_redundancy_and_pmke_is_refused():
    cfg = pmke.load_config(ARMS / "ur5_pose_line.yaml")
    assert "no redundancy" in PLANNERS["pmke"].supports(cfg.robot)
    from pmke.studies.compare import format_table, run_compare

    table = run_compare([ARMS / "ur5_pose_line.yaml"], ["lsv", "pmke"], progress=None)
    assert "skipped" in table["rows"][0]["planners"]["pmke"]
    assert "n/a" in format_table(table)


def test_orientation_is_held_on_pose_tasks():
    import pinocchio as pin

    r = planned(ARMS / "panda_pose_line.yaml", "pmke")
    r0 = pin.exp3(r.motion.x[0, 3:])
    # rotation vectors near pi flip sign, so compare the rotations themselves
    angles = [np.linalg.norm(pin.log3(r0.T @ pin.exp3(w))) for w in r.motion.x[:, 3:]]
    assert max(angles) < 1e-8


def test_a_clamped_joint_stays_at_its_limit():
    """A tight upper limit on joint 1 of the paper's arm: LSV must stop it there and still track."""
    cfg = pmke.load_config(PAPER / "sim1.yaml")
    cfg.robot.joints[0] = cfg.robot.joints[0].__class__("joint1", "RZ", -6.28, 0.01, 10.0)
    r = pmke.plan(cfg, "lsv")
    assert r.motion.q[:, 0].max() <= 0.01 + 1e-12
    assert r.metrics["max_limit_violation"] == 0.0
    assert r.max_tracking_error < 1e-5  # two free joints still hold the planar task


def test_pmke_windows_respect_a_tight_limit():
    """Joint 1 of the paper's arm capped at 0.3 rad on sim 3, where PMKE would take it to 0.53 rad."""
    cfg = pmke.load_config(PAPER / "sim3.yaml")
    free = pmke.plan(cfg, "pmke")
    assert free.motion.q[:, 0].max() > 0.45
    cfg.robot.joints[0] = cfg.robot.joints[0].__class__("joint1", "RZ", -6.28, 0.3, 10.0)
    r = pmke.plan(cfg, "pmke")
    assert r.motion.q[:, 0].max() <= 0.3 + 1e-12
    assert r.metrics["max_limit_violation"] == 0.0
    assert r.motion.diagnostics["failed_updates"] == 0
    assert r.max_tracking_error < 1e-5 and not r.motion.singular
