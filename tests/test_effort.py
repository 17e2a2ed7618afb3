"""Effort limits: every motion's joint torques against the URDF's ratings (or robot.max_effort)."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest
import yaml

import pmke

from helpers import PAPER, URDF, small_raw


def _sim2(**robot) -> dict:
    raw = yaml.safe_load((PAPER / "sim2.yaml").read_text())
    raw["robot"].update(urdf=str(URDF), **robot)
    return raw


def _rnea_peaks(model: pin.Model, t: np.ndarray, q: np.ndarray) -> np.ndarray:
    """|tau| at every sample by Pinocchio's RNEA on central differences of q (an independent estimate)."""
    data = model.createData()
    v, a = np.gradient(q, t, axis=0), np.gradient(np.gradient(q, t, axis=0), t, axis=0)
    return np.abs(np.array([pin.rnea(model, data, qi, vi, ai) for qi, vi, ai in zip(q, v, a, strict=True)]))


def _rnea_with_rest(model: pin.Model, t: np.ndarray, q: np.ndarray) -> np.ndarray:
    """|tau| at every sample, the ends included: RNEA on central differences of q with the arm at rest before
    the first sample and after the last (q repeated there)."""
    data, dt = model.createData(), t[1] - t[0]
    p = np.vstack([q[:1], q, q[-1:]])
    v, a = (p[2:] - p[:-2]) / (2 * dt), (p[2:] - 2 * p[1:-1] + p[:-2]) / dt**2
    return np.abs(np.array([pin.rnea(model, data, qi, vi, ai) for qi, vi, ai in zip(q, v, a, strict=True)]))


@pytest.mark.parametrize("planner", ["lsv", "pmke"])
def test_the_peak_torque_ratio_is_rneas_torque_over_the_urdfs_effort(planner):
    result = pmke.plan(pmke.config_from_dict(_sim2()), planner)
    efforts = [float(j.find("limit").get("effort")) for j in ET.parse(URDF).getroot().iter("joint")
               if j.get("type") != "fixed"]
    tau = _rnea_peaks(pin.buildModelFromUrdf(str(URDF)), result.motion.t, result.motion.q)
    inside = slice(5, -5)  # the differences at the ends see no rest before and after
    expected = (tau[inside] / efforts).max()
    assert result.ok and result.metrics["peak_torque_ratio"] == pytest.approx(expected, rel=0.02)


def test_a_motion_over_its_effort_limit_is_limits_violated_naming_the_joint_and_time(tmp_path, cli):
    raw = _sim2(max_effort=1e-4)  # N m: far below what the path needs
    result = pmke.plan(pmke.config_from_dict(raw), "lsv")
    tau = _rnea_with_rest(pin.buildModelFromUrdf(str(URDF)), result.motion.t, result.motion.q)
    j = int(np.argmax(tau.max(axis=0)))
    assert result.status == "limits_violated" and f"joint{j + 1}" in result.status_reason
    assert "times its effort limit" in result.status_reason
    assert result.metrics["peak_torque_ratio"] == pytest.approx(tau.max() / 1e-4, rel=0.02)
    (tmp_path / "run.yaml").write_text(yaml.safe_dump(raw))
    proc = cli("run", str(tmp_path / "run.yaml"), "--planner", "lsv", "--out", str(tmp_path / "out"))
    assert proc.returncode == 3 and "limits_violated" in proc.stdout
    assert pmke.load_result(tmp_path / "out")[0]["config"]["robot"]["max_effort"] == [1e-4] * 3


@pytest.mark.parametrize("value,needle", [(-1.0, "each > 0"), ([1.0, 2.0], "one number or 3"), ("x", "number")])
def test_a_bad_max_effort_is_one_line(tmp_path, cli, one_line_error, value, needle):
    (tmp_path / "run.yaml").write_text(yaml.safe_dump(_sim2(max_effort=value)))
    one_line_error(cli("run", str(tmp_path / "run.yaml"), "--out", str(tmp_path / "out")), "robot.max_effort", needle)
    assert not (tmp_path / "out").exists()


