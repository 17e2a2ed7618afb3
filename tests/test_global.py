"""The global planner: below PMKE and LSV on the paper's runs, and exact where the answer is known."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import URDF

import pmke

# paper Table 5, global optimum / LSV
PAPER_RATIO = {"sim1": 0.678, "sim2": 0.721, "sim3": 0.281, "sim4": 0.586}
def _energies(name, result):
    return {p: result(name, p).kinetic_energy_integral for p in ("lsv", "pmke", "global")}


@pytest.mark.parametrize("sim", list(PAPER_RATIO))
def test_global_is_below_pmke_below_lsv_and_tracks(sim, result):
    e = _energies(sim, result)
    assert e["global"] <= e["pmke"] <= e["lsv"]
    r = result(sim, "global")
    assert r.max_tracking_error <= 1e-6
    assert r.metrics["max_limit_violation"] == 0.0
    assert not r.motion.singular


@pytest.mark.parametrize("sim", ["sim1", "sim2", "sim4"])  # sim 3: LSV is singular there; see below
def test_global_over_lsv_is_at_least_the_papers(sim, result):
    e = _energies(sim, result)
    assert e["global"] / e["lsv"] <= PAPER_RATIO[sim]


def test_sim3_against_the_papers_plain_pseudoinverse(result, plain_lsv):
    """The paper's LSV met the singularity undamped: against that LSV the ratio is the paper's or better."""
    assert result("sim3", "global").kinetic_energy_integral / plain_lsv("sim3").kinetic_energy_integral <= 0.281


def test_motion_and_info_are_complete(result, config):
    r = result("sim2", "global")
    m, n = r.motion, len(r.motion.t)
    assert m.q.shape == m.qd.shape == (n, 3) and m.x.shape == m.x_ref.shape == (n, 2) and m.sigma_min.shape == (n,)
    np.testing.assert_allclose(m.qd[:-1], np.diff(m.q, axis=0) / m.dt)
    assert np.all(m.qd[-1] == 0) and np.all(np.isfinite(m.q))
    np.testing.assert_allclose(m.q[0], config("sim2").q_init)
    info = m.diagnostics
    assert info["starts"] == len(info["start_energies"]) >= 4
    assert info["best_start"] in info["start_energies"] and "dp" in info["start_energies"]
    # one degree of redundancy: the DP sweep covers every self-motion branch, so no random start runs
    assert not any(k.startswith("random") for k in info["start_energies"])
    assert any("random starts skipped" in note for note in info["notes"])
    # the winner is picked on the full grid among the coarse optima within 2 % of the best
    assert info["start_energies"][info["best_start"]] <= 1.02 * min(info["start_energies"].values())


def test_no_redundancy_is_refused(config):
    from pmke.planners import GlobalOptimum

    robot = pmke.load_robot(str(URDF), ee_frame="ee", task="pose")
    assert "no redundancy" in GlobalOptimum.supports(robot)
    with pytest.raises(pmke.PlannerError, match="no redundancy"):
        GlobalOptimum().plan(robot, config("sim1").path, config("sim1").q_init)


def test_bad_time_limit_is_a_config_error(config):
    cfg = config("sim1")
    raw = {"robot": cfg.data["robot"], "path": cfg.data["path"], "planner": {"global": {"time_limit": -1}}}
    with pytest.raises(pmke.ConfigError, match=r"planner\.global\.time_limit: must be > 0"):
        pmke.config_from_dict(raw)
    with pytest.raises(pmke.SettingsError, match="time_limit"):  # the same rule in Python
        pmke.GlobalSettings(time_limit=-1)


def test_a_tiny_time_limit_still_gives_a_tracking_motion(config):
    from pmke.planners import GlobalOptimum, GlobalSettings

    cfg, lines = config("sim1"), []
    motion = GlobalOptimum(GlobalSettings(time_limit=1e-3), progress=lines.append).plan(cfg.robot, cfg.path, cfg.q_init)
    assert np.max(np.linalg.norm(motion.x - motion.x_ref, axis=1)) <= 1e-6
    assert motion.diagnostics["starts"] >= 1 and lines
