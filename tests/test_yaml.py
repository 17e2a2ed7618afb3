"""Reading run files: the C parser, duplicate keys, the size limit, file names that are not UTF-8."""

from __future__ import annotations

import os

import pytest
import yaml

from pmke.config import yamlio

from helpers import PAPER, URDF

SIM1 = (PAPER / "sim1.yaml").read_text().replace("../../robots/space3dof.urdf", str(URDF))


def test_the_c_parser_is_used_when_pyyaml_has_it():
    if not yaml.__with_libyaml__:
        pytest.skip("this PyYAML was built without libyaml")
    assert issubclass(yamlio._UniqueKeyLoader, yaml.CSafeLoader)


def test_a_repeated_key_is_one_line_naming_it_and_both_lines(tmp_path, cli, one_line_error):
    text = SIM1.replace("  task: xy\n", "  task: xy\n  task: xyz\n")
    (tmp_path / "dup.yaml").write_text(text)
    line = one_line_error(cli("run", str(tmp_path / "dup.yaml"), "--out", str(tmp_path / "out")),
                          "dup.yaml", "key 'task' repeats")
    lines = text.splitlines()
    first, second = (i + 1 for i, t in enumerate(lines) if t.strip().startswith("task:"))
    assert f"line {second}" in line and f"line {first}" in line
    assert not (tmp_path / "out").exists()


def test_a_repeated_top_level_section_is_refused(tmp_path, cli, one_line_error):
    (tmp_path / "dup.yaml").write_text(SIM1 + "path:\n  type: circle\n")
    one_line_error(cli("run", str(tmp_path / "dup.yaml")), "key 'path' repeats")


def test_a_run_file_over_the_size_limit_is_refused_before_parsing(tmp_path, cli, one_line_error):
    big = tmp_path / "big.yaml"
    # long waypoint lists are what make run files big; this one is not even valid YAML past the limit
    big.write_text(SIM1 + "#" * (yamlio.MAX_CONFIG_BYTES + 10) + "\n: [")
    one_line_error(cli("run", str(big)), "big.yaml", "MB limit", "samples file")


@pytest.mark.skipif(os.name == "nt", reason="POSIX file names are bytes")
def test_file_names_that_are_not_utf8_run_and_compare(tmp_path, cli, one_line_error):
    name = os.fsdecode(b"sim\xff.yaml")
    (tmp_path / name).write_text(SIM1)
    run = cli("run", str(tmp_path / name), "--planner", "lsv", "--out", str(tmp_path / "run"))
    assert run.returncode == 0, run.stderr
    comp = cli("compare", str(tmp_path / name), "--planners", "lsv", "--out", str(tmp_path / "cmp"))
    assert comp.returncode == 0, comp.stderr
    assert "sim\ufffd" in comp.stdout and (tmp_path / "cmp" / "sim\ufffd" / "lsv" / "result.json").is_file()
    one_line_error(cli("run", str(tmp_path / os.fsdecode(b"none\xff.yaml"))), "no such config file")


def test_a_settings_type_maps_to_its_run_file_kind_or_says_it_has_none():
    """The planner section reads each setting's kind from the settings class's type hints: a list of numbers is a
    list of numbers (the annotation-string bridge it replaces raised KeyError), an unknown type names itself."""
    from pmke.config.planner_section import _kind, own_settings

    assert _kind("p", "k", list[float]) == "floats" and _kind("p", "k", float | None) == "float"
    assert own_settings("global")["time_limit"].kind == "float" and own_settings("pmke")["horizon"].kind == "int"
    with pytest.raises(TypeError, match="planner p: setting k of type"):
        _kind("p", "k", dict)
