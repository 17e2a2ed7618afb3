"""Collision geometry: the arm's own links, a free base's body and the scene's obstacles.

Built with Pinocchio's ``GeometryModel`` from the URDF's ``<collision>`` elements; distances
come from coal. Every mesh is replaced by its convex hull (coal's GJK/EPA then gives a signed
distance: the depth, negative, where two bodies overlap), which contains the mesh, so a
distance is never larger than the true one.

Pairs (:func:`build_pairs`): every two bodies that can move relative to each other, less

- two bodies on the same joint, or both fixed to the world (the link on the table and the
  table);
- bodies next to each other across one moving joint (on a joint and on its parent joint: a link
  and its parent link, with whatever is fixed to either);
- pairs the arm's SRDF disables (``<disable_collisions>``), and ``disabled_pairs``;
- with ``self: false``, every pair of two links of the arm (obstacles still count).

A signed distance ``d`` between bodies A and B, with witness points ``p_a``, ``p_b`` and the
unit normal ``n`` from A to B, is ``d = n . (p_b - p_a)``; its rate is
``d_dot = n . (v_b(p_b) - v_a(p_a))``, the points' velocities from Pinocchio's joint
Jacobians (:meth:`CollisionModel.gradients`).

Units: m, rad.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import coal
import numpy as np
import pinocchio as pin

from pmke.exceptions import ConfigError
from pmke.model.inertia_bound import joint_travel

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
GJK_TOLERANCE = 1e-9  # m
_BOX_GUESS, _DEFAULT_GUESS = coal.GJKInitialGuess.BoundingVolumeGuess, coal.GJKInitialGuess.DefaultGuess
SHAPES = ("box", "sphere", "cylinder", "capsule", "plane", "mesh")


@dataclass(frozen=True)
class CollisionSettings:
    """``robot.collision``: self-collision on or off, the clearance the planners keep (``margin``, m), the
    distance beyond the margin where they start to slow an approach (``influence``, m), the damper's speed
    (``damper_speed``, m/s: the fastest approach at the influence distance), the SRDF and extra pairs.
    ``avoid`` false: the planners ignore the geometry (collision-blind), the verdict still checks it."""

    self_collision: bool = True
    margin: float = 0.005
    influence: float = 0.1
    damper_speed: float = 0.5
    srdf: str | None = None
    disabled_pairs: tuple[tuple[str, str], ...] = ()
    avoid: bool = True


@dataclass(frozen=True)
class Obstacle:
    """One body of the scene, fixed in the world: ``shape`` with its ``size`` numbers (box: x, y, z; sphere:
    r; cylinder and capsule: r, length along their z; plane: normal x, y, z and offset, solid where
    ``n . x <= offset``; mesh: scale), its ``placement`` in the world and, for a mesh, its ``file``."""

    name: str
    shape: str
    size: tuple[float, ...]
    placement: pin.SE3 = field(compare=False)
    file: str | None = None

    def geometry(self) -> coal.CollisionGeometry:
        s = self.size
        if self.shape == "box":
            return coal.Box(*s)
        if self.shape == "sphere":
            return coal.Sphere(s[0])
        if self.shape == "cylinder":
            return coal.Cylinder(s[0], s[1])
        if self.shape == "capsule":
            return coal.Capsule(s[0], s[1])
        if self.shape == "plane":
            n = np.asarray(s[:3], float)
            return coal.Halfspace(n / np.linalg.norm(n), s[3] / np.linalg.norm(n))
        mesh = coal.MeshLoader().load(self.file, np.full(3, s[0]))
        return convex(mesh)

    def as_dict(self) -> dict:
        """The obstacle as a ``scene`` entry (pose as xyz and quat x, y, z, w): result.json and the replay read it."""
        s = list(self.size)
        keys = {"box": lambda: {"size": s}, "sphere": lambda: {"radius": s[0]},
                "cylinder": lambda: {"radius": s[0], "length": s[1]},
                "capsule": lambda: {"radius": s[0], "length": s[1]},
                "plane": lambda: {"normal": s[:3], "offset": s[3]},
                "mesh": lambda: {"file": self.file, "scale": s[0]}}[self.shape]()
        pose = {} if self.shape == "plane" else {
            "xyz": self.placement.translation.tolist(),
            "quat": pin.Quaternion(self.placement.rotation).coeffs().tolist()}
        return {"name": self.name, "shape": self.shape, **keys, **pose}


def convex(geometry: coal.CollisionGeometry) -> coal.CollisionGeometry:
    """A mesh's convex hull (other shapes as they are)."""
    if isinstance(geometry, coal.BVHModelBase):
        geometry.buildConvexHull(True, "Qt")
        return geometry.convex
    return geometry


