"""Property tests (hypothesis, bounded): on random reachable paths no planner crashes or returns NaN,
and no motion marked ok breaks a limit, misses the path by more than 1e-6 m, or starts or ends moving
(each checked here from the motion itself, not by the validator); a motion that does is marked so.
Random garbage input always ends in one PmkeError line."""

from __future__ import annotations

import math

import numpy as np
import yaml
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import pmke

from helpers import SLIDE_AND_SPIN, URDF, clock_budget

BOUNDED = settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True)

planner_params = st.fixed_dictionaries({
    "horizon": st.integers(1, 3),
    "prediction_step": st.sampled_from([0.5, 1.0, 1.5]),
    "update_interval": st.sampled_from([0.1, 0.25, 0.5]),
    "method": st.sampled_from(["paper", "improved"]),
})


def _independent_problems(cfg: pmke.Config, r: pmke.Result) -> list[str]:
    """What is wrong with a motion, recomputed from q alone with the robot's forward kinematics."""
    robot, m = cfg.robot, r.motion
    dt, q = m.dt, m.q
    x = np.array([robot.forward(qi) for qi in q])
    err = np.max(np.linalg.norm((x - m.x_ref)[:, : min(3, robot.m)], axis=1))
    v = np.diff(q, axis=0) / dt
    a = np.diff(np.vstack([np.zeros(robot.nv), v, np.zeros(robot.nv)]), axis=0) / dt
    problems = []
    if err > 1e-6:
        problems.append(f"tracking {err:.2e} m")
    with np.errstate(invalid="ignore"):
        if np.any(q < robot.lower - 1e-9) or np.any(q > robot.upper + 1e-9):
            problems.append("position")
    if np.any(np.abs(v) > robot.velocity_limit * (1 + 1e-6) + 1e-9):
        problems.append("speed")
    if np.any(np.abs(a) > robot.acceleration_limit * (1 + 1e-6) + 1e-9):
        problems.append("acceleration (or not at rest at an end)")
    if m.singular:
        problems.append("singular")
    return problems


def _check(cfg: pmke.Config, planner: str) -> None:
    try:
        with clock_budget(0.05):  # GLOBAL's time limit of T s: a budget of about 20 T reads of its clock
            r = pmke.plan(cfg, planner)
    except pmke.PlannerError as exc:  # GLOBAL's budget spent before any start was done
        assert planner == "global" and "time limit ran out before any start" in str(exc), exc
        return
    m = r.motion
    for arr in (m.q, m.qd, m.x, m.sigma_min, r.series["energy_integral"]):
        assert np.all(np.isfinite(arr))
    if m.singular:
        assert m.singular_time is not None and 0 <= m.singular_time <= cfg.path.duration
    # what the motion shows, plus what the planner reported of its own work (a failed window, a
    # time limit reached under load), which no check of the motion can see
    problems = _independent_problems(cfg, r) + [status for status, _ in m.trouble]
    assert r.ok == (not problems), (r.status, r.status_reason, problems)
    assert r.status in ("ok", "singular", "tracking_failed", "limits_violated", "optimiser_failed", "time_limit")
    assert r.status_reason and "\n" not in r.status_reason
    assert r.motion.diagnostics.get("failed_updates", 0) <= r.motion.diagnostics.get("updates", 0)


def _config(raw: dict) -> pmke.Config:
    try:
        return pmke.config_from_dict(raw)
    except pmke.PathError as exc:  # an unreachable random path is not a planner failure
        assume("reach" not in str(exc))
        raise


@BOUNDED
@given(
    q2=st.floats(0.3, 1.8), q3=st.floats(-2.2, -0.3), angle=st.floats(0, 2 * math.pi),
    length=st.floats(0.02, 0.25), circle=st.booleans(), clockwise=st.booleans(),
    duration=st.sampled_from([3.0, 5.0]), params=planner_params, planner=st.sampled_from(["lsv", "pmke"]),
)
def test_random_paths_on_the_paper_arm(q2, q3, angle, length, circle, clockwise, duration, params, planner):
    u = [math.cos(angle), math.sin(angle)]
    path = ({"type": "circle", "radius": length / 3, "center_direction": u, "clockwise": clockwise}
            if circle else {"type": "line", "direction": u, "length": length})
    raw = {"robot": {"urdf": str(URDF), "task": "xy", "q_init": [0.0, q2, q3]},
           "path": {**path, "duration": duration}, "planner": {"name": planner, "pmke": params}}
    _check(_config(raw), planner)


