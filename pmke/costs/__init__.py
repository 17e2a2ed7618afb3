"""Stage costs: what the planners minimise and what every result reports.

A cost is a *rate* ``L(q, v)`` (per second) integrated along a motion. Each cost
gives its value, its gradient and its Hessian blocks in ``q`` and ``v``;
:func:`stage` and :func:`stage_derivatives` turn it into the term of one step of
length ``h`` between consecutive samples ``q0``, ``q1``,

    S(q0, q1) = h L(p, v),   v = difference(q0, q1) / h,   p = integrate(q0, a difference(q0, q1)),

with the evaluation point ``a`` = 0 (left rule: the metrics and the whole-path
solver) or 1/2 (midpoint: PMKE's window). A cost whose rate also depends on the
acceleration couples three samples (``coupling = 3``); the two here couple two.

Costs now:

- ``kinetic_energy``: ``1/2 v^T M(q) v`` (J), integral in J s;
- ``joint_speed``: ``1/2 |v|^2`` (rad^2/s^2), integral in rad^2/s: what LSV
  minimises at each instant.

Adding a cost: write one class here (subclass :class:`Cost`, or
:class:`VelocityMetricCost` when the rate is ``1/2 v^T W(q) v``), decorate it
with ``@register``, and test its derivatives against finite differences
(``tests/test_costs.py`` runs that check on every registered cost). It is then
accepted as ``cost:`` by the optimising planners and reported in every
``result.json`` under ``costs``.
"""

from .base import COSTS, Cost, RateDerivatives, UnknownCost, VelocityMetricCost, get_cost, register
from .dynamic import Electrical, Torque, TorqueCost, sample_integral, sample_rates, sample_terms
from .stages import StageDerivatives, integral, rates, stage, stage_derivatives, stage_derivatives_rows
from .velocity import JointSpeed, KineticEnergy

__all__ = ["COSTS", "Cost", "Electrical", "JointSpeed", "KineticEnergy", "RateDerivatives", "StageDerivatives",
           "Torque", "TorqueCost", "UnknownCost", "VelocityMetricCost", "get_cost", "integral", "rates", "register",
           "sample_integral", "sample_rates", "sample_terms", "stage", "stage_derivatives", "stage_derivatives_rows"]
