"""Bad input: one line on stderr naming the culprit, exit status 2, no traceback, nothing written."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest
import yaml

from helpers import PAPER, URDF

BASE = yaml.safe_load((PAPER / "sim1.yaml").read_text())
BASE["robot"]["urdf"] = str(URDF)


def write_config(tmp_path: Path, edit=None, text: str | None = None) -> Path:
    path = tmp_path / "run.yaml"
    if text is None:
        cfg = copy.deepcopy(BASE)
        edit(cfg)
        text = yaml.safe_dump(cfg)
    path.write_text(text)
    return path


def _set(section: str, key: str, value):
    def edit(cfg):
        cfg[section][key] = value
    return edit


def _pmke(key: str, value):
    def edit(cfg):
        cfg["planner"]["name"] = "pmke"  # checked when pmke is the planner to run
        cfg["planner"].setdefault("pmke", {})[key] = value
    return edit


def _drop(section: str, key: str):
    def edit(cfg):
        cfg[section].pop(key)
    return edit


CASES = {
    "unknown key with suggestion": (_set("planner", "horizn", 2), ["planner.horizn", "horizon"]),
    "unknown planner key with suggestion": (_pmke("horizn", 2), ["planner.pmke.horizn", "horizon"]),
    "another planner's key, flat": (lambda c: c["planner"].update(name="lsv", horizon=7),
                                    ["planner.horizon", "a setting of pmke", "planner.pmke"]),
    "another planner's key, in a subsection": (lambda c: c["planner"].update(lsv={"horizon": 7}),
                                               ["planner.lsv.horizon", "not a setting of lsv", "planner.pmke.horizon"]),
    "a shared key in a subsection": (_pmke("dt", 0.01), ["planner.pmke.dt", "planner.dt"]),
    "a key of no planner": (_set("planner", "speed", 1), ["planner.speed", "unknown key"]),
    "a subsection that is not a mapping": (lambda c: c["planner"].update(lsv=3), ["planner.lsv", "mapping"]),
    "unknown cost": (_pmke("cost", "kinetic"), ["planner.pmke.cost", "kinetic_energy"]),
    "unknown section": (lambda c: c.update(plannr={}), ["plannr", "planner"]),
    "wrong type": (_set("path", "length", "long"), ["path.length", "number"]),
    "dt zero": (_set("planner", "dt", 0.0), ["planner.dt", "> 0"]),
    "dt negative": (_set("planner", "dt", -0.01), ["planner.dt"]),
    "duration not whole steps": (_set("path", "duration", 10.005), ["path.duration", "whole multiple"]),
    "q_init wrong length": (_set("robot", "q_init", [0.0, 0.3]), ["robot.q_init", "3 joints"]),
    "q_init NaN": (_set("robot", "q_init", [0.0, float("nan"), 0.1]), ["robot.q_init", "finite"]),
    "q_init outside limits": (_set("robot", "q_init", [0.0, 7.0, 0.1]), ["robot.q_init[1]", "limits"]),
    "unknown robot name": (lambda c: (c["robot"].pop("urdf"), c["robot"].update(name="pandaa")), ["pandaa", "panda"]),
    "frame not in model": (_set("robot", "ee_frame", "tool9"), ["tool9", "not in the model"]),
    "unknown task": (_set("robot", "task", "xz"), ["robot.task", "xy"]),
    "zero length path": (_set("path", "length", 0.0), ["path.length", "> 0"]),
    "NaN direction": (_set("path", "direction", [float("nan"), 1.0]), ["path.direction"]),
    "zero direction": (_set("path", "direction", [0.0, 0.0]), ["path.direction", "zero"]),
    "direction wrong size": (_set("path", "direction", [1.0, 0.0, 0.0]), ["path.direction", "2 numbers"]),
    "missing length": (_drop("path", "length"), ["path.length", "required"]),
    "update interval not multiple": (_pmke("update_interval", 0.505), ["planner.pmke.update_interval"]),
    "prediction step not multiple": (_pmke("prediction_step", 1.003), ["planner.pmke.prediction_step"]),
    "prediction step overflowing": (_pmke("prediction_step", 1.797693134862316e306),  # hypothesis found it
                                    ["planner.pmke.prediction_step", "whole multiple"]),
    "horizon zero": (_pmke("horizon", 0), ["planner.pmke.horizon", "between 1 and"]),
    "horizon huge": (_pmke("horizon", 1000000), ["planner.pmke.horizon", "between 1 and 50"]),
    "horizon not integer": (_pmke("horizon", 1.5), ["planner.pmke.horizon", "whole number"]),
    "limit margin half the range": (_pmke("limit_margin", 0.5), ["planner.pmke.limit_margin", "below 0.5"]),
    "limit margin negative": (_pmke("limit_margin", -0.1), ["planner.pmke.limit_margin", "at least 0"]),
    "steering brake above one": (_pmke("steering_brake", 1.5), ["planner.pmke.steering_brake", "at most 1"]),
    "unknown planner": (_set("planner", "name", "pmk"), ["pmk", "pmke"]),
    "missing urdf file": (_set("robot", "urdf", "nowhere.urdf"), ["nowhere.urdf", "no such URDF"]),
}


@pytest.mark.parametrize("case", list(CASES))
def test_config_errors(case, tmp_path, cli, one_line_error):
    edit, needles = CASES[case]
    cfg = write_config(tmp_path, edit)
    out = tmp_path / "out"
    proc = cli("run", str(cfg), "--out", str(out))
    one_line_error(proc, *needles)
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.yaml"]


def test_missing_config_file(tmp_path, cli, one_line_error):
    one_line_error(cli("run", str(tmp_path / "none.yaml")), "none.yaml", "no such config")


def test_yaml_syntax_error(tmp_path, cli, one_line_error):
    cfg = write_config(tmp_path, text="robot: {urdf: x\npath: [1, 2\n")
    one_line_error(cli("run", str(cfg)), "run.yaml", "YAML syntax error", "line")


def test_not_a_mapping(tmp_path, cli, one_line_error):
    cfg = write_config(tmp_path, text="- 1\n- 2\n")
    one_line_error(cli("run", str(cfg)), "run.yaml", "mapping")


def test_malformed_urdf(tmp_path, cli, one_line_error):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'></robot")
    cfg = write_config(tmp_path, _set("robot", "urdf", str(bad)))
    one_line_error(cli("run", str(cfg)), "bad.urdf", "malformed URDF")


def test_urdf_without_movable_joint(tmp_path, cli, one_line_error):
    still = tmp_path / "still.urdf"
    still.write_text("<robot name='still'><link name='a'/><link name='b'/>"
                     "<joint name='j' type='fixed'><parent link='a'/><child link='b'/></joint></robot>")
    cfg = write_config(tmp_path, _set("robot", "urdf", str(still)))
    one_line_error(cli("run", str(cfg)), "still.urdf", "no movable joint")


def test_unknown_planner_on_the_command_line(tmp_path, cli, one_line_error):
    cfg = write_config(tmp_path, lambda c: None)
    out = tmp_path / "out"
    one_line_error(cli("run", str(cfg), "--planner", "lvs", "--out", str(out)), "lvs", "lsv")
    assert not out.exists()


def test_inspect_unknown_robot(cli, one_line_error):
    one_line_error(cli("inspect", "ur55"), "ur55", "ur5")


def test_compare_validates_every_config_before_running(tmp_path, cli, one_line_error):
    bad = write_config(tmp_path, _set("planner", "dt", 0))
    out = tmp_path / "cmp"
    proc = cli("compare", str(PAPER / "sim1.yaml"), str(bad), "--out", str(out))
    one_line_error(proc, "planner.dt")
    assert not out.exists()


def test_relative_urdf_resolves_against_the_config_folder(tmp_path):
    (tmp_path / "arm").mkdir()
    (tmp_path / "arm" / "a.urdf").write_text(URDF.read_text())
    cfg = write_config(tmp_path, _set("robot", "urdf", "arm/a.urdf"))
    import pmke

    assert pmke.load_config(cfg).robot.nv == 3


PATH_CASES = {
    "ragged waypoints": ({"type": "waypoints", "points": [[0.4, 0.1], [0.4]]}, ["path.points", "2 coordinates"]),
    "repeated waypoint": ({"type": "waypoints", "points": [[0.3, 0.1], [0.3, 0.1]]}, ["path.points", "coincide"]),
    "normal wrong size": ({"type": "circle", "radius": 0.05, "center_offset": [-0.05, 0.0], "normal": [0, 1]},
                          ["path.normal", "3 numbers"]),
    "normal empty": ({"type": "circle", "radius": 0.05, "center_offset": [-0.05, 0.0], "normal": []},
                     ["path.normal"]),
    "circle without centre": ({"type": "circle", "radius": 0.05}, ["center_offset", "center_direction"]),
    "circle radius zero": ({"type": "circle", "radius": 0.0, "center_direction": [1.0, 0.0]}, ["path.radius"]),
    "path type missing": ({"length": 0.1}, ["path.type", "required"]),
    "unreachable": ({"type": "line", "direction": [-0.92388, -0.38268], "length": 1.2}, ["reach", "t = 6.23 s"]),
}


@pytest.mark.parametrize("case", list(PATH_CASES))
def test_path_errors(case, tmp_path, cli, one_line_error):
    path, needles = PATH_CASES[case]
    cfg = write_config(tmp_path, lambda c: c.update(path={**path, "duration": 10.0}))
    out = tmp_path / "out"
    one_line_error(cli("run", str(cfg), "--out", str(out)), *needles)
    assert not out.exists()


def test_unreachable_time_is_the_first_sample_beyond_reach():
    """Independent oracle: the timing law and the arm's summed link lengths."""
    import numpy as np

    from pmke.paths.timing import abscissa

    reach = 0.176 + 0.176 + 0.1375
    start, u = np.array([0.467828, -0.000413]), np.array([-0.92388, -0.38268]) / np.hypot(0.92388, 0.38268)
    t = np.arange(1001) * 0.01
    dist = np.linalg.norm(start + abscissa(t, 1.2, 10.0)[0][:, None] * u, axis=1)
    assert t[np.argmax(dist > reach)] == pytest.approx(6.23)


