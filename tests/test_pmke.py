"""PMKE against the paper: tracking, no singularity, and the energy margin over LSV.

``pmke_paper`` is the paper's method (Table 1, Table 2), ``pmke`` the improved default;
both are held to the paper's margins, and the improved one to WPINV and GLOBAL too."""

from __future__ import annotations

import numpy as np
import pytest

import pmke

# paper Table 5, PMKE / LSV
PAPER_RATIO = {"sim1": 0.679, "sim2": 0.760, "sim3": 0.349, "sim4": 0.768}
PAPER_PMKE = {"sim2": 4.08e-3, "sim3": 7.57e-3, "sim4": 3.97e-2}
PAPER_LSV = {"sim2": 5.37e-3, "sim4": 5.17e-2}


BOTH = ["pmke_paper", "pmke"]


@pytest.mark.parametrize("sim", list(PAPER_RATIO))
@pytest.mark.parametrize("planner", BOTH)
def test_pmke_tracks_and_avoids_singularities(sim, planner, result):
    r = result(sim, planner)
    assert r.ok, r.status_reason
    assert r.max_tracking_error < 1e-5
    assert not r.motion.singular
    assert r.motion.diagnostics["failed_updates"] == 0


def test_paper_pmke_updates_as_table_1_says(result):
    assert result("sim1", "pmke_paper").motion.diagnostics["updates"] == 17  # t0 = 0, 0.5, ..., 8 s
    assert result("sim1", "pmke").motion.diagnostics["updates"] == 20  # receding to the end: t0 = 0 .. 9.5 s


@pytest.mark.parametrize("sim", ["sim1", "sim2", "sim4"])
@pytest.mark.parametrize("planner", BOTH)
def test_pmke_beats_lsv_by_the_papers_margin(sim, planner, result):
    ratio = result(sim, planner).kinetic_energy_integral / result(sim, "lsv").kinetic_energy_integral
    assert ratio <= PAPER_RATIO[sim]


@pytest.mark.parametrize("planner", BOTH)
def test_pmke_beats_the_plain_pseudoinverse_on_sim3_by_the_papers_margin(planner, result, plain_lsv):
    ratio = result("sim3", planner).kinetic_energy_integral / plain_lsv("sim3").kinetic_energy_integral
    assert ratio <= PAPER_RATIO["sim3"]


def test_pmke_sim3_beats_the_damped_lsv_too(result):
    r = result("sim3", "lsv")
    assert r.motion.singular
    assert result("sim3", "pmke_paper").kinetic_energy_integral < 0.4 * r.kinetic_energy_integral


@pytest.mark.parametrize("planner", BOTH)
def test_pmke_energies_at_least_as_low_as_the_papers_after_the_model_factor(planner, result):
    """The paper's energies are a constant factor above Table 3's model (SCENARIOS.md);
    measure the factor on the regular LSV runs and compare PMKE's absolute figures."""
    factor = np.mean([PAPER_LSV[s] / result(s, "lsv").kinetic_energy_integral for s in PAPER_LSV])
    assert 1.25 < factor < 1.45
    for sim, paper in PAPER_PMKE.items():
        assert result(sim, planner).kinetic_energy_integral * factor <= paper


@pytest.mark.parametrize("sim", list(PAPER_RATIO))
def test_improved_pmke_is_never_worse_than_wpinv_on_the_paper_sims(sim, result):
    """The issue's first target: the improved PMKE at or below the inertia-weighted step on all four."""
    assert result(sim, "pmke").kinetic_energy_integral <= result(sim, "wpinv").kinetic_energy_integral


@pytest.mark.parametrize("sim,margin", [("sim1", 0.01), ("sim2", 0.01), ("sim3", 0.05)])
def test_improved_pmke_is_near_global_on_the_paper_sims(sim, margin, result):
    """GLOBAL's figures (README, Table 5) as the yardstick: 1 %, 1 % and 5 % on sims 1-3."""
    global_e = {"sim1": 4.2250e-4, "sim2": 2.8139e-3, "sim3": 4.3416e-3}[sim]
    assert result(sim, "pmke").kinetic_energy_integral <= global_e * (1 + margin)


def test_pmke_sim1_moves_the_distal_joint_most(result):
    """Paper, sim 1: joint 3 more than ten times faster than joint 1 under PMKE."""
    peak = result("sim1", "pmke_paper").peak_joint_speed
    assert peak[2] > 10 * peak[0]
    assert peak[2] == pytest.approx(0.203, rel=0.10)


@pytest.mark.parametrize("arm", ["panda_line", "ur5_circle"])
def test_pmke_on_real_arms_tracks_and_saves_energy(arm, result):
    p, lsv = result(arm, "pmke"), result(arm, "lsv")
    assert p.max_tracking_error < 1e-5
    assert p.kinetic_energy_integral <= lsv.kinetic_energy_integral
    assert p.motion.diagnostics["failed_updates"] == 0


def test_result_json_has_the_pmke_fields(result):
    d = result("sim1", "pmke").to_json()["diagnostics"]
    assert d["updates"] == 20 and d["failed_updates"] == 0
    assert d["update_time_ms"]["max"] >= d["update_time_ms"]["mean"] > 0


def test_pmke_refuses_a_task_without_redundancy():
    raw = {
        "robot": {"name": "ur5", "task": "pose", "q_init": [0.0, -1.3, 1.6, -1.87, -1.57, 0.0]},
        "path": {"type": "line", "direction": [1.0, 0, 0], "length": 0.05},
        "planner": {"name": "pmke"},
    }
    with pytest.raises(pmke.ConfigError, match="no redundancy"):
        pmke.config_from_dict(raw)
    cfg = pmke.config_from_dict(dict(raw, planner={"name": "lsv"}))
    with pytest.raises(pmke.PlannerError, match="no redundancy"):
        pmke.plan(cfg, "pmke")
    assert pmke.plan(cfg).max_tracking_error < 1e-5
