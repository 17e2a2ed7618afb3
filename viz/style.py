"""Colours and defaults shared by the plots and the replay, so a planner looks the same in both."""

from __future__ import annotations

DEFAULT_GHOSTS = 8  # see-through copies of each arm in the replay
DEFAULT_STROBES = 12  # arm poses in the planar stroboscopic figure

# One colour per result, in command-line order (matplotlib's default cycle, "tab10").
RUN_COLORS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f")
# Line styles per result too, so the figures stay readable in black and white.
RUN_STYLES = ("-", "--", ":", "-.")
# Joint colours of the paper's Figures 4-7 (blue, red, yellow, ...: MATLAB's "lines" order).
JOINT_COLORS = ("#0072bd", "#d95319", "#edb120", "#7e2f8e", "#77ac30", "#4dbeee", "#a2142f")


def run_color(i: int) -> str:
    """Hex colour of the ``i``-th result."""
    return RUN_COLORS[i % len(RUN_COLORS)]


def run_style(i: int) -> str:
    """Matplotlib line style of the ``i``-th result."""
    return RUN_STYLES[i % len(RUN_STYLES)]


def joint_color(j: int) -> str:
    """Hex colour of joint ``j`` (0-based)."""
    return JOINT_COLORS[j % len(JOINT_COLORS)]


def rgb(hex_color: str) -> tuple[float, float, float]:
    """``#rrggbb`` as three floats in [0, 1]."""
    h = hex_color.lstrip("#")
    return tuple(int(h[i : i + 2], 16) / 255.0 for i in (0, 2, 4))  # type: ignore[return-value]
