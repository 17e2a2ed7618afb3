"""The IK step's near pairs: a cache of the last distances skips coal only where nothing can be near."""

from __future__ import annotations

import numpy as np

import pmke
from pmke.model.near import NearCache, near_gradients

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
    for (d, A), (dc, Ac) in zip(plain, cached, strict=True):
        assert np.array_equal(d, dc) and np.array_equal(A, Ac)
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
