"""The hot path's shortcuts give what the calls they skip give: the near pairs' cache against coal at every
step, the window's clearance penalty with and without it, and the triangular solve against scipy's."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from scipy.linalg import solve_triangular

import pmke
from pmke.model.collision import CollisionSettings, Obstacle, collision_model
from pmke.model.near import NearCache, near_gradients
from pmke.planners.penalty import ClearancePenalty
from pmke.planners.tracker import _triangular

from helpers import ARMS


def _panda_walk(steps: int = 2000) -> tuple[object, np.ndarray]:
    """The Panda and a straight joint-space walk from its start into a configuration with a pair 2 cm apart."""
    robot = pmke.load_config(ARMS / "panda_line.yaml").robot
    q0 = np.asarray(pmke.load_config(ARMS / "panda_line.yaml").q_init, float)
    rng = np.random.default_rng(4)
    while True:
        q1 = rng.uniform(robot.lower, robot.upper)
        if 0.0 < robot.collision.distances(robot.to_pin(q1)).min() < 0.02:
            break
    return robot, q0 + np.linspace(0, 1, steps)[:, None] * (q1 - q0)


def test_the_cache_gives_every_steps_near_pairs_as_coal_does_with_fewer_calls(monkeypatch):
    robot, walk = _panda_walk()
    cm, below = robot.collision, 0.105
    plain = [near_gradients(robot, q, below) for q in walk]
    calls = []
    distances = cm.distances
    monkeypatch.setattr(cm, "distances", lambda qpin: calls.append(1) or distances(qpin))
    cache = NearCache()
    cached = [near_gradients(robot, q, below, cache) for q in walk]
    for (d, A), (dc, Ac) in zip(plain, cached, strict=True):  # coal warm-starts from its last query: last bits
        assert d.shape == dc.shape and np.allclose(d, dc, rtol=0, atol=1e-15) and np.allclose(A, Ac, atol=1e-12)
    near_steps = sum(len(d) > 0 for d, _ in plain)
    assert 0 < near_steps < len(walk)  # the walk starts clear and ends near: both kinds of step are checked
    assert near_steps <= len(calls) < len(walk)


def test_the_bound_it_trusts_is_never_beaten_along_the_walk():
    """``d(q) >= d(q_ref) - step_bound(q_ref, q)`` from the walk's start to every later step (coal's distances)."""
    robot, walk = _panda_walk()
    cm = robot.collision
    ref = robot.to_pin(walk[0])
    d_ref = cm.distances(ref)
    for q in walk[1:]:
        qpin = robot.to_pin(q)
        assert np.all(cm.distances(qpin) >= d_ref - cm.step_bound(ref, qpin) - 1e-9)
        assert cm.worst_step_bound(ref, qpin) >= cm.step_bound(ref, qpin).max()  # the one bound for all pairs


def test_the_clearance_penalty_with_its_caches_is_the_penalty_without_them():
    """Windows of 6 samples sliding along the walk, first clear, then near: value, violation and terms."""
    robot, walk = _panda_walk(600)
    other = _panda_walk(600)[0]  # its own collision data: coal's answers depend on its last query in their last bits
    cached, plain = ClearancePenalty(robot, robot.collision, reach=0.05), ClearancePenalty(other, other.collision, 0.05)
    plain._caches = lambda Q, points="samples": None  # the penalty as it was: coal at every sample
    cached.weight = plain.weight = 10.0
    nonzero = 0
    for start in range(0, len(walk) - 6, 7):
        Q = walk[start: start + 6]
        assert cached.value(Q) == pytest.approx(plain.value(Q), rel=1e-12, abs=1e-24)
        assert cached.violation(Q) == pytest.approx(plain.violation(Q), rel=1e-12, abs=1e-15)
        terms = []
        for pen in (cached, plain):
            g, Hd = np.zeros((len(Q), robot.nv)), np.zeros((len(Q), robot.nv, robot.nv))
            terms.append((pen.add_terms(Q, g, Hd), g, Hd))
        assert all(np.allclose(a, b, rtol=1e-10, atol=1e-13) for a, b in zip(*terms, strict=True))
        nonzero += terms[0][0] > 0
    assert nonzero > 0


@pytest.mark.parametrize("n,m", [(1, 1), (3, 2), (7, 3), (6, 6), (7, 1)])
def test_the_triangular_solve_is_scipys_to_the_bit(n, m):
    rng = np.random.default_rng(n * 10 + m)
    W = rng.normal(size=(n, n))
    L = np.linalg.cholesky(W @ W.T + n * np.eye(n))
    J, u = rng.normal(size=(m, n)), rng.normal(size=n)
    assert np.array_equal(_triangular(L, J.T, lower=True), solve_triangular(L, J.T, lower=True))
    assert np.array_equal(_triangular(L.T, u, lower=False), solve_triangular(L.T, u, lower=False))
    with pytest.raises(np.linalg.LinAlgError):
        _triangular(np.zeros((n, n)), u, lower=True)


_INERTIAL = '<inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>'
_REVOLUTE = '<axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="1"/>'
# a turntable carrying a 3 m slide with a ball on it: the slide's travel is the ball's lever about the turntable
SLIDE = f"""<robot name="slide"><link name="base"/><link name="l1">{_INERTIAL}</link>
<link name="l2">{_INERTIAL}<collision><geometry><sphere radius="0.05"/></geometry></collision></link>
<link name="l3">{_INERTIAL}</link>
<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>{_REVOLUTE}</joint>
<joint name="j2" type="prismatic"><parent link="l1"/><child link="l2"/><axis xyz="1 0 0"/>
<limit lower="0" upper="3" effort="10" velocity="1"/></joint>
<joint name="j3" type="revolute"><parent link="l2"/><child link="l3"/><origin xyz="0.1 0 0"/>{_REVOLUTE}</joint>
</robot>"""
# two fingers, the second a mimic of the first turning the other way
MIMIC = f"""<robot name="mimic"><link name="base"/><link name="l1">{_INERTIAL}</link>
<link name="f1">{_INERTIAL}<collision><origin xyz="0.2 0 0"/><geometry><box size="0.05 0.05 0.05"/></geometry>
</collision></link>
<link name="f2">{_INERTIAL}<collision><origin xyz="0.2 0 0"/><geometry><box size="0.05 0.05 0.05"/></geometry>
</collision></link>
<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>{_REVOLUTE}</joint>
<joint name="a" type="revolute"><parent link="l1"/><child link="f1"/><origin xyz="1 0 0"/>{_REVOLUTE}</joint>
<joint name="b" type="revolute"><parent link="l1"/><child link="f2"/><origin xyz="1 0 0.3"/>{_REVOLUTE}
<mimic joint="a" multiplier="-1"/></joint></robot>"""


@pytest.mark.parametrize("urdf,ball", [(SLIDE, [3 * np.cos(0.3), 3 * np.sin(0.3), 0.0]),
                                       (MIMIC, [1 + 0.2 * np.cos(-0.5), 0.2 * np.sin(-0.5), 0.3])])
def test_the_step_bound_holds_on_a_slide_and_a_mimic_finger_so_no_near_pair_is_skipped(tmp_path, urdf, ball):
    """coal's distances between random configuration pairs never fall by more than the bound (the slide's
    travel and the mimic's primary count), and a cache seeded far away does not skip a contact."""
    (tmp_path / "arm.urdf").write_text(urdf)
    robot = pmke.load_robot(str(tmp_path / "arm.urdf"), task="xy")
    obstacle = Obstacle("ball", "sphere", (0.05,), pin.SE3(np.eye(3), np.array(ball)))
    robot.collision = cm = collision_model(robot, CollisionSettings(self_collision=False), (obstacle,))
    rng = np.random.default_rng(5)
    for _ in range(300):
        p0, p1 = (robot.geometry_configuration(rng.uniform(robot.lower, robot.upper)) for _ in range(2))
        assert np.all(cm.distances(p0) - cm.distances(p1) <= cm.step_bound(p0, p1) + 1e-9)
    touching = next(q for q in (rng.uniform(robot.lower, robot.upper) for _ in range(100000))
                    if cm.distances(robot.geometry_configuration(q)).min() < 0)
    cache = NearCache()
    start = robot.geometry_configuration(np.zeros(robot.nv))
    cache.seen(start, cm.distances(start))
    d, _ = near_gradients(robot, touching, 0.05, cache)
    assert d.size and d.min() < 0
