"""Scenes: bad scene input refused in one line; on configs/scenes the collision-blind motions collide and
the collision-aware ones do not; random obstacles never let a motion marked ok through an independent check."""

from __future__ import annotations

from functools import cache
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import pmke

from helpers import ROOT, URDF, sim1_raw, small_raw

SCENES = ROOT / "configs" / "scenes"
BALL = {"name": "ball", "shape": "sphere", "radius": 0.02, "xyz": [0.0, 0.3, 0.0]}
BAD = {
    "unknown shape": (sim1_raw(scene=[{"name": "a", "shape": "cube", "size": [1, 1, 1]}]), ["scene[0].shape", "cube"]),
    "size not positive": (sim1_raw(scene=[{"shape": "box", "size": [0.1, 0.0, 0.1]}]), ["scene[0].size", "> 0"]),
    "radius NaN": (sim1_raw(scene=[{"shape": "sphere", "radius": float("nan")}]), ["scene[0].radius", "finite"]),
    "missing mesh": (sim1_raw(scene=[{"shape": "mesh", "file": "nowhere.stl"}]), ["scene[0].file", "nowhere.stl"]),
    "unknown key": (sim1_raw(scene=[dict(BALL, colour="red")]), ["scene[0].colour"]),
    "rpy and quat": (sim1_raw(scene=[dict(BALL, rpy=[0, 0, 0], quat=[0, 0, 0, 1])]), ["scene[0]", "not both"]),
    "quat not unit": (sim1_raw(scene=[dict(BALL, quat=[0, 0, 0, 2])]), ["scene[0].quat", "unit"]),
    "two names alike": (sim1_raw(scene=[BALL, BALL]), ["scene[1].name", "ball"]),
    "a name of a link": (sim1_raw(scene=[dict(BALL, name="link2")]), ["scene", "link2"]),
    "scene not a list": (dict(sim1_raw(), scene={"shape": "box"}), ["scene", "list"]),
    "unknown link in disabled_pairs": (sim1_raw(collision={"disabled_pairs": [["link1", "lnk3"]]}),
                                       ["robot.collision.disabled_pairs", "lnk3"]),
    "a pair of one name": (sim1_raw(collision={"disabled_pairs": [["link1"]]}), ["robot.collision.disabled_pairs[0]"]),
    "negative margin": (sim1_raw(collision={"margin": -0.01}), ["robot.collision.margin", ">= 0"]),
    "unknown collision key": (sim1_raw(collision={"slef": True}), ["robot.collision.slef", "self"]),
    "q_init in collision": (sim1_raw(scene=[{"name": "post", "shape": "cylinder", "radius": 0.01, "length": 0.4,
                                          "xyz": [0.1, 0.0, 0.07]}]), ["robot.q_init", "link1", "post", "deep"]),
    "q_init within the margin": (sim1_raw(scene=[{"name": "post", "shape": "sphere", "radius": 0.01,
                                               "xyz": [0.1, 0.028, 0.0]}], collision={"margin": 0.01}),
                                 ["robot.q_init", "link1", "post", "closer than robot.collision.margin"]),
    # a bead on the path's middle, in the end effector's plane (z = 0; link 3's bar rides 0.14 m above it)
    "path into an obstacle": (sim1_raw(scene=[{"name": "bead", "shape": "sphere", "radius": 0.01,
                                            "xyz": [0.4216, 0.0191, 0.0]}]), ["path runs into obstacle 'bead'", "t ="]),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_scene_input_is_one_line(case, tmp_path, cli, one_line_error):
    raw, needles = BAD[case]
    cfg = tmp_path / "run.yaml"
    cfg.write_text(yaml.safe_dump(raw))
    out = tmp_path / "out"
    one_line_error(cli("run", str(cfg), "--out", str(out)), *needles)
    assert not out.exists()


def test_a_mesh_obstacle_is_read_and_its_distance_is_its_hull_s(tmp_path):
    """A unit cube written as an STL mesh, scaled to 4 cm and put 0.1 m beside link 1: the same distance as
    the box shape there."""
    import trimesh

    path = tmp_path / "cube.stl"
    trimesh.creation.box(extents=(1.0, 1.0, 1.0)).export(path)
    mesh = pmke.config_from_dict(sim1_raw(scene=[{"name": "jig", "shape": "mesh", "file": str(path), "scale": 0.04,
                                               "xyz": [0.088, 0.1, 0.0]}]))
    box = pmke.config_from_dict(sim1_raw(scene=[{"name": "jig", "shape": "box", "size": [0.04] * 3,
                                              "xyz": [0.088, 0.1, 0.0]}]))
    q = np.zeros(3)
    d_mesh = mesh.robot.collision.distances(mesh.robot.geometry_configuration(q))
    d_box = box.robot.collision.distances(box.robot.geometry_configuration(q))
    np.testing.assert_allclose(d_mesh, d_box, atol=1e-7)
    assert d_box[box.robot.collision.names.index(("link1", "jig"))] == pytest.approx(0.1 - 0.0125 - 0.02, abs=1e-9)


@cache
def _scene(name: str, avoid: bool, small: bool = False) -> pmke.Config:
    """A configs/scenes run, its planners collision-blind or not; ``small``: on GLOBAL's small problem
    (``helpers.small_raw``, the file's random starts kept)."""
    path = SCENES / f"{name}.yaml"
    raw = small_raw(path, random_starts=None) if small else yaml.safe_load(path.read_text())
    raw["robot"].setdefault("collision", {})["avoid"] = avoid
    return pmke.config_from_dict(raw, base=SCENES, source=path)


@cache
def _run(name: str, planner: str, avoid: bool = True) -> pmke.Result:
    return pmke.plan(_scene(name, avoid), planner)


BLIND_COLLIDES = {"sim4_disc": "lsv", "panda_box": "pmke", "panda_shelf": "pmke", "panda_free_satellite": "pmke"}


HEAVY_SCENES = ("panda_box", "panda_shelf", "panda_free_satellite")  # the slow set (CI runs it too)


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.slow) if n in HEAVY_SCENES else n
                                  for n in sorted(BLIND_COLLIDES)])
