"""Running a sweep on Dask (``dask.distributed``): a LocalCluster by default, or an existing scheduler.

Each task is one :func:`pmke.plan` call on a worker. A worker keeps the configs it has
loaded (robot, path and start: the arm is parsed once), keyed by everything but the
planner section. Rows come back as tasks finish and are flushed to the table every
``FLUSH_S`` seconds. What never stops a sweep:

- a task that raises becomes an ``error`` row with its message;
- a worker that dies mid-task: Dask's scheduler reruns its tasks on other workers
  (``distributed.scheduler.allowed-failures`` times, then the task is an error row);
- Ctrl-C or SIGTERM: the rows finished so far are flushed; the same command resumes,
  skipping every task already in the table.
"""

from __future__ import annotations

import json
import logging
import os
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager, nullcontext
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

from pmke.api import plan
from pmke.config.runfile import Config, config_from_dict
from pmke.exceptions import SweepError, expect_path
from pmke.sweep.spec import MAX_TASKS, Sweep, Task, check_values, load_sweep
from pmke.sweep.table import Table, table_schema

FLUSH_S = 2.0  # s between writes of finished rows
_CACHE = 32  # configs a worker thread keeps
_BLAS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
# A worker's statistical profiler takes the GIL every 10 ms to sample the running task's stack;
# a sweep's tasks need no profile (the table has their times).
_QUIET_WORKERS = {"distributed.worker.profile.enabled": False, "distributed.admin.system-monitor.gil.enabled": False}
_local = threading.local()


class SweepProgress(Protocol):
    """What a sweep reports as it goes (the CLI draws a progress bar; the API default is silent)."""

    def start(self, total: int, already: int, dashboard: str | None) -> None: ...
    def update(self, row: dict[str, Any]) -> None: ...
    def close(self) -> None: ...


class _Silent:
    def start(self, total: int, already: int, dashboard: str | None) -> None:
        pass

    def update(self, row: dict[str, Any]) -> None:
        pass

    def close(self) -> None:
        pass


@dataclass
class SweepRun:
    """What :func:`run_sweep` did: the table's folder, the counts, and every row (a pandas DataFrame)."""

    out: Path
    tasks: int
    ran: int
    skipped: int
    errors: int
    rows: Any
    sweep: Sweep

    @property
    def meta(self) -> dict[str, Any]:
        """What the summary and figures need (:meth:`Sweep.meta`)."""
        return self.sweep.meta(self.tasks)


def run_task(task: Task, keep: str | None = None) -> dict[str, Any]:
    """Plan one task (on a worker); a row of the table, an ``error`` row if anything raises."""
    row = _task_columns(task)
    start = time.perf_counter()
    try:
        res = plan(_config(task), task.planner)
        if keep:
            res.save(Path(keep) / task.task_id)
    except Exception as exc:  # noqa: BLE001 (a task's failure is a row, never the end of the sweep)
        return {**row, "status": "error", "message": error_text(exc), "wall_time": time.perf_counter() - start}
    m = res.metrics
    return {**row, "status": res.status, "message": res.status_reason, "wall_time": res.wall_time,
            "max_tracking_error": m["max_tracking_error"], "max_limit_violation": m["max_limit_violation"],
            "singular": bool(res.motion.singular), **{f"cost.{k}": v for k, v in m["costs"].items()}}


def _task_columns(task: Task) -> dict[str, Any]:
    """The columns that say which task a row is: its id, config, planner, sample and swept values."""
    return {"task_id": task.task_id, "config": task.config, "planner": task.planner, "sample": task.sample,
            **task.params}


def error_text(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0] if text else ''}"[:500]


def _config(task: Task) -> Config:
    cache: dict[str, Config] = _local.__dict__.setdefault("configs", {})
    planner = dict(task.raw.get("planner") or {})
    key = json.dumps([{k: v for k, v in task.raw.items() if k != "planner"}, planner.get("dt"), task.base],
                     sort_keys=True)
    if key not in cache:
        if len(cache) >= _CACHE:
            cache.pop(next(iter(cache)))
        base = Path(task.base) if task.base else None
        cache[key] = config_from_dict({**task.raw, "planner": {"dt": planner["dt"]} if "dt" in planner else {}},
                                      base=base, source=base / f"{task.config}.yaml" if base else None)
    return cache[key].with_planner(planner)


