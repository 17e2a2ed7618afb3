"""``pmke sweep`` and ``pmke tune`` on a real Dask cluster of worker processes.

The oracle for a row is a direct :func:`pmke.plan` call in this process with the same
values; the table must hold every task exactly once whatever happens to the workers.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
import yaml

import pmke
from pmke.sweep import load_sweep, run_sweep, sweep_from_dict
from pmke.sweep.tune import tune

from helpers import ROOT

PAPER = ROOT / "configs" / "paper"


@pytest.fixture(scope="module")
def cluster():
    from dask.distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                      silence_logs=50) as c:
        yield c


def _sweep(tmp_path: Path, body: dict) -> Path:
    path = tmp_path / "sweep.yaml"
    path.write_text(yaml.safe_dump(body))
    return path


def _plan(name: str, planner: str, settings: dict) -> pmke.Result:
    raw = yaml.safe_load((PAPER / f"{name}.yaml").read_text())
    raw["planner"] = {**raw.get("planner", {}), "name": planner,
                      planner: {**(raw.get("planner", {}).get(planner) or {}), **settings}}
    return pmke.plan(pmke.config_from_dict(raw, base=PAPER), planner)


def test_rows_equal_direct_plans_and_a_failing_task_is_an_error_row(tmp_path, cluster):
    # 0.375 s is whole IK steps of 0.025 s but not of 0.01 s: the two fail only together, an error row
    body = {"configs": [str(PAPER / "sim1.yaml")], "planners": ["lsv", "pmke_paper"],
            "grid": {"planner.pmke_paper.update_interval": [0.5, 0.375], "planner.dt": [0.01, 0.025]}}
    run = run_sweep(_sweep(tmp_path, body), tmp_path / "out", scheduler=cluster.scheduler_address, keep_motions=True)
    rows = pd.read_parquet(tmp_path / "out" / "results.parquet")
    assert len(rows) == run.tasks == 6 and rows["task_id"].is_unique
    for _, r in rows[rows["status"] == "ok"].iterrows():  # --keep-motions: each valid run's result folder
        meta, arrays = pmke.load_result(tmp_path / "out" / "motions" / r["task_id"])
        assert meta["planner"] == r["planner"] and meta["kinetic_energy_integral"] == r["cost.kinetic_energy"]
    odd = rows[rows["planner.pmke_paper.update_interval"] == 0.375]
    bad = odd[odd["planner.dt"] == 0.01]
    assert list(bad["status"]) == ["error"] and "whole multiple" in bad["message"].iloc[0]
    assert list(odd[odd["planner.dt"] == 0.025]["status"]) == ["ok"]
    for _, r in rows[(rows["status"] != "error") & (rows["planner.dt"] == 0.01)].iterrows():
        settings = {} if r["planner"] == "lsv" else {"update_interval": 0.5}
        direct = _plan("sim1", r["planner"], settings)
        assert r["status"] == direct.status == "ok"
        assert r["cost.kinetic_energy"] == pytest.approx(direct.kinetic_energy_integral, rel=1e-9)
        assert r["cost.torque"] == pytest.approx(direct.costs["torque"], rel=1e-9)
        assert r["max_tracking_error"] == pytest.approx(direct.max_tracking_error, rel=1e-6, abs=1e-12)
    assert run.errors == 1 and run.skipped == 0


def test_planner_keys_multiply_only_their_planner_and_samples_repeat():
    body = {"configs": [str(PAPER / "sim1.yaml"), str(PAPER / "sim2.yaml")], "planners": ["lsv", "pmke"],
            "grid": {"planner.pmke.horizon": [2, 4, 6]},
            "samples": {"count": 2, "seed": 3, "keys": {"path.duration": {"uniform": [8, 12]},
                                                       "robot.q_init": {"perturb": 0.05}}}}
    tasks = sweep_from_dict(body).tasks()
    assert len(tasks) == 2 * 2 * (1 + 3)  # configs x samples x (LSV once + PMKE per horizon)
    assert all("planner.pmke.horizon" not in t.params for t in tasks if t.planner == "lsv")
    again = sweep_from_dict(body).tasks()
    assert [t.task_id for t in again] == [t.task_id for t in tasks]
    q0 = yaml.safe_load((PAPER / "sim1.yaml").read_text())["robot"]["q_init"]
    for t in tasks:
        assert 8 <= t.params["path.duration"] <= 12 and t.raw["path"]["duration"] == t.params["path.duration"]
        if t.config == "sim1":
            assert max(abs(a - b) for a, b in zip(t.params["robot.q_init"], q0, strict=True)) <= 0.05


def test_a_family_gives_reachable_paths_and_the_same_ones_for_a_seed():
    body = {"family": {"robot": "panda", "count": 3, "seed": 2, "size": [0.05, 0.1],
                       "q_center": [0.0, -0.785398, 0.0, -2.35619, 0.0, 1.5707, 0.785398]},
            "planners": ["lsv"]}
    first, second = sweep_from_dict(body).tasks(), sweep_from_dict(body).tasks()
    assert [t.config for t in first] == ["family-0000", "family-0001", "family-0002"]
    assert [t.raw for t in first] == [t.raw for t in second]
    for t in first:
        pmke.config_from_dict(t.raw)  # reachable: this would raise a PathError
        assert 0.05 <= t.raw["path"].get("length", 3 * t.raw["path"].get("radius", 0)) <= 0.1 + 1e-12


@pytest.mark.slow  # a heavy run: the slow set (python -m pytest -m slow), which CI runs too
def test_a_killed_worker_leaves_every_task_in_the_table_exactly_once(tmp_path, cluster):
    from dask.distributed import Client

    body = {"configs": [str(PAPER / "sim1.yaml"), str(PAPER / "sim2.yaml")], "planners": ["lsv", "pmke"],
            "grid": {"planner.pmke.update_interval": [0.5, 1.0]}}
    with Client(cluster) as client:
        pids = list(client.run(os.getpid).values())

    class KillOnce:
        killed: list[int] = []

        def start(self, total, already, dashboard):
            pass

        def update(self, row):
            if not self.killed:  # a worker is mid-task now: the other one just finished
                for pid in pids:
                    os.kill(pid, signal.SIGKILL)
                    self.killed.append(pid)
                    break

        def close(self):
            pass

    progress = KillOnce()
    run = run_sweep(_sweep(tmp_path, body), tmp_path / "out", scheduler=cluster.scheduler_address,
                    progress=progress)
    rows = pd.read_parquet(tmp_path / "out" / "results.parquet")
    assert progress.killed
    assert sorted(rows["task_id"]) == sorted(t.task_id for t in load_sweep(tmp_path / "sweep.yaml").tasks())
    assert rows["task_id"].is_unique and set(rows["status"]) == {"ok"} and run.ran == len(rows) == 6


@pytest.mark.slow  # a heavy run: the slow set (python -m pytest -m slow), which CI runs too
def test_interrupt_then_resume_runs_each_task_once(tmp_path, cli, monkeypatch):
    """Ctrl-C after the third finished task (raised where the progress bar counts it, as the signal's
    KeyboardInterrupt would be): exit 130 with exactly those three rows kept; the same command then runs the
    rest, each task once. The moment of the interrupt is a count of tasks, not a time."""
    from pmke.cli import sweep as cli_sweep

    body = {"configs": [str(PAPER / "sim1.yaml"), str(PAPER / "sim2.yaml")], "planners": ["lsv", "pmke"],
            "grid": {"planner.pmke.prediction_step": [0.5, 1.0], "planner.pmke.update_interval": [0.5, 1.0, 2.0]}}
    sweep, out = _sweep(tmp_path, body), tmp_path / "out"
    counted = cli_sweep._Bar.update

    def ctrl_c_at_the_third(bar, row):
        counted(bar, row)
        if bar.bar.n == 3:
            raise KeyboardInterrupt

    with monkeypatch.context() as m:
        m.setattr(cli_sweep._Bar, "update", ctrl_c_at_the_third)
        interrupted = cli("sweep", str(sweep), "--out", str(out), "--workers", "1")
    assert interrupted.returncode == 130, interrupted.stderr
    assert "pmke: interrupted" in interrupted.stderr
    first = pd.read_parquet(out / "results.parquet")
    total = len(load_sweep(sweep).tasks())
    assert len(first) == 3 < total and first["task_id"].is_unique
    again = cli("sweep", str(sweep), "--out", str(out), "--workers", "1")
    assert again.returncode == 0, again.stderr
    assert f"3 of {total} tasks already in the table" in again.stderr
    rows = pd.read_parquet(out / "results.parquet")
    assert len(rows) == total and rows["task_id"].is_unique and set(rows["status"]) == {"ok"}
    assert (out / "summary.md").is_file() and (out / "figures" / "ratios.png").is_file()


def test_a_second_sweep_cannot_write_the_same_table(tmp_path):
    from filelock import FileLock

    out = tmp_path / "out"
    out.mkdir()
    with FileLock(str(out / ".sweep.lock")):
        with pytest.raises(pmke.PmkeError, match="another pmke sweep is writing"):
            run_sweep(_sweep(tmp_path, {"configs": [str(PAPER / "sim1.yaml")], "planners": ["lsv"]}), out)


MALFORMED = {
    "unknown key": ({"configs": "c.yaml", "planer": ["lsv"]}, ["planer", "unknown key", "planners"]),
    "empty grid": ({"configs": "c.yaml", "grid": {"planner.pmke.horizon": []}}, ["grid.planner.pmke.horizon",
                                                                               "non-empty"]),
    "bad dotted name": ({"configs": "c.yaml", "grid": {"planner.pmke.horizn": [2]}}, ["grid.planner.pmke.horizn",
                                                                                    "horizon"]),
    "not a section": ({"configs": "c.yaml", "grid": {"robots.q_init": [[0]]}}, ["grid.robots.q_init"]),
    "wrong type": ({"configs": "c.yaml", "grid": {"planner.pmke.horizon": [2, "four"]}},
                   ["grid.planner.pmke.horizon[1]", "whole number"]),
    "unknown planner": ({"configs": "c.yaml", "planners": ["lsv", "pmkee"]}, ["planners", "pmke"]),
    "no such config": ({"configs": "missing.yaml"}, ["configs", "missing.yaml"]),
    "bad sample": ({"configs": "c.yaml", "samples": {"count": 2, "keys": {"path.duration": {"normal": 1}}}},
                   ["samples.keys.path.duration", "uniform"]),
    "no grid keys": ({"configs": "c.yaml", "grid": {}}, ["grid", "at least one"]),
    "not a choice": ({"configs": "c.yaml", "grid": {"robot.task": ["xyzz"]}}, ["grid.robot.task[0]", "'xyz'"]),
    "a sweep file as config": ({"configs": str(ROOT / "configs" / "sweeps" / "paper_window.yaml")},
                               ["paper_window.yaml", "unknown section"]),
    "key of no swept planner": ({"configs": "c.yaml", "planners": ["lsv"], "grid": {"planner.pmke.horizon": [2]}},
                                ["planner.pmke.horizon", "not one of the sweep's planners"]),
    "baseline multiplied": ({"configs": "c.yaml", "planners": ["pmke", "lsv"],
                             "grid": {"planner.pmke.horizon": [2, 4]}}, ["baseline", "planner.pmke.horizon"]),
    "a list for the cost": ({"configs": "c.yaml", "cost": []}, ["cost", "unknown cost"]),  # found by test_hostile
    # values no config could accept, checked as a run file's before any task runs
    "negative horizon": ({"configs": "c.yaml", "planners": ["lsv", "pmke"], "grid": {"planner.pmke.horizon": [4, -1]}},
                         ["grid.planner.pmke.horizon[1]", "-1", "refused by every base config", "horizon"]),
    "zero dt": ({"configs": "c.yaml", "grid": {"planner.dt": [0.01, 0.0]}}, ["grid.planner.dt[1]", "planner.dt"]),
    "negative duration range": ({"configs": "c.yaml", "samples": {"count": 2, "keys": {
        "path.duration": {"uniform": [-2.0, 5.0]}}}}, ["samples.keys.path.duration.uniform[0]", "path.duration",
                                                      "must be > 0"]),
    "10^8 combinations": ({"configs": "c.yaml", "planners": ["lsv", "wpinv"], "grid": {
        "planner.wpinv.corrections": list(range(1, 11)),
        "planner.wpinv.singular_threshold": [1e-3 * (i + 1) for i in range(10)],
        "path.length": [0.1 * (i + 1) for i in range(10)], "path.duration": [float(d) for d in range(5, 15)],
        "robot.q_init": [[0.1 * i, 0.5, 0.5] for i in range(10)], "path.direction": [[1.0, 0.1 * i] for i in range(10)],
        "planner.dt": [0.01 * (i + 1) for i in range(10)], "path.turns": [1.0 + i for i in range(10)]}},
        ["200,000,000 tasks", "--max-tasks"]),
}


@pytest.mark.parametrize("case", list(MALFORMED))
def test_malformed_sweep_files_are_one_line_and_nothing_is_written(case, tmp_path, cli, one_line_error):
    body, needles = MALFORMED[case]
    raw = yaml.safe_load((PAPER / "sim1.yaml").read_text())
    raw["robot"]["urdf"] = str(ROOT / "robots" / "space3dof.urdf")
    (tmp_path / "c.yaml").write_text(yaml.safe_dump(raw))
    sweep = _sweep(tmp_path, body)
    one_line_error(cli("sweep", str(sweep), "--out", str(tmp_path / "out")), str(sweep), *needles)
    assert not (tmp_path / "out").exists()


def test_an_address_that_is_no_scheduler_is_one_line_and_nothing_is_written(tmp_path, cli, one_line_error):
    sweep = _sweep(tmp_path, {"configs": [str(PAPER / "sim1.yaml")], "planners": ["lsv"]})
    one_line_error(cli("sweep", str(sweep), "--out", str(tmp_path / "out"), "--scheduler", "notaurl"),
                   "--scheduler notaurl", "cannot reach")
    assert not (tmp_path / "out").exists()


def test_list_keys_and_uniform_durations_sweep_and_summarise(tmp_path, cluster):
    from pmke.sweep.summary import write_summary
    from pmke_viz.sweepplots import write_sweep_figures

    q0 = [0.0, 0.327, -0.754]
    body = {"configs": [str(PAPER / "sim1.yaml")], "planners": ["lsv"],
            "grid": {"robot.q_init": [q0, [0.0, 0.33, -0.75]]},
            "samples": {"count": 2, "seed": 4, "keys": {"path.duration": {"uniform": [8, 12]}}}}
    run = run_sweep(_sweep(tmp_path, body), tmp_path / "out", scheduler=cluster.scheduler_address)
    assert set(run.rows["status"]) == {"ok"} and len(run.rows) == 4  # durations on the dt grid
    assert all(abs(d * 100 - round(d * 100)) < 1e-6 for d in run.rows["path.duration"])
    figures = write_sweep_figures(tmp_path / "out", run.rows, run.meta)
    text = write_summary(tmp_path / "out", run.rows, run.meta, figures).read_text()
    assert "4 of 4 tasks" in text and "figures/ratios.png" in text


@pytest.mark.slow  # a heavy run: the slow set (python -m pytest -m slow), which CI runs too
def test_a_scheduler_and_a_worker_started_apart_are_reached_by_address(tmp_path, cli):
    dask = Path(sys.executable).parent / "dask"
    file = tmp_path / "scheduler.json"
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    scheduler = subprocess.Popen([str(dask), "scheduler", "--scheduler-file", str(file), "--port", "0",
                                  "--no-dashboard"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    worker = None
    try:
        for _ in range(600):  # a budget of polls against a hang; the verdict is on the rows
            if file.is_file() or scheduler.poll() is not None:
                break
            time.sleep(0.1)
        assert file.is_file(), f"the scheduler wrote no {file.name} (exit status {scheduler.poll()})"
        worker = subprocess.Popen([str(dask), "worker", "--scheduler-file", str(file), "--nthreads", "1",
                                   "--no-dashboard"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
        address = json.loads(file.read_text())["address"]
        sweep = _sweep(tmp_path, {"configs": [str(PAPER / "sim1.yaml")], "planners": ["lsv", "pmke_paper"]})
        proc = cli("sweep", str(sweep), "--out", str(tmp_path / "out"), "--scheduler", address)
        assert proc.returncode == 0, proc.stderr
        rows = pd.read_parquet(tmp_path / "out" / "results.parquet")
        assert sorted(rows["planner"]) == ["lsv", "pmke_paper"] and set(rows["status"]) == {"ok"}
        direct = _plan("sim1", "pmke_paper", {})
        got = rows.loc[rows["planner"] == "pmke_paper", "cost.kinetic_energy"].iloc[0]
        assert got == pytest.approx(direct.kinetic_energy_integral, rel=1e-9)
    finally:
        for p in (worker, scheduler):
            if p is not None:
                p.terminate()
                p.wait(timeout=30)


@pytest.mark.slow  # a heavy run: the slow set (python -m pytest -m slow), which CI runs too
def test_tune_picks_the_least_energy_setting_and_writes_a_config_that_reproduces_it(tmp_path, cluster):
    ranges = {"prediction_step": [0.5, 1.0], "horizon": [2], "update_interval": [0.5]}
    t = tune(PAPER / "sim1.yaml", tmp_path / "out", ranges, with_global=False, scheduler=cluster.scheduler_address)
    direct = {dT: _plan("sim1", "pmke", {"prediction_step": dT, "horizon": 2, "update_interval": 0.5})
              for dT in ranges["prediction_step"]}
    best = min(direct, key=lambda dT: direct[dT].kinetic_energy_integral)
    assert t.settings == {"prediction_step": best, "horizon": 2, "update_interval": 0.5}
    assert t.energy == pytest.approx(direct[best].kinetic_energy_integral, rel=1e-9)
    paper = _plan("sim1", "pmke_paper", {}).kinetic_energy_integral
    assert t.references["pmke_paper"] == pytest.approx(t.energy / paper - 1, rel=1e-9)
    again = pmke.plan(pmke.load_config(t.config), "pmke")
    assert again.kinetic_energy_integral == pytest.approx(t.energy, rel=1e-9)
    # Narrower ranges into the same folder: its tasks are in the table already, and only they count.
    other = 1.0 if best == 0.5 else 0.5
    narrow = tune(PAPER / "sim1.yaml", tmp_path / "out", {**ranges, "prediction_step": [other]}, with_global=False,
                  scheduler=cluster.scheduler_address)
    assert narrow.settings["prediction_step"] == other and narrow.run.ran == 0
    assert sorted(narrow.run.rows["planner"]) == ["pmke", "pmke_paper", "wpinv"]  # this tune's tasks only


@pytest.mark.slow  # a heavy run: the slow set (python -m pytest -m slow), which CI runs too
def test_tune_on_several_paths_ranks_by_the_median_ratio_to_each_paths_best(tmp_path, cluster):
    sweep = _sweep(tmp_path, {"configs": [str(PAPER / "sim1.yaml"), str(PAPER / "sim2.yaml")]})
    ranges = {"prediction_step": [0.5, 1.0], "horizon": [2], "update_interval": [0.5]}
    t = tune(sweep, tmp_path / "out", ranges, with_global=False, scheduler=cluster.scheduler_address)
    cost = {(s, dT): _plan(s, "pmke", {"prediction_step": dT, "horizon": 2, "update_interval": 0.5})
            .kinetic_energy_integral for s in ("sim1", "sim2") for dT in (0.5, 1.0)}
    score = {dT: sorted(cost[s, dT] / min(cost[s, 0.5], cost[s, 1.0]) for s in ("sim1", "sim2")) for dT in (0.5, 1.0)}
    best = min(score, key=lambda dT: sum(score[dT]) / 2)  # the median of two is their mean
    assert t.settings["prediction_step"] == best and t.paths == 2
    assert yaml.safe_load(t.config.read_text()) == {"planner": {"pmke": t.settings}}


def test_max_tasks_caps_a_sweep_in_the_cli_and_the_api(tmp_path, cli, one_line_error):
    sweep = _sweep(tmp_path, {"configs": [str(PAPER / "sim1.yaml")], "planners": ["lsv", "wpinv"],
                              "grid": {"planner.dt": [0.01, 0.02]}})
    one_line_error(cli("sweep", str(sweep), "--out", str(tmp_path / "out"), "--max-tasks", "3"),
                   "4 tasks, more than 3")
    assert not (tmp_path / "out").exists()
    with pytest.raises(pmke.PmkeError, match="4 tasks, more than 3"):
        run_sweep(sweep, tmp_path / "out", max_tasks=3)


@pytest.mark.parametrize("bad", [{"configs": ["c.yaml"]}, ["sweep.yaml"], 3])
def test_run_sweep_refuses_what_is_not_a_sweep_with_pmkes_own_error(tmp_path, bad):
    with pytest.raises(pmke.PmkeError, match="sweep: expected a Sweep"):
        run_sweep(bad, tmp_path / "out")
    assert not (tmp_path / "out").exists()


def _truncate_a_part(out: Path) -> None:
    part = next((out / "results.parquet").glob("part-*.parquet"))
    part.write_bytes(part.read_bytes()[:40])


def _garble_sweep_json(out: Path) -> None:
    (out / "sweep.json").write_text('{"columns": [')


@pytest.mark.parametrize("damage,needles", [
    (_truncate_a_part, ["1 damaged part file(s)", "move the damaged parts aside"]),
    (_garble_sweep_json, ["sweep.json: damaged", "rows in results.parquet are kept"]),
])
def test_resuming_over_a_damaged_table_is_one_line_and_keeps_the_rows(tmp_path, cluster, cli, one_line_error,
                                                                      damage, needles):
    sweep = _sweep(tmp_path, {"configs": [str(PAPER / "sim1.yaml")], "planners": ["lsv", "wpinv"]})
    out = tmp_path / "out"
    run_sweep(sweep, out, scheduler=cluster.scheduler_address)
    parts = sorted((out / "results.parquet").glob("part-*"))
    damage(out)
    kept = {p.name: p.read_bytes() for p in parts}
    one_line_error(cli("sweep", str(sweep), "--out", str(out)), *needles)
    assert {p.name: p.read_bytes() for p in sorted((out / "results.parquet").glob("part-*"))} == kept


def test_a_file_where_the_table_belongs_is_one_line(tmp_path, cli, one_line_error):
    sweep = _sweep(tmp_path, {"configs": [str(PAPER / "sim1.yaml")], "planners": ["lsv"]})
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "results.parquet").write_text("not a table")
    one_line_error(cli("sweep", str(sweep), "--out", str(tmp_path / "out")), "damaged table", "move it aside")


@pytest.mark.parametrize("kwargs,needle", [
    ({"source": {"robot": {}}}, "source: expected a path"), ({"out": 3}, "out: expected a path"),
    ({"ranges": {"horizn": [2]}}, "ranges.horizn"), ({"ranges": {"horizon": [2.5]}}, "whole numbers"),
    ({"ranges": {"prediction_step": "0.5"}}, "non-empty list"), ({"ranges": {"update_interval": []}}, "non-empty"),
    ({"with_global": "no"}, "with_global"),
])
def test_tune_refuses_in_the_api_what_the_command_line_refuses(tmp_path, kwargs, needle):
    args = {"source": PAPER / "sim1.yaml", "out": tmp_path / "out", **kwargs}
    with pytest.raises(pmke.PmkeError, match=needle):
        pmke.tune(args.pop("source"), args.pop("out"), **args)
    assert not (tmp_path / "out").exists()
