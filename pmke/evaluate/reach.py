"""Can this arm do this task at all? Checked before any planning, by the arm itself.

- :func:`check_model`: the mass matrix is positive definite at ``q_init`` (a
  massless arm, or a joint that moves no mass, would make every energy 0), and
  the task Jacobian can have full rank (an ``xyz`` task on a planar arm cannot).
- :func:`check_reachable`: an inverse-kinematics pass follows the path sample by
  sample within the joint position limits (Gauss-Newton, warm-started from the
  previous sample, restarted from spread-out configurations where that fails);
  the first sample no configuration reaches within 1e-6 m is refused with its
  time and point. This is what "reachable" means for the planners, unlike a
  bound from link lengths (which is loose: 1.09 m for a Panda that stops at 0.95 m).
- :func:`check_clear_path`: no sample of the path puts the end effector inside an obstacle of
  the scene (the end-effector frame's origin, at the samples the reach pass checks).
"""

from __future__ import annotations

import coal
import numpy as np

from pmke.exceptions import PathError, RobotError
from pmke.model.interface import ArmModel, project
from pmke.paths.curves import TimedPath

MAX_SAMPLES = 2000  # the IK pass checks at most this many samples (evenly spaced, the last included)
RESTARTS = 24
REACH_TOL = 1e-6  # m (and rad for orientation rows)


def check_model(robot: ArmModel, q_init: np.ndarray) -> None:
    """RobotError when the arm's inertia or its task Jacobian is degenerate (see the module docstring)."""
    M = robot.mass_matrix(q_init)
    w, V = np.linalg.eigh(M)
    if not w[0] > 1e-12 * max(w[-1], 1e-300):
        joint = robot.joints[int(np.argmax(np.abs(V[:, 0])))].name
        raise RobotError(f"{robot.name}: the mass matrix is not positive definite at q_init (smallest eigenvalue "
                         f"{w[0]:.3g} kg m^2, mostly joint {joint}): some joint moves no mass")
    rng = np.random.default_rng(0)
    lo, hi = _box(robot)
    ranks = [np.linalg.matrix_rank(robot.jacobian(q), tol=1e-9) for q in [q_init, *rng.uniform(lo, hi, (4, robot.nv))]]
    if max(ranks) < robot.m:
        raise RobotError(f"robot.task: {robot.task} needs {robot.m} independent end-effector directions, but "
                         f"{robot.name} moves its end effector in only {max(ranks)} (use a smaller task space)")


def _box(robot: ArmModel) -> tuple[np.ndarray, np.ndarray]:
    """The joint position box, with +-pi for joints without limits."""
    return np.where(np.isfinite(robot.lower), robot.lower, -np.pi), np.where(np.isfinite(robot.upper), robot.upper,
                                                                              np.pi)


def _ik(robot: ArmModel, q: np.ndarray, x: np.ndarray, iters: int = 30) -> tuple[np.ndarray, float]:
    """Damped Gauss-Newton onto x(q) = x within the joint limits: (q, remaining task error)."""
    q = project(robot, q, x, iters, tol=1e-9, damping=1e-6, within_limits=True)[0]
    return q, float(np.max(np.abs(robot.task_error(robot.kinematics(q)[0], x))))


def _checked_times(path: TimedPath, dt: float) -> np.ndarray:
    """The sample times the checks look at: at most MAX_SAMPLES, evenly spaced, the last included, s."""
    n = path.steps(dt)
    return np.unique(np.append(np.arange(0, n + 1, max(1, int(np.ceil(n / MAX_SAMPLES)))), n)) * dt


def check_reachable(robot: ArmModel, path: TimedPath, q_init: np.ndarray, dt: float) -> None:
    """PathError at the first sample (of up to :data:`MAX_SAMPLES`) that no configuration within the limits reaches."""
    t = _checked_times(path, dt)
    xs = path.sample(t)[0]
    rng = np.random.default_rng(0)
    lo, hi = _box(robot)
    q = np.asarray(q_init, float)
    for ti, x in zip(t, xs, strict=True):
        q1, err = _ik(robot, q, x)
        tries = 0
        while err > REACH_TOL and tries < RESTARTS:
            q1, err = _ik(robot, rng.uniform(lo, hi), x, iters=60)
            tries += 1
        if err > REACH_TOL:
            point = ", ".join(f"{v:.4f}" for v in x[: 2 if robot.task == "xy" else 3])
            raise PathError(f"path leaves the reach of {robot.name} at t = {ti:.2f} s: no configuration within the "
                            f"joint limits puts the end effector at ({point}) (closest {err:.3g} m)")
        q = q1


def check_clear_path(robot: ArmModel, path: TimedPath, q_init: np.ndarray, dt: float) -> None:
    """PathError at the first sample whose end-effector point lies inside an obstacle of ``robot.collision``
    (for an ``xy`` task, the point at the end effector's height at ``q_init``)."""
    cm = getattr(robot, "collision", None)
    if cm is None or not cm.obstacles:
        return
    times = _checked_times(path, dt)
    xs = path.sample(times)[0]
    point, req = coal.Sphere(1e-9), coal.DistanceRequest()
    shapes = [(ob, ob.geometry(), coal.Transform3s(ob.placement.rotation, ob.placement.translation))
              for ob in cm.obstacles]
    height = float(robot.frame_placement(q_init).translation[2])
    for ti, x in zip(times, xs, strict=True):
        p = np.append(x[:2], height) if robot.task == "xy" else np.asarray(x[:3], float)
        at = coal.Transform3s(np.eye(3), p)
        for ob, shape, pose in shapes:
            res = coal.DistanceResult()
            if coal.distance(point, at, shape, pose, req, res) < 0:
                where = ", ".join(f"{v:.4f}" for v in p)
                raise PathError(f"path runs into obstacle '{ob.name}' at t = {ti:.2f} s: the end effector would be "
                                f"at ({where}), inside it")