def test_out_keeps_foreign_files_and_refuses_a_file(tmp_path, cli, one_line_error):
    keep = tmp_path / "keep"
    keep.mkdir()
    (keep / "notes.txt").write_text("precious")
    proc = cli("run", str(PAPER / "sim1.yaml"), "--planner", "lsv", "--out", str(keep))
    assert proc.returncode == 0, proc.stderr
    assert (keep / "notes.txt").read_text() == "precious" and (keep / "result.json").is_file()
    afile = tmp_path / "afile"
    afile.write_text("x")
    one_line_error(cli("run", str(PAPER / "sim1.yaml"), "--out", str(afile)), "afile", "not a folder")
    assert afile.read_text() == "x"
    one_line_error(cli("run", str(PAPER / "sim1.yaml"), "--out", "/proc/pmke-out"), "pmke-out")


def test_bad_command_line_arguments_give_one_line(tmp_path, cli, one_line_error):
    one_line_error(cli("bench", "--repeat", "0"), "--repeat", "at least 1")
    one_line_error(cli("run"), "config")
    one_line_error(cli("frobnicate"), "frobnicate")


def test_lsv_runs_are_not_refused_for_pmke_settings(tmp_path, cli, one_line_error):
    import pmke

    cfg = write_config(tmp_path, lambda c: c["planner"].update(name="lsv", dt=0.04))
    loaded = pmke.load_config(cfg)
    assert loaded.dt == 0.04 and loaded.settings("lsv").dt == 0.04
    with pytest.raises(pmke.ConfigError, match="planner.pmke.update_interval"):
        loaded.settings("pmke")  # PMKE's 0.5 s is no multiple of 0.04 s: refused only when PMKE is to run
    one_line_error(cli("run", str(cfg), "--planner", "pmke"), "planner.pmke.update_interval")
    cfgp = write_config(tmp_path, lambda c: c["planner"].update(name="pmke", dt=0.04))
    one_line_error(cli("run", str(cfgp)), "planner.pmke.update_interval")


