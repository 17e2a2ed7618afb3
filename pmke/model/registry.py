"""Arms that pmke can load by name, from the installed example-robot-data.

example-robot-data 6.x ships only robot files; they are located through the
installed distribution (its ``cmeel.prefix/share/example-robot-data/robots``),
never through a machine path.
"""

from __future__ import annotations

import importlib.metadata
from dataclasses import dataclass, field
from pathlib import Path

from pmke.exceptions import RobotError, did_you_mean

_SHARE = "cmeel.prefix/share"


@dataclass(frozen=True)
class ArmEntry:
    """One loadable arm: its URDF inside example-robot-data and sensible defaults."""

    name: str
    urdf: str
    ee_frame: str
    locked_joints: tuple[str, ...] = field(default_factory=tuple)
    srdf: str | None = None
    max_acceleration: tuple[float, ...] = ()  # rad/s^2 per joint; sources in docs/limits.md


# Joint acceleration limits, rad/s^2. Panda: Franka's published limits. The others publish none
# in their URDFs; the values are assumptions (docs/limits.md).
_PANDA_ACC = (15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0)
_UR_ACC = (3.14,) * 6


ARMS: dict[str, ArmEntry] = {
    e.name: e
    for e in (
        ArmEntry(
            "panda",
            "panda_description/urdf/panda.urdf",
            "panda_hand_tcp",
            ("panda_finger_joint1", "panda_finger_joint2"),
            "panda_description/srdf/panda.srdf",
            _PANDA_ACC,
        ),
        ArmEntry("ur3", "ur_description/urdf/ur3_robot.urdf", "tool0", max_acceleration=_UR_ACC),
        ArmEntry("ur5", "ur_description/urdf/ur5_robot.urdf", "tool0", srdf="ur_description/srdf/ur5.srdf",
                 max_acceleration=_UR_ACC),
        ArmEntry("ur10", "ur_description/urdf/ur10_robot.urdf", "tool0", max_acceleration=_UR_ACC),
        ArmEntry(
            "kinova",
            "kinova_description/robots/kinova.urdf",
            "j2s6s200_end_effector",
            srdf="kinova_description/srdf/kinova.srdf",
            max_acceleration=(2.0,) * 6,
        ),
        ArmEntry("xarm7", "xarm_description/urdf/xarm7.urdf", "link_eef", srdf="xarm_description/srdf/xarm7.srdf",
                 max_acceleration=(5.0,) * 7),
        ArmEntry(
            "z1", "z1_description/urdf/z1.urdf", "gripperStator", ("jointGripper",), "z1_description/srdf/z1.srdf",
            (5.0,) * 6,
        ),
    )
}


def share_dir() -> Path:
    """The ``share`` folder holding ``example-robot-data`` (the URDFs' package root)."""
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError as exc:
        raise RobotError("example-robot-data is not installed; `pip install example-robot-data`") from exc
    root = Path(str(dist.locate_file(_SHARE)))
    if not (root / "example-robot-data" / "robots").is_dir():
        raise RobotError(f"example-robot-data is installed but its robots are not under {root}")
    return root


def robots_dir() -> Path:
    """The ``robots`` folder of example-robot-data."""
    return share_dir() / "example-robot-data" / "robots"


def lookup(name: str) -> ArmEntry:
    """The registry entry for an arm name (case-insensitive)."""
    entry = ARMS.get(name.lower())
    if entry is None:
        raise RobotError(f"unknown robot name '{name}'{did_you_mean(name.lower(), ARMS)}; known: {', '.join(ARMS)}")
    return entry


def available() -> list[ArmEntry]:
    """The registry entries whose URDF the installed package really ships."""
    base = robots_dir()
    return [e for e in ARMS.values() if (base / e.urdf).is_file()]
