"""Figures of merit of a motion.

Cost integrals (every registered cost of :mod:`pmke.costs`): ``sum_i dt L(q_i, qd_i)``
over the N steps, the velocity ``qd_i`` held over step i; for kinetic energy the
paper's eq. (4) over the whole run, J s. Spectral radius of M (paper eq. 6),
kg m^2. Peak joint speed, rad/s, and acceleration, rad/s^2 (from rest, to rest:
:func:`pmke.evaluate.validate.accelerations`). Tracking error: norm of the position part of
``x_ref - x``, m.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from pmke.costs import COSTS, integral, rates
from pmke.evaluate.effort import peak_torque
from pmke.evaluate.reactions import base_metrics
from pmke.evaluate.validate import accelerations
from pmke.model.clearance import Clearance, clearance
from pmke.model.interface import ArmModel
from pmke.planners.motion import Motion


def series(model: ArmModel, motion: Motion) -> dict[str, np.ndarray]:
    """Per-sample kinetic energy (J), its running integral (J s), spectral radius of M (kg m^2)."""
    power = rates(COSTS["kinetic_energy"], model, motion.q, motion.qd)
    radius = np.array([np.linalg.eigvalsh(model.mass_matrix(q))[-1] for q in motion.q])
    return {"kinetic_energy": power, "energy_integral": running_integral(power, motion.dt),
            "spectral_radius": radius}


def running_integral(rate: np.ndarray, dt: float) -> np.ndarray:
    """Left-rule running integral of a per-sample rate: 0 at t_0, the whole integral at t_N."""
    return np.concatenate([[0.0], np.cumsum(rate[:-1]) * dt])


def cost_integrals(model: ArmModel, motion: Motion, known: dict[str, float] | None = None) -> dict[str, float]:
    """The integral of every registered cost along the motion, in each cost's unit (``known`` ones reused)."""
    known = known or {}
    dts = np.full(len(motion.t) - 1, motion.dt)
    return {name: known[name] if name in known else integral(c, model, motion.q, dts) for name, c in COSTS.items()
            if c.available(model)}


def tracking_errors(model: ArmModel, motion: Motion) -> np.ndarray:
    """Position tracking error at every sample, m."""
    d = motion.x_ref - motion.x
    if model.task == "pose":
        d = d[:, :3]
    return np.linalg.norm(d, axis=1)


def orientation_error(motion: Motion) -> float:
    """Largest angle between the reference and the achieved orientation (pose tasks), rad."""
    return float(max(np.linalg.norm(pin.log3(pin.exp3(r).T @ pin.exp3(a)))
                     for r, a in zip(motion.x_ref[:, 3:], motion.x[:, 3:], strict=True)))


def clearance_of(model: ArmModel, motion: Motion) -> Clearance | None:
    """The motion's signed distances (:func:`pmke.model.clearance.clearance`), None when the model checks no pair."""
    cm = getattr(model, "collision", None)
    if cm is None:
        return None
    bases = motion.base if motion.base is not None else [None] * len(motion.q)
    configs = np.array([model.geometry_configuration(q, b) for q, b in zip(motion.q, bases, strict=True)])
    return clearance(cm, configs, motion.t)


def summary(model: ArmModel, motion: Motion, s: dict[str, np.ndarray]) -> dict:
    """The scalar metrics of result.json (see docs/results.md); with collision geometry, also the clearance
    (``min_distance``, its pair and time, ``collision`` at the first contact), whose per-sample minimum it
    adds to the series ``s`` as ``clearance`` (m)."""
    rad, energy = s["spectral_radius"], float(s["energy_integral"][-1])
    c = clearance_of(model, motion)
    if c is not None:
        s["clearance"] = c.series
    return {
        "kinetic_energy_integral": energy,
        "costs": cost_integrals(model, motion, {"kinetic_energy": energy}),  # the series' own integral
        "peak_joint_speed": np.max(np.abs(motion.qd), axis=0).tolist(),
        "peak_joint_acceleration": np.max(np.abs(accelerations(motion)), axis=0).tolist(),
        "max_tracking_error": float(np.max(tracking_errors(model, motion))),
        **({"max_orientation_error": orientation_error(motion)} if model.task == "pose" else {}),
        "min_singular_value": float(np.min(motion.sigma_min)),
        "spectral_radius_min": float(np.min(rad)),
        "spectral_radius_min_time": float(motion.t[int(np.argmin(rad))]),
        "spectral_radius_max": float(np.max(rad)),
        "max_limit_violation": limit_violation(model, motion),
        **peak_torque(model, motion),
        **base_metrics(model, motion),
        **(c.as_dict() if c is not None else {}),
    }


def limit_violation(model: ArmModel, motion: Motion, tol: float = 1e-9) -> float:
    """Largest excursion beyond a position (rad or m) or velocity (rad/s) limit; 0 when none.

    Excursions below ``tol`` are rounding, not violations, and count as 0.
    """
    with np.errstate(invalid="ignore"):  # inf - inf on continuous joints
        pos = np.maximum(model.difference(motion.q, model.lower), model.difference(model.upper, motion.q))
        vel = np.abs(motion.qd) - model.velocity_limit
    worst = float(np.nanmax(np.concatenate([pos.ravel(), vel.ravel(), [0.0]])))
    return worst if worst > tol else 0.0
