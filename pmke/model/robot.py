"""A fixed-base arm as pmke sees it: a Pinocchio model plus an end-effector task.

:class:`Robot` is the fixed-base implementation of :class:`pmke.model.ArmModel`.
Model versus data as in Pinocchio: it owns one ``pin.Model`` and one private
``pin.Data`` workspace and exposes the evaluations the planners need as methods
over a joint vector ``q``; every evaluation is returned as a value (a copy),
never as a reference into the workspace. Joint vectors are *angles* (one real
number per degree of freedom, rad or m), also for continuous joints, which
Pinocchio stores as (cos, sin); :meth:`Robot.to_pin` converts. On this chart
Pinocchio's ``integrate``/``difference`` are ``q + v`` and ``q1 - q0`` with
continuous joints left unwrapped, which is what a trajectory needs.

Task spaces (rows of the task vector ``x``):

- ``xy``: planar position of the end-effector frame in the world, m (2 rows);
- ``xyz``: position, m (3 rows);
- ``pose``: position, m, and orientation as a rotation vector ``log3(R)``,
  rad (6 rows). Orientation errors are ``log3(R_ref R^T)``, in the world frame.
"""

from __future__ import annotations

import dataclasses
import os
import sys
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from pmke.exceptions import RobotError, expect_path
from pmke.model import registry
from pmke.model.urdf import read_urdf

TASK_ROWS = {"xy": 2, "xyz": 3, "pose": 6}
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


DEFAULT_MAX_ACCELERATION = 5.0  # rad/s^2 or m/s^2, for a joint whose arm gives none (docs/limits.md)


@dataclass(frozen=True)
class JointInfo:
    """One degree of freedom: name, kind and limits (rad or m, rad/s or m/s, rad/s^2 or m/s^2, N m or N)."""

    name: str
    kind: str
    lower: float
    upper: float
    velocity: float
    acceleration: float = DEFAULT_MAX_ACCELERATION
    continuous: bool = False  # a revolute joint without position limits (Pinocchio's unbounded joint)
    effort: float = np.inf  # the URDF's <limit effort>; none (or 0) is no limit


