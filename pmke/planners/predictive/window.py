"""The PMKE window problem, paper eq. (4), as a small NLP.

Unknowns: the configurations q_1..q_h at t0 + k dT (q_0 is the arm's current
configuration, fixed). Cost: the chosen cost's integral over the window with
the velocity constant between samples, by the midpoint rule
(:func:`pmke.costs.stage` with a = 1/2); for kinetic energy

    E = sum_k 1/2 dq_k^T M(qm_k) dq_k / dT,   dq_k = difference(q_{k-1}, q_k),

with M at the midpoint qm_k (second-order accurate; the paper writes M_i(q_i)),
J s. A cost of the torques (:mod:`pmke.costs.dynamic`) is integrated on the
prediction spline the tracker will follow (:mod:`~pmke.planners.predictive.splinecost`: its
torques at Gauss points, the spline's speed ``v0`` and acceleration ``a0`` at t0
the arm's), since second differences of samples dT apart see the accelerations
far too coarsely (docs/costs.md); ``torque_model`` ``samples`` (PMKE's setting
``torque_window: samples``) keeps that first
version (summed over the samples, the arm's speed at t0 before the first and the
last sample left out). Constraints: the end effector on the reference at every sample,
``x_ref(t0 + k dT) - x(q_k) = 0``. Derivatives are analytic: the cost's own
(dM/dq through Pinocchio's RNEA derivatives), constraint Jacobians from the task
Jacobian (with ``Jlog3`` for orientation rows).

With collision geometry (``robot.collision``, unless ``avoid: false``) every sample, and the
prediction spline at the middle of every span (the spline is linear in the samples, v0 and a0:
:func:`~pmke.planners.predictive.spline.midspan_weights`), must also keep each pair at least its
margin apart: an exterior penalty ``w/2 (margin - d)^2``, ``w`` far above the cost
(:class:`~pmke.planners.penalty.ClearancePenalty`), so the prediction does not aim through an
obstacle; the IK step's dampers keep the motion the spline steers clear at every step.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from pmke.costs import Cost, get_cost
from pmke.model.collision import avoided
from pmke.model.interface import ArmModel
from pmke.planners.penalty import ClearancePenalty
from pmke.planners.predictive.spline import midspan_weights
from pmke.planners.predictive.splinecost import spline_terms

MIDPOINT = 0.5
CLEARANCE_WEIGHT = 1e3  # the clearance penalty per m^2, in the optimiser's scaled units
# the speed term of a window solved again after it failed (:attr:`WindowProblem.speed_weight`), in the scaled
# units where the cost's own curvature is of order one
SPEED_WEIGHT = 1e-3


class WindowProblem:
    """Eq. (4) on one prediction window.

    Args:
        robot: the arm.
        q0: configuration at t0 (fixed).
        targets: reference task vectors at t0 + k dT, k = 1..h, shape (h, m).
        prediction_step: dT, s; or the h spans between consecutive samples (a window
            shortened to the end of the path has a shorter last span).
        cost: the cost minimised (a name or a :class:`~pmke.costs.Cost`).
        v0, a0: the arm's speed (rad/s) and acceleration (rad/s^2) at t0 (default rest).
        torque_model: ``spline`` or ``samples``, for a cost of the torques (see the module docstring).
        limit_margin: the samples' bounds kept this fraction of each joint's range inside its position limits.
    """

    def __init__(self, robot: ArmModel, q0: np.ndarray, targets: np.ndarray, prediction_step: float | np.ndarray,
                 cost: Cost | str = "kinetic_energy", v0: np.ndarray | None = None,
                 a0: np.ndarray | None = None, torque_model: str = "spline", limit_margin: float = 0.0) -> None:
        self.robot, self.cost = robot, get_cost(cost)
        # a cost of the torques: on the prediction spline (speed v0 and acceleration a0 at t0,
        # rest at the end) or on the samples' differences (the first version, docs/costs.md)
        self.on_spline = self.cost.of_torques and torque_model == "spline"
        self.a0 = np.zeros(robot.nv) if a0 is None else np.asarray(a0, float)
        # a cost of the torques needs the arm's speed at t0 (rad/s); the window's last sample has no term
        self.ends = {"v_before": np.zeros(robot.nv) if v0 is None else np.asarray(v0, float), "last": False}
        self.q0, self.targets = np.asarray(q0, float), np.atleast_2d(targets)
        self.h, self.n = len(self.targets), robot.nv
        span = robot.upper - robot.lower
        inset = np.where(np.isfinite(span), limit_margin * span, 0.0) if limit_margin else 0.0
        self._lower, self._upper = robot.lower + inset, robot.upper - inset
        self.spans = np.broadcast_to(np.asarray(prediction_step, float), (self.h,)).copy()
        self.dT = float(self.spans[0])
        # Scale so the optimiser sees numbers of order |dq|^2 whatever the arm's inertia.
        self.scale = self.dT / max(self.n * self.cost.curvature(robot, self.q0), 1e-12)
        self._ckey: bytes | None = None
        # mu of a speed term mu/2 sum_k |q_k - q_{k-1}|^2 / dT_k added to the scaled cost (0: none): it curves
        # the directions a cost of the torques leaves flat (a last link of little inertia, its centre of mass
        # on its axis, turns for free), where the solvers otherwise stall
        self.speed_weight = 0.0
        cm = avoided(robot)
        self.clearance = ClearancePenalty(robot, cm) if cm is not None else None
        if self.clearance is not None:  # a millimetre short weighs like a hundredth of a rad^2 step
            self.clearance.weight = CLEARANCE_WEIGHT / self.scale
            self.midspan = midspan_weights(np.concatenate([[0.0], np.cumsum(self.spans)]))

    def configurations(self, z: np.ndarray) -> np.ndarray:
        """(h+1, n): q_0 followed by the unknowns."""
        return np.vstack([self.q0, z.reshape(self.h, self.n)])

    def energy(self, z: np.ndarray) -> float:
        """Unscaled window cost, in the cost's unit (J s for kinetic energy)."""
        return self._cost(self.configurations(z))[0] / self.scale

    def objective(self, z: np.ndarray) -> tuple[float, np.ndarray]:
        """Scaled window cost (with the clearance penalty) and its gradient with respect to z."""
        Q = self.configurations(z)
        total, grad = self._cost(Q)
        if self.speed_weight:
            value, g = self.speed_terms(Q)
            total, grad = total + value * self.scale, grad + g[1:].ravel() * self.scale
        if self.clearance is not None:
            g = np.zeros_like(Q)
            value = self.clearance_terms(Q, g, np.zeros((len(Q), self.n, self.n)))
            total, grad = total + value * self.scale, grad + g[1:].ravel() * self.scale
        return total, grad

    def speed_terms(self, Q: np.ndarray) -> tuple[float, np.ndarray]:
        """The speed term (cost unit, as the other terms before scaling) and its gradient over the samples
        (h+1, n); its Hessian is ``w / dT_k`` times the identity on each span's two samples, less that between
        them, ``w`` = :attr:`speed_weight` / scale (:meth:`speed_hessian_weights`)."""
        w = self.speed_weight / self.scale
        d = np.diff(Q, axis=0) / self.spans[:, None]
        g = np.zeros_like(Q)
        g[1:] += w * d
        g[:-1] -= w * d
        return 0.5 * w * float(np.sum(d**2 * self.spans[:, None])), g

    def speed_hessian_weights(self) -> np.ndarray:
        """``w / dT_k`` of :meth:`speed_terms`'s Hessian, one per span."""
        return self.speed_weight / self.scale / self.spans

    def clearance_terms(self, Q: np.ndarray, g: np.ndarray, Hd: np.ndarray) -> float:
        """The clearance penalty at the samples and at the spline's mid-spans (cost unit), its gradient and
        Gauss-Newton diagonal blocks over the samples (h+1, n) and (h+1, n, n) added in place."""
        c, (Wk, wv, wa) = self.clearance, self.midspan
        value = c.add_terms(Q, g, Hd)
        M = np.vstack([Q[0], Wk @ Q + np.outer(wv, self.ends["v_before"]) + np.outer(wa, self.a0)])
        gm, Hm = np.zeros_like(M), np.zeros((len(M), self.n, self.n))
        value += c.add_terms(M, gm, Hm, points="midspans")
        g += Wk.T @ gm[1:]
        Hd += np.einsum("kj,kab->jab", Wk**2, Hm[1:])  # the blocks of the Gauss-Newton Hessian's diagonal
        return value

    def _cost(self, Q: np.ndarray) -> tuple[float, np.ndarray]:
        if self.on_spline:
            total, grad, _ = spline_terms(self.cost, self.robot, Q, self.spans, self.ends["v_before"], self.a0,
                                          hessian=False)
            return total * self.scale, grad[1:].ravel() * self.scale
        t = self.cost.path_terms(self.robot, Q, self.spans, MIDPOINT, hessian=False, **self.ends)
        return t.value * self.scale, t.g[1:].ravel() * self.scale

    def knot_constraint(self, k: int, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Task error at sample k (0-based, of the unknowns) and its Jacobian d e / d q, (m,), (m, n)."""
        placement, J = self.robot.kinematics(q)
        e = self.robot.task_error(placement, self.targets[k])
        block = -J
        if self.robot.task == "pose":
            block[3:] = -pin.Jlog3(pin.exp3(e[3:])) @ J[3:]
        return e, block

    def _kinematics(self, z: np.ndarray) -> None:
        key = z.tobytes()
        if key == self._ckey:
            return
        m = self.robot.m
        c = np.empty(self.h * m)
        jac = np.zeros((self.h * m, self.h * self.n))
        for k, q in enumerate(z.reshape(self.h, self.n)):
            e, block = self.knot_constraint(k, q)
            c[k * m : (k + 1) * m] = e
            jac[k * m : (k + 1) * m, k * self.n : (k + 1) * self.n] = block
        self._ckey, self._c, self._jac = key, c, jac

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Joint position limits on every unknown, ``limit_margin`` inside (rad or m; inf for continuous joints)."""
        return np.tile(self._lower, self.h), np.tile(self._upper, self.h)

    def speed_constraints(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Linear inequalities ``G z + b >= 0`` keeping |q_k - q_{k-1}| / dT under the speed limits.

        None when no joint has a finite velocity limit.
        """
        vmax = self.robot.velocity_limit
        rows = np.flatnonzero(np.isfinite(vmax))
        if rows.size == 0:
            return None
        G, b = [], []
        for k in range(self.h):  # difference q_{k+1} - q_k; q_0 is fixed
            D = np.zeros((rows.size, self.h * self.n))
            D[np.arange(rows.size), k * self.n + rows] = 1.0
            if k > 0:
                D[np.arange(rows.size), (k - 1) * self.n + rows] = -1.0
            offset = -self.q0[rows] if k == 0 else np.zeros(rows.size)  # q_{k+1} - q_k = D z + offset
            room = vmax[rows] * self.spans[k]
            G += [-D, D]
            b += [room - offset, room + offset]
        return np.vstack(G), np.concatenate(b)

    def constraints(self, z: np.ndarray) -> np.ndarray:
        """Task errors at the h samples, stacked (h m,)."""
        self._kinematics(z)
        return self._c

    def constraints_jacobian(self, z: np.ndarray) -> np.ndarray:
        """d constraints / d z, (h m, h n)."""
        self._kinematics(z)
        return self._jac
