"""Least-norm variants: Weighted (min ½θ̇ᵀWθ̇ s.t. Jθ̇ = ξ) and Moore–Penrose (W = I)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar, cast

import numpy as np

from qprr.errors import InputError
from qprr.validation import check_scalar, check_spd
from qprr.variants.base import QP, Variant, overrides, restricted_by_substitution
from qprr.variants.linalg import (
    extreme_eigenvalues,
    identity_or,
    min_norm_solve,
    rank_check,
    singular_values,
    triangular_solve,
)

#: Default relative singular-value threshold of :class:`MoorePenrose` and :class:`Weighted`.
DEFAULT_RCOND = 1e-6


@dataclass(frozen=True, repr=False)
class Weighted(Variant):
    r"""Weighted least-norm inverse: min ½θ̇ᵀWθ̇ s.t. Jθ̇ = ξ ↔ θ̇ = W⁻¹Jᵀ(JW⁻¹Jᵀ)⁻¹ξ.

    For a square or tall J of full column rank the least-squares solution is unique and W plays
    no part: θ̇ = J⁻¹ξ (square) or (JᵀJ)⁻¹Jᵀξ (tall, min ½‖Jθ̇ − ξ‖²).

    Note:
        Course notes sometimes write this variant's objective as ½‖ξ − Jθ̇‖² + ½‖θ̇‖²_W. That
        objective's minimizer is the damped-weighted inverse with ρ = 1, not W⁻¹Jᵀ(JW⁻¹Jᵀ)⁻¹;
        qprr pairs each closed form with the objective it actually minimizes.

    Args:
        W: Symmetric positive definite joint weight (n×n, or its diagonal (n,)).
        rcond: Relative threshold: J is singular when σ_min < rcond·σ_max, and
            :class:`SingularJacobianError` is raised rather than a huge or NaN answer.
    """

    W: np.ndarray | None = field(default=None, compare=False)
    rcond: float = DEFAULT_RCOND

    equality_constrained: ClassVar[bool] = True
    name: ClassVar[str] = "weighted"

    def __post_init__(self) -> None:
        if self.W is not None:
            object.__setattr__(self, "W", check_spd(self.W, None, "W"))
            object.__setattr__(self, "_W_chol", np.linalg.cholesky(self.W))
        object.__setattr__(self, "rcond", check_scalar(self.rcond, "rcond", low=0.0, high=1.0))

    def joint_weight(self, n: int) -> np.ndarray:
        if self.W is not None and self.W.shape != (n, n):
            raise InputError("W", f"expected shape ({n}, {n}) for a {n}-joint Jacobian, "
                                  f"got {self.W.shape}.")
        return identity_or(self.W, n)

    def _is_fat(self, J: np.ndarray) -> bool:
        return cast(bool, J.shape[0] < J.shape[1])

    def validate(self, J: np.ndarray) -> None:
        if self.W is not None:
            self.joint_weight(J.shape[1])
        rank_check(J, self.rcond)

    def qp(self, J: np.ndarray, xi: np.ndarray) -> QP:
        """Fat J: P = W, q = 0, A = J, b = ξ. Square/tall J: P = JᵀJ, q = −Jᵀξ."""
        if self._is_fat(J):
            return QP(P=self.joint_weight(J.shape[1]), q=np.zeros(J.shape[1]), A=J, b=xi)
        return QP(P=J.T @ J, q=-J.T @ xi)

    def qp_into(self, J: np.ndarray, xi: np.ndarray, P: np.ndarray, q: np.ndarray) -> QP:
        """:meth:`qp` written into the kernel's buffers P (n×n) and q (n,), without the
        arrays :meth:`qp` makes (this runs at every step). A subclass with a :meth:`qp` of its
        own (:attr:`own_qp`) gets it written into the buffers (the default)."""
        if self.own_qp:
            return super().qp_into(J, xi, P, q)
        if not self._is_fat(J):
            J.T.dot(J, out=P)
            J.T.dot(xi, out=q)
            np.negative(q, out=q)
            return QP(P, q)
        if self.W is None:
            P.fill(0.0)
            P.ravel()[:: P.shape[0] + 1] = 1.0  # (I)
        else:
            P[...] = self.joint_weight(J.shape[1])
        q.fill(0.0)
        return QP(P, q, J, xi)

    def closed_form(self, J: np.ndarray, xi: np.ndarray) -> np.ndarray:
        """W⁻¹Jᵀ(JW⁻¹Jᵀ)⁻¹ξ (fat), J⁻¹ξ (square), (JᵀJ)⁻¹Jᵀξ (tall) (Lynch & Park eq. 6.7).

        Evaluated through Householder QR (LAPACK dgels) rather than the normal equations, so
        that the round-off grows with cond(J), not cond(J)²: fat, with W = LLᵀ and J̃ = JL⁻ᵀ,
        θ̇ = L⁻ᵀ J̃ᵀ(J̃J̃ᵀ)⁻¹ξ (J̃'s minimum-norm solution); tall, θ̇ = R⁻¹Qᵀξ with J = QR.
        """
        m, n = J.shape
        if n == 0:  # every joint fixed (a free-joint subproblem of the cross-check)
            return np.zeros(0)
        if m < n and self.W is not None:
            self.joint_weight(n)  # W must be n×n (raises InputError)
            # set in __post_init__ whenever W is (object.__setattr__: not a dataclass field)
            L = self._W_chol  # type: ignore[attr-defined]
            Jt = triangular_solve(L, J.T)  # J̃ᵀ = L⁻¹Jᵀ
            return triangular_solve(L, min_norm_solve(Jt.T, xi), trans=1)
        if m == n:
            return np.linalg.solve(J, xi)
        return min_norm_solve(J, xi)  # fat: Jᵀ(JJᵀ)⁻¹ξ; tall: (JᵀJ)⁻¹Jᵀξ

    def closed_form_batch(self, J: np.ndarray, xi: np.ndarray) -> np.ndarray:
        """:meth:`closed_form` over a stack J (K×m×n, body or spatial), ξ (K×m): the same
        Householder QR, batched (numpy's ``qr`` on the stack; LAPACK dgeqrf for each problem).
        Fat: J̃ᵀ = L⁻¹Jᵀ = QR, θ̇ = L⁻ᵀQ R⁻ᵀξ; tall: J = QR, θ̇ = R⁻¹Qᵀξ; square: J⁻¹ξ.

        Raises:
            np.linalg.LinAlgError: Some J_k is exactly rank deficient (a zero diagonal of R).
        """
        K, m, n = J.shape
        if overrides(self, "closed_form", Weighted) or not K or not n:
            return super().closed_form_batch(J, xi)
        if m == n:
            return cast(np.ndarray, np.linalg.solve(J, xi[..., None])[..., 0])
        if m > n:
            Q, R = np.linalg.qr(J)  # (K×m×n, K×n×n)
            return cast(np.ndarray, np.linalg.solve(
                R, np.matmul(Q.transpose(0, 2, 1), xi[..., None]))[..., 0])
        Jt = J.transpose(0, 2, 1)
        if self.W is not None:
            self.joint_weight(n)  # W must be n×n (raises InputError)
            L = self._W_chol  # type: ignore[attr-defined]  # (set with W, __post_init__)
            Jt = np.linalg.solve(L, Jt)  # L⁻¹Jᵀ, each problem
        Q, R = np.linalg.qr(Jt)  # (K×n×m, K×m×m)
        x = np.matmul(Q, np.linalg.solve(R.transpose(0, 2, 1), xi[..., None]))[..., 0]
        if self.W is not None:
            x = np.linalg.solve(np.broadcast_to(L.T, (K, n, n)), x[..., None])[..., 0]
        return cast(np.ndarray, x)

    def objective(self, J: np.ndarray, xi: np.ndarray, qdot: np.ndarray) -> float:
        if self._is_fat(J):
            return float(0.5 * qdot @ self.joint_weight(J.shape[1]) @ qdot)
        r = J @ qdot - xi
        return float(0.5 * r @ r)

    def gradient(self, J: np.ndarray, xi: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        if self._is_fat(J):
            return cast(np.ndarray, self.joint_weight(J.shape[1]) @ qdot)
        return cast(np.ndarray, J.T @ (J @ qdot - xi))

    def closed_form_restricted(
        self, J: np.ndarray, xi: np.ndarray, free: np.ndarray, x_fixed: np.ndarray
    ) -> np.ndarray:
        if not self._is_fat(J):
            # min ½‖J_F x_F − (ξ − J_B x_B)‖²: the left inverse of J_F, whatever W is.
            out = np.empty(J.shape[1])
            out[~free] = x_fixed
            r = xi - J[:, ~free] @ x_fixed
            out[free] = np.linalg.lstsq(J[:, free], r, rcond=None)[0]
            return out
        return restricted_by_substitution(
            J, xi, free, x_fixed, self.W,
            lambda J_f, xi_f, W_ff: Weighted(W=W_ff, rcond=0.0).closed_form(J_f, xi_f))

    def has_joint_weight(self) -> bool:
        return self.W is not None

    def condition_bound(self, J: np.ndarray) -> float:
        """cond(J)² for a square/tall J (P = JᵀJ); cond(J)·cond(W) for the fat KKT system."""
        s = singular_values(J)
        if s[-1] == 0.0:
            return np.inf
        c = float(s[0] / s[-1])
        if J.shape[0] >= J.shape[1]:
            return c * c
        if self.W is None:
            return c
        lo, hi = extreme_eigenvalues(self.W)
        return c * hi / lo

    def condition_bound_batch(self, J: np.ndarray) -> np.ndarray:
        """:meth:`condition_bound` over a stack J (K×m×n, body or spatial) → (K,) from one
        batched SVD: cond(J_k)² (square/tall), cond(J_k)·cond(W) (fat; cond(J_k) for W = I)."""
        if overrides(self, "condition_bound", Weighted) or not min(J.shape):
            return super().condition_bound_batch(J)
        s = singular_values(J)
        singular = s[:, -1] == 0.0
        c = s[:, 0] / np.where(singular, 1.0, s[:, -1])
        c[singular] = np.inf
        if J.shape[1] >= J.shape[2]:
            return cast(np.ndarray, c * c)
        if self.W is None:
            return c
        lo, hi = extreme_eigenvalues(self.W)
        return cast(np.ndarray, c * hi / lo)

    @staticmethod
    def inverse_kind(J: np.ndarray) -> str:
        """``"right"`` for fat J (n_task < n), ``"inverse"`` for square, ``"left"`` for tall."""
        m, n = J.shape
        return "right" if m < n else ("inverse" if m == n else "left")


@dataclass(frozen=True, repr=False)
class MoorePenrose(Weighted):
    r"""Moore–Penrose pseudo-inverse: the weighted inverse with W = I.

    * fat J (n_task < n): min ½‖θ̇‖² s.t. Jθ̇ = ξ ↔ θ̇ = Jᵀ(JJᵀ)⁻¹ξ (right inverse);
    * tall J: min ½‖Jθ̇ − ξ‖² ↔ θ̇ = (JᵀJ)⁻¹Jᵀξ (left inverse);
    * square J: θ̇ = J⁻¹ξ.

    Args:
        rcond: Relative threshold: when σ_min(J) < rcond·σ_max(J), :meth:`validate` raises
            :class:`SingularJacobianError` carrying σ_min and the condition number.
    """

    W: None = field(default=None, init=False, compare=False, repr=False)
    rcond: float = DEFAULT_RCOND

    name: ClassVar[str] = "moore_penrose"


__all__ = ["DEFAULT_RCOND", "MoorePenrose", "Weighted"]
