"""The problems of a sweep: Jacobians of the shipped robots, variants and joint limits."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from qprr import (
    Damped,
    JointLimits,
    Posture,
    Robot,
    Variant,
    resolved_rate,
)
from qprr.compare.config import LIMIT_FACTORIES, LIMIT_MODES, CompareConfig
from qprr.demo import demo_path
from qprr.errors import InputError
from qprr.lie import inverse, log
from qprr.variants import VARIANTS as variant_registry
from qprr.variants import make

#: Near-singular configurations of the shipped robots: (label, q).
SINGULAR_CONFIGURATIONS: dict[str, list[tuple[str, list[float]]]] = {
    # The elbow straight at its upper limit (σ_min ≈ 0.03), and the arm with joints 1, 3, 5
    # aligned and θ5 = 1e-3 (σ_min ≈ 3e-6, σ_min/σ_max ≈ 1.4e-6: just above MoorePenrose's
    # rcond = 1e-6).
    "panda": [("stretched", [0.0, 0.0, 0.0, -0.0699, 0.0, 1.571, 0.785]),
              ("wrist", [0.0, 0.2948, 0.0, -0.467, 1e-3, 0.5294, 0.3009])],
    # Wrist singularity θ5 = 1e-3 (σ_min ≈ 3e-4) and elbow singularity θ3 = 1e-3.
    "ur5e": [("wrist", [0.0, -1.571, 1.571, -1.571, 1e-3, 0.0]),
             ("elbow", [0.0, -1.571, 1e-3, -1.571, -1.571, 0.0])],
    # Arm nearly straight (σ_min ≈ 2e-4).
    "planar3r": [("straight", [0.3, 1e-3, 1e-3])],
}


def make_variant(name: str, n: int, rho: float) -> Variant:
    """The variant ``name`` for an n-joint robot: W = diag(linspace(2, 0.5, n)) when weighted.

    Raises:
        InputError: ``name`` is not a registered variant (:data:`qprr.variants.VARIANTS`: the
            four of :data:`~qprr.compare.VARIANTS` and any added with
            :func:`qprr.variants.register`).
    """
    if name not in variant_registry:
        raise InputError("variant", f"expected one of {sorted(variant_registry)}, got {name!r}.")
    return make(name, n=n, rho=rho, W=np.diag(np.linspace(2.0, 0.5, n)))


@dataclass(frozen=True)
class Case:
    """One Jacobian, twist and configuration of a shipped robot (plain arrays: picklable)."""

    robot: str
    kind: str
    index: int
    label: str
    J: np.ndarray
    xi: np.ndarray
    q: np.ndarray
    q_min: np.ndarray
    q_max: np.ndarray
    qdot_max: np.ndarray
    joint_names: tuple[str, ...]
    qdot_pref: np.ndarray | None = None  # the preferred rate z (kind "preference")
    qdot_prev: np.ndarray | None = None  # θ̇_prev (kind "acceleration") ...
    qddot_max: np.ndarray | None = None  # ... and the acceleration limits of its limit modes

    @property
    def name(self) -> str:
        """``robot/kind/label``."""
        return f"{self.robot}/{self.kind}/{self.label}"

    @property
    def sigma_min(self) -> float:
        """The smallest singular value of J."""
        return float(np.linalg.svd(self.J, compute_uv=False)[-1])


def build_cases(config: CompareConfig) -> list[Case]:
    """The cases of a sweep, in a fixed order (robots, then trajectory/random/singular)."""
    cases: list[Case] = []
    for r_index, name in enumerate(config.robots):
        robot = Robot.load(name)
        common = dict(q_min=robot.q_min.copy(), q_max=robot.q_max.copy(),
                      qdot_max=robot.qdot_max.copy(), joint_names=tuple(robot.joint_names))

        def add(kind: str, index: int, label: str, q: np.ndarray, xi: np.ndarray,
                robot: Robot = robot, name: str = name, common: dict[str, Any] = common,
                **extra: Any) -> None:
            J = robot.fk_jacobian(q)[1]
            cases.append(Case(robot=name, kind=kind, index=index, label=label, J=J,
                              xi=np.asarray(xi, dtype=float), q=np.asarray(q, dtype=float),
                              **common, **extra))

        if config.n_trajectory > 0 and _wanted(config, f"{name}/trajectory/"):
            path = demo_path(robot, config.path_scale)
            gain = 5.0
            traj = resolved_rate(robot, path, robot.home, Damped(rho=0.02), dt=config.dt,
                                 integrator="euler", limits=JointLimits.from_robot(robot),
                                 gain=gain, solver="daqp")
            picks = np.linspace(0, len(traj) - 1, config.n_trajectory + 2)[1:-1]
            for i, k in enumerate(np.round(picks).astype(int)):
                q, t = traj.q[k], float(traj.t[k])
                g = robot.fk(q)
                xi = path.body_twist(t) + gain * log(inverse(g) @ path.pose(t))
                add("trajectory", i, f"{i}@t={t:.2f}", q, xi)
        rng = np.random.default_rng([config.seed, r_index])
        lo = np.where(np.isfinite(robot.q_min), robot.q_min, -np.pi)
        hi = np.where(np.isfinite(robot.q_max), robot.q_max, np.pi)
        for i in range(config.n_random):
            q = lo + (hi - lo) * (0.1 + 0.8 * rng.random(robot.n))
            u = rng.normal(size=robot.n)
            twist = np.concatenate([0.1 * rng.normal(size=3), 0.3 * rng.normal(size=3)])
            if robot.n < 6:  # a tall J: a task it can follow
                twist = robot.fk_jacobian(q)[1] @ u * 0.3
            add("random", i, str(i), q, twist)
        for kind, count in (("preference", config.n_preference),
                            ("acceleration", config.n_acceleration)):
            for i in range(count):
                q = lo + (hi - lo) * (0.1 + 0.8 * rng.random(robot.n))
                J = robot.fk_jacobian(q)[1]
                twist = (J @ rng.normal(size=robot.n) * 0.3 if robot.n < 6 else
                         np.concatenate([0.1 * rng.normal(size=3), 0.3 * rng.normal(size=3)]))
                if kind == "preference":  # a posture preference z = q_home − q
                    add(kind, i, str(i), q, twist, qdot_pref=Posture(robot.home)(0.0, q))
                    continue
                # From rest (θ̇_prev = 0: the box keeps 0, so the damped variants stay
                # feasible) with q̈_max·dt half the largest damped rate: the bound binds.
                x0 = Damped(rho=config.rho).closed_form(J, twist)
                a = np.full(robot.n, 0.5 * float(np.abs(x0).max()) / config.dt)
                add(kind, i, str(i), q, twist, qdot_prev=np.zeros(robot.n), qddot_max=a)
        if config.singular:
            for i, (label, q) in enumerate(SINGULAR_CONFIGURATIONS.get(name, [])):
                q = np.asarray(q, dtype=float)
                twist = np.concatenate([0.1 * rng.normal(size=3), 0.3 * rng.normal(size=3)])
                if robot.n < 6:
                    twist = robot.fk_jacobian(q)[1] @ rng.normal(size=robot.n) * 0.3
                add("singular", i, label, q, twist)
    if config.only is not None:
        cases = [c for c in cases if c.name.startswith(tuple(config.only))]
    return cases


def _wanted(config: CompareConfig, prefix: str) -> bool:
    """Could a case named prefix... pass the ``only`` filter?"""
    return config.only is None or any(o.startswith(prefix) or prefix.startswith(o)
                                      for o in config.only)


def make_limits(case: Case, mode: str, config: CompareConfig) -> Any:
    """The joint limits of a case in a limit mode (see :class:`~qprr.compare.CompareConfig`).

    Raises:
        InputError: ``mode`` is neither in :data:`~qprr.compare.LIMIT_MODES` nor added with
            :func:`~qprr.compare.register_limits`.
    """
    if mode == "none":
        return None
    if mode in LIMIT_FACTORIES:
        return LIMIT_FACTORIES[mode](case, config)
    names = list(case.joint_names)
    acc = case.qddot_max
    if mode == "robot":
        qd = case.qdot_max if np.any(np.isfinite(case.qdot_max)) else None
        return JointLimits(case.q_min, case.q_max, qd, names=names, qddot_max=acc)
    # Rates to bound: the damped solution of the case (finite at any configuration).
    x0 = Damped(rho=config.rho).closed_form(case.J, case.xi)
    order = np.argsort(-np.abs(x0), kind="stable")
    if mode == "tight_velocity":
        qd = case.qdot_max.copy()
        for j in order[:config.n_tight]:
            qd[j] = max(config.tight_fraction * abs(x0[j]), 1e-6)
        return JointLimits(case.q_min, case.q_max, qd, names=names, qddot_max=acc)
    if mode == "near_position":
        gain = 0.95
        q_min, q_max = case.q_min.copy(), case.q_max.copy()
        for j in order[:config.n_near]:
            gap = config.near_fraction * abs(x0[j]) * config.dt / gain
            if x0[j] >= 0:
                q_max[j] = case.q[j] + gap
            else:
                q_min[j] = case.q[j] - gap
        qd = case.qdot_max if np.any(np.isfinite(case.qdot_max)) else None
        return JointLimits(q_min, q_max, qd, gain=gain, names=names, qddot_max=acc)
    raise InputError("limits", f"expected one of {LIMIT_MODES}, got {mode!r}.")
