"""A free-floating base: the arm on a spacecraft that no external force holds.

With no external force the system's momentum is conserved. pmke starts it at
zero, so, with the base's twist ``v_b`` in its own frame (Pinocchio's planar or
free-flyer joint) and the full CRBA inertia ``H = [[H_b, H_bm], [H_bm^T, H_m]]``,

    H_b v_b + H_bm qd = 0   =>   v_b = G(q) qd,   G = -H_b^-1 H_bm   (nb x n),

(Umetani and Yoshida). The end effector then moves by the generalized Jacobian
``J* = J_m + J_b G`` and the whole system's kinetic energy is ``1/2 qd^T H* qd``
with ``H* = H_m - H_bm^T H_b^-1 H_bm``. In the base's own frame none of these
depend on where the base is, only on the joints.

The base's pose depends on the joints' whole history (the angular-momentum
constraint is not integrable), so a :class:`FloatingArm` is *anchored*: a
joint configuration with its base pose. The base at any ``q`` is reached from the
anchor along the straight joint segment (:meth:`FloatingArm.base_from`, a pure
function): the twist ``int_0^1 G(q_a + s d) d ds``, ``d = q - q_a``, by 3-point
Gauss-Legendre, applied with ``pin.integrate``; the base is then shifted so that
the system's centre of mass stays where it started (zero linear momentum, exactly).

A model never moves its own anchor. The tracking loop owns it: it starts from
:meth:`FloatingArm.at_start` and takes, after every IK step, the model
:meth:`FloatingArm.advanced` to the new joints (a new object; the old one is
unchanged), so a motion's base is integrated along the motion itself; a PMKE
window's samples see the base reached along the straight segment from the current
configuration to each sample. The whole-path problems carry the base poses in their
own state and call :meth:`FloatingArm.base_from` with them.

Units: m, rad, kg, kg m^2; base poses as Pinocchio configurations (planar:
x, y, cos, sin; free-flyer: x, y, z and a quaternion x, y, z, w).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from pmke.model.base_pose import body_centre
from pmke.model.robot import Robot, frame_id_of, frame_jacobian, frame_points, symmetric

SEGMENT_QUADRATURE = np.polynomial.legendre.leggauss(3)  # nodes and weights on [-1, 1] of a segment's twist
SHORT = 1e-3  # rad: within this of the anchor, kinematics' Jacobian is J* (see FloatingArm.kinematics)


@dataclass(frozen=True)
class BaseSpec:
    """A free base: ``kind`` planar (x, y, yaw; for xy tasks) or free (6 DOF), mass (kg), inertia about its
    centre of mass (3 x 3, kg m^2, base frame), centre of mass (m, base frame), box size (m, for the replay)
    and pose at t = 0 (planar: x, y, yaw; free: x, y, z, roll, pitch, yaw; m and rad)."""

    kind: str
    mass: float
    inertia: np.ndarray
    com: np.ndarray
    size: tuple[float, float, float]
    pose: np.ndarray

    @property
    def nb(self) -> int:
        return 3 if self.kind == "planar" else 6

    def body_centre(self) -> np.ndarray:
        """The centre of the base's box in the base frame, m (:func:`body_centre`)."""
        return body_centre(self.kind, self.com, self.size)

    def configuration(self) -> np.ndarray:
        """The pose as a Pinocchio configuration of the root joint."""
        p = self.pose
        if self.kind == "planar":
            return np.array([p[0], p[1], np.cos(p[2]), np.sin(p[2])])
        quat = pin.Quaternion(pin.rpy.rpyToMatrix(*p[3:]))
        return np.concatenate([p[:3], quat.coeffs()])


def _of_arm(name: str) -> property:
    """A member a free base shares with its arm: read from the one fixed-base model, never copied."""
    return property(lambda self: getattr(self.arm, name), doc=f"The arm's ``{name}`` (:class:`Robot`).")


