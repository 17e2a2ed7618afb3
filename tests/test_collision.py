"""Collision geometry: distances against closed forms and coal, gradients against finite differences,
the check between samples, the load checks, and the paper's runs unchanged by self-collision."""

from __future__ import annotations

import copy

import coal
import numpy as np
import pinocchio as pin
import pytest
import yaml

import pmke
from pmke.model.clearance import clearance
from pmke.model.near import near_gradients
from pmke.planners.motion import Motion
from pmke.planners.penalty import ClearancePenalty

from helpers import PAPER, ROOT, URDF, sim1_raw


def test_a_sphere_beside_link_1_is_at_its_closed_form_distance():
    """Link 1's bar (0.176 x 0.025 x 0.01 m about x = 0.088) at q = 0, a sphere 0.1 m beside its middle."""
    cfg = pmke.config_from_dict(sim1_raw(scene=[{"name": "ball", "shape": "sphere", "radius": 0.02,
                                              "xyz": [0.088, 0.1, 0.0]}]))
    cm = cfg.robot.collision
    d = cm.distances(cfg.robot.geometry_configuration(np.zeros(3)))
    k = cm.names.index(("link1", "ball"))
    assert d[k] == pytest.approx(0.1 - 0.0125 - 0.02, abs=1e-9)
    k3 = cm.names.index(("link3", "ball"))  # link 3 in its plane 0.14 m up, folded back over link 1 at q3 = pi
    q = np.array([0.0, 0.0, np.pi])
    d = cm.distances(cfg.robot.geometry_configuration(q))
    centre = 0.352 - 0.06875  # the bar's centre along x
    gap_x = max(abs(centre - 0.088) - 0.06875, 0.0)
    expected = np.hypot(np.hypot(gap_x, 0.1 - 0.009), 0.14 - 0.005) - 0.02
    assert d[k3] == pytest.approx(expected, abs=1e-9)


def test_distances_agree_with_coal_called_directly():
    cfg = pmke.load_config(pmke.__path__[0] + "/../configs/arms/panda_line.yaml")
    cm = cfg.robot.collision
    q = cfg.q_init + np.array([0.3, 0.4, -0.2, 0.5, 0.7, -0.3, 0.2])
    qpin = cfg.robot.geometry_configuration(q)
    d = cm.distances(qpin)
    data = cm.pmodel.createData()
    pin.forwardKinematics(cm.pmodel, data, qpin)
    objs = cm.geom.geometryObjects
    for k, (a, b) in enumerate(cm.pairs):
        pose = []
        for g in (objs[int(a)], objs[int(b)]):
            M = data.oMi[g.parentJoint] * g.placement
            pose.append(coal.Transform3s(M.rotation, M.translation))
        req, res = coal.DistanceRequest(), coal.DistanceResult()
        req.gjk_tolerance = 1e-9
        expected = coal.distance(objs[int(a)].geometry, pose[0], objs[int(b)].geometry, pose[1], req, res)
        assert d[k] == pytest.approx(expected, abs=1e-7)


def test_a_distance_does_not_depend_on_the_queries_before_it():
    """coal warm-starts GJK from a request's last answer unless told not to; with the warm start, about half of
    random Panda configurations read other last bits after other queries, and a window replayed elsewhere
    (the online worker) departs from the tick's own."""
    cfg = pmke.load_config(pmke.__path__[0] + "/../configs/arms/panda_line.yaml")
    cm = cfg.robot.collision
    rng = np.random.default_rng(3)
    for _ in range(40):
        q = cfg.robot.geometry_configuration(cfg.q_init + rng.uniform(-1.0, 1.0, 7))
        first = cm.distances(q)
        for _ in range(2):
            cm.distances(cfg.robot.geometry_configuration(cfg.q_init + rng.uniform(-1.0, 1.0, 7)))
        np.testing.assert_array_equal(cm.distances(q), first)