@BOUNDED
@given(
    dq=st.lists(st.floats(-0.3, 0.3), min_size=7, max_size=7), direction=st.lists(st.floats(-1, 1), min_size=3,
                                                                                   max_size=3),
    length=st.floats(0.03, 0.3), circle=st.booleans(), params=planner_params,
    planner=st.sampled_from(["lsv", "pmke"]),
)
def test_random_paths_on_panda(dq, direction, length, circle, params, planner):
    assume(np.linalg.norm(direction) > 0.2)
    q0 = np.array([0.0, -0.785398, 0.0, -2.35619, 0.0, 1.5707, 0.785398]) + dq
    unit = np.asarray(direction) / np.linalg.norm(direction)  # the normal must not be parallel to it
    n = np.cross(unit, [0.0, 0.0, 1.0]) if abs(unit[2]) < 0.9 else np.cross(unit, [1.0, 0, 0])
    path = ({"type": "circle", "radius": length / 3, "center_direction": direction, "normal": n.tolist()}
            if circle else {"type": "line", "direction": direction, "length": length})
    raw = {"robot": {"name": "panda", "task": "xyz", "q_init": q0.tolist()},
           "path": {**path, "duration": 3.0}, "planner": {"name": planner, "pmke": params}}
    _check(_config(raw), planner)


json_values = st.recursive(
    st.none() | st.booleans() | st.integers(-5, 5) | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=8),
    lambda children: st.lists(children, max_size=4) | st.dictionaries(st.text(max_size=8), children, max_size=4),
    max_leaves=12,
)
VALID = yaml.safe_load((URDF.parents[1] / "configs" / "paper" / "sim1.yaml").read_text())
VALID["robot"]["urdf"] = str(URDF)
KEYS = [(s, k) for s in ("robot", "path", "planner") for k in VALID[s]] + [
    ("planner", "horizon"), ("planner", "lsv"), ("planner", "global"), ("path", "radius"), ("path", "points"),
    ("path", "normal"), ("path", "center_offset"), ("path", "center_direction"), ("path", "turns"),
    ("robot", "locked_joints")] + [("planner.pmke_paper", k) for k in (
        "horizon", "corrections", "cost", "dt", "speed", "method", "steering")]


def _one_line_error(fn) -> None:
    try:
        fn()
    except pmke.PmkeError as exc:
        msg = str(exc)
        assert msg and "\n" not in msg
    # anything else propagates and fails the test


ragged = st.lists(st.lists(st.floats(-1, 1), max_size=4), max_size=4)


@settings(max_examples=250, deadline=None, derandomize=True)
@given(key=st.sampled_from(KEYS), value=json_values | ragged, circle=st.booleans())
def test_garbage_values_give_one_line_errors(key, value, circle):
    raw = yaml.safe_load(yaml.safe_dump(VALID))
    if circle:
        raw["path"] = {"type": "circle", "radius": 0.05, "center_offset": [-0.05, 0.0]}
    section = raw
    for part in key[0].split("."):
        section = section[part]
    section[key[1]] = value
    _one_line_error(lambda: pmke.config_from_dict(raw))


@settings(max_examples=60, deadline=None, derandomize=True)
@given(doc=json_values)
def test_garbage_documents_give_one_line_errors(doc):
    _one_line_error(lambda: pmke.config_from_dict(doc))


@settings(max_examples=60, deadline=None, derandomize=True)
@given(text=st.text(max_size=60))
def test_garbage_yaml_text_gives_one_line_errors(tmp_path_factory, text):
    path = tmp_path_factory.mktemp("g") / "c.yaml"
    path.write_text(text)
    _one_line_error(lambda: pmke.load_config(path))


URDF_TEXT = URDF.read_text()


@settings(max_examples=60, deadline=None, derandomize=True)
@given(start=st.integers(0, len(URDF_TEXT)), width=st.integers(1, 400), junk=st.text(max_size=20))
def test_mangled_urdf_gives_one_line_errors(tmp_path_factory, start, width, junk):
    path = tmp_path_factory.mktemp("u") / "arm.urdf"
    path.write_text(URDF_TEXT[:start] + junk + URDF_TEXT[start + width:])
    _one_line_error(lambda: pmke.load_robot(str(path), task="xy"))


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True)
@given(
    q=st.tuples(st.floats(-0.3, 0.3), st.floats(-4, 4), st.floats(0.3, 2.0)), angle=st.floats(0, 2 * math.pi),
    length=st.floats(0.02, 0.3), circle=st.booleans(), duration=st.sampled_from([2.0, 4.0]),
    acc=st.sampled_from([0.5, 5.0]), planner=st.sampled_from(["lsv", "pmke", "global"]),
)
def test_random_paths_on_a_prismatic_and_continuous_arm(tmp_path_factory, q, angle, length, circle, duration, acc,
                                                        planner):
    urdf = tmp_path_factory.mktemp("arm") / "slide_and_spin.urdf"
    urdf.write_text(SLIDE_AND_SPIN)
    u = [math.cos(angle), math.sin(angle)]
    path = ({"type": "circle", "radius": length / 3, "center_direction": u} if circle
            else {"type": "line", "direction": u, "length": length})
    raw = {"robot": {"urdf": str(urdf), "ee_frame": "tool", "task": "xy", "q_init": list(q), "max_acceleration": acc},
           "path": {**path, "duration": duration},
           "planner": {"name": planner, "global": {"time_limit": 3, "random_starts": 1, "dp_knots": 10}}}
    _check(_config(raw), planner)