@dataclass
class Nearest:
    """The closest pair at one configuration: signed distance (m), the pair's names, witness points and normal."""

    distance: float
    pair: tuple[str, str]
    index: int


class CollisionModel:
    """A Pinocchio model with its collision geometry and the pairs checked (see the module docstring).

    Args:
        pmodel: the Pinocchio model whose configurations are checked (the arm's, or the floating model).
        geom: its collision ``GeometryModel``, obstacles included, pairs already filtered.
        settings: the section's values.
        obstacles: the scene's bodies (already in ``geom``).
    """

    def __init__(self, pmodel: pin.Model, geom: pin.GeometryModel, settings: CollisionSettings,
                 obstacles: tuple[Obstacle, ...] = ()) -> None:
        self.pmodel, self.geom, self.settings, self.obstacles = pmodel, geom, settings, obstacles
        self.data = pmodel.createData()
        self.gdata = pin.GeometryData(geom)
        # the results' proxies, taken once: they read the live results, five times faster than the container
        self._results = list(self.gdata.distanceResults)
        objects = geom.geometryObjects
        self.body = [body_name(pmodel, g) for g in objects]
        self._parent_joint = [int(g.parentJoint) for g in objects]
        self.pairs = np.array([[p.first, p.second] for p in geom.collisionPairs], int).reshape(-1, 2)
        self._pair_joints = [(self._parent_joint[a], self._parent_joint[b]) for a, b in self.pairs.tolist()]
        self._first, self._second = self.pairs[:, 0].copy(), self.pairs[:, 1].copy()  # step_bound's, contiguous
        self.names = [(self.body[a], self.body[b]) for a, b in self.pairs]
        self._guesses([_bounded(g.geometry) for g in objects])
        self._reach = _reach_coefficients(pmodel, geom)
        self._unbounded = not np.all(np.isfinite(self._reach))
        # the largest coefficient of any pair's bound, per coordinate: one dot product bounds every pair at once
        pair_reach = self._reach[self._first] + self._reach[self._second]
        self.worst_reach = (None if self._unbounded or not len(self.pairs)
                            else pair_reach.max(axis=0) * (1 + 1e-12))

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        del state["_results"]  # proxies into this object's results, which a copy (a thread's arm) does not share
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._results = list(self.gdata.distanceResults)

    def _guesses(self, bounded: list[bool]) -> None:
        """Tight GJK tolerances (the gradients use the witness points), and GJK started from the two bodies'
        bounding-box centres, not from the request's last answer (Pinocchio's default): a distance is then a
        function of the configuration alone, so a window replayed in the online worker reads the tick's bits,
        and nearly as fast (a halfspace has no centre; coal solves its pairs in closed form anyway)."""
        with warnings.catch_warnings():  # coal marks the flag deprecated, yet Pinocchio's requests set it
            warnings.simplefilter("ignore", DeprecationWarning)
            for req, (a, b) in zip(self.gdata.distanceRequests, self.pairs, strict=True):
                req.gjk_tolerance = req.epa_tolerance = GJK_TOLERANCE
                req.enable_cached_gjk_guess = False
                req.gjk_initial_guess = _BOX_GUESS if bounded[a] and bounded[b] else _DEFAULT_GUESS

    @property
    def margin(self) -> float:
        return self.settings.margin

    @property
    def avoided(self) -> bool:
        """Whether the planners avoid collisions (``robot.collision.avoid``), not just report them."""
        return self.settings.avoid

    def __len__(self) -> int:
        return len(self.pairs)

    def distances(self, qpin: np.ndarray) -> np.ndarray:
        """Signed distance of every pair at the model configuration ``qpin``, m."""
        if not len(self.pairs):
            return np.zeros(0)
        pin.computeDistances(self.pmodel, self.data, self.geom, self.gdata, qpin)
        return np.array([r.min_distance for r in self._results])

    def distances_of(self, qpin: np.ndarray, rows: np.ndarray) -> np.ndarray:
        """The signed distances of the pairs ``rows`` alone at ``qpin``, m: :meth:`distances`'s for those pairs, to
        the bit (the same query a pair; coal starts each from the bodies, not from its last answer)."""
        pin.updateGeometryPlacements(self.pmodel, self.data, self.geom, self.gdata, qpin)
        return np.array([pin.computeDistance(self.geom, self.gdata, int(k)).min_distance for k in rows])

    def nearest(self, qpin: np.ndarray) -> Nearest | None:
        """The closest pair at ``qpin`` (None when there is no pair)."""
        d = self.distances(qpin)
        if not d.size:
            return None
        k = int(np.argmin(d))
        return Nearest(float(d[k]), self.names[k], k)

    def gradients(self, qpin: np.ndarray, rows: np.ndarray) -> np.ndarray:
        """``d d_k / d v`` (len(rows), model nv) of the pairs ``rows`` at ``qpin``, after :meth:`distances` there.

        ``v`` is the model's velocity: a displacement ``dv`` changes ``d_k`` by ``grad_k . dv`` to first order.
        Each body's row is ``n . (J_p - [l]x J_w)`` (its joint's Jacobian moved to the witness point, lever
        ``l`` from the joint's origin); A's row is B's less A's.
        """
        pin.computeJointJacobians(self.pmodel, self.data, qpin)
        out = np.zeros((len(rows), self.pmodel.nv))
        joints: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # a joint's Jacobian halves and origin, once a call
        for r, k in enumerate(rows.tolist()):
            res = self._results[k]
            n = np.asarray(res.normal, float)
            row = 0.0  # as 0 - a + b: the first body's term enters negated
            for j, p, first in ((self._pair_joints[k][0], res.getNearestPoint1(), True),
                                (self._pair_joints[k][1], res.getNearestPoint2(), False)):
                if j == 0:
                    continue
                if j not in joints:
                    J = pin.getJointJacobian(self.pmodel, self.data, j, _LWA)
                    joints[j] = (J[:3], J[3:], self.data.oMi[j].translation)
                Jv, Jw, origin = joints[j]
                term = n @ (Jv - pin.skew(np.asarray(p, float) - origin) @ Jw)
                row = row - term if first else row + term
            out[r] = row
        return out

    def worst_step_bound(self, q0: np.ndarray, q1: np.ndarray) -> float:
        """A bound (m) on how much any pair's distance can fall between ``q0`` and ``q1``, at least every pair's
        :meth:`step_bound` (``worst_reach @ |dv|``, rounded up): one dot product where that needs one a pair;
        inf where some body's reach is not bounded."""
        if self.worst_reach is None:
            return np.inf
        return float(self.worst_reach @ np.abs(pin.difference(self.pmodel, q0, q1))) * (1 + 1e-12) + 1e-15

    def step_bound(self, q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
        """For every pair, a bound (m) on how much its distance can fall between ``q0`` and ``q1`` (model
        configurations) along Pinocchio's interpolation: the sum of the two bodies' largest point displacements,
        ``sum_k |dv_k| (R_k + 1)`` with ``R_k`` the farthest any point of the body can be from joint k."""
        dv = np.abs(pin.difference(self.pmodel, q0, q1))
        if self._unbounded:  # an endless slide: inf where it is carried and moved, inf * 0 = 0 where not
            with np.errstate(invalid="ignore"):
                move = np.nansum(self._reach * dv, axis=1)
        else:
            move = self._reach @ dv
        return move[self._first] + move[self._second]


def _bounded(geometry: coal.CollisionGeometry) -> bool:
    """Whether the body has a finite bounding box (computed here: the initial guesses read its centre)."""
    geometry.computeLocalAABB()
    return bool(np.isfinite(geometry.aabb_radius))


def body_name(pmodel: pin.Model, g: pin.GeometryObject) -> str:
    """The link a geometry object belongs to (its parent frame's name), or the obstacle's own name."""
    if g.parentJoint == 0 and g.parentFrame == 0:
        return g.name
    return pmodel.frames[g.parentFrame].name


def _reach_coefficients(pmodel: pin.Model, geom: pin.GeometryModel) -> np.ndarray:
    """(n objects, nv): ``R_k + 1`` for each velocity coordinate k that moves the object, else 0.

    ``R_k``: the joint placements' lengths from joint k out to the object's joint, plus the travel of any
    sliding joint on the way (it carries the object farther out) and the object's offset and bounding
    radius; a configuration-independent bound on any of its points' distance from k. A mimic joint moves
    with its primary at ``|scaling|`` times its speed, so its share goes on the primary's coordinate. A
    sliding joint without finite travel gives inf (no bound).
    """
    out = np.zeros((len(geom.geometryObjects), pmodel.nv))
    primary = dict(zip(pmodel.mimicking_joints, pmodel.mimicked_joints, strict=True))
    for i, g in enumerate(geom.geometryObjects):
        g.geometry.computeLocalAABB()
        radius = float(g.geometry.aabb_radius) + float(np.linalg.norm(g.geometry.aabb_center))
        if not np.isfinite(radius):  # an unbounded body (a plane) is fixed in the world
            continue
        reach = radius + float(np.linalg.norm(g.placement.translation))
        j = g.parentJoint
        while j > 0:
            jm = pmodel.joints[j]
            if j in primary:
                out[i, pmodel.joints[primary[j]].idx_v] += abs(jm.extract().scaling) * (reach + 1.0)
            else:
                out[i, jm.idx_v: jm.idx_v + jm.nv] += reach + 1.0
            reach += float(np.linalg.norm(pmodel.jointPlacements[j].translation)) + joint_travel(pmodel, j)
            j = pmodel.parents[j]
    return out


def build_pairs(pmodel: pin.Model, geom: pin.GeometryModel, settings: CollisionSettings,
                obstacle_names: set[str], srdf: str | None) -> None:
    """Fill ``geom``'s collision pairs by the module docstring's rules (obstacles: ``obstacle_names``)."""
    objects = geom.geometryObjects
    links = {body_name(pmodel, g) for g in objects} | {f.name for f in pmodel.frames if f.type == pin.FrameType.BODY}
    for a, b in settings.disabled_pairs:
        for name in (a, b):
            if name not in links:
                raise ConfigError(f"robot.collision.disabled_pairs: '{name}' is not a link of the arm nor an "
                                  f"obstacle")
    disabled = {frozenset(p) for p in settings.disabled_pairs}
    geom.removeAllCollisionPairs()
    for i in range(len(objects)):
        for k in range(i + 1, len(objects)):
            a, b = objects[i], objects[k]
            na, nb = body_name(pmodel, a), body_name(pmodel, b)
            ja, jb = a.parentJoint, b.parentJoint
            if ja == jb or frozenset((na, nb)) in disabled:
                continue
            arm_pair = na not in obstacle_names and nb not in obstacle_names
            if arm_pair and not settings.self_collision:
                continue
            if arm_pair and ((pmodel.parents[ja] == jb and ja > 0) or (pmodel.parents[jb] == ja and jb > 0)):
                continue  # two links next to each other across one joint
            geom.addCollisionPair(pin.CollisionPair(i, k))
    if srdf and settings.self_collision:
        pin.removeCollisionPairs(pmodel, geom, srdf)


def add_obstacles(geom: pin.GeometryModel, obstacles: tuple[Obstacle, ...]) -> None:
    """The scene's bodies, on the world (joint 0, frame 0)."""
    for ob in obstacles:
        geom.addGeometryObject(pin.GeometryObject(ob.name, 0, 0, ob.placement, ob.geometry()))


def arm_geometry(urdf: str, package_dirs: tuple[str, ...], locked_joints: tuple[str, ...]) -> pin.GeometryModel:
    """The URDF's collision geometry on the arm's (reduced) model, meshes as convex hulls."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # Pinocchio warns of package dirs given twice
        full = pin.buildModelFromUrdf(urdf, mimic=True)
        geom = pin.buildGeomFromUrdf(full, urdf, pin.COLLISION, list(package_dirs))
    if locked_joints:
        ids = sorted(full.getJointId(n) for n in locked_joints)
        _, geom = pin.buildReducedModel(full, geom, ids, pin.neutral(full))
    convexify(geom)
    return geom


def base_body(size: tuple[float, float, float], centre: np.ndarray, frame: int, base: pin.Model
              ) -> pin.GeometryModel:
    """A free base's body as collision geometry: the box of ``robot.base.size`` at ``centre`` (base frame, m;
    :func:`pmke.model.base_pose.body_centre`), on the base's ``frame`` of the root model ``base``."""
    geom = pin.GeometryModel()
    joint = base.frames[frame].parentJoint
    geom.addGeometryObject(pin.GeometryObject("base_body", joint, frame, pin.SE3(np.eye(3), np.asarray(centre, float)),
                                              coal.Box(*size)))
    return geom


