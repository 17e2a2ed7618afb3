"""The figures of a cost other than kinetic energy: its running integral, the joint torques and power."""

from __future__ import annotations

import numpy as np
import pytest

import pmke
from pmke_viz.costplots import _running, _torques_and_power, chosen_cost, cost_figures
from pmke_viz.plots import make_figures
from pmke_viz.runs import runs_from_results

from helpers import ROOT

COSTS_DIR = ROOT / "configs" / "costs"


@pytest.fixture(scope="module")
def electrical_runs():
    cfg = pmke.load_config(COSTS_DIR / "sim2_electrical.yaml")
    results = {p: pmke.plan(cfg, p) for p in ("lsv", "pmke")}
    return results, runs_from_results(results, {p: None for p in results})


def test_the_plotted_integrals_end_at_the_reported_figures(electrical_runs):
    results, runs = electrical_runs
    assert chosen_cost(runs) == "electrical"
    for run, r in zip(runs, results.values(), strict=True):
        # viz rebuilds the arm's gravity and motors from result.json: the same figure as the planner's metrics
        assert _running(run, "electrical")[-1] == pytest.approx(r.metrics["costs"]["electrical"], rel=1e-9)
        _, power = _torques_and_power(run, "electrical")
        assert run.dt * power.sum() == pytest.approx(r.metrics["costs"]["electrical"], rel=1e-9)


def test_torque_and_power_figures_come_with_a_cost_of_the_torques_only(electrical_runs, result):
    _, runs = electrical_runs
    figs = make_figures(runs)
    assert {"cost_integral", "torques", "power"} <= set(figs)
    axes = figs["torques"].axes
    assert len(axes) == 2 and all(len(ax.get_lines()) == 3 for ax in axes)  # a line per joint, a column per run
    ke = runs_from_results({"lsv": result("sim1", "lsv")}, {"lsv": None})
    assert cost_figures(ke) == {} and "torques" not in make_figures(ke)
    assert np.isfinite(figs["power"].axes[0].get_lines()[0].get_ydata()).all()
