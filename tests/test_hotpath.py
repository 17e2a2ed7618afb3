"""The hot path's shortcuts give what the calls they skip give: the near pairs' cache against coal at every
step, the window's clearance penalty with and without it, and the triangular solve against scipy's."""

from __future__ import annotations

import warnings

import numpy as np
import pinocchio as pin
import pytest
from scipy.linalg import solve_triangular

import pmke
from pmke.linalg import solve_triangular as fast_triangular
from pmke.model.collision import CollisionSettings, Obstacle, collision_model
from pmke.model.near import NearCache, near_gradients
from pmke.planners.penalty import ClearancePenalty

from helpers import ARMS, PAPER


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
    """The same pairs, distances and gradients at every step, to the bit, as asking coal for every pair; and
    far fewer pairs asked: none where no pair can be near, only those that may be where few can."""
    robot, walk = _panda_walk()
    cm, below = robot.collision, 0.105
    plain = [near_gradients(robot, q, below) for q in walk]
    asked = []
    distances, distances_of = cm.distances, cm.distances_of
    monkeypatch.setattr(cm, "distances", lambda qpin: asked.append(len(cm)) or distances(qpin))
    monkeypatch.setattr(cm, "distances_of", lambda qpin, rows: asked.append(len(rows)) or distances_of(qpin, rows))
    cache = NearCache()
    cached = [near_gradients(robot, q, below, cache) for q in walk]
    for (d, A), (dc, Ac) in zip(plain, cached, strict=True):
        assert np.array_equal(d, dc) and np.array_equal(A, Ac)
    near_steps = sum(len(d) > 0 for d, _ in plain)
    assert 0 < near_steps < len(walk)  # the walk starts clear and ends near: both kinds of step are checked
    assert near_steps <= len(asked) < len(walk)
    assert sum(asked) < 0.5 * len(cm) * len(asked)  # fewer than half the pairs a query, on average
    assert any(n < len(cm) for n in asked) and any(n == len(cm) for n in asked)


def test_a_query_of_some_pairs_reads_the_full_querys_bits():
    robot, walk = _panda_walk(50)
    cm, rng = robot.collision, np.random.default_rng(8)
    for q in walk:
        qpin = robot.to_pin(q)
        rows = np.flatnonzero(rng.random(len(cm)) < 0.3)
        assert np.array_equal(cm.distances_of(qpin, rows), cm.distances(qpin)[rows])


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
    assert np.array_equal(fast_triangular(L, J.T, lower=True), solve_triangular(L, J.T, lower=True))
    assert np.array_equal(fast_triangular(L.T, u, lower=False), solve_triangular(L.T, u, lower=False))
    with pytest.raises(np.linalg.LinAlgError):
        fast_triangular(np.zeros((n, n)), u, lower=True)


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


def _box_per_side(tr, q: np.ndarray, dq_prev, steps_left, stop_change, c=None) -> tuple[np.ndarray, np.ndarray]:
    """The step box of :meth:`Tracker.step_bounds`'s docstring, each side computed on its own (the oracle)."""
    c, vmax = tr.max_change if c is None else c, tr.max_step
    to_lower, to_upper = tr.lower - q, tr.upper - q
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        brake_hi = np.where(np.isfinite(c), c * (np.sqrt(2.25 + 2 * np.maximum(to_upper, 0) / c) - 1.5), np.inf)
        brake_lo = np.where(np.isfinite(c), -c * (np.sqrt(2.25 + 2 * np.maximum(-to_lower, 0) / c) - 1.5), -np.inf)
        lo = np.maximum(np.maximum(to_lower, -vmax), brake_lo)
        hi = np.minimum(np.minimum(to_upper, vmax), brake_hi)
        if steps_left is not None:
            stop = (c if stop_change is None else stop_change) * steps_left
            lo, hi = np.maximum(lo, -stop), np.minimum(hi, stop)
    lo, hi = np.minimum(lo, 0.0), np.maximum(hi, 0.0)
    if dq_prev is None or not np.all(np.isfinite(c)):
        return lo, hi
    return np.minimum(np.maximum(dq_prev - c, lo), hi), np.minimum(np.maximum(dq_prev + c, lo), hi)


@pytest.mark.parametrize("config", [PAPER / "sim1.yaml", ARMS / "panda_line.yaml", ARMS / "kinova_line.yaml",
                                    ARMS / "ur5_line.yaml"])
def test_the_step_box_is_the_box_of_its_two_sides_computed_apart_to_the_bit(config):
    """Both sides in one vector, and the speed limit alone where every joint is far from its limits (the Panda's
    usual case), give the box of the per-side formula: against it at random configurations, from far inside to
    a hair from a limit, with and without the previous step, the stop by the end and a slower effort stop."""
    cfg = pmke.load_config(config)
    tr = pmke.make_planner("lsv", cfg.settings("lsv")).tracker(cfg.robot, steering_brake=0.25)
    rng = np.random.default_rng(7)
    lower, upper = np.maximum(tr.lower, -10.0), np.minimum(tr.upper, 10.0)
    far = 0
    for k in range(400):
        q = rng.uniform(lower, upper)
        if k % 3 == 1:  # a hair to a few steps from a limit
            side = rng.random(len(q)) < 0.5
            gap = 10.0 ** rng.uniform(-9, -1, len(q))
            q = np.where(side, lower + gap, upper - gap)
        dq_prev = None if k % 4 == 0 else rng.uniform(-2, 2, len(q)) * tr.max_change
        steps_left = [None, 1, 3, 40, 10**6][k % 5]
        stop_change = tr.max_change * rng.uniform(0.1, 1, len(q)) if k % 7 == 3 and steps_left else None
        got = tr.step_bounds(q, dq_prev, steps_left, stop_change)
        want = _box_per_side(tr, q, dq_prev, steps_left, stop_change)
        for g, w in zip(got, want, strict=True):
            assert np.array_equal(g, w), (k, q, g, w)
        steer = _box_per_side(tr, q, None, None, None, tr.steering_change)  # where the secondary step is kept
        assert all(np.array_equal(g, w) for g, w in zip(tr.steering_bounds(q), steer, strict=True))
        far += tr._far is not None and bool(np.all(np.minimum(q - tr.lower, tr.upper - q) > tr._far[: len(q)]))
    if config.name == "panda_line.yaml":
        assert far > 0  # the shortcut was taken, and checked


