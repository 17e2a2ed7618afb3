"""The command line and the Python API it mirrors."""

from __future__ import annotations

import json

import numpy as np
import pytest

import pmke

from helpers import ARMS, PAPER, ROOT


def test_run_writes_result_json_and_motion_npz(tmp_path, result, cli):
    out = tmp_path / "sim1"
    proc = cli("run", str(PAPER / "sim1.yaml"), "--planner", "lsv", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    assert "kinetic-energy integral" in proc.stdout
    data = json.loads((out / "result.json").read_text())
    for key in ("planner", "robot", "kinetic_energy_integral", "costs", "peak_joint_speed", "max_tracking_error",
                "min_singular_value", "singular", "singular_time", "wall_time", "diagnostics", "config"):
        assert key in data
    assert data["planner"] == "lsv" and data["robot"] == "space3dof"
    assert data["config"]["path"]["length"] == 0.10
    with np.load(out / "motion.npz") as z:
        assert {"t", "q", "qd", "x", "x_ref"} <= set(z.files)
        assert z["q"].shape == (1001, 3) and z["t"][-1] == pytest.approx(10.0)
        np.testing.assert_allclose(z["q"][0], [0, 0.327, -0.754])
    # the API gives the same numbers
    assert data["kinetic_energy_integral"] == pytest.approx(result("sim1", "lsv").kinetic_energy_integral, rel=1e-12)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sim1"]  # no temporary folder left


def test_compare_writes_the_table(tmp_path, cli):
    out = tmp_path / "cmp"
    proc = cli("compare", str(PAPER / "sim1.yaml"), str(PAPER / "sim2.yaml"), "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    assert "PMKE [J s]" in proc.stdout and "sim2" in proc.stdout
    table = json.loads((out / "compare.json").read_text())
    row = table["rows"][0]["planners"]
    e_lsv, e_pmke = row["lsv"]["kinetic_energy_integral"], row["pmke"]["kinetic_energy_integral"]
    assert row["lsv"]["relative_to_reference_percent"] == pytest.approx(100 * (e_lsv - e_pmke) / e_pmke)
    assert (out / "compare.md").read_text().count("| sim") == 2
    assert (out / "sim1" / "pmke" / "result.json").is_file()
    assert "[4/4]" in proc.stderr  # progress


def test_python_compare_mirrors_the_command(result):
    from pmke.studies.compare import format_table, run_compare

    table = run_compare([PAPER / "sim1.yaml"], ["lsv", "pmke"], progress=None)
    assert table["rows"][0]["planners"]["pmke"]["kinetic_energy_integral"] == pytest.approx(
        result("sim1", "pmke").kinetic_energy_integral, rel=1e-12)
    assert "sim1" in format_table(table)


def test_robots_lists_arms_with_their_dof(cli):
    proc = cli("robots")
    assert proc.returncode == 0
    lines = {ln.split()[0]: ln.split()[1] for ln in proc.stdout.splitlines()[1:]}
    assert lines["panda"] == "7" and lines["ur5"] == "6"


def test_inspect_prints_joints_and_redundancy(cli):
    proc = cli("inspect", "panda")
    assert proc.returncode == 0
    assert "panda_joint7" in proc.stdout and "xyz: 4" in proc.stdout and "pose: 1" in proc.stdout


def test_bench_reports_ratios():
    from pmke.studies.bench import bench, format_bench

    b = bench(PAPER / "sim1.yaml", repeat=1)
    assert b["updates"] == {"pmke_paper": 17, "pmke": 20} and b["over_lsv"]["pmke"] > 0
    text = format_bench(b)
    assert "LSV IK steps" in text and "improved PMKE" in text and "paper PMKE" in text
    assert "floor (bare Pinocchio loop)" in text and b["lsv_over_floor"] > 0


def test_the_bench_floor_is_a_real_ik_loop():
    """The floor's bare Pinocchio loop tracks the path as the planners do (its one Newton step a sample leaves
    the path's curvature, O(step^2)), so the floor measures real work, not a shortcut."""
    from pmke.studies.bench import floor_run

    _, error = floor_run(pmke.load_config(PAPER / "sim1.yaml"))
    assert error < 1e-6
    assert floor_run(pmke.load_config(ROOT / "configs" / "space" / "sim1_free.yaml")) is None


def test_plan_accepts_a_path_and_a_planner_override():
    r = pmke.plan(PAPER / "sim1.yaml", planner="lsv")
    assert r.planner == "lsv" and r.config["planner"]["name"] == "lsv"


def test_the_command_runs_as_its_own_process(tmp_path):
    """The one subprocess smoke test: `python -m pmke` as a user starts it (the rest run in-process)."""
    import subprocess
    import sys

    out = tmp_path / "r"
    proc = subprocess.run([sys.executable, "-m", "pmke", "run", str(PAPER / "sim1.yaml"), "--planner", "lsv",
                           "--out", str(out)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert (out / "result.json").is_file() and "kinetic-energy integral" in proc.stdout
    bad = subprocess.run([sys.executable, "-m", "pmke", "run", str(tmp_path / "none.yaml")], capture_output=True,
                         text=True, timeout=120)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "no such config file" in bad.stderr


def test_a_result_echoes_the_resolved_config_of_its_own_planner_only(tmp_path, cli):
    out = tmp_path / "lsv"
    assert cli("run", str(PAPER / "sim1.yaml"), "--planner", "lsv", "--out", str(out)).returncode == 0
    echo = json.loads((out / "result.json").read_text())["config"]
    assert echo["planner"] == {"name": "lsv", "dt": 0.01, "lsv": {"singular_threshold": 0.01, "corrections": 1}}
    assert echo["robot"]["ee_frame"] == "ee" and echo["robot"]["locked_joints"] == []
    pm = pmke.plan(PAPER / "sim1.yaml").config["planner"]
    assert set(pm) == {"name", "dt", "pmke_paper"} and pm["pmke_paper"]["horizon"] == 2
    assert pm["pmke_paper"]["cost"] == "kinetic_energy" and pm["pmke_paper"]["method"] == "paper"
    panda = pmke.plan(ARMS / "panda_line.yaml", "lsv").config["robot"]  # defaults filled in from the registry
    assert panda["ee_frame"] == "panda_hand_tcp" and panda["locked_joints"] == ["panda_finger_joint1",
                                                                               "panda_finger_joint2"]


def test_every_result_json_key_is_documented(result):
    """docs/results.md is the schema: every key a planner writes, top level and diagnostics, is in it."""
    import re

    doc = (PAPER.parents[1] / "docs" / "results.md").read_text()
    documented = set(re.findall(r"^\| `(\w+)` \|", doc, flags=re.M))
    for planner in ("lsv", "pmke", "global"):
        data = result("sim1", planner).to_json()
        assert data["schema"] == "pmke-result/2"
        assert set(data) <= documented, set(data) - documented
        assert set(data["diagnostics"]) <= documented, set(data["diagnostics"]) - documented


def test_the_echoed_config_reproduces_the_run(result):
    r = result("sim2", "pmke")
    again = pmke.plan(pmke.config_from_dict({k: v for k, v in r.config.items() if k != "steps"}), "pmke")
    assert again.kinetic_energy_integral == r.kinetic_energy_integral
    np.testing.assert_array_equal(again.motion.q, r.motion.q)
