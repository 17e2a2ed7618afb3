"""The scene in plots and replay pages: obstacles, the bodies of a first contact, the clearance figure.

On real result folders: LSV on configs/scenes/sim4_disc.yaml (the paper's planar arm and a post), once
keeping clear and once collision-blind (its link 2 strikes the post at 5 s), and the paper's sim1
results drawn with a scene of every shape put into their config.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import pmke
from pmke.config.yamlio import read_yaml
from pmke_viz.obstacles import HIT_OBSTACLE_COLOR, OBSTACLE_COLOR, PLANE_SLAB
from pmke_viz.page import page_commands
from pmke_viz.plots import clearance_figure, make_figures, strobe_figure
from pmke_viz.replay import build_replay
from pmke_viz.runs import Run, evenly_spaced, load_runs
from pmke_viz.scene import HIT_COLOR

from helpers import ROOT

SIM4_DISC = ROOT / "configs" / "scenes" / "sim4_disc.yaml"


def sim4_disc_folders(base: Path) -> dict[str, Path]:
    """Result folders of LSV on sim4_disc: ``avoid`` (keeps clear of the post) and ``blind`` (strikes it)."""
    blind = read_yaml(SIM4_DISC)
    blind["robot"]["collision"] = {"avoid": False}
    return {"avoid": pmke.plan(pmke.load_config(SIM4_DISC), "lsv").save(base / "avoid"),
            "blind": pmke.plan(pmke.config_from_dict(blind, base=SIM4_DISC.parent), "lsv").save(base / "blind")}


@pytest.fixture(scope="module")
def sim4_disc(tmp_path_factory) -> list[Run]:
    folders = sim4_disc_folders(tmp_path_factory.mktemp("scene"))
    return load_runs([folders["avoid"], folders["blind"]])


@pytest.fixture(scope="module")
def sim1_runs(tmp_path_factory, result) -> list[Run]:
    base = tmp_path_factory.mktemp("sim1")
    return load_runs([result("sim1", p).save(base / p) for p in ("pmke", "lsv")])


_S = np.sin(np.pi / 4)
SCENE = [{"name": "crate", "shape": "box", "size": [0.1, 0.2, 0.05], "xyz": [0.3, 0.1, 0.0],
          "quat": [0, 0, np.sin(0.3), np.cos(0.3)]},  # turned 0.6 rad about z
         {"name": "ball", "shape": "sphere", "radius": 0.05, "xyz": [0.1, -0.3, 0.1], "quat": [0, 0, 0, 1]},
         {"name": "post", "shape": "cylinder", "radius": 0.04, "length": 0.4, "xyz": [0.24, -0.24, 0.07],
          "quat": [0, 0, 0, 1]},
         {"name": "rail", "shape": "capsule", "radius": 0.02, "length": 0.2, "xyz": [-0.2, 0.2, 0],
          "quat": [_S, 0, 0, _S]},  # lying along y
         {"name": "table", "shape": "plane", "normal": [0, 0, 2], "offset": -0.1}]


def _with_scene(runs: list[Run], scene: list[dict]) -> list[Run]:
    return [Run(r.label, {**r.meta, "config": {**r.meta["config"], "scene": scene}}, r.arrays) for r in runs]


def _drawn(page: str) -> tuple[dict, dict]:
    """A page's set_object commands' objects and set_transform matrices (4 x 4), by path."""
    cmds = page_commands(page)
    return ({c["path"]: c["object"] for c in cmds if c["type"] == "set_object"},
            {c["path"]: np.reshape(c["matrix"], (4, 4)).T for c in cmds if c["type"] == "set_transform"})


def test_replay_draws_every_obstacle_with_its_shape_and_pose(sim1_runs, tmp_path):
    import trimesh

    trimesh.creation.box(extents=[0.1, 0.2, 0.3]).export(tmp_path / "jig.stl")
    jig = {"name": "jig", "shape": "mesh", "file": str(tmp_path / "jig.stl"), "scale": 0.5, "xyz": [0.5, 0.4, 0.1],
           "quat": [0, 0, 0, 1]}
    replay = build_replay(_with_scene(sim1_runs, [*SCENE, jig]), ghosts=0)
    objects, poses = _drawn(replay.html())
    kinds = {"crate": "BoxGeometry", "ball": "SphereGeometry", "post": "CylinderGeometry", "rail": "_meshfile",
             "table": "BoxGeometry", "jig": "_meshfile"}
    for group in replay.groups:
        node = group + "/scene/obstacles/"
        assert {p[len(node):] for p in objects if p.startswith(node)} == set(kinds)
        geo = {n: objects[node + n]["geometries"][0] for n in kinds}
        own = {n: np.reshape(objects[node + n]["object"]["matrix"], (4, 4)).T for n in kinds}  # in its own frame
        for ob in [*SCENE, jig]:
            name, material = ob["name"], objects[node + ob["name"]]["materials"][0]
            assert geo[name]["type"] == kinds[name]
            assert material["color"] == OBSTACLE_COLOR and material["transparent"] and material["opacity"] < 1
            if ob["shape"] != "plane":
                assert np.allclose(poses[node + name], pin.XYZQUATToSE3(np.r_[ob["xyz"], ob["quat"]]).homogeneous)
        assert [geo["crate"][k] for k in ("width", "height", "depth")] == [0.1, 0.2, 0.05]
        assert geo["ball"]["radius"] == 0.05
        assert (geo["post"]["radiusTop"], geo["post"]["height"]) == (0.04, 0.4)
        assert np.allclose(np.abs(own["post"][:3, 1]), [0, 0, 1])  # meshcat's y-axis cylinder stands on z
        rail = trimesh.load(trimesh.util.wrap_as_stream(bytes(geo["rail"]["data"])), file_type="stl")
        assert np.allclose(rail.bounds, [[-0.02, -0.02, -0.12], [0.02, 0.02, 0.12]], atol=1e-6)
        table = poses[node + "table"]  # a 1 cm slab whose top face is the plane z = -0.05
        assert [geo["table"][k] for k in ("width", "height", "depth")] == list(PLANE_SLAB)
        assert np.allclose(table[:3, 2], [0, 0, 1]) and table[2, 3] + PLANE_SLAB[2] / 2 == pytest.approx(-0.05)
        assert bytes(geo["jig"]["data"]) == (tmp_path / "jig.stl").read_bytes()
        assert np.allclose(own["jig"], np.diag([0.5, 0.5, 0.5, 1.0]))


def test_strobe_draws_the_footprints_that_project_simply(sim1_runs):
    from matplotlib.patches import Circle

    fig = make_figures(_with_scene(sim1_runs, SCENE))["strobe"]
    for ax in fig.axes:
        feet = {p.get_gid(): p for p in ax.patches if p.get_gid()}
        assert set(feet) == {"crate", "ball", "post"}  # not the lying capsule, nor the plane
        assert isinstance(feet["post"], Circle) and feet["post"].radius == 0.04
        assert np.allclose(feet["post"].center, [0.24, -0.24])
        turn = np.array([[np.cos(0.6), -np.sin(0.6)], [np.sin(0.6), np.cos(0.6)]])
        corners = [0.3, 0.1] + np.array([[sx * 0.05, sy * 0.1] for sx in (-1, 1) for sy in (-1, 1)]) @ turn.T
        drawn = feet["crate"].get_xy()[:-1]  # closed: the first corner again at the end
        assert len(drawn) == 4 and all(np.linalg.norm(drawn - c, axis=1).min() < 1e-9 for c in corners)


def test_a_blind_run_draws_the_bodies_of_its_first_contact_red(sim4_disc):
    from matplotlib.colors import to_rgb

    runs = sim4_disc
    assert runs[1].meta["collision"]["pair"] == ["link2", "post"] and runs[1].meta["collision"]["time"] == 5.0
    replay = build_replay(runs, ghosts=5)
    objects, _ = _drawn(replay.html())
    avoid, blind = ({p.split("/")[-1]: o["materials"][0]["color"] for p, o in objects.items() if p.startswith(g)}
                    for g in (replay.groups[0] + "/robot/", replay.groups[1] + "/robot/"))
    assert blind["link2_0"] == blind["link2_1"] == HIT_COLOR == 0xFF1919  # the link: joint and bar, whole run
    assert blind["link1_1"] == avoid["link1_1"] != HIT_COLOR and HIT_COLOR not in avoid.values()
    post = [objects[g + "/scene/obstacles/post"]["materials"][0]["color"] for g in replay.groups]
    assert post == [OBSTACLE_COLOR, HIT_OBSTACLE_COLOR]
    t = runs[1].arrays["t"]
    for k, i in enumerate(evenly_spaced(len(t), 5)):  # ghosts at 0, 2.5, 5, 7.5 and 10 s: red from the contact on
        ghost = objects[f"{replay.groups[1]}/ghosts/{k}/visuals/link2_0"]["materials"][0]
        assert (ghost["color"] == HIT_COLOR) == (t[i] >= 5.0) and ghost["transparent"]
    assert "red: the bodies of a run" in replay.html()
    faces = [[p for p in ax.patches if p.get_gid() == "post"][0].get_facecolor()[:3] for ax in strobe_figure(runs).axes]
    assert faces[0] == pytest.approx(to_rgb("0.75")) and faces[1][0] > 0.8 > 0.3 > faces[1][1]


def test_clearance_figure_has_each_run_the_margin_and_contact(sim4_disc, sim1_runs):
    runs = sim4_disc
    ax = clearance_figure(runs).axes[0]
    lines = ax.get_lines()
    assert [line.get_label() for line in lines] == [*(r.shown_label for r in runs), "margin 5 mm", "contact"]
    for line, run in zip(lines[:2], runs, strict=True):
        assert np.allclose(line.get_ydata(), 1e3 * run.arrays["clearance"]) and "[mm]" in ax.get_ylabel()
    assert lines[2].get_linestyle() == "--" and np.allclose(lines[2].get_ydata(), 5.0)  # margin 5 mm
    assert lines[3].get_linestyle() == "-" and np.allclose(lines[3].get_ydata(), 0.0)
    assert np.allclose(ax.collections[0].get_offsets(), [[5.0, 0.0]])  # the blind run's first contact
    assert min(lines[0].get_ydata()) > 5.0 > 0 > min(lines[1].get_ydata())
    bare = [Run(r.label, r.meta, {k: v for k, v in r.arrays.items() if k != "clearance"}) for r in sim1_runs]
    assert clearance_figure(bare) is None and "clearance" not in make_figures(bare)
