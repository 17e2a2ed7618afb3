"""Costs: what the planners minimise and what every result reports.

Two kinds, one module each:

- costs of the velocities (:mod:`.velocity`): a *rate* ``L(q, v)`` (per second)
  with its gradient and Hessian blocks; :func:`stage` and :func:`stage_derivatives`
  (:mod:`.stages`) turn it into the term of one step of length ``h`` between
  consecutive samples, ``S(q0, q1) = h L(p, v)``, ``v = difference(q0, q1) / h``,
  ``p`` at ``a`` = 0 along the step (left rule: the metrics and the whole-path
  solver) or 1/2 (midpoint: PMKE's window). Two samples per term (``coupling = 2``):
  ``kinetic_energy`` (``1/2 v^T M(q) v``, J; integral J s) and ``joint_speed``
  (``1/2 |v|^2``, rad^2/s^2; integral rad^2/s, what LSV minimises at each instant);
- costs of the torques (:mod:`.dynamic`): a rate ``l(tau, v)`` of the inverse-dynamics
  torques, summed over the samples of a motion with its own accelerations (three
  samples per term, ``coupling = 3``): ``torque`` (``tau^T W tau``) and
  ``electrical`` (the motors' power, :mod:`pmke.model.motors`, J).

:func:`integral` gives either kind's integral along samples. Adding a cost: one class
in the module of its kind (subclass :class:`VelocityMetricCost` when the rate is
``1/2 v^T W(q) v``, :class:`TorqueCost` for a rate of the torques), decorated with
``@register``. A cost brings its own terms over a motion (:meth:`Cost.path_integral`,
:meth:`Cost.path_terms`, :meth:`Cost.step_terms`) and says whether it is a metric
(:meth:`Cost.as_metric`), so no planner asks which class it is. ``tests/test_costs.py`` and
``tests/test_torque.py`` check the derivatives of every registered cost of each kind against finite differences. It is
then accepted as ``cost:`` by the optimising planners and reported in every
``result.json`` under ``costs``.
"""

from pmke.costs.base import (
    COSTS,
    Cost,
    PathTerms,
    RateDerivatives,
    UnknownCost,
    VelocityMetricCost,
    WeightedSum,
    get_cost,
    register,
)
from pmke.costs.dynamic import Electrical, Torque, TorqueCost, sample_integral, sample_rates, sample_terms
from pmke.costs.stages import StageDerivatives, integral, rates, stage, stage_derivatives, stage_derivatives_rows
from pmke.costs.velocity import BaseRate, JointSpeed, KineticEnergy

__all__ = ["BaseRate", "COSTS", "Cost", "Electrical", "JointSpeed", "KineticEnergy", "PathTerms", "RateDerivatives",
           "StageDerivatives", "Torque", "TorqueCost", "UnknownCost", "VelocityMetricCost", "WeightedSum", "get_cost",
           "integral", "rates", "register", "sample_integral", "sample_rates", "sample_terms", "stage",
           "stage_derivatives", "stage_derivatives_rows"]
