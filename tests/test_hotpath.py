"""The hot path's shortcuts give what the calls they skip give: the near pairs' cache against coal at every
step, the window's clearance penalty with and without it, and the triangular solve against scipy's."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import solve_triangular

import pmke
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


def test_the_clearance_penalty_with_its_caches_is_the_penalty_without_them():
    """Windows of 6 samples sliding along the walk, first clear, then near: value, violation and terms."""
    robot, walk = _panda_walk(600)
    other = _panda_walk(600)[0]  # its own collision data: coal's answers depend on its last query in their last bits
    cached, plain = ClearancePenalty(robot, robot.collision, reach=0.05), ClearancePenalty(other, other.collision, 0.05)
    plain._caches = lambda Q: None  # the penalty as it was: coal at every sample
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
