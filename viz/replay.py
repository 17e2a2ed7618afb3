"""Browser replay of planned motions with meshcat: arm, reference path, trace, ghosts, animation.

Each result is drawn in its own group, side by side (along x for planar arms, along y
for 3D arms, seen from the front), in the order given:

- ``robot``: the arm from its URDF visuals, animated in real time (one keyframe per
  IK sample, or every ``stride``-th sample; the clip's rate is ``1 / (dt stride)``);
- ``ghosts/K``: N see-through copies at evenly spaced times, in the result's colour
  (the stroboscopic view of the paper's Figures 4-7);
- ``path``: the reference path (dark dots); ``trace``: the end-effector trace (a line
  in the result's colour);
- ``scene/obstacles/NAME``: the obstacles of the result's ``scene`` section, see-through
  grey (:mod:`pmke_viz.obstacles`). A run that touched something has the links of its first
  contact drawn red for the whole run (and see-through red on its ghosts from the contact
  time on), and the obstacle of that pair tinted red.

The whole scene is shifted so that its centre is at the world origin, which is what
meshcat's orbit camera looks at. The page holds each mesh once, however many runs and
ghosts draw it (:mod:`pmke_viz.page`).
"""

from __future__ import annotations

import html as html_lib
import io
import re
import signal
import time
from dataclasses import dataclass
from pathlib import Path

import coal
import meshcat
import meshcat.geometry as mg
import meshcat.transformations as tf
import numpy as np
import pinocchio as pin
import umsgpack
from meshcat.animation import Animation
from meshcat.commands import SetAnimation
from pinocchio.visualize import MeshcatVisualizer

from pmke_viz.basepose import base_box, base_transforms, box_corners, world_ee, world_skeleton
from pmke_viz.files import write_text_atomic
from pmke_viz.obstacles import bound_points, draw_obstacles, hit_bodies, scene_of
from pmke_viz.page import light_page
from pmke_viz.runs import Run, evenly_spaced
from pmke_viz.scene import HIT_COLOR, arm_geometry, marked_visual, reference_points
from pmke_viz.style import DEFAULT_GHOSTS, rgb, run_color
from pmke_viz.window import offline_visualizer

# Planar ghosts rarely overlap: as light as the paper's strobes. A 3D arm's slow inner
# links stack up, so there the opacity is chosen for all ghosts together to cover <= 75 %.
GHOST_OPACITY_PLANAR = 0.3
BASE_COLOR = 0x8C8C94  # a free base's box
GHOST_COVERAGE_3D = 0.75
PARTS = ("robot", "ghosts", "path", "trace", "scene")
FOV = 35.0  # vertical field of view, degrees (meshcat's default 75 distorts a close-up arm)
_ASPECT = 1.4  # assumed width / height of the browser window when framing (narrow, to keep margins)


@dataclass
class Replay:
    """A built scene: the visualizer, its animation and where each result's nodes are."""

    vis: meshcat.Visualizer
    animation: Animation
    runs: list[Run]
    groups: list[str]  # meshcat path of each run's group, in run order
    stride: int
    offsets: list[np.ndarray]  # where each run's group is placed (before the re-centring)
    centre: np.ndarray  # the point moved to the world origin
    eye: np.ndarray  # camera position in the world; it looks at the origin, z up, FOV degrees vertical

    def shown_at(self, run: int, points: np.ndarray) -> np.ndarray:
        """Where points given in run ``run``'s own world frame are drawn in the scene."""
        return np.asarray(points) + self.offsets[run] - self.centre

    @property
    def frames(self) -> list[int]:
        """Keyframes per animated node, per run: ``ceil(N / stride)`` for N IK samples."""
        return [len(range(0, len(r.arrays["t"]), self.stride)) for r in self.runs]

    def set_visible(self, part: str, visible: bool) -> None:
        """Show or hide one part (``robot``, ``ghosts``, ``path``, ``trace``, ``scene``) of every run."""
        if part not in PARTS:
            raise ValueError(f"unknown part '{part}'; use one of {', '.join(PARTS)}")
        for group in self.groups:
            self.vis[f"{group}/{part}"].set_property("visible", visible)

    def html(self) -> str:
        """The self-contained page (meshcat's ``static_html``, each mesh once: :mod:`pmke_viz.page`) with a legend."""
        page = light_page(self.vis.static_html())
        page = page.replace("<title>MeshCat</title>", "<title>pmke replay</title>", 1)
        head, end, tail = page.rpartition("</body>")  # the template's, after the embedded script
        return head + _legend(self.runs) + "\n" + end + tail if end else page

    def write_html(self, path: str | Path) -> Path:
        """Write :meth:`html` to ``path`` atomically."""
        return write_text_atomic(Path(path), self.html())


