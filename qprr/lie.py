"""SE(3) tools: exp, log, adjoint and rigid-transform checks.

Twists are ordered (v, ω), the same order as mink's :class:`mink.SE3` tangent. Poses are 4×4
homogeneous matrices of float64. The exponential and logarithm are written out here rather
than taken from mink 1.3, whose ``SO3.log`` returns zero for an exact half-turn (the common
"gripper down" orientation diag(1, −1, −1)) and whose ``SE3.exp`` drops the ½[ω] term of V
below 1e-5 rad; both are tested against independent references in ``tests/test_lie.py``.
"""

from __future__ import annotations

from typing import Any, cast

import numpy as np

from qprr.errors import InputError, NotRigidTransformError
from qprr.validation import check_finite, check_positive, check_vector, real_array

#: Default tolerance on ‖RᵀR − I‖, |det R − 1| and the last row of a pose.
RIGID_TOL = 1e-6


def as_pose(obj: Any, name: str = "pose") -> np.ndarray:
    """The 4×4 float64 array of a pose-like object (not yet checked for rigidity).

    Accepted: array-likes of shape (4, 4); objects with ``as_matrix()`` (``mink.SE3``),
    ``.A`` (spatialmath ``SE3``) or ``.homogeneous`` (pinocchio ``SE3``).

    Raises:
        NotRigidTransformError: ``obj`` is none of these (the message says what is accepted).
    """
    if isinstance(obj, np.ndarray):
        return real_array(obj, name)
    value = obj
    as_matrix = getattr(obj, "as_matrix", None)
    if callable(as_matrix):
        value = as_matrix()
    elif hasattr(obj, "A") and not isinstance(obj, list | tuple):
        value = obj.A
    elif hasattr(obj, "homogeneous"):
        value = obj.homogeneous
    try:
        return real_array(value, name)
    except InputError as err:
        raise NotRigidTransformError(
            name, f"cannot read a pose from a {type(obj).__name__}; pass a 4×4 matrix, "
            "qprr.pose(position, quat=/rpy=/R=), or an object with as_matrix() (mink.SE3) "
            "or .A (spatialmath.SE3).") from err



def check_pose(g: np.ndarray, name: str = "pose", tol: float = RIGID_TOL) -> np.ndarray:
    """Validate a rigid transform g = [[R, p], [0, 1]] ∈ SE(3).

    Args:
        g: Candidate 4×4 matrix, or a pose-like object (see :func:`qprr.poses.as_pose`).
        name: Argument name used in error messages.
        tol: Tolerance on ‖RᵀR − I‖_F, |det R − 1| and |last row − [0 0 0 1]|.

    Returns:
        ``g`` as a float64 array.

    Raises:
        NotRigidTransformError: If ``g`` is not a 4×4 rigid transform.
    """
    a = as_pose(g, name)  # also mink.SE3, spatialmath SE3 (qprr.poses)
    if a.shape != (4, 4):
        raise NotRigidTransformError(name, f"expected a 4×4 homogeneous matrix, got {a.shape}.")
    if not np.all(np.isfinite(a)):
        raise NotRigidTransformError(name, "contains NaN or inf.")
    R = a[:3, :3]
    orth = np.linalg.norm(R.T @ R - np.eye(3))
    if orth > tol:
        raise NotRigidTransformError(
            name, f"rotation block is not orthonormal (‖RᵀR − I‖ = {orth:.2e} > {tol:.0e}); "
            "re-orthonormalize it (e.g. with qprr.lie.project_to_se3).")
    det = np.linalg.det(R)
    if abs(det - 1.0) > tol:
        raise NotRigidTransformError(
            name, f"rotation block has det = {det:.6f}, not +1 (a reflection?).")
    if np.max(np.abs(a[3] - [0.0, 0.0, 0.0, 1.0])) > tol:
        raise NotRigidTransformError(name, f"last row is {a[3]}, expected [0 0 0 1].")
    return a


def project_to_se3(g: np.ndarray) -> np.ndarray:
    """Nearest rigid transform to a 4×4 matrix: R ← U Vᵀ from the SVD of its rotation block."""
    a = check_finite(g, "g")
    U, _, Vt = np.linalg.svd(a[:3, :3])
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))])
    out = np.eye(4)
    out[:3, :3] = U @ D @ Vt
    out[:3, 3] = a[:3, 3]
    return out


def inverse(g: np.ndarray) -> np.ndarray:
    """g⁻¹ = [[Rᵀ, −Rᵀp], [0, 1]] (Lynch & Park eq. 3.64)."""
    R, p = g[:3, :3], g[:3, 3]
    out = np.eye(4)
    out[:3, :3] = R.T
    out[:3, 3] = -R.T @ p
    return out


def _series(theta: float) -> tuple[float, float, float]:
    """sin θ/θ, (1 − cos θ)/θ², (θ − sin θ)/θ³, with Taylor series below θ = 1e-3."""
    if theta < 1e-3:
        t2 = theta * theta
        return 1.0 - t2 / 6.0 + t2 * t2 / 120.0, 0.5 - t2 / 24.0 + t2 * t2 / 720.0, (
            1.0 / 6.0 - t2 / 120.0 + t2 * t2 / 5040.0)
    s, c = np.sin(theta), np.cos(theta)
    return s / theta, (1.0 - c) / theta**2, (theta - s) / theta**3


def rotation_exp(w: np.ndarray) -> np.ndarray:
    """Rodrigues' formula e^[ω̂θ] = I + sin θ[ω̂] + (1 − cos θ)[ω̂]² (Lynch & Park eq. 3.51)."""
    w = np.asarray(w, dtype=np.float64)
    a, b, _ = _series(float(np.linalg.norm(w)))
    W = skew(w)
    return cast(np.ndarray, np.eye(3) + a * W + b * (W @ W))


