"""Replay pages in a real browser: headless Chromium, software WebGL, no network.

Each page is screenshotted with the moving arms shown and hidden, through a proxy to a
dead port (so anything fetched from outside would fail). The arms must account for a
clear difference in the screenshots, inside the region where the camera sees them. The
pages: a paper run (sim1, PMKE and LSV side by side), also played (its arms must move);
and three-planner pages of arms with heavy meshes, which must stay within their size
budget and hold every run's and ghost's meshes (a probe script added
to the page lists what the browser built).
"""

from __future__ import annotations

import html
import json
import re
from pathlib import Path

import numpy as np
import pytest

from pmke_viz.replay import FOV, build_replay
from pmke_viz.runs import load_runs
from pmke_viz.scene import arm_geometry, skeleton
from pmke_viz.style import DEFAULT_GHOSTS

from helpers import BUDGETS, CHROMIUM, HEIGHT, PLANNERS, WIDTH, chromium, three_planner_folders

pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="chromium is not installed (apt-get install chromium)")




def screenshot(page: Path, png: Path) -> np.ndarray:
    """:func:`chromium`'s screenshot alone."""
    return chromium(page, png)[0]


# Appended to a page under test: once the animation is loaded (the page's last command), it lists
# the meshes of each run's robot and ghosts (node path -> vertex count) and the clips' extent.
SCENE_PROBE = """<script>
(function probe() {
  if (!viewer.animator.actions.length) return setTimeout(probe, 50);
  const meshes = group => {
    const out = {};
    group.traverse(o => {
      if (!o.isMesh) return;
      const path = [];
      for (let x = o.parent; x !== group; x = x.parent) path.unshift(x.name);
      out[path.join("/")] = o.geometry.attributes.position.count;
    });
    return out;
  };
  const runs = viewer.scene.getObjectByName("pmke").children.map(
    g => ({robot: meshes(g.getObjectByName("robot")), ghosts: meshes(g.getObjectByName("ghosts"))}));
  document.body.dataset.scene = JSON.stringify({runs, duration: viewer.animator.duration,
                                                actions: viewer.animator.actions.length});
})();
</script>"""


def probed_screenshot(page: Path) -> tuple[np.ndarray, dict]:
    """Screenshot of ``page`` with :data:`SCENE_PROBE` added, and what the probe found."""
    probed = page.with_name(page.stem + "-probed.html")
    head, end, tail = page.read_text().rpartition("</body>")
    probed.write_text(head + SCENE_PROBE + end + tail)
    image, dom = chromium(probed, page.with_suffix(".png"))
    found = re.search(r'data-scene="([^"]*)"', dom)
    assert found, "the page never loaded its animation"
    return image, json.loads(html.unescape(found.group(1)))


def pixel(replay, points: np.ndarray) -> np.ndarray:
    """Project scene points to screenshot pixels (the camera looks at the origin, z up)."""
    eye = replay.eye
    forward = -eye / np.linalg.norm(eye)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    rel = points - eye
    depth, tan = rel @ forward, np.tan(np.radians(FOV / 2))
    x = (rel @ right) / (depth * tan * WIDTH / HEIGHT)
    y = (rel @ up) / (depth * tan)
    return np.column_stack([(x + 1) / 2 * WIDTH, (1 - y) / 2 * HEIGHT])


def arm_boxes(replay, pad: float, samples: slice = slice(0, 1)) -> list[tuple[slice, slice]]:
    """Each run's screen box (rows, columns) around its skeleton at the IK samples ``samples``, padded by ``pad`` m."""
    corners = pad * np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    boxes = []
    for i, run in enumerate(replay.runs):
        pts = np.vstack([skeleton(run.robot, q) for q in run.arrays["q"][samples]])
        px = pixel(replay, replay.shown_at(i, (pts[:, None, :] + corners[None]).reshape(-1, 3)))
        (x0, y0), (x1, y1) = np.maximum(px.min(0), 0).astype(int), px.max(0).astype(int)
        boxes.append((slice(y0, y1), slice(x0, x1)))
    return boxes


