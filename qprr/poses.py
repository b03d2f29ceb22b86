"""Poses without hand-built matrices, and the pose-like objects every pose argument accepts.

:func:`pose` builds the 4×4 rigid transform g = [[R, p], [0, 1]] from a position and one of a
quaternion (scalar first, (w, x, y, z), as MuJoCo stores ``body_quat``), roll-pitch-yaw angles
(radians, R = R_z(yaw) R_y(pitch) R_x(roll), the URDF ``rpy`` convention) or a rotation
matrix. :func:`as_pose` turns what users of neighbouring libraries hold into that matrix:
a ``mink.SE3`` (``as_matrix()``), a spatialmath ``SE3`` (``.A``), a pinocchio ``SE3``
(``.homogeneous``), or any 4×4 array-like. :func:`qprr.lie.check_pose`, the one pose check
behind every qprr function that takes a pose, calls it.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from qprr.errors import InputError
from qprr.lie import as_pose, check_pose


def _vector(value: ArrayLike, size: int, name: str) -> NDArray[np.float64]:
    try:
        a = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise InputError(name, f"expected {size} numbers, got {value!r}.") from err
    if a.shape != (size,):
        raise InputError(name, f"expected {size} numbers, got shape {a.shape}.")
    if not np.all(np.isfinite(a)):
        raise InputError(name, "contains NaN or inf.")
    return a


def quat_to_rotation(quat: ArrayLike) -> NDArray[np.float64]:
    """Rotation matrix of a quaternion (w, x, y, z) (scalar first, as MuJoCo); normalised first.

    Raises:
        InputError: Not 4 finite numbers, or the zero quaternion.
    """
    q = _vector(quat, 4, "quat")
    norm = float(np.linalg.norm(q))
    if norm < 1e-12:
        raise InputError("quat", "is zero; a rotation quaternion (w, x, y, z) has norm 1.")
    w, x, y, z = q / norm
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def rpy_to_rotation(rpy: ArrayLike) -> NDArray[np.float64]:
    """R = R_z(yaw) R_y(pitch) R_x(roll) of (roll, pitch, yaw) in radians (URDF convention)."""
    r, p, y = _vector(rpy, 3, "rpy")
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])


def pose(position: ArrayLike = (0.0, 0.0, 0.0), *, quat: ArrayLike | None = None,
         rpy: ArrayLike | None = None, R: ArrayLike | None = None) -> NDArray[np.float64]:
    """A 4×4 pose from a position and at most one rotation (identity when none is given).

    Args:
        position: (x, y, z), m.
        quat: Unit quaternion (w, x, y, z), scalar first as in MuJoCo (normalised here;
            SciPy's ``Rotation.as_quat()`` is scalar last: reorder it).
        rpy: (roll, pitch, yaw), rad, with R = R_z(yaw) R_y(pitch) R_x(roll) (URDF).
        R: 3×3 rotation matrix (checked: orthonormal, det +1).

    Returns:
        The float64 rigid transform [[R, p], [0, 1]].

    Raises:
        InputError: Malformed position or rotation, or more than one rotation given.
        NotRigidTransformError: ``R`` is not a rotation.

    Example:
        >>> import numpy as np, qprr
        >>> g = qprr.pose([0.5, 0.0, 0.4], rpy=[np.pi, 0.0, 0.0])  # tool pointing down
    """
    given = [k for k, v in (("quat", quat), ("rpy", rpy), ("R", R)) if v is not None]
    if len(given) > 1:
        raise InputError(given[1], f"give one rotation, not {' and '.join(given)}.")
    g = np.eye(4)
    g[:3, 3] = _vector(position, 3, "position")
    if quat is not None:
        g[:3, :3] = quat_to_rotation(quat)
    elif rpy is not None:
        g[:3, :3] = rpy_to_rotation(rpy)
    elif R is not None:
        try:
            rot = np.asarray(R, dtype=np.float64)
        except (TypeError, ValueError) as err:
            raise InputError("R", f"expected a 3×3 rotation matrix, got {R!r}.") from err
        if rot.shape != (3, 3):
            raise InputError("R", f"expected a 3×3 rotation matrix, got shape {rot.shape}.")
        g[:3, :3] = rot
        check_pose(g, "R")
    return g


__all__ = ["as_pose", "pose", "quat_to_rotation", "rpy_to_rotation"]
