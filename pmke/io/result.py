"""A planner's result: the motion, its metrics, and how it is written to disk.

``DIR/result.json`` (schema in docs/results.md, version :data:`SCHEMA`) holds
the scalar metrics at the top level, the planner's own diagnostics nested under
``diagnostics`` and the resolved config under ``config``; ``DIR/motion.npz``
holds the arrays (``t``, ``q``, ``qd``, ``x``, ``x_ref``, plus ``sigma_min``,
``kinetic_energy``, ``energy_integral``, ``spectral_radius``). A folder is
written whole or not at all (:mod:`pmke.io.staging`); files already in it that are
not ours are kept.
"""

from __future__ import annotations

import json
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pmke.exceptions import ResultError, expect_path
from pmke.io.staging import staged
from pmke.planners.motion import Motion

SCHEMA = "pmke-result/2"


@dataclass
class Result:
    """What :func:`pmke.plan` returns: the motion, its metrics and series, the resolved config."""

    planner: str
    robot: str
    motion: Motion
    metrics: dict[str, Any]
    series: dict[str, np.ndarray]
    config: dict[str, Any]
    wall_time: float
    status: str = "ok"
    status_reason: str = ""

    @property
    def ok(self) -> bool:
        """Whether the motion is valid (:mod:`pmke.evaluate.validate`): only such a result is ranked."""
        return self.status == "ok"

    def __getattr__(self, key: str) -> Any:
        metrics = self.__dict__.get("metrics", {})
        if key in metrics:
            return metrics[key]
        raise AttributeError(key)

    def to_json(self) -> dict[str, Any]:
        m = self.motion
        return {
            "schema": SCHEMA,
            "planner": self.planner,
            "robot": self.robot,
            "status": self.status,
            "status_reason": self.status_reason,
            **self.metrics,
            "singular": bool(m.singular),
            "singular_time": m.singular_time,
            "wall_time": self.wall_time,
            "diagnostics": m.diagnostics,
            "config": self.config,
        }

    def arrays(self) -> dict[str, np.ndarray]:
        m = self.motion
        base = {} if m.base is None else {"base": m.base, "base_velocity": m.base_velocity}
        return {"t": m.t, "q": m.q, "qd": m.qd, "x": m.x, "x_ref": m.x_ref, "sigma_min": m.sigma_min, **base,
                **self.series}

    def save(self, out: str | Path) -> Path:
        """Write ``result.json`` and ``motion.npz`` into ``out`` (created or replaced)."""
        return write_folder(out, {"result.json": self.to_json()}, {"motion.npz": self.arrays()})


def write_folder(out: str | Path, jsons: dict[str, Any], arrays: dict[str, dict] | None = None,
                 texts: dict[str, str] | None = None) -> Path:
    """Write JSON, npz and text files into folder ``out`` whole or not at all (see :mod:`pmke.io.staging`)."""
    with staged(out) as tmp:
        for name, obj in jsons.items():
            (tmp / name).write_text(json.dumps(finite(obj), indent=2, default=to_plain, allow_nan=False) + "\n")
        for name, arrs in (arrays or {}).items():
            np.savez_compressed(tmp / name, **arrs)
        for name, text in (texts or {}).items():
            (tmp / name).write_text(text)
    return Path(out)


def finite(obj: Any) -> Any:
    """``obj`` with every NaN or infinity made None (JSON has neither; the status says why it is missing)."""
    if isinstance(obj, dict):
        return {k: finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [finite(v) for v in obj]
    if isinstance(obj, (float, np.floating)):
        return float(obj) if np.isfinite(obj) else None
    if isinstance(obj, np.ndarray) and obj.dtype.kind == "f":
        return finite(obj.tolist())
    return obj


def to_plain(obj: Any) -> Any:
    """JSON form of numpy values and paths (``json.dumps(default=to_plain)``)."""
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.floating, np.integer, np.bool_)):
        return obj.item()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(type(obj).__name__)


def load_result(folder: str | Path) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """Read back a result folder: (result.json as dict, motion arrays), checked: the schema version, the keys
    readers need (``status``, ``planner``, ``config``) and the arrays (:func:`check_motion_arrays`)."""
    folder = Path(expect_path("result folder", folder, ResultError))
    if not folder.is_dir():
        raise ResultError(f"{folder}: no such result folder")
    meta, npz = folder / "result.json", folder / "motion.npz"
    for f in (meta, npz):
        if not f.is_file():
            raise ResultError(f"{folder}: no {f.name} in this folder (is it a pmke result?)")
    try:
        data = json.loads(meta.read_text())
        with np.load(npz) as z:
            arrays = {k: z[k] for k in z.files}
    except (ValueError, OSError, EOFError, KeyError, zipfile.BadZipFile) as exc:  # a truncated or damaged file
        raise ResultError(f"{folder}: damaged result: {exc}") from None
    if not isinstance(data, dict):
        raise ResultError(f"{folder}: damaged result: result.json holds a {type(data).__name__}, not an object")
    if data.get("schema") != SCHEMA:
        raise ResultError(f"{folder}: result.json is schema {data.get('schema')!r}, not {SCHEMA!r} (another pmke "
                          "version, or not a pmke result); plan it again")
    for key, kind in (("status", str), ("planner", str), ("config", dict)):
        if not isinstance(data.get(key), kind):
            raise ResultError(f"{folder}: damaged result: result.json's '{key}' is missing or not a {kind.__name__}")
    check_motion_arrays(arrays, f"{folder}/motion.npz")
    return data, arrays


def check_motion_arrays(arrays: dict[str, np.ndarray], where: str) -> None:
    """The motion's arrays as :meth:`Result.arrays` writes them, or ResultError naming ``where`` and the fault:
    ``t`` (K,) rising and finite, K >= 2; ``q`` and ``qd`` (K, n) finite (a reader that knows the robot checks n)."""
    for key in ("t", "q", "qd"):
        if key not in arrays:
            raise ResultError(f"{where}: damaged result: no '{key}' array")
    t, q, qd = (np.asarray(arrays[k]) for k in ("t", "q", "qd"))
    if t.ndim != 1 or len(t) < 2 or not np.issubdtype(t.dtype, np.number):
        raise ResultError(f"{where}: damaged result: 't' must hold at least 2 sample times (holds shape {t.shape})")
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise ResultError(f"{where}: damaged result: 't' must be finite and rising")
    for key, a in (("q", q), ("qd", qd)):
        if a.ndim != 2 or a.shape[0] != len(t) or not np.issubdtype(a.dtype, np.number):
            raise ResultError(f"{where}: damaged result: '{key}' has shape {a.shape}, not ({len(t)}, joints)")
        if not np.all(np.isfinite(a)):
            raise ResultError(f"{where}: damaged result: '{key}' holds a NaN or an infinity")
    if qd.shape != q.shape:
        raise ResultError(f"{where}: damaged result: 'qd' has shape {qd.shape}, 'q' {q.shape}")
    base = arrays.get("base")
    if base is not None and (np.ndim(base) != 2 or len(base) != len(t) or not np.all(np.isfinite(base))):
        raise ResultError(f"{where}: damaged result: 'base' has shape {np.shape(base)} or a non-finite value, "
                          f"not ({len(t)}, pose)")
