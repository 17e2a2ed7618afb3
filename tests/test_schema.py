"""The run file's JSON Schema (``pmke schema``): a valid draft 2020-12 schema, met by every shipped run file and
broken by the mistakes the loader refuses, checked by an independent validator (the ``jsonschema`` library)."""

from __future__ import annotations

import copy
import json
import re

import jsonschema
import pytest
import yaml

import pmke

from helpers import ROOT, sim1_raw

RUN_FILES = sorted(p for p in (ROOT / "configs").glob("*/*.yaml") if p.parent.name != "sweeps")  # sweeps: own format
_FLOAT = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)[eE][-+]?\d+")


def _yaml12(x):
    """As a YAML 1.2 reader (an editor's language server) reads it: 1e-3 is a number, not PyYAML's string."""
    if isinstance(x, dict):
        return {k: _yaml12(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_yaml12(v) for v in x]
    return float(x) if isinstance(x, str) and _FLOAT.fullmatch(x.strip()) else x


@pytest.fixture(scope="module")
def validator():
    schema = pmke.run_file_schema()
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


@pytest.mark.parametrize("path", RUN_FILES, ids=lambda p: f"{p.parent.name}/{p.stem}")
def test_every_shipped_run_file_meets_the_schema(validator, path):
    errors = [f"{'/'.join(map(str, e.absolute_path))}: {e.message}"[:200]
              for e in validator.iter_errors(_yaml12(yaml.safe_load(path.read_text())))]
    assert not errors, errors


def _broken(change):
    raw = copy.deepcopy(sim1_raw())
    change(raw)
    return raw


BROKEN = {
    "unknown section": lambda r: r.update(plannr={}),
    "unknown robot key": lambda r: r["robot"].update(q_int=[0, 0, 0]),
    "urdf and name": lambda r: r["robot"].update(name="panda"),
    "task not a task": lambda r: r["robot"].update(task="xyzw"),
    "q_init not numbers": lambda r: r["robot"].update(q_init="zero"),
    "a line without its length": lambda r: r["path"].pop("length"),
    "a circle's key on a samples path": lambda r: r.update(path={"type": "samples", "file": "a.csv", "radius": 1.0}),
    "a PMKE setting under LSV": lambda r: r["planner"].update(lsv={"horizon": 3}),
    "a setting of the wrong type": lambda r: r["planner"].update(pmke={"horizon": "six"}),
    "an unknown planner": lambda r: r["planner"].update(name="pmk"),
    "an unknown shape": lambda r: r.update(scene=[{"name": "a", "shape": "cube", "size": [1, 1, 1]}]),
    "a sphere without its radius": lambda r: r.update(scene=[{"name": "a", "shape": "sphere"}]),
    "a free base's key on a word": lambda r: r["robot"].update(base={"type": "free", "mas": 1.0}),
    "a motor parameter misspelt": lambda r: r.update(motors={"torque_constnt": 0.1}),
}


@pytest.mark.parametrize("case", sorted(BROKEN))
def test_what_the_loader_refuses_the_schema_refuses_too(validator, case):
    raw = _broken(BROKEN[case])
    assert not validator.is_valid(raw)
    with pytest.raises(pmke.PmkeError):
        pmke.config_from_dict(raw)


def test_the_schema_describes_each_setting_with_its_unit_and_default():
    pmke_settings = pmke.run_file_schema()["properties"]["planner"]["properties"]["pmke"]["properties"]
    assert "[s]" in pmke_settings["prediction_step"]["description"]
    assert pmke_settings["max_iterations"]["default"] == pmke.PMKESettings().max_iterations
    assert "default" not in pmke_settings["horizon"]  # set by the method: 2 (paper) or 6 (improved)


def test_pmke_schema_prints_it_and_writes_it_whole(tmp_path, cli, one_line_error):
    proc = cli("schema")
    assert proc.returncode == 0 and json.loads(proc.stdout) == pmke.run_file_schema()
    out = tmp_path / "run.schema.json"
    assert cli("schema", "--out", str(out)).returncode == 0
    assert json.loads(out.read_text()) == pmke.run_file_schema()
    one_line_error(cli("schema", "--out", str(tmp_path / "nowhere" / "s.json")), "--out", "nowhere")
    assert not (tmp_path / "nowhere").exists()
