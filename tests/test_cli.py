"""The command line and the Python API it mirrors."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import PAPER, result
from test_errors import run_cli

import pmke


def test_run_writes_result_json_and_motion_npz(tmp_path):
    out = tmp_path / "sim1"
    proc = run_cli("run", str(PAPER / "sim1.yaml"), "--planner", "lsv", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    assert "kinetic-energy integral" in proc.stdout
    data = json.loads((out / "result.json").read_text())
    for key in ("planner", "robot", "kinetic_energy_integral", "peak_joint_speed", "max_tracking_error",
                "min_singular_value", "singular", "singular_time", "wall_time", "config"):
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


def test_compare_writes_the_table(tmp_path):
    out = tmp_path / "cmp"
    proc = run_cli("compare", str(PAPER / "sim1.yaml"), str(PAPER / "sim2.yaml"), "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    assert "PMKE [J s]" in proc.stdout and "sim2" in proc.stdout
    table = json.loads((out / "compare.json").read_text())
    row = table["rows"][0]["planners"]
    e_lsv, e_pmke = row["lsv"]["kinetic_energy_integral"], row["pmke"]["kinetic_energy_integral"]
    assert row["lsv"]["relative_to_reference_percent"] == pytest.approx(100 * (e_lsv - e_pmke) / e_pmke)
    assert (out / "compare.md").read_text().count("| sim") == 2
    assert (out / "sim1" / "pmke" / "result.json").is_file()
    assert "[4/4]" in proc.stderr  # progress


def test_python_compare_mirrors_the_command():
    from pmke.compare import format_table, run_compare

    table = run_compare([PAPER / "sim1.yaml"], ["lsv", "pmke"], progress=None)
    assert table["rows"][0]["planners"]["pmke"]["kinetic_energy_integral"] == pytest.approx(
        result("sim1", "pmke").kinetic_energy_integral, rel=1e-12)
    assert "sim1" in format_table(table)


def test_robots_lists_arms_with_their_dof():
    proc = run_cli("robots")
    assert proc.returncode == 0
    lines = {ln.split()[0]: ln.split()[1] for ln in proc.stdout.splitlines()[1:]}
    assert lines["panda"] == "7" and lines["ur5"] == "6"


def test_inspect_prints_joints_and_redundancy():
    proc = run_cli("inspect", "panda")
    assert proc.returncode == 0
    assert "panda_joint7" in proc.stdout and "xyz: 4" in proc.stdout and "pose: 1" in proc.stdout


def test_bench_reports_ratios():
    from pmke.bench import bench, format_bench

    b = bench(PAPER / "sim1.yaml", repeat=1)
    assert b["updates"] == 17 and b["pmke_over_lsv"] > 0
    assert "PMKE / LSV" in format_bench(b)


def test_plan_accepts_a_path_and_a_planner_override():
    r = pmke.plan(PAPER / "sim1.yaml", planner="lsv")
    assert r.planner == "lsv" and r.config["planner"]["name"] == "lsv"