class FloatingArm:
    """``arm`` on a free-floating base (see the module docstring): a second :class:`ArmModel`, beside
    :class:`Robot`, that holds its arm rather than copying it.

    The joints, limits, task, configuration arithmetic and cost settings are the arm's, read through
    (setting a limit here sets it on the arm). ``kinematics``, ``forward`` and ``frame_placement`` are
    the inertial frame's, with the base where the anchor's history puts it; ``jacobian`` is ``J*``,
    ``mass_matrix`` ``H*``, ``torques`` those of the unforced base.
    """

    name, task, nv, m = _of_arm("name"), _of_arm("task"), _of_arm("nv"), _of_arm("m")
    model, ee_frame, joints, mimics = _of_arm("model"), _of_arm("ee_frame"), _of_arm("joints"), _of_arm("mimics")
    urdf, package_dirs, locked_joints = _of_arm("urdf"), _of_arm("package_dirs"), _of_arm("locked_joints")
    torque_weights, motors, gravity = _of_arm("torque_weights"), _of_arm("motors"), _of_arm("gravity")
    lower, upper, velocity_limit = _of_arm("lower"), _of_arm("upper"), _of_arm("velocity_limit")
    acceleration_limit, effort_limit = _of_arm("acceleration_limit"), _of_arm("effort_limit")
    set_effort_limit, set_acceleration_limit = _of_arm("set_effort_limit"), _of_arm("set_acceleration_limit")
    set_gravity, to_pin, task_vector, task_error = (_of_arm("set_gravity"), _of_arm("to_pin"),
                                                    _of_arm("task_vector"), _of_arm("task_error"))
    integrate, difference = _of_arm("integrate"), _of_arm("difference")

    def __init__(self, arm: Robot, spec: BaseSpec) -> None:
        self.collision = None  # the arm's hangs on the fixed model; the config builds the floating one
        self.arm, self.base_spec, self.nb = arm, spec, spec.nb
        root = pin.JointModelPlanar() if spec.kind == "planar" else pin.JointModelFreeFlyer()
        body = pin.Inertia(spec.mass, spec.com, spec.inertia) if spec.mass > 0 else None
        self.root, self.fmodel = mounted(arm.model, root, "floating_base", body)
        self.fmodel.gravity = pin.Motion.Zero()
        self.fdata = self.fmodel.createData()
        self.fee = frame_id_of(self.fmodel, arm.ee_frame)
        self.nqb = self.root.nq
        self._lower_indices = np.tril_indices(self.fmodel.nv, -1)
        self._exact_far = True
        self._gcache: tuple[bytes, np.ndarray, np.ndarray] | None = None
        self._anchor_at(np.zeros(self.nv), self.base_spec.configuration(), None)

    # ---- the base -----------------------------------------------------
    @property
    def free_base(self) -> FloatingArm:
        """The free-base capability (this model; None on a fixed base): anchors, ``base_from``, momentum."""
        return self

    def at_start(self, q0: np.ndarray, pose: np.ndarray | None = None) -> FloatingArm:
        """This arm anchored where a plan starts: joints ``q0``, the base at its initial pose (or ``pose``), the
        system's centre of mass held there from now on. A new model; this one is unchanged."""
        b = self.base_spec.configuration() if pose is None else np.array(pose, float)
        return copy.copy(self)._anchor_at(q0, b, None)

    def moved(self, q_a: np.ndarray, b_a: np.ndarray) -> FloatingArm:
        """This arm anchored at joints ``q_a`` with the base at ``b_a``, the same plan (its centre of mass kept)."""
        return copy.copy(self)._anchor_at(q_a, b_a, self.com0)

    def advanced(self, q: np.ndarray) -> FloatingArm:
        """The anchor moved to ``q``, the base integrated along the segment: the tracking loop's next model."""
        return self.moved(q, self.base_at(q))

    def approximate(self) -> FloatingArm:
        """This model with ``kinematics`` giving ``J*`` everywhere, not the segment's exact derivative (cheap: a
        reach check's or a forward pass's Gauss-Newton converges on it all the same)."""
        out = copy.copy(self)
        out._exact_far = False
        return out

    def _anchor_at(self, q_a: np.ndarray, b_a: np.ndarray, com0: np.ndarray | None) -> FloatingArm:
        self.q_anchor, self.b_anchor = np.array(q_a, float), np.array(b_a, float)
        self.com0 = pin.centerOfMass(self.fmodel, self.fdata, self.full(self.b_anchor, self.q_anchor)) \
            if com0 is None else com0
        return self

    def full(self, b: np.ndarray, q: np.ndarray) -> np.ndarray:
        """The floating model's configuration: base pose, then the joints."""
        return np.concatenate([b, self.to_pin(np.asarray(q, float))])

    def _inertia(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """G (nb, n) and the full CRBA H at ``q``, the base at the origin (neither depends on it)."""
        key = np.asarray(q, float).tobytes()
        if self._gcache is not None and self._gcache[0] == key:
            return self._gcache[1], self._gcache[2]
        H = symmetric(pin.crba(self.fmodel, self.fdata, self.full(pin.neutral(self.root), q)), self._lower_indices)
        G = -np.linalg.solve(H[: self.nb, : self.nb], H[: self.nb, self.nb:])
        self._gcache = (key, G, H)
        return G, H

    def base_velocity_map(self, q: np.ndarray) -> np.ndarray:
        """G(q): the base's twist in its own frame per unit joint speed, (nb, n)."""
        return self._inertia(q)[0].copy()

    def base_at(self, q: np.ndarray) -> np.ndarray:
        """The base pose at ``q``, reached from the anchor along the straight joint segment."""
        return self.base_from(self.b_anchor, self.q_anchor, q)

    def base_from(self, b_a: np.ndarray, q_a: np.ndarray, q: np.ndarray) -> np.ndarray:
        """The base pose at ``q`` reached from pose ``b_a`` at joints ``q_a`` along the straight segment (the
        module docstring's base map; the centre of mass held at the plan's start)."""
        d = np.asarray(q, float) - q_a
        if not np.any(d):
            return np.array(b_a, float)
        # unit (cos, sin) or quaternion: pin.integrate lets the norm drift over a run, and Pinocchio's
        # planar difference reads a rotation of no angle off a pair of norm 1 + 3e-9
        b = pin.normalize(self.root, pin.integrate(self.root, b_a, self._segment_twist(q_a, d)))
        return self._centred(b, q)

    def _segment_twist(self, q_a: np.ndarray, d: np.ndarray) -> np.ndarray:
        """``int_0^1 G(q_a + s d) d ds`` by 3-point Gauss-Legendre: the base's twist along the segment."""
        s, w = SEGMENT_QUADRATURE
        return sum(wk / 2 * self._inertia(q_a + (sk + 1) / 2 * d)[0] @ d for sk, wk in zip(s, w, strict=True))

    def _centred(self, b: np.ndarray, q: np.ndarray) -> np.ndarray:
        """``b`` shifted so that the system's centre of mass is where the plan started (zero linear momentum)."""
        k = 2 if self.base_spec.kind == "planar" else 3
        b = np.array(b, float)
        b[:k] += (self.com0 - pin.centerOfMass(self.fmodel, self.fdata, self.full(b, q)))[:k]
        return b

    def base_map_jacobians(self, b_a: np.ndarray, q_a: np.ndarray, q: np.ndarray
                           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Derivatives of :meth:`base_from` ``(b_a, q_a, q)``, each (nb, .), base poses perturbed in their
        tangent (``pin.integrate``'s local twist): d/d b_a (nb x nb), d/d q_a and d/d q (nb x n).

        Exact: the twist's derivative from ``d(G a)/dq`` at the Gauss points, ``pin.dIntegrate`` for
        the rotation; the translation follows the centre of mass, ``p = c_0 - R c(q)`` with ``c`` the
        system's centre of mass in the base frame, so ``dv = [c]x dtheta - (dc/dq) dq``.
        """
        d = np.asarray(q, float) - q_a
        nb, n = self.nb, self.nv
        Ta, Tq, tau = np.zeros((nb, n)), np.zeros((nb, n)), np.zeros(nb)
        for sk, wk in zip(*SEGMENT_QUADRATURE, strict=True):  # the twist of _segment_twist and its derivatives
            s = (sk + 1) / 2
            p = q_a + s * d
            G = self._inertia(p)[0]
            dGd = self._twist_derivative(p, d)
            Ta += wk / 2 * (-G + (1 - s) * dGd)
            Tq += wk / 2 * (G + s * dGd)
            tau += wk / 2 * G @ d
        Jb = pin.dIntegrate(self.root, b_a, tau, pin.ArgumentPosition.ARG0)
        Jt = pin.dIntegrate(self.root, b_a, tau, pin.ArgumentPosition.ARG1)
        qn = self.full(pin.neutral(self.root), q)
        c = pin.centerOfMass(self.fmodel, self.fdata, qn)
        C = pin.jacobianCenterOfMass(self.fmodel, self.fdata, qn)[:, nb:]
        if self.base_spec.kind == "planar":
            rot, cross, C = slice(2, 3), np.array([[c[1]], [-c[0]]]), C[:2]
        else:
            rot, cross = slice(3, 6), pin.skew(c)
        out = []
        for Dx in (Jb, Jt @ Ta, Jt @ Tq):
            D = np.zeros((nb, Dx.shape[1]))
            D[rot] = Dx[rot]
            D[: rot.start] = cross @ Dx[rot]
            out.append(D)
        out[2][: rot.start] -= C
        return out[0], out[1], out[2]

    # ---- the ArmModel contract, in the inertial frame --------------------
    def frame_placement(self, q: np.ndarray) -> pin.SE3:
        """The end effector's placement in the inertial frame."""
        return self.kinematics(q)[0]

    def forward(self, q: np.ndarray) -> np.ndarray:
        """Task coordinates of the end effector in the inertial frame."""
        return self.task_vector(self.frame_placement(q))

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """The derivative of :meth:`forward`, (m x nv): ``J*`` near the anchor (see :meth:`kinematics`)."""
        return self.kinematics(q)[1]

    def kinematics(self, q: np.ndarray) -> tuple[pin.SE3, np.ndarray]:
        """End-effector placement (inertial frame) and the derivative of this model's ``forward`` (m x nv).

        Near the anchor (every joint within ``SHORT`` rad of it: the tracker's IK steps) that is the
        generalized Jacobian ``J* = J_m + J_b G(q)``, to O(|q - q_a|); farther (a PMKE window's
        samples) the exact derivative of the base's pose along the segment
        (:meth:`base_map_jacobians`), so that a solver sees the derivative of the constraint it solves.
        """
        J6, placement = frame_jacobian(self.fmodel, self.fdata, self.full(self.base_at(q), q), self.fee)
        if self._near_anchor(q):
            B = self._inertia(q)[0]
        else:  # five times faster than differencing base_at, and exact (they agree to 2e-11)
            B = self.base_map_jacobians(self.b_anchor, self.q_anchor, q)[2]
        J = J6[:, self.nb:] + J6[:, : self.nb] @ B
        return placement, (J[: self.m] if self.m < 6 else J)

    def _near_anchor(self, q: np.ndarray) -> bool:
        """Whether ``q`` is within SHORT of the anchor (or :meth:`approximate` is on): G(q) serves there."""
        return not self._exact_far or np.max(np.abs(np.asarray(q, float) - self.q_anchor)) <= SHORT

    def joint_positions(self, q: np.ndarray) -> np.ndarray:
        """Positions of the base, every joint origin and the end effector (inertial frame), m."""
        return frame_points(self.fmodel, self.fdata, self.full(self.base_at(q), q), self.fee, first=1)

    def geometry_configuration(self, q: np.ndarray, base: np.ndarray | None = None) -> np.ndarray:
        """The floating model's configuration at ``q``, the base at ``base`` (default: where the anchor puts it)."""
        return self.full(self.base_at(q) if base is None else base, q)

    def geometry_velocity_map(self, q: np.ndarray) -> np.ndarray:
        """The derivative of :meth:`geometry_configuration` in the floating model's velocity, (nb + n, n).

        As :meth:`kinematics`: near the anchor ``(G(q), I)``; farther (a PMKE window's samples) the exact
        derivative of the base's pose along the segment from the anchor (:meth:`base_map_jacobians`), so
        a window's clearance gradient is the derivative of the distances it penalises.
        """
        if self._near_anchor(q):
            B = self.base_velocity_map(q)
        else:
            B = self.base_map_jacobians(self.b_anchor, self.q_anchor, q)[2]
        return np.vstack([B, np.eye(self.nv)])

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """``H*(q)``: the whole system's inertia seen from the joints, kg m^2."""
        G, H = self._inertia(q)
        return H[self.nb:, self.nb:] + H[: self.nb, self.nb:].T @ G

    def inertia_derivative(self, q: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``H*(q)`` and ``d(H*(q) a)/dq``, exactly, from one RNEA-derivatives pass of the floating model.

        With ``u = G a`` and ``A = (u, a)``, ``H A = (0, H* a)`` at every q, so with
        ``D = d(H A)/dq`` at fixed A (RNEA at zero speed and gravity) ``du/dq = -H_b^-1 D_top`` and
        ``d(H* a)/dq = D_bottom + G^T D_top``.
        """
        G, _ = self._inertia(q)
        a = np.asarray(a, float)
        D = self._inertia_product_derivative(q, np.concatenate([G @ a, a]))
        return self.mass_matrix(q), D[self.nb:] + G.T @ D[: self.nb]

    def _inertia_product_derivative(self, q: np.ndarray, A: np.ndarray) -> np.ndarray:
        """``d(H(q) A)/dq`` at fixed full acceleration A, joint columns only (RNEA derivatives, zero speed)."""
        qf = self.full(pin.neutral(self.root), q)
        dtau_dq, _, _ = pin.computeRNEADerivatives(self.fmodel, self.fdata, qf, np.zeros(self.fmodel.nv), A)
        return dtau_dq[:, self.nb:].copy()

    def base_map_derivatives(self, q: np.ndarray, a: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``d(G a)/dq`` (nb, n) and ``d(G^T z)/dq`` (n, n) at fixed ``a`` (n,) and ``z`` (nb,), exactly.

        ``H_b G a + H_bm a = 0`` at every q gives ``d(G a)/dq = -H_b^-1 D_top`` with ``D = d(H (Ga, a))/dq``;
        ``G^T z = -H_bm^T y``, ``y = H_b^-1 z``, gives ``d(G^T z)/dq = -D'_bottom - G^T D'_top`` with
        ``D' = d(H (y, 0))/dq``.
        """
        G, H = self._inertia(q)
        y = np.linalg.solve(H[: self.nb, : self.nb], z)
        D2 = self._inertia_product_derivative(q, np.concatenate([y, np.zeros(self.nv)]))
        return self._twist_derivative(q, a), -D2[self.nb:] - G.T @ D2[: self.nb]

    def _twist_derivative(self, q: np.ndarray, a: np.ndarray) -> np.ndarray:
        """``d(G a)/dq`` (nb, n) at fixed ``a``: the first half of :meth:`base_map_derivatives`."""
        G, H = self._inertia(q)
        D = self._inertia_product_derivative(q, np.concatenate([G @ a, a]))
        return -np.linalg.solve(H[: self.nb, : self.nb], D[: self.nb])

    def torques(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Joint torques that give joint accelerations ``a`` with the base free, N m (no gravity).

        The floating model's RNEA ``R(q, (G v, v), (a_b, a))`` with the base's acceleration ``a_b``
        that leaves it unforced (its rows zero): ``H_b a_b = -r_b``, ``r = R(q, (G v, v), (0, a))``, so
        the joint rows are ``r_m + H_bm^T a_b = r_m + G^T r_b``.
        """
        r = self._rnea(q, v, a)
        return r[self.nb:] + self._inertia(q)[0].T @ r[: self.nb]

    def base_acceleration(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """The base's acceleration (own frame) at joint speeds ``v`` and accelerations ``a``, zero momentum."""
        _, H = self._inertia(q)
        return -np.linalg.solve(H[: self.nb, : self.nb], self._rnea(q, v, a)[: self.nb])

    def _rnea(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        G, _ = self._inertia(q)
        qf, vf = self.full(pin.neutral(self.root), q), np.concatenate([G @ v, v])
        return pin.rnea(self.fmodel, self.fdata, qf, vf, np.concatenate([np.zeros(self.nb), a])).copy()

    def torque_derivatives(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, ...]:
        """:meth:`torques` and its Jacobians ``dtau/dq``, ``dtau/dv``, ``dtau/da`` (= ``H*``), exactly.

        With ``a_b`` implicit in ``R_b = 0``, ``dtau/dx = (G^T, I) dR/dx`` for every x; ``R`` sees ``q``
        directly and through the base's twist ``G(q) v``, and ``v`` through both twists.
        """
        nb = self.nb
        G, _ = self._inertia(q)
        qf, vf = self.full(pin.neutral(self.root), q), np.concatenate([G @ v, v])
        af = np.concatenate([self.base_acceleration(q, v, a), a])
        dq, dv, _ = (x.copy() for x in pin.computeRNEADerivatives(self.fmodel, self.fdata, qf, vf, af))
        P = np.hstack([G.T, np.eye(self.nv)])
        tau = P @ self.fdata.tau
        dGv = self.base_map_derivatives(q, v, np.zeros(nb))[0]  # its RNEA pass reuses fdata
        return (tau, P @ (dq[:, nb:] + dv[:, :nb] @ dGv), P @ (dv[:, :nb] @ G + dv[:, nb:]), self.mass_matrix(q))

    def momentum(self, b: np.ndarray, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """The system's linear and angular momentum about its centre of mass (world frame), from
        Pinocchio's centroidal momentum with the base's twist ``G(q) qd``: (6,), kg m/s and kg m^2/s."""
        return self.momentum_of_twist(b, q, self._inertia(q)[0] @ qd, qd)

    def momentum_of_twist(self, b: np.ndarray, q: np.ndarray, twist: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """The system's momentum (as :meth:`momentum`) with a given base twist (its own frame)."""
        h = pin.computeCentroidalMomentum(self.fmodel, self.fdata, self.full(b, q), np.concatenate([twist, qd]))
        return np.concatenate([h.linear, h.angular])

    def describe(self) -> dict:
        """The arm's description and the base's."""
        out = self.arm.describe()
        s = self.base_spec
        out["base"] = {"type": "free", "kind": s.kind, "mass": s.mass, "inertia": s.inertia.tolist(),
                       "pose": s.pose.tolist()}
        return out


def mounted(arm: pin.Model, root: pin.JointModel, name: str, body: pin.Inertia | None = None
            ) -> tuple[pin.Model, pin.Model]:
    """``arm`` on a ``root`` joint carrying ``body`` (Pinocchio's ``appendModel`` adds the arm's root link to
    it): the root joint alone (pose arithmetic) and the whole model."""
    base, fid = base_model(root, name, body)
    return pin.Model(base), pin.appendModel(base, arm, fid, pin.SE3.Identity())


def base_model(root: pin.JointModel, name: str, body: pin.Inertia | None = None) -> tuple[pin.Model, int]:
    """A model of the ``root`` joint alone (carrying ``body``) and the frame an arm is appended at."""
    base = pin.Model()
    jid = base.addJoint(0, root, pin.SE3.Identity(), name)
    if body is not None:
        base.appendBodyToJoint(jid, body, pin.SE3.Identity())
    return base, base.addFrame(pin.Frame(name, jid, 0, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
