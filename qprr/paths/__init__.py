"""Continuous reference motions: task-space paths g(t) ∈ SE(3) and joint-space motions θ(t).

Every task-space :class:`Path` gives, for t ∈ [0, duration],

* ``pose(t)``: g(t) = [[R, p], [0, 1]], a 4×4 float64 rigid transform;
* ``body_twist(t)``: ξ^b = (v_b, ω_b) with [ξ^b] = g⁻¹ġ (Lynch & Park §3.3.2), exact;
* ``spatial_twist(t)``: ξ^s = (v_s, ω_s) with [ξ^s] = ġg⁻¹ = Ad_g ξ^b;
* ``sample(dt)``: the :class:`qprr.waypoints.Waypoints` at t = 0, dt, 2dt, …, duration.

Times outside [0, duration] are clamped (the pose holds its end value).

Paths: :class:`StraightLine` (screw or decoupled), :class:`Circle`, :class:`FunctionPath`
(any callable, twist by differentiation through the SE(3) log) and :class:`PiecewisePath`
(concatenation). Joint-space motions :class:`JointLine` and :class:`JointSplineMotion` satisfy
:class:`qprr.trajectory.JointReference` and sample to a :class:`qprr.trajectory.JointTrajectory`.
"""

from qprr.paths.base import JOIN_TOL, LINE_PI_TOL, Path
from qprr.paths.composite import FunctionPath, PiecewisePath
from qprr.paths.joint import JointLine, JointSplineMotion
from qprr.paths.task import Circle, StraightLine

__all__ = [
    "JOIN_TOL",
    "LINE_PI_TOL",
    "Circle",
    "FunctionPath",
    "JointLine",
    "JointSplineMotion",
    "Path",
    "PiecewisePath",
    "StraightLine",
]