def test_yaml_11_exponent_numbers_are_numbers(tmp_path):
    import pmke

    cfg = write_config(tmp_path, text=(PAPER / "sim1.yaml").read_text().replace(
        "horizon: 2", "horizon: 2\n    singular_threshold: 1e-2").replace("../../robots", str(URDF.parent)))
    assert pmke.load_config(cfg).settings("pmke_paper").singular_threshold == 0.01


def test_a_joint_locked_twice_is_locked_once():
    import pmke

    assert pmke.load_robot("panda", locked_joints=["panda_finger_joint1", "panda_finger_joint1",
                                                  "panda_finger_joint2"]).nv == 7


def test_a_cost_that_overflows_is_a_status_and_never_infinity_in_json(tmp_path, cli):
    """A torque constant of 1e-200 N m/A: the copper losses overflow. The run says numerical_error, names the
    cost, and result.json (strict JSON) holds null where the number would be."""
    import json

    raw = yaml.safe_load((PAPER / "sim1.yaml").read_text())
    raw["robot"]["urdf"] = str(URDF)
    raw["motors"] = {"torque_constant": 1e-200}
    (tmp_path / "run.yaml").write_text(yaml.safe_dump(raw))
    proc = cli("run", str(tmp_path / "run.yaml"), "--planner", "lsv", "--out", str(tmp_path / "out"))
    assert proc.returncode == 3 and "numerical_error" in proc.stdout and "electrical" in proc.stdout, proc.stdout
    assert "Warning" not in proc.stderr and "Traceback" not in proc.stderr
    text = (tmp_path / "out" / "result.json").read_text()
    data = json.loads(text, parse_constant=lambda c: pytest.fail(f"{c} in result.json"))
    assert data["status"] == "numerical_error" and data["costs"]["electrical"] is None


def test_the_api_refuses_what_the_command_line_refuses(tmp_path):
    import pmke

    cfg = pmke.load_config(PAPER / "sim1.yaml")
    with pytest.raises(pmke.PmkeError, match="planner: expected a planner name"):
        pmke.plan(cfg, planner=["lsv"])
    with pytest.raises(pmke.PmkeError, match="planners: no planner named"):
        pmke.run_compare([cfg], [], out=tmp_path / "out")
    assert not (tmp_path / "out").exists()
