"""Hostile inputs, generated: run files, result folders and samples files mutated at random.

The promise each must keep (README, docs/usage.md): a run that plans exits 0 or 3 with a result.json in
strict JSON; a refused one exits 2 with one line on stderr, no traceback and no result folder. An exception
that is not pmke's own fails the test, since the commands run in this process.
"""

from __future__ import annotations

import copy
import json
import math
import tempfile
from pathlib import Path

import numpy as np
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from helpers import PAPER, URDF

SIM1 = yaml.safe_load((PAPER / "sim1.yaml").read_text())
SIM1["robot"]["urdf"] = str(URDF)
SIM1["path"]["duration"] = 1.0  # short runs: the verdicts, not the motions, are under test
SIM1["path"]["length"] = 0.05

HOSTILE = st.one_of(
    st.none(), st.booleans(), st.sampled_from([0, -1, 1e300, -1e-300, math.nan, math.inf, -math.inf]),
    st.integers(-10**6, 10**6), st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=12),
    st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=8), st.dictionaries(st.text(max_size=5),
                                                                                          st.integers(), max_size=2),
)
SETTINGS = settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


def _leaves(raw: dict, prefix: tuple = ()) -> list[tuple]:
    """The dotted places of a run file where a value sits (sections and their keys)."""
    out = []
    for key, value in raw.items():
        out.append((*prefix, key))
        if isinstance(value, dict):
            out += _leaves(value, (*prefix, key))
    return out


PLACES = _leaves(SIM1) + [("robot", "base"), ("robot", "collision"), ("motors",), ("scene",), ("path", "points"),
                           ("planner", "lsv", "corrections"), ("robot", "max_acceleration")]


def _put(raw: dict, place: tuple, value) -> dict:
    out = copy.deepcopy(raw)
    node = out
    for key in place[:-1]:
        node = node.setdefault(key, {}) if isinstance(node.get(key, {}), dict) else {}
    node[place[-1]] = value
    return out


def _keeps_the_promise(proc, out: Path) -> None:
    assert "Traceback" not in proc.stderr, proc.stderr
    if proc.returncode == 2:
        assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
        assert not out.exists()
    else:
        assert proc.returncode in (0, 3), (proc.returncode, proc.stderr)
        json.loads((out / "result.json").read_text(), parse_constant=lambda c: (_ for _ in ()).throw(
            AssertionError(f"{c} in result.json")))


@SETTINGS
@given(place=st.sampled_from(PLACES), value=HOSTILE)
def test_a_run_file_with_any_value_anywhere_plans_or_is_refused_in_one_line(cli, place, value):
    folder = Path(tempfile.mkdtemp())
    (folder / "run.yaml").write_text(yaml.safe_dump(_put(SIM1, place, value)))
    out = folder / "out"
    _keeps_the_promise(cli("run", str(folder / "run.yaml"), "--planner", "lsv", "--out", str(out)), out)


def _result_folder() -> Path:
    folder = Path(tempfile.mkdtemp()) / "good"
    raw = copy.deepcopy(SIM1)
    raw["path"] = yaml.safe_load((PAPER / "sim1.yaml").read_text())["path"]  # a valid motion to tamper with
    (folder.parent / "run.yaml").write_text(yaml.safe_dump(raw))
    from pmke.cli.main import main

    assert main(["run", str(folder.parent / "run.yaml"), "--planner", "lsv", "--out", str(folder)]) in (0, None)
    return folder


GOOD = None
ARRAY_DAMAGE = st.one_of(
    st.just(None), st.just(np.zeros(0)), st.just(np.zeros((2, 2))), st.just(np.array(["a", "b"])),
    st.just(np.full((1001, 3), np.nan)), st.just(np.zeros((1001, 7))), st.just(np.arange(1001.0)[::-1].copy()),
    st.just(np.zeros((3, 1001))), st.just(np.array(5.0)))


@SETTINGS
@given(key=st.sampled_from(["t", "q", "qd", "x", "base"]), damage=ARRAY_DAMAGE,
       meta_key=st.sampled_from([None, "status", "config", "planner", "schema"]), meta_value=HOSTILE)
def test_a_tampered_result_folder_exports_or_is_named_damaged_in_one_line(cli, key, damage, meta_key, meta_value):
    global GOOD
    GOOD = GOOD or _result_folder()
    folder = Path(tempfile.mkdtemp()) / "run"
    folder.mkdir()
    with np.load(GOOD / "motion.npz") as z:
        arrays = {k: z[k] for k in z.files}
    if damage is None:
        arrays.pop(key, None)
    else:
        arrays[key] = damage
    np.savez(folder / "motion.npz", **arrays)
    meta = json.loads((GOOD / "result.json").read_text())
    if meta_key is not None:
        meta[meta_key] = meta_value
    (folder / "result.json").write_text(json.dumps(meta))
    target = folder / "t.csv"
    proc = cli("export", str(folder), "--out", str(target), "--allow-invalid")
    assert "Traceback" not in proc.stderr
    assert proc.returncode in (0, 2), proc.stderr
    if proc.returncode == 2:
        assert len(proc.stderr.strip().splitlines()) == 1 and not target.exists()
    else:
        header, *rows = target.read_text().splitlines()
        assert rows and all(len(r.split(",")) == len(header.split(",")) for r in rows)


