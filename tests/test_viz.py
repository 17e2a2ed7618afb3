"""Plots, replay pages and the viz commands, on real result folders."""

from __future__ import annotations

import json
import re
import shutil
import signal
import subprocess
import sys
import urllib.request
from pathlib import Path

import numpy as np
import pytest

import pmke
from pmke.cli.main import main
from pmke.studies.compare import run_compare
from pmke_viz.page import page_commands, scene_payload
from pmke_viz.plots import make_figures
from pmke_viz.replay import build_replay
from pmke_viz.report import write_compare_artifacts
from pmke_viz.runs import load_runs
from pmke_viz.scene import arm_geometry
from pmke_viz.style import DEFAULT_GHOSTS

from helpers import BUDGETS, PLANNERS, ROOT, three_planner_folders, with_ctrl_c


@pytest.fixture(scope="session")
def folders(tmp_path_factory, result) -> dict[str, Path]:
    """Saved result folders: sim1 and sim3 (LSV singular) for both planners, and a Panda run."""
    base = tmp_path_factory.mktemp("results")
    out = {}
    for sim in ("sim1", "sim3"):
        for planner in ("pmke", "lsv"):
            out[f"{sim}/{planner}"] = result(sim, planner).save(base / sim / planner)
    out["panda"] = result("panda_line", "pmke").save(base / "panda" / "pmke")
    return out


@pytest.fixture(scope="session")
def sim1_runs(folders):
    return load_runs([folders["sim1/pmke"], folders["sim1/lsv"]])


@pytest.fixture(scope="session")
def panda_page(folders) -> str:
    return build_replay(load_runs([folders["panda"]]), ghosts=3).html()


def _legend(ax) -> list[str]:
    return [t.get_text() for t in ax.get_legend().get_texts()]


# ---- plots ------------------------------------------------------------------
@pytest.mark.parametrize("name,unit", [("energy_integral", "[J s]"), ("spectral_radius", "[kg m²]"),
                                       ("sigma_min", "[m]")])
def test_time_series_have_one_line_per_planner(sim1_runs, name, unit):
    ax = make_figures(sim1_runs)[name].axes[0]
    assert len(ax.get_lines()) == 2
    assert [line.get_label() for line in ax.get_lines()] == ["pmke", "lsv"]
    assert {"pmke", "lsv"} <= set(_legend(ax))
    assert ax.get_xlabel() == "time [s]" and unit in ax.get_ylabel()
    assert ax.get_lines()[0].get_color() != ax.get_lines()[1].get_color()


def test_energy_lines_are_the_running_integrals(sim1_runs):
    ax = make_figures(sim1_runs)["energy_integral"].axes[0]
    for line, run in zip(ax.get_lines(), sim1_runs, strict=True):
        assert np.allclose(line.get_ydata(), run.arrays["energy_integral"])
        assert line.get_ydata()[-1] == pytest.approx(run.meta["kinetic_energy_integral"], rel=0.02)


def test_joints_figure_has_a_column_per_planner_and_a_line_per_joint(sim1_runs):
    fig = make_figures(sim1_runs)["joints"]
    assert len(fig.axes) == 4  # positions on top, speeds below; PMKE left, LSV right
    names = [j.name for j in sim1_runs[0].robot.joints]
    for ax in fig.axes:
        assert len(ax.get_lines()) == 3
    for c, run in enumerate(sim1_runs):
        top, bottom = fig.axes[c], fig.axes[2 + c]
        assert top.get_title() == run.label
        assert np.allclose(bottom.get_lines()[2].get_ydata(), run.arrays["qd"][:, 2])
    assert [t.get_text() for t in fig.legends[0].get_texts()] == names  # one legend for all columns
    assert fig.axes[0].get_ylabel() == "joint position [rad]"
    assert fig.axes[2].get_ylabel() == "joint speed [rad/s]"


