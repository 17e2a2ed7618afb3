"""GLOBAL on a free-floating base against independent checks: the base map's derivatives against finite
differences, the other planners' costs, Pinocchio's centroidal momentum and centre of mass, feasible
perturbations of its optimum, and the fixed-base limit."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
import yaml

import pmke
from pmke.model.floating import BaseSpec, FloatingArm
from pmke.planners.wholepath.floatpath import FloatingPathProblem

from helpers import CONFIGS, ROOT, SPACE, small_raw, space_config, space_plan

LOCAL = ("lsv", "wpinv", "pmke")


@pytest.mark.parametrize("name", ["sim3_free", "panda_free"])
def test_base_map_jacobians_are_the_derivatives_of_the_base_map(name):
    robot, q0 = space_config(name).robot, space_config(name).q_init  # anchored at q0
    rng = np.random.default_rng(1)
    qa = q0 + 0.1 * rng.normal(size=robot.nv)
    q = qa + 0.05 * rng.normal(size=robot.nv)
    ba = robot.base_from(robot.b_anchor, q0, qa)
    b1 = robot.base_from(ba, qa, q)
    h = 1e-6

    def fd(f, k):
        return np.array([(pin.difference(robot.root, b1, f(e)) - pin.difference(robot.root, b1, f(-e))) / (2 * h)
                         for e in np.eye(k) * h]).T

    Ab, Aa, Aq = robot.base_map_jacobians(ba, qa, q)
    np.testing.assert_allclose(Ab, fd(lambda e: robot.base_from(pin.integrate(robot.root, ba, e), qa, q), robot.nb),
                               atol=1e-8)
    np.testing.assert_allclose(Aa, fd(lambda e: robot.base_from(ba, qa + e, q), robot.nv), atol=1e-8)
    np.testing.assert_allclose(Aq, fd(lambda e: robot.base_from(ba, qa, q + e), robot.nv), atol=1e-8)
    assert np.max(np.abs(Aq)) > 0.1  # the base does follow the joints


# The planar base on GLOBAL's small problem (200 samples, no random starts) in the default suite; in the slow
# set every other config on its small problem, and one planar and the free-flyer's config at full length (the
# others at full length took 30-90 s each: docs/space.md has their figures).
FULL = ("sim1_free", "panda_free")
RUNS = ([pytest.param("sim1_free", True, id="sim1_free-small")]
        + [pytest.param(n, True, id=f"{n}-small", marks=pytest.mark.slow) for n in CONFIGS if n != "sim1_free"]
        + [pytest.param(n, False, id=n, marks=pytest.mark.slow) for n in FULL])


@pytest.mark.parametrize("name,small", RUNS)
def test_global_on_a_free_base_conserves_momentum_and_is_at_or_below_every_planner(name, small):
    g = space_plan(name, "global", small)
    assert g.ok, g.status_reason
    cfg = space_config(name, small)  # after the plan, kinematics see the base where it began
    np.testing.assert_allclose(cfg.robot.forward(cfg.q_init), cfg.path.sample(np.array([0.0]))[0][0], atol=1e-12)
    assert g.metrics["base"]["max_momentum_deviation"] < 1e-9
    assert g.metrics["base"]["max_momentum_deviation_integrated"] < 1e-3
    robot, m = cfg.robot, g.motion
    data = robot.fmodel.createData()
    com = np.array([pin.centerOfMass(robot.fmodel, data, robot.full(b, q)) for b, q in zip(m.base, m.q,
                                                                                            strict=True)])
    k = 2 if robot.base_spec.kind == "planar" else 3
    np.testing.assert_allclose(com[:, :k], np.broadcast_to(com[0, :k], com[:, :k].shape), rtol=0, atol=1e-12)
    assert g.metrics["max_tracking_error"] < 1e-6  # on the inertial path
    cost = cfg.settings("global").cost  # the run's own cost: kinetic energy, or the torques
    for planner in LOCAL:
        other = space_plan(name, planner, small)
        assert other.ok, other.status_reason
        assert g.metrics["costs"][cost] <= other.metrics["costs"][cost], planner


def test_global_optimum_on_a_free_base_is_not_lowered_by_feasible_perturbations():
    """Smooth joint bumps in mid-motion, put back on the path with the base integrated along them: none is
    cheaper than GLOBAL's motion (a constrained local minimum)."""
    cfg, g = space_config("sim1_free", True), space_plan("sim1_free", "global", True)
    m = g.motion
    robot = cfg.robot  # anchored where the plan starts
    P = FloatingPathProblem(robot, m.x_ref, np.diff(m.t), "kinetic_energy", robot.b_anchor)
    E0 = P.energy(m.q)
    assert E0 == pytest.approx(g.metrics["kinetic_energy_integral"], rel=1e-9)
    t = m.t / m.t[-1]
    rng = np.random.default_rng(0)
    for _ in range(4):
        centre, width = rng.uniform(0.3, 0.7), rng.uniform(0.05, 0.2)
        bump = np.exp(-(((t - centre) / width) ** 2))[:, None] * rng.normal(size=robot.nv)
        bump[0] = 0.0  # q_0 is given
        for eps in (1e-3, -1e-3):
            Q, ok = P.project(m.q + eps * bump)
            assert ok
            assert np.max(np.abs(Q - m.q)) > 1e-4  # a real move
            assert P.energy(Q) >= E0 * (1 - 1e-9)


