"""The global planner: below PMKE and LSV on the paper's runs, and exact where the answer is known."""

from __future__ import annotations

import numpy as np
import pytest

import pmke

from helpers import ROOT, URDF, clock_budget, small_raw

# paper Table 5, global optimum / LSV
PAPER_RATIO = {"sim1": 0.678, "sim2": 0.721, "sim3": 0.281, "sim4": 0.586}
def _energies(name, result):
    return {p: result(name, p).kinetic_energy_integral for p in ("lsv", "pmke", "global")}


@pytest.mark.parametrize("sim", [s if s in ("sim1", "sim2") else pytest.param(s, marks=pytest.mark.slow)
                                 for s in PAPER_RATIO])
def test_global_is_below_pmke_below_lsv_and_tracks(sim, result):
    e = _energies(sim, result)
    assert e["global"] <= e["pmke"] <= e["lsv"]
    r = result(sim, "global")
    assert r.max_tracking_error <= 1e-6
    assert r.metrics["max_limit_violation"] == 0.0
    assert not r.motion.singular


@pytest.mark.parametrize("sim", ["sim1", "sim2", pytest.param("sim4", marks=pytest.mark.slow)])  # sim 3: see below
def test_global_over_lsv_is_at_least_the_papers(sim, result):
    e = _energies(sim, result)
    assert e["global"] / e["lsv"] <= PAPER_RATIO[sim]


@pytest.mark.slow  # a heavy run: the slow set (python -m pytest -m slow), which CI runs too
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


def test_a_time_limit_too_short_for_any_start_is_one_clear_error_in_time(config):
    from pmke.planners import GlobalOptimum, GlobalSettings

    cfg = config("sim1")
    with clock_budget(0.001) as clock:  # every read of the planners' clock: 1 ms, so 0.05 s is 50 reads
        with pytest.raises(pmke.PlannerError, match="time limit ran out before any start tracked the whole path"):
            GlobalOptimum(GlobalSettings(time_limit=0.05)).plan(cfg.robot, cfg.path, cfg.q_init)
    assert clock.reads * 0.001 <= 1.1 * 0.05


def test_global_stops_within_ten_percent_of_its_time_limit(config):
    """A 5000-step path that takes GLOBAL far longer than the limit: it stops in time on its clock, and says
    so. The clock advances 1 ms per read, so the limit is a budget of reads, the same on any machine."""
    limit = 1.0
    cfg = config("sim1")
    long = pmke.config_from_dict({"robot": cfg.data["robot"], "path": cfg.data["path"],
                                  "planner": {"dt": 0.002, "global": {"time_limit": limit}}})
    with clock_budget(1e-3) as clock:
        r = pmke.plan(long, "global")
    assert clock.reads * 1e-3 <= 1.1 * limit
    assert r.status == "time_limit" and "time limit" in r.status_reason
    assert r.metrics["max_tracking_error"] < 1e-6


def test_globals_pmke_starts_keep_no_limit_margin_and_their_own_brakes(monkeypatch):
    """A PMKE run under a torque cost keeps its window 5 % of each range off the limits (docs/pmke.md); GLOBAL's
    PMKE starts do not: the margin's starts led its polish to a worse basin (951 against 820 on a Panda path).
    Nor are their intervals played out first (interval_check): a start need not be a motion one could run."""
    from pmke.planners.wholepath import planner as global_planner

    margins, brakes, checks = [], [], []

    class Recording(global_planner.PMKE):
        def __init__(self, settings, *args, **kwargs):
            margins.append(settings.limit_margin)
            brakes.append(settings.steering_brake)
            checks.append(settings.interval_check)
            super().__init__(settings, *args, **kwargs)

    monkeypatch.setattr(global_planner, "PMKE", Recording)
    path = ROOT / "configs" / "costs" / "sim1_torque.yaml"
    config = pmke.config_from_dict(small_raw(path, dt=0.05), base=path.parent, source=path)
    assert config.settings("pmke").limit_margin == 0.05  # what a PMKE run of this config keeps
    assert pmke.plan(config, "global").ok
    assert len(margins) == 2 and margins == [0.0, 0.0]  # the default window and the finer one
    assert brakes == [0.0, 0.25]  # the default window's steering as before, the finer one's braked
    assert config.settings("pmke").interval_check and checks == [False, False]


@pytest.mark.parametrize("grid", ["full", "coarse"])
def test_a_polish_the_time_limit_cut_says_time_limit_whatever_its_message(monkeypatch, grid):
    """A polish stopped by the deadline while a limit still breaks ends as "limits violated (time limit)". On the
    full grid the planner then returns a valid start's motion, which may be far worse (on the free-floating
    sim 4 under a loaded machine, 0.0288 against 0.0242 J s); a start's coarse polish cut short leaves its optimum
    unreached. Either way the status must say the time limit cut the search, not ``ok``."""
    from pmke.planners.wholepath import planner as global_planner
    from pmke.planners.wholepath.trajopt import PolishResult

    path = ROOT / "configs" / "paper" / "sim1.yaml"
    config = pmke.config_from_dict(small_raw(path, dt=0.05), base=path.parent, source=path)
    full = config.path.steps(config.settings("global").dt) + 1
    polish = global_planner.PathProblem.polish

    def cut(self, Q, *args, **kwargs):  # the chosen grid's polishes, as the deadline leaves them
        res = polish(self, Q, *args, **kwargs)
        if (len(Q) == full) != (grid == "full"):
            return res
        return PolishResult(res.Q, res.energy, res.iterations, False, "limits violated (time limit)")

    monkeypatch.setattr(global_planner.PathProblem, "polish", cut)
    r = pmke.plan(config, "global")
    assert r.status == "time_limit" and "time limit" in r.status_reason


def test_a_self_motion_sweep_the_time_limit_cut_says_time_limit(monkeypatch):
    """The DP sweep is the only start that finds sim 4's turn; cut by its share of the time limit it returns
    nothing, and the run, its other starts polished as usual, must not say ``ok``."""
    from pmke.planners import clock
    from pmke.planners.wholepath import planner as global_planner

    path = ROOT / "configs" / "paper" / "sim1.yaml"
    config = pmke.config_from_dict(small_raw(path, dt=0.05), base=path.parent, source=path)
    limit = config.settings("global").time_limit
    now = [0.0]
    monkeypatch.setattr(clock, "now", lambda: now[0])
    sweep = global_planner.dp_sweep

    def late(*args, **kwargs):  # the clock passes the sweep's budget (half the limit) as it starts
        now[0] = 0.55 * limit
        return sweep(*args, **kwargs)

    monkeypatch.setattr(global_planner, "dp_sweep", late)
    r = pmke.plan(config, "global")
    assert now[0] == 0.55 * limit  # the sweep ran, and the clock stood still after
    assert r.status == "time_limit" and "time limit" in r.status_reason
