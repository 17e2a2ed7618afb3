"""The paper's figures for one or more results (matplotlib's object API, rendered by Agg).

- ``energy_integral``: running kinetic-energy integral over time (Fig. 3);
- ``joints``: joint positions (top) and speeds (bottom), one column per result (Figs. 4-7);
- ``spectral_radius``: spectral radius of the inertia matrix M over time (Fig. 8);
- ``sigma_min``: smallest singular value of the task Jacobian over time;
- ``strobe``: for planar (``xy``) results, the arm's link polyline at evenly spaced
  times, one panel per result (the stroboscopic views of Figs. 4-7), over the footprints
  of the scene's obstacles seen from above;
- ``clearance``: the smallest signed distance between checked bodies over time, mm, with
  the collision margin and contact (0), for results that have it;
- ``cost_integral``, ``torques``, ``power``: the cost the planners minimised, when it is
  not kinetic energy (:mod:`pmke_viz.costplots`).

Each result has its own colour and line style (:mod:`pmke_viz.style`); joints have the
paper's colours (blue, red, yellow, ...). Singular times are marked by a thin band.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Polygon

from pmke.model.base_pose import angular_rate
from pmke_viz.basepose import base_attitude, base_outline, world_ee, world_skeleton
from pmke_viz.costplots import cost_figures
from pmke_viz.files import staged
from pmke_viz.obstacles import footprint, hit_bodies, margin_of, scene_of
from pmke_viz.runs import Run, evenly_spaced
from pmke_viz.scene import reference_points
from pmke_viz.style import DEFAULT_STROBES, joint_color, run_color, run_style

FORMATS = ("png", "svg")
SINGULAR_WINDOW = 0.25  # s either side of a singular time left out of the speed axis limits


def _series_figure(runs: list[Run], key: str, ylabel: str, title: str) -> tuple[Figure, Axes]:
    fig = Figure(figsize=(7.0, 4.0), layout="constrained")
    ax = fig.add_subplot()
    for i, r in enumerate(runs):
        ax.plot(r.arrays["t"], r.arrays[key], run_style(i), color=run_color(i), lw=1.5, label=r.shown_label)
    _mark_singular(ax, list(enumerate(runs)))
    ax.set(xlabel="time [s]", ylabel=ylabel, title=title)
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.suptitle(_context(runs), fontsize="small")
    return fig, ax


def _mark_singular(ax: Axes, indexed: list[tuple[int, Run]]) -> None:
    """A thin band (a patch, so that the axes' lines stay one per result) at each singular time.

    ``indexed`` pairs each run with its index in the figure's runs (which fixes its colour).
    """
    for i, r in indexed:
        ts = r.singular_time
        if ts is not None:
            half = 0.004 * (r.arrays["t"][-1] - r.arrays["t"][0])
            ax.axvspan(ts - half, ts + half, color=run_color(i), alpha=0.35, lw=0,
                       label=f"{r.label}: singular at {ts:.2f} s")


def _context(runs: list[Run]) -> str:
    """Robot and path of the results, e.g. ``space3dof, line path, T = 10 s``."""
    parts = []
    for r in runs:
        path = (r.meta.get("config") or {}).get("path") or {}
        text = f"{r.robot.name}, {path.get('type', '?')} path, T = {path.get('duration', '?'):g} s" \
            if isinstance(path.get("duration"), (int, float)) else r.robot.name
        if text not in parts:
            parts.append(text)
    return "; ".join(parts)


def energy_figure(runs: list[Run]) -> Figure:
    """Running kinetic-energy integral, one line per result (paper Fig. 3)."""
    return _series_figure(runs, "energy_integral", "kinetic-energy integral [J s]",
                          "Kinetic-energy integral")[0]


def spectral_figure(runs: list[Run]) -> Figure:
    """Spectral radius of the joint-space inertia matrix M(q) (paper Fig. 8)."""
    return _series_figure(runs, "spectral_radius", "spectral radius of M [kg m²]",
                          "Largest eigenvalue of the inertia matrix")[0]


def sigma_figure(runs: list[Run]) -> Figure:
    """Smallest singular value of the task Jacobian, with the planners' singular threshold."""
    units = {"xy": "m", "xyz": "m", "pose": "m or 1"}
    unit = " or ".join(sorted({units[r.task] for r in runs}))
    fig, ax = _series_figure(runs, "sigma_min", f"smallest singular value of J [{unit}]",
                             "Distance to singularity")
    for thr in sorted({_planner_settings(r).get("singular_threshold") for r in runs} - {None}):
        ax.axhspan(0, thr, color="0.5", alpha=0.15, lw=0, label=f"below {thr:g}: singular")
    ax.set_ylim(bottom=0)
    ax.legend()
    return fig


def _planner_settings(run: Run) -> dict:
    """The run's own planner settings from its resolved config (``config.planner.NAME``)."""
    sec = (run.meta.get("config") or {}).get("planner") or {}
    own = sec.get(sec.get("name", run.planner))
    return own if isinstance(own, dict) else {}


def _joint_units(run: Run) -> tuple[str, str]:
    """Position and speed units of the joints: rad, m (prismatic joints) or both."""
    kinds = sorted({"m" if j.kind.startswith("P") else "rad" for j in run.robot.joints})
    return " or ".join(kinds), " or ".join(f"{k}/s" for k in kinds)


def joints_figure(runs: list[Run]) -> Figure:
    """Joint positions and speeds, one column per result, one line per joint (Figs. 4-7)."""
    fig = Figure(figsize=(4.2 * len(runs) + 1.0, 6.4), layout="constrained")
    axes = fig.subplots(2, len(runs), sharex=True, sharey="row", squeeze=False)
    for c, r in enumerate(runs):
        t = r.arrays["t"]
        for j, joint in enumerate(r.robot.joints):
            axes[0, c].plot(t, r.arrays["q"][:, j], color=joint_color(j), lw=1.3, label=joint.name)
            axes[1, c].plot(t, r.arrays["qd"][:, j], color=joint_color(j), lw=1.3, label=joint.name)
        axes[0, c].set_title(r.shown_label, color=run_color(c))
        axes[1, c].set_xlabel("time [s]")
        for ax in axes[:, c]:
            ax.grid(True, alpha=0.3)
            _mark_singular(ax, [(c, r)])
    pos_unit, speed_unit = _joint_units(runs[0])
    axes[0, 0].set_ylabel(f"joint position [{pos_unit}]")
    axes[1, 0].set_ylabel(f"joint speed [{speed_unit}]")
    # Joints have the same colours in every column: one legend below, outside the data.
    fig.legend(handles=axes[0, 0].get_lines(), loc="outside lower center", ncols=min(len(runs[0].robot.joints), 7),
               fontsize="small")
    for ax in axes[0]:
        bands = [p for p in ax.patches if not p.get_label().startswith("_")]
        if bands:
            ax.legend(handles=bands, fontsize="small")
    _clip_speeds(axes[1, 0], runs)
    fig.suptitle(_context(runs), fontsize="small")
    return fig


def _clip_speeds(ax: Axes, runs: list[Run]) -> None:
    """Like the paper, leave the speed spike at a singularity out of the (shared) speed axis."""
    if all(r.singular_time is None for r in runs):
        return
    kept = []
    for r in runs:
        near = np.abs(r.arrays["t"] - r.singular_time) <= SINGULAR_WINDOW if r.singular_time is not None else False
        kept.append(r.arrays["qd"][~near] if np.any(near) else r.arrays["qd"])
    lo, hi = min(k.min() for k in kept), max(k.max() for k in kept)
    pad = 0.08 * (hi - lo or 1.0)
    ax.set_ylim(lo - pad, hi + pad)
    ax.annotate(f"speeds within {SINGULAR_WINDOW:g} s of a singularity are off scale", (0.01, 0.02),
                xycoords="axes fraction", fontsize="x-small", color="0.3")


def strobe_figure(runs: list[Run], strobes: int = DEFAULT_STROBES) -> Figure | None:
    """The arm's link polyline at ``strobes`` evenly spaced times, one panel per planar result."""
    planar = [(i, r) for i, r in enumerate(runs) if r.task == "xy"]
    if not planar:
        return None
    drawn = []
    for _, r in planar:
        q = r.arrays["q"]
        picks = evenly_spaced(len(q), strobes)
        arms = [world_skeleton(r, k) for k in picks]
        drawn.append((arms, world_ee(r), reference_points(r.robot, r.arrays["x_ref"], q[0]),
                      [b for b in (base_outline(r, k) for k in picks) if b is not None]))
    feet = [_footprints(r) for _, r in planar]
    span = np.ptp(np.vstack([np.vstack(a + b + [np.column_stack([p, np.zeros(len(p))]) for _, _, p, _ in f])
                             for (a, _, _, b), f in zip(drawn, feet, strict=True)])[:, :2], axis=0) + 1e-6
    # Size the figure to the drawing's aspect (equal axes) so that it is not mostly margin.
    fig = Figure(figsize=(4.2 * len(planar) + 0.8, float(np.clip(4.2 * span[1] / span[0], 2.0, 8.0)) + 1.6),
                 layout="constrained")
    axes = fig.subplots(1, len(planar), sharex=True, sharey=True, squeeze=False)[0]
    for ax, (i, r), (arms, ee, ref, bases), f in zip(axes, planar, drawn, feet, strict=True):
        _draw_footprints(ax, f)
        for k, b in enumerate(bases):  # a free base, where it was at each of those times
            ax.plot(b[:, 0], b[:, 1], color="0.45", lw=1.0, alpha=0.3 + 0.7 * k / max(len(bases) - 1, 1),
                    label="free base at those times" if k == 0 else None)
        for k, p in enumerate(arms):
            ax.plot(p[:, 0], p[:, 1], "-o", color=run_color(i), ms=2.5, lw=1.2,
                    alpha=0.3 + 0.7 * k / max(len(arms) - 1, 1),  # later is darker
                    label=f"arm at {len(arms)} evenly spaced times" if k == 0 else None)
        ax.plot(ee[:, 0], ee[:, 1], color=run_color(i), lw=2.5, label="end-effector trace")
        ax.plot(ref[:, 0], ref[:, 1], "--", color="black", lw=1.0, label="reference path")
        ax.set_aspect("equal", adjustable="box")
        ax.set(title=r.shown_label, xlabel="x [m]")
        ax.title.set_color(run_color(i))
        ax.grid(True, alpha=0.3)
    axes[0].set_ylabel("y [m]")
    fig.legend(*axes[0].get_legend_handles_labels(), loc="outside lower center", ncols=3, fontsize="small")
    fig.suptitle(_context([r for _, r in planar]) + " (earlier times lighter)", fontsize="small")
    return fig


def _footprints(run: Run) -> list[tuple[str, bool, np.ndarray, float | None]]:
    """The run's obstacles seen from above (:func:`pmke_viz.obstacles.footprint`): (name, in the collision pair,
    corners k x 2 or a circle's bounding square, radius or None for a polygon) each, m."""
    out, hit = [], hit_bodies(run)
    for ob in scene_of(run):
        shape = footprint(ob)
        if shape is None:
            continue
        kind, pts, radius = shape
        if kind == "circle":
            pts = pts + radius * np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
        name = str(ob.get("name"))
        out.append((name, name in hit, pts, radius if kind == "circle" else None))
    return out


def _draw_footprints(ax: Axes, feet: list[tuple[str, bool, np.ndarray, float | None]]) -> None:
    """Filled outlines under the arms: grey, red for an obstacle of the first contact; one legend entry."""
    for k, (name, hit, pts, radius) in enumerate(feet):
        style = {"facecolor": "#e0403c" if hit else "0.75", "edgecolor": "0.3", "alpha": 0.6, "lw": 0.8,
                 "zorder": 0.5, "label": "obstacle (from above)" if k == 0 else None}
        patch = Circle(pts.mean(axis=0), radius, **style) if radius is not None else Polygon(pts, closed=True, **style)
        patch.set_gid(name)
        ax.add_patch(patch)


def clearance_figure(runs: list[Run]) -> Figure | None:
    """The smallest signed distance over the checked pairs at each sample (mm), one line per result that has
    it, with the margin (dashed) and contact (0, solid); the first contact marked. None when no result has it."""
    checked = [(i, r) for i, r in enumerate(runs) if "clearance" in r.arrays]
    if not checked:
        return None
    fig = Figure(figsize=(7.0, 4.0), layout="constrained")
    ax = fig.add_subplot()
    for i, r in checked:
        ax.plot(r.arrays["t"], 1e3 * np.asarray(r.arrays["clearance"]), run_style(i), color=run_color(i), lw=1.5,
                label=r.shown_label)
    for m in sorted({margin_of(r) for _, r in checked} - {None}):
        ax.axhline(1e3 * m, ls="--", color="0.35", lw=1.0, label=f"margin {1e3 * m:g} mm")
    ax.axhline(0.0, ls="-", color="black", lw=1.0, label="contact")
    for i, r in checked:
        hit = r.meta.get("collision") or {}
        if isinstance(hit.get("time"), (int, float)):  # a marker, not a line: the axes keep one line per result
            ax.scatter([hit["time"]], [0.0], marker="X", s=60, color=run_color(i), edgecolor="black", zorder=3,
                       label=f"{r.label}: first contact at {hit['time']:.2f} s")
    ax.set(xlabel="time [s]", ylabel="smallest signed distance [mm]", title="Clearance of the closest pair")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small")
    fig.suptitle(_context(runs), fontsize="small")
    return fig


def make_figures(runs: list[Run], strobes: int = DEFAULT_STROBES) -> dict[str, Figure]:
    """All figures for ``runs``, by file stem."""
    figs = {"energy_integral": energy_figure(runs)}  # the paper's order: Fig. 3, Figs. 4-7, Fig. 8
    strobe = strobe_figure(runs, strobes)
    if strobe is not None:
        figs["strobe"] = strobe
    figs["joints"] = joints_figure(runs)
    figs["spectral_radius"] = spectral_figure(runs)
    figs["sigma_min"] = sigma_figure(runs)
    clearance = clearance_figure(runs)
    if clearance is not None:
        figs["clearance"] = clearance
    figs.update(cost_figures(runs))  # the cost minimised, torques and power, when it is not kinetic energy
    base = base_figure(runs)
    if base is not None:
        figs["base_attitude"] = base
    return figs


def base_figure(runs: list[Run]) -> Figure | None:
    """A free base's attitude change and angular rate over time, one line per result; None on fixed bases."""
    floating = [(i, r, base_attitude(r)) for i, r in enumerate(runs) if "base" in r.arrays]
    if not floating:
        return None
    fig = Figure(figsize=(7.0, 5.5), layout="constrained")
    top, bottom = fig.subplots(2, 1, sharex=True)
    for i, r, att in floating:
        rate = angular_rate(r.arrays["base_velocity"])
        top.plot(r.arrays["t"], att, run_style(i), color=run_color(i), lw=1.5, label=r.shown_label)
        bottom.plot(r.arrays["t"][:-1], rate[:-1], run_style(i), color=run_color(i), lw=1.5)
    planar = all(r.arrays["base"].shape[1] == 4 for _, r, _ in floating)
    top.set(ylabel="base yaw from start [rad]" if planar else "base rotation from start [rad]",
            title="The free base's attitude")
    bottom.set(xlabel="time [s]", ylabel="base angular rate [rad/s]")
    for ax in (top, bottom):
        ax.grid(True, alpha=0.3)
    top.legend()
    fig.suptitle(_context(runs), fontsize="small")
    return fig


def save_figures(figs: dict[str, Figure], folder: Path, formats: tuple[str, ...] = FORMATS) -> list[Path]:
    """Write every figure in every format into ``folder`` (which must exist)."""
    written = []
    for name, fig in figs.items():
        for fmt in formats:
            path = Path(folder) / f"{name}.{fmt}"
            # No date in the SVG, so that unchanged results give unchanged files.
            fig.savefig(path, dpi=150, metadata={"Date": None} if fmt == "svg" else None)
            written.append(path)
    return written


def write_plots(runs: list[Run], out: Path, strobes: int = DEFAULT_STROBES) -> list[Path]:
    """Make and write all figures into ``out``, whole or not at all; return the final paths."""
    figs = make_figures(runs, strobes)
    with staged(Path(out)) as tmp:
        names = [p.name for p in save_figures(figs, tmp)]
    return [Path(out) / n for n in names]