def assert_arms_drawn(replay, shown: np.ndarray, hidden: np.ndarray, pad: float) -> None:
    """The arms at their start pose account for the screenshots' difference, each inside its own box."""
    assert shown.shape == (HEIGHT, WIDTH, 3)
    changed = np.abs(shown - hidden).max(axis=2) > 0.15
    inside = np.zeros_like(changed)
    for run, box in zip(replay.runs, arm_boxes(replay, pad), strict=True):
        inside[box] = True
        assert changed[box].mean() > 0.03, f"{run.label}: only {changed[box].mean():.1%} of its arm's box changed"
    assert changed.sum() > 2000
    assert changed[inside].sum() / changed.sum() > 0.95  # the difference is the arms, nothing else


def shown_and_hidden(replay, base: Path) -> tuple[Path, Path]:
    """Write the page with the moving arms shown, and again with them hidden."""
    shown, hidden = base / "shown.html", base / "hidden.html"
    replay.write_html(shown)
    replay.set_visible("robot", False)
    replay.write_html(hidden)
    replay.set_visible("robot", True)
    return shown, hidden


@pytest.fixture(scope="module")
def shots(tmp_path_factory, result):
    base = tmp_path_factory.mktemp("browser")
    folders = [result("sim1", p).save(base / "sim1" / p) for p in ("pmke", "lsv")]
    # Paused at t = 0, so that both screenshots see the arms at their start pose.
    replay = build_replay(load_runs(folders), play=False)
    shown, hidden = shown_and_hidden(replay, base)
    return replay, screenshot(shown, base / "shown.png"), screenshot(hidden, base / "hidden.png")


def test_screenshot_shows_the_arms_where_the_camera_sees_them(shots):
    replay, shown, hidden = shots
    # The region of each arm: its start-pose skeleton, padded by 5 cm (the links' and base's size).
    assert_arms_drawn(replay, shown, hidden, pad=0.05)


def test_page_renders_offline_the_same_scene_apart_from_the_arms(shots):
    _, shown, hidden = shots
    # Not a blank canvas: the page drew the background gradient, ghosts and paths without any network.
    assert hidden.std() > 0.02 and np.abs(np.diff(hidden, axis=0)).max() > 0.2
    assert np.mean(np.abs(shown - hidden).max(axis=2) > 0.15) < 0.2


@pytest.mark.slow  # 12 s of the default suite's 4 minute budget; CI runs it with the slow set
def test_the_animation_plays_in_the_page(shots, tmp_path):
    replay, start, _ = shots
    page = build_replay(replay.runs).write_html(tmp_path / "playing.html")  # plays from t = 0 when it opens
    # After 3 s of virtual time the arms have moved along their 10 s paths (that the clips last the
    # whole motion is checked on the three-planner pages' scenes).
    moved = np.abs(screenshot(page, tmp_path / "playing.png") - start).max(axis=2) > 0.15
    swept = np.zeros_like(moved)
    for run, box in zip(replay.runs, arm_boxes(replay, 0.05, slice(None)), strict=True):
        swept[box] = True
        assert moved[box].mean() > 0.01, f"{run.label}: its arm did not move"
    assert moved[swept].sum() / moved.sum() > 0.95  # what moved is the arms


@pytest.mark.slow  # three planners on two industrial arms, then Chromium: the slow set
@pytest.mark.parametrize("arm,budget", BUDGETS)
def test_three_planner_page_is_light_and_draws_every_arm(tmp_path, config, arm, budget):
    # Paused at t = 0, default ghosts and stride: the heaviest page `pmke replay` writes. How long it
    # takes to draw is measured by benchmarks/page_draw.py, not judged here.
    replay = build_replay(load_runs(three_planner_folders(config, arm, tmp_path)), play=False)
    shown, hidden = shown_and_hidden(replay, tmp_path)
    assert shown.stat().st_size <= budget
    hidden_png = screenshot(hidden, hidden.with_suffix(".png"))
    shown_png, scene = probed_screenshot(shown)
    # An industrial arm's links and base are about 10 cm across.
    assert_arms_drawn(replay, shown_png, hidden_png, pad=0.1)
    # Every run drew every URDF visual and every ghost part, with the same meshes as the first run.
    geom = arm_geometry(replay.runs[0].robot)
    first = scene["runs"][0]
    assert len(first["robot"]) == geom.visual.ngeoms and len(first["ghosts"]) == DEFAULT_GHOSTS * geom.ghost.ngeoms
    assert all(count > 0 for count in first["robot"].values())
    assert all(run == first for run in scene["runs"])
    # The clips play the whole motion in real time: N samples dt apart.
    run = replay.runs[0]
    assert scene["duration"] == pytest.approx((len(run.arrays["t"]) - 1) * run.dt, rel=1e-4)
    assert scene["actions"] == len(PLANNERS) * geom.visual.ngeoms


