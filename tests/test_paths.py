"""The timing law of eq. (5) and the three path shapes."""

from __future__ import annotations

import numpy as np
import pytest

from pmke.paths.curves import Circle, Line, TimedPath, Waypoints
from pmke.paths.timing import abscissa

T, L = 10.0, 0.7


def test_timing_law_end_and_mid_values():
    s, sd, sdd = abscissa(np.array([0.0, T / 2, T]), L, T)
    np.testing.assert_allclose(s, [0, L / 2, L], atol=1e-15)
    np.testing.assert_allclose(sd[[0, 2]], 0, atol=1e-15)
    np.testing.assert_allclose(sdd[[0, 2]], 0, atol=1e-15)


def test_timing_law_matches_the_papers_formula():
    beta = 2 * np.pi / T
    t = np.linspace(0, T / 2, 11)
    paper = 2 * (L / 2) / (T / 2) ** 2 * (t**2 / 2 + (2 * beta) ** -2 * np.cos(2 * beta * t) - (2 * beta) ** -2)
    np.testing.assert_allclose(abscissa(t, L, T)[0], paper, atol=1e-15)
    t2 = np.linspace(T / 2 + 0.1, T, 9)
    second = L - 2 * (L / 2) / (T / 2) ** 2 * (
        (T - t2) ** 2 / 2 + (2 * beta) ** -2 * np.cos(2 * beta * (T / 2 - t2)) - (2 * beta) ** -2)
    np.testing.assert_allclose(abscissa(t2, L, T)[0], second, atol=1e-15)


def test_timing_law_derivatives_match_finite_differences():
    t = np.linspace(0.01, T - 0.01, 200)
    eps = 1e-6
    s_p, sd_p, _ = abscissa(t + eps, L, T)
    s_m, sd_m, _ = abscissa(t - eps, L, T)
    _, sd, sdd = abscissa(t, L, T)
    np.testing.assert_allclose(sd, (s_p - s_m) / (2 * eps), atol=1e-8)
    np.testing.assert_allclose(sdd, (sd_p - sd_m) / (2 * eps), atol=1e-7)


START2, START3 = np.array([0.4, -0.1]), np.array([0.4, 0.1, 0.5])
GEOMETRIES = [
    Line(START2, np.array([-0.6, 0.8]), 0.3),
    Circle(START2, START2 + [-0.05, 0], np.array([0.0, 0, 1]), 1.0, True),
    Circle(START3, START3 + [0, 0.1, 0], np.array([1.0, 0, 0]), 1.5, False),
    Waypoints(START3, np.array([[0.5, 0.1, 0.5], [0.5, 0.2, 0.4]])),
]


@pytest.mark.parametrize("geometry", GEOMETRIES, ids=["line", "circle2d", "circle3d", "waypoints"])
def test_path_derivatives_match_finite_differences(geometry):
    path = TimedPath(geometry, T)
    t = np.linspace(0.05, T - 0.05, 97)
    eps = 1e-6
    x, xd, xdd = path.sample(t)
    xp, xdp, _ = path.sample(t + eps)
    xm, xdm, _ = path.sample(t - eps)
    np.testing.assert_allclose(path.sample(0.0)[0][0], geometry.start, atol=1e-15)
    np.testing.assert_allclose(xd, (xp - xm) / (2 * eps), atol=1e-7)
    if not isinstance(geometry, Waypoints):  # a polyline's acceleration jumps at corners
        np.testing.assert_allclose(xdd, (xdp - xdm) / (2 * eps), atol=1e-6)
    np.testing.assert_allclose(path.sample(T)[0][0], geometry.point(np.array([geometry.length]))[0][0], atol=1e-12)


def test_circle_of_sim2_is_a_clockwise_turn_about_the_papers_centre(config):
    cfg = config("sim2")
    x = cfg.path.sample(np.linspace(0, 10, 401))[0]
    centre = np.array([0.417828, -0.000413])
    np.testing.assert_allclose(np.linalg.norm(x - centre, axis=1), 0.05, atol=1e-6)
    np.testing.assert_allclose(x[-1], x[0], atol=1e-12)
    rel = x[:5] - centre
    cross_z = rel[1][0] * rel[3][1] - rel[1][1] * rel[3][0]
    assert cross_z < 0  # clockwise seen from +z


@pytest.mark.parametrize("name", ["sim1", "sim2", "sim3", "sim4", "panda_line", "ur5_circle"])
def test_every_path_starts_at_the_end_effector_of_q_init(name, config):
    cfg = config(name)
    np.testing.assert_allclose(cfg.path.sample(0.0)[0][0], cfg.robot.forward(cfg.q_init), atol=1e-15)


def test_path_lengths_are_the_papers(config):
    for name, length in [("sim1", 0.10), ("sim2", 2 * np.pi * 0.05), ("sim3", 0.40), ("sim4", 0.70)]:
        assert config(name).path.geometry.length == pytest.approx(length, rel=1e-12)