def convexify(geom: pin.GeometryModel) -> None:
    """Every mesh of ``geom`` replaced by its convex hull."""
    for g in geom.geometryObjects:
        g.geometry = convex(g.geometry)


def collision_model(robot, settings: CollisionSettings, obstacles: tuple[Obstacle, ...] = (),
                    srdf: str | None = None) -> CollisionModel | None:
    """The collision model of a loaded arm (a :class:`pmke.model.robot.Robot` or a free-floating one) and a scene.

    None when nothing is to be checked: no pair remains (no geometry, or self-collision off and no scene).
    """
    from pmke.model.floating import base_model

    free = robot.free_base
    arm = robot if free is None else free.arm
    geom = arm_geometry(str(arm.urdf), arm.package_dirs, arm.locked_joints) if arm.urdf else pin.GeometryModel()
    pmodel = arm.model
    if free is not None:
        spec = free.base_spec
        root = pin.JointModelPlanar() if spec.kind == "planar" else pin.JointModelFreeFlyer()
        base, fid = base_model(root, "floating_base")
        pmodel, geom = pin.appendModel(base, arm.model, base_body(spec.size, spec.body_centre(), fid, base), geom, fid,
                                       pin.SE3.Identity())
    taken = {g.name for g in geom.geometryObjects} | {f.name for f in pmodel.frames}
    for ob in obstacles:
        if ob.name in taken:
            raise ConfigError(f"scene: obstacle name '{ob.name}' is already a link or body of {robot.name}")
    add_obstacles(geom, obstacles)
    build_pairs(pmodel, geom, settings, {ob.name for ob in obstacles}, srdf)
    if not len(geom.collisionPairs):
        return None
    return CollisionModel(pmodel, geom, settings, obstacles)


def avoided(model) -> CollisionModel | None:
    """The model's collision model when its planners are to avoid collisions, else None."""
    cm = getattr(model, "collision", None)
    return cm if cm is not None and cm.avoided else None
