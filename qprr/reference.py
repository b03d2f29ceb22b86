"""The desired motion as the planners sample it, the rate field they integrate, and the
trajectory they assemble — shared by :func:`qprr.resolved_rate` and :func:`qprr.waypoint_ik`.

* :func:`motion_reference`: sample times t_k, poses g*(t_k), segment twists ξ_k (log or naive
  differences, or the path's exact twist) and node twists ξ(t_k) for the spline slopes;
* :class:`RateField`: θ̇ = J^†(θ)(ξ(t) + K·e(θ, t)), one checked QP per evaluation through a
  :class:`~qprr.stepper.Stepper` (the step kernel);
* :func:`assemble_trajectory`: the diagnostics of the result in one batch after the loop.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np

from qprr.backends import Backend
from qprr.constraints import Constraint
from qprr.deferred import DeferredChecks
from qprr.errors import InputError
from qprr.lie import log_rows, rotation_angles
from qprr.limits import JointLimits
from qprr.paths import Path
from qprr.robot import Robot
from qprr.secondary import preferred_rate
from qprr.solution import Solution
from qprr.stepper import CHECK_CHUNK, Stepper
from qprr.trajectory import JointTrajectory
from qprr.variants import Variant


@dataclass
class Reference:
    """The desired motion as the integrators need it: g*(t), ξ(t) and the sample times.

    ``stage_poses``: g*(t) at the integrator's stage times between the samples (RK4's
    t_k + Δt_k/2 and t_k + Δt_k), sampled in one batch; :meth:`pose_at` looks them up.
    """

    t: np.ndarray
    pose: Callable[[float], np.ndarray]
    twist: Callable[[float, int], np.ndarray]  # ξ(t) within segment k = [t_k, t_{k+1}]
    poses: np.ndarray
    node_twists: np.ndarray | None = None  # ξ(t_k) estimates for the sample rates (N, 6)
    stage_poses: dict[float, np.ndarray] = field(default_factory=dict)

    def pose_at(self, t: float, k: int) -> np.ndarray:
        """g*(t) for an evaluation in segment k: the sampled pose at t_k, a precomputed stage
        pose, or :attr:`pose` (t)."""
        if k < len(self.t) and t == self.t[k]:
            return cast(np.ndarray, self.poses[k])
        g = self.stage_poses.get(t)
        return self.pose(t) if g is None else g


def stage_times(t: np.ndarray, stages: Sequence[float]) -> np.ndarray:
    """The times t_k + c·Δt_k of the stage fractions c over the K segments, (len(stages)·K,):
    the floats the integrators compute (t + h/2 = t + 0.5h, t + h)."""
    h = np.diff(t)
    return np.concatenate([t[:-1] + c * h for c in stages]) if len(stages) else np.empty(0)


def motion_reference(motion: Any, dt: float | None, twist: str, frame: str,
                     stages: Sequence[float] = ()) -> Reference:
    """Sample times, g*(t) and ξ(t) for a path (sampled every dt) or for waypoints.

    ``stages``: fractions c of the step at which the integrator evaluates between samples
    (RK4: 0.5, 1.0); g*(t_k + cΔt_k), and the exact twists there, are sampled in one batch
    with the samples (the same floats as one time at a time).
    """
    is_path = hasattr(motion, "body_twist") and hasattr(motion, "sample")
    if is_path:
        if dt is None:
            raise InputError("dt", "a continuous path needs the sample step dt (s).")
        waypoints = motion.sample(dt)
    else:
        if not (hasattr(motion, "twists") and hasattr(motion, "poses")):
            raise InputError("motion", f"expected a qprr path or Waypoints, got {type(motion)}.")
        waypoints = motion if dt is None else _resample(motion, dt)
    extra = stage_times(waypoints.t, stages)
    if twist == "exact":
        if not is_path:
            raise InputError("twist", "'exact' needs a continuous path; waypoints give 'log' "
                                      "or 'naive' twists.")
        exact = motion.body_twist if frame == "body" else motion.spatial_twist
        known = dict(zip(np.concatenate([waypoints.t, extra]).tolist(),
                         _path_twists(motion, np.concatenate([waypoints.t, extra]), frame),
                         strict=True))

        def twist_fn(t: float, k: int) -> np.ndarray:
            xi = known.get(t)
            return cast(np.ndarray, exact(t)) if xi is None else xi

        pose_fn = motion.pose
        nodes = None
    else:
        table = waypoints.twists(method=twist, frame=frame)

        def twist_fn(t: float, k: int) -> np.ndarray:
            # constant over segment k, including at its right end t_{k+1} (RK stages)
            return cast(np.ndarray, table[min(k, len(table) - 1)])

        pose_fn = motion.pose if is_path else waypoints.interpolate
        if is_path and twist == "log":
            # The path knows ξ(t_k) exactly: the sample rates use it (the log twists, exact
            # over each segment, still drive the integration).
            nodes = _path_twists(motion, waypoints.t, frame)
        else:
            nodes = node_twists(table, waypoints.t)
    ref = Reference(t=waypoints.t, pose=pose_fn, twist=twist_fn, poses=waypoints.poses,
                    node_twists=nodes)
    if len(extra):
        batch = motion.poses if isinstance(motion, Path) else \
            (None if is_path else waypoints.interpolate)
        g = batch(extra) if batch is not None else [pose_fn(x) for x in extra.tolist()]
        ref.stage_poses = dict(zip(extra.tolist(), g, strict=True))
    return ref


def _path_twists(path: Any, t: np.ndarray, frame: str) -> np.ndarray:
    """The path's exact twists at the times t, (len(t), 6): one batch for a qprr Path, the
    same floats as body_twist(t) (spatial_twist(t)) one time at a time."""
    if isinstance(path, Path):
        return path.twists(t, frame)
    exact = path.body_twist if frame == "body" else path.spatial_twist
    return np.array([exact(tk) for tk in t.tolist()]).reshape(len(t), 6)


def node_twists(segment_twists: np.ndarray, t: np.ndarray) -> np.ndarray:
    """ξ(t_k) at the waypoints from the segment twists ξ_k, which hold at the midpoints.

    Interior: (Δt_k ξ_{k−1} + Δt_{k−1} ξ_k)/(Δt_{k−1} + Δt_k), the linear interpolation of the
    midpoint values (second order); ends: the adjacent segment's twist (extrapolating would
    overshoot a motion that starts or stops at rest). The segment twists integrate the motion
    exactly; these node values give the spline slopes θ̇_k = J^†(θ_k) ξ(t_k), which the
    segment twist would otherwise lead by half a step.
    """
    xi = np.asarray(segment_twists)
    n_seg = len(xi)
    if n_seg == 1:
        return np.repeat(xi, 2, axis=0)
    dt = np.diff(t)
    out = np.empty((n_seg + 1, xi.shape[1]))
    a, b = dt[:-1, None], dt[1:, None]
    out[1:-1] = (b * xi[:-1] + a * xi[1:]) / (a + b)
    out[0] = xi[0]
    out[-1] = xi[-1]
    return out


def _resample(waypoints: Any, dt: float) -> Any:
    from qprr.waypoints import Waypoints

    t = np.arange(waypoints.t[0], waypoints.t[-1], dt)
    if waypoints.t[-1] - t[-1] > 1e-12:
        t = np.append(t, waypoints.t[-1])
    return Waypoints(t, np.stack([waypoints.interpolate(tk) for tk in t]))


def _error_twist(g: np.ndarray, g_des: np.ndarray, frame: str) -> np.ndarray:
    """Pose error as a twist: log(g⁻¹g*) in the body frame, log(g*g⁻¹) in the spatial frame
    (L&P eq. 6.6), in plain floats: g⁻¹g* = [[RᵀR*, Rᵀ(p* − p)], [0, 1]] and
    g*g⁻¹ = [[R*Rᵀ, p* − R*Rᵀp], [0, 1]] (L&P eq. 3.64), then :func:`qprr.lie.log`'s formula
    (:func:`qprr.lie.log_rows`)."""
    (a00, a01, a02, ax), (a10, a11, a12, ay), (a20, a21, a22, az), _ = g.tolist()
    (b00, b01, b02, bx), (b10, b11, b12, by), (b20, b21, b22, bz), _ = g_des.tolist()
    if frame == "body":  # RᵀR* and Rᵀ(p* − p)
        dx, dy, dz = bx - ax, by - ay, bz - az
        return np.array(log_rows(
            [a00 * b00 + a10 * b10 + a20 * b20, a00 * b01 + a10 * b11 + a20 * b21,
             a00 * b02 + a10 * b12 + a20 * b22, a00 * dx + a10 * dy + a20 * dz],
            [a01 * b00 + a11 * b10 + a21 * b20, a01 * b01 + a11 * b11 + a21 * b21,
             a01 * b02 + a11 * b12 + a21 * b22, a01 * dx + a11 * dy + a21 * dz],
            [a02 * b00 + a12 * b10 + a22 * b20, a02 * b01 + a12 * b11 + a22 * b21,
             a02 * b02 + a12 * b12 + a22 * b22, a02 * dx + a12 * dy + a22 * dz]))
    # R*Rᵀ = C and p* − Cp
    c00, c01, c02 = b00 * a00 + b01 * a01 + b02 * a02, b00 * a10 + b01 * a11 + b02 * a12, \
        b00 * a20 + b01 * a21 + b02 * a22
    c10, c11, c12 = b10 * a00 + b11 * a01 + b12 * a02, b10 * a10 + b11 * a11 + b12 * a12, \
        b10 * a20 + b11 * a21 + b12 * a22
    c20, c21, c22 = b20 * a00 + b21 * a01 + b22 * a02, b20 * a10 + b21 * a11 + b22 * a12, \
        b20 * a20 + b21 * a21 + b22 * a22
    return np.array(log_rows([c00, c01, c02, bx - (c00 * ax + c01 * ay + c02 * az)],
                             [c10, c11, c12, by - (c10 * ax + c11 * ay + c12 * az)],
                             [c20, c21, c22, bz - (c20 * ax + c21 * ay + c22 * az)]))


class SampleKinematics:
    """J(θ_k) and g(θ_k) at the samples, kept by the evaluations made there (the first of each
    step) for :func:`assemble_trajectory`, which computes only the samples not kept.

    Args:
        N: Number of samples.
        n: Number of joints.
    """

    def __init__(self, N: int, n: int) -> None:
        self.J = np.empty((N, 6, n))
        self.pose = np.empty((N, 4, 4))
        self.known = np.zeros(N, dtype=bool)

    def keep(self, k: int, J: np.ndarray, g: np.ndarray) -> None:
        """Sample k's Jacobian J(θ_k) (6×n, rows (v, ω); body J^b or spatial J^s, the
        trajectory's frame) and pose g(θ_k)."""
        self.J[k], self.pose[k], self.known[k] = J, g, True

    def forget(self, k: int) -> None:
        """Drop samples k, k + 1, … (the integration takes them up again)."""
        self.known[k:] = False