def test_a_blind_motion_collides_where_the_aware_ones_keep_clear(name):
    blind = _run(name, BLIND_COLLIDES[name], False)
    assert blind.status == "collision" and blind.metrics["collision"]["depth"] < 0
    for planner in ("lsv", "wpinv", "pmke"):
        r = _run(name, planner)
        assert r.ok, f"{planner}: {r.status_reason}"
        assert r.metrics["min_distance"] > 0


@pytest.mark.slow  # 15-30 s: the slow set, which CI runs too
def test_global_finds_the_best_branch_the_post_leaves_open():
    """sim4_disc (on 200 samples): the blind optimum passes through the post; the aware one is valid and at
    or below PMKE."""
    blind = pmke.plan(_scene("sim4_disc", False, small=True), "global")
    assert blind.status == "collision"
    aware = _scene("sim4_disc", True, small=True)
    best = pmke.plan(aware, "global")
    assert best.ok, best.status_reason
    assert best.kinetic_energy_integral <= pmke.plan(aware, "pmke").kinetic_energy_integral * (1 + 1e-9)
    assert best.kinetic_energy_integral > blind.kinetic_energy_integral


@pytest.mark.slow  # about a minute: the slow set, which CI runs too
def test_global_keeps_the_arm_off_its_spacecraft_at_or_below_pmke():
    """panda_free_satellite (on 200 samples, the base free): the blind optimum cuts the spacecraft's edge; the
    aware one is valid, clear of the base, at or below PMKE, and pays for its clearance."""
    def scene(avoid: bool) -> pmke.Config:  # no random starts; a time limit far past what it takes (~60 s)
        path = SCENES / "panda_free_satellite.yaml"
        raw = small_raw(path)
        raw["planner"]["global"]["time_limit"] = 3600
        raw["robot"]["collision"] = {"avoid": avoid}
        return pmke.config_from_dict(raw, base=SCENES, source=path)

    blind = pmke.plan(scene(False), "global")
    assert blind.status == "collision" and "floating_base" in blind.metrics["min_distance_pair"]
    aware = scene(True)
    best = pmke.plan(aware, "global")
    assert best.ok, best.status_reason
    assert best.metrics["min_distance"] > 0
    assert best.kinetic_energy_integral <= pmke.plan(aware, "pmke").kinetic_energy_integral * (1 + 1e-9)
    assert best.kinetic_energy_integral > blind.kinetic_energy_integral


@pytest.mark.slow  # 15-35 s each: the slow set, which CI runs too
@pytest.mark.parametrize("name", ["panda_box", "panda_shelf"])
def test_global_beside_the_crate_and_in_the_shelf_is_clear_and_at_or_below_pmke(name):
    """On 200 samples (no random starts, a time limit far past what it takes): GLOBAL's motion is valid, keeps the
    margin, and is at or below PMKE's."""
    path = SCENES / f"{name}.yaml"
    raw = small_raw(path)
    raw["planner"]["global"]["time_limit"] = 3600
    cfg = pmke.config_from_dict(raw, base=SCENES, source=path)
    best, local = pmke.plan(cfg, "global"), pmke.plan(cfg, "pmke")
    assert best.ok and local.ok, (best.status_reason, local.status_reason)
    assert best.metrics["min_distance"] > 0
    assert best.kinetic_energy_integral <= local.kinetic_energy_integral * (1 + 1e-9)