@pytest.mark.parametrize("name", ["panda_line", "sim4_free"])
def test_distance_gradients_equal_central_differences(name):
    folder = "space" if name.endswith("free") else "arms"
    cfg = pmke.load_config(f"{pmke.__path__[0]}/../configs/{folder}/{name}.yaml")
    robot, cm = cfg.robot, cfg.robot.collision
    rng = np.random.default_rng(3)
    q = cfg.q_init + rng.uniform(-0.3, 0.3, robot.nv)
    if robot.free_base is not None:
        robot = robot.free_base.at_start(q)
    qpin = robot.geometry_configuration(q)
    cm.distances(qpin)
    A = cm.gradients(qpin, np.arange(len(cm)))
    S = robot.geometry_velocity_map(q)
    A = A if S is None else A @ S
    eps = 1e-6
    fd = np.array([(cm.distances(robot.geometry_configuration(q + eps * e))
                    - cm.distances(robot.geometry_configuration(q - eps * e))) / (2 * eps)
                   for e in np.eye(robot.nv)]).T
    np.testing.assert_allclose(A, fd, atol=1e-6)




@pytest.mark.parametrize("name", ["scenes/panda_free_satellite", "space/sim4_free"])
def test_distance_gradients_far_from_a_free_bases_anchor_equal_central_differences(name):
    """A PMKE window's samples lie far from the anchor, the base carried along the segment from it: the
    gradient ``near_gradients`` gives there is the derivative of that base's distances, not G(q)'s guess.
    A ball fixed in the world makes them depend on where the base is (the arm's own pairs do not)."""
    path = ROOT / "configs" / f"{name}.yaml"
    raw = yaml.safe_load(path.read_text())
    raw["scene"] = [{"name": "ball", "shape": "sphere", "radius": 0.05, "xyz": [0.3, 0.6, 0.3]}]
    cfg = pmke.config_from_dict(raw, base=path.parent, source=path)
    robot, cm = cfg.robot, cfg.robot.collision  # anchored where the plan starts
    q = cfg.q_init + np.random.default_rng(4).uniform(-0.3, 0.3, robot.nv)
    d, A = near_gradients(robot, q, 10.0)
    eps = 1e-6
    fd = np.array([(cm.distances(robot.geometry_configuration(q + eps * e))
                    - cm.distances(robot.geometry_configuration(q - eps * e))) / (2 * eps)
                   for e in np.eye(robot.nv)]).T
    assert len(d) == len(cm)
    np.testing.assert_allclose(A, fd, atol=1e-6)

@pytest.mark.parametrize("name", ["scenes/panda_free_satellite", "space/sim4_free"])
def test_a_free_bases_clearance_terms_equal_central_differences_in_joints_and_base(name):
    """GLOBAL's penalty on a free base, where each sample's base pose is its own unknown: the gradient over
    (dq, db), db the base's local twist, against differences of the penalty's value."""
    cfg = pmke.load_config(f"{pmke.__path__[0]}/../configs/{name}.yaml")
    robot, rng = cfg.robot, np.random.default_rng(5)
    root = robot.root
    Q = cfg.q_init + rng.uniform(-0.2, 0.2, (3, robot.nv))
    B = np.array([pin.integrate(root, robot.b_anchor, rng.uniform(-0.05, 0.05, robot.nb)) for _ in Q])
    bases = {"now": B}
    penalty = ClearancePenalty(robot, robot.collision, reach=0.5, bases=lambda _: bases["now"])
    penalty.weight = 2.0
    s = robot.nv + robot.nb
    g, H = np.zeros((2, s)), np.zeros((2, s, s))
    penalty.add_terms_full(Q, g, H)
    assert np.abs(g).max() > 0  # some pair is within the reach

    def value(k: int, e: np.ndarray) -> float:
        Qe, Be = Q.copy(), B.copy()
        Qe[k] = Q[k] + e[: robot.nv]
        Be[k] = pin.integrate(root, B[k], e[robot.nv:])
        bases["now"] = Be
        return penalty.value(Qe)

    eps = 1e-6
    for k in (1, 2):
        fd = [(value(k, eps * e) - value(k, -eps * e)) / (2 * eps) for e in np.eye(s)]
        np.testing.assert_allclose(g[k - 1], fd, atol=1e-5)


