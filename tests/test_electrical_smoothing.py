"""The electrical cost's smoothing (no regeneration: max(x, 0) for the optimisers), and GLOBAL's sharpening of it."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import pmke
from pmke.costs.dynamic import Electrical
from pmke.model.motors import Motors
from pmke.planners.wholepath import planner as global_planner

from helpers import ROOT, small_raw

NO_REGENERATION = Motors(torque_constant=np.full(2, 0.1), resistance=np.full(2, 1.0), gear_ratio=np.full(2, 10.0),
                         viscous=np.zeros(2), coulomb=np.zeros(2), regeneration=False)


class _Arm:
    nv, name = 2, "two joints"


@pytest.mark.parametrize("d", [1e-4, 1e-6])
def test_the_smoothed_rate_exceeds_the_exact_one_by_at_most_half_the_smoothing_per_joint(d):
    # (x + sqrt(x^2 + d^2)) / 2 - max(x, 0) lies in (0, d / 2], largest at x = 0: a closed form
    cost = Electrical(NO_REGENERATION, smoothing=d)
    rng = np.random.default_rng(0)
    tau, v = rng.normal(size=(200, 2)) * 1e-2, rng.normal(size=(200, 2)) * 1e-2
    tau[0] = 0.0  # x = 0 on both joints
    gap = cost.torque_rate(_Arm(), tau, v, exact=False) - cost.torque_rate(_Arm(), tau, v)
    assert np.all(gap > 0) and np.all(gap <= 2 * d / 2 * (1 + 1e-9))
    assert gap[0] == pytest.approx(d, rel=1e-9)  # d / 2 on each of the two joints


def test_sharpened_narrows_the_smoothing_and_keeps_the_motors():
    cost = Electrical(NO_REGENERATION).sharpened(10.0)
    assert cost.smoothing == pytest.approx(1e-5) and cost.motors is NO_REGENERATION and cost.name == "electrical"
    assert cost.smoothed(_Arm()) and not Electrical(replace(NO_REGENERATION, regeneration=True)).smoothed(_Arm())


def test_global_sharpening_lowers_the_exact_electrical_energy_on_sim2(monkeypatch):
    # sim 2's joints draw about 1e-3 W: the default smoothing of 1e-4 W blurs the kink of max(x, 0), and the
    # optimum of the blurred cost is not that of the exact one; polishing with a narrower smoothing from it must
    # lower the exact figure (1.6 % on the full problem, docs/costs.md), never raise it
    path = ROOT / "configs" / "costs" / "sim2_electrical.yaml"
    config = pmke.config_from_dict(small_raw(path, dt=0.05), base=path.parent, source=path)
    sharp = pmke.plan(config, "global")
    monkeypatch.setattr(global_planner, "SHARPENINGS", 0)
    blurred = pmke.plan(config, "global")
    assert sharp.ok and blurred.ok
    assert sharp.costs["electrical"] < 0.995 * blurred.costs["electrical"]


def test_a_sharper_polish_cut_by_the_time_limit_is_kept_if_lower_and_the_status_says_so(monkeypatch):
    # the polish with the narrower smoothing stops on the time limit (as if the clock ran out there): its motion
    # is still kept where it is lower in the exact cost, but the run is not reported as finished
    from pmke.planners.wholepath.trajopt import PathProblem

    path = ROOT / "configs" / "costs" / "sim2_electrical.yaml"
    config = pmke.config_from_dict(small_raw(path, dt=0.05), base=path.parent, source=path)
    polish = PathProblem.polish

    def cut(self, Q, *args, **kwargs):
        res = polish(self, Q, *args, **kwargs)
        return replace(res, message="time limit") if self.cost.smoothing < 1e-4 else res

    monkeypatch.setattr(PathProblem, "polish", cut)
    cut_short = pmke.plan(config, "global")
    monkeypatch.setattr(PathProblem, "polish", polish)
    monkeypatch.setattr(global_planner, "SHARPENINGS", 0)
    blurred = pmke.plan(config, "global")
    assert cut_short.status == "time_limit" and blurred.ok
    assert cut_short.costs["electrical"] < 0.995 * blurred.costs["electrical"]
    assert cut_short.metrics["max_limit_violation"] == 0.0
