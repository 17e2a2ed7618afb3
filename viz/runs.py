"""Results as the plots and the replay see them: arrays, a label and the rebuilt robot.

A result folder is self-sufficient: ``result.json`` echoes the validated config,
whose ``robot`` section (URDF path or arm name, end-effector frame, task, locked
joints) is enough to rebuild the :class:`pmke.Robot` with :func:`pmke.load_robot`.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

import pmke
from pmke.exceptions import ResultError, RobotError
from pmke.io.result import to_plain

# What every figure and the replay read from motion.npz (see pmke.io.result).
ARRAYS = ("t", "q", "qd", "x", "x_ref", "sigma_min", "kinetic_energy", "energy_integral", "spectral_radius")

_ROBOTS: dict[str, pmke.Robot] = {}


@dataclass
class Run:
    """One planned motion to draw.

    Attributes:
        label: legend text (the planner, plus the folder name where planners repeat).
        meta: ``result.json`` as a dict (``planner``, metrics, ``config``).
        arrays: the ``motion.npz`` arrays (``t``, ``q``, ``qd``, ...).
        folder: where the result lives, if on disk.
    """

    label: str
    meta: dict[str, Any]
    arrays: dict[str, np.ndarray]
    folder: Path | None = None
    robot: pmke.Robot = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self.robot = robot_of(self.meta, self.folder)
        q = self.arrays["q"]
        if q.ndim != 2 or q.shape[1] != self.robot.nv:
            where = self.folder if self.folder is not None else "result"
            raise ResultError(f"{where}: q has shape {q.shape}, but {self.robot.name} has {self.robot.nv} joints")

    @property
    def planner(self) -> str:
        return str(self.meta.get("planner", "?"))

    @property
    def task(self) -> str:
        return self.robot.task

    @property
    def dt(self) -> float:
        t = self.arrays["t"]
        return float(t[1] - t[0]) if len(t) > 1 else 1.0

    @property
    def status(self) -> str:
        """The result's validity (``ok`` or why not); results written before statuses existed count as ok."""
        return str(self.meta.get("status", "ok"))

    @property
    def shown_label(self) -> str:
        """The label, with the status where the motion is not valid, so no figure passes it off as fine."""
        return self.label if self.status == "ok" else f"{self.label} [NOT VALID: {self.status}]"

    @property
    def singular_time(self) -> float | None:
        return self.meta.get("singular_time") if self.meta.get("singular") else None


def evenly_spaced(n_samples: int, count: int) -> np.ndarray:
    """Indices of ``count`` evenly spaced samples (times) out of ``n_samples``, ends included."""
    if count <= 0 or n_samples <= 0:
        return np.zeros(0, int)
    return np.unique(np.linspace(0, n_samples - 1, count).round().astype(int))


def robot_of(meta: dict[str, Any], folder: Path | None = None) -> pmke.Robot:
    """Rebuild (once per distinct robot section) the robot a result was planned for."""
    where = folder if folder is not None else "result"
    sec = (meta.get("config") or {}).get("robot")
    if not isinstance(sec, dict) or not (sec.get("urdf") or sec.get("name")):
        raise ResultError(f"{where}: result.json has no config.robot with a urdf or a name")
    key = json.dumps({k: v for k, v in sec.items() if k != "q_init"}, sort_keys=True)
    if key not in _ROBOTS:
        try:
            _ROBOTS[key] = pmke.load_robot(
                sec.get("urdf") or sec["name"], sec.get("ee_frame"), sec.get("task", "xyz"),
                sec.get("locked_joints"), base=folder,
            )
        except RobotError as exc:
            raise RobotError(f"{where}: cannot rebuild its robot: {exc}") from None
    return _ROBOTS[key]


def _checked(folder: Path | None, meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
    where = folder if folder is not None else "result"
    missing = [k for k in ARRAYS if k not in arrays]
    if missing:
        raise ResultError(f"{where}: motion.npz lacks {', '.join(missing)}")
    n = len(arrays["t"])
    if n == 0 or any(len(arrays[k]) != n for k in ARRAYS):
        raise ResultError(f"{where}: motion.npz arrays are empty or of different lengths")


def labels_for(planners: list[str], folders: list[Path | None]) -> list[str]:
    """Planner names, with the shortest distinguishing folder suffix where names repeat.

    ``pmke`` twice becomes ``pmke (sim1/pmke)`` and ``pmke (sim2/pmke)``; the same folder
    given twice becomes ``pmke (pmke) #1`` and ``pmke (pmke) #2``.
    """
    labels = []
    for i, (name, folder) in enumerate(zip(planners, folders, strict=True)):
        twins = [k for k, (p, f) in enumerate(zip(planners, folders, strict=True)) if p == name and f is not None]
        if len(twins) < 2 or folder is None:
            labels.append(name)
            continue
        parts = {k: Path(folders[k]).resolve().parts[1:] for k in twins}  # without the root "/"
        for depth in range(1, len(parts[i]) + 1):
            suffix = "/".join(parts[i][-depth:])
            if sum("/".join(p[-depth:]) == suffix for p in parts.values()) == 1:
                labels.append(f"{name} ({suffix})")
                break
        else:
            labels.append(f"{name} ({folder.name}) #{[k for k in twins if parts[k] == parts[i]].index(i) + 1}")
    return labels


def load_runs(folders: list[str | Path]) -> list[Run]:
    """Read result folders (all of them are checked before any robot is built)."""
    read = []
    for f in folders:
        folder = Path(f)
        meta, arrays = pmke.load_result(folder)
        _checked(folder, meta, arrays)
        read.append((folder, meta, arrays))
    labels = labels_for([str(m.get("planner", "?")) for _, m, _ in read], [f for f, _, _ in read])
    return [Run(label, meta, arrays, folder) for label, (folder, meta, arrays) in zip(labels, read, strict=True)]


def runs_from_results(results: dict[str, pmke.Result], folders: dict[str, Path] | None = None) -> list[Run]:
    """In-memory results (as :func:`pmke.studies.compare.run_compare` holds them), keyed by planner."""
    runs = []
    for name, r in results.items():
        meta = json.loads(json.dumps(r.to_json(), default=to_plain))
        folder = (folders or {}).get(name)
        arrays = r.arrays()
        _checked(folder, meta, arrays)
        runs.append(Run(name, meta, arrays, folder))
    return runs