def build_replay(
    runs: list[Run],
    ghosts: int = DEFAULT_GHOSTS,
    stride: int = 1,
    vis: meshcat.Visualizer | None = None,
    play: bool = True,
) -> Replay:
    """Draw ``runs`` side by side into ``vis`` (default: an offline visualizer).

    Args:
        ghosts: stroboscopic copies per run (0 for none).
        stride: keep every ``stride``-th IK sample as an animation keyframe.
        play: start the animation when the page opens.
    """
    if stride < 1 or ghosts < 0:
        raise ValueError("stride must be >= 1 and ghosts >= 0")
    vis = vis if vis is not None else offline_visualizer()
    extents = [_extent_points(r, ghosts) for r in runs]
    offsets = _offsets(runs, extents)
    everything = np.vstack([e + o for e, o in zip(extents, offsets, strict=True)])
    centre = (everything.min(0) + everything.max(0)) / 2
    planar = all(r.task == "xy" for r in runs)
    _stage(vis, centre, everything.min(0)[2] - (0.05 if planar else 0.0))
    root = vis["pmke"]
    root.set_transform(tf.translation_matrix(-centre))
    animation, groups = Animation(), []
    for i, (run, offset) in enumerate(zip(runs, offsets, strict=True)):
        group = root[f"run{i}_{re.sub(r'[^A-Za-z0-9_.-]+', '_', run.label)}"]
        group.set_transform(tf.translation_matrix(offset))
        near = (extents[i].min(0) + extents[i].max(0)) / 2  # where a plane's slab is centred
        _draw_run(run, group, run_color(i), ghosts, animation, stride, near)
        groups.append(group.path.lower())
    eye = _camera(vis, everything - centre, planar)
    vis.window.send(_FlatAnimation(animation, play=play, repetitions=1))
    return Replay(vis, animation, runs, groups, stride, offsets, centre, eye)


