"""Shared fixtures: the repository's paths and planned results cached per session."""

from __future__ import annotations

from functools import cache
from pathlib import Path

import pytest

import pmke

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "configs" / "paper"
ARMS = ROOT / "configs" / "arms"
URDF = ROOT / "robots" / "space3dof.urdf"


@cache
def config(name: str) -> pmke.Config:
    """A shipped config by short name: sim1..sim4, panda_line, ur5_circle."""
    folder = PAPER if name.startswith("sim") else ARMS
    return pmke.load_config(folder / f"{name}.yaml")


@cache
def result(name: str, planner: str) -> pmke.Result:
    """A planned result, computed once per test session."""
    return pmke.plan(config(name), planner)


@cache
def plain_lsv(name: str) -> pmke.Result:
    """The paper's LSV: the plain pseudoinverse, undamped where it meets a singularity."""
    cfg = config(name)
    plain = pmke.config_from_dict(
        {**{k: cfg.data[k] for k in ("robot", "path")}, "planner": dict(cfg.data["planner"], singular_threshold=1e-4)})
    return pmke.plan(plain, "lsv")


@pytest.fixture
def paper_robot() -> pmke.Robot:
    return pmke.load_robot(str(URDF), ee_frame="ee", task="xy")
