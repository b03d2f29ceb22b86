"""Dense linear algebra of the closed forms: LAPACK Cholesky, Householder QR, triangular solves.

QR (dgels) rather than the normal equations wherever a closed form has a full-rank least-squares
or minimum-norm solution, so that round-off grows with cond(J), not cond(J)².
"""

from __future__ import annotations

from types import ModuleType
from typing import Any, cast

import numpy as np

from qprr.errors import SingularJacobianError

_LAPACK: list[ModuleType] = []


def lapack() -> Any:
    """``scipy.linalg.lapack``, imported on the first closed form (not with ``import qprr``:
    SciPy's linalg package takes about 0.3 s to import)."""
    if not _LAPACK:
        from scipy.linalg import lapack as module

        _LAPACK.append(module)
    return _LAPACK[0]


def identity_or(W: np.ndarray | None, n: int) -> np.ndarray:
    """W, or the n×n identity when W is None."""
    return np.eye(n) if W is None else W


def add_to_diagonal(A: np.ndarray, value: float) -> None:
    """A += value·I in place (A square and C-contiguous, as the products here are)."""
    A.ravel()[:: A.shape[0] + 1] += value


def spd_solve(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """A⁻¹b for a symmetric A, by Cholesky (LAPACK dposv) when A is positive definite, else by
    LU (np.linalg.solve, which raises LinAlgError when A is singular)."""
    _, x, info = lapack().dposv(A, b)
    return x if info == 0 else np.linalg.solve(A, b)


def min_norm_solve(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Householder QR/LQ least squares (LAPACK dgels) of a full-rank A (m×n): the minimum-norm
    solution of Ax = b when m < n, the least-squares solution of min ‖Ax − b‖ when m ≥ n.
    Round-off grows with cond(A), not cond(A)² as through the normal equations.

    Raises:
        np.linalg.LinAlgError: A is rank deficient (an exactly zero diagonal of R).
    """
    m, n = A.shape
    rhs = np.zeros(max(m, n))
    rhs[:m] = b
    _, x, info = lapack().dgels(A, rhs)
    if info != 0:
        raise np.linalg.LinAlgError(f"rank-deficient matrix in least squares (dgels info {info})")
    return cast(np.ndarray, x[:n])


def triangular_solve(L: np.ndarray, b: np.ndarray, trans: int = 0) -> np.ndarray:
    """L⁻¹b (trans=0) or L⁻ᵀb (trans=1) for a lower-triangular L (LAPACK dtrtrs)."""
    x, info = lapack().dtrtrs(L, b, lower=1, trans=trans)
    if info != 0:
        raise np.linalg.LinAlgError(f"singular triangular factor (dtrtrs info {info})")
    return cast(np.ndarray, x)


def extreme_eigenvalues(W: np.ndarray) -> tuple[float, float]:
    """(λ_min, λ_max) of a symmetric matrix."""
    e = np.linalg.eigvalsh(W)
    return float(e[0]), float(e[-1])


def singular_values(J: np.ndarray) -> np.ndarray:
    """Singular values of J (m×n, or a stack K×m×n), largest first."""
    return np.linalg.svd(J, compute_uv=False)


def rank_check(J: np.ndarray, rcond: float) -> None:
    """Raise SingularJacobianError when σ_min ≤ rcond·σ_max (σ_min over min(m, n) values; with
    rcond = 0, an exactly singular J)."""
    if J.size:  # (LAPACK's dgesdd on Jᵀ, the same values in the Fortran order LAPACK reads:
        # numpy's svd wrapper costs more than the 6×7 decomposition, and this runs every step)
        m, n = J.shape
        s, info = lapack().dgesdd(J.T, compute_uv=0,
                                  lwork=3 * min(m, n) + max(m, n, 7 * min(m, n)))[1::2]
        if info != 0:
            raise np.linalg.LinAlgError(f"SVD did not converge (dgesdd info {info})")
    else:
        s = np.zeros(0)
    s_max = s[0] if s.size else 0.0
    s_min = s[-1] if s.size else 0.0
    if s_max == 0.0 or s_min <= rcond * s_max:
        cond = np.inf if s_min == 0.0 else s_max / s_min
        raise SingularJacobianError(s_min, cond, rcond)




__all__ = [
    "add_to_diagonal",
    "extreme_eigenvalues",
    "identity_or",
    "min_norm_solve",
    "rank_check",
    "singular_values",
    "spd_solve",
    "triangular_solve",
]