def _draw_run(run: Run, group: meshcat.Visualizer, colour: str, ghosts: int, animation: Animation,
              stride: int, near: np.ndarray) -> None:
    robot, q = run.robot, run.arrays["q"]
    geom = arm_geometry(robot)
    hit = hit_bodies(run)
    links = frozenset(hit & {f.name for f in geom.model.frames})  # the arm's, not an obstacle
    draw_obstacles(group["scene/obstacles"], run, near)
    # Pinocchio's visualizer turns URDF visuals (primitives, .dae/.stl meshes) into meshcat objects.
    arm = MeshcatVisualizer(geom.model, None, marked_visual(geom, links) if links else geom.visual)
    arm.initViewer(viewer=group)
    arm.loadViewerModel(rootNodeName="robot")
    arm.display(robot.to_pin(q[0]))
    poses = base_transforms(run)  # a free base: the arm, its ghosts and the base's box hang under it
    if poses is not None:
        size, com = base_box(run)
        group["robot"].set_transform(poses[0])
        box = HIT_COLOR if "floating_base" in hit else BASE_COLOR
        group["robot/base_box"].set_object(mg.Box(size), mg.MeshLambertMaterial(color=box))
        group["robot/base_box"].set_transform(tf.translation_matrix(com))
    ghost = _GhostVisualizer(geom.model, None, geom.ghost)
    ghost.stl = geom.ghost_stl
    ghost.initViewer(viewer=group)
    picks = evenly_spaced(len(q), ghosts)
    alpha = GHOST_OPACITY_PLANAR if run.task == "xy" else 1 - (1 - GHOST_COVERAGE_3D) ** (1 / max(len(picks), 1))
    contact = (run.meta.get("collision") or {}).get("time")
    for k, idx in enumerate(picks):
        ghost.loadViewerModel(rootNodeName=f"ghosts/{k}", visual_color=[*rgb(colour), alpha])
        ghost.display(robot.to_pin(q[idx]))
        touched = contact is not None and run.arrays["t"][idx] >= contact - 1e-9  # at or after the first contact
        if touched:
            _redden(ghost, group[f"ghosts/{k}"], links, alpha)
        if poses is not None:
            group[f"ghosts/{k}"].set_transform(poses[idx])
            group[f"ghosts/{k}/base_box"].set_object(mg.Box(size), mg.MeshLambertMaterial(
                color=box if touched else BASE_COLOR, transparent=True, opacity=alpha))
            group[f"ghosts/{k}/base_box"].set_transform(tf.translation_matrix(com))
    ref = reference_points(robot, run.arrays["x_ref"], q[0])
    dots = ref[:: max(1, len(ref) // 100)]
    dark = np.full_like(dots.T, 0.13, dtype=np.float32)  # meshcat's points take per-vertex colours
    group["path"].set_object(mg.Points(mg.PointsGeometry(dots.T.astype(np.float32), color=dark),
                                       mg.PointsMaterial(size=0.006)))
    trace = world_ee(run)
    group["trace"].set_object(mg.Line(mg.PointsGeometry(trace.T.astype(np.float32)),
                                      mg.LineBasicMaterial(color=int(colour[1:], 16))))
    _animate(arm, run, group, animation, stride, poses)


def _redden(ghost: MeshcatVisualizer, node: meshcat.Visualizer, links: frozenset[str], alpha: float) -> None:
    """Redraw one ghost's links ``links`` see-through red (a ghost at or after the run's first contact)."""
    for g in ghost.visual_model.geometryObjects:
        if ghost.model.frames[g.parentFrame].name not in links:
            continue
        shape = ghost.loadPrimitive(g) if isinstance(g.geometry, coal.ShapeBase) else ghost.loadMeshFromFile(g)
        if isinstance(shape, mg.Geometry):  # not a .dae: meshcat would keep the file's materials
            node[f"visuals/{g.name}"].set_object(shape, mg.MeshLambertMaterial(
                color=HIT_COLOR, transparent=True, opacity=max(alpha, 0.5)))


class _GhostVisualizer(MeshcatVisualizer):
    """Pinocchio's visualizer, drawing a ghost mesh from its decimated bytes where there are some."""

    stl: dict[str, bytes] = {}

    def loadMeshFromFile(self, geometry_object: pin.GeometryObject):  # noqa: N802 (Pinocchio's name)
        data = self.stl.get(geometry_object.name)
        if data is None:
            return super().loadMeshFromFile(geometry_object)
        return mg.StlMeshGeometry.from_stream(io.BytesIO(data))


def _animate(arm: MeshcatVisualizer, run: Run, group: meshcat.Visualizer, animation: Animation,
             stride: int, poses: np.ndarray | None) -> None:
    """Record one keyframe per kept IK sample by pointing Pinocchio's display at a frame (and the arm under
    ``poses``, a free base's transforms, where there are some)."""
    animation.default_framerate = 1.0 / (run.dt * stride)  # clips take the rate current at creation
    live = arm.viewer
    try:
        for f, i in enumerate(range(0, len(run.arrays["q"]), stride)):
            arm.viewer = animation.at_frame(group, f)
            arm.display(run.robot.to_pin(run.arrays["q"][i]))
            if poses is not None:
                arm.viewer["robot"].set_transform(poses[i])
    finally:
        arm.viewer = live


class _FlatAnimation(SetAnimation):
    """meshcat's ``set_animation`` with each track as three.js's flat float32 ``times``/``values``.

    meshcat writes one ``{time, value}`` dict per key: 66 k of them for three Panda runs, 3 MB
    of msgpack that pure-Python umsgpack is slow to pack; three.js reads the flat arrays as they are.
    """

    __slots__ = ()

    def lower(self) -> dict:
        def f32(x: list) -> umsgpack.Ext:
            return umsgpack.Ext(0x17, np.asarray(x, np.float32).tobytes())  # 0x17: meshcat's Float32Array

        animations = [{"path": path.lower(), "clip": {"fps": clip.fps, "name": clip.name, "tracks": [
            {"name": "." + t.name, "type": t.jstype, "times": f32(t.frames), "values": f32(t.values)}
            for t in clip.tracks.values()]}} for path, clip in self.animation.clips.items()]
        return {"type": "set_animation", "animations": animations,
                "options": {"play": self.play, "repetitions": self.repetitions}, "path": ""}


def stride_for_rate(dt: float, fps: float) -> int:
    """The largest keyframe stride that still gives at least ``fps`` keyframes per second."""
    return max(1, int(np.floor(1.0 / (fps * dt) + 1e-9)))


def _extent_points(run: Run, ghosts: int) -> np.ndarray:
    """Points spanned by a run: the arm's skeleton at a few times, the path, the trace and bounded obstacles."""
    robot, q = run.robot, run.arrays["q"]
    idx = np.union1d(evenly_spaced(len(q), ghosts), evenly_spaced(len(q), 40))
    poses = base_transforms(run)
    pts = [world_skeleton(run, i) for i in idx]
    pts.append(reference_points(robot, run.arrays["x_ref"], q[0]))
    if poses is not None:
        pts.append(box_corners(run, poses, idx))
    pts += [bound_points(ob) for ob in scene_of(run)]
    return np.vstack(pts)


def _offsets(runs: list[Run], extents: list[np.ndarray]) -> list[np.ndarray]:
    """Side-by-side placement: along x for planar arms (seen from above), else along y."""
    axis = 0 if all(r.task == "xy" for r in runs) else 1
    width = max(e[:, axis].max() - e[:, axis].min() for e in extents)
    reach = max(np.linalg.norm(e, axis=1).max() for e in extents)
    step = np.zeros(3)
    step[axis] = width + 0.25 * max(reach, width)
    return [i * step for i in range(len(runs))]


def _stage(vis: meshcat.Visualizer, centre: np.ndarray, floor: float) -> None:
    """Light background, no axes helper, the grid under the scene (which is re-centred)."""
    vis["/Background"].set_property("top_color", [1.0, 1.0, 1.0])
    vis["/Background"].set_property("bottom_color", [0.82, 0.85, 0.9])
    vis["/Axes"].set_property("visible", False)
    vis["/Grid"].set_transform(tf.translation_matrix([-centre[0], -centre[1], floor - centre[2]]))


def _camera(vis: meshcat.Visualizer, pts: np.ndarray, planar: bool) -> np.ndarray:
    """Frame the points (already centred at the origin): from above for planar arms, else from the front."""
    view = np.array([0.0, -0.25, 1.0]) if planar else np.array([1.0, 0.3, 0.45])
    view /= np.linalg.norm(view)
    right = np.cross(-view, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, -view)
    tan = np.tan(np.radians(FOV / 2))
    half_w, half_h = np.abs(pts @ right).max(), np.abs(pts @ up).max()
    half_w, half_h = half_w + 0.08 * max(half_w, half_h), half_h + 0.08 * max(half_w, half_h)  # links have width
    dist = 1.1 * max(half_h / tan, half_w / (tan * _ASPECT)) + np.abs(pts @ view).max()
    eye = view * max(dist, 0.2)
    vis["/Cameras/default/rotated"].set_object(mg.PerspectiveCamera(fov=FOV, near=0.01, far=100.0))
    # meshcat's camera sits in a frame rotated to three.js's y-up convention: (x, z, -y).
    vis["/Cameras/default/rotated/<object>"].set_property("position", [eye[0], eye[2], -eye[1]])
    return eye


def _legend(runs: list[Run]) -> str:
    rows = []
    for i, r in enumerate(runs):
        e = r.meta.get("kinetic_energy_integral")
        energy = f", energy integral {e:.3e} J s" if isinstance(e, (int, float)) else ""
        sing = f", singular at {r.singular_time:.2f} s" if r.singular_time is not None else ""
        bad = "" if r.status == "ok" else (f'<div style="color:#b00">not valid ({html_lib.escape(r.status)}): '
                                           f"{html_lib.escape(str(r.meta.get('status_reason', '')))}</div>")
        rows.append(f'<div><span style="color:{run_color(i)}">&#9632;</span> '
                    f"{html_lib.escape(r.label)} ({html_lib.escape(r.robot.name)}){energy}{sing}</div>{bad}")
    return ('<div id="pmke-legend" style="position:absolute;left:8px;top:8px;padding:6px 10px;'
            'background:rgba(255,255,255,0.85);font:13px sans-serif;border-radius:4px">'
            + "".join(rows)
            + '<div style="color:#555">left to right; ghosts: evenly spaced times; '
            + ("red: the bodies of a run's first contact; " if any(hit_bodies(r) for r in runs) else "")
            + "play: Open Controls &rarr; Animations</div></div>")


def serve(runs: list[Run], ghosts: int = DEFAULT_GHOSTS, stride: int = 1, html: str | Path | None = None) -> None:
    """Start meshcat's live server on 127.0.0.1, draw the scene, print its address, wait for Ctrl-C.

    With ``html``, the same scene is also written as a static page.
    """
    vis = meshcat.Visualizer()  # spawns meshcat's server (bound to 127.0.0.1); killed at exit
    replay = build_replay(runs, ghosts, stride, vis=vis)
    if html is not None:
        replay.write_html(html)
        print(f"wrote {html}")
    # SIGTERM as Ctrl-C, so that meshcat's atexit hook stops its server process.
    signal.signal(signal.SIGTERM, signal.default_int_handler)
    try:
        print(f"replay served at {vis.url()} (Ctrl-C to stop)", flush=True)
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        print("stopped")
