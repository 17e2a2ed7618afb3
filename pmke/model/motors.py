"""Joint motors: what turns torque into electrical power (the ``electrical`` cost).

Each joint j is driven through a gear of ratio ``n_j`` by a DC motor of torque constant
``k_j`` (N m/A) and winding resistance ``R_j`` (ohm); friction at the joint is viscous
``b_j`` (N m s/rad) plus Coulomb ``c_j`` (N m). For joint torque ``tau_j`` (from the
arm's dynamics) and speed ``qd_j`` the joint must deliver ``u_j = tau_j + b_j qd_j +
c_j sign(qd_j)``, the motor current is ``u_j / (k_j n_j)`` and the electrical power is

    P = sum_j R_j / (k_j n_j)^2 u_j^2 + u_j qd_j          (W)

copper losses plus mechanical power. With ``regeneration: false`` a negative mechanical
power (braking) is lost, not stored: ``max(u_j qd_j, 0)``.

The config's ``motors:`` section gives each field either as one number for every
joint, a list with one number per joint, or a mapping from joint name to number::

    motors:
      torque_constant: 0.1            # N m/A
      resistance: [1.2, 1.2, 2.0]     # ohm
      gear_ratio: {joint1: 100, joint2: 100, joint3: 50}
      viscous: 0.0                    # N m s/rad, optional
      coulomb: 0.0                    # N m, optional
      regeneration: false             # default true

Without a section every joint gets :data:`ASSUMED` (docs/costs.md says why).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from pmke.exceptions import ConfigError, did_you_mean

# A generic small servo joint (an assumption, not a datasheet): 0.1 N m/A, 1 ohm, 1:100, no friction.
ASSUMED = {"torque_constant": 0.1, "resistance": 1.0, "gear_ratio": 100.0, "viscous": 0.0, "coulomb": 0.0}
_POSITIVE = ("torque_constant", "resistance", "gear_ratio")
FRICTION_SPEED = 1e-3  # rad/s: the Coulomb term's sign is smoothed as tanh(qd / FRICTION_SPEED)
POWER_SMOOTHING = 1e-4  # W: without regeneration, max(x, 0) is smoothed as (x + sqrt(x^2 + d^2)) / 2


@dataclass(frozen=True)
class Motors:
    """Per-joint motor and friction parameters (arrays of nv), see the module docstring."""

    torque_constant: np.ndarray
    resistance: np.ndarray
    gear_ratio: np.ndarray
    viscous: np.ndarray
    coulomb: np.ndarray
    regeneration: bool = True

    @property
    def copper(self) -> np.ndarray:
        """``R_j / (k_j n_j)^2``, W/(N m)^2: copper loss per squared joint torque (inf where it overflows: the
        run's verdict then says numerical_error)."""
        with np.errstate(divide="ignore", over="ignore"):
            return self.resistance / (self.torque_constant * self.gear_ratio) ** 2

    def as_dict(self) -> dict[str, Any]:
        return {k: getattr(self, k).tolist() for k in ASSUMED} | {"regeneration": self.regeneration}


def assumed_motors(nv: int) -> Motors:
    return Motors(*(np.full(nv, v, float) for v in ASSUMED.values()))


def motors_from_section(raw: Any, joints: list[str]) -> Motors:
    """The ``motors:`` section for these joints (names in order); ConfigError naming the field at fault."""
    if raw is None:
        return assumed_motors(len(joints))
    if not isinstance(raw, dict):
        raise ConfigError(f"motors: expected a mapping of motor parameters, got {type(raw).__name__}")
    for key in raw:
        if key not in (*ASSUMED, "regeneration"):
            raise ConfigError(f"motors.{key}: unknown key{did_you_mean(key, (*ASSUMED, 'regeneration'))}")
    regen = raw.get("regeneration", True)
    if not isinstance(regen, bool):
        raise ConfigError(f"motors.regeneration: expected true or false, got {regen!r}")
    values = [_per_joint(f"motors.{key}", raw.get(key, default), joints, key in _POSITIVE)
              for key, default in ASSUMED.items()]
    return Motors(*values, regeneration=regen)


def _per_joint(where: str, value: Any, joints: list[str], positive: bool) -> np.ndarray:
    n = len(joints)
    if isinstance(value, dict):
        unknown = [k for k in value if k not in joints]
        if unknown:
            raise ConfigError(f"{where}: '{unknown[0]}' is not a joint of the arm{did_you_mean(unknown[0], joints)}")
        missing = [j for j in joints if j not in value]
        if missing:
            raise ConfigError(f"{where}: joint {missing[0]} is missing (give every joint: {', '.join(joints)})")
        value = [value[j] for j in joints]
    elif isinstance(value, (int, float)) and not isinstance(value, bool):
        value = [value] * n
    if not isinstance(value, list) or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
        raise ConfigError(f"{where}: expected a number, a list of {n} numbers or a mapping joint -> number")
    if len(value) != n:
        raise ConfigError(f"{where}: {len(value)} values for {n} joints ({', '.join(joints)})")
    arr = np.asarray(value, float)
    bad = np.flatnonzero(~np.isfinite(arr) | ((arr <= 0) if positive else (arr < 0)))
    if bad.size:
        need = "> 0" if positive else ">= 0"
        raise ConfigError(f"{where}: {joints[bad[0]]} has {arr[bad[0]]:g}; must be {need}")
    return arr