@pytest.mark.slow  # a heavy run: the slow set (python -m pytest -m slow), which CI runs too
def test_global_on_a_base_a_billion_times_heavier_is_global_on_a_fixed_base():
    cfg, paper = space_config("sim1_free", True), ROOT / "configs" / "paper" / "sim1.yaml"
    fixed = pmke.plan(pmke.config_from_dict(small_raw(paper), base=paper.parent), "global")
    spec = cfg.robot.base_spec
    heavy = FloatingArm(cfg.robot.arm, BaseSpec(spec.kind, spec.mass * 1e9, spec.inertia * 1e9, spec.com, spec.size,
                                                spec.pose))
    r = pmke.plan(pmke.Config(heavy, cfg.path, cfg.q_init, "global", cfg.dt, cfg.data, None, cfg.sections), "global")
    assert r.ok and fixed.ok, (r.status_reason, fixed.status_reason)
    assert r.metrics["kinetic_energy_integral"] == pytest.approx(fixed.metrics["kinetic_energy_integral"], rel=1e-6)
    np.testing.assert_allclose(r.motion.q, fixed.motion.q, atol=1e-4)  # 4e-5 rad measured: the optimum is flat


def test_pmke_run_global_on_a_free_base_writes_the_base(cli, tmp_path):
    raw = small_raw(SPACE / "sim1_free.yaml")
    raw["robot"]["urdf"] = str(ROOT / "robots" / "space3dof.urdf")
    (tmp_path / "run.yaml").write_text(yaml.safe_dump(raw))
    proc = cli("run", str(tmp_path / "run.yaml"), "--planner", "global", "--out", str(tmp_path / "o"))
    assert proc.returncode == 0, proc.stderr
    meta, arrays = pmke.load_result(tmp_path / "o")
    assert meta["status"] == "ok", meta["status_reason"]
    assert arrays["base"].shape == (len(arrays["t"]), 4)


def test_multipliers_survive_an_exactly_singular_constraint_jacobian():
    """A zero row (J* singular at a sample): the least-squares multipliers stay finite and still solve the
    other rows exactly (against numpy's lstsq)."""
    from scipy import sparse

    from pmke.planners.wholepath.floatpath import _least_squares_multipliers

    A = np.array([[1.0, 2.0, 0.0], [0.0, 0.0, 0.0], [0.0, 1.0, 3.0]])
    g = np.array([0.3, -1.0, 2.0])
    mu = _least_squares_multipliers(sparse.csr_matrix(A), g)
    assert np.all(np.isfinite(mu))
    ref = np.linalg.lstsq(A.T, -g, rcond=None)[0]
    np.testing.assert_allclose(A.T @ mu, A.T @ ref, atol=1e-8)


def _coarse_lsv_problem(name: str, every: int = 10) -> tuple[FloatingPathProblem, np.ndarray]:
    """GLOBAL's problem on every ``every``-th sample of LSV's motion, and that motion put on it."""
    cfg = space_config(name)
    robot, lsv = cfg.robot, space_plan(name, "lsv")
    Q, x_ref = lsv.motion.q[::every], lsv.motion.x_ref[::every]
    P = FloatingPathProblem(robot, x_ref, np.full(len(Q) - 1, every * cfg.dt), "kinetic_energy", robot.b_anchor)
    return P, P.project(Q)[0]


def test_the_newton_model_is_the_energy_along_the_constraints_to_second_order():
    """At a coarse optimum of sim 3 (planar base), the energy along a tangent direction put back on the path
    by the forward pass rises by ``t^2/2 y^T W y``: W, with the path's, the base rotation's and the centre
    of mass's curvature, is the energy's curvature on the constraint set, to 0.5 % (2.3 % off with the
    centre of mass's curvature left out)."""
    from scipy import sparse
    from scipy.sparse.linalg import spsolve

    P, Q = _coarse_lsv_problem("sim3_free")
    res = P.polish(Q, 100, tol=1e-13)
    assert res.converged, res.message
    W, A, g, _ = P._kkt(res.Q)
    N, n, s = P.N, P.n, P.n + P.nb
    F0 = P.energy(res.Q) + P.penalty(res.Q)
    rng = np.random.default_rng(0)
    for _ in range(3):
        y0 = np.zeros((N, s))
        y0[:, :n] = np.sin(np.pi * np.linspace(0, 1, N))[:, None] * rng.normal(size=n)
        K = sparse.bmat([[sparse.identity(W.shape[0]), A.T], [A, None]], format="csc")
        y = spsolve(K, np.concatenate([y0.ravel(), np.zeros(A.shape[0])]))[: W.shape[0]]  # onto A y = 0
        t = 3e-3
        Q1, ok = P.project(res.Q + np.vstack([np.zeros(n), t * y.reshape(N, s)[:, :n]]))
        assert ok
        assert abs(t * (g @ y)) < 1e-3 * 0.5 * t * t * (y @ (W @ y))  # stationary
        ratio = (P.energy(Q1) + P.penalty(Q1) - F0) / (0.5 * t * t * (y @ (W @ y)))
        assert ratio == pytest.approx(1.0, abs=5e-3)


@pytest.mark.slow  # a heavy run: the slow set (python -m pytest -m slow), which CI runs too
def test_the_free_flyer_newton_steps_converge_fast():
    """The Panda on its free-flyer, from LSV's motion on a coarse grid: the polish converges in at most 20
    Newton steps (12 measured; 53 without the centre of mass's curvature, and not converged in 100 without
    any of the base rows' curvature): the centre of mass's curvature and the rotation's multipliers are
    right."""
    P, Q = _coarse_lsv_problem("panda_free")
    res = P.polish(Q, 100, tol=1e-10)
    assert res.converged and res.iterations <= 20, (res.iterations, res.message)
    assert res.energy < 0.999 * P.energy(Q)
