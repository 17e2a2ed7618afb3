"""The arm as geometry: Pinocchio visual models for meshcat, skeleton points for 2D drawings."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np
import pinocchio as pin
import trimesh

import pmke
from pmke.exceptions import RobotError
from pmke.model.robot import build_model


@dataclass(frozen=True)
class ArmGeometry:
    """A kinematic model matching ``robot.model`` and the geometry drawn on it.

    ``visual`` is the URDF's visual model (primitives or .dae/.stl meshes); ``ghost``
    is what the stroboscopic copies are drawn with: the collision model when the URDF
    has one (its meshes are far lighter, and a see-through copy needs no detail),
    else the visual model; parts fixed to the world (the base) are left out.
    ``ghost_stl`` holds, by geometry name, the .stl bytes that replace a ghost mesh file
    when the ghost's meshes together exceed :data:`GHOST_FACES` (:func:`ghost_meshes`).
    """

    model: pin.Model
    visual: pin.GeometryModel
    ghost: pin.GeometryModel
    ghost_stl: dict[str, bytes] = field(default_factory=dict)


# Triangles per ghost arm. A page draws runs x ghosts see-through arms, and a software
# renderer's time grows with their triangles: 24 ghosts of pybullet's 22 k-triangle KUKA
# took Chromium 25-170 s. A see-through copy reads as well with a tenth of them.
GHOST_FACES = 3000
_MIN_FACES = 60  # no ghost mesh is cut below this: a link must keep its outline


@lru_cache(maxsize=8)
def arm_geometry(robot: pmke.Robot) -> ArmGeometry:
    """Build the visual and collision models of ``robot`` from its URDF.

    Geometry is attached to the *full* URDF model, then model and geometry are reduced
    together (``pin.buildReducedModel``) by the joints that :func:`pmke.load_robot`
    locked (e.g. Panda's fingers), at the same neutral reference configuration.
    """
    if robot.urdf is None:
        raise RobotError(f"{robot.name}: no URDF to draw the arm from")
    urdf, dirs = str(robot.urdf), list(robot.package_dirs)
    full = build_model(robot.urdf)  # as the planner's model was built: mimic joints as mimic joints
    try:
        visual = pin.buildGeomFromUrdf(full, urdf, pin.GeometryType.VISUAL, package_dirs=dirs)
        collision = pin.buildGeomFromUrdf(full, urdf, pin.GeometryType.COLLISION, package_dirs=dirs)
    except Exception as exc:  # Pinocchio raises bare RuntimeErrors (missing mesh, bad package://)
        raise RobotError(f"{urdf}: cannot load the geometry: {str(exc).splitlines()[0]}") from None
    locked = sorted(full.getJointId(n) for n in list(full.names)[1:] if not robot.model.existJointName(n))
    model = full
    if locked:
        model, (visual, collision) = pin.buildReducedModel(full, [visual, collision], locked, pin.neutral(full))
    if list(model.names) != list(robot.model.names):
        raise RobotError(f"{urdf}: the reduced model does not match {robot.name}'s joints")
    ghost = collision if collision.ngeoms else visual.copy()
    for g in list(ghost.geometryObjects):
        if g.parentJoint == 0:  # fixed to the world: every copy would stack on the arm's own base
            ghost.removeGeometryObject(g.name)
    for g in ghost.geometryObjects:
        g.overrideMaterial = True  # so that the ghost colour also tints .dae meshes
    return ArmGeometry(model, visual, ghost, ghost_meshes(ghost))


def ghost_meshes(ghost: pin.GeometryModel, faces: int = GHOST_FACES) -> dict[str, bytes]:
    """Decimated .stl bytes for the ghost's .stl/.obj meshes, if together they exceed ``faces``.

    Each mesh keeps its share of ``faces`` (at least ``_MIN_FACES``), by quadric edge
    collapse (trimesh's ``simplify_quadric_decimation``, backed by fast-simplification).
    A mesh trimesh cannot read, a .dae, or one already under its share is left as it is.
    """
    meshes = {}
    for g in ghost.geometryObjects:
        mesh = _read_mesh(g.meshPath) if g.meshPath.lower().endswith((".stl", ".obj")) else None
        if mesh is not None:
            meshes[g.name] = (g.meshPath, len(mesh.faces))
    total = sum(n for _, n in meshes.values())
    if total <= faces:
        return {}
    out = {}
    for name, (path, n) in meshes.items():
        target = max(_MIN_FACES, int(n * faces / total))
        if target < n:
            out[name] = _decimated_stl(path, target)
    return out


@lru_cache(maxsize=64)
def _read_mesh(path: str) -> trimesh.Trimesh | None:
    try:
        mesh = trimesh.load(Path(path), force="mesh")  # merges an .stl's vertices: decimation needs the edges
    except Exception:  # a file trimesh cannot read is drawn from the file, as before
        return None
    return mesh if isinstance(mesh, trimesh.Trimesh) and len(mesh.faces) else None


@lru_cache(maxsize=64)
def _decimated_stl(path: str, faces: int) -> bytes:
    mesh = _read_mesh(path)
    return mesh.simplify_quadric_decimation(face_count=faces).export(file_type="stl")


HIT_RGBA = (1.0, 0.1, 0.1, 1.0)  # a link in the run's collision pair: brighter than any URDF red
HIT_COLOR = sum(int(c * 255) << s for c, s in zip(HIT_RGBA[:3], (16, 8, 0), strict=True))  # as Pinocchio writes it


def link_of(geom: ArmGeometry, g: pin.GeometryObject) -> str:
    """The link (body frame) a geometry object hangs on."""
    return geom.model.frames[g.parentFrame].name


def marked_visual(geom: ArmGeometry, links: frozenset[str]) -> pin.GeometryModel:
    """The arm's visual model with the links ``links`` red (:data:`HIT_RGBA`), for the whole run.

    meshcat draws a .dae file with the file's own materials, so a link drawn from .dae files is drawn
    from its collision geometry instead (the very bodies that touched), in red.
    """
    solid = {link_of(geom, c) for c in geom.ghost.geometryObjects if not c.meshPath.lower().endswith(".dae")}
    out, swapped = pin.GeometryModel(), set()
    for g in geom.visual.geometryObjects:
        g = g.copy()
        link = link_of(geom, g)
        if link in links and g.meshPath.lower().endswith(".dae") and link in solid:
            swapped.add(link)
            continue
        if link in links:
            _paint(g)
        out.addGeometryObject(g)
    for c in geom.ghost.geometryObjects:
        if link_of(geom, c) in swapped:
            c = c.copy()
            c.name += "_collision"
            _paint(c)
            out.addGeometryObject(c)
    return out


def _paint(g: pin.GeometryObject) -> None:
    g.meshColor = np.array(HIT_RGBA)
    g.overrideMaterial = True


def skeleton(robot: pmke.Robot, q: np.ndarray) -> np.ndarray:
    """World positions (k x 3) of the world origin, each joint origin and the end effector.

    Consecutive duplicates (a first joint at the origin) are dropped, so the points are
    the corners of the arm's link polyline.
    """
    pts = robot.joint_positions(q)
    keep = np.r_[True, np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-9]
    return pts[keep]


def ee_positions(robot: pmke.Robot, q: np.ndarray) -> np.ndarray:
    """End-effector positions (N x 3) along a joint trajectory ``q`` (N x n)."""
    return np.array([robot.frame_placement(qi).translation for qi in q])


def reference_points(robot: pmke.Robot, x_ref: np.ndarray, q0: np.ndarray) -> np.ndarray:
    """The reference path in 3D: an ``xy`` path lies at the height of the start pose."""
    if robot.task == "xy":
        z = robot.frame_placement(q0).translation[2]
        return np.column_stack([x_ref[:, :2], np.full(len(x_ref), z)])
    return np.asarray(x_ref[:, :3], float)

