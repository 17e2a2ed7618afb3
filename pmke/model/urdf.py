"""Reading a URDF before Pinocchio builds it: well-formedness and physical sense.

Pinocchio takes a URDF on trust, and yourdfpy's parser recovers from broken XML,
so a model is checked here first. Each problem is one :class:`RobotError` line
naming the file and the link or joint at fault:

- malformed XML, or a file yourdfpy cannot read; no movable joint;
- a link with a negative mass, or an inertia tensor that is not positive
  definite or breaks the triangle inequality (each principal moment at most the
  sum of the other two). Two idioms are accepted: mass 0 with a zero tensor (a
  massless frame link, as many URDFs write it) and a positive mass with a zero
  tensor (a point mass). An arm that is massless as a whole is caught later: its
  mass matrix is not positive definite (:func:`pmke.model.robot.check_mass_matrix`);
- a revolute or prismatic joint with ``lower > upper``, or a non-positive
  ``velocity`` limit.

:func:`read_urdf` also returns the ``<mimic>`` relations, which the model honours.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path
from xml.etree import ElementTree

import numpy as np

from pmke.exceptions import RobotError

_MOVABLE = ("revolute", "continuous", "prismatic")


@dataclass(frozen=True)
class UrdfFacts:
    """What pmke needs from the file beyond Pinocchio's model: mimic relations (joint -> the joint it follows)."""

    name: str
    mimics: dict[str, str]


def read_urdf(path: Path) -> UrdfFacts:
    """Parse and check a URDF (see the module docstring); RobotError on the first problem."""
    import yourdfpy

    if not path.is_file():
        raise RobotError(f"{path}: no such URDF file")
    try:  # yourdfpy's parser recovers from broken XML, so check well-formedness first
        ElementTree.parse(path)
    except ElementTree.ParseError as exc:
        raise RobotError(f"{path}: malformed URDF (XML): {exc}") from None
    except OSError as exc:
        raise RobotError(f"{path}: cannot read: {exc.strerror}") from None
    logging.getLogger("yourdfpy").setLevel(logging.CRITICAL)
    try:
        urdf = yourdfpy.URDF.load(str(path), load_meshes=False, build_scene_graph=False)
    except Exception as exc:  # lxml and yourdfpy raise many kinds
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise RobotError(f"{path}: malformed URDF: {first}") from None
    joints = [j for j in urdf.robot.joints if j.type in _MOVABLE]
    if not joints:
        raise RobotError(f"{path}: the URDF has no movable joint")
    moving = _moved_links(urdf.robot.joints)
    for link in urdf.robot.links:
        if link.name in moving:  # the base and what is fixed to it never move: their inertia plays no part
            _check_inertial(path, link)
    for joint in joints:
        _check_limits(path, joint)
    mimics = {j.name: j.mimic.joint for j in joints if j.mimic is not None}
    return UrdfFacts(urdf.robot.name or path.stem, mimics)


def _moved_links(joints: list) -> set[str]:
    """The links some movable joint moves: the child of each movable joint and everything below it."""
    children: dict[str, list[str]] = {}
    for j in joints:
        children.setdefault(j.parent, []).append(j.child)
    todo = [j.child for j in joints if j.type in _MOVABLE]
    moved: set[str] = set()
    while todo:
        link = todo.pop()
        if link not in moved:
            moved.add(link)
            todo += children.get(link, [])
    return moved


def _check_inertial(path: Path, link) -> None:
    inertial = link.inertial
    if inertial is None:
        return
    mass = inertial.mass if inertial.mass is not None else 0.0
    inertia = np.asarray(inertial.inertia if inertial.inertia is not None else np.zeros((3, 3)), float)
    if not np.isfinite(mass) or mass < 0:
        raise RobotError(f"{path}: link '{link.name}' has mass {mass} kg; a mass must be >= 0")
    if not np.all(np.isfinite(inertia)):
        raise RobotError(f"{path}: link '{link.name}' has a non-finite inertia")
    if not np.any(inertia):
        return  # a point mass, or a massless frame link
    if mass == 0:
        raise RobotError(f"{path}: link '{link.name}' has an inertia but mass 0 kg; a mass must be > 0")
    moments = np.linalg.eigvalsh(0.5 * (inertia + inertia.T))
    scale = float(np.max(np.abs(moments)))
    if moments[0] <= 1e-12 * scale:
        raise RobotError(f"{path}: link '{link.name}': inertia tensor is not positive definite "
                         f"(principal moments {', '.join(f'{m:.3g}' for m in moments)} kg m^2)")
    if moments[2] > moments[0] + moments[1] + 1e-9 * scale:
        raise RobotError(f"{path}: link '{link.name}': inertia breaks the triangle inequality "
                         f"({moments[2]:.3g} > {moments[0]:.3g} + {moments[1]:.3g} kg m^2)")


def _check_limits(path: Path, joint) -> None:
    limit = joint.limit
    if limit is None:
        return
    if joint.type != "continuous" and limit.lower is not None and limit.upper is not None \
            and limit.lower > limit.upper:
        raise RobotError(f"{path}: joint '{joint.name}': lower limit {limit.lower} is above upper limit {limit.upper}")
    if limit.velocity is not None and not limit.velocity > 0:
        raise RobotError(f"{path}: joint '{joint.name}': velocity limit {limit.velocity} must be > 0")
