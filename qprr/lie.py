"""SE(3) tools: exp, log, adjoint and rigid-transform checks.

Twists are ordered (v, ω), the same order as mink's :class:`mink.SE3` tangent. Poses are 4×4
homogeneous matrices of float64. The exponential and logarithm are written out here rather
than taken from mink 1.3, whose ``SO3.log`` returns zero for an exact half-turn (the common
"gripper down" orientation diag(1, −1, −1)) and whose ``SE3.exp`` drops the ½[ω] term of V
below 1e-5 rad; both are tested against independent references in ``tests/test_lie.py``.
"""

from __future__ import annotations

import math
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
    (r00, r01, r02, px), (r10, r11, r12, py), (r20, r21, r22, pz), _ = \
        np.asarray(g, dtype=np.float64).tolist()
    return np.array([[r00, r10, r20, -(r00 * px + r10 * py + r20 * pz)],
                     [r01, r11, r21, -(r01 * px + r11 * py + r21 * pz)],
                     [r02, r12, r22, -(r02 * px + r12 * py + r22 * pz)],
                     [0.0, 0.0, 0.0, 1.0]])


def _series(theta: float) -> tuple[float, float, float]:
    """sin θ/θ, (1 − cos θ)/θ², (θ − sin θ)/θ³, with Taylor series below θ = 1e-3."""
    if theta < 1e-3:
        t2 = theta * theta
        return 1.0 - t2 / 6.0 + t2 * t2 / 120.0, 0.5 - t2 / 24.0 + t2 * t2 / 720.0, (
            1.0 / 6.0 - t2 / 120.0 + t2 * t2 / 5040.0)
    s, h = math.sin(theta), math.sin(0.5 * theta) / theta  # 1 − cos θ = 2 sin²(θ/2)
    return s / theta, 2.0 * h * h, (theta - s) / theta**3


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
    rows = np.asarray(R, dtype=np.float64).reshape(3, 3).tolist()
    return np.array(_so3_log(rows[0], rows[1], rows[2]))


def _so3_log(row0: list[float], row1: list[float], row2: list[float]
             ) -> tuple[float, float, float]:
    """:func:`rotation_log` of the rows of R, in plain floats (θ as :func:`rotation_angles`)."""
    r00, r01, r02 = row0[:3]
    r10, r11, r12 = row1[:3]
    r20, r21, r22 = row2[:3]
    vx, vy, vz = 0.5 * (r21 - r12), 0.5 * (r02 - r20), 0.5 * (r10 - r01)
    theta = math.atan2(math.sqrt(vx * vx + vy * vy + vz * vz), 0.5 * (r00 + r11 + r22 - 1.0))
    if theta < math.pi - 1e-3:
        a = _series(theta)[0]  # ½(R − Rᵀ)^∨ = sin θ ω̂ = (sin θ/θ) ω̂θ
        return vx / a, vy / a, vz / a
    ct = math.cos(theta)
    S = ((r00 - ct, 0.5 * (r01 + r10), 0.5 * (r02 + r20)),
         (0.5 * (r10 + r01), r11 - ct, 0.5 * (r12 + r21)),
         (0.5 * (r20 + r02), 0.5 * (r21 + r12), r22 - ct))
    col = max(range(3), key=lambda i: (S[i][i], -i))  # the first largest, as np.argmax
    ax, ay, az = S[0][col], S[1][col], S[2][col]
    scale = theta / math.sqrt(ax * ax + ay * ay + az * az)
    if ax * vx + ay * vy + az * vz < 0.0:
        scale = -scale
    return scale * ax, scale * ay, scale * az


def exp(xi: np.ndarray) -> np.ndarray:
    """Matrix exponential e^[ξ] = [[e^[ω], Vv], [0, 1]] of a twist ξ = (v, ω) (L&P eq. 3.88).

    V = I + (1 − cos θ)/θ² [ω] + (θ − sin θ)/θ³ [ω]², θ = ‖ω‖ (series for small θ). Written
    with plain floats (a few µs a call); :func:`exp_batch` is the same formula on K twists.
    """
    vx, vy, vz, wx, wy, wz = np.asarray(xi, dtype=np.float64).reshape(6).tolist()
    a, b, c = _series(math.sqrt(wx * wx + wy * wy + wz * wz))
    # [ω]² = ωωᵀ − ‖ω‖² I
    xx, yy, zz, xy, xz, yz = wx * wx, wy * wy, wz * wz, wx * wy, wx * wz, wy * wz
    t2 = xx + yy + zz
    R = ((1.0 + b * (xx - t2), -a * wz + b * xy, a * wy + b * xz),
         (a * wz + b * xy, 1.0 + b * (yy - t2), -a * wx + b * yz),
         (-a * wy + b * xz, a * wx + b * yz, 1.0 + b * (zz - t2)))
    V = ((1.0 + c * (xx - t2), -b * wz + c * xy, b * wy + c * xz),
         (b * wz + c * xy, 1.0 + c * (yy - t2), -b * wx + c * yz),
         (-b * wy + c * xz, b * wx + c * yz, 1.0 + c * (zz - t2)))
    (R0, R1, R2), (V0, V1, V2) = R, V
    return np.array([[R0[0], R0[1], R0[2], V0[0] * vx + V0[1] * vy + V0[2] * vz],
                     [R1[0], R1[1], R1[2], V1[0] * vx + V1[1] * vy + V1[2] * vz],
                     [R2[0], R2[1], R2[2], V2[0] * vx + V2[1] * vy + V2[2] * vz],
                     [0.0, 0.0, 0.0, 1.0]])


