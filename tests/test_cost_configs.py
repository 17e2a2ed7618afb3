"""configs/costs: every planner under the cost each config names; GLOBAL at or below them all."""

from __future__ import annotations

from functools import cache

import pytest
import yaml

import pmke

from helpers import ROOT, small_raw

COSTS_DIR = ROOT / "configs" / "costs"
CONFIGS = sorted(p.stem for p in COSTS_DIR.glob("*.yaml"))
PLANNERS = ("lsv", "wpinv", "pmke", "global")
# GLOBAL takes 1.5-4 min on the Panda under torque and the UR5 under electrical energy: the slow set, with
# sim 2 under electrical energy; sim 1 under torque stays in the default suite.
HEAVY = {"panda_line_torque", "ur5_line_electrical", "sim2_electrical"}
BY_WEIGHT = [pytest.param(n, marks=pytest.mark.slow) if n in HEAVY else n for n in CONFIGS]
# Their claims hold on any problem: the two heaviest are checked on a coarser IK step (s), 20-50 s each.
COARSER = {"panda_line_torque": 0.02, "ur5_line_electrical": 0.05}


@cache
def _config(name: str, full: bool = False) -> pmke.Config:
    path = COSTS_DIR / f"{name}.yaml"
    if full or name not in COARSER:
        return pmke.load_config(path)
    return pmke.config_from_dict(small_raw(path, dt=COARSER[name], random_starts=None), base=COSTS_DIR, source=path)


@cache
def _plan(name: str, planner: str, full: bool = False) -> pmke.Result:
    return pmke.plan(_config(name, full), planner)


def _results(name: str, planners: tuple[str, ...] = PLANNERS) -> tuple[str, dict[str, pmke.Result]]:
    return _config(name).settings("global").cost, {p: _plan(name, p) for p in planners}


def test_there_are_torque_and_electrical_configs_with_and_without_gravity():
    chosen = {pmke.load_config(COSTS_DIR / f"{n}.yaml").settings("global").cost for n in CONFIGS}
    assert chosen == {"torque", "electrical"}
    gravity = [abs(pmke.load_config(COSTS_DIR / f"{n}.yaml").robot.gravity[2]) for n in CONFIGS]
    assert 0.0 in gravity and 9.81 in gravity


@pytest.mark.parametrize("name", BY_WEIGHT)
def test_global_is_at_or_below_every_planner_in_the_chosen_cost(name):
    cost, results = _results(name)
    assert results["global"].ok, results["global"].status_reason
    best = results["global"].metrics["costs"][cost]
    for planner, r in results.items():
        if r.ok:
            assert best <= r.metrics["costs"][cost] * (1 + 1e-6), (planner, r.metrics["costs"][cost], best)
        # the kinetic-energy figure is the one a kinetic-energy run reports: one integral, two names
        assert r.metrics["costs"]["kinetic_energy"] == r.metrics["kinetic_energy_integral"]


@pytest.mark.parametrize("name", BY_WEIGHT)
def test_pmke_spends_less_than_lsv_in_the_chosen_cost(name):
    cost, results = _results(name, ("lsv", "pmke"))
    assert results["pmke"].ok, results["pmke"].status_reason
    assert results["pmke"].metrics["costs"][cost] < results["lsv"].metrics["costs"][cost]


@pytest.mark.slow
def test_the_finer_torque_window_on_the_panda_tracks_only_with_brakeable_steering():
    """panda_line_torque asks for dT = 0.5 s and steering_brake 0.25. The windows drive joints to their limits,
    where gravity loads the arm least; a joint stopped there at the IK step's full deceleration leaves the
    others no acceleration to take over its share of the task, and the path is missed. With the brake (the
    steering slows toward a limit at a quarter of the deceleration) and the default limit margin the motion
    is valid; with neither it is not. (The margin alone happens to keep this line valid at 5 % of each range
    but not at 4 %: it is not what the brake is, and this test does not rely on it; docs/pmke.md.)"""
    raw = yaml.safe_load((COSTS_DIR / "panda_line_torque.yaml").read_text())
    assert raw["planner"]["pmke"]["prediction_step"] == 0.5 and raw["planner"]["pmke"]["steering_brake"] == 0.25
    assert "limit_margin" not in raw["planner"]["pmke"]
    shipped = _plan("panda_line_torque", "pmke", full=True)
    raw["planner"]["pmke"].update(steering_brake=0.0, limit_margin=0.0)  # 0: off (each defaults on here)
    neither = pmke.plan(pmke.config_from_dict(raw, base=COSTS_DIR), "pmke")
    assert neither.status == "tracking_failed"
    assert shipped.ok, shipped.status_reason
