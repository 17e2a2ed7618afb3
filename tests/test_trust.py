"""Numbers a user can trust: physical motions, hard limits, failures that say so, models checked on load."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

import pmke

from helpers import PAPER, URDF, clock_budget

STRETCH = {"robot": {"name": "panda", "task": "xyz", "q_init": [0, -0.785398, 0, -2.35619, 0, 1.5707, 0.785398]},
           "path": {"type": "waypoints", "relative": True, "points": [[0.537, 0, 0.2693], [0, 0, 0]],
                    "duration": 10.0},
           "planner": {"name": "lsv", "global": {"time_limit": 10}}}


def _accelerations(m):
    v = np.diff(m.q, axis=0) / m.dt
    return np.diff(np.vstack([np.zeros((1, v.shape[1])), v, np.zeros((1, v.shape[1]))]), axis=0) / m.dt


@pytest.mark.parametrize("planner", ["lsv", "pmke", pytest.param("global", marks=pytest.mark.slow)])
def test_every_planner_starts_and_ends_at_rest_within_acceleration_limits(planner, result, config):
    r, robot = result("sim4", planner), config("sim4").robot
    a = _accelerations(r.motion)  # from q alone, with rest before and after
    assert np.all(np.abs(a) <= robot.acceleration_limit * (1 + 1e-6) + 1e-9)
    assert np.all(np.abs(r.motion.qd[0]) <= robot.acceleration_limit * r.motion.dt + 1e-12)
    assert np.all(np.abs(r.motion.qd[-2]) <= robot.acceleration_limit * r.motion.dt + 1e-12)
    np.testing.assert_allclose(r.metrics["peak_joint_acceleration"], np.max(np.abs(a), axis=0), rtol=1e-9)
    assert r.status == "ok", r.status_reason


@pytest.mark.slow  # a heavy run: the slow set (python -m pytest -m slow), which CI runs too
def test_global_no_longer_starts_with_a_jump(result):
    """Before: qd = [-0.449, 0.718, 0.003] rad/s on sim 4's first step, from rest."""
    assert np.max(np.abs(result("sim4", "global").motion.qd[0])) <= 0.05 + 1e-12  # 5 rad/s^2 for one 0.01 s step


def test_the_panda_stretch_is_never_ranked_as_a_valid_optimum(tmp_path):
    """Before: GLOBAL returned joint 4 at 5.16 rad/s against 2.175, said 'converged', and ranked best."""
    cfg = pmke.config_from_dict(STRETCH)
    with clock_budget(0.05):  # GLOBAL's 10 s limit: about 200 reads of its clock
        table = pmke.run_compare([cfg], ["lsv", "pmke", "global"], out=tmp_path)
    for planner, d in table["rows"][0]["planners"].items():
        meta, arrays = pmke.load_result(tmp_path / "run" / planner)
        speed = np.abs(np.diff(arrays["q"], axis=0)) / 0.01
        x = np.array([cfg.robot.forward(q) for q in arrays["q"]])
        fine = np.all(speed <= cfg.robot.velocity_limit * (1 + 1e-6)) and \
            np.max(np.linalg.norm(x - arrays["x_ref"], axis=1)) <= 1e-6
        assert meta["status"] == d["status"]
        if d["status"] == "ok":
            assert fine
        else:
            assert d["relative_to_reference_percent"] is None and d["status_reason"]
        if planner == "global" and d["status"] != "ok":
            assert meta["diagnostics"]["message"] != "converged"
    text = pmke.format_table(table)
    assert "[tracking_failed]" in text or "[limits_violated]" in text


def test_an_invalid_run_is_written_and_exits_3(tmp_path, cli):
    raw = yaml.safe_load((PAPER / "sim1.yaml").read_text())
    raw["robot"]["urdf"] = str(URDF)
    raw["path"].update(length=0.3, duration=0.5)  # far too fast for 5 rad/s^2
    raw["planner"].setdefault("pmke", {}).update(prediction_step=0.1, update_interval=0.1)
    (tmp_path / "fast.yaml").write_text(yaml.safe_dump(raw))
    out = tmp_path / "out"
    proc = cli("run", str(tmp_path / "fast.yaml"), "--planner", "lsv", "--out", str(out))
    assert proc.returncode == 3
    data = json.loads((out / "result.json").read_text())
    assert data["status"] == "tracking_failed" and "misses the path" in data["status_reason"]
    assert "not valid (tracking_failed)" in proc.stderr and proc.stderr.count("\n") == 1