def log(g: np.ndarray) -> np.ndarray:
    """Matrix logarithm: the twist ξ = (v, ω) with e^[ξ] = g, ‖ω‖ ≤ π (L&P §3.3.3.2).

    v = V⁻¹p with V⁻¹ = I − ½[ω] + (1 − θ sin θ/(2(1 − cos θ)))/θ² [ω]² (series for small θ);
    ω as :func:`rotation_log`. Written with plain floats (a few µs a call); :func:`log_batch`
    is the same formula on K poses.
    """
    row0, row1, row2, _ = np.asarray(g, dtype=np.float64).tolist()
    return np.array(log_rows(row0, row1, row2))


def log_rows(row0: list[float], row1: list[float], row2: list[float]
             ) -> tuple[float, float, float, float, float, float]:
    """:func:`log` of g given as the plain-float lists of its first three rows (v, ω)."""
    wx, wy, wz = _so3_log(row0, row1, row2)
    px, py, pz = row0[3], row1[3], row2[3]
    theta = math.sqrt(wx * wx + wy * wy + wz * wz)
    if theta < 1e-3:
        t2 = theta * theta
        d = 1.0 / 12.0 + t2 / 720.0 + t2 * t2 / 30240.0
    else:  # θ sin θ/(2(1 − cos θ)) = (θ/2) cot(θ/2): no 1 − cos θ to lose digits in
        h = 0.5 * theta
        d = (1.0 - h * math.cos(h) / math.sin(h)) / theta**2
    # (I − ½[ω] + d[ω]²) p, with [ω]²p = ω(ω·p) − ‖ω‖²p
    wp = wx * px + wy * py + wz * pz
    t2 = wx * wx + wy * wy + wz * wz
    return (px - 0.5 * (wy * pz - wz * py) + d * (wx * wp - t2 * px),
            py - 0.5 * (wz * px - wx * pz) + d * (wy * wp - t2 * py),
            pz - 0.5 * (wx * py - wy * px) + d * (wz * wp - t2 * pz), wx, wy, wz)