def _penetrates(cfg: pmke.Config, motion) -> bool:
    """An independent check from q alone: coal on the URDF's link boxes and the obstacles, at every sample and
    every midpoint."""
    model = cfg.robot.model
    data = model.createData()
    geom = pin.buildGeomFromUrdf(model, str(URDF), pin.COLLISION)
    links = [(g.parentJoint, g.placement, g.geometry) for g in geom.geometryObjects]
    obstacles = [(ob.geometry(), coal.Transform3s(ob.placement.rotation, ob.placement.translation))
                 for ob in cfg.robot.collision.obstacles]
    Q = motion.q
    mids = 0.5 * (Q[1:] + Q[:-1])
    for q in np.vstack([Q, mids]):
        pin.forwardKinematics(model, data, q)
        for j, placement, shape in links:
            M = data.oMi[j] * placement
            for ob, pose in obstacles:
                res = coal.DistanceResult()
                if coal.distance(shape, coal.Transform3s(M.rotation, M.translation), ob, pose,
                                 coal.DistanceRequest(), res) < 0:
                    return True
    return False


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(st.sampled_from(["sphere", "box"]), st.floats(0.15, 0.45), st.floats(-0.6, 1.2),
                          st.floats(0.01, 0.05)), min_size=1, max_size=3),
       st.sampled_from(["lsv", "pmke"]))
def test_random_obstacles_never_let_a_colliding_motion_through(obstacles, planner):
    """Boxes and spheres at random near the paper arm's reach (radius r from the shoulder, angle a): whatever a
    planner returns, a motion marked ok passes the independent check, and a refused config is a one-line error."""
    scene = []
    for i, (shape, r, a, size) in enumerate(obstacles):
        ob = {"name": f"o{i}", "shape": shape, "xyz": [r * np.cos(a), r * np.sin(a), 0.07]}
        ob.update({"radius": size} if shape == "sphere" else {"size": [2 * size, 2 * size, 0.4]})
        scene.append(ob)
    raw = sim1_raw(scene=scene)
    raw["path"]["duration"] = 2.0
    try:
        cfg = pmke.config_from_dict(raw)
    except pmke.PmkeError as exc:
        assert "\n" not in str(exc)
        return
    result = pmke.plan(cfg, planner)
    assert np.all(np.isfinite(result.motion.q))
    if result.ok:
        assert not _penetrates(cfg, result.motion)
    elif result.status != "collision":
        assert result.status in ("tracking_failed", "singular", "limits_violated", "optimiser_failed")


def test_the_scene_is_echoed_and_reloads(tmp_path):
    r = _run("sim4_disc", "lsv")
    echo = r.config
    assert echo["scene"] == [{"name": "post", "shape": "cylinder", "radius": 0.04, "length": 0.4,
                              "xyz": [0.24, -0.24, 0.07], "quat": [0.0, 0.0, 0.0, 1.0]}]
    again = pmke.config_from_dict({k: echo[k] for k in ("robot", "path", "scene")} | {"planner": {"name": "lsv"}})
    np.testing.assert_array_equal(pmke.plan(again, "lsv").motion.q, r.motion.q)


def test_scene_files_are_in_the_docs():
    docs = (ROOT / "docs" / "collisions.md").read_text()
    for path in SCENES.glob("*.yaml"):
        assert path.stem in docs, path.stem
    assert Path(ROOT / "configs" / "scenes").is_dir()


def test_compare_shows_each_planner_s_closest_approach(tmp_path, cli):
    proc = cli("compare", str(SCENES / "sim4_disc.yaml"), "--planners", "lsv", "--out", str(tmp_path / "cmp"))
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    at = next(i for i, line in enumerate(lines) if "closest [mm] (lsv)" in line)
    head, row = lines[at], lines[at + 2]
    closest = float(row[head.index("closest"):].split()[0])
    assert closest == pytest.approx(_run("sim4_disc", "lsv").metrics["min_distance"] * 1e3, abs=0.06)


def test_without_self_collision_and_scene_nothing_is_checked():
    """``self: false`` and no scene: no collision model at all, so every planner runs as it did before."""
    cfg = pmke.config_from_dict(sim1_raw(collision={"self": False}))
    assert cfg.robot.collision is None
    assert "min_distance" not in pmke.plan(cfg, "lsv").metrics
