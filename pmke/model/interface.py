"""The arm behind a small interface: what planners, costs and metrics may ask of a model.

:class:`ArmModel` is the whole contract. :class:`pmke.model.robot.Robot` (a fixed-base
Pinocchio arm) implements it; a free-floating arm is a second implementation.
Planner code touches a model only through these members, so it never assumes a
kind of base or of joint:

- configuration arithmetic: ``integrate(q, v)`` and ``difference(q0, q1)``
  (rad or m; every ``q + dq`` and every finite difference of configurations in
  pmke goes through them);
- kinematics: ``kinematics(q) -> (placement, J)``, ``forward``, ``jacobian``,
  ``task_vector``, ``task_error`` (m, and rad for orientation rows);
- dynamics: ``mass_matrix(q)`` (kg m^2) and ``inertia_derivative(q, a)``,
  which gives ``M(q)`` and ``d(M(q) a)/dq``; ``torques(q, v, a)`` (inverse dynamics
  with the arm's gravity, N m) and ``torque_derivatives(q, v, a)``;
- limits: ``lower``, ``upper`` (rad or m), ``velocity_limit`` (rad/s or m/s),
  ``acceleration_limit`` (rad/s^2 or m/s^2) and ``effort_limit`` (N m or N; inf: none).

Evaluations are values: a caller may keep or change what it gets back.

Algorithms over any model are functions here, as in Pinocchio (:func:`project`).
"""

from __future__ import annotations

import functools
import math
from typing import Protocol, runtime_checkable

import numpy as np
import pinocchio as pin

from pmke.linalg import solve_vector


@runtime_checkable
class ArmModel(Protocol):
    """A manipulator with an end-effector task (see the module docstring)."""

    name: str
    task: str  # "xy", "xyz" or "pose"
    nv: int  # degrees of freedom planned
    m: int  # task rows
    # the one optional capability: a free-floating base (pmke.model.floating.FloatingArm), None on a fixed one
    free_base: object | None

    @property
    def lower(self) -> np.ndarray: ...
    @property
    def upper(self) -> np.ndarray: ...
    @property
    def velocity_limit(self) -> np.ndarray: ...
    @property
    def acceleration_limit(self) -> np.ndarray: ...
    @property
    def effort_limit(self) -> np.ndarray: ...

    def integrate(self, q: np.ndarray, v: np.ndarray) -> np.ndarray: ...
    def difference(self, q0: np.ndarray, q1: np.ndarray) -> np.ndarray: ...
    def kinematics(self, q: np.ndarray) -> tuple[pin.SE3, np.ndarray]: ...
    def forward(self, q: np.ndarray) -> np.ndarray: ...
    def jacobian(self, q: np.ndarray) -> np.ndarray: ...
    def task_vector(self, placement: pin.SE3) -> np.ndarray: ...
    def task_error(self, placement: pin.SE3, x_ref: np.ndarray) -> np.ndarray: ...
    def mass_matrix(self, q: np.ndarray) -> np.ndarray: ...
    def inertia_derivative(self, q: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]: ...
    def torques(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray: ...
    def torque_derivatives(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, ...]: ...


def project(model: ArmModel, q: np.ndarray, x: np.ndarray, iters: int = 15, tol: float = 1e-11,
            max_step: float = 0.5, damping: float = 1e-12, within_limits: bool = False) -> tuple[np.ndarray, bool]:
    """Gauss-Newton onto ``x(q) = x`` by minimum-norm steps of at most ``max_step`` (rad or m).

    ``damping`` regularises ``J J^T``; ``within_limits`` clips every iterate to the
    joint position limits. Returns the configuration and whether the task error
    fell below 1e-9.
    """
    return project_with_jacobian(model, q, x, iters, tol, max_step, damping, within_limits)[:2]


def project_with_jacobian(model: ArmModel, q: np.ndarray, x: np.ndarray, iters: int = 15, tol: float = 1e-11,
                          max_step: float = 0.5, damping: float = 1e-12, within_limits: bool = False
                          ) -> tuple[np.ndarray, bool, np.ndarray | None]:
    """:func:`project`, and the task Jacobian at the answer where the iterations met ``tol`` (else None): a
    caller that needs it next (a continuation step) saves a kinematics pass."""
    q = np.array(q, float)
    # the methods, not np.max or np.linalg.norm (the same arithmetic on these fresh, contiguous vectors): their
    # wrappers cost more than the numbers
    reg = damping * _identity(model.m)
    for _ in range(iters):
        placement, J = model.kinematics(q)
        e = model.task_error(placement, x)
        if np.abs(e).max() < tol:
            return q, True, J
        step = J.T @ solve_vector(J @ J.T + reg, e)
        norm = math.sqrt(step.dot(step))
        q = model.integrate(q, step * (max_step / norm) if norm > max_step else step)
        if within_limits:
            q = np.clip(q, model.lower, model.upper)
    e = model.task_error(model.kinematics(q)[0], x)
    return q, bool(np.all(np.isfinite(q)) and np.max(np.abs(e)) < 1e-9), None


def project_rows(model: ArmModel, Q: np.ndarray, X: np.ndarray, iters: int = 15, tol: float = 1e-11,
                 max_step: float = 0.5, damping: float = 1e-12) -> tuple[np.ndarray, np.ndarray]:
    """:func:`project` of every row of ``Q`` onto its row of ``X`` at once.

    The same Gauss-Newton iterates, row by row; the linear algebra of all rows is one
    batched solve, so long motions pay the Python overhead once per iteration, not
    once per row. Returns the rows and a mask of those whose task error fell below 1e-9.
    """
    Q = np.array(Q, float)
    m = model.m
    active = np.arange(len(Q))
    for _ in range(iters + 1):
        errors, jacobians = [], []
        for i in active:
            placement, J = model.kinematics(Q[i])
            errors.append(model.task_error(placement, X[i]))
            jacobians.append(J)
        if not errors:
            break
        E, J = np.array(errors), np.array(jacobians)
        done = np.max(np.abs(E), axis=1) < tol
        if _ == iters:
            break
        active, E, J = active[~done], E[~done], J[~done]
        if not len(active):
            break
        JJ = J @ J.transpose(0, 2, 1) + damping * np.eye(m)
        step = np.einsum("kmi,km->ki", J, np.linalg.solve(JJ, E[..., None])[..., 0])
        norm = np.linalg.norm(step, axis=1, keepdims=True)
        Q[active] = model.integrate(Q[active], step * np.minimum(1.0, max_step / np.maximum(norm, 1e-300)))
    err = np.array([np.max(np.abs(model.task_error(model.kinematics(q)[0], x))) for q, x in zip(Q, X, strict=True)])
    return Q, np.all(np.isfinite(Q), axis=1) & (err < 1e-9)


@functools.cache
def _identity(m: int) -> np.ndarray:
    """The m x m identity, read-only, made once (``np.eye`` costs more than the projection's 2x2 solve)."""
    eye = np.eye(m)
    eye.setflags(write=False)
    return eye


def redundancy(model: ArmModel) -> int:
    """Degrees of freedom left once the task is met (nv - m); 0 or less: nothing to optimise."""
    return model.nv - model.m