def _series_batch(theta: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`_series` of K angles: sin θ/θ, (1 − cos θ)/θ², (θ − sin θ)/θ³."""
    t2 = theta * theta
    small = theta < 1e-3
    safe = np.where(small, 1.0, theta)
    s, h = np.sin(safe), np.sin(0.5 * safe) / safe  # 1 − cos θ = 2 sin²(θ/2)
    a = np.where(small, 1.0 - t2 / 6.0 + t2 * t2 / 120.0, s / safe)
    b = np.where(small, 0.5 - t2 / 24.0 + t2 * t2 / 720.0, 2.0 * h * h)
    cc = np.where(small, 1.0 / 6.0 - t2 / 120.0 + t2 * t2 / 5040.0, (safe - s) / safe**3)
    return a, b, cc


def skew_batch(w: np.ndarray) -> np.ndarray:
    """[w] of K vectors (K×3 → K×3×3) (Lynch & Park eq. 3.30)."""
    out = np.zeros((*w.shape[:-1], 3, 3))
    out[..., 0, 1], out[..., 0, 2], out[..., 1, 2] = -w[..., 2], w[..., 1], -w[..., 0]
    out[..., 1, 0], out[..., 2, 0], out[..., 2, 1] = w[..., 2], -w[..., 1], w[..., 0]
    return out


def exp_batch(xi: np.ndarray) -> np.ndarray:
    """e^[ξ_k] of K twists (K×6 → K×4×4): :func:`exp`'s formula (L&P eq. 3.88), vectorised."""
    xi = np.asarray(xi, dtype=np.float64).reshape(-1, 6)
    a, b, c = _series_batch(np.linalg.norm(xi[:, 3:], axis=1))
    W = skew_batch(xi[:, 3:])
    W2 = W @ W
    eye = np.eye(3)
    g = np.zeros((len(xi), 4, 4))
    g[:, :3, :3] = eye + a[:, None, None] * W + b[:, None, None] * W2
    V = eye + b[:, None, None] * W + c[:, None, None] * W2
    g[:, :3, 3] = np.einsum("kij,kj->ki", V, xi[:, :3])
    g[:, 3, 3] = 1.0
    return g


def exp_each(xi: np.ndarray) -> np.ndarray:
    """e^[ξ_k] of K twists (K×6 → K×4×4), the same floats as ``[exp(x) for x in xi]``.

    :func:`exp`'s plain-float expressions (L&P eq. 3.88) written once over arrays, with the
    series coefficients of :func:`_series` per twist: the sampled path equals its pose(t)
    bit for bit (:func:`exp_batch` is the faster matrix form, equal to round-off).
    """
    vx, vy, vz, wx, wy, wz = np.asarray(xi, dtype=np.float64).reshape(-1, 6).T
    a, b, c = np.array([_series(x) for x in np.sqrt(wx * wx + wy * wy + wz * wz).tolist()]
                       ).reshape(-1, 3).T
    xx, yy, zz, xy, xz, yz = wx * wx, wy * wy, wz * wz, wx * wy, wx * wz, wy * wz
    t2 = xx + yy + zz
    g = np.zeros((len(vx), 4, 4))
    g[:, :3, :3] = np.stack([1.0 + b * (xx - t2), -a * wz + b * xy, a * wy + b * xz,
                             a * wz + b * xy, 1.0 + b * (yy - t2), -a * wx + b * yz,
                             -a * wy + b * xz, a * wx + b * yz, 1.0 + b * (zz - t2)],
                            axis=-1).reshape(-1, 3, 3)
    V = ((1.0 + c * (xx - t2), -b * wz + c * xy, b * wy + c * xz),
         (b * wz + c * xy, 1.0 + c * (yy - t2), -b * wx + c * yz),
         (-b * wy + c * xz, b * wx + c * yz, 1.0 + c * (zz - t2)))
    for i, (v0, v1, v2) in enumerate(V):
        g[:, i, 3] = v0 * vx + v1 * vy + v2 * vz
    g[:, 3, 3] = 1.0
    return g


def rotation_exp_each(w: np.ndarray) -> np.ndarray:
    """e^[ω_k] of K vectors (K×3 → K×3×3), the same floats as ``[rotation_exp(x) for x in
    w]`` (Rodrigues, L&P eq. 3.51; the coefficients of :func:`_series` per vector)."""
    w = np.asarray(w, dtype=np.float64).reshape(-1, 3)
    ab = np.array([_series(float(np.linalg.norm(x)))[:2] for x in w]).reshape(-1, 2)
    W = skew_batch(w)
    return cast(np.ndarray, np.eye(3) + ab[:, 0, None, None] * W
                + ab[:, 1, None, None] * (W @ W))


def log_batch(g: np.ndarray) -> np.ndarray:
    """log g_k of K poses (K×4×4 → K×6): :func:`log`'s formula (L&P §3.3.3.2), vectorised."""
    g = np.asarray(g, dtype=np.float64).reshape(-1, 4, 4)
    R, p = g[:, :3, :3], g[:, :3, 3]
    theta = rotation_angles(R)
    vee = 0.5 * np.stack([R[:, 2, 1] - R[:, 1, 2], R[:, 0, 2] - R[:, 2, 0],
                          R[:, 1, 0] - R[:, 0, 1]], axis=-1)
    w = vee / _series_batch(theta)[0][:, None]
    half = np.flatnonzero(theta >= np.pi - 1e-3)
    if half.size:  # near π: the axis from the symmetric part (rotation_log)
        Rh, th = R[half], theta[half]
        S = 0.5 * (Rh + np.swapaxes(Rh, 1, 2)) - np.cos(th)[:, None, None] * np.eye(3)
        col = np.argmax(np.diagonal(S, axis1=1, axis2=2), axis=1)
        axis = S[np.arange(len(half)), :, col]
        axis /= np.linalg.norm(axis, axis=1, keepdims=True)
        flip = np.einsum("ki,ki->k", axis, vee[half]) < 0.0
        axis[flip] *= -1.0
        w[half] = th[:, None] * axis
    theta = np.linalg.norm(w, axis=1)
    small = theta < 1e-3
    safe = np.where(small, 1.0, theta)
    t2 = theta * theta
    h = 0.5 * safe  # θ sin θ/(2(1 − cos θ)) = (θ/2) cot(θ/2), as in log
    d = np.where(small, 1.0 / 12.0 + t2 / 720.0 + t2 * t2 / 30240.0,
                 (1.0 - h * np.cos(h) / np.sin(h)) / safe**2)
    W = skew_batch(w)
    Vinv = np.eye(3) - 0.5 * W + d[:, None, None] * (W @ W)
    out = np.empty((len(g), 6))
    out[:, :3] = np.einsum("kij,kj->ki", Vinv, p)
    out[:, 3:] = w
    return out


def inverse_batch(g: np.ndarray) -> np.ndarray:
    """g_k⁻¹ = [[R_kᵀ, −R_kᵀp_k], [0, 1]] of K poses (K×4×4) (Lynch & Park eq. 3.64)."""
    g = np.asarray(g, dtype=np.float64)
    Rt = np.swapaxes(g[..., :3, :3], -1, -2)
    out = np.zeros(g.shape)
    out[..., :3, :3] = Rt
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", Rt, g[..., :3, 3])
    out[..., 3, 3] = 1.0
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
    "exp_batch",
    "exp_each",
    "inverse",
    "inverse_batch",
    "log",
    "log_batch",
    "log_rows",
    "pose_error",
    "project_to_se3",
    "rotation_angle",
    "rotation_angles",
    "rotation_exp",
    "rotation_exp_each",
    "rotation_log",
    "skew",
    "skew_batch",
]
