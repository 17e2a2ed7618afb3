"""User paths from timestamped sample files (``path: {type: samples}``), checked against the analytic paths."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml

import pmke

from helpers import ARMS, PAPER, URDF

SIM1 = yaml.safe_load((PAPER / "sim1.yaml").read_text())
SIM1["robot"]["urdf"] = str(URDF)


def _sim1_samples(tmp_path, name="line.csv", step=0.001, **path):
    """The samples of sim 1's line, written to a file, and a config that reads them."""
    line = pmke.load_config(PAPER / "sim1.yaml")
    t = np.arange(0.0, line.path.duration + 1e-12, step)
    table = np.column_stack([t, line.path.sample(t)[0]])
    file = tmp_path / name
    if name.endswith(".csv"):
        np.savetxt(file, table, delimiter=",", header="t,x,y", comments="")
    elif name.endswith(".npy"):
        np.save(file, table)
    else:
        np.savez(file, t=table[:, 0], x=table[:, 1], y=table[:, 2])
    raw = copy.deepcopy(SIM1)
    raw["path"] = {"type": "samples", "file": name, **path}
    cfg = tmp_path / "samples.yaml"
    cfg.write_text(yaml.safe_dump(raw))
    return line, cfg


@pytest.mark.parametrize("planner", ["lsv", "pmke"])
def test_a_samples_path_reproduces_the_line_configs_motion(tmp_path, planner):
    line, cfg = _sim1_samples(tmp_path)
    sampled = pmke.load_config(cfg)
    assert sampled.path.duration == line.path.duration
    a, b = pmke.plan(line, planner), pmke.plan(sampled, planner)
    assert b.ok, b.status_reason
    assert np.max(np.linalg.norm(a.motion.x - b.motion.x, axis=1)) < 1e-9
    assert np.max(np.linalg.norm(b.motion.x_ref - line.path.sample(b.motion.t)[0], axis=1)) < 1e-9


@pytest.mark.parametrize("name", ["line.npy", "line.npz"])
def test_npy_and_npz_files_give_the_csv_path(tmp_path, name):
    _, csv_cfg = _sim1_samples(tmp_path, step=0.05)
    _, other = _sim1_samples(tmp_path, name, step=0.05)
    t = np.linspace(0, 10, 777)
    np.testing.assert_allclose(pmke.load_config(other).path.sample(t)[0],
                               pmke.load_config(csv_cfg).path.sample(t)[0], atol=1e-15)


def test_rest_clamps_the_end_velocities_and_relative_offsets_the_samples(tmp_path):
    line, cfg = _sim1_samples(tmp_path, step=0.5)
    rest = pmke.load_config(cfg).path
    assert np.all(rest.sample([0.0, 10.0])[1] == 0)
    raw = yaml.safe_load(cfg.read_text())
    raw["path"]["rest"] = False
    cfg.write_text(yaml.safe_dump(raw))
    free = pmke.load_config(cfg).path
    assert np.max(np.abs(free.sample([0.0, 10.0])[1])) > 1e-6  # not-a-knot: what the samples imply
    # offsets: the same samples moved by a metre are read from the end effector at q_init
    table = np.loadtxt(tmp_path / "line.csv", delimiter=",", skiprows=1)
    table[:, 1:] += 1.0
    np.savetxt(tmp_path / "line.csv", table, delimiter=",", header="t,x,y", comments="")
    raw["path"].update(rest=True, relative=True)
    cfg.write_text(yaml.safe_dump(raw))
    t = np.linspace(0, 10, 41)
    np.testing.assert_allclose(pmke.load_config(cfg).path.sample(t)[0], rest.sample(t)[0], atol=1e-12)


