"""Outputs land whole: checked before planning, kept when an artifact fails, merged index last, no staging left."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest

import pmke.io.staging
from pmke.planners.wholepath.planner import GlobalOptimum

from helpers import PAPER, ROOT, URDF

SIM1 = (PAPER / "sim1.yaml").read_text().replace("../../robots/space3dof.urdf", str(URDF))


def _no_planning(*_args, **_kwargs):
    raise AssertionError("planning ran although the output could not be written")


@pytest.mark.parametrize("command", ["run", "compare"])
def test_an_unusable_out_is_refused_before_any_planning(tmp_path, cli, one_line_error, monkeypatch, command):
    monkeypatch.setattr(GlobalOptimum, "_plan", _no_planning)
    (tmp_path / "file").write_text("not a folder")
    args = ["--planner", "global"] if command == "run" else ["--planners", "global"]
    for out, needle in ((tmp_path / "file", "not a folder"), (tmp_path / "file" / "below", "is a file")):
        one_line_error(cli(command, str(PAPER / "sim1.yaml"), *args, "--out", str(out)), str(out), needle)


def _missing_mesh_config(tmp_path):
    """The paper's arm with one visual mesh that is not there: it plans, but it cannot be drawn."""
    urdf = URDF.read_text().replace('<geometry><box size="0.08 0.08 0.03"/></geometry>',
                                    '<geometry><mesh filename="meshes/not_here.stl"/></geometry>', 1)
    (tmp_path / "arm.urdf").write_text(urdf)
    (tmp_path / "sim1.yaml").write_text(SIM1.replace(str(URDF), str(tmp_path / "arm.urdf")))
    return tmp_path / "sim1.yaml"


def test_a_missing_mesh_costs_the_replay_only(tmp_path, cli):
    out = tmp_path / "cmp"
    proc = cli("compare", str(_missing_mesh_config(tmp_path)), "--planners", "lsv,wpinv", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    assert "replay not written" in proc.stderr and "not_here.stl" in proc.stderr
    for planner in ("lsv", "wpinv"):
        assert (out / "sim1" / planner / "result.json").is_file()
    table = json.loads((out / "compare.json").read_text())
    assert any("not_here.stl" in p for p in table["artifact_problems"])
    assert (out / "sim1" / "figures" / "energy_integral.png").is_file() and not (out / "sim1" / "replay.html").exists()
    assert "replay not written" in (out / "index.html").read_text()


@pytest.mark.slow  # a heavy run: the slow set (python -m pytest -m slow), which CI runs too
def test_a_merge_that_fails_midway_keeps_the_old_index(tmp_path, cli, monkeypatch):
    out = tmp_path / "cmp"
    assert cli("compare", str(PAPER / "sim1.yaml"), "--planners", "lsv", "--out", str(out)).returncode == 0
    old = {name: (out / name).read_bytes() for name in pmke.io.staging.LAST}
    real = os.replace

    def failing(src, dst):
        if str(dst).endswith("motion.npz"):
            raise OSError(28, "No space left on device")
        real(src, dst)

    monkeypatch.setattr(pmke.io.staging.os, "replace", failing)
    proc = cli("compare", str(PAPER / "sim1.yaml"), "--planners", "lsv,wpinv", "--out", str(out))
    assert proc.returncode == 2 and "No space left" in proc.stderr
    assert {name: (out / name).read_bytes() for name in pmke.io.staging.LAST} == old  # no link to a missing result
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_sigterm_while_writing_removes_the_staging_folder(tmp_path):
    dest = tmp_path / "out"
    code = (
        "import sys, time\nfrom pathlib import Path\nfrom pmke.cli.main import handle_sigterm, Terminated\n"
        "from pmke.io.staging import staged\nhandle_sigterm()\ntry:\n"
        f"    with staged(Path({str(dest)!r})) as tmp:\n"
        "        (tmp / 'half.json').write_text('{')\n        print('ready', flush=True)\n        time.sleep(60)\n"
        "except Terminated:\n    sys.exit(143)\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True, cwd=ROOT)
    assert proc.stdout.readline().strip() == "ready"
    assert [p for p in tmp_path.iterdir() if p.name.startswith(".out.")]
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=20) == 143
    assert list(tmp_path.iterdir()) == []  # no staging folder, and no half-written output


def test_staging_folders_of_killed_runs_are_swept_by_the_next(tmp_path, cli):
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    stale = tmp_path / ".cmp.abc123"
    stale.mkdir()
    (stale / ".pmke-staging").write_text(str(dead.pid))
    live = tmp_path / ".cmp.def456"  # a run still writing: never touched
    live.mkdir()
    (live / ".pmke-staging").write_text(str(os.getpid()))
    other = tmp_path / ".cache.x"  # not pmke's
    other.mkdir()
    time.sleep(0.01)
    assert cli("run", str(PAPER / "sim1.yaml"), "--planner", "lsv", "--out", str(tmp_path / "cmp")).returncode == 0
    assert not stale.exists() and live.exists() and other.exists()
