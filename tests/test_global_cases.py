"""The global planner where the answer is known: real arms, sliding joints by hand, a brute force, another cost."""

from __future__ import annotations

import numpy as np
import pytest

import pmke

from helpers import URDF


def _energies(name, result):
    return {p: result(name, p).kinetic_energy_integral for p in ("lsv", "pmke", "global")}


@pytest.mark.parametrize("arm", [pytest.param(a, marks=pytest.mark.slow) for a in ("panda_line", "ur5_circle")])
def test_real_arms_global_is_below_pmke(arm, result):
    e = _energies(arm, result)
    assert e["global"] <= e["pmke"] <= e["lsv"]
    r = result(arm, "global")
    assert r.max_tracking_error <= 1e-6 and r.metrics["max_limit_violation"] == 0.0


# ---- known answers ------------------------------------------------------------
PRISMATIC = """<?xml version="1.0"?>
<robot name="slides">
  <link name="base"/>
  <joint name="j1" type="prismatic"><parent link="base"/><child link="l1"/><axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" effort="10" velocity="10"/></joint>
  <link name="l1"><inertial><mass value="{m1}"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/>
    </inertial></link>
  <joint name="j2" type="prismatic"><parent link="l1"/><child link="l2"/><axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" effort="10" velocity="10"/></joint>
  <link name="l2"><inertial><mass value="{m2}"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/>
    </inertial></link>
  <joint name="j3" type="prismatic"><parent link="l2"/><child link="l3"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="10" velocity="10"/></joint>
  <link name="l3"><inertial><mass value="{m3}"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/>
    </inertial></link>
</robot>
"""


def test_sliding_joints_optimum_by_hand(tmp_path):
    """Two x slides in series and a y slide: joint 1 (carrying every mass) should not move.

    KE = 1/2 [m1 v1^2 + (m2 + m3)(v1 + v2)^2 + m3 v3^2] with v1 + v2 = xd and v3 = yd fixed by the
    task, so the optimum is v1 = 0 and E = sum_i [(m2 + m3) dx_i^2 + m3 dy_i^2] / (2 dt).
    """
    m1, m2, m3 = 2.0, 0.5, 0.25
    (tmp_path / "slides.urdf").write_text(PRISMATIC.format(m1=m1, m2=m2, m3=m3))
    cfg = pmke.config_from_dict({
        "robot": {"urdf": str(tmp_path / "slides.urdf"), "ee_frame": "l3", "task": "xy", "q_init": [0.1, -0.2, 0.0]},
        "path": {"type": "circle", "radius": 0.2, "center_offset": [-0.2, 0.0], "duration": 2.0},
        "planner": {"name": "global", "dt": 0.01}})
    cfg.robot.set_acceleration_limit(100.0)  # the circle's 8 m/s^2 must not bind: the oracle is unconstrained
    r = pmke.plan(cfg, "global")
    dx = np.diff(r.motion.x_ref, axis=0)
    exact = np.sum((m2 + m3) * dx[:, 0] ** 2 + m3 * dx[:, 1] ** 2) / (2 * 0.01)
    assert r.kinetic_energy_integral == pytest.approx(exact, rel=1e-8)
    assert np.max(np.abs(r.motion.q[:, 0] - 0.1)) < 1e-6
    assert pmke.plan(cfg, "lsv").kinetic_energy_integral > 1.2 * exact


L1, L2, L3 = 0.176, 0.176, 0.1375  # paper Table 3


def _planar_ik(x, phis):
    """Every IK solution of the planar 3R at end-effector position x, for each orientation phi, in [-pi, pi)."""
    w = x[None, :] - L3 * np.stack([np.cos(phis), np.sin(phis)], axis=1)
    c2 = (np.sum(w**2, axis=1) - L1**2 - L2**2) / (2 * L1 * L2)
    ok = np.abs(c2) <= 1
    out = []
    for s in (1.0, -1.0):
        q2 = s * np.arccos(np.clip(c2[ok], -1, 1))
        q1 = np.arctan2(w[ok, 1], w[ok, 0]) - np.arctan2(L2 * np.sin(q2), L1 + L2 * np.cos(q2))
        out.append(np.stack([q1, q2, phis[ok] - q1 - q2], axis=1))
    return (np.vstack(out) + np.pi) % (2 * np.pi) - np.pi