def test_pose_samples_turn_the_tool_and_their_rates_are_the_orientations_derivative(tmp_path):
    _, t, quats = _ur5_pose_samples(tmp_path, "pose", 4.0, [0.05, 0.02, 0.0], [0.1, 0, 0.3])
    path = pmke.load_config(tmp_path / "pose.yaml").path
    # the interpolated orientation passes through every sample's
    for k in (0, 13, 40):
        R = pin.exp3(path.sample(t[k])[0][0, 3:])
        assert np.linalg.norm(pin.log3(R @ quats[k].matrix().T)) < 1e-9
    # angular rate: the world-frame derivative of the orientation, by central differences
    h, tt = 1e-4, np.array([0.3, 1.7, 3.1])  # log3 near pi (this tool) limits the difference to ~1e-7
    x, xd, _ = path.sample(tt)
    for k, tk in enumerate(tt):
        Rp, Rm = (pin.exp3(path.sample(tk + d)[0][0, 3:]) for d in (h, -h))
        np.testing.assert_allclose(xd[k, 3:], pin.log3(Rp @ Rm.T) / (2 * h), atol=1e-6)
    result = pmke.plan(pmke.load_config(tmp_path / "pose.yaml"), "lsv")
    assert result.ok and result.metrics["max_orientation_error"] < 1e-9


CSV_CASES = {
    "unsorted": ("t,x,y\n0,{x0},{y0}\n2,0.5,0.3\n1,0.5,0.3\n", "row 3", "is before"),
    "repeated": ("t,x,y\n0,{x0},{y0}\n1,0.5,0.3\n1,0.5,0.3\n", "row 3", "repeats"),
    "too_few": ("t,x,y\n0,{x0},{y0}\n", "1 row(s)", "at least 2"),
    "nan": ("t,x,y\n0,{x0},{y0}\n1,nan,0.3\n", "row 2", "finite"),
    "columns": ("t,x,z\n0,{x0},{y0}\n1,0.5,0.3\n", "columns t, x, z", "expected t, x, y"),
    "ragged": ("t,x,y\n0,{x0},{y0}\n1,0.5\n", "row 2", "2 values for 3 columns"),
    "text": ("t,x,y\n0,{x0},{y0}\n1,abc,0.3\n", "row 2", "not a number"),
    "start": ("t,x,y\n0,0.9,0.9\n1,0.5,0.3\n", "row 1", "set path.relative"),
}


@pytest.mark.parametrize("case", list(CSV_CASES))
def test_malformed_sample_files_are_one_line_naming_the_row(case, tmp_path, cli, one_line_error):
    text, *needles = CSV_CASES[case]
    x0, y0 = pmke.load_config(PAPER / "sim1.yaml").path.sample(0.0)[0][0]
    (tmp_path / "p.csv").write_text(text.format(x0=x0, y0=y0))
    raw = copy.deepcopy(SIM1)
    raw["path"] = {"type": "samples", "file": "p.csv"}
    (tmp_path / "run.yaml").write_text(yaml.safe_dump(raw))
    out = tmp_path / "out"
    one_line_error(cli("run", str(tmp_path / "run.yaml"), "--out", str(out)), "p.csv", *needles)
    assert not out.exists()


def test_a_non_unit_quaternion_and_a_stray_duration_are_refused(tmp_path, cli, one_line_error):
    raw = yaml.safe_load((ARMS / "ur5_pose_line.yaml").read_text())
    raw["path"] = {"type": "samples", "file": "q.csv"}
    (tmp_path / "q.csv").write_text("t,x,y,z,qx,qy,qz,qw\n0,0,0,0,0,0,0,1\n1,0,0,0,0,0,0.5,1\n")
    (tmp_path / "run.yaml").write_text(yaml.safe_dump(raw))
    one_line_error(cli("run", str(tmp_path / "run.yaml")), "q.csv", "row 2", "not a unit quaternion")
    raw["path"]["duration"] = 5.0
    (tmp_path / "run.yaml").write_text(yaml.safe_dump(raw))
    one_line_error(cli("run", str(tmp_path / "run.yaml")), "path.duration", "from the file")


