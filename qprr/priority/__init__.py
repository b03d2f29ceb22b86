"""Strict task priority: a hierarchy of resolved-rate QPs, each through the step kernel.

* :func:`solve_priority` — one hierarchy of (J_k, ξ_k), checked level by level and against
  the recursive closed form (:func:`recursive_closed_form`);
* :func:`resolved_rate_priority` — a joint trajectory whose every rate solves the hierarchy of
  its tasks (:class:`PositionTask`, :class:`OrientationTask`, :class:`PostureTask`, or a
  :class:`Task` of your own); :func:`task_residuals` gives each level's residual along it.
"""

from qprr.priority.level import PRIORITY_RCOND, Level, recursive_closed_form
from qprr.priority.plan import PriorityField, resolved_rate_priority, task_residuals
from qprr.priority.solve import Hierarchy, PrioritySolution, solve_priority
from qprr.priority.tasks import OrientationTask, PositionTask, PostureTask, Task

__all__ = ["PRIORITY_RCOND", "Hierarchy", "Level", "OrientationTask", "PositionTask",
           "PostureTask", "PriorityField", "PrioritySolution", "Task", "recursive_closed_form",
           "resolved_rate_priority", "solve_priority", "task_residuals"]
