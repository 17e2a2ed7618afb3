"""The Python API takes what a Python user has at hand: numpy values, tuples, paths, mappings, names as text."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import pmke

from helpers import PAPER


@pytest.fixture
def raw(config):
    cfg = config("sim1")
    return {"robot": dict(cfg.data["robot"]), "path": dict(cfg.data["path"]), "planner": {"name": "lsv", "dt": 0.01}}


def test_numpy_values_tuples_and_paths_stand_for_lists_numbers_and_strings(raw, result):
    typed = {
        "robot": {**raw["robot"], "urdf": Path(raw["robot"]["urdf"]), "q_init": np.array(raw["robot"]["q_init"])},
        "path": {**raw["path"], "direction": tuple(raw["path"]["direction"]), "length": np.float64(0.10),
                 "duration": np.int64(10)},
        "planner": {"name": "pmke", "dt": np.float64(0.01), "pmke": {"horizon": np.int64(6)}},
    }
    cfg = pmke.config_from_dict(typed)
    assert cfg.data == pmke.config_from_dict(raw).data
    assert cfg.settings("pmke").horizon == 6 and type(cfg.settings("pmke").horizon) is int
    # the same motion as the shipped file gives
    lsv = pmke.plan(typed, "lsv")
    np.testing.assert_array_equal(lsv.motion.q, result("sim1", "lsv").motion.q)


def test_plan_takes_a_mapping_a_path_or_a_config(raw, config):
    for given in (raw, PAPER / "sim1.yaml", str(PAPER / "sim1.yaml"), config("sim1")):
        assert pmke.plan(given, "lsv").ok


def test_run_compare_takes_planners_as_a_list_or_a_comma_separated_string(config):
    for planners in ("lsv, wpinv", ["lsv", "wpinv"], ("lsv", "wpinv")):
        table = pmke.run_compare([config("sim1")], planners)
        assert table["planners"] == ["lsv", "wpinv"]
    assert pmke.run_compare(config("sim1"), "lsv")["rows"][0]["config"] == "sim1"  # one config needs no list


@pytest.mark.parametrize("call, needle", [
    (lambda: pmke.load_config(None), "load_config: expected the path of a YAML run file"),
    (lambda: pmke.plan(None), "config: expected a Config, a mapping or the path"),
    (lambda: pmke.plan(3.5), "got float"),
    (lambda: pmke.run_compare([PAPER / "sim1.yaml"], 5), "planners: expected a list of names"),
    (lambda: pmke.run_compare([PAPER / "sim1.yaml"], " , "), "planners: no planner named"),
    (lambda: pmke.config_from_dict({"robot": {"name": "panda", "q_init": {"a": 1}}}), "robot.q_init: expected a list"),
])
def test_a_wrong_type_is_a_clear_config_error(call, needle):
    with pytest.raises(pmke.ConfigError, match=needle):
        call()
