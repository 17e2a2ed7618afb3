"""The README's run file and Python API do what it says (the front door must not rot)."""

from __future__ import annotations

import re

import yaml

import pmke

from helpers import ROOT

README = (ROOT / "README.md").read_text()


def _block(lang: str) -> str:
    return re.search(rf"```{lang}\n(.*?)```", README, re.S).group(1)


def test_the_readmes_run_file_plans_a_valid_motion_clear_of_its_post():
    cfg = pmke.config_from_dict(yaml.safe_load(_block("yaml")), base=ROOT / "configs" / "paper")
    res = pmke.plan(cfg, "lsv")
    assert res.ok, res.status_reason
    assert res.min_distance > 0.01  # the post is there, and the arm keeps clear of it


def test_the_readmes_python_api_runs_as_written(tmp_path, monkeypatch):
    (tmp_path / "configs").symlink_to(ROOT / "configs")
    monkeypatch.chdir(tmp_path)
    scope: dict = {}
    exec(_block("python"), scope)  # noqa: S102 - the README's own lines
    assert scope["res"].ok and (tmp_path / "runs" / "sim1-pmke" / "result.json").is_file()
    assert scope["table"]["planners"] == ["lsv", "pmke", "global"]
    saved = {p: pmke.load_result(tmp_path / "runs" / "cmp" / "sim1" / p)[0] for p in ("lsv", "pmke", "global")}
    assert all(r["status"] == "ok" for r in saved.values())
    assert saved["global"]["kinetic_energy_integral"] <= saved["pmke"]["kinetic_energy_integral"] * (1 + 1e-9)
