"""What several test files share: the project's paths, the analytic planar arm (the oracle of the paper's
model), the free-base and scene builders, the browser and the shared result folders.

Test files import from here, never from each other or from conftest (conftest has the fixtures).
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import tempfile
from contextlib import contextmanager
from functools import cache
from pathlib import Path

import numpy as np
import pytest
import yaml
from matplotlib.image import imread

import pmke
from pmke.model.floating import BaseSpec, FloatingArm
from pmke.model.registry import robots_dir
from pmke.planners import clock

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "configs" / "paper"
ARMS = ROOT / "configs" / "arms"
SPACE = ROOT / "configs" / "space"
URDF = ROOT / "robots" / "space3dof.urdf"


def on_a_free_base(robot):
    """``robot`` on a free-floating base (3 kg; planar for xy tasks): for the costs only a free base has."""
    kind = "planar" if robot.task == "xy" else "free"
    pose = np.zeros(3 if kind == "planar" else 6)
    return FloatingArm(robot, BaseSpec(kind, 3.0, np.diag([0.04, 0.05, 0.06]), np.zeros(3), (0.2, 0.2, 0.2), pose))


def sim1_raw(scene=None, collision=None, q_init=None) -> dict:
    """The paper's sim 1 as a run-file mapping (the arm's URDF by absolute path), with a ``scene``, a
    ``robot.collision`` section or another ``q_init`` when given."""
    raw = yaml.safe_load((PAPER / "sim1.yaml").read_text())
    raw["robot"]["urdf"] = str(URDF)
    if scene is not None:
        raw["scene"] = scene
    if collision is not None:
        raw["robot"]["collision"] = collision
    if q_init is not None:
        raw["robot"]["q_init"] = q_init
    return raw


# The paper's arm (Table 3) by hand: planar 3R, absolute angles the running sums of q.
MASS = np.array([0.615, 0.615, 0.307])
LENGTH = np.array([0.176, 0.176, 0.1375])
IZZ = np.array([0.001811, 0.003173, 0.002103])
COM = np.array([0.0950, 0.0717, 0.0526])


def absolute_angles(q):
    return np.cumsum(q)


def analytic_fk(q):
    a = absolute_angles(q)
    return np.array([np.sum(LENGTH * np.cos(a)), np.sum(LENGTH * np.sin(a))])


def analytic_jacobian(q):
    a = absolute_angles(q)
    J = np.zeros((2, 3))
    for j in range(3):
        J[0, j] = -np.sum(LENGTH[j:] * np.sin(a[j:]))
        J[1, j] = np.sum(LENGTH[j:] * np.cos(a[j:]))
    return J


def analytic_mass(q):
    """M = sum_i m_i Jc_i^T Jc_i + Izz_i Jw_i^T Jw_i, CoM Jacobians by hand."""
    a = absolute_angles(q)
    M = np.zeros((3, 3))
    for i in range(3):
        Jc = np.zeros((2, 3))
        for j in range(i + 1):
            # point c_i on link i, moved by joint j: the links j..i-1 in full plus c_i
            lengths = np.concatenate([LENGTH[j:i], [COM[i]]])
            angles = a[j : i + 1]
            Jc[0, j] = -np.sum(lengths * np.sin(angles))
            Jc[1, j] = np.sum(lengths * np.cos(angles))
        Jw = np.zeros(3)
        Jw[: i + 1] = 1.0
        M += MASS[i] * Jc.T @ Jc + IZZ[i] * np.outer(Jw, Jw)
    return M


# The free-base configs (configs/space), loaded and planned once per worker.
CONFIGS = sorted(p.stem for p in SPACE.glob("*.yaml"))


@cache
def space_config(name: str, small: bool = False) -> pmke.Config:
    """A configs/space run; ``small``: the same on GLOBAL's small problem (:func:`small_raw`)."""
    path = SPACE / f"{name}.yaml"
    if not small:
        return pmke.load_config(path)
    return pmke.config_from_dict(small_raw(path), base=path.parent, source=path)


@cache
def space_plan(name: str, planner: str, small: bool = False) -> pmke.Result:
    return pmke.plan(space_config(name, small), planner)


def small_raw(path: Path, dt: float = 0.05, random_starts: int | None = 0) -> dict:
    """The run file at ``path`` as a mapping, made a small problem for GLOBAL: the same arm, path and
    settings on a coarser IK step ``dt`` (s; 200 samples of a 10 s path, not 1000) and ``random_starts``
    random starts (None: the file's; GLOBAL still polishes every planner's motion). For checks that hold
    on any problem."""
    raw = yaml.safe_load(path.read_text())
    raw.setdefault("planner", {})["dt"] = dt
    if random_starts is not None:
        raw["planner"]["global"] = {**raw["planner"].get("global", {}), "random_starts": random_starts}
    return raw


# Headless Chromium from Debian's packages, when installed.
CHROMIUM = shutil.which("chromium") or ("/usr/bin/chromium" if Path("/usr/bin/chromium").is_file() else None)
WIDTH, HEIGHT = 900, 600