def run_sweep(sweep: Sweep | str | Path, out: str | Path, *, scheduler: str | None = None,
              workers: int | None = None, keep_motions: bool = False,
              progress: SweepProgress | None = None, max_tasks: int | None = None) -> SweepRun:
    """Run every task of ``sweep`` not yet in ``out``'s table (``pmke sweep``).

    Args:
        sweep: a :class:`Sweep` or the path of a sweep file.
        out: the folder of the table (``results.parquet``), ``sweep.json`` and kept motions.
        scheduler: address of a running Dask scheduler (``tcp://host:8786``); default: a
            LocalCluster of ``workers`` processes (default: one per core), one thread each.
        keep_motions: also save each task's result folder in ``out/motions/TASK_ID``
            (on a cluster, ``out`` must be on a file system the workers share).
        progress: told the counts and each finished row; default: silent.
        max_tasks: refuse a sweep of more tasks than this (default :data:`~pmke.sweep.spec.MAX_TASKS`).
    """
    if not isinstance(sweep, (Sweep, str, os.PathLike)):
        raise SweepError(f"sweep: expected a Sweep or a sweep file's path, got {type(sweep).__name__} "
                         "(pmke.sweep_from_dict makes a Sweep of a mapping)")
    expect_path("out", out, SweepError)
    if isinstance(sweep, Sweep):
        if max_tasks is not None:
            sweep.max_tasks = max_tasks
        if not sweep.checked:
            check_values(sweep)
    else:
        sweep = load_sweep(sweep, max_tasks if max_tasks is not None else MAX_TASKS)
    progress = progress or _Silent()
    tasks = sweep.tasks()
    table = Table(out, table_schema(sweep.keys))
    todo = [t for t in tasks if t.task_id not in table.done_ids()]
    keep = str((Path(out) / "motions").resolve()) if keep_motions else None
    ran = errors = 0
    # The cluster first: a scheduler that cannot be reached is refused before DIR exists.
    with _client(scheduler, workers) if todo else nullcontext() as client:
        with table.writing(sweep.meta(len(tasks))):
            done = table.done_ids()  # again, under the lock
            todo = [t for t in todo if t.task_id not in done]
            progress.start(len(tasks), len(tasks) - len(todo), _dashboard(client) if todo else None)
            for row in _rows(client, todo, keep, table, progress) if todo else []:
                ran += 1
                errors += row["status"] == "error"
            progress.close()
            rows = table.read()
    ids = {t.task_id for t in tasks}  # rows of tasks this sweep no longer has stay in the table, unreported
    rows = rows[rows["task_id"].isin(ids)].reset_index(drop=True)
    return SweepRun(Path(out), len(tasks), ran, len(tasks) - len(todo), errors, rows, sweep)


def _rows(client: Any, todo: list[Task], keep: str | None, table: Table, progress: SweepProgress) -> Iterator[dict]:
    """Submit ``todo``; yield each row as its task finishes, while a thread flushes them every FLUSH_S."""
    from dask.distributed import as_completed

    by_key = {f"pmke-{t.task_id}": t for t in todo}
    futures = [client.submit(run_task, t, keep, key=k, pure=False) for k, t in by_key.items()]
    pending: list[dict] = []
    lock, stop = threading.Lock(), threading.Event()

    def flush() -> None:
        with lock:
            batch = pending[:]
            del pending[:]
        table.append(batch)

    def every() -> None:  # rows wait no longer than FLUSH_S, even behind one long task
        while not stop.wait(FLUSH_S):
            flush()

    flusher = threading.Thread(target=every, name="pmke-sweep-flush", daemon=True)
    flusher.start()
    try:
        for future, result in as_completed(futures, with_results=True, raise_errors=False):
            if future.status == "error":  # a task Dask itself gave up on (a worker died too often)
                result = {**_task_columns(by_key[future.key]), "status": "error",
                          "message": error_text(future.exception())}
            with lock:
                pending.append(result)
            progress.update(result)
            yield result
    finally:
        stop.set()
        flusher.join()
        flush()  # what finished is kept, however the loop ends
        client.cancel(futures)


@contextmanager
def _client(scheduler: str | None, workers: int | None) -> Iterator[Any]:
    from dask.distributed import Client, LocalCluster

    if scheduler:
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError, ValueError) as exc:  # ValueError: not an address
            raise SweepError(f"--scheduler {scheduler}: cannot reach the scheduler ({error_text(exc)})") from None
        try:
            yield client
        finally:
            client.close()
        return
    import dask

    cores = os.cpu_count() or 1
    n = workers or cores
    # The cores left over by fewer workers go to BLAS (set before a worker imports numpy).
    blas = {k: str(max(1, cores // n)) for k in _BLAS}
    with dask.config.set(_QUIET_WORKERS):  # the nanny hands the workers this config
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0",
                               silence_logs=logging.ERROR, env=blas)
    try:
        with Client(cluster) as client:
            yield client
    finally:
        cluster.close()


def _dashboard(client: Any) -> str | None:
    """The scheduler's dashboard address, if it serves one (it needs bokeh)."""
    try:
        return client.dashboard_link if "dashboard" in client.scheduler_info().get("services", {}) else None
    except Exception:  # noqa: BLE001 (an address to print, never a reason to stop)
        return None
