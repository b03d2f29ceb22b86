"""Strict task priority: a hierarchy of resolved-rate QPs, each through the step kernel.

* :func:`solve_priority` — one hierarchy (J_k, ξ_k), checked against the recursive closed form;
* :func:`resolved_rate_priority` — a joint trajectory whose every step is a hierarchy of
  tasks (:class:`PositionTask`, :class:`OrientationTask`, :class:`PostureTask`, or a
  :class:`Task` of your own).
"""

from qprr.priority.level import PRIORITY_RCOND, Level, recursive_closed_form
from qprr.priority.solve import Hierarchy, PrioritySolution, solve_priority

__all__ = ["PRIORITY_RCOND", "Hierarchy", "Level", "PrioritySolution", "recursive_closed_form",
           "solve_priority"]