class Robot:
    """An arm with an end-effector frame and a task space (its base fixed: ``free_base`` is None).

    Args:
        model: Pinocchio model (only 1-DOF joints: revolute, continuous, prismatic).
        ee_frame: name of the end-effector frame.
        task: ``xy``, ``xyz`` or ``pose``.
        name: display name.
        urdf: where the model came from, and ``package_dirs`` to resolve its meshes.
        locked_joints: the URDF's joints held fixed and left out of ``model``.
    """

    free_base = None  # the free-base capability (pmke.model.floating.FloatingArm's); a fixed base has none

    def __init__(
        self,
        model: pin.Model,
        ee_frame: str,
        task: str = "xyz",
        name: str = "robot",
        urdf: Path | None = None,
        package_dirs: tuple[str, ...] = (),
        locked_joints: tuple[str, ...] = (),
    ) -> None:
        if task not in TASK_ROWS:
            raise RobotError(f"unknown task space '{task}'; use one of {', '.join(TASK_ROWS)}")
        if not model.existFrame(ee_frame):
            raise RobotError(f"frame '{ee_frame}' is not in the model of {name}")
        self.model, self.name, self.task, self.ee_frame = model, name, task, ee_frame
        self.urdf, self.package_dirs, self.locked_joints = urdf, package_dirs, tuple(locked_joints)
        self.mimics: dict[str, str] = {}  # mimic joint -> the joint it follows
        self.torque_weights: np.ndarray | None = None  # W of the torque cost (None: identity)
        self.motors = None  # pmke.model.motors.Motors of the electrical cost (None: the assumed motors)
        self.collision = None  # pmke.model.collision.CollisionModel (None: no geometry is checked)
        self._data = model.createData()
        self.frame_id = frame_id_of(model, ee_frame)
        self.joints = _joint_infos(model, name)
        self.nv = model.nv
        self.m = TASK_ROWS[task]
        self._lower = np.tril_indices(self.nv, -1)
        self._map_configuration()
        self._model_no_gravity = pin.Model(model)
        self._model_no_gravity.gravity = pin.Motion.Zero()
        self._data_no_gravity = self._model_no_gravity.createData()

    # ---- construction -------------------------------------------------
    def _map_configuration(self) -> None:
        direct_q, direct_v, cos_q, cont_v = [], [], [], []
        for j in self.model.joints[1:]:
            if j.nv == 0:  # a mimic joint: no coordinate of its own
                continue
            if j.nq == 1:
                direct_q.append(j.idx_q)
                direct_v.append(j.idx_v)
            else:
                cos_q.append(j.idx_q)
                cont_v.append(j.idx_v)
        self._direct_q, self._direct_v = np.array(direct_q, int), np.array(direct_v, int)
        self._cos_q, self._cont_v = np.array(cos_q, int), np.array(cont_v, int)
        self._identity_map = not cos_q and direct_q == list(range(self.model.nq))

    @property
    def lower(self) -> np.ndarray:
        return np.array([j.lower for j in self.joints])

    @property
    def upper(self) -> np.ndarray:
        return np.array([j.upper for j in self.joints])

    @property
    def velocity_limit(self) -> np.ndarray:
        return np.array([j.velocity for j in self.joints])

    @property
    def acceleration_limit(self) -> np.ndarray:
        return np.array([j.acceleration for j in self.joints])

    @property
    def effort_limit(self) -> np.ndarray:
        return np.array([j.effort for j in self.joints])

    def set_effort_limit(self, values: np.ndarray | float) -> None:
        """Per-joint effort limits, N m or N (a number applies to every joint): ``robot.max_effort``."""
        values = np.broadcast_to(np.asarray(values, float), (self.nv,))
        self.joints = [dataclasses.replace(j, effort=float(e)) for j, e in zip(self.joints, values, strict=True)]

    def set_acceleration_limit(self, values: np.ndarray | float) -> None:
        """Per-joint acceleration limits, rad/s^2 or m/s^2 (a number applies to every joint)."""
        values = np.broadcast_to(np.asarray(values, float), (self.nv,))
        self.joints = [dataclasses.replace(j, acceleration=float(a)) for j, a in zip(self.joints, values, strict=True)]

    def to_pin(self, q: np.ndarray) -> np.ndarray:
        """Joint angles (nv) to Pinocchio's configuration vector (nq)."""
        if self._identity_map:
            return q
        qp = np.empty(self.model.nq)
        qp[self._direct_q] = q[self._direct_v]
        qp[self._cos_q] = np.cos(q[self._cont_v])
        qp[self._cos_q + 1] = np.sin(q[self._cont_v])
        return qp

    # ---- configuration arithmetic ---------------------------------------
    def integrate(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The configuration reached from ``q`` by the displacement ``v`` (rad or m); rows broadcast."""
        return np.asarray(q, float) + v

    def difference(self, q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
        """The displacement ``v`` with ``integrate(q0, v) = q1`` (rad or m); rows broadcast."""
        return np.asarray(q1, float) - q0

    # ---- kinematics ---------------------------------------------------
    def frame_placement(self, q: np.ndarray) -> pin.SE3:
        """World placement of the end-effector frame at ``q``."""
        pin.framesForwardKinematics(self.model, self._data, self.to_pin(q))
        return pin.SE3(self._data.oMf[self.frame_id])

    def joint_positions(self, q: np.ndarray) -> np.ndarray:
        """World positions (njoints + 1, 3) of the universe, every joint origin and the end effector, m."""
        return frame_points(self.model, self._data, self.to_pin(np.asarray(q, float)), self.frame_id)

    def task_vector(self, placement: pin.SE3) -> np.ndarray:
        """Task coordinates of a placement (m, and rad for ``pose``)."""
        p = placement.translation
        if self.task == "xy":
            return p[:2].copy()
        if self.task == "xyz":
            return p.copy()
        return np.concatenate([p, pin.log3(placement.rotation)])

    def forward(self, q: np.ndarray) -> np.ndarray:
        """Task coordinates ``x(q)`` of the end effector."""
        return self.task_vector(self.frame_placement(q))

    def kinematics(self, q: np.ndarray) -> tuple[pin.SE3, np.ndarray]:
        """End-effector placement and task Jacobian ``J`` (m x nv) at ``q``, one pass (both copies)."""
        J6, placement = frame_jacobian(self.model, self._data, self.to_pin(q), self.frame_id)
        return placement, (J6[: self.m] if self.m < 6 else J6)

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """Task Jacobian: d x / d q, world-aligned, (m x nv)."""
        return self.kinematics(q)[1]

    def task_error(self, placement: pin.SE3, x_ref: np.ndarray) -> np.ndarray:
        """``x_ref - x``; for ``pose`` the orientation part is ``log3(R_ref R^T)``."""
        p = placement.translation
        if self.task == "xy":
            return x_ref - p[:2]
        if self.task == "xyz":
            return x_ref - p
        r_ref = pin.exp3(x_ref[3:])
        return np.concatenate([x_ref[:3] - p, pin.log3(r_ref @ placement.rotation.T)])

    def geometry_configuration(self, q: np.ndarray, base: np.ndarray | None = None) -> np.ndarray:
        """The configuration of the model the collision geometry hangs on (a fixed base: Pinocchio's ``q``)."""
        return self.to_pin(np.asarray(q, float))

    def geometry_velocity_map(self, q: np.ndarray) -> np.ndarray | None:
        """That model's velocity per unit joint speed (a fixed base: None, the identity)."""
        return None

    # ---- dynamics -----------------------------------------------------
    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Joint-space inertia matrix ``M(q)`` (CRBA), symmetric, kg m^2."""
        return symmetric(pin.crba(self.model, self._data, self.to_pin(q)), self._lower)

    def inertia_derivative(self, q: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``M(q)`` and ``d(M(q) a)/dq`` at fixed ``a`` from one RNEA-derivatives pass.

        With zero velocity and gravity, ``tau = M(q) a``: ``d tau / d a`` is ``M`` itself.
        """
        dtau_dq, _, dtau_da = pin.computeRNEADerivatives(
            self._model_no_gravity, self._data_no_gravity, self.to_pin(q), np.zeros(self.nv), a
        )
        return symmetric(dtau_da, self._lower), dtau_dq.copy()

    @property
    def gravity(self) -> np.ndarray:
        """Gravity's acceleration in the world frame, m/s^2 (default Pinocchio's -9.81 z)."""
        return self.model.gravity.linear.copy()

    def set_gravity(self, g: np.ndarray) -> None:
        self.model.gravity = pin.Motion(np.asarray(g, float), np.zeros(3))

    def torques(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Joint torques ``tau = M(q) a + C(q, v) v + g(q)`` (N m, or N for sliding joints): Pinocchio's RNEA."""
        return pin.rnea(self.model, self._data, self.to_pin(q), v, a).copy()

    def torque_derivatives(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, ...]:
        """``tau`` and its Jacobians ``dtau/dq``, ``dtau/dv``, ``dtau/da`` (= M) from one RNEA-derivatives pass."""
        dq, dv, da = pin.computeRNEADerivatives(self.model, self._data, self.to_pin(q), v, a)
        return self._data.tau.copy(), dq.copy(), dv.copy(), symmetric(da, self._lower)

    def describe(self) -> dict:
        """Joints, limits, frames, DOF and the redundancy of each task space."""
        return {
            "name": self.name,
            "dof": self.nv,
            "ee_frame": self.ee_frame,
            "joints": [j.__dict__ for j in self.joints],
            "frames": [f.name for f in self.model.frames],
            "redundancy": {t: self.nv - r for t, r in TASK_ROWS.items()},
        }


def frame_jacobian(model: pin.Model, data: pin.Data, qpin: np.ndarray, fid: int) -> tuple[np.ndarray, pin.SE3]:
    """Frame ``fid``'s Jacobian (6 x nv, world-aligned) and placement at Pinocchio's configuration ``qpin``."""
    J6 = pin.computeFrameJacobian(model, data, qpin, fid, _LWA)
    return J6, pin.updateFramePlacement(model, data, fid)  # a copy (returned by value), not a view of data


def frame_points(model: pin.Model, data: pin.Data, qpin: np.ndarray, fid: int, first: int = 0) -> np.ndarray:
    """World positions of joints ``first``.. (0: the universe) and of frame ``fid`` at ``qpin``, m."""
    pin.forwardKinematics(model, data, qpin)
    pin.updateFramePlacement(model, data, fid)
    return np.array([data.oMi[j].translation for j in range(first, model.njoints)] + [data.oMf[fid].translation])


def symmetric(upper: np.ndarray, lower: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """A copy of ``upper`` with its strict lower triangle (indices ``lower``) mirrored from the upper one: Pinocchio's
    CRBA and RNEA derivatives fill only the upper triangle of the mass matrix."""
    M = upper.copy()
    M[lower] = M.T[lower]
    return M


def frame_id_of(model: pin.Model, name: str) -> int:
    """Id of the frame called ``name``; a body frame wins where names repeat."""
    ids = [i for i, f in enumerate(model.frames) if f.name == name]
    bodies = [i for i in ids if model.frames[i].type == pin.FrameType.BODY]
    return (bodies or ids)[0]


def _joint_infos(model: pin.Model, name: str, acceleration: tuple[float, ...] = ()) -> list[JointInfo]:
    """The planned degrees of freedom (mimic joints follow theirs and are left out)."""
    infos = []
    for jid in range(1, model.njoints):
        j = model.joints[jid]
        if j.nv == 0 and j.shortname() == "JointModelMimic":
            continue
        if j.nv != 1 or j.nq not in (1, 2):
            raise RobotError(f"{name}: joint '{model.names[jid]}' ({j.shortname()}) is not a 1-DOF joint")
        kind = j.shortname().replace("JointModel", "")
        lo, hi = -np.inf, np.inf
        if j.nq == 1 and model.lowerPositionLimit[j.idx_q] > -1e10:  # URDFs write "no limit" as huge numbers
            lo, hi = float(model.lowerPositionLimit[j.idx_q]), float(model.upperPositionLimit[j.idx_q])
        vel = float(model.velocityLimit[j.idx_v]) if model.velocityLimit[j.idx_v] > 0 else np.inf
        acc = acceleration[len(infos)] if len(acceleration) > len(infos) else DEFAULT_MAX_ACCELERATION
        effort = float(model.effortLimit[j.idx_v])
        infos.append(JointInfo(model.names[jid], kind, lo, hi, vel, acc, continuous=j.nq == 2,
                               effort=effort if 0 < effort < 1e10 else np.inf))
    return infos


def resolve(source: str, base: Path | None = None) -> tuple[Path, registry.ArmEntry | None]:
    """A URDF path (relative to ``base``) or an example-robot-data arm name."""
    looks_like_file = source.endswith((".urdf", ".xml")) or "/" in source or "\\" in source
    if looks_like_file:
        path = Path(source)
        if not path.is_absolute() and base is not None:
            path = base / path
        return path, None
    entry = registry.lookup(source)
    return registry.robots_dir() / entry.urdf, entry


def load_robot(
    source: str,
    ee_frame: str | None = None,
    task: str = "xyz",
    locked_joints: list[str] | None = None,
    base: Path | None = None,
) -> Robot:
    """Load an arm from a URDF path or an example-robot-data name.

    Args:
        source: URDF path (resolved against ``base``) or a name such as ``panda``.
        ee_frame: end-effector frame; default: the registry's, else the model's last frame.
        task: task space, ``xy``, ``xyz`` or ``pose``.
        locked_joints: joints held at their neutral value (default: the registry's,
            such as Panda's fingers).
    """
    path, entry = resolve(expect_path("robot", source, RobotError), base)
    facts = read_urdf(path)
    package_dirs: tuple[str, ...] = (str(path.parent),)
    if entry is not None:
        package_dirs = (str(registry.share_dir()),)
    model = build_model(path)
    locked = list(locked_joints) if locked_joints is not None else list(entry.locked_joints if entry else ())
    if locked:
        locked = lock_closure(locked, facts.mimics)
        missing = [n for n in locked if not model.existJointName(n)]
        if missing:
            raise RobotError(f"locked joint '{missing[0]}' is not in the model of {path.name}")
        ids = sorted(model.getJointId(n) for n in locked)
        model = pin.buildReducedModel(model, ids, pin.neutral(model))
    if model.nv == 0:
        raise RobotError(f"{path}: the model has no movable joint left")
    if ee_frame is None:
        ee_frame = entry.ee_frame if entry else model.frames[len(model.frames) - 1].name
    robot = Robot(model, ee_frame, task, name=entry.name if entry else facts.name, urdf=path,
                  package_dirs=package_dirs, locked_joints=tuple(locked))
    robot.mimics = {k: v for k, v in facts.mimics.items() if model.existJointName(k)}
    if entry is not None and entry.max_acceleration:  # the arm's joints; unlocked gripper joints keep the default
        arm = list(entry.max_acceleration[: robot.nv])
        robot.set_acceleration_limit(arm + [j.acceleration for j in robot.joints[len(arm):]])
    return robot


def build_model(path: Path) -> pin.Model:
    """Pinocchio's model of a URDF, ``<mimic>`` joints built as mimic joints (no coordinate of their own).

    urdfdom writes its complaints straight to the process's stderr; they are caught here and
    the first becomes part of the one-line RobotError instead.
    """
    with _c_stderr() as said:
        try:
            return pin.buildModelFromUrdf(str(path), mimic=True)
        except Exception as exc:
            failure = str(exc).splitlines()[0]
            first = next((ln.split("Error:", 1)[1].strip() for ln in said().splitlines() if "Error:" in ln), None)
    raise RobotError(f"{path}: Pinocchio cannot build the model: {first or failure}")


@contextmanager
def _c_stderr() -> Iterator[Callable[[], str]]:
    """Capture what C++ code writes to file descriptor 2; yields a function returning the text so far."""
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile(mode="w+b") as sink:
        os.dup2(sink.fileno(), 2)

        def text() -> str:
            sink.seek(0)
            return sink.read().decode("utf-8", "replace")

        try:
            yield text
        finally:
            os.dup2(saved, 2)
            os.close(saved)


def lock_closure(locked: list[str], mimics: dict[str, str]) -> list[str]:
    """``locked`` without repeats, plus every joint that mimics a locked one (it cannot move alone)."""
    out = list(dict.fromkeys(locked))
    out += [m for m, primary in mimics.items() if primary in out and m not in out]
    return out