class RateField:
    """θ̇ = f(t, θ) = J^†(θ)(ξ(t) + K·e(θ, t)), one checked QP per evaluation (through a
    :class:`~qprr.stepper.Stepper`, which keeps the solver model and Jacobian buffer), with the
    preferred rate z = secondary(t, θ) of every evaluation (:mod:`qprr.secondary`)."""

    def __init__(self, robot: Robot, ref: Reference, variant: Variant, frame: str,
                 limits: JointLimits | Constraint | list[Constraint] | None, gain: float,
                 backend: Backend, cross_check: str,
                 fallback: bool = True, preserve_direction: bool = False,
                 secondary: Any = None):
        self.robot, self.ref, self.frame, self.gain = robot, ref, frame, gain
        self.stepper = Stepper(robot, variant, limits=limits, frame=frame, solver=backend,
                               cross_check=cross_check, fallback=fallback,
                               preserve_direction=preserve_direction, secondary=secondary)
        #: Set to keep J(θ_k), g(θ_k) of the evaluations called with ``sample=k``.
        self.samples: SampleKinematics | None = None

    def _kinematics(self, q: np.ndarray, sample: int | None, checked: bool = False
                    ) -> tuple[np.ndarray, np.ndarray | None]:
        """J(q) (the stepper's buffer) and g(q) (None when neither the gain nor a kept sample
        needs it); ``sample``: keep them as that sample's (:attr:`samples`); ``checked``: q is
        already a checked configuration."""
        stepper = self.stepper
        if checked:
            self.robot.jacobian_into(q, stepper._J, self.frame)
            J = stepper._J
        else:
            J = stepper.jacobian(q)
        keep = sample is not None and self.samples is not None
        g = stepper.pose() if self.gain or keep else None
        if keep:
            assert self.samples is not None and sample is not None and g is not None
            self.samples.keep(sample, J, g)
        return J, g

    def twist(self, t: float, k: int, g: np.ndarray | None, xi: np.ndarray | None = None
              ) -> np.ndarray:
        """ξ(t) (segment k's, unless given) plus the closed-loop term K·e(g, t) for the current
        pose g (not needed when K = 0)."""
        if xi is None:
            xi = self.ref.twist(t, k)
        if self.gain:
            assert g is not None  # the callers pass the current pose whenever the gain is set
            xi = xi + self.feedback(t, k, g)
        return xi

    def feedback(self, t: float, k: int, g: np.ndarray) -> np.ndarray:
        """The closed-loop term K·e(g, t) = K·log(g⁻¹g*(t)) (body; spatial K·log(g*(t)g⁻¹)),
        with g*(t) the sampled pose at t_k or a precomputed stage pose
        (:meth:`Reference.pose_at`)."""
        return self.gain * _error_twist(g, self.ref.pose_at(t, k), self.frame)

    def deferred(self) -> DeferredChecks:
        """A block of rows for :meth:`rate`, :data:`~qprr.stepper.CHECK_CHUNK` rows long."""
        return DeferredChecks(self.stepper.kernel, 6, self.robot.n, CHECK_CHUNK)

    def rate(self, t: float, q: np.ndarray, dt: float, k: int, deferred: DeferredChecks,
             node: np.ndarray | None = None, qdot_prev: np.ndarray | None = None,
             node_prev: np.ndarray | None = None, sample: int | None = None) -> np.ndarray:
        """θ̇ at time t in segment k, configuration q, step dt: the evaluation of
        :meth:`__call__` with its cross-check deferred to ``deferred``'s next flush. With a
        ``node`` twist, the rate with that twist (and the same J, box and closed-loop term,
        θ̇_prev ``node_prev``) is solved first, into the row before this one, and kept as
        :attr:`node_rate`; this row is then its twin (:meth:`DeferredChecks.solve`: its box and
        the QP's matrices are not made again). ``sample``: q is θ_k of that sample (see
        :attr:`samples`)."""
        stepper = self.stepper
        q = stepper._check_q(q)
        J, g = self._kinematics(q, sample, checked=True)
        if stepper._validate_each_call:
            stepper.variant.validate(J)
        z = preferred_rate(stepper.secondary, t, q, self.robot.n)
        xi = self.ref.twist(t, k)
        if self.gain:  # the closed-loop term, once for the node and the segment twist
            assert g is not None
            e = self.feedback(t, k, g)
            xi = xi + e
            if node is not None:
                node = node + e
        if node is not None:  # (then the step's row is its twin: the same J, box and P)
            self.node_rate = deferred.solve(J, stepper._check_twist(node), q, dt, k, z,
                                            node_prev)
        return deferred.solve(J, stepper._check_twist(xi), q, dt, k, z, qdot_prev,
                              twin=node is not None)

    def __call__(self, t: float, q: np.ndarray, dt: float, k: int,
                 xi: np.ndarray | None = None, qdot_prev: np.ndarray | None = None, *,
                 sample: int | None = None) -> Solution:
        """The checked solve at time t in segment k, configuration q, step dt (twist ξ given,
        or that of the reference), preferred rate secondary(t, q), previous rate
        ``qdot_prev`` (for acceleration limits; None: none); ``sample`` as in :meth:`rate`."""
        stepper = self.stepper
        J, g = self._kinematics(q, sample)
        xi = self.twist(t, k, g, xi)
        z = preferred_rate(stepper.secondary, t, q, self.robot.n)
        return stepper.solve(J, xi, q, dt, qdot_pref=z, qdot_prev=qdot_prev)