def _ur5_pose_samples(tmp_path, name: str, duration: float, shift: list, turn: list) -> tuple[Path, np.ndarray, list]:
    """A UR5 pose path from q_init, moving by ``shift`` (m) and turning the tool by the rotation vector ``turn``
    (rad, world frame) on a smooth profile over ``duration`` (s), 10 samples a second, as NAME.csv; returns
    the run file NAME.yaml that reads it, the times and the quaternions."""
    cfg = pmke.load_config(ARMS / "ur5_pose_line.yaml")
    P = cfg.robot.frame_placement(cfg.q_init)
    t = np.linspace(0, duration, int(round(10 * duration)) + 1)
    s = 0.5 * (1 - np.cos(np.pi * t / duration))
    p = P.translation + np.outer(s, shift)
    quats = [pin.Quaternion(pin.exp3(np.array(turn, float) * si) @ P.rotation) for si in s]
    xyzw = np.array([[q.x, q.y, q.z, q.w] for q in quats])
    np.savetxt(tmp_path / f"{name}.csv", np.column_stack([t, p, xyzw]), delimiter=",",
               header="t,x,y,z,qx,qy,qz,qw", comments="")
    raw = yaml.safe_load((ARMS / "ur5_pose_line.yaml").read_text())
    raw["path"] = {"type": "samples", "file": f"{name}.csv"}
    (tmp_path / f"{name}.yaml").write_text(yaml.safe_dump(raw))
    return tmp_path / f"{name}.yaml", t, quats


def _turning_tool(tmp_path, turn: float) -> Path:
    """The tool turning ``turn`` rad about the world z while it moves 5 cm in 8 s."""
    return _ur5_pose_samples(tmp_path, "turn", 8.0, [0.05, 0.0, 0.0], [0, 0, turn])[0]


def test_a_tool_turning_past_pi_is_interpolated_without_a_jump(tmp_path):
    """3.5 rad about z: measured against the first sample the rotation folds back below pi at 3.14 rad; by
    continuity the reference keeps turning the same way, every step as small as its neighbours'."""
    path = pmke.load_config(_turning_tool(tmp_path, 3.5)).path
    t = np.linspace(0, 8, 801)
    R = [pin.exp3(x[3:]) for x in path.sample(t)[0]]
    steps = np.array([np.linalg.norm(pin.log3(R[k + 1] @ R[k].T)) for k in range(len(R) - 1)])
    assert steps.max() < 0.01  # the largest step of the smooth profile is 3.5 pi / 2 / 800 = 0.0069 rad
    total = sum(pin.log3(R[k + 1] @ R[k].T)[2] for k in range(len(R) - 1))  # about world z, summed
    assert total == pytest.approx(3.5, abs=1e-3)
    result = pmke.plan(pmke.load_config(tmp_path / "turn.yaml"), "lsv")
    assert result.ok and result.metrics["max_orientation_error"] < 1e-9


def test_a_tool_turning_a_whole_circle_is_refused_naming_the_row(tmp_path, cli, one_line_error):
    one_line_error(cli("run", str(_turning_tool(tmp_path, 6.4))), "turn.csv", "row", "turned", "split the path")


def test_a_csv_with_a_byte_order_mark_reads_as_without(tmp_path):
    line, cfg = _sim1_samples(tmp_path)
    csv_file = tmp_path / "line.csv"
    plain = pmke.load_config(cfg).path.sample(np.linspace(0, 10, 11))[0]
    csv_file.write_bytes(b"\xef\xbb\xbf" + csv_file.read_bytes())  # what spreadsheets write first
    np.testing.assert_array_equal(pmke.load_config(cfg).path.sample(np.linspace(0, 10, 11))[0], plain)


@pytest.mark.parametrize("suffix", [".csv", ".npy", ".npz"])
def test_a_samples_file_past_the_row_limit_is_refused_by_its_size(tmp_path, cli, one_line_error, suffix):
    """Counted before the file is parsed whole (a 217 MB CSV used to take 2 GB to be refused)."""
    rows = pmke.paths.samples.MAX_ROWS + 1
    file = tmp_path / f"big{suffix}"
    if suffix == ".csv":
        file.write_bytes(b"t,x,y\n" + b"0\n" * rows)
    elif suffix == ".npy":
        np.save(file, np.zeros((rows, 3)))
    else:
        np.savez(file, t=np.zeros(rows), x=np.zeros(rows), y=np.zeros(rows))
    raw = copy.deepcopy(SIM1)
    raw["path"] = {"type": "samples", "file": file.name}
    (tmp_path / "run.yaml").write_text(yaml.safe_dump(raw))
    one_line_error(cli("run", str(tmp_path / "run.yaml")), file.name, "more than 1,000,000 rows")
