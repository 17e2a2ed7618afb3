"""The free-floating base against independent checks: a planar two-link arm written out by hand,
finite differences, Pinocchio's centroidal momentum and centre of mass, and the fixed-base limit."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
import yaml

import pmke
from pmke.config.base_section import free_base
from pmke.model.floating import BaseSpec, FloatingArm

from helpers import CONFIGS, ROOT, SPACE, space_config, space_plan

M0, I0, M1, M2, L1, L2, C1, C2, J1, J2 = 4.0, 0.09, 1.2, 0.8, 0.5, 0.4, 0.22, 0.17, 0.03, 0.012
TWO_LINK = f"""<robot name="two_link">
  <link name="base"/>
  <joint name="q1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit lower="-6" upper="6" effort="1" velocity="10"/></joint>
  <link name="l1"><inertial><origin xyz="{C1} 0 0"/><mass value="{M1}"/>
    <inertia ixx="0.001" iyy="{J1}" izz="{J1}" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="q2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="{L1} 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-6" upper="6" effort="1" velocity="10"/></joint>
  <link name="l2"><inertial><origin xyz="{C2} 0 0"/><mass value="{M2}"/>
    <inertia ixx="0.001" iyy="{J2}" izz="{J2}" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="tip" type="fixed"><parent link="l2"/><child link="ee"/><origin xyz="{L2} 0 0"/></joint>
  <link name="ee"/>
