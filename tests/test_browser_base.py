"""A free base in a real browser: the replay's base boxes stand where the planned base was.

The page is rendered offline in headless Chromium; a probe reads the world pose of every base box
in the three.js scene (the arm's, and one per ghost), which must equal the base's planned yaw at
the ghosts' times, and the screenshot must show the boxes.
"""

from __future__ import annotations

import html
import json
import re

import numpy as np
import pytest

import pmke
from pmke_viz.replay import build_replay
from pmke_viz.runs import evenly_spaced, load_runs

from helpers import CHROMIUM, ROOT, chromium

pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="chromium is not installed (apt-get install chromium)")

BOX_PROBE = """<script>
(function probe(last) {
  if (!viewer.animator.actions.length) return setTimeout(probe, 50);
  const boxes = {};
  viewer.scene.getObjectByName("pmke").traverse(o => {
    if (!o.isMesh || o.parent.name !== "base_box") return;
    const path = [];
    for (let x = o.parent; x && x.name !== "pmke"; x = x.parent) path.unshift(x.name);
    const world = o.matrix.clone();  // the nodes' own matrices, composed up to the scene's pmke group
    for (let x = o.parent; x && x.name !== "pmke"; x = x.parent) world.premultiply(x.matrix);
    boxes[path.join("/")] = Array.from(world.elements);
  });
  // the page applies its commands after the animation is loaded too: read the boxes once two reads agree
  const text = JSON.stringify(boxes);
  if (text !== last) return setTimeout(() => probe(text), 200);
  document.body.dataset.boxes = text;
})();
</script>"""


def test_base_boxes_turn_with_the_planned_base(tmp_path):
    cfg = pmke.load_config(ROOT / "configs" / "space" / "sim3_free.yaml")
    result = pmke.plan(cfg, "lsv")
    folder = result.save(tmp_path / "lsv")
    replay = build_replay(load_runs([folder]), ghosts=6, play=False)
    page = replay.write_html(tmp_path / "replay.html")
    head, end, tail = page.read_text().rpartition("</body>")
    probed = tmp_path / "probed.html"
    probed.write_text(head + BOX_PROBE + end + tail)
    image, dom = chromium(probed, tmp_path / "shot.png")
    found = re.search(r'data-boxes="([^"]*)"', dom)
    assert found, "the page never loaded its animation"
    boxes = json.loads(html.unescape(found.group(1)))
    base = result.motion.base
    yaw = np.arctan2(base[:, 3], base[:, 2])
    picks = evenly_spaced(len(base), 6)
    expected = {"robot/base_box": yaw[0], **{f"ghosts/{k}/base_box": yaw[i] for k, i in enumerate(picks)}}
    shown = {}
    for path, m in boxes.items():
        key = path.split("/", 1)[1]  # drop the run's group
        shown[key] = np.arctan2(m[1], m[0])  # column-major: m[0] = R00, m[1] = R10
    assert set(shown) == set(expected)
    for key, want in expected.items():
        assert shown[key] == pytest.approx(want, abs=1e-5), key
    assert np.ptp(list(expected.values())) > 0.3  # the base really turned (0.56 rad on this path)
    grey = (np.abs(image - np.array([0x8C, 0x8C, 0x94]) / 255).max(axis=2) < 0.12)
    assert grey.mean() > 0.01  # and the boxes are on the screenshot
