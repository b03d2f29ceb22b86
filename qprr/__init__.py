"""qprr: resolved-rate trajectory generation with every pseudo-inverse solved as a QP.

Data flows one way: model → Jacobian → QP (variant + limits) → solver → checked solution →
integrator → joint trajectory → spline → MuJoCo tracking → logs and plots.
"""

from typing import Any

from qprr import lie
from qprr.backends import (
    FAST_BACKENDS,
    Backend,
    FastBackend,
    backend,
    default_backend,
    fast_backend,
    get_backend,
    installed_backends,
)
from qprr.errors import (
    CrossCheckError,
    CrossCheckWarning,
    IKError,
    InfeasibleError,
    InputError,
    MissingDependencyError,
    ModelError,
    NotRigidTransformError,
    QprrError,
    QprrWarning,
    SingularJacobianError,
    SolverError,
)
from qprr.ik import ik, waypoint_ik
from qprr.initial import initial_configuration
from qprr.limits import JointLimits
from qprr.paths import (
    Circle,
    FunctionPath,
    JointLine,
    JointSplineMotion,
    Path,
    PiecewisePath,
    StraightLine,
)
from qprr.poses import as_pose, pose
from qprr.priority import (
    OrientationTask,
    PositionTask,
    PostureTask,
    PrioritySolution,
    resolved_rate_priority,
    solve_priority,
)
from qprr.resolved_rate import resolved_rate
from qprr.robot import Robot, available_models
from qprr.secondary import Posture
from qprr.solve import Solution, solve
from qprr.stepper import Solutions, Stepper
from qprr.timing import time_scaling
from qprr.track import SaturationError, SaturationWarning, SimulationError, TrackingLog, track
from qprr.trajectory import JointReference, JointSpline, JointTrajectory
from qprr.variants import (
    QP,
    AdaptiveDamped,
    Damped,
    DampedWeighted,
    MoorePenrose,
    Variant,
    Weighted,
)
from qprr.waypoints import Waypoints

__version__ = "0.1.0"


def view(*args: Any, **kwargs: Any) -> None:
    """Open MuJoCo's interactive passive viewer on a log or trajectory (see qprr.render.view)."""
    from qprr.render import view as _view

    return _view(*args, **kwargs)


def __getattr__(name: str) -> Any:
    """Load the plotting and rendering modules on first use (``qprr.plot``, ``qprr.render``)."""
    if name in ("plot", "render", "compare", "demo"):
        import importlib

        return importlib.import_module(f"qprr.{name}")
    raise AttributeError(f"module 'qprr' has no attribute {name!r}")


__all__ = [
    "FAST_BACKENDS",
    "QP",
    "AdaptiveDamped",
    "Backend",
    "Circle",
    "CrossCheckError",
    "CrossCheckWarning",
    "Damped",
    "DampedWeighted",
    "FastBackend",
    "FunctionPath",
    "IKError",
    "InfeasibleError",
    "InputError",
    "JointLimits",
    "JointLine",
    "JointReference",
    "JointSpline",
    "JointSplineMotion",
    "JointTrajectory",
    "MissingDependencyError",
    "ModelError",
    "MoorePenrose",
    "NotRigidTransformError",
    "OrientationTask",
    "Path",
    "PiecewisePath",
    "PositionTask",
    "Posture",
    "PostureTask",
    "PrioritySolution",
    "QprrError",
    "QprrWarning",
    "Robot",
    "SaturationError",
    "SaturationWarning",
    "SimulationError",
    "SingularJacobianError",
    "Solution",
    "Solutions",
    "SolverError",
    "Stepper",
    "StraightLine",
    "TrackingLog",
    "Variant",
    "Waypoints",
    "Weighted",
    "__version__",
    "as_pose",
    "available_models",
    "backend",
    "default_backend",
    "fast_backend",
    "get_backend",
    "ik",
    "initial_configuration",
    "installed_backends",
    "lie",
    "pose",
    "resolved_rate",
    "resolved_rate_priority",
    "solve",
    "solve_priority",
    "time_scaling",
    "track",
    "view",
    "waypoint_ik",
]