def test_a_tight_position_limit_is_approached_smoothly(config):
    """Joint 1 capped at 0.3 rad on sim 3 (PMKE would take it to 0.53): no step change of speed at the cap."""
    cfg = pmke.load_config(PAPER / "sim3.yaml")
    cfg.robot.joints[0] = cfg.robot.joints[0].__class__("joint1", "RZ", -6.28, 0.3, 10.0, 0.5)
    r = pmke.plan(cfg, "pmke")
    a = _accelerations(r.motion)
    assert np.max(np.abs(a[:, 0])) <= 0.5 * (1 + 1e-6)
    assert r.motion.q[:, 0].max() <= 0.3 + 1e-12
    assert r.status == "ok", r.status_reason


def _write(tmp_path, text: str, name: str = "arm.urdf"):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


ARM = URDF.read_text()
MODEL_CASES = {
    "negative mass": (ARM.replace('<mass value="0.615"/>', '<mass value="-0.615"/>', 1), ["link1", "mass -0.615"]),
    "lower above upper": (ARM.replace('lower="-6.28319" upper="6.28319"', 'lower="1" upper="-1"', 1),
                          ["joint1", "lower limit 1.0 is above upper limit -1.0"]),
    "zero velocity limit": (ARM.replace('velocity="10"', 'velocity="0"', 1), ["joint1", "velocity limit 0.0"]),
    "inertia not positive definite": (ARM.replace('ixx="0.00009055"', 'ixx="-0.001"', 1),
                                      ["link1", "not positive definite"]),
    "triangle inequality": (ARM.replace('ixx="0.00009055"', 'ixx="0.01"', 1), ["link1", "triangle inequality"]),
    "moving link with inertia and no mass": (ARM.replace('<mass value="0.615"/>', '<mass value="0"/>', 1),
                                             ["link1", "has an inertia but mass 0 kg"]),
}


def test_a_base_that_never_moves_is_not_checked(tmp_path):
    """pybullet's KUKA iiwa gives its fixed base link an inertia and mass 0: it plays no part in the dynamics."""
    base = ('<link name="base">\n    <inertial><mass value="0"/>'
            '<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>')
    text = ARM.replace('<link name="base">', base, 1)
    assert text != ARM
    robot = pmke.load_robot(_write(tmp_path, text), ee_frame="ee", task="xy")
    np.testing.assert_allclose(robot.mass_matrix(np.zeros(3)),
                               pmke.load_robot(str(URDF), ee_frame="ee", task="xy").mass_matrix(np.zeros(3)))


@pytest.mark.parametrize("case", list(MODEL_CASES))
def test_models_are_checked_on_load(case, tmp_path, cli, one_line_error):
    text, needles = MODEL_CASES[case]
    raw = yaml.safe_load((PAPER / "sim1.yaml").read_text())
    raw["robot"]["urdf"] = _write(tmp_path, text)
    (tmp_path / "c.yaml").write_text(yaml.safe_dump(raw))
    one_line_error(cli("run", str(tmp_path / "c.yaml"), "--out", str(tmp_path / "out")), *needles)
    assert not (tmp_path / "out").exists()


def test_a_massless_arm_is_refused_naming_a_joint(tmp_path, cli, one_line_error):
    text = ARM
    for m in ("0.615", "0.307"):
        text = text.replace(f'<mass value="{m}"/>', '<mass value="0"/>')
    for tag in ('ixx="0.00009055" ixy="0" ixz="0" iyy="0.001811" iyz="0" izz="0.001811"',
                'ixx="0.00015865" ixy="0" ixz="0" iyy="0.003173" iyz="0" izz="0.003173"'):
        text = text.replace(tag, 'ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"')
    import re
    text = re.sub(r'<inertia ixx="[^"]*" ixy="0" ixz="0" iyy="[^"]*" iyz="0" izz="0.002103"/>',
                  '<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>', text)
    raw = yaml.safe_load((PAPER / "sim1.yaml").read_text())
    raw["robot"]["urdf"] = _write(tmp_path, text)
    (tmp_path / "c.yaml").write_text(yaml.safe_dump(raw))
    one_line_error(cli("run", str(tmp_path / "c.yaml")), "mass matrix is not positive definite", "joint")