@SETTINGS
@given(lines=st.lists(st.lists(st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr), st.text(
    alphabet="0123456789.-eE,nai ", max_size=8)), min_size=1, max_size=4).map(",".join), max_size=6),
    header=st.sampled_from(["t,x,y", "t,x", "x,y,t", "\ufefft,x,y", "t,x,y,z", ""]))
def test_a_samples_file_of_any_text_plans_or_is_refused_in_one_line(cli, lines, header):
    folder = Path(tempfile.mkdtemp())
    x0, y0 = 1.2, 0.0  # not the arm's start in general: the start check is one of the refusals
    (folder / "p.csv").write_text("\n".join([header, f"0,{x0},{y0}", *lines]) + "\n")
    raw = copy.deepcopy(SIM1)
    raw["path"] = {"type": "samples", "file": "p.csv", "relative": True}
    (folder / "run.yaml").write_text(yaml.safe_dump(raw))
    out = folder / "out"
    _keeps_the_promise(cli("run", str(folder / "run.yaml"), "--planner", "lsv", "--out", str(out)), out)


SWEEP = {"configs": [str(PAPER / "sim1.yaml")], "planners": ["lsv", "pmke"], "baseline": "lsv",
         "grid": {"planner.pmke.horizon": [2, 4]},
         "samples": {"count": 2, "seed": 1, "keys": {"path.duration": {"uniform": [8.0, 12.0]}}}}
SWEEP_PLACES = _leaves(SWEEP) + [("grid", "planner.dt"), ("samples", "keys", "robot.q_init"), ("family",),
                                 ("grid", "path.length"), ("cost",)]


@SETTINGS
@given(place=st.sampled_from(SWEEP_PLACES), value=HOSTILE)
def test_a_sweep_file_with_any_value_anywhere_loads_or_is_refused_in_one_line(place, value):
    """The sweep file's border (pmke sweep reads it first, before any cluster or folder): a Sweep whose tasks
    expand, or a SweepError naming the file."""
    import pmke

    folder = Path(tempfile.mkdtemp())
    (folder / "s.yaml").write_text(yaml.safe_dump(_put(SWEEP, place, value)))
    try:
        sweep = pmke.load_sweep(folder / "s.yaml")
    except pmke.PmkeError as exc:
        assert str(folder / "s.yaml") in str(exc) and "\n" not in str(exc)
        return
    assert sweep.tasks()


API_HOSTILE = [None, 3, -1.0, math.nan, "x", [], ["lsv"], {}, {"a": 1}, True, b"x", object()]


def _api_calls(cfg, run: Path) -> dict:
    import pmke

    return {
        "load_config": lambda v: pmke.load_config(v), "config_from_dict": lambda v: pmke.config_from_dict(v),
        "load_robot": lambda v: pmke.load_robot(v), "plan.config": lambda v: pmke.plan(v, "lsv"),
        "plan.planner": lambda v: pmke.plan(cfg, v), "plan.progress": lambda v: pmke.plan(cfg, "lsv", v),
        "run_compare.configs": lambda v: pmke.run_compare(v, ["lsv"]),
        "run_compare.planners": lambda v: pmke.run_compare([cfg], v),
        "run_compare.out": lambda v: pmke.run_compare([cfg], ["lsv"], out=v),
        "run_compare.cost": lambda v: pmke.run_compare([cfg], ["lsv"], cost=v),
        "export.run": lambda v: pmke.export(v), "export.format": lambda v: pmke.export(run, v),
        "export.out": lambda v: pmke.export(run, "csv", v), "export.rate": lambda v: pmke.export(run, "csv", None, v),
        "load_result": lambda v: pmke.load_result(v), "make_planner": lambda v: pmke.make_planner(v),
        "get_cost": lambda v: pmke.get_cost(v), "load_sweep": lambda v: pmke.load_sweep(v),
    }


def test_every_api_entry_takes_any_argument_or_raises_pmkes_own_error(tmp_path, monkeypatch):
    """18 entries x 12 values of the wrong kind: a result, or a PmkeError (the CLI's exit 2), never TypeError."""
    import pmke

    monkeypatch.chdir(tmp_path)  # "x" is a valid folder name: what it writes stays in the test's folder

    raw = copy.deepcopy(SIM1)
    raw["path"] = yaml.safe_load((PAPER / "sim1.yaml").read_text())["path"]
    cfg = pmke.config_from_dict(raw)
    run = pmke.plan(cfg, "lsv").save(tmp_path / "run")
    wrong = []
    for name, call in _api_calls(cfg, run).items():
        for value in API_HOSTILE:
            try:
                call(value)
            except pmke.PmkeError:
                pass
            except Exception as exc:  # noqa: BLE001 - what the test is looking for
                wrong.append(f"{name}({value!r}): {type(exc).__name__}: {exc}"[:160])
    assert not wrong, "\n".join(wrong)
