"""``pmke export``: the trajectory read back and compared with motion.npz and the URDF."""

from __future__ import annotations

import csv
import json
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import pmke

from helpers import URDF


@pytest.fixture
def run_dir(tmp_path, result):
    return result("sim1", "lsv").save(tmp_path / "sim1-lsv")


def _urdf_joints() -> list[str]:
    """The moving joints of the paper's URDF, read from the XML itself."""
    return [j.get("name") for j in ET.parse(URDF).getroot().iter("joint") if j.get("type") != "fixed"]


def _motion(run_dir):
    with np.load(run_dir / "motion.npz") as z:
        t, q, qd = z["t"], z["q"], z["qd"]
    dt = t[1] - t[0]
    rest = np.zeros((1, q.shape[1]))
    qdd = np.diff(np.vstack([rest, qd[:-1], rest]), axis=0) / dt  # rest before the first sample and after the last
    return t, q, qd, qdd


def test_csv_export_is_the_planned_motion_with_the_urdf_joint_names(run_dir, cli):
    proc = cli("export", str(run_dir))
    assert proc.returncode == 0, proc.stderr
    with open(run_dir / "trajectory.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    names = _urdf_joints()
    assert rows[0] == ["time"] + [f"{k}.{n}" for k in ("position", "velocity", "acceleration") for n in names]
    table = np.array(rows[1:], float)
    t, q, qd, qdd = _motion(run_dir)
    n = len(names)
    np.testing.assert_array_equal(table[:, 0], t)
    np.testing.assert_array_equal(table[:, 1:1 + n], q)
    np.testing.assert_array_equal(table[:, 1 + n:1 + 2 * n], qd)
    np.testing.assert_allclose(table[:, 1 + 2 * n:], qdd, rtol=1e-12, atol=1e-15)


def test_json_export_is_a_joint_trajectory_message(run_dir, cli, tmp_path):
    out = tmp_path / "traj.json"
    assert cli("export", str(run_dir), "--format", "json", "--out", str(out)).returncode == 0
    msg = json.loads(out.read_text())
    assert set(msg) == {"header", "joint_names", "points"} and msg["joint_names"] == _urdf_joints()
    t, q, qd, _ = _motion(run_dir)
    stamps = np.array([p["time_from_start"]["sec"] + 1e-9 * p["time_from_start"]["nanosec"] for p in msg["points"]])
    np.testing.assert_allclose(stamps, t, atol=1e-9)
    assert all(0 <= p["time_from_start"]["nanosec"] < 1_000_000_000 for p in msg["points"])
    np.testing.assert_array_equal([p["positions"] for p in msg["points"]], q)
    np.testing.assert_array_equal([p["velocities"] for p in msg["points"]], qd)


def test_resampling_passes_through_the_samples_and_ends_at_rest(run_dir):
    t, q, _, _ = _motion(run_dir)
    fine = pmke.trajectory(run_dir, rate=2 / (t[1] - t[0]))  # twice the planner's rate
    assert len(fine["t"]) == 2 * (len(t) - 1) + 1
    np.testing.assert_allclose(fine["q"][::2], q, atol=1e-12)
    assert np.max(np.abs(fine["qd"][[0, -1]])) < 1e-15
    coarse = pmke.trajectory(run_dir, rate=10.0)
    np.testing.assert_allclose(coarse["t"], np.arange(0, 10.05, 0.1), atol=1e-12)
    np.testing.assert_allclose(coarse["q"], q[::10], atol=1e-12)
    # its velocities are the derivative of its positions
    np.testing.assert_allclose(np.gradient(fine["q"], fine["t"], axis=0)[5:-5], fine["qd"][5:-5], atol=1e-6)


def test_export_errors_are_one_line_and_write_nothing(tmp_path, result, cli, one_line_error):
    bad = result("sim3", "lsv").save(tmp_path / "sim3-lsv")  # singular: not a motion to send to an arm
    one_line_error(cli("export", str(bad)), "not valid", "singular", "--allow-invalid")
    assert not (bad / "trajectory.csv").exists()
    assert cli("export", str(bad), "--allow-invalid").returncode == 0
    one_line_error(cli("export", str(tmp_path / "none")), "no such result folder")
    one_line_error(cli("export", str(bad), "--allow-invalid", "--out", str(tmp_path)), "is a folder")
    one_line_error(cli("export", str(bad), "--allow-invalid", "--out", str(tmp_path / "no" / "t.csv")),
                   "does not exist")
    one_line_error(cli("export", str(bad), "--rate", "-3"), "--rate", "must be > 0")
    one_line_error(cli("export", str(bad), "--format", "xml"), "--format")


@pytest.mark.parametrize("rate", [0.8, 3.0, 7.0, 1e-9])
def test_a_resampled_export_ends_at_T_with_the_final_state_at_any_rate(run_dir, rate):
    """Rows at k / rate below T, then T itself: 1 / rate need not divide T (10 s here)."""
    t, q, _, _ = _motion(run_dir)
    traj = pmke.trajectory(run_dir, rate=rate)
    expected = np.append(np.arange(0, t[-1] - 1e-9, 1 / rate), t[-1])
    np.testing.assert_allclose(traj["t"], expected, atol=1e-12)
    np.testing.assert_allclose(traj["q"][-1], q[-1], atol=1e-12)
    assert np.max(np.abs(traj["qd"][-1])) < 1e-12  # at rest, as the motion ends


def _damage(folder, **arrays):
    with np.load(folder / "motion.npz") as z:
        data = {k: z[k] for k in z.files}
    data.update(arrays)
    for key in [k for k, v in data.items() if v is None]:
        del data[key]
    np.savez(folder / "motion.npz", **data)


@pytest.mark.parametrize("damage,needle", [
    (lambda f: (f / "motion.npz").write_bytes((f / "motion.npz").read_bytes()[:200]), "damaged result"),
    (lambda f: _damage(f, t=None), "no 't' array"),
    (lambda f: _damage(f, t=np.zeros(1), q=np.zeros((1, 3)), qd=np.zeros((1, 3))), "at least 2 sample times"),
    (lambda f: _damage(f, q=np.zeros((1001, 5)), qd=np.zeros((1001, 5))), "'q' has 5 columns, the robot 3"),
    (lambda f: _damage(f, qd=np.full((1001, 3), np.nan)), "NaN"),
    (lambda f: (f / "result.json").write_text("[1, 2]"), "not an object"),
    (lambda f: (f / "result.json").write_text('{"status": "ok"'), "damaged result"),
])
def test_a_damaged_result_folder_is_named_as_damaged_in_one_line(tmp_path, result, cli, one_line_error, damage,
                                                                  needle):
    folder = result("sim1", "lsv").save(tmp_path / "run")
    damage(folder)
    one_line_error(cli("export", str(folder)), str(folder), needle)
    assert not (folder / "trajectory.csv").exists()


def test_export_rates_and_types_are_bounded_in_the_cli_and_the_api(run_dir, cli, one_line_error):
    one_line_error(cli("export", str(run_dir), "--rate", "1e9"), "rate", "rows", "more than 1000000")
    assert not (run_dir / "trajectory.csv").exists()
    for bad in ("100", [100], True, float("nan")):
        with pytest.raises(pmke.PmkeError, match="rate"):
            pmke.export(run_dir, "csv", rate=bad)
    with pytest.raises(pmke.PmkeError, match="format"):
        pmke.export(run_dir, ["csv"])


@pytest.mark.parametrize("change,needle", [
    ({"schema": "pmke-result/9"}, "schema 'pmke-result/9'"), ({"schema": None}, "schema None"),
    ({"status": 3}, "'status' is missing or not a str"), ({"config": []}, "'config' is missing or not a dict"),
])
def test_a_result_of_another_schema_or_without_its_keys_is_refused_by_every_reader(run_dir, cli, one_line_error,
                                                                                    change, needle):
    meta = json.loads((run_dir / "result.json").read_text())
    (run_dir / "result.json").write_text(json.dumps({**meta, **change}))
    one_line_error(cli("export", str(run_dir)), needle)
    one_line_error(cli("plot", str(run_dir), "--out", str(run_dir.parent / "figs")), needle)
    assert not (run_dir.parent / "figs").exists()
