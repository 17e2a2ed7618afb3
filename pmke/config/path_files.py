"""The ``samples`` path section: its file read once, checked against the robot, made a :class:`SampledPath`."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from pmke.exceptions import ConfigError, PathError
from pmke.model.interface import ArmModel
from pmke.paths.samples import START_TOLERANCE, SampledPath, load_samples, sample_times

SAMPLES_KEYS = ("type", "file", "rest", "relative")


def sampled_duration(raw: dict[str, Any], sec: dict[str, Any], base: Path | None) -> float:
    """Resolve ``path.file`` against the config's folder and return the run's length (s), from the file's times.

    A samples path takes its timing from the file: any geometry or duration key beside it is refused.
    """
    extra = [k for k in raw if k not in SAMPLES_KEYS]
    if extra:
        raise ConfigError(f"path.{extra[0]}: not a key of a samples path (its times and points come from the file; "
                          f"keys: {', '.join(SAMPLES_KEYS)})")
    file = Path(sec["file"])
    if not file.is_absolute() and base is not None:
        file = (base / file).resolve()
    sec["file"] = str(file)
    return float(sample_times(file)[-1])


def sampled_path(sec: dict[str, Any], robot: ArmModel, q_init: np.ndarray) -> SampledPath:
    """The samples path of a validated section for ``robot`` starting at ``q_init``."""
    dim = 2 if robot.task == "xy" else 3
    pose = robot.task == "pose"
    file = Path(sec["file"])
    t, p, rot = load_samples(file, dim, pose)
    placement = robot.frame_placement(q_init)
    start = placement.translation[:dim]
    R_init = placement.rotation
    if sec["relative"]:
        p = start + p - p[0]
        if rot is not None:
            rot = np.array([R @ rot[0].T @ R_init for R in rot])
    else:
        gap = float(np.linalg.norm(p[0] - start))
        if gap > START_TOLERANCE:
            raise PathError(f"path.file {file.name}, row 1: the path starts {gap:.4g} m from the end effector at "
                            f"q_init ({', '.join(f'{v:.6g}' for v in start)}); set path.relative: true to read the "
                            "samples as offsets from it")
        if rot is not None and np.linalg.norm(pin.log3(rot[0] @ R_init.T)) > START_TOLERANCE:
            raise PathError(f"path.file {file.name}, row 1: the orientation is not the end effector's at q_init; "
                            "set path.relative: true to read the rotations from it")
    if pose and rot is None:  # orientation held, as for the other paths
        rot = np.repeat(R_init[None], len(t), axis=0)
    return SampledPath(t, p, rot, sec["rest"])
