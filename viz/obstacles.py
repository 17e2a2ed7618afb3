"""The scene's obstacles as the replay and the strobe draw them, read from a result's ``config["scene"]``.

Each obstacle is a dict in the run file's syntax (:func:`pmke.model.collision.Obstacle.as_dict`): ``name``,
``shape`` (box ``size`` full lengths; sphere ``radius``; cylinder and capsule ``radius`` and ``length``
along their own z, centred; plane ``normal`` and ``offset``, solid where ``n . x <= offset``; mesh
``file`` and ``scale``) and, but for a plane, its pose ``xyz`` (m) and ``quat`` (x, y, z, w) in the
world. The replay draws them see-through grey under ``scene/obstacles/NAME`` in each run's group
(the node's transform is the obstacle's pose; the shape's own placement, such as meshcat's y-axis
cylinder turned onto z, is in the object's matrix), one in the collision pair tinted red; the strobe
draws their footprints seen from above.

Units: m.
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

import meshcat
import meshcat.geometry as mg
import numpy as np
import pinocchio as pin
import trimesh

from pmke.exceptions import ResultError
from pmke_viz.runs import Run

OBSTACLE_COLOR = 0x9A9CA4  # neutral grey
OBSTACLE_OPACITY = 0.45
HIT_OBSTACLE_COLOR = 0xE0403C  # an obstacle in the run's collision pair
PLANE_SLAB = (2.0, 2.0, 0.01)  # m: a plane is drawn as this slab, its top face on the plane
_CAPSULE_SEGMENTS = 24  # around and along a capsule's mesh: light, still round


def scene_of(run: Run) -> list[dict[str, Any]]:
    """The obstacles of the run's resolved config (none for results without a scene)."""
    scene = (run.meta.get("config") or {}).get("scene")
    return [ob for ob in scene if isinstance(ob, dict)] if isinstance(scene, list) else []


def hit_bodies(run: Run) -> set[str]:
    """The two bodies (link, obstacle or ``floating_base`` names) of the run's first contact; empty if none."""
    pair = (run.meta.get("collision") or {}).get("pair")
    return {str(b) for b in pair} if isinstance(pair, list) else set()


def margin_of(run: Run) -> float | None:
    """The clearance the planners keep, ``config.robot.collision.margin`` (m), or None."""
    sec = ((run.meta.get("config") or {}).get("robot") or {}).get("collision")
    value = sec.get("margin") if isinstance(sec, dict) else None
    return float(value) if isinstance(value, (int, float)) else None


def pose(ob: dict[str, Any]) -> np.ndarray:
    """The obstacle's 4 x 4 pose in the world (a plane has none: see :func:`plane_pose`)."""
    xyz = [float(v) for v in ob.get("xyz") or (0.0, 0.0, 0.0)]
    quat = [float(v) for v in ob.get("quat") or (0.0, 0.0, 0.0, 1.0)]
    return pin.XYZQUATToSE3(np.array(xyz + quat)).homogeneous


def plane_pose(ob: dict[str, Any], near: np.ndarray) -> np.ndarray:
    """Pose of a plane's slab (:data:`PLANE_SLAB`): z along the unit normal, centred under the point of the
    plane nearest ``near`` (m, world), half the slab's thickness inside the solid."""
    n = np.asarray(ob["normal"], float)
    unit, d = n / np.linalg.norm(n), float(ob.get("offset", 0.0)) / np.linalg.norm(n)
    on_plane = near - (unit @ near - d) * unit
    T = np.eye(4)
    T[:3, :3] = pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), unit).toRotationMatrix()
    T[:3, 3] = on_plane - 0.5 * PLANE_SLAB[2] * unit
    return T


class _Placed(mg.Geometry):
    """A meshcat geometry with its own placement: ``intrinsic`` (4 x 4) in the object's matrix."""

    def __init__(self, inner: mg.Geometry, intrinsic: np.ndarray) -> None:
        super().__init__()
        self.inner, self.uuid = inner, inner.uuid
        self.intrinsic = np.asarray(intrinsic, float)

    def intrinsic_transform(self) -> np.ndarray:
        return self.intrinsic.T  # meshcat flattens row by row, three.js reads column by column

    def lower(self, object_data: Any) -> Any:
        return self.inner.lower(object_data)


_TURN_Y_TO_Z = np.array([[1.0, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]])  # x by +90 deg


def geometry(ob: dict[str, Any]) -> mg.Geometry:
    """The meshcat geometry of an obstacle in its own frame."""
    shape = ob["shape"]
    if shape == "box":
        return mg.Box([float(v) for v in ob["size"]])
    if shape == "sphere":
        return mg.Sphere(float(ob["radius"]))
    if shape == "cylinder":  # meshcat's cylinder stands along y
        return _Placed(mg.Cylinder(float(ob["length"]), float(ob["radius"])), _TURN_Y_TO_Z)
    if shape == "capsule":
        mesh = trimesh.creation.capsule(height=float(ob["length"]), radius=float(ob["radius"]),
                                        count=[_CAPSULE_SEGMENTS, _CAPSULE_SEGMENTS])
        return _stl(mesh)
    if shape == "plane":
        return mg.Box(list(PLANE_SLAB))
    if shape == "mesh":
        return _Placed(_mesh_file(_mesh_path(ob)), np.diag([*[float(ob.get("scale", 1.0))] * 3, 1.0]))
    raise ValueError(f"obstacle '{ob.get('name')}': unknown shape '{shape}'")