# Appended to a page under test: once the animation is loaded, each run's obstacle meshes (their matrix composed
# up to the scene's pmke group, geometry and colour) and the colour of each of its arm's visuals.
OBSTACLE_PROBE = """<script>
(function probe() {
  if (!viewer.animator.actions.length) return setTimeout(probe, 50);
  viewer.scene.updateMatrixWorld(true);  // the last commands' poses, even before the next frame is drawn
  const runs = viewer.scene.getObjectByName("pmke").children.map(g => {
    const out = {obstacles: {}, links: {}};
    g.traverse(o => {
      if (!o.isMesh) return;
      const path = [];
      for (let x = o.parent; x !== g; x = x.parent) path.unshift(x.name);
      const world = o.matrix.clone();
      for (let x = o.parent; x && x.name !== "pmke"; x = x.parent) world.premultiply(x.matrix);
      if (path[0] === "scene") out.obstacles[path[2]] = {matrix: Array.from(world.elements), type: o.geometry.type,
        parameters: o.geometry.parameters || {}, color: o.material.color.getHex()};
      else if (path[0] === "robot") out.links[path[2]] = o.material.color.getHex();
    });
    return out;
  });
  document.body.dataset.obstacles = JSON.stringify(runs);
})();
</script>"""


def test_the_post_stands_at_its_pose_and_a_blind_run_shows_its_contact_red(tmp_path):
    from test_viz_scene import sim4_disc_folders

    from pmke_viz.obstacles import HIT_OBSTACLE_COLOR, OBSTACLE_COLOR, bound_points, scene_of
    from pmke_viz.scene import HIT_COLOR

    folders = sim4_disc_folders(tmp_path)
    # Paused at t = 0, no ghosts: the arms stand clear of the posts.
    replay = build_replay(load_runs([folders["avoid"], folders["blind"]]), ghosts=0, stride=10, play=False)
    page = replay.write_html(tmp_path / "shown.html")
    head, end, tail = page.read_text().rpartition("</body>")
    (tmp_path / "probed.html").write_text(head + OBSTACLE_PROBE + end + tail)
    shown, dom = chromium(tmp_path / "probed.html", tmp_path / "shown.png")
    found = re.search(r'data-obstacles="([^"]*)"', dom)
    assert found, "the page never loaded its animation"
    runs = json.loads(html.unescape(found.group(1)))
    (post,) = scene_of(replay.runs[0])
    for i, run in enumerate(runs):
        drawn = run["obstacles"]["post"]
        m = np.reshape(drawn["matrix"], (4, 4)).T  # three.js stores column by column
        assert np.allclose(m[:3, 3], replay.offsets[i] + post["xyz"], atol=1e-6)  # where the run's post stands
        assert np.allclose(np.abs(m[:3, 1]), [0, 0, 1], atol=1e-6)  # three.js's cylinder axis (y) is upright
        assert drawn["type"] == "CylinderGeometry"
        assert drawn["parameters"]["radiusTop"] == pytest.approx(0.04) and drawn["parameters"]["height"] == 0.4
    assert [r["obstacles"]["post"]["color"] for r in runs] == [OBSTACLE_COLOR, HIT_OBSTACLE_COLOR]
    avoid, blind = (r["links"] for r in runs)
    assert blind["link2_0"] == blind["link2_1"] == HIT_COLOR and HIT_COLOR not in avoid.values()
    assert blind["link1_1"] == avoid["link1_1"] != HIT_COLOR
    # The posts are on the screenshot: in each post's screen box, many pixels are see-through grey (the avoiding
    # run's) or red (the blind run's), where the light background would be.
    for i in range(2):
        px = pixel(replay, replay.shown_at(i, bound_points(post)))
        (x0, y0), (x1, y1) = np.maximum(px.min(0), 0).astype(int), px.max(0).astype(int)
        box = shown[y0:y1, x0:x1]
        grey = (box.max(axis=2) - box.min(axis=2) < 0.05) & (box.mean(axis=2) < 0.8)
        red = box[..., 0] - box[..., 1:].max(axis=2) > 0.2
        assert (grey if i == 0 else red).mean() > 0.2 and (red if i == 0 else grey).mean() < 0.05
