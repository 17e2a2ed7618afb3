"""Effort limits: the motion's joint torques against the motors' rating.

The torques are those of the motion's own accelerations, as the torque costs compute them
(:func:`pmke.costs.dynamic.sample_motion`: speeds held over each step, accelerations their
differences with the arm at rest before the first sample and after the last; inverse dynamics
by Pinocchio's RNEA, and on a free base the torques with the base unforced). A joint's effort
limit is its URDF ``<limit effort>`` (N m, or N for a sliding joint), or ``robot.max_effort``;
a joint with none (or 0) is not limited. ``peak_torque_ratio`` is the largest ``|tau_i| /
effort_i`` over the samples and the limited joints (null when no joint is limited); above 1 the
verdict (:mod:`pmke.evaluate.validate`) says ``limits_violated``.
"""

from __future__ import annotations

import numpy as np

from pmke.costs.dynamic import sample_torques
from pmke.model.interface import ArmModel
from pmke.planners.motion import Motion


def joint_torques(model: ArmModel, motion: Motion) -> np.ndarray:
    """The joint torques at every sample (N+1, n), N m or N."""
    return sample_torques(model, motion.q, np.diff(motion.t))[0]


def peak_torque(model: ArmModel, motion: Motion) -> dict:
    """``peak_torque_ratio`` and, when a joint is limited, the joint, time (s) and torque (N m) where it peaks."""
    limit = model.effort_limit
    limited = np.isfinite(limit)
    if not limited.any():
        return {"peak_torque_ratio": None}
    tau = joint_torques(model, motion)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(limited, np.abs(tau) / limit, 0.0)
    i, j = np.unravel_index(int(np.argmax(ratio)), ratio.shape)
    return {"peak_torque_ratio": float(ratio[i, j]), "peak_torque_joint": model.joints[j].name,
            "peak_torque_time": float(motion.t[i]), "peak_torque": float(tau[i, j])}