def test_strobe_draws_the_arm_at_evenly_spaced_times(sim1_runs):
    fig = make_figures(sim1_runs, strobes=7)["strobe"]
    assert len(fig.axes) == 2
    for ax, run in zip(fig.axes, sim1_runs, strict=True):
        lines = ax.get_lines()
        assert len(lines) == 7 + 2  # seven arm polylines, the trace and the reference path
        first = lines[0].get_xydata()
        assert np.allclose(first[0], [0, 0]) and len(first) == 4  # joint 1 at the origin, 3 links
        assert np.allclose(first[-1], run.arrays["x"][0], atol=1e-9)  # ends at the end effector
        assert ax.get_xlabel() == "x [m]"
    assert fig.axes[0].get_ylabel() == "y [m]"


def test_singular_run_is_marked_and_its_speed_spike_left_off_scale(folders):
    runs = load_runs([folders["sim3/pmke"], folders["sim3/lsv"]])
    figs = make_figures(runs)
    energy = figs["energy_integral"].axes[0]
    assert len(energy.get_lines()) == 2
    assert any(t.startswith("lsv: singular at 6.4") for t in _legend(energy))
    assert [t[:20] for t in _legend(figs["joints"].axes[1])] == ["lsv: singular at 6.4"]
    speeds = figs["joints"].axes[3]
    assert speeds.get_ylim()[1] < np.abs(runs[1].arrays["qd"]).max()


def test_panda_gets_seven_joint_lines_and_no_planar_strobe(folders):
    figs = make_figures(load_runs([folders["panda"]]))
    assert "strobe" not in figs
    assert all(len(ax.get_lines()) == 7 for ax in figs["joints"].axes)


def test_repeated_planners_are_labelled_by_folder(folders):
    runs = load_runs([folders["sim1/pmke"], folders["sim3/pmke"]])
    assert [r.label for r in runs] == ["pmke (sim1/pmke)", "pmke (sim3/pmke)"]
    assert _legend(make_figures(runs)["energy_integral"].axes[0]) == [r.label for r in runs]