@pytest.mark.filterwarnings("ignore:invalid value encountered")  # LAPACK's failure flag, before numpy's error
def test_the_thin_svd_and_the_singular_values_are_numpys_to_the_bit():
    from pmke.linalg import singular_values, thin_svd

    rng = np.random.default_rng(3)
    for m, n in [(2, 3), (3, 7), (6, 7), (6, 6), (1, 3), (3, 3)]:
        for A in (rng.normal(size=(m, n)), np.asfortranarray(rng.normal(size=(m, n))),
                  np.outer(rng.normal(size=m), rng.normal(size=n))):  # the last one of rank 1
            for got, want in zip(thin_svd(A), np.linalg.svd(A, full_matrices=False), strict=True):
                assert np.array_equal(got, want)
            assert np.array_equal(singular_values(A), np.linalg.svd(A, compute_uv=False))
    bad = np.full((2, 3), np.nan)
    for fn in (thin_svd, singular_values):  # numpy's own verdict on a matrix it cannot factor
        with pytest.raises(np.linalg.LinAlgError):
            fn(bad)


def test_a_placement_the_kinematics_returned_is_not_moved_by_later_kinematics():
    robot = pmke.load_config(ARMS / "panda_line.yaml").robot
    q = np.asarray(pmke.load_config(ARMS / "panda_line.yaml").q_init, float)
    placement, _ = robot.kinematics(q)
    before = placement.homogeneous.copy()
    robot.kinematics(q + 0.3)
    robot.frame_placement(q - 0.2)
    assert np.array_equal(placement.homogeneous, before)
    assert np.allclose(robot.kinematics(q)[0].homogeneous, before, rtol=0, atol=0)


def test_the_factorisations_without_numpys_wrapper_are_numpys_to_the_bit():
    from pmke.linalg import cholesky_lower, full_svd, solve_vector, try_cholesky

    rng = np.random.default_rng(5)
    for n in (1, 2, 3, 6, 7, 12):
        B = rng.normal(size=(n, n))
        S, b = B @ B.T + 1e-3 * np.eye(n), rng.normal(size=n)
        assert np.array_equal(cholesky_lower(S), np.linalg.cholesky(S))
        assert np.array_equal(try_cholesky(S), np.linalg.cholesky(S))
        L = np.linalg.cholesky(S)
        for a in (B, L, L.T):  # L.T: a transposed view, as the window's back substitution passes it
            assert np.array_equal(solve_vector(a, b), np.linalg.solve(a, b))
        A = rng.normal(size=(max(n - 1, 1), n))
        for got, want in zip(full_svd(A), np.linalg.svd(A), strict=True):
            assert np.array_equal(got, want)
    indefinite = np.diag([1.0, -1.0, 2.0])
    with pytest.warns(RuntimeWarning):  # LAPACK's failure flag, then numpy's own error
        with pytest.raises(np.linalg.LinAlgError):
            cholesky_lower(indefinite)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a damping loop expects the failure: no warning, no exception
        assert try_cholesky(indefinite) is None
    with pytest.warns(RuntimeWarning), pytest.raises(np.linalg.LinAlgError):
        solve_vector(np.zeros((2, 2)), np.ones(2))


@pytest.mark.parametrize("weighted", [False, True])
def test_the_clamping_loop_started_from_the_solved_step_is_the_loop_that_solves_it_again(weighted):
    """The IK step hands its unclamped step to the clamping loop as the loop's first pass: the same clamped step,
    to the bit, as the loop solving that pass itself (random Panda Jacobians, boxes that cut 1 to 4 joints)."""
    cfg = pmke.load_config(ARMS / "panda_line.yaml")
    tr = pmke.make_planner("lsv", cfg.settings("lsv")).tracker(cfg.robot)
    rng = np.random.default_rng(11)
    clamped = 0
    for _ in range(60):
        q = rng.uniform(tr.lower, tr.upper)
        J = cfg.robot.jacobian(q)
        e, dq0 = rng.normal(size=3) * 1e-3, rng.normal(size=7) * 1e-3
        W = cfg.robot.mass_matrix(q) if weighted else None
        first = tr._weighted(J, e, dq0, W)[0]
        lo, hi = -np.abs(first) * rng.uniform(0.3, 1.5, 7), np.abs(first) * rng.uniform(0.3, 1.5, 7)
        want = tr._clamped(J, e, dq0, lo, hi, W)
        assert np.array_equal(tr._clamped(J, e, dq0, lo, hi, W, first=first), want)
        clamped += not np.array_equal(want, first)
    assert clamped > 30