def chromium(page: Path, png: Path) -> tuple[np.ndarray, str]:
    """Render ``page`` offline in headless Chromium: the screenshot (H x W x RGB, 0..1) and the final DOM."""
    with tempfile.TemporaryDirectory() as profile:
        cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-background-networking",
               "--disable-component-update", "--disable-sync", "--no-first-run", "--disable-gpu",
               "--enable-unsafe-swiftshader",  # software WebGL, allowed explicitly
               "--proxy-server=127.0.0.1:9",  # a dead port: any network fetch fails
               f"--user-data-dir={profile}", "--hide-scrollbars", f"--window-size={WIDTH},{HEIGHT}",
               "--virtual-time-budget=3000",  # let the embedded commands decode and the scene draw
               f"--screenshot={png}", "--dump-dom", page.as_uri()]
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=180)
    assert png.is_file(), proc.stderr[-2000:]
    return imread(png)[..., :3], proc.stdout


# Three-planner replay pages: the planners, the arms and each page's size budget.
PLANNERS = ("pmke", "lsv", "wpinv")


# A KUKA iiwa: from the installed example-robot-data if it ships one (6.0.0 does not), else
# from $PMKE_THIRD_PARTY_URDFS, a folder of URDFs nobody here wrote (CI points it at
# pybullet_data, installed in a scratch venv; pybullet is not a dependency).
_PYBULLET_IIWA = Path(os.environ.get("PMKE_THIRD_PARTY_URDFS", "/nonexistent")) / "kuka_iiwa" / "model.urdf"
IIWA_URDF = next(iter([*sorted(robots_dir().glob("*iiwa*/**/*.urdf")),
                       *([_PYBULLET_IIWA] if _PYBULLET_IIWA.is_file() else [])]), None)
IIWA_LINE = {"robot": {"task": "xyz", "q_init": [0.0, 0.6, 0.0, -1.3, 0.0, 0.9, 0.0]},
             "path": {"type": "line", "direction": [0.0, 1.0, -0.5], "length": 0.2, "duration": 10.0},
             "planner": {"dt": 0.01}}


# Three-planner pages (default ghosts and stride): the largest page size allowed, bytes (issue 15).
BUDGETS = [pytest.param("panda_line", 8_000_000, id="panda", marks=pytest.mark.slow),
           pytest.param("iiwa", 5_000_000, id="iiwa", marks=[pytest.mark.slow, pytest.mark.skipif(
               IIWA_URDF is None, reason="no KUKA iiwa: set PMKE_THIRD_PARTY_URDFS to pybullet_data")]),
           pytest.param("ur5_line", 5_000_000, id="ur5", marks=pytest.mark.slow)]


def three_planner_folders(config, arm: str, base: Path) -> list[Path]:
    """Result folders of PMKE, LSV and WPINV on ``arm``: a shipped config's name, or ``iiwa``."""
    if arm == "iiwa":
        cfg = pmke.config_from_dict({**IIWA_LINE, "robot": {**IIWA_LINE["robot"], "urdf": str(IIWA_URDF)}})
    else:
        cfg = config(arm)
    return [pmke.plan(cfg, p).save(base / p) for p in PLANNERS]


def with_ctrl_c() -> None:
    """``preexec_fn`` of a command a test interrupts as a user would: Ctrl-C restored to its default, since a
    shell starting pytest in the background (``cmd &``) hands its children SIGINT ignored."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


class BudgetClock:
    """A clock for the planners' time limits (:mod:`pmke.planners.clock`) that advances ``step`` s at every
    read: a time limit of T s is then a budget of about T / step reads, the same on any machine."""

    def __init__(self, step: float) -> None:
        self.step, self.reads = step, 0

    def __call__(self) -> float:
        self.reads += 1
        return self.reads * self.step


@contextmanager
def clock_budget(step: float):
    """``with clock_budget(step) as c:`` the planners read a :class:`BudgetClock`, then their clock as before
    (the suite's frozen one); each use starts its count afresh, hypothesis examples included."""
    c, old = BudgetClock(step), clock.now
    clock.now = c
    try:
        yield c
    finally:
        clock.now = old


# a sliding joint, a continuous one and a revolute one: the joint kinds beyond the paper's
SLIDE_AND_SPIN = """<?xml version="1.0"?>
<robot name="slide_and_spin">
  <link name="base"/>
  <joint name="slide" type="prismatic"><parent link="base"/><child link="carriage"/><axis xyz="1 0 0"/>
    <limit lower="-0.5" upper="0.5" effort="10" velocity="1"/></joint>
  <link name="carriage"><inertial><mass value="2.0"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <joint name="spin" type="continuous"><parent link="carriage"/><child link="arm1"/><axis xyz="0 0 1"/>
    <limit effort="10" velocity="3"/></joint>
  <link name="arm1"><inertial><origin xyz="0.15 0 0"/><mass value="0.5"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.004"/></inertial></link>
  <joint name="elbow" type="revolute"><parent link="arm1"/><child link="arm2"/><origin xyz="0.3 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-2.5" upper="2.5" effort="10" velocity="3"/></joint>
  <link name="arm2"><inertial><origin xyz="0.1 0 0"/><mass value="0.3"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.002"/></inertial></link>
  <joint name="tip" type="fixed"><parent link="arm2"/><child link="tool"/><origin xyz="0.2 0 0"/></joint>
  <link name="tool"/>
</robot>
"""