def rotation_angles(R: np.ndarray) -> np.ndarray:
    """Angles θ = ‖log R‖ ∈ [0, π] of one rotation matrix or a stack (..., 3, 3), as
    atan2(½‖(R − Rᵀ)^∨‖, ½(tr R − 1)) (L&P eq. 3.54, from tr R = 1 + 2cos θ and
    R − Rᵀ = 2 sin θ [ω̂]).

    The atan2 form is accurate near 0, where arccos of the trace rounds to 0, and near π (an
    exact half-turn such as diag(1, −1, −1) gives π).
    """
    R = np.asarray(R, dtype=np.float64)
    c = 0.5 * (np.trace(R, axis1=-2, axis2=-1) - 1.0)
    w = np.stack([R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0],
                  R[..., 1, 0] - R[..., 0, 1]], axis=-1)
    return cast(np.ndarray, np.arctan2(0.5 * np.linalg.norm(w, axis=-1), c))


def rotation_angle(R: np.ndarray) -> float:
    """Angle θ = ‖log R‖ ∈ [0, π] of one rotation matrix (:func:`rotation_angles`)."""
    return float(rotation_angles(R))


def rotation_log(R: np.ndarray) -> np.ndarray:
    """Exponential coordinates ω̂θ of a rotation matrix, θ ∈ [0, π] (Lynch & Park §3.2.3.3).

    [ω̂] = (R − Rᵀ)/(2 sin θ) away from π; near π the axis comes from the symmetric part
    (R + Rᵀ)/2 − cos θ·I = (1 − cos θ) ω̂ω̂ᵀ, its sign from R − Rᵀ.
    """
    R = np.asarray(R, dtype=np.float64)
    theta = rotation_angle(R)
    vee = 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    if theta < np.pi - 1e-3:
        a, _, _ = _series(theta)  # ½(R − Rᵀ)^∨ = sin θ ω̂ = (sin θ/θ) ω̂θ
        return vee / a
    S = 0.5 * (R + R.T) - np.cos(theta) * np.eye(3)
    col = int(np.argmax(np.diag(S)))
    axis = S[:, col] / np.linalg.norm(S[:, col])
    if axis @ vee < 0.0:
        axis = -axis
    return cast(np.ndarray, theta * axis)


def exp(xi: np.ndarray) -> np.ndarray:
    """Matrix exponential e^[ξ] = [[e^[ω], Vv], [0, 1]] of a twist ξ = (v, ω) (L&P eq. 3.88).

    V = I + (1 − cos θ)/θ² [ω] + (θ − sin θ)/θ³ [ω]², θ = ‖ω‖ (series for small θ).
    """
    xi = np.asarray(xi, dtype=np.float64)
    v, w = xi[:3], xi[3:]
    a, b, c = _series(float(np.linalg.norm(w)))
    W = skew(w)
    W2 = W @ W
    g = np.eye(4)
    g[:3, :3] = np.eye(3) + a * W + b * W2
    g[:3, 3] = (np.eye(3) + b * W + c * W2) @ v
    return g


def log(g: np.ndarray) -> np.ndarray:
    """Matrix logarithm: the twist ξ = (v, ω) with e^[ξ] = g, ‖ω‖ ≤ π (L&P §3.3.3.2).

    v = V⁻¹p with V⁻¹ = I − ½[ω] + (1 − θ sin θ/(2(1 − cos θ)))/θ² [ω]² (series for small θ).
    """
    g = np.asarray(g, dtype=np.float64)
    w = rotation_log(g[:3, :3])
    theta = float(np.linalg.norm(w))
    if theta < 1e-3:
        t2 = theta * theta
        d = 1.0 / 12.0 + t2 / 720.0 + t2 * t2 / 30240.0
    else:
        d = (1.0 - theta * np.sin(theta) / (2.0 * (1.0 - np.cos(theta)))) / theta**2
    W = skew(w)
    out = np.empty(6)
    out[:3] = (np.eye(3) - 0.5 * W + d * (W @ W)) @ g[:3, 3]
    out[3:] = w
    return out


def adjoint(g: np.ndarray) -> np.ndarray:
    """Adjoint [Ad_g] = [[R, [p]R], [0, R]] for (v, ω) twists (Lynch & Park eq. 3.83)."""
    R, p = g[:3, :3], g[:3, 3]
    out = np.zeros((6, 6))
    out[:3, :3] = R
    out[:3, 3:] = skew(p) @ R
    out[3:, 3:] = R
    return out


def skew(w: np.ndarray) -> np.ndarray:
    """[w]: the 3×3 skew-symmetric matrix with [w]x = w × x (Lynch & Park eq. 3.30)."""
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def pose_error(g: np.ndarray, g_target: np.ndarray) -> tuple[float, float]:
    """Position error ‖p − p*‖ in m and rotation angle ‖log(Rᵀ R*)‖ in rad between two poses."""
    dp = float(np.linalg.norm(g[:3, 3] - g_target[:3, 3]))
    return dp, rotation_angle(g[:3, :3].T @ g_target[:3, :3])


def body_error(g: np.ndarray, g_target: np.ndarray) -> np.ndarray:
    """Body-frame error twist log(g⁻¹ g*) (Lynch & Park eq. 6.6, Newton–Raphson IK)."""
    return log(inverse(g) @ g_target)


__all__ = [
    "RIGID_TOL",
    "adjoint",
    "as_pose",
    "body_error",
    "check_finite",
    "check_pose",
    "check_positive",
    "check_vector",
    "exp",
    "inverse",
    "log",
    "pose_error",
    "project_to_se3",
    "rotation_angle",
    "rotation_angles",
    "rotation_exp",
    "rotation_log",
    "skew",
]
