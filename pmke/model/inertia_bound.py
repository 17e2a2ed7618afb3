"""An upper bound on the joint-space inertia's diagonal over every configuration, from the model alone.

For a revolute joint j, ``M_jj(q)`` is the moment of inertia of the bodies beyond j about j's axis
(plus the joint's armature). Body k, of mass ``m_k`` and rotational inertia ``I_k`` about its centre
of mass, adds ``a' I_k a + m_k rho_k^2``, with ``rho_k`` its centre's distance from the axis. Rotations
keep lengths, so ``rho_k`` is at most the sum of the joint offsets from j out to k (each joint's
``jointPlacement`` translation, plus the travel of any sliding joint on the way) and k's centre
offset. Hence

    M_jj(q) <= armature_j + sum_k (lambda_max(I_k) + m_k r_k^2)        (kg m^2)

and for a sliding joint ``M_jj = armature_j + sum_k m_k`` (kg), whatever q. A free base only lowers the
diagonal (the joints' inertia with the base unforced is ``H_qq - H_qb H_bb^-1 H_bq``), so the arm's bound
holds for it too. The IK step uses the bound to know when the effort limits cannot brake more slowly
than the acceleration limits (:meth:`pmke.planners.tracker.Tracker._effort_stop`).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

_REVOLUTE = {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned",
             "JointModelRUBX", "JointModelRUBY", "JointModelRUBZ", "JointModelRevoluteUnboundedUnaligned"}
_PRISMATIC = {"JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"}
_SLACK = 1e-9  # relative: CRBA's rounding may put M_jj a few ulps above the exact sum


def mass_diagonal_bound(model: pin.Model) -> np.ndarray | None:
    """``b`` (nv,) with ``M_jj(q) <= b_j`` at every q (kg m^2, or kg for a sliding joint); None where the
    model has a joint this bound does not cover (anything but 1-DoF revolute and sliding joints, or a
    sliding joint without finite travel)."""
    kinds = [model.joints[i].shortname() for i in range(1, model.njoints)]
    if any(k not in _REVOLUTE | _PRISMATIC for k in kinds) or model.nv != model.njoints - 1:
        return None
    offset = np.zeros(model.njoints)  # joint i's origin from its parent's, at most (m)
    for i in range(1, model.njoints):
        offset[i] = np.linalg.norm(model.jointPlacements[i].translation)
        travel = joint_travel(model, i)
        if not np.isfinite(travel):
            return None
        offset[i] += travel  # a slide moves its children's origins, not the axis of a joint above
    bound = np.zeros(model.nv)
    for j in range(1, model.njoints):
        total = 0.0
        for k in model.subtrees[j]:
            Y = model.inertias[k]
            if kinds[j - 1] in _PRISMATIC:
                total += Y.mass
                continue
            r = np.linalg.norm(Y.lever) + sum(offset[i] for i in _chain(model, j, k))
            total += np.linalg.eigvalsh(Y.inertia)[-1] + Y.mass * r**2
        iv = model.joints[j].idx_v
        bound[iv] = (total + model.armature[iv]) * (1 + _SLACK) + 1e-300
    return bound


def joint_travel(model: pin.Model, j: int) -> float:
    """How far joint j can carry its child from its origin, m: a sliding joint's largest |limit| (inf without
    one); 0 for any other joint."""
    if model.joints[j].shortname() not in _PRISMATIC:
        return 0.0
    iq = model.joints[j].idx_q
    return max(abs(float(model.lowerPositionLimit[iq])), abs(float(model.upperPositionLimit[iq])))


def _chain(model: pin.Model, j: int, k: int) -> list[int]:
    """The joints from j (excluded) out to k (included)."""
    out = []
    while k != j:
        out.append(k)
        k = model.parents[k]
    return out
