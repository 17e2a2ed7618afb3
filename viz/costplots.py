"""Figures of the cost the planners minimised, when it is not kinetic energy.

- ``cost_integral``: the running integral of that cost, one line per result;
- for a cost of the torques (``torque``, ``electrical``): ``torques``, the joint torques
  (N m, from Pinocchio's RNEA with the run's gravity), and ``power``, each joint's power
  (W: electrical for the electrical cost, mechanical ``tau qd`` for the torque cost), one
  column per result.

The cost is the one the results' planners were set to minimise (``planner.NAME.cost``);
LSV names none.
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

import pmke
from pmke.config.runfile import set_dynamics
from pmke.costs import COSTS, get_cost
from pmke.costs.dynamic import sample_motion
from pmke.evaluate.metrics import running_integral
from pmke_viz.runs import Run
from pmke_viz.style import joint_color, run_color, run_style


def chosen_cost(runs: list[Run]) -> str:
    """The cost the results' planners minimised: the first one named other than kinetic energy."""
    for r in runs:
        planner = (r.meta.get("config") or {}).get("planner") or {}
        name = (planner.get(r.planner) or {}).get("cost")
        if name in COSTS and name != "kinetic_energy":
            return name
    return "kinetic_energy"


def _dynamic_robot(run: Run) -> pmke.Robot:
    """The run's robot with the gravity, torque weights and motors its result.json echoes."""
    cfg = run.meta.get("config") or {}
    set_dynamics(run.robot, cfg.get("robot") or {}, cfg.get("motors"))
    return run.robot


def _running(run: Run, name: str) -> np.ndarray:
    """The running integral of cost ``name`` along the run, at every sample (0 at t_0)."""
    q = run.arrays["q"]
    terms = get_cost(name).step_terms(_dynamic_robot(run), q, np.full(len(q) - 1, run.dt))
    return running_integral(terms, 1.0)  # each sample's term already holds its step


def _torques_and_power(run: Run, name: str) -> tuple[np.ndarray, np.ndarray]:
    robot, q = _dynamic_robot(run), run.arrays["q"]
    V, A, _ = sample_motion(robot, q, np.full(len(q) - 1, run.dt))
    tau = np.array([robot.torques(*s) for s in zip(q, V, A, strict=True)])
    power = COSTS["electrical"].joint_power(robot, tau, V) if name == "electrical" else tau * V
    return tau, power


def cost_figures(runs: list[Run]) -> dict[str, Figure]:
    """The figures above for ``runs``; none when the cost minimised is kinetic energy."""
    name = chosen_cost(runs)
    if name == "kinetic_energy":
        return {}
    cost = get_cost(name)
    fig = Figure(figsize=(7.0, 4.0), layout="constrained")
    ax = fig.add_subplot()
    for i, r in enumerate(runs):
        ax.plot(r.arrays["t"], _running(r, name), run_style(i), color=run_color(i), lw=1.5, label=r.shown_label)
    ax.set(xlabel="time [s]", ylabel=f"{name.replace('_', ' ')} integral [{cost.unit}]",
           title=f"Running integral of the {name.replace('_', ' ')} cost")
    ax.grid(True, alpha=0.3)
    ax.legend()
    figs = {"cost_integral": fig}
    if cost.of_torques:
        figs["torques"], figs["power"] = _per_joint_figures(runs, name)
    return figs


def _per_joint_figures(runs: list[Run], name: str) -> tuple[Figure, Figure]:
    power_label = "electrical power [W]" if name == "electrical" else "mechanical power tau qd [W]"
    figs = []
    for which, label in ((0, "joint torque [N m]"), (1, power_label)):
        fig = Figure(figsize=(4.2 * len(runs) + 1.0, 3.6), layout="constrained")
        axes = fig.subplots(1, len(runs), sharey=True, squeeze=False)[0]
        for c, r in enumerate(runs):
            values = _torques_and_power(r, name)[which]
            for j, joint in enumerate(r.robot.joints):
                axes[c].plot(r.arrays["t"], values[:, j], color=joint_color(j), lw=1.2, label=joint.name)
            axes[c].set_title(r.shown_label, color=run_color(c))
            axes[c].set_xlabel("time [s]")
            axes[c].grid(True, alpha=0.3)
        axes[0].set_ylabel(label)
        fig.legend(handles=axes[0].get_lines(), loc="outside lower center",
                   ncols=min(len(runs[0].robot.joints), 7), fontsize="small")
        figs.append(fig)
    return figs[0], figs[1]