def _mesh_path(ob: dict[str, Any]) -> Path:
    """A mesh obstacle's file, which result.json names by its absolute path: a moved result may have lost it."""
    path = Path(str(ob.get("file")))
    if not path.is_file():
        raise ResultError(f"obstacle '{ob.get('name')}': no such mesh file {path}")
    return path


def _mesh_file(path: Path) -> mg.Geometry:
    suffix = path.suffix.lower()
    if suffix == ".stl":
        return mg.StlMeshGeometry.from_file(str(path))
    if suffix == ".obj":
        return mg.ObjMeshGeometry.from_file(str(path))
    if suffix == ".dae":  # as geometry, so that meshcat uses our material, not the file's
        return mg.DaeMeshGeometry.from_file(str(path))
    return _stl(trimesh.load(path, force="mesh"))  # e.g. .ply


def _stl(mesh: trimesh.Trimesh) -> mg.Geometry:
    return mg.StlMeshGeometry.from_stream(io.BytesIO(mesh.export(file_type="stl")))


def draw_obstacles(node: meshcat.Visualizer, run: Run, near: np.ndarray) -> list[str]:
    """Draw the run's obstacles under ``node`` (``NAME`` each), the one in its collision pair red; return
    the names drawn. ``near``: a point (m, world) to centre planes' slabs under."""
    hit, drawn = hit_bodies(run), []
    for ob in scene_of(run):
        name = str(ob.get("name") or f"obstacle{len(drawn)}")
        colour = HIT_OBSTACLE_COLOR if name in hit else OBSTACLE_COLOR
        material = mg.MeshLambertMaterial(color=colour, transparent=True,
                                          opacity=OBSTACLE_OPACITY + (0.15 if name in hit else 0.0))
        node[name].set_object(geometry(ob), material)
        node[name].set_transform(plane_pose(ob, near) if ob["shape"] == "plane" else pose(ob))
        drawn.append(name)
    return drawn


def bound_points(ob: dict[str, Any]) -> np.ndarray:
    """Corners (8 x 3, world, m) of a bounded obstacle's box in its own frame, for framing; none for a plane."""
    shape = ob["shape"]
    if shape == "plane":
        return np.zeros((0, 3))
    if shape == "box":
        half = 0.5 * np.asarray(ob["size"], float)
        lo, hi = -half, half
    elif shape == "sphere":
        hi = np.full(3, float(ob["radius"]))
        lo = -hi
    elif shape in ("cylinder", "capsule"):
        r, h = float(ob["radius"]), 0.5 * float(ob["length"]) + (float(ob["radius"]) if shape == "capsule" else 0.0)
        lo, hi = np.array([-r, -r, -h]), np.array([r, r, h])
    else:
        bounds = trimesh.load(_mesh_path(ob), force="mesh").bounds * float(ob.get("scale", 1.0))
        lo, hi = bounds
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    T = pose(ob)
    return corners @ T[:3, :3].T + T[:3, 3]


def footprint(ob: dict[str, Any]) -> tuple[str, np.ndarray, float] | None:
    """What an obstacle covers seen from above (world x, y; m): ``("circle", centre, radius)`` for a sphere and
    an upright cylinder or capsule, ``("polygon", corners (k x 2), 0)`` for a box; None for what does not
    project simply (a plane, a mesh, a tilted cylinder or capsule)."""
    shape, T = ob["shape"], pose(ob)
    if shape == "sphere" or (shape in ("cylinder", "capsule") and abs(T[2, 2]) > 1 - 1e-6):
        return "circle", T[:2, 3].copy(), float(ob["radius"])
    if shape == "box":
        return "polygon", convex_hull(bound_points(ob)[:, :2]), 0.0
    return None


def convex_hull(points: np.ndarray) -> np.ndarray:
    """The convex hull of 2D points (k x 2), counter-clockwise (Andrew's monotone chain)."""
    pts = sorted({(round(float(x), 12), round(float(y), 12)) for x, y in points})
    if len(pts) < 3:
        return np.array(pts, float)

    def half(seq: list) -> list:
        out: list = []
        for p in seq:
            while len(out) >= 2 and ((out[-1][0] - out[-2][0]) * (p[1] - out[-2][1])
                                     - (out[-1][1] - out[-2][1]) * (p[0] - out[-2][0])) <= 0:
                out.pop()
            out.append(p)
        return out[:-1]

    return np.array(half(pts) + half(pts[::-1]), float)
