"""The ``robot.collision`` and ``scene`` sections of a run file.

::

    robot:
      collision: {self: true, margin: 0.01, srdf: my_arm.srdf, disabled_pairs: [[link_a, link_b]]}
    scene:
      - {name: table, shape: plane, normal: [0, 0, 1], offset: 0.0}   # solid where n . x <= offset
      - {name: crate, shape: box, size: [0.2, 0.3, 0.4], xyz: [0.5, 0.2, 0.2], rpy: [0, 0, 0.3]}
      - {name: ball, shape: sphere, radius: 0.05, xyz: [0.4, -0.2, 0.3]}
      - {name: post, shape: cylinder, radius: 0.03, length: 0.6, xyz: [0.3, 0.4, 0.3]}   # axis along its z
      - {name: rail, shape: capsule, radius: 0.02, length: 0.2, xyz: [0.6, 0, 0.5], quat: [0, 0, 0, 1]}
      - {name: jig, shape: mesh, file: jig.stl, scale: 1.0, xyz: [0.5, -0.3, 0.0]}

``robot.collision`` (every key optional): ``self`` (default true: the arm's links against each
other, wherever the URDF has collision geometry), ``margin`` (m, the clearance the planners keep,
default 0.005), ``influence`` (m beyond the margin where an approach starts to be slowed, default
0.1), ``damper_speed`` (m/s, the fastest approach allowed at the influence distance, default 0.5),
``srdf`` (a file whose ``<disable_collisions>`` pairs are skipped; default the registry's for an
arm loaded by name), ``disabled_pairs`` (more pairs of link or obstacle names to skip) and
``avoid`` (default true; false: the planners are collision-blind, the verdict still checks).

Obstacles are fixed in the world frame; a pose is ``xyz`` (m) with ``rpy`` (rad) or ``quat``
(x, y, z, w), not both. Mesh files resolve against the run file's folder.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from pmke.config.fields import Field, validate_section
from pmke.exceptions import ConfigError, did_you_mean
from pmke.model.collision import SHAPES, CollisionSettings, Obstacle, collision_model

COLLISION_FIELDS = {
    "self": Field("bool", True),
    "margin": Field("float", 0.005, check=lambda v: None if v >= 0 else "must be >= 0 (m)"),
    "influence": Field("float", 0.1, check=lambda v: None if v > 0 else "must be > 0 (m)"),
    "damper_speed": Field("float", 0.5, check=lambda v: None if v > 0 else "must be > 0 (m/s)"),
    "srdf": Field("str", None),
    "avoid": Field("bool", True),
}  # and disabled_pairs, a list of name pairs

POSE_FIELDS = {"name": Field("str", None), "shape": Field("str"), "xyz": Field("floats", None),
         "rpy": Field("floats", None), "quat": Field("floats", None)}
SHAPE_FIELDS = {
    "box": {"size": Field("floats")},
    "sphere": {"radius": Field("float")},
    "cylinder": {"radius": Field("float"), "length": Field("float")},
    "capsule": {"radius": Field("float"), "length": Field("float")},
    "plane": {"normal": Field("floats"), "offset": Field("float", 0.0)},
    "mesh": {"file": Field("str"), "scale": Field("float", 1.0)},
}


def collision_section(raw: Any, base: Path | None, default_srdf: str | None) -> tuple[CollisionSettings, str | None]:
    """The settings of ``robot.collision`` and the SRDF file to apply (checked to exist)."""
    if raw is not None and not isinstance(raw, dict):
        raise ConfigError(f"robot.collision: expected a mapping {{self, margin, srdf, disabled_pairs}}, got "
                          f"{type(raw).__name__}")
    if isinstance(raw, dict) and "disabled_pairs" in raw:
        raw = dict(raw)
        pairs = _pairs(raw.pop("disabled_pairs"))
    else:
        pairs = ()
    sec = validate_section("robot.collision", raw, COLLISION_FIELDS)
    srdf = default_srdf
    if sec["srdf"] is not None:
        p = Path(sec["srdf"])
        p = p if p.is_absolute() or base is None else (base / p)
        if not p.is_file():
            raise ConfigError(f"robot.collision.srdf: no such file {p}")
        srdf = str(p.resolve())
    settings = CollisionSettings(sec["self"], sec["margin"], sec["influence"], sec["damper_speed"],
                                 srdf if sec["srdf"] is not None else None, pairs, sec["avoid"])
    return settings, srdf


def _pairs(raw: Any) -> tuple[tuple[str, str], ...]:
    where = "robot.collision.disabled_pairs"
    if raw is None:
        return ()
    if not isinstance(raw, list):
        raise ConfigError(f"{where}: expected a list of [link_a, link_b] pairs, got {type(raw).__name__}")
    out = []
    for i, p in enumerate(raw):
        if not (isinstance(p, list) and len(p) == 2 and all(isinstance(x, str) and x for x in p)):
            raise ConfigError(f"{where}[{i}]: expected a pair of two link names [link_a, link_b], got {p!r}"[:200])
        out.append((p[0], p[1]))
    return tuple(out)


def scene_section(raw: Any, base: Path | None) -> tuple[Obstacle, ...]:
    """The obstacles of the ``scene`` section, each checked (see the module docstring)."""
    if raw is None:
        return ()
    if not isinstance(raw, list):
        raise ConfigError(f"scene: expected a list of obstacles, got {type(raw).__name__}")
    out: list[Obstacle] = []
    for i, item in enumerate(raw):
        ob = _obstacle(f"scene[{i}]", item, base, i)
        if any(o.name == ob.name for o in out):
            raise ConfigError(f"scene[{i}].name: '{ob.name}' names two obstacles")
        out.append(ob)
    return tuple(out)


def _obstacle(where: str, raw: Any, base: Path | None, i: int) -> Obstacle:
    if not isinstance(raw, dict):
        raise ConfigError(f"{where}: expected a mapping {{name, shape, ...}}, got {type(raw).__name__}")
    shape = raw.get("shape")
    if shape not in SHAPES:
        raise ConfigError(f"{where}.shape: {'required' if shape is None else repr(shape) + ' is not a shape'}"
                          f"{did_you_mean(shape, SHAPES) if isinstance(shape, str) else ''}; shapes: "
                          f"{', '.join(SHAPES)}")
    fields = {**POSE_FIELDS, **SHAPE_FIELDS[shape]}
    if shape == "plane":  # placed by its normal and offset
        fields = {k: f for k, f in fields.items() if k not in ("xyz", "rpy", "quat")}
    sec = validate_section(where, raw, fields)
    name = sec["name"] or f"{shape}{i}"
    if shape == "box":
        size = _positive(f"{where}.size", sec["size"], 3)
    elif shape == "sphere":
        size = _positive(f"{where}.radius", [sec["radius"]], 1)
    elif shape in ("cylinder", "capsule"):
        size = (*_positive(f"{where}.radius", [sec["radius"]], 1), *_positive(f"{where}.length", [sec["length"]], 1))
    elif shape == "plane":
        n = _vector(f"{where}.normal", sec["normal"], 3)
        if not np.linalg.norm(n) > 1e-9:
            raise ConfigError(f"{where}.normal: must not be zero")
        size = (*n, sec["offset"])
    else:
        size = _positive(f"{where}.scale", [sec["scale"]], 1)
    file = None
    if shape == "mesh":
        p = Path(sec["file"])
        p = p if p.is_absolute() or base is None else base / p
        if not p.is_file():
            raise ConfigError(f"{where}.file: no such mesh file {p}")
        file = str(p.resolve())
    placement = pin.SE3.Identity() if shape == "plane" else _placement(where, sec)
    ob = Obstacle(name, shape, tuple(float(v) for v in size), placement, file)
    if shape == "mesh":
        try:
            ob.geometry()
        except Exception as exc:  # coal's loader: one line of what it could not read
            raise ConfigError(f"{where}.file: cannot read the mesh {p}: {str(exc).splitlines()[0]}") from None
    return ob


def _vector(where: str, v: list[float], n: int) -> np.ndarray:
    if len(v) != n:
        raise ConfigError(f"{where}: give {n} numbers, got {len(v)}")
    return np.asarray(v, float)


def _positive(where: str, v: list[float], n: int) -> tuple[float, ...]:
    v = _vector(where, v, n)
    if not np.all(v > 0):
        raise ConfigError(f"{where}: must be > 0 (m), got {v.tolist() if n > 1 else float(v[0])}")
    return tuple(v.tolist())


def _placement(where: str, sec: dict) -> pin.SE3:
    xyz = _vector(f"{where}.xyz", sec["xyz"], 3) if sec["xyz"] is not None else np.zeros(3)
    if sec["rpy"] is not None and sec["quat"] is not None:
        raise ConfigError(f"{where}: give rpy or quat, not both")
    R = np.eye(3)
    if sec["rpy"] is not None:
        R = pin.rpy.rpyToMatrix(*_vector(f"{where}.rpy", sec["rpy"], 3))
    elif sec["quat"] is not None:
        q = _vector(f"{where}.quat", sec["quat"], 4)
        if not math.isclose(np.linalg.norm(q), 1.0, abs_tol=1e-3):
            raise ConfigError(f"{where}.quat: must be a unit quaternion (x, y, z, w); its norm is "
                              f"{np.linalg.norm(q):.4g}")
        R = pin.Quaternion(q / np.linalg.norm(q)).toRotationMatrix()
    return pin.SE3(R, xyz)


def collision_echo(settings: CollisionSettings | None, obstacles: tuple[Obstacle, ...]) -> dict[str, Any]:
    """The resolved ``robot.collision`` and ``scene`` sections, as result.json records them."""
    out: dict[str, Any] = {}
    if settings is not None:
        out["collision"] = {"self": settings.self_collision, "margin": settings.margin,
                            "influence": settings.influence, "damper_speed": settings.damper_speed,
                            **({"srdf": settings.srdf} if settings.srdf else {}),
                            "disabled_pairs": [list(p) for p in settings.disabled_pairs], "avoid": settings.avoid}
    out["scene"] = [ob.as_dict() for ob in obstacles]
    return out


def attach_collision(robot: Any, raw_collision: Any, raw_scene: Any, base: Path | None, q_init: np.ndarray,
                     default_srdf: str | None) -> dict[str, Any]:
    """Give ``robot`` its collision model (``robot.collision``; None when no pair is left) from the two sections,
    refuse a ``q_init`` in collision or within the margin, and return the sections' echo."""
    settings, srdf = collision_section(raw_collision, base, default_srdf)
    obstacles = scene_section(raw_scene, base)
    robot.collision = cm = collision_model(robot, settings, obstacles, srdf)
    if cm is not None:
        near = cm.nearest(robot.geometry_configuration(q_init))
        if near.distance < settings.margin:
            a, b = near.pair
            state = (f"in collision, {-near.distance * 1e3:.3g} mm deep" if near.distance < 0 else
                     f"{near.distance * 1e3:.3g} mm apart, closer than robot.collision.margin "
                     f"{settings.margin * 1e3:.3g} mm")
            raise ConfigError(f"robot.q_init: {a} and {b} are {state}")
    return collision_echo(settings, obstacles)
