"""What a user reads: numbers without a stray sign or lost digits, aligned columns, one error line."""

from __future__ import annotations

import re
import subprocess
import sys

from pmke.io.report import number, run_summary

from helpers import PAPER, ROOT, URDF


def test_negative_zero_and_slow_speeds_read_as_they_are(result):
    assert number(-0.0, ".3e") == "0.000e+00" and number(-1e-300 * 1e-300, ".3e") == "0.000e+00"
    assert number(9.5e-05) == "9.5e-05" and number(-2.5e-3, ".3e") == "-2.500e-03"
    text = run_summary(result("sim1", "lsv"))
    speeds = re.search(r"peak joint speeds\s+\[([^\]]+)\]", text).group(1).split(", ")
    assert all(float(v) > 0 for v in speeds)  # sim 1's slowest joint peaks at 0.06 rad/s: not 0.000
    assert "-0.000" not in text


def test_inspect_aligns_its_columns_and_never_shows_negative_redundancy(cli):
    out = cli("inspect", str(URDF)).stdout.splitlines()
    head = next(i for i, line in enumerate(out) if line.strip().startswith("joint "))
    rows = out[head:head + 4]
    for column in ("position limits", "velocity", "acceleration"):
        edge = rows[0].index(column) + (0 if column == "position limits" else len(column))
        for row in rows[1:]:
            assert (row[edge] != " " and row[edge - 1] == " ") if column == "position limits" \
                else (row[edge - 1] != " " and (len(row) == edge or row[edge] == " ")), (column, row)
    redundancy = next(line for line in out if line.startswith("redundancy"))
    assert "xy: 1" in redundancy and "pose: none (3 joints for 6 task rows)" in redundancy
    assert not re.search(r": -\d", redundancy)


def test_a_urdf_pinocchio_refuses_is_one_line_without_urdfdoms_own(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text('<robot name="x"><link name="a"/><joint name="j" type="revolute"><parent link="a"/>'
                   '<child link="b"/></joint><link name="b"/></robot>')
    proc = subprocess.run([sys.executable, "-m", "pmke", "inspect", str(bad)], capture_output=True, text=True,
                          cwd=ROOT, timeout=120)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "bad.urdf" in lines[0] and "does not specify limits" in lines[0], proc.stderr


def test_the_compare_table_has_tracking_and_time_columns(cli, tmp_path):
    proc = cli("compare", str(PAPER / "sim1.yaml"), "--planners", "lsv,wpinv", "--out", str(tmp_path / "c"))
    head, _, row = proc.stdout.splitlines()[:3]
    assert "worst tracking [m]" in head and "time [s] (lsv / wpinv)" in head and "not valid" in head
    tracking = float(row[head.index("worst tracking"):].split()[0])
    assert 0 < tracking < 1e-9
    assert re.search(r"\d+\.\d\d / \d+\.\d\d", row)
    assert f"open {tmp_path / 'c' / 'index.html'} in a browser" in proc.stdout