def _planar_motion(q0: np.ndarray, q1: np.ndarray) -> Motion:
    Q = np.array([q0, q1])
    t = np.array([0.0, 0.01])
    zeros = np.zeros((2, 2))
    return Motion(t, Q, np.zeros_like(Q), zeros, zeros, np.ones(2))


def test_a_link_that_passes_through_an_obstacle_between_two_samples_is_caught():
    """Link 1 swings from -0.3 to +0.3 rad in one step past a thin post at angle 0: both samples are clear,
    the motion in between is not."""
    raw = sim1_raw(scene=[{"name": "post", "shape": "cylinder", "radius": 0.005, "length": 0.4,
                        "xyz": [0.15, 0.0, 0.07]}], collision={"self": False})
    raw["robot"]["q_init"] = [-0.3, 0.0, 0.0]
    cfg = pmke.config_from_dict(raw)
    robot, cm = cfg.robot, cfg.robot.collision
    q0, q1 = np.array([-0.3, 0.0, 0.0]), np.array([0.3, 0.0, 0.0])
    ends = [cm.distances(robot.geometry_configuration(q)).min() for q in (q0, q1)]
    assert min(ends) > 0.02
    motion = _planar_motion(q0, q1)
    configs = np.array([robot.geometry_configuration(q) for q in motion.q])
    c = clearance(cm, configs, motion.t)
    assert c.contact is not None and c.contact[1] == ("link1", "post")
    assert c.min_distance < 0


def test_the_bound_between_samples_is_never_beaten_by_a_fine_sweep():
    """The displacement bound: no pair's distance falls between two samples by more than it says."""
    cfg = pmke.load_config(pmke.__path__[0] + "/../configs/arms/panda_line.yaml")
    cm = cfg.robot.collision
    rng = np.random.default_rng(5)
    for _ in range(5):
        q0 = cfg.q_init + rng.uniform(-0.5, 0.5, 7)
        q1 = q0 + rng.uniform(-0.05, 0.05, 7)
        c0, c1 = (cfg.robot.geometry_configuration(q) for q in (q0, q1))
        bound = cm.step_bound(c0, c1)
        d0 = cm.distances(c0)
        for s in np.linspace(0, 1, 21):
            ds = cm.distances(pin.interpolate(cm.pmodel, c0, c1, s))
            assert np.all(d0 - ds <= s * bound + 1e-9)


@pytest.mark.parametrize("name", ["sim1", "sim2", "sim3", "sim4"])
def test_self_collision_on_leaves_the_paper_runs_as_they_were(name):
    """The stacked links never come within the margin and influence distance: every planner's motion is the
    same, to the last digit, with the check on (the default) and off."""
    raw = yaml.safe_load((PAPER / f"{name}.yaml").read_text())
    raw["robot"]["urdf"] = str(URDF)
    on = pmke.config_from_dict(copy.deepcopy(raw))
    raw["robot"]["collision"] = {"self": False}
    off = pmke.config_from_dict(raw)
    assert on.robot.collision is not None and off.robot.collision is None
    for planner in ("lsv", "pmke"):
        a, b = pmke.plan(on, planner), pmke.plan(off, planner)
        np.testing.assert_array_equal(a.motion.q, b.motion.q)
        assert a.metrics["min_distance"] > 0.1 and a.status == b.status



def test_a_copy_of_the_collision_model_reads_its_own_results_not_the_originals():
    """A thread's worker takes a deep copy of the arm: its distances and gradients are its own, the original's
    results untouched by the copy's queries."""
    cfg = pmke.load_config(ROOT / "configs" / "arms" / "panda_line.yaml")
    cm = cfg.robot.collision
    q1 = cfg.robot.to_pin(np.asarray(cfg.q_init, float))
    q2 = q1 + 0.4
    d1 = cm.distances(q1)
    twin = copy.deepcopy(cm)
    d2 = twin.distances(q2)
    assert np.array_equal(np.array([r.min_distance for r in cm.gdata.distanceResults]), d1)  # the original's
    assert np.array_equal(d2, cm.distances(q2)) and not np.array_equal(d1, d2)
    rows = np.flatnonzero(d2 < np.inf)[:5]
    assert np.array_equal(twin.gradients(q2, rows), cm.gradients(q2, rows))
