"""A sweep's results table: one row per task, in Parquet, written as the tasks finish.

``DIR/results.parquet`` is a Parquet dataset: a folder of part files, each written whole
(to a hidden name, then renamed), so a crash or Ctrl-C loses only rows not yet flushed,
and ``pandas.read_parquet(DIR / "results.parquet")`` reads every row written so far.
Every part has the same Arrow schema, fixed when the sweep starts; ``DIR/sweep.json``
records it, and a re-run with different columns is refused. One sweep at a time writes
a table: a lock file (``filelock``, released by the OS if the process dies) keeps out
a second one.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq
from filelock import FileLock, Timeout

from pmke.config.runfile import config_field
from pmke.costs import COSTS
from pmke.exceptions import SweepError

SCHEMA = "pmke-sweep/1"
TABLE = "results.parquet"
FIXED: list[tuple[str, pa.DataType]] = [
    ("task_id", pa.string()), ("config", pa.string()), ("planner", pa.string()), ("sample", pa.int64()),
    ("status", pa.string()), ("message", pa.string()), ("wall_time", pa.float64()),
    ("max_tracking_error", pa.float64()), ("max_limit_violation", pa.float64()), ("singular", pa.bool_()),
    *[(f"cost.{c}", pa.float64()) for c in COSTS],
]


_KINDS = {"float": pa.float64(), "int": pa.int64(), "bool": pa.bool_(), "str": pa.string(),
          "floats": pa.list_(pa.float64()), "strs": pa.list_(pa.string()), "points": pa.list_(pa.list_(pa.float64()))}


def table_schema(keys: list[str]) -> pa.Schema:
    """The fixed columns, then one per swept key, typed by the config field's kind (nullable: a key
    that does not apply to a planner is empty in its rows)."""
    return pa.schema([pa.field(n, t) for n, t in FIXED] + [pa.field(k, _KINDS[config_field(k)[0].kind]) for k in keys])


class Table:
    """The results of a sweep in folder ``out``: read what is there, append rows, one writer at a time."""

    def __init__(self, out: str | Path, schema: pa.Schema) -> None:
        self.out = Path(out)
        self.schema = schema
        self.folder = self.out / TABLE
        self._lock = FileLock(str(self.out / ".sweep.lock"), timeout=0)
        self._parts = 0

    @contextmanager
    def writing(self, meta: dict[str, Any]) -> Iterator[Table]:
        """Hold the table's lock while the sweep writes it; check it holds the same columns."""
        if self.out.exists() and not self.out.is_dir():
            raise SweepError(f"{self.out}: exists and is not a folder")
        if self.folder.exists() and not self.folder.is_dir():
            raise SweepError(f"{self.folder}: damaged table: a file where the folder of part files belongs; "
                             "move it aside, or use another --out")
        self.folder.mkdir(parents=True, exist_ok=True)
        try:
            self._lock.acquire()
        except Timeout:
            raise SweepError(f"{self.out}: another pmke sweep is writing this table; wait for it or use "
                             "another --out") from None
        try:
            self._check_meta(meta)
            yield self
        finally:
            self._lock.release()

    def _check_meta(self, meta: dict[str, Any]) -> None:
        path = self.out / "sweep.json"
        columns = [f"{f.name}: {f.type}" for f in self.schema]
        if path.is_file() and self.done_ids():  # an empty table takes any columns
            try:
                old = json.loads(path.read_text()).get("columns")
            except (ValueError, AttributeError) as exc:
                raise SweepError(f"{path}: damaged ({type(exc).__name__}); the rows in {TABLE} are kept: move "
                                 "sweep.json aside and run again to rewrite it, or use another --out") from None
            if set(old or []) != set(columns):
                diff = sorted(set(columns) ^ set(old or []))
                raise SweepError(f"{self.out}: holds a table with other columns (differing: {', '.join(diff)}); "
                                 "use another --out")
        tmp = path.with_name(".sweep.json.tmp")
        tmp.write_text(json.dumps({"schema": SCHEMA, "columns": columns, **meta}, indent=2))
        os.replace(tmp, path)

    def done_ids(self) -> set[str]:
        """The task ids already in the table."""
        if not self._has_parts():
            return set()
        try:
            return set(pq.read_table(self.folder, columns=["task_id"]).column("task_id").to_pylist())
        except (pa.ArrowException, OSError) as exc:
            raise self._damaged(exc) from None

    def _has_parts(self) -> bool:
        return self.folder.is_dir() and any(self.folder.glob("part-*.parquet"))

    def _damaged(self, exc: Exception) -> SweepError:
        """The one-line error of a table with unreadable parts, naming them and how to keep the other rows."""
        bad = []
        for part in sorted(self.folder.glob("part-*.parquet")):
            try:
                pq.read_metadata(part)
            except (pa.ArrowException, OSError):
                bad.append(part.name)
        which = f"{len(bad)} damaged part file(s) ({', '.join(bad[:3])}{', ...' if len(bad) > 3 else ''})" \
            if bad else f"an unreadable table ({type(exc).__name__}: {str(exc).splitlines()[0][:120]})"
        return SweepError(f"{self.folder}: {which}; the other rows are kept: move the damaged parts aside and "
                          "run again (their tasks run again), or use another --out")

    def append(self, rows: list[dict[str, Any]]) -> None:
        """Write ``rows`` as one new part file, whole or not at all."""
        if not rows:
            return
        self._parts += 1
        name = f"part-{time.strftime('%Y%m%d-%H%M%S')}-{os.getpid()}-{self._parts:05d}.parquet"
        tmp = self.folder / f".{name}.tmp"
        pq.write_table(pa.Table.from_pylist([self._fit(r) for r in rows], schema=self.schema), tmp)
        os.replace(tmp, self.folder / name)

    def _fit(self, row: dict[str, Any]) -> dict[str, Any]:
        return {name: row.get(name) for name in self.schema.names}

    def read(self):
        """Every row so far, as a pandas DataFrame."""
        import pandas as pd

        if not self._has_parts():
            return pd.DataFrame({n: pd.Series(dtype=object) for n in self.schema.names})
        try:
            return pq.read_table(self.folder, schema=self.schema).to_pandas()
        except (pa.ArrowException, OSError) as exc:
            raise self._damaged(exc) from None