def _brute_force(cfg, n_phi=960):
    """Exact DP over the problem's own IK samples: 2 n_phi IK solutions per sample, cost as in pmke.evaluate.metrics."""
    robot, dt = cfg.robot, cfg.dt
    t = np.arange(int(round(cfg.path.duration / dt)) + 1) * dt
    x_ref = cfg.path.sample(t)[0]
    phis = np.linspace(-np.pi, np.pi, n_phi, endpoint=False)
    prev, value = cfg.q_init[None, :], np.zeros(1)
    for x in x_ref[1:]:
        nodes = _planar_ik(x, phis)
        M = np.array([robot.mass_matrix(q) for q in prev]).reshape(len(prev), 9)
        BB = np.einsum("bi,bj->bij", nodes, nodes).reshape(len(nodes), 9)
        AM = np.einsum("ai,aij->aj", prev, M.reshape(-1, 3, 3))
        cost = M @ BB.T - 2 * AM @ nodes.T + np.sum(AM * prev, axis=1)[:, None]  # (b-a)' M_a (b-a)
        value = np.min(value[:, None] + cost / (2 * dt), axis=0)
        prev = nodes
    return float(value.min())


def test_global_finds_the_brute_force_optimum_where_local_search_does_not(tmp_path, config):
    """The paper's arm with +-pi limits on sim 4's line, 20 IK steps: an exhaustive search over the
    self-motion of every sample (0.375 deg in the end-effector angle, both elbows) is the reference."""
    (tmp_path / "arm.urdf").write_text(URDF.read_text().replace("6.28319", "3.14159"))
    base = config("sim4").data
    cfg = pmke.config_from_dict({
        "robot": dict(base["robot"], urdf=str(tmp_path / "arm.urdf")), "path": base["path"],
        "planner": {"name": "global", "dt": 0.5}})
    brute = _brute_force(cfg)
    r = pmke.plan(cfg, "global")
    assert r.max_tracking_error <= 1e-6 and r.metrics["max_limit_violation"] == 0.0
    # the brute force is feasible, so an upper bound; its grid costs it well under 0.5 %
    assert brute * 0.995 <= r.kinetic_energy_integral <= brute * (1 + 1e-6)
    # and the case needs a global search: a local solve from LSV or PMKE stays in a worse basin
    polished = r.motion.diagnostics["start_energies"]
    assert min(polished["lsv"], polished["pmke"]) > 1.005 * brute


def test_global_minimises_the_cost_chosen_joint_speed_below_lsv(config, result):
    """LSV minimises the joint-speed norm only pointwise; over the whole path GLOBAL must do at least as well."""
    cfg = config("sim1")
    js = pmke.config_from_dict({"robot": cfg.data["robot"], "path": cfg.data["path"],
                                "planner": {"name": "global", "global": {"cost": "joint_speed"}}})
    r, lsv = pmke.plan(js, "global"), result("sim1", "lsv")
    assert r.config["planner"]["global"]["cost"] == "joint_speed"
    assert r.metrics["costs"]["joint_speed"] <= lsv.metrics["costs"]["joint_speed"] * (1 + 1e-9)
    assert r.max_tracking_error <= 1e-6 and r.metrics["max_limit_violation"] == 0.0
    # and it is a different optimum from the kinetic-energy one: each is best at its own cost
    ke = result("sim1", "global")
    assert r.metrics["costs"]["joint_speed"] < ke.metrics["costs"]["joint_speed"]
    assert ke.kinetic_energy_integral < r.kinetic_energy_integral