def assemble_trajectory(robot: Robot, ref: Reference, qs: list[np.ndarray],
                        diags: list[tuple[np.ndarray, float, int, float]],
                        frame: str, method: str,
                        kinematics: SampleKinematics | None = None) -> JointTrajectory:
    """Batch diagnostics after the loop: FK, task errors, σ_min and manipulability (J(θ_k) and
    g(θ_k) taken from ``kinematics`` where the integration kept them)."""
    N = len(qs)
    n = robot.n
    q = np.array(qs).reshape(N, n)
    qdot = np.full((N, n), np.nan)
    dev = np.full(N, np.nan)
    n_act = np.zeros(N)
    st = np.full(N, np.nan)
    done = diags[:N]
    if done:  # (the columns at once: four element writes per sample cost more)
        rates, devs, acts, times = zip(*done, strict=True)
        K = len(done)
        qdot[:K], dev[:K], n_act[:K], st[:K] = np.reshape(rates, (K, n)), devs, acts, times
    t = ref.t[:N]
    poses = np.empty((N, 4, 4))
    desired = np.array(ref.poses[:N], dtype=np.float64).reshape(N, 4, 4)  # g*(t_k) as sampled
    Js = np.empty((N, 6, n))
    known = np.zeros(N, dtype=bool) if kinematics is None else kinematics.known[:N]
    if kinematics is not None:
        Js[known], poses[known] = kinematics.J[:N][known], kinematics.pose[:N][known]
    for k in np.flatnonzero(~known).tolist():
        robot.jacobian_into(q[k], Js[k], frame)
        poses[k] = robot.last_pose()
    # the errors of pose_error: ‖p − p*‖ and the angle of RᵀR*, all samples at once
    pos_err = np.linalg.norm(poses[:, :3, 3] - desired[:, :3, 3], axis=1)
    rot_err = rotation_angles(np.swapaxes(poses[:, :3, :3], 1, 2) @ desired[:, :3, :3])
    s = np.linalg.svd(Js, compute_uv=False) if N else np.zeros((0, min(6, n)))
    sigma = s[:, -1] if N else np.empty(0)
    # Yoshikawa manipulability √det(JJᵀ) = ∏σ_i (√det(JᵀJ) for a tall J) (L&P §5.4).
    manip = np.prod(s, axis=1)
    return JointTrajectory(t=t, q=q, qdot=qdot, joint_names=list(robot.joint_names), pose=poses,
                           pose_desired=desired, position_error=pos_err, rotation_error=rot_err,
                           sigma_min=sigma, manipulability=manip, deviation=dev, n_active=n_act,
                           solve_time=st, method=method)


__all__ = ["RateField", "Reference", "SampleKinematics", "assemble_trajectory", "motion_reference",
           "node_twists", "stage_times"]
