"""Weighted sums of costs of the velocities.

A cost name may be a weighted sum, ``"kinetic_energy + 10 * base_rate"``: each term
``[w *] name`` with ``w >= 0``, every term a cost of the velocities; its metric is the
weighted sum of theirs, its unit the first term's (the weights carry the rest).
"""

from __future__ import annotations

import re

import numpy as np

from ..model import ArmModel
from .base import COSTS, UnknownCost, VelocityMetricCost

_TERM = re.compile(r"^\s*(?:([0-9.eE+-]+)\s*\*\s*)?([a-z_]+)\s*$")


class WeightedSum(VelocityMetricCost):
    """``sum_k w_k L_k`` of costs of the velocities (see the module docstring)."""

    def __init__(self, terms: list[tuple[float, VelocityMetricCost]], name: str) -> None:
        self.terms, self.name = terms, name
        self.unit, self.rate_unit = terms[0][1].unit, terms[0][1].rate_unit

    def available(self, model: ArmModel) -> bool:
        return all(c.available(model) for _, c in self.terms)

    def metric(self, model: ArmModel, q: np.ndarray) -> np.ndarray:
        return sum(w * c.metric(model, q) for w, c in self.terms)

    def metric_derivative(self, model: ArmModel, q: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        parts = [(w, c.metric_derivative(model, q, a)) for w, c in self.terms]
        return sum(w * p[0] for w, p in parts), sum(w * p[1] for w, p in parts)


def weighted_sum(text: str) -> WeightedSum:
    """The cost a ``"w1 * name1 + w2 * name2"`` string names; UnknownCost with the term at fault."""
    terms = []
    for part in text.split("+"):
        m = _TERM.match(part)
        if not m:
            raise UnknownCost(f"cost '{text}': cannot read the term '{part.strip()}' (write [weight *] name)")
        try:
            w = float(m.group(1)) if m.group(1) else 1.0
        except ValueError:
            raise UnknownCost(f"cost '{text}': '{m.group(1)}' is not a number") from None
        name = m.group(2)
        if name not in COSTS:
            raise UnknownCost(f"cost '{text}': unknown cost '{name}'; known: {', '.join(COSTS)}")
        if not isinstance(COSTS[name], VelocityMetricCost):
            raise UnknownCost(f"cost '{text}': {name} is a cost of the torques; only costs of the velocities sum")
        if not np.isfinite(w) or w < 0:
            raise UnknownCost(f"cost '{text}': the weight of {name} must be >= 0 (got {w})")
        terms.append((w, COSTS[name]))
    return WeightedSum(terms, " + ".join(f"{w:g} * {c.name}" for w, c in terms))
