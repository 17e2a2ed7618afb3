"""GLOBAL, the optimum over the whole path: the planner (``planner``: its starts and their polishing), the
whole-path problem and its banded Newton solver (``trajopt``; ``floatpath`` on a free base) and the
dynamic-programming sweep over the self-motion manifold (``selfmotion``)."""