</robot>"""


def _two_link_urdf(tmp_path) -> str:
    path = tmp_path / "two_link.urdf"
    path.write_text(TWO_LINK)
    return str(path)


def _two_link(tmp_path, yaw: float = 0.0) -> FloatingArm:
    arm = pmke.load_robot(_two_link_urdf(tmp_path), "ee", "xy")
    return FloatingArm(arm, BaseSpec("planar", M0, np.diag([I0, I0, I0]), np.zeros(3), (0.2, 0.2, 0.1),
                                     np.array([0.3, -0.2, yaw])))


def _closed_form(theta: float, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """J* (2 x 2) and the yaw rate per joint speed, -b/a, of the two-link arm on a free base, by hand.

    With the centre of mass c fixed, body k sits at c + s_k, s_k = r_k - rho (r_k from the base
    origin, rho the mass-weighted mean of the r's); the angular momentum about c is
    ``sum m_k s_k x ds_k + sum I_k dphi_k = a dtheta + b . dq``, zero.
    """
    p1, p2 = theta + q[0], theta + q[0] + q[1]
    e = lambda p: np.array([np.cos(p), np.sin(p)])  # noqa: E731
    n = lambda p: np.array([-np.sin(p), np.cos(p)])  # noqa: E731
    # positions from the base origin and their derivatives in (theta, q1, q2), columns
    r = [np.zeros(2), C1 * e(p1), L1 * e(p1) + C2 * e(p2)]
    dr = [np.zeros((2, 3)), C1 * np.column_stack([n(p1), n(p1), 0 * n(p1)]),
          np.column_stack([L1 * n(p1) + C2 * n(p2), L1 * n(p1) + C2 * n(p2), C2 * n(p2)])]
    masses, total = [M0, M1, M2], M0 + M1 + M2
    rho = sum(m * ri for m, ri in zip(masses, r, strict=True)) / total
    drho = sum(m * d for m, d in zip(masses, dr, strict=True)) / total
    cross = lambda a, b: a[0] * b[1] - a[1] * b[0]  # noqa: E731
    row = sum(m * np.array([cross(ri - rho, (d - drho)[:, k]) for k in range(3)])
              for m, ri, d in zip(masses, r, dr, strict=True))
    row = row + np.array([I0 + J1 + J2, J1 + J2, J2])  # the bodies' own spin: phi_0, phi_1, phi_2
    yaw_rate = -row[1:] / row[0]
    de = np.column_stack([L1 * n(p1) + L2 * n(p2), L1 * n(p1) + L2 * n(p2), L2 * n(p2)]) - drho
    return de[:, 1:] + np.outer(de[:, 0], yaw_rate), yaw_rate


@pytest.mark.parametrize("yaw", [0.0, 0.7])
@pytest.mark.parametrize("q", [[0.4, 0.9], [-1.1, 2.0], [2.5, -0.6]])
def test_generalized_jacobian_is_the_closed_form_of_a_two_link_arm(tmp_path, yaw, q):
    robot = _two_link(tmp_path, yaw)
    q = np.array(q)
    robot = robot.at_start(q)
    J_star, yaw_rate = _closed_form(yaw, q)
    np.testing.assert_allclose(robot.jacobian(q), J_star, rtol=1e-10, atol=1e-12)
    G = robot.base_velocity_map(q)
    np.testing.assert_allclose(G[2], yaw_rate, rtol=1e-10, atol=1e-12)


def test_base_yaw_along_a_motion_is_the_integral_of_the_closed_form(tmp_path):
    """Angular momentum conserved: the base turns by the line integral of -b/a along the joints' path."""
    q0 = np.array([0.4, 0.9])
    cfg = pmke.config_from_dict({
        "robot": {"urdf": _two_link_urdf(tmp_path), "ee_frame": "ee", "task": "xy", "q_init": q0.tolist(),
                  "base": {"type": "free", "mass": M0, "inertia": [I0], "pose": [0.3, -0.2, 0.0]}},
        "path": {"type": "line", "direction": [-1.0, 0.3], "length": 0.2, "duration": 4.0},
        "planner": {"name": "lsv", "dt": 0.01}})
    motion = pmke.plan(cfg, "lsv").motion
    yaw = np.unwrap(np.arctan2(motion.base[:, 3], motion.base[:, 2]))
    s = np.linspace(0.0, 1.0, 41)
    expected = [0.0]
    for a, b in zip(motion.q[:-1], motion.q[1:], strict=True):
        rates = np.array([_closed_form(0.0, a + si * (b - a))[1] @ (b - a) for si in s])
        expected.append(expected[-1] + np.trapezoid(rates, s))
    assert abs(yaw[-1] - yaw[0]) > 1e-3  # the base did turn
    np.testing.assert_allclose(yaw - yaw[0], expected, atol=1e-9)


@pytest.mark.parametrize("name", ["space3dof", "panda"])
def test_generalized_jacobian_is_the_derivative_of_the_integrated_end_effector(name):
    cfg = space_config("sim1_free" if name == "space3dof" else "panda_free")
    robot, q = cfg.robot, cfg.q_init  # anchored at q
    eps = 1e-6
    fd = np.array([(robot.forward(q + eps * e) - robot.forward(q - eps * e)) / (2 * eps) for e in np.eye(robot.nv)]).T
    np.testing.assert_allclose(robot.jacobian(q), fd, atol=1e-8)






FREE_PLANNERS = ("lsv", "wpinv", "pmke")
# The planar base in the default suite; the other free-base configs in the slow set.
BY_WEIGHT = [n if n == "sim1_free" else pytest.param(n, marks=pytest.mark.slow) for n in CONFIGS]


def _space_raw(name: str = "sim1_free") -> dict:
    """A configs/space run file as a mapping, its URDF path made absolute (it leaves its folder)."""
    raw = yaml.safe_load((SPACE / f"{name}.yaml").read_text())
    if "urdf" in raw["robot"]:
        raw["robot"]["urdf"] = str(ROOT / "robots" / "space3dof.urdf")
    return raw


def _free_run(tmp_path, edit, name: str = "sim1_free"):
    """``name``'s run file edited by ``edit(raw)``, written to tmp_path/run.yaml."""
    raw = _space_raw(name)
    edit(raw)
    path = tmp_path / "run.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path


# In the default suite, on 200 IK steps: every planner on the planar base, LSV on the free-flyer; the rest,
# full length, in the slow set.
MOMENTUM = [pytest.param(n, p, quick, id=f"{p}-{n}", marks=() if quick else pytest.mark.slow)
            for n in CONFIGS for p in FREE_PLANNERS
            for quick in [n == "sim1_free" or (n, p) == ("panda_free", "lsv")]]


@pytest.mark.parametrize("name,planner,small", MOMENTUM)
def test_momentum_is_conserved_and_the_centre_of_mass_stays(name, planner, small):
    r = space_plan(name, planner, small)
    assert r.ok, r.status_reason
    robot, m = space_config(name).robot, r.motion
    # the planner's base twist G(q) qd against Pinocchio's centroidal momentum, at every sample
    assert r.metrics["base"]["max_momentum_deviation"] < 1e-9
    # and the base's integrated poses, differenced over each step: up to ~1e-4 at the steps leaving and
    # reaching rest, ~1e-10 at the median
    assert r.metrics["base"]["max_momentum_deviation_integrated"] < 1e-3
    data = robot.fmodel.createData()
    com = np.array([pin.centerOfMass(robot.fmodel, data, robot.full(b, q)) for b, q in zip(m.base, m.q,
                                                                                            strict=True)])
    planar = robot.base_spec.kind == "planar"
    k = 2 if planar else 3
    np.testing.assert_allclose(com[:, :k], np.broadcast_to(com[0, :k], com[:, :k].shape), rtol=0, atol=1e-12)
    assert r.metrics["max_tracking_error"] < 1e-6  # on the inertial path
    assert r.metrics["base"]["attitude_change"] > 0  # the base does react


@pytest.mark.parametrize("name", BY_WEIGHT)
def test_pmke_spends_less_than_lsv_on_a_free_base(name):
    assert space_plan(name, "pmke").ok, space_plan(name, "pmke").status_reason
    cost = space_config(name).settings("pmke").cost  # the run's own cost: kinetic energy, or the torques
    spent = {p: space_plan(name, p).metrics["costs"][cost] for p in ("pmke", "lsv")}
    assert spent["pmke"] < spent["lsv"]


@pytest.mark.parametrize("planner", FREE_PLANNERS)
def test_a_base_a_billion_times_heavier_is_a_fixed_base(planner):
    cfg = space_config("sim1_free")
    fixed = pmke.plan(pmke.load_config(ROOT / "configs" / "paper" / "sim1.yaml"), planner)
    spec = cfg.robot.base_spec
    heavy = FloatingArm(cfg.robot.arm, BaseSpec(spec.kind, spec.mass * 1e9, spec.inertia * 1e9, spec.com, spec.size,
                                                spec.pose))
    r = pmke.plan(pmke.Config(heavy, cfg.path, cfg.q_init, planner, cfg.dt, cfg.data, None, cfg.sections), planner)
    assert r.ok, r.status_reason
    np.testing.assert_allclose(r.motion.q, fixed.motion.q, rtol=1e-6, atol=1e-6 * np.max(np.abs(fixed.motion.q)))
    assert r.metrics["kinetic_energy_integral"] == pytest.approx(fixed.metrics["kinetic_energy_integral"], rel=1e-6)


def test_base_rate_cost_is_the_base_yaw_rate_squared():
    r = space_plan("sim1_free", "lsv")
    yaw = np.unwrap(np.arctan2(r.motion.base[:, 3], r.motion.base[:, 2]))
    rate = np.diff(yaw) / r.motion.dt
    assert r.metrics["costs"]["base_rate"] == pytest.approx(0.5 * np.sum(rate**2) * r.motion.dt, rel=2e-3)


def test_weighing_the_base_rate_turns_the_base_less():
    cfg = space_config("sim1_free")
    plain = pmke.plan(cfg, "wpinv")
    raw = {"name": "wpinv", "dt": cfg.dt, "wpinv": {"cost": "kinetic_energy + 1 * base_rate"}}
    traded = pmke.plan(cfg.with_planner(raw), "wpinv")
    assert traded.ok
    assert traded.metrics["base"]["attitude_change"] < 0.5 * plain.metrics["base"]["attitude_change"]
    assert traded.metrics["kinetic_energy_integral"] > plain.metrics["kinetic_energy_integral"]


def test_fixed_mount_force_is_newtons_law_for_the_arms_centre_of_mass():
    """F = m_arm (c'' - g): the mount's force from RNEA against the arm's centre of mass, differenced."""
    cfg = pmke.load_config(ROOT / "configs" / "arms" / "panda_line.yaml")
    r = pmke.plan(cfg, "lsv")
    from pmke.evaluate.reactions import mount_wrenches

    w = mount_wrenches(cfg.robot, r.motion)
    model, data = cfg.robot.model, cfg.robot.model.createData()
    c = np.array([pin.centerOfMass(model, data, cfg.robot.to_pin(q)) for q in r.motion.q])
    moving = sum(model.inertias[i].mass for i in range(1, model.njoints))
    total = moving + model.inertias[0].mass  # the root link, still, is held by the mount too
    dt = r.motion.dt
    acc = (c[2:] - 2 * c[1:-1] + c[:-2]) / dt**2  # the samples' own accelerations: rest before and after
    np.testing.assert_allclose(w[1:-1, :3], moving * acc - total * cfg.robot.gravity, atol=1e-6 * total * 9.81)
    assert r.metrics["reactions"]["peak_force"] == pytest.approx(np.max(np.linalg.norm(w[:, :3], axis=1)))


def test_free_base_is_the_urdf_root_link_or_a_body_it_rides_on():
    arm = pmke.load_robot("panda")
    root = arm.model.inertias[0]
    alone = free_base({"mass": None, "inertia": None, "com": None, "size": None, "pose": None}, arm, None)
    assert alone.fmodel.inertias[1].mass == pytest.approx(root.mass)
    np.testing.assert_allclose(alone.fmodel.inertias[1].inertia, root.inertia, atol=1e-12)
    body = free_base({"mass": 20.0, "inertia": [0.5, 0.5, 0.5], "com": None, "size": None, "pose": None},
                     pmke.load_robot("panda"), None)
    assert body.fmodel.inertias[1].mass == pytest.approx(20.0 + root.mass)


BASE_CASES = {
    "a word that is not fixed": ("floating", ["robot.base", "floating"]),
    "unknown type": ({"type": "orbit"}, ["robot.base.type", "orbit"]),
    "unknown key": ({"type": "free", "mas": 3.0}, ["robot.base.mas", "mass"]),
    "negative mass": ({"type": "free", "mass": -1.0, "inertia": [0.1]}, ["robot.base.mass", "> 0"]),
    "mass without inertia": ({"type": "free", "mass": 2.0}, ["robot.base.inertia", "mass"]),
    "inertia of a wrong length": ({"type": "free", "mass": 2.0, "inertia": [0.1, 0.2]}, ["robot.base.inertia", "6"]),
    "inertia not positive": ({"type": "free", "mass": 2.0, "inertia": [0.1, -0.2, 0.1]},
                             ["robot.base.inertia", "positive definite"]),
    "pose of a wrong length": ({"type": "free", "mass": 2.0, "inertia": [0.1], "pose": [0.0, 0.0]},
                               ["robot.base.pose", "x, y, yaw"]),
    "size not positive": ({"type": "free", "mass": 2.0, "inertia": [0.1], "size": [0.1, 0.0, 0.1]},
                          ["robot.base.size", "> 0"]),
    "a fixed base with a mass": ({"type": "fixed", "mass": 2.0}, ["robot.base.mass", "free"]),
    "a root link with no mass": ({"type": "free"}, ["robot.base", "root link", "mass"]),
    "moments no body has": ({"type": "free", "mass": 2.0, "inertia": [0.1, 0.1, 0.5]},
                            ["robot.base.inertia", "triangle inequality"]),
    "a centre of mass 10 m off": ({"type": "free", "mass": 2.0, "inertia": [0.1], "com": [10.0, 0.0, 0.0]},
                                  ["robot.base.com", "not near the body"]),
    "a centre of mass 1000 km off": ({"type": "free", "mass": 2.0, "inertia": [0.1], "com": [0.0, 1e6, 0.0],
                                      "size": [0.3, 0.3, 0.1]}, ["robot.base.com", "0.45"]),
}


@pytest.mark.parametrize("case", list(BASE_CASES))
def test_bad_base_sections_are_one_line(case, tmp_path, cli, one_line_error):
    base, needles = BASE_CASES[case]
    path = _free_run(tmp_path, lambda raw: raw["robot"].update(base=base))
    one_line_error(cli("run", str(path), "--out", str(tmp_path / "o")), *needles)
    assert not (tmp_path / "o").exists()


def test_gravity_with_a_free_base_is_one_line(tmp_path, cli, one_line_error):
    path = _free_run(tmp_path, lambda raw: raw["robot"].update(gravity=[0.0, 0.0, -9.81]))
    one_line_error(cli("run", str(path), "--out", str(tmp_path / "o")), "robot.gravity", "free fall")


def test_window_jacobian_is_exact_far_from_a_turned_anchor():
    """A PMKE window's samples lie far from the anchor, with the base turned by the motion so far:
    there too the Jacobian is the derivative of the end effector's integrated position."""
    cfg = space_config("sim4_free")
    robot = cfg.robot
    motion = space_plan("sim4_free", "lsv").motion
    k = len(motion.q) // 2
    robot = robot.at_start(motion.q[k], motion.base[k])  # the base as the motion turned it (0.3 rad here)
    assert abs(np.arctan2(motion.base[k, 3], motion.base[k, 2])) > 0.1
    q = motion.q[k] + np.array([0.3, -0.2, 0.25])
    eps = 1e-6
    fd = np.array([(robot.forward(q + eps * e) - robot.forward(q - eps * e)) / (2 * eps) for e in np.eye(3)]).T
    np.testing.assert_allclose(robot.jacobian(q), fd, atol=1e-8)
    assert np.array_equal(cfg.robot.q_anchor, cfg.q_init)  # the config's model is where it was


@pytest.mark.parametrize("name", CONFIGS)
def test_base_orientation_stays_a_unit_rotation(name):
    base = space_plan(name, "lsv").motion.base
    rot = base[:, 2:4] if base.shape[1] == 4 else base[:, 3:7]
    np.testing.assert_allclose(np.linalg.norm(rot, axis=1), 1.0, atol=1e-12)


@pytest.mark.parametrize("base", [{"type": "free", "mass": 10.0, "inertia": [0.15], "com": [-0.15, 0.0, 0.0]},
                                  {"type": "free", "mass": 10.0, "inertia": [0.1, 0.2, 0.15, 0.01, 0.0, 0.0]}])
def test_the_echoed_free_base_config_reproduces_the_run(base):
    raw = _space_raw()
    raw["robot"]["base"] = base
    raw["planner"]["dt"] = 0.05  # 200 IK steps: the echo either reproduces the run or not, on any length
    r = pmke.plan(pmke.config_from_dict(raw), "lsv")
    again = pmke.plan(pmke.config_from_dict({k: v for k, v in r.config.items() if k != "steps"}), "lsv")
    np.testing.assert_array_equal(again.motion.q, r.motion.q)
    np.testing.assert_array_equal(again.motion.base, r.motion.base)


def test_a_root_link_base_echo_reloads_to_the_same_base():
    raw = {"robot": {"name": "panda", "ee_frame": "panda_hand_tcp", "task": "xyz",
                     "q_init": [0.0, -0.785398, 0.0, -2.35619, 0.0, 1.5707, 0.785398], "base": {"type": "free"}},
           "path": {"type": "line", "direction": [0.0, 1.0, 0.0], "length": 0.05, "duration": 2.0},
           "planner": {"name": "lsv", "dt": 0.01}}
    r = pmke.plan(pmke.config_from_dict(raw), "lsv")
    again = pmke.plan(pmke.config_from_dict({k: v for k, v in r.config.items() if k != "steps"}), "lsv")
    np.testing.assert_array_equal(again.motion.base, r.motion.base)


def test_mount_reactions_follow_the_robots_gravity():
    cfg = pmke.load_config(ROOT / "configs" / "arms" / "panda_line.yaml")
    r = pmke.plan(cfg, "lsv")
    from pmke.evaluate.reactions import reaction_summary

    on_earth = reaction_summary(cfg.robot, r.motion)["peak_force"]
    cfg.robot.set_gravity(np.zeros(3))
    in_space = reaction_summary(cfg.robot, r.motion)["peak_force"]
    cfg.robot.set_gravity(np.array([0.0, 0.0, -9.81]))
    assert in_space < 0.1 * on_earth


def test_weighted_sum_weights_take_exponents():
    assert pmke.get_cost("kinetic_energy + 1e+2 * base_rate").name == "1 * kinetic_energy + 100 * base_rate"


def test_base_rate_alone_is_refused_in_one_line(tmp_path, cli, one_line_error):
    path = _free_run(tmp_path, lambda r: r["planner"].update(name="wpinv", wpinv={"cost": "base_rate"}))
    one_line_error(cli("run", str(path), "--out", str(tmp_path / "o")), "planner.wpinv.cost", "semidefinite")


def test_the_base_rate_on_a_fixed_base_is_refused_in_one_line(tmp_path, cli, one_line_error):
    raw = yaml.safe_load((ROOT / "configs" / "paper" / "sim1.yaml").read_text())
    raw["robot"]["urdf"] = str(ROOT / "robots" / "space3dof.urdf")
    raw["planner"].update(name="pmke", pmke={"cost": "kinetic_energy + 1 * base_rate"})
    path = tmp_path / "run.yaml"
    path.write_text(yaml.safe_dump(raw))
    one_line_error(cli("run", str(path), "--out", str(tmp_path / "o")), "planner.pmke.cost", "base_rate")
    proc = cli("compare", str(ROOT / "configs" / "paper" / "sim1.yaml"), "--planners", "lsv", "--cost",
               "base_rate", "--out", str(tmp_path / "c"))
    one_line_error(proc, "--cost base_rate", "sim1.yaml", "fixed")
    assert not (tmp_path / "o").exists() and not (tmp_path / "c").exists()


def test_a_planar_base_needs_a_planar_arm(tmp_path, cli, one_line_error):
    path = _free_run(tmp_path, lambda raw: raw["robot"].update(task="xy"), "panda_free")
    one_line_error(cli("run", str(path), "--out", str(tmp_path / "o")), "robot.base", "x-y plane")


def test_kinematics_after_a_plan_see_the_base_where_it_began():
    cfg = space_config("sim1_free")
    pmke.plan(cfg, "lsv")
    np.testing.assert_allclose(cfg.robot.forward(cfg.q_init), cfg.path.sample(np.array([0.0]))[0][0], atol=1e-12)


def test_export_writes_the_free_base_pose(tmp_path):
    r = space_plan("sim3_free", "lsv")
    folder = r.save(tmp_path / "lsv")
    csv = pmke.export(folder, "csv")
    header = csv.read_text().splitlines()[0].split(",")
    table = np.loadtxt(csv, delimiter=",", skiprows=1)
    col = {h: table[:, i] for i, h in enumerate(header)}
    yaw = np.arctan2(r.motion.base[:, 3], r.motion.base[:, 2])
    np.testing.assert_allclose(col["base.x"], r.motion.base[:, 0], atol=1e-15)
    np.testing.assert_allclose(col["base.qz"], np.sin(yaw / 2), atol=1e-15)
    np.testing.assert_allclose(col["base.qw"], np.cos(yaw / 2), atol=1e-15)
    import json

    resampled = json.loads(pmke.export(folder, "json", tmp_path / "t.json", rate=25.0).read_text())
    poses = resampled["base_poses"]
    assert len(poses) == len(resampled["points"]) == 251
    q = np.array(poses[100]["rotation"])  # t = 4 s, a sample of the planner's too
    assert 2 * np.arctan2(q[2], q[3]) == pytest.approx(yaw[400], abs=1e-12)
