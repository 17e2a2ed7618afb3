"""Shared fixtures: the repository's paths, planned results cached per session, the CLI in-process."""

from __future__ import annotations

import io
import os
from contextlib import redirect_stderr, redirect_stdout
from dataclasses import dataclass
from functools import cache
from pathlib import Path

# Two xdist workers on small machines: one BLAS thread each, set before numpy loads. With
# OpenBLAS's default (a thread per core in every worker) the batched small-matrix algebra of
# the whole-path solver oversubscribes the cores and the suite runs more than twice as long.
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import pytest  # noqa: E402

import pmke  # noqa: E402
from pmke.cli.main import main  # noqa: E402
from pmke.planners import clock  # noqa: E402

from helpers import ARMS, PAPER, URDF  # noqa: E402


@pytest.fixture(autouse=True)
def planners_clock_stands_still(monkeypatch):
    """No verdict depends on the machine's speed: the planners' time limits read a clock that never moves
    (GLOBAL then runs its whole search however loaded the machine). The tests of ``time_limit`` itself
    install one that advances per read (``helpers.clock_budget``)."""
    monkeypatch.setattr(clock, "now", lambda: 0.0)


@cache
def _config(name: str) -> pmke.Config:
    folder = PAPER if name.startswith("sim") else ARMS
    return pmke.load_config(folder / f"{name}.yaml")


@cache
def _result(name: str, planner: str) -> pmke.Result:
    return pmke.plan(_config(name), planner)


@cache
def _plain_lsv(name: str) -> pmke.Result:
    cfg = _config(name)
    plain = pmke.config_from_dict({"robot": dict(cfg.data["robot"], max_acceleration=1e9), "path": cfg.data["path"],
                                   "planner": {"dt": cfg.dt, "lsv": {"singular_threshold": 1e-4}}})
    return pmke.plan(plain, "lsv")


@pytest.fixture(scope="session")
def config():
    """``config(name)``: a shipped config by short name (sim1..sim4, panda_line, ur5_circle, ...)."""
    return _config


@pytest.fixture(scope="session")
def result():
    """``result(name, planner)``: a planned result, computed once per test session."""
    return _result


@pytest.fixture(scope="session")
def plain_lsv():
    """``plain_lsv(name)``: the paper's LSV, the plain pseudoinverse, undamped where it meets a singularity
    and with no acceleration limit (the paper gives none), so it crosses the singularity as the paper's did."""
    return _plain_lsv


@pytest.fixture
def paper_robot() -> pmke.Robot:
    return pmke.load_robot(str(URDF), ee_frame="ee", task="xy")


@dataclass
class CliRun:
    """What a command run in-process gave: exit status and the text it printed."""

    returncode: int
    stdout: str
    stderr: str


def _run_cli(*args: str, cwd: Path | None = None) -> CliRun:
    out, err, old = io.StringIO(), io.StringIO(), os.getcwd()
    try:
        if cwd is not None:
            os.chdir(cwd)
        with redirect_stdout(out), redirect_stderr(err):
            try:
                code = main(list(args))
            except SystemExit as exc:  # argparse's --help and usage errors
                code = exc.code if isinstance(exc.code, int) else 0
    finally:
        os.chdir(old)
    return CliRun(code, out.getvalue(), err.getvalue())


@pytest.fixture
def cli():
    """``cli(*args, cwd=None)``: run the ``pmke`` command in this process (as ``pmke.cli.main``)."""
    return _run_cli


def _one_line_error(proc: CliRun, *needles: str) -> str:
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    for needle in needles:
        assert needle in lines[0], lines[0]
    return lines[0]


@pytest.fixture
def one_line_error():
    """``one_line_error(proc, *needles)``: exit 2, one line on stderr containing every needle; returns it."""
    return _one_line_error
