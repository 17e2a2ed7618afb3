"""The prediction spline: knots, boundary conditions, continuity (random data, several h)."""

from __future__ import annotations

import numpy as np
import pytest

from pmke.planners.predictive.spline import fit_prediction_spline, midspan_weights


@pytest.mark.parametrize("h", [1, 2, 3, 4, 6])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_spline_meets_every_condition(h, seed):
    rng = np.random.default_rng(seed)
    n = 4
    times = np.cumsum(np.r_[rng.uniform(0, 3), rng.uniform(0.3, 1.5, h)])
    knots = rng.normal(size=(h + 1, n))
    v0, a0 = rng.normal(size=n), rng.normal(size=n)
    s = fit_prediction_spline(times, knots, v0, a0)
    d1, d2 = s.derivative(1), s.derivative(2)
    np.testing.assert_allclose(s(times), knots, atol=1e-10)
    np.testing.assert_allclose(d1(times[0]), v0, atol=1e-10)
    np.testing.assert_allclose(d2(times[0]), a0, atol=1e-9)
    np.testing.assert_allclose(d1(times[-1]), 0, atol=1e-9)
    np.testing.assert_allclose(d2(times[-1]), 0, atol=1e-8)
    for k in range(1, h):
        # evaluate each side's own polynomial at the knot
        left, right = s.c[:, k - 1, :], s.c[:, k, :]
        span = times[k] - times[k - 1]
        for d in (1, 2):
            pl = np.polyder(np.poly1d(left[:, 0]), d)
            pr = np.polyder(np.poly1d(right[:, 0]), d)
            assert pl(span) == pytest.approx(pr(0.0), abs=1e-8)


def test_paper_case_is_quartic_and_exactly_determined():
    times = np.array([0.0, 1.0, 2.0])
    s = fit_prediction_spline(times, np.array([[0.0], [1.0], [1.5]]), np.array([0.2]), np.array([0.0]))
    assert s.c.shape[0] == 5  # degree 4


@pytest.mark.parametrize("h", [1, 2, 6])
def test_the_mid_span_weights_give_the_fitted_spline_at_the_middle_of_each_span(h):
    rng = np.random.default_rng(h)
    times = np.concatenate([[0.0], np.cumsum(rng.uniform(0.3, 1.0, h))])
    knots, v0, a0 = rng.normal(size=(h + 1, 3)), rng.normal(size=3), rng.normal(size=3)
    Wk, wv, wa = midspan_weights(times)
    mids = 0.5 * (times[1:] + times[:-1])
    expected = fit_prediction_spline(times, knots, v0, a0)(mids)
    np.testing.assert_allclose(Wk @ knots + np.outer(wv, v0) + np.outer(wa, a0), expected, atol=1e-12)
