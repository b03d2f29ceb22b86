"""What a sweep runs: tolerance levels, solver settings per level, and :class:`CompareConfig`."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from qprr import available_models, installed_backends
from qprr.backends import ACCURATE_SETTINGS
from qprr.errors import InputError
from qprr.variants import VARIANTS as variant_registry

#: Tolerance levels: qpbenchmark's four, then qprr's own accurate settings.
LEVELS: tuple[str, ...] = ("default", "low_accuracy", "mid_accuracy", "high_accuracy",
                           "accurate")

#: Absolute solver tolerance of each qpbenchmark level (None: solver defaults).
LEVEL_EPS: dict[str, float | None] = {"default": None, "low_accuracy": 1e-3,
                                      "mid_accuracy": 1e-6, "high_accuracy": 1e-9}

#: qpbenchmark's validation tolerance (primal, dual and gap) per level, as in its dense test
#: sets; ``accurate`` is judged like ``high_accuracy``.
LEVEL_TOLERANCE: dict[str, float] = {"default": 1.0, "low_accuracy": 1e-3, "mid_accuracy": 1e-6,
                                     "high_accuracy": 1e-9, "accurate": 1e-9}

#: Time limit (s) at which a failure is counted in the shifted geometric mean (qpbenchmark's
#: value for its robotics test sets, inverse kinematics and MPC).
TIME_LIMIT = 1.0

#: Shift (s) of the shifted geometric mean of runtimes (qpbenchmark's ``sh = 10``).
SGM_SHIFT = 10.0

#: Backends without a tolerance setting: the same settings at every level.
TOLERANCE_FREE = frozenset({"daqp", "quadprog", "qpoases"})

VARIANTS: tuple[str, ...] = ("moore_penrose", "damped", "weighted", "damped_weighted",
                             "adaptive_damped")
LIMIT_MODES: tuple[str, ...] = ("none", "robot", "tight_velocity", "near_position")

#: Limit modes added with :func:`register_limits`: name → ``factory(case, config)`` returning
#: the constraints of a case (a :class:`qprr.JointLimits`, a Constraint or a list of them).
LIMIT_FACTORIES: dict[str, Callable[..., Any]] = {}


def register_limits(name: str, factory: Callable[..., Any]) -> Callable[..., Any]:
    """Make a limit mode known to the sweep by ``name`` (``--limits name``, ``limits=``)."""
    if not isinstance(name, str) or not name or name in LIMIT_MODES:
        raise InputError("name", f"a new limit mode needs a new name, got {name!r}.")
    LIMIT_FACTORIES[name] = factory
    return factory
KINDS: tuple[str, ...] = ("trajectory", "random", "singular", "preference", "acceleration")

#: Condition bound below which a problem is well posed: a backend that refuses one (a
#: SolverError, or a failed cross-check) counts as a refusal in the report.
WELL_POSED_CONDITION = 1e6

#: Columns that differ between two runs of the same sweep (timings).
RUNTIME_KEYS = frozenset({"runtime", "median_solve_time"})


@dataclass(frozen=True)
class CompareConfig:
    """What :func:`~qprr.compare.run_comparison` sweeps.

    Attributes:
        solvers: Backend names; None for every installed one (``qprr.installed_backends()``).
            :meth:`validate` refuses names that are not installed here (a Dask worker that
            lacks one records its calls with status ``missing``).
        variants: Variant names from :data:`VARIANTS`.
        limits: Limit modes from :data:`LIMIT_MODES`: ``none``; ``robot`` (the robot's position
            and velocity limits, mostly inactive); ``tight_velocity`` (velocity limits at
            ``tight_fraction`` of the damped rates on the ``n_tight`` fastest joints);
            ``near_position`` (the position limits of the ``n_near`` fastest joints moved just
            ahead of q, so that one step may cover only ``near_fraction`` of their damped
            rates; J stays that of the case).
        levels: Tolerance levels from :data:`LEVELS`.
        robots: Shipped robot names.
        n_trajectory: Cases sampled along a resolved-rate trajectory per robot.
        n_random: Random configurations per robot.
        n_preference: Random configurations per robot solved with a preferred rate
            (``qdot_pref`` = q_home − q, kind "preference").
        n_acceleration: Random configurations per robot started from rest (``qdot_prev`` = 0)
            under acceleration limits that bind (``qddot_max``·dt half the largest damped rate,
            in every limit mode but "none"; kind "acceleration").
        singular: Include :data:`~qprr.compare.SINGULAR_CONFIGURATIONS`.
        rho: Damping ρ of the damped variants (ρ_max of ``adaptive_damped``, whose threshold
            is 2ρ).
        preserve_direction: Also solve the equality-constrained variants (moore_penrose,
            weighted) with ``preserve_direction=True`` in every limit mode with a box (on
            m ≤ n): rows whose problem name ends in ``/preserve_direction``. Not on the
            near-singular cases: there the second stage's equality rows are nearly dependent
            (σ_min/σ_max ≈ 1e-6 on the Panda's wrist case) and daqp reports the sliver of a
            feasible set left at α* infeasible, while quadprog solves it (qprr's default
            failure policy answers it there).
        dt: Step (s) that turns position limits into rate bounds.
        seed: Seed of the random cases.
        path_scale: Duration scale of :func:`qprr.demo.demo_path` for the sampled trajectory.
        trajectory: Plan a whole trajectory per solver × variant × level.
        trajectory_robot: Robot of those trajectories.
        trajectory_scale: Duration scale of their path (``demo_path``).
        trajectory_dt: Their step (s).
        trajectory_integrator: Their integrator (``"rk4"``: the discretization drift is small
            next to solver errors; ``"euler"``).
        trajectory_gain: Their closed-loop gain K (0: open loop, solver errors accumulate).
        trajectory_velocity_scale: Their velocity limits as a fraction of the robot's (0.8
            makes them active in a few steps of the demo path at ``trajectory_scale`` 0.25,
            where every variant stays feasible).
        trajectory_levels: Levels of those trajectories (None: ``levels``).
        priority: Include the strict task priority rows (:mod:`qprr.compare.priority`, record
            ``"priority"``; cases ``panda/priority/...`` for the ``only`` filter).
        only: Keep only the cases whose name (``robot/kind/label``) starts with one of these.
        overrides: Extra settings per solver, merged over every level's (e.g.
            ``{"osqp": {"max_iter": 1}}``).
        jobs: Parallel processes (joblib); 1 runs in this process.
        scheduler: Address of a Dask scheduler; when set, cases run on that cluster through
            joblib's dask backend.
        progress: Show a progress bar (tqdm).
    """

    solvers: tuple[str, ...] | None = None
    variants: tuple[str, ...] = VARIANTS
    limits: tuple[str, ...] = LIMIT_MODES
    levels: tuple[str, ...] = LEVELS
    robots: tuple[str, ...] = ("panda", "ur5e", "planar3r")
    n_trajectory: int = 6
    n_random: int = 6
    n_preference: int = 2
    n_acceleration: int = 2
    singular: bool = True
    rho: float = 0.05
    preserve_direction: bool = True
    dt: float = 0.01
    seed: int = 0
    path_scale: float = 1.0
    trajectory: bool = True
    trajectory_robot: str = "panda"
    trajectory_scale: float = 0.25
    trajectory_dt: float = 0.02
    trajectory_integrator: str = "rk4"
    trajectory_gain: float = 0.0
    trajectory_velocity_scale: float = 0.8
    trajectory_levels: tuple[str, ...] | None = None
    priority: bool = True
    only: tuple[str, ...] | None = None
    tight_fraction: float = 0.5
    n_tight: int = 3
    near_fraction: float = 0.3
    n_near: int = 2
    overrides: dict[str, dict[str, Any]] = field(default_factory=dict)
    jobs: int = 1
    scheduler: str | None = None
    progress: bool = False

    @classmethod
    def quick(cls, **kwargs: Any) -> CompareConfig:
        """A small sweep (seconds): 5 cases (a trajectory sample, two random configurations, two
        near-singular ones), the priority problems, and a 20-step Euler trajectory per solver
        × variant at the default and accurate levels."""
        base: dict[str, Any] = dict(
            robots=("panda", "ur5e", "planar3r"), n_trajectory=1, n_random=1, path_scale=0.25,
            trajectory_dt=0.1, trajectory_integrator="euler",
            trajectory_levels=("default", "accurate"),
            n_preference=1, n_acceleration=1,
            only=("panda/trajectory/0", "panda/random/0", "panda/singular/wrist",
                  "ur5e/singular/wrist", "planar3r/random/0", "panda/priority/",
                  "panda/preference/0", "ur5e/acceleration/0"))
        base.update(kwargs)
        return cls(**base)

    def validate(self) -> CompareConfig:
        """Check names and numbers before any work; return self.

        Raises:
            InputError: An unknown variant, limit mode, level or robot; a solver that is not
                installed here (the message lists the installed ones); ``jobs`` = 0.
        """
        for attr, valid in (("variants", tuple(variant_registry)),
                            ("limits", LIMIT_MODES + tuple(LIMIT_FACTORIES)),
                            ("levels", LEVELS), ("trajectory_levels", LEVELS)):
            if getattr(self, attr) is None:
                continue
            values = tuple(getattr(self, attr))
            bad = [v for v in values if v not in valid]
            if bad or not values:
                raise InputError(attr, f"expected a non-empty subset of {valid}, got {values}.")
        bad = [r for r in self.robots if r not in available_models()]
        if bad:
            raise InputError("robots", f"unknown {bad}; shipped models: {available_models()}.")
        if self.solvers is not None:
            installed = installed_backends()
            missing = [s for s in self.solvers if s not in installed]
            if not self.solvers:
                raise InputError("solvers", "expected at least one solver name.")
            if missing:
                raise InputError("solvers", f"{', '.join(map(repr, missing))} not installed; "
                                            f"installed solvers: {', '.join(installed)}. Choose "
                                            "among those, or install the missing one.")
        if self.jobs == 0:
            raise InputError("jobs", "must be ≥ 1 (or negative, joblib-style).")
        return self

    def solver_names(self) -> tuple[str, ...]:
        """The backends of the sweep: ``solvers``, or every installed one."""
        if self.solvers is not None:
            return tuple(self.solvers)
        return tuple(installed_backends())


def level_settings(solver: str, level: str, overrides: dict[str, dict[str, Any]] | None = None
                   ) -> dict[str, Any]:
    """The settings of ``solver`` at a tolerance level, as qpbenchmark sets them.

    ``default`` is ``{}`` (the solver's own defaults); ``accurate`` is qprr's
    :data:`~qprr.backends.ACCURATE_SETTINGS`; the qpbenchmark levels set the absolute
    tolerances to 1e-3, 1e-6 or 1e-9 and the relative ones to 0 (with the duality-gap check on
    for piqp and proxqp). daqp and quadprog have no tolerance: the same settings at every level
    (qpbenchmark sets daqp's primal_tol/dual_tol; qprr keeps daqp exact).

    Raises:
        InputError: ``level`` is not in :data:`LEVELS`.
    """
    if level not in LEVELS:
        raise InputError("level", f"expected one of {LEVELS}, got {level!r}.")
    settings: dict[str, Any]
    if level == "accurate":
        settings = dict(ACCURATE_SETTINGS.get(solver, {}))
    elif level == "default" or solver in TOLERANCE_FREE:
        settings = {}
    else:
        eps = LEVEL_EPS[level]
        assert eps is not None
        settings = _eps_settings(solver, eps)
    settings.update((overrides or {}).get(solver, {}))
    return settings


def _eps_settings(solver: str, eps: float) -> dict[str, Any]:
    gap = {"check_duality_gap": True, "eps_duality_gap_abs": eps, "eps_duality_gap_rel": 0.0}
    table: dict[str, dict[str, Any]] = {
        "osqp": {"eps_abs": eps, "eps_rel": 0.0},
        "proxqp": {"eps_abs": eps, "eps_rel": 0.0, **gap},
        "piqp": {"eps_abs": eps, "eps_rel": 0.0, **gap},
        "clarabel": {"tol_feas": eps, "tol_gap_abs": eps, "tol_gap_rel": 0.0},
        "scs": {"eps_abs": eps, "eps_rel": 0.0},
        "qpalm": {"eps_abs": eps, "eps_rel": 0.0},
        "sip": {"eps_abs": eps, "eps_rel": 0.0},
        "cvxopt": {"feastol": eps},
        "kvxopt": {"feastol": eps},
        "ecos": {"feastol": eps},
        "highs": {"dual_feasibility_tolerance": eps, "primal_feasibility_tolerance": eps},
        "gurobi": {"FeasibilityTol": eps, "OptimalityTol": eps},
        "hpipm": {"tol_dual_gap": eps, "tol_eq": eps, "tol_ineq": eps, "tol_stat": eps},
        "qpswift": {"RELTOL": eps * math.sqrt(3.0)},
        "jaxopt_osqp": {"tol": eps},
        "qpax": {"solver_tol": eps},
    }
    return dict(table.get(solver, {}))