def test_mimic_joints_follow_their_leader_and_are_locked_with_it():
    free = pmke.load_robot("panda", locked_joints=[])
    assert free.nv == 8 and free.mimics == {"panda_finger_joint2": "panda_finger_joint1"}
    assert "panda_finger_joint2" not in [j.name for j in free.joints]  # not planned as a free joint
    one = pmke.load_robot("panda", locked_joints=["panda_finger_joint1"])
    assert one.nv == 7 and set(one.locked_joints) == {"panda_finger_joint1", "panda_finger_joint2"}


def test_a_path_beyond_the_real_reach_is_refused_with_its_time():
    raw = {"robot": {"name": "panda", "task": "xyz"}, "path": {"type": "line", "direction": [1, 0, 0],
                                                                "length": 0.75, "duration": 10.0},
           "planner": {"name": "lsv"}}
    start = pmke.load_robot("panda").forward(np.clip(np.zeros(7), *[pmke.load_robot("panda").lower,
                                                                     pmke.load_robot("panda").upper]))
    assert np.linalg.norm(start + [0.75, 0, 0] - [0, 0, 0.333]) < 1.09  # inside the old link-length bound
    with pytest.raises(pmke.PathError, match=r"leaves the reach of panda at t = \d+\.\d\d s"):
        pmke.config_from_dict(raw)


def test_an_xyz_task_on_the_planar_arm_is_refused(tmp_path):
    raw = {"robot": {"urdf": str(URDF), "task": "xyz", "q_init": [0, 0.327, -0.754]},
           "path": {"type": "line", "direction": [-1.0, 0.0, 0.0], "length": 0.1}, "planner": {"name": "lsv"}}
    with pytest.raises(pmke.RobotError, match="moves its end effector in only 2"):
        pmke.config_from_dict(raw)


@pytest.mark.parametrize("value,needle", [([1.0, 2.0], "give one number or 3"), (-1.0, "each > 0")])
def test_bad_acceleration_limits_are_one_line(value, needle):
    raw = yaml.safe_load((PAPER / "sim1.yaml").read_text())
    raw["robot"].update(urdf=str(URDF), max_acceleration=value)
    with pytest.raises(pmke.ConfigError, match="robot.max_acceleration"):
        pmke.config_from_dict(raw)
    try:
        pmke.config_from_dict(raw)
    except pmke.ConfigError as exc:
        assert needle in str(exc)


SLIDE = """<?xml version="1.0"?>
<robot name="slider">
  <link name="base"/>
  <joint name="slide" type="prismatic"><parent link="base"/><child link="l1"/><axis xyz="1 0 0"/>
    <limit lower="-0.5" upper="0.5" effort="10" velocity="1"/></joint>
  <link name="l1"><inertial><mass value="1"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/>
    </inertial></link>
  <joint name="spin" type="continuous"><parent link="l1"/><child link="l2"/><axis xyz="0 0 1"/>
    <limit effort="10" velocity="3"/></joint>
  <link name="l2"><inertial><mass value="1"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/>
    </inertial></link>
</robot>
"""


def test_inspect_names_the_limits_of_a_prismatic_joint_and_the_urdf_robot_name(tmp_path, cli):
    proc = cli("inspect", _write(tmp_path, SLIDE, "model.urdf"))
    assert proc.returncode == 0, proc.stderr
    lines = {ln.split()[0]: ln for ln in proc.stdout.splitlines() if ln.startswith("  ")}
    assert "[-0.5000, +0.5000]" in lines["slide"] and "continuous" not in lines["slide"]
    assert "continuous" in lines["spin"]
    assert proc.stdout.startswith("slider:")  # the URDF's <robot name>, not the file stem "model"


def test_plots_and_replay_say_a_motion_is_not_valid(result, tmp_path):
    from pmke_viz.plots import make_figures
    from pmke_viz.replay import build_replay
    from pmke_viz.runs import load_runs

    folders = [result("sim3", p).save(tmp_path / p) for p in ("pmke", "lsv")]
    runs = load_runs(folders)
    assert result("sim3", "lsv").status == "singular"
    titles = [ax.get_title() for ax in make_figures(runs)["joints"].axes]
    assert "lsv [NOT VALID: singular]" in titles and "pmke" in titles
    page = tmp_path / "r.html"
    build_replay(runs, ghosts=1, stride=50).write_html(page)
    assert "not valid (singular)" in page.read_text()


def test_the_replay_draws_an_arm_with_mimic_joints_on_the_planner_s_model():
    from pmke_viz.scene import arm_geometry

    robot = pmke.load_robot("panda", locked_joints=[])
    assert arm_geometry(robot).model.nq == robot.model.nq == 8  # the mimic finger has no coordinate of its own