def test_an_arm_without_effort_limits_reports_no_ratio(tmp_path):
    text = URDF.read_text().replace('effort="10"', 'effort="0"')
    (tmp_path / "arm.urdf").write_text(text)
    raw = _sim2()
    raw["robot"]["urdf"] = str(tmp_path / "arm.urdf")
    result = pmke.plan(pmke.config_from_dict(raw), "lsv")
    assert result.ok and result.metrics["peak_torque_ratio"] is None


def _small_sim1(max_effort: float | None) -> pmke.Config:
    """Sim 1 on GLOBAL's small problem (200 samples), the paper's arm limited to ``max_effort`` N m."""
    raw = small_raw(PAPER / "sim1.yaml")
    if max_effort is not None:
        raw["robot"]["max_effort"] = max_effort
    return pmke.config_from_dict(raw, base=PAPER, source=PAPER / "sim1.yaml")


@pytest.mark.slow  # a heavy run: the slow set (python -m pytest -m slow), which CI runs too
def test_global_keeps_to_the_effort_limits_its_optimum_would_break():
    """At 2 mN m a joint: GLOBAL's unlimited optimum needs 3.2 (the rest-to-rest ends), PMKE's motion 1.0. With
    the limit in its problem GLOBAL's motion keeps to it (by RNEA from q alone), still at or below PMKE."""
    free = pmke.plan(_small_sim1(None), "global")
    assert free.ok and abs(free.metrics["peak_torque"]) > 2e-3
    cfg = _small_sim1(2e-3)
    limited, pmke_run = pmke.plan(cfg, "global"), pmke.plan(cfg, "pmke")
    assert limited.ok, limited.status_reason
    assert limited.metrics["peak_torque_ratio"] <= 1.0
    tau = _rnea_peaks(pin.buildModelFromUrdf(str(URDF)), limited.motion.t, limited.motion.q)
    assert tau[2:-2].max() <= 2e-3 * 1.02
    assert free.kinetic_energy_integral <= limited.kinetic_energy_integral <= pmke_run.kinetic_energy_integral


@pytest.mark.parametrize("planner", ["lsv", "wpinv", "pmke", pytest.param("global", marks=pytest.mark.slow)])
def test_sim1_at_a_fifth_of_a_milli_newton_metre_is_limits_violated_for_every_planner(planner):
    """0.2 mN m a joint: no motion along sim 1 keeps to it (every planner's peak is above 0.8 mN m)."""
    result = pmke.plan(_small_sim1(2e-4), planner)
    assert result.status == "limits_violated" and "joint1" in result.status_reason
    assert result.metrics["peak_torque_ratio"] > 1.0


def _sim1(**robot) -> dict:
    raw = yaml.safe_load((PAPER / "sim1.yaml").read_text())
    raw["robot"].update(urdf=str(URDF), **robot)
    return raw


@pytest.mark.parametrize("planner,limit", [("lsv", 2e-3), ("wpinv", 8e-4), ("pmke", 1e-3)])
def test_the_ik_step_keeps_to_an_effort_limit_its_unlimited_motion_breaks(planner, limit):
    """Each planner's motion along sim 1 needs more than ``limit`` N m at some joint when the URDF's 10 N m is
    the limit; with ``limit`` as max_effort the IK step keeps every torque within it (RNEA from q alone)."""
    free = pmke.plan(pmke.config_from_dict(_sim1()), planner)
    model = pin.buildModelFromUrdf(str(URDF))
    assert free.ok and _rnea_peaks(model, free.motion.t, free.motion.q)[2:-2].max() > limit * 1.03
    limited = pmke.plan(pmke.config_from_dict(_sim1(max_effort=limit)), planner)
    assert limited.ok, limited.status_reason
    assert limited.metrics["peak_torque_ratio"] <= 1.0
    assert _rnea_peaks(model, limited.motion.t, limited.motion.q)[2:-2].max() <= limit * 1.02