def test_plot_command_writes_png_and_svg(folders, tmp_path, capsys):
    out = tmp_path / "figs"
    assert main(["plot", str(folders["sim1/pmke"]), str(folders["sim1/lsv"]), "--out", str(out)]) == 0
    stems = ["energy_integral", "strobe", "joints", "spectral_radius", "sigma_min", "clearance"]  # links 1, 3 checked
    assert sorted(p.name for p in out.iterdir()) == sorted(f"{s}.{e}" for s in stems for e in ("png", "svg"))
    assert (out / "joints.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "<svg" in (out / "joints.svg").read_text()


# ---- replay -----------------------------------------------------------------
def _animations(page: str) -> list[dict]:
    (cmd,) = [c for c in page_commands(page) if c["type"] == "set_animation"]
    return cmd["animations"]


def test_replay_animates_every_ik_step_in_real_time(sim1_runs):
    replay = build_replay(sim1_runs)
    n = len(sim1_runs[0].arrays["t"])
    assert replay.frames == [n, n]
    anims = _animations(replay.html())
    for group in replay.groups:
        mine = [a for a in anims if a["path"].startswith(group + "/robot/visuals/")]
        assert len(mine) == arm_geometry(sim1_runs[0].robot).visual.ngeoms  # every URDF visual is animated
        for a in mine:
            assert a["clip"]["fps"] == pytest.approx(1 / sim1_runs[0].dt)  # 100 keyframes per second
            position, quaternion = a["clip"]["tracks"]  # three.js's flat float32 times and values
            assert [len(position["times"]), len(quaternion["times"])] == [n, n]
            assert [len(position["values"]), len(quaternion["values"])] == [3 * n, 4 * n]
            assert position["times"][-1] == n - 1


def test_replay_stride_is_a_fixed_decimation(sim1_runs):
    replay = build_replay(sim1_runs, ghosts=0, stride=4)
    n = len(sim1_runs[0].arrays["t"])
    assert replay.frames == [(n + 3) // 4] * 2
    clip = _animations(replay.html())[0]["clip"]
    assert clip["fps"] == pytest.approx(25.0) and len(clip["tracks"][0]["times"]) == (n + 3) // 4


def test_replay_draws_ghosts_path_and_trace_side_by_side(sim1_runs):
    replay = build_replay(sim1_runs, ghosts=5)
    objects = {c["path"]: c["object"] for c in page_commands(replay.html()) if c["type"] == "set_object"}
    for group in replay.groups:
        ghosts = {p.split("/ghosts/")[1].split("/")[0] for p in objects if p.startswith(group + "/ghosts/")}
        assert ghosts == {str(k) for k in range(5)}
        ghost_mats = [o["materials"][0] for p, o in objects.items() if p.startswith(group + "/ghosts/")]
        arm_mats = [o["materials"][0] for p, o in objects.items() if p.startswith(group + "/robot/")]
        assert all(m["transparent"] and m["opacity"] < 0.5 for m in ghost_mats)
        assert all(m.get("opacity", 1.0) == 1.0 for m in arm_mats)
        assert objects[group + "/path"]["object"]["type"] == "Points"
        assert objects[group + "/trace"]["object"]["type"] == "Line"
    assert replay.offsets[1][0] > 0.4  # the second arm stands to the right of the first


def test_replay_page_is_self_contained(sim1_runs):
    page = build_replay(sim1_runs).html()
    assert not re.search(r"""(?:src|href)\s*=\s*["']?\s*(?:https?:)?//""", page, re.IGNORECASE)
    assert "<link" not in page.lower()
    fetched = re.findall(r"""fetch\(\s*["']([^"']{0,5})""", page)
    assert fetched and set(fetched) == {"data:"}
    assert 'id="pmke-legend"' in page and "pmke" in page and "lsv" in page


def test_panda_replay_loads_its_link_meshes(panda_page):
    objects = [c for c in page_commands(panda_page) if c["type"] == "set_object"]
    dae = {c["path"].rsplit("/", 1)[1] for c in objects
           if "/robot/visuals/" in c["path"] and c["object"]["object"]["type"] == "_meshfile_object"
           and c["object"]["object"]["format"] == "dae"}
    assert {f"panda_link{i}_0" for i in range(8)} | {"panda_hand_0"} <= dae
    assert all(len(c["object"]["object"]["data"]) > 10_000 for c in objects if c["path"].endswith("link1_0")
               and "/robot/" in c["path"])
    stl = [c for c in objects if "/ghosts/" in c["path"] and c["object"]["geometries"]
           and c["object"]["geometries"][0].get("format") == "stl"]
    assert len(stl) == 3 * 8  # ghosts use the light collision meshes of links 1-7 and the hand


# ---- page weight ------------------------------------------------------------
def _mesh_bytes(cmd: dict) -> bytes:
    """The mesh file a set_object command draws: a .dae text (Pinocchio's loader) or .stl bytes (meshcat's)."""
    obj = cmd["object"]["object"]
    data = obj["data"] if obj["type"] == "_meshfile_object" else cmd["object"]["geometries"][0]["data"]
    return data.encode("utf-8") if isinstance(data, str) else bytes(data)


_SPHERE_LINK = """<link name="{name}"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0"
izz="0.01"/></inertial><visual><geometry><mesh filename="ball.stl"/></geometry></visual>
<collision><geometry><mesh filename="ball.stl"/></geometry></collision></link>"""
_SPHERE_JOINT = """<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>
<origin xyz="{x} 0 0"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>"""


def test_heavy_ghost_meshes_are_decimated_to_the_budget_and_keep_their_shape(tmp_path):
    """Three links, each a 20 480-triangle ball of radius 5 cm: the ghosts share GHOST_FACES among them."""
    import trimesh

    from pmke_viz.scene import GHOST_FACES

    radius = 0.05
    trimesh.creation.icosphere(subdivisions=5, radius=radius).export(tmp_path / "ball.stl")
    links = "".join(_SPHERE_LINK.format(name=f"l{i}") for i in range(1, 4))
    joints = "".join(_SPHERE_JOINT.format(name=f"j{i}", parent=f"l{i - 1}" if i > 1 else "base", child=f"l{i}",
                                          x=0.2 if i > 1 else 0) for i in range(1, 4))
    (tmp_path / "balls.urdf").write_text(f'<robot name="balls"><link name="base"/>{links}{joints}</robot>')
    geom = arm_geometry(pmke.load_robot(str(tmp_path / "balls.urdf"), task="xy"))
    assert set(geom.ghost_stl) == {f"l{i}_0" for i in range(1, 4)}
    meshes = [trimesh.load(trimesh.util.wrap_as_stream(b), file_type="stl") for b in geom.ghost_stl.values()]
    assert sum(len(m.faces) for m in meshes) <= GHOST_FACES
    for m in meshes:  # a closed form: every vertex on the sphere, and the sphere's volume kept
        assert len(m.faces) >= 0.9 * GHOST_FACES / 3
        np.testing.assert_allclose(np.linalg.norm(m.vertices, axis=1), radius, rtol=0.02)
        assert m.volume == pytest.approx(4 / 3 * np.pi * radius**3, rel=0.03)
    # The arm itself is drawn from the URDF's own mesh file.
    cfg = pmke.config_from_dict({
        "robot": {"urdf": str(tmp_path / "balls.urdf"), "task": "xy", "q_init": [0.3, 1.2, 0.0]},
        "path": {"type": "line", "direction": [-0.62, -0.78], "length": 0.05, "duration": 1.0},
        "planner": {"dt": 0.05}})
    replay = build_replay(load_runs([pmke.plan(cfg, "lsv").save(tmp_path / "lsv")]), ghosts=2)
    objects = [c for c in page_commands(replay.html()) if c["type"] == "set_object"]
    robot_mesh = {_mesh_bytes(c) for c in objects if "/robot/" in c["path"]}
    ghost_mesh = {_mesh_bytes(c) for c in objects if "/ghosts/" in c["path"]}
    assert robot_mesh == {(tmp_path / "ball.stl").read_bytes()}
    assert ghost_mesh == set(geom.ghost_stl.values())


@pytest.mark.parametrize("arm,budget", BUDGETS)
def test_three_planner_page_fits_its_budget_with_each_mesh_once(tmp_path, config, arm, budget):
    replay = build_replay(load_runs(three_planner_folders(config, arm, tmp_path)))
    page = replay.write_html(tmp_path / "replay.html")
    assert page.stat().st_size <= budget
    html = page.read_text()
    payload, objects = scene_payload(html), [c for c in page_commands(html) if c["type"] == "set_object"]
    geom, checked, runs = arm_geometry(replay.runs[0].robot), 0, len(PLANNERS)
    for model, part, uses in ((geom.visual, "/robot/", runs), (geom.ghost, "/ghosts/", runs * DEFAULT_GHOSTS)):
        for g in model.geometryObjects:
            if not g.meshPath.endswith((".dae", ".stl")):
                continue
            drawn = [_mesh_bytes(c) for c in objects if part in c["path"] and c["path"].endswith("/" + g.name)]
            assert len(drawn) == uses and len(set(drawn)) == 1  # every run and every ghost draws the file ...
            source = geom.ghost_stl.get(g.name) if part == "/ghosts/" else None  # a decimated ghost mesh
            source = Path(g.meshPath).read_bytes() if source is None else source
            assert drawn[0].replace(b"\r\n", b"\n") == source.replace(b"\r\n", b"\n")
            assert payload.count(drawn[0]) == 1  # ... held once in the page
            checked += 1
    assert checked >= 6


# ---- compare ----------------------------------------------------------------
def test_compare_writes_figures_replays_and_an_index(tmp_path):
    out = tmp_path / "cmp"
    run_compare([ROOT / "configs" / "paper" / "sim1.yaml"], ["lsv", "pmke"], out, artifacts=write_compare_artifacts)
    index = (out / "index.html").read_text()
    assert index.count("<tr>") == 2 and "<th>config</th>" in index and "<td>sim1</td>" in index
    links = re.findall(r'(?:href|src)="([^"]+)"', index)
    assert "compare.md" in links and "sim1/replay.html" in links and "sim1/figures/joints.png" in links
    assert all((out / link).is_file() for link in links)
    paths = [a["path"] for a in _animations((out / "sim1" / "replay.html").read_text())]
    assert any("/run0_pmke/" in p for p in paths) and any("/run1_lsv/" in p for p in paths)


# ---- command line -----------------------------------------------------------
@pytest.mark.parametrize("command", ["replay", "plot"])
def test_bad_result_folders_give_one_line_and_status_2(tmp_path, command, cli):
    empty = tmp_path / "empty"
    empty.mkdir()
    target = tmp_path / "out"
    extra = ["--html", str(target)] if command == "replay" else ["--out", str(target)]
    for folder, message in [(tmp_path / "nope", "no such result folder"), (empty, "no result.json")]:
        proc = cli(command, str(folder), *extra)
        assert proc.returncode == 2
        assert len(proc.stderr.strip().splitlines()) == 1 and "Traceback" not in proc.stderr
        assert message in proc.stderr and str(folder) in proc.stderr
        assert not target.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["empty"]


def test_unusable_inputs_and_outputs_are_one_line_errors(folders, tmp_path, capsys):
    moved = tmp_path / "moved"
    shutil.copytree(folders["sim1/pmke"], moved)
    meta = json.loads((moved / "result.json").read_text())
    meta["config"]["robot"]["urdf"] = str(tmp_path / "gone.urdf")
    (moved / "result.json").write_text(json.dumps(meta))
    cases = [(["plot", str(moved), "--out", str(tmp_path / "o")], "gone.urdf: no such URDF file"),
             (["replay", str(folders["sim1/pmke"]), "--html", str(tmp_path)], "exists and is a folder"),
             (["plot", str(folders["sim1/pmke"]), "--out", str(moved / "result.json")], "exists and is a file")]
    for argv, message in cases:
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert len(err.strip().splitlines()) == 1 and message in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["moved"]


def test_replay_command_writes_the_page(folders, tmp_path, cli):
    page = tmp_path / "r.html"
    proc = cli("replay", str(folders["sim1/pmke"]), str(folders["sim1/lsv"]), "--html", str(page), "--ghosts", "3")
    assert proc.returncode == 0, proc.stderr
    assert "wrote" in proc.stdout and page.stat().st_size > 500_000
    assert [p.name for p in tmp_path.iterdir()] == ["r.html"]  # no temporary file left behind


def test_serve_prints_a_local_address_that_answers(folders):
    """A subprocess: the server runs until the command is interrupted, as a user would stop it."""
    proc = subprocess.Popen([sys.executable, "-m", "pmke", "replay", str(folders["sim1/pmke"]), "--serve"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT,
                            preexec_fn=with_ctrl_c)
    try:
        url = None
        for line in proc.stdout:
            if line.startswith("replay served at "):
                url = line.split()[3]
                break
        assert url and url.startswith("http://127.0.0.1:")
        with urllib.request.urlopen(url, timeout=10) as reply:
            assert reply.status == 200 and b"MeshCat" in reply.read()
    finally:
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=30)
    assert proc.returncode == 0
    with pytest.raises(OSError):  # meshcat's server went down with the command
        urllib.request.urlopen(url, timeout=5)
