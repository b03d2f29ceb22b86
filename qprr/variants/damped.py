"""Damped variants: DampedWeighted (min ½‖ξ − Jθ̇‖²_{W_x} + ½ρ²θ̇ᵀWθ̇) and Damped (W = I).

The damping enters through one method, :meth:`DampedWeighted.damping` (ρ at a given J), which
the QP, the closed forms (also with joints fixed at their bounds), the gradient and the
condition bound all call: a variant whose ρ depends on J (:class:`qprr.AdaptiveDamped`) is one
override of it and is consistent everywhere.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar, cast

import numpy as np

from qprr.errors import InputError
from qprr.validation import MAX_MAGNITUDE, check_scalar, check_spd, frozen
from qprr.variants.base import QP, Variant, overrides, restricted_by_substitution
from qprr.variants.linalg import (
    add_to_diagonal,
    extreme_eigenvalues,
    identity_or,
    lapack,
    min_norm_solve,
    singular_values,
    spd_solve,
    triangular_solve,
)


def check_rho(rho: float, name: str = "rho") -> float:
    """ρ as a float in [0, 1e150] (ρ² must be a finite float64), else InputError."""
    return check_scalar(rho, name, low=0.0, high=MAX_MAGNITUDE)


def damped_solve_batch(J: np.ndarray, xi: np.ndarray, rho2: np.ndarray) -> np.ndarray:
    """Jᵀ(JJᵀ + ρ_k²I)⁻¹ξ for each problem of a stack J (K×m×n, body or spatial), ξ (K×m, the
    same frame), ρ² (K,), in one batched LU solve (damped least squares, Lynch & Park §6.3)."""
    Jt = np.ascontiguousarray(J.transpose(0, 2, 1))  # (with a transposed view @ is slower)
    A = J @ Jt
    m = A.shape[1]
    A.reshape(len(A), m * m)[:, :: m + 1] += rho2[:, None]  # + ρ_k²I
    return (Jt @ np.linalg.solve(A, xi[..., None]))[..., 0]


@dataclass(frozen=True, repr=False)
class DampedWeighted(Variant):
    r"""Damped weighted least squares.

    min ½‖ξ − Jθ̇‖²_{W_x} + ½ρ²θ̇ᵀWθ̇ ↔ θ̇ = W⁻¹Jᵀ(JW⁻¹Jᵀ + ρ²W_x⁻¹)⁻¹ξ.

    QP: P = JᵀW_xJ + ρ²W, q = −JᵀW_xξ, no equality constraint, so it is feasible under any
    joint limits. In the W-norm the rates are bounded: ‖W^{½}θ̇‖ ≤ ‖ξ‖/(2ρ) when W_x = I.

    Args:
        W: Symmetric positive definite joint weight (n×n, or its diagonal); kept as a frozen copy.
        rho: Damping ρ ≥ 0 (the weight of ‖θ̇‖², squared; mink's ``damping`` is ρ²).
        Wx: Optional SPD task-space weight (m×m, or its diagonal); kept as a frozen copy.
    """

    W: np.ndarray | None = field(default=None, compare=False)
    rho: float = 0.05
    Wx: np.ndarray | None = field(default=None, compare=False)

    name: ClassVar[str] = "damped_weighted"
    #: ρ is the constant ``rho``: :meth:`damping` is not overridden (set per class).
    constant_rho: ClassVar[bool] = True
    # ρ²I per n of the constant ρ, made on first use by qp_into (None: not made for this one)
    _rho2_eye: ClassVar[dict[int, np.ndarray] | None] = None

    def __init_subclass__(cls, **kwargs: object) -> None:
        super().__init_subclass__(**kwargs)
        cls.constant_rho = cls.damping is DampedWeighted.damping

    def __post_init__(self) -> None:
        object.__setattr__(self, "rho", check_rho(self.rho))
        for attr in ("W", "Wx"):
            value = getattr(self, attr)
            if value is not None:
                object.__setattr__(self, attr, check_spd(value, None, attr))
        if self.W is not None:
            object.__setattr__(self, "_W_chol", np.linalg.cholesky(self.W))
        if self.constant_rho:  # (qp_into adds ρ²I in one call)
            object.__setattr__(self, "_rho2_eye", {})

    def damping(self, J: np.ndarray) -> float:
        """ρ at the Jacobian J: the constant ρ here (a subclass may make it depend on J)."""
        return self.rho

    def damping_batch(self, J: np.ndarray) -> np.ndarray:
        """:meth:`damping` over a stack J (K×m×n) → (K,): the constant ρ without a loop unless
        a subclass makes :meth:`damping` depend on J."""
        if self.constant_rho:
            return np.full(len(J), self.rho)
        return np.array([self.damping(Jk) for Jk in J], dtype=np.float64).reshape(len(J))

    def joint_weight(self, n: int) -> np.ndarray:
        if self.W is not None and self.W.shape != (n, n):
            raise InputError("W", f"expected shape ({n}, {n}) for a {n}-joint Jacobian, "
                                  f"got {self.W.shape}.")
        return identity_or(self.W, n)

    def has_joint_weight(self) -> bool:
        return self.W is not None

    def task_weight(self, m: int) -> np.ndarray:
        """Task-space weight W_x (m×m); identity when not given."""
        if self.Wx is not None and self.Wx.shape != (m, m):
            raise InputError("Wx", f"expected shape ({m}, {m}) for a {m}-row Jacobian, "
                                   f"got {self.Wx.shape}.")
        return identity_or(self.Wx, m)

    def validate(self, J: np.ndarray) -> None:
        if self.W is not None:
            self.joint_weight(J.shape[1])
        if self.Wx is not None:
            self.task_weight(J.shape[0])

    def qp(self, J: np.ndarray, xi: np.ndarray) -> QP:
        """P = JᵀW_xJ + ρ²W, q = −JᵀW_xξ (normal equations of the damped objective)."""
        n = J.shape[1]
        P, q = np.empty((n, n)), np.empty(n)
        # (qp_into where a subclass changes it, as AdaptiveDamped adds its rows at ρ = 0)
        if overrides(self, "qp_into", DampedWeighted):
            return self.qp_into(J, xi, P, q)
        return self._qp_into(J, xi, P, q)

    def qp_into(self, J: np.ndarray, xi: np.ndarray, P: np.ndarray, q: np.ndarray) -> QP:
        """:meth:`qp` written into given buffers P (n×n, C-ordered) and q (n,); a subclass
        with a :meth:`qp` of its own (:attr:`own_qp`) gets that one written into them."""
        if self.own_qp:
            return Variant.qp_into(self, J, xi, P, q)
        return self._qp_into(J, xi, P, q)

    def _qp_into(self, J: np.ndarray, xi: np.ndarray, P: np.ndarray, q: np.ndarray) -> QP:
        """The damped QP itself, into the buffers (:meth:`qp` of this class)."""
        JtWx = J.T if self.Wx is None else J.T.dot(self.task_weight(J.shape[0]))
        JtWx.dot(J, out=P)  # (the method: np.dot's dispatch costs more than the product)
        rho = self.rho if self.constant_rho else self.damping(J)
        eyes = self._rho2_eye
        if self.W is not None:
            P += rho * rho * self.joint_weight(J.shape[1])
        elif eyes is not None:  # the constant ρ's ρ²I, kept: one add, cheaper than a strided one
            eye = eyes.get(P.shape[0])
            if eye is None:
                eye = eyes[P.shape[0]] = frozen(rho * rho * np.eye(P.shape[0]))
            np.add(P, eye, out=P)
        else:
            add_to_diagonal(P, rho * rho)
        JtWx.dot(xi, out=q)
        np.negative(q, out=q)
        return QP(P, q)

    def closed_form(self, J: np.ndarray, xi: np.ndarray) -> np.ndarray:
        """W⁻¹Jᵀ(JW⁻¹Jᵀ + ρ²W_x⁻¹)⁻¹ξ (damped least squares, Lynch & Park §6.3; Wampler 1986)."""
        return self._closed_form(J, xi, self.damping(J), self.W, getattr(self, "_W_chol", None))

    def _closed_form(self, J: np.ndarray, xi: np.ndarray, rho: float, W: np.ndarray | None,
                     W_chol: np.ndarray | None) -> np.ndarray:
        """The closed form for a given ρ and joint weight (W and its Cholesky factor)."""
        m, n = J.shape
        if n == 0:  # every joint fixed (a free-joint subproblem of the cross-check)
            return np.zeros(0)
        if rho == 0.0:
            return self._undamped(J, xi, W, W_chol)
        if rho * rho < 1e-6 * float(np.vdot(J, J)):  # (‖J‖_F²)
            return self._stacked(J, xi, rho, W, W_chol)
        if W is None:
            WinvJt = J.T
        else:
            if W.shape != (n, n):
                raise InputError("W", f"expected shape ({n}, {n}), got {W.shape}.")
            if W_chol is None:
                W_chol = np.linalg.cholesky(W)
            WinvJt = lapack().dpotrs(W_chol, J.T, lower=1)[0]
        A = J.dot(WinvJt)
        if self.Wx is None:
            add_to_diagonal(A, rho**2)
        else:
            A += rho**2 * np.linalg.inv(self.task_weight(m))
        return cast(np.ndarray, WinvJt.dot(spd_solve(A, xi)))

    def _stacked(self, J: np.ndarray, xi: np.ndarray, rho: float, W: np.ndarray | None,
                 W_chol: np.ndarray | None) -> np.ndarray:
        """The damped minimizer as the least squares min ‖[L_xᵀJL⁻ᵀ; ρI] y − [L_xᵀξ; 0]‖,
        θ̇ = L⁻ᵀy (W = LLᵀ, W_x = L_xL_xᵀ), by SVD: for ρ² < 1e-6‖J‖_F², where Jᵀ(JJᵀ + ρ²I)⁻¹ξ
        loses digits to cancellation along the directions J nearly annihilates."""
        m, n = J.shape
        A, b = J, xi
        if self.Wx is not None:
            Lx = np.linalg.cholesky(self.task_weight(m))
            A, b = Lx.T @ J, Lx.T @ xi
        L = None
        if W is not None:
            L = np.linalg.cholesky(W) if W_chol is None else W_chol
            A = triangular_solve(L, A.T).T  # A L⁻ᵀ
        stacked = np.vstack([A, rho * np.eye(n)])
        y = np.linalg.lstsq(stacked, np.concatenate([b, np.zeros(n)]), rcond=None)[0]
        return y if L is None else triangular_solve(L, y, trans=1)

    def _undamped(self, J: np.ndarray, xi: np.ndarray, W: np.ndarray | None,
                  W_chol: np.ndarray | None) -> np.ndarray:
        """The ρ = 0 limit through Householder QR (dgels), never the normal equations: square
        or tall J, the (W_x-weighted) least squares min ‖L_xᵀ(Jθ̇ − ξ)‖ (W_x = L_xL_xᵀ); fat J,
        the W-least-norm solution L⁻ᵀ J̃⁺ξ with J̃ = JL⁻ᵀ, W = LLᵀ (W_x plays no part there)."""
        m, n = J.shape
        if m >= n:
            if self.Wx is None:
                return min_norm_solve(J, xi)
            L = np.linalg.cholesky(self.task_weight(m))
            return min_norm_solve(L.T @ J, L.T @ xi)
        if W is None:
            return min_norm_solve(J, xi)
        L = np.linalg.cholesky(W) if W_chol is None else W_chol
        Jt = triangular_solve(L, J.T)  # J̃ᵀ = L⁻¹Jᵀ
        return triangular_solve(L, min_norm_solve(Jt.T, xi), trans=1)

    def closed_form_batch(self, J: np.ndarray, xi: np.ndarray) -> np.ndarray:
        """Jᵀ(JJᵀ + ρ_k²I)⁻¹ξ over a stack J (K×m×n), ξ (K×m) in one batched solve (W = I,
        W_x = I, ρ_k > 0; otherwise one :meth:`closed_form` per problem)."""
        if self.W is not None or self.Wx is not None or not len(J):
            return super().closed_form_batch(J, xi)
        rho = self.damping_batch(J)
        if (rho == 0.0).any():
            return super().closed_form_batch(J, xi)
        return damped_solve_batch(J, xi, rho**2)

    def closed_form_restricted(self, J: np.ndarray, xi: np.ndarray, free: np.ndarray,
                               x_fixed: np.ndarray) -> np.ndarray:
        """The closed form on the free joints, with the ρ of the full J (the same objective)."""
        rho = self.damping(J)
        return restricted_by_substitution(
            J, xi, free, x_fixed, self.W,
            lambda J_f, xi_f, W_ff: self._closed_form(J_f, xi_f, rho, W_ff, None))

    def closed_form_restricted_batch(self, J: np.ndarray, xi: np.ndarray, free: np.ndarray,
                                     x_fixed: np.ndarray) -> np.ndarray:
        """K problems sharing one free mask (J K×m×n body or spatial, ξ K×m in the same frame,
        free (n,), x_fixed K×n_B), by the substitution ξ'' = ξ − J_B x_B of
        :func:`~qprr.variants.base.restricted_by_substitution` and
        x_F = J_Fᵀ(J_FJ_Fᵀ + ρ_k²I)⁻¹ξ'' (Lynch & Park §6.3 on the free joints, ρ_k that of the
        full J_k) in one batched solve (W = I, W_x = I). A row whose one-problem form takes
        another branch (ρ_k = 0; ρ_k² < 1e-6‖J_F‖_F², the SVD of :meth:`_stacked`), and every
        row when W or W_x is given, gets :meth:`closed_form_restricted`."""
        if (self.W is not None or self.Wx is not None or not len(J)
                or overrides(self, "closed_form_restricted", DampedWeighted)
                or overrides(self, "_closed_form", DampedWeighted)):
            return super().closed_form_restricted_batch(J, xi, free, x_fixed)
        fixed = ~free
        out = np.empty((len(J), J.shape[2]))
        out[:, fixed] = x_fixed
        J_f = J[:, :, free]
        if not J_f.shape[2]:  # every joint fixed
            return out
        xi_r = xi - (J[:, :, fixed] @ x_fixed[..., None])[..., 0]  # ξ'' = ξ − J_B x_B
        rho2 = self.damping_batch(J) ** 2
        # (the branch test of _closed_form, on J_F; a NaN ρ² takes the main branch there too)
        together = (rho2 > 0.0) & ~(rho2 < 1e-6 * np.einsum("kij,kij->k", J_f, J_f))
        if together.all():
            out[:, free] = damped_solve_batch(J_f, xi_r, rho2)
            return out
        for k in np.flatnonzero(~together):
            out[k] = self.closed_form_restricted(J[k], xi[k], free, x_fixed[k])
        if together.any():
            out[np.ix_(together, free)] = damped_solve_batch(J_f[together], xi_r[together],
                                                             rho2[together])
        return out

    def gradient(self, J: np.ndarray, xi: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        """∇ = −JᵀW_x(ξ − Jθ̇) + ρ²Wθ̇ (the QP's Pθ̇ + q)."""
        r = J @ qdot - xi
        if self.Wx is not None:
            r = self.task_weight(J.shape[0]) @ r
        reg = qdot if self.W is None else self.joint_weight(J.shape[1]) @ qdot
        return cast(np.ndarray, J.T @ r + self.damping(J) ** 2 * reg)

    def gradient_batch(self, J: np.ndarray, xi: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        """∇ = Jᵀ(Jθ̇ − ξ) + ρ_k²θ̇ over a stack (W = I, W_x = I; otherwise per problem)."""
        if self.W is not None or self.Wx is not None:
            return super().gradient_batch(J, xi, qdot)
        r = np.einsum("kij,kj->ki", J, qdot) - xi
        rho2 = self.damping_batch(J) ** 2
        return cast(np.ndarray, np.einsum("kij,ki->kj", J, r) + rho2[:, None] * qdot)

    def gradient_pair_batch(self, J: np.ndarray, xi: np.ndarray, qdot: np.ndarray
                            ) -> tuple[np.ndarray, np.ndarray]:
        """(∇f(θ̇), ∇f(0)) = (Jᵀ(Jθ̇ − ξ) + ρ_k²θ̇, −Jᵀξ) over a stack (the QP's Pθ̇ + q and q;
        W = I, W_x = I, else two :meth:`gradient_batch` calls): both Jᵀ products in one
        matmul, Jᵀ[Jθ̇ − ξ, −ξ]."""
        if (self.W is not None or self.Wx is not None
                or overrides(self, "gradient_batch", DampedWeighted)):
            return super().gradient_pair_batch(J, xi, qdot)
        K, m = xi.shape
        rhs = np.empty((K, m, 2))
        np.matmul(J, qdot[..., None], out=rhs[..., :1])
        rhs[..., 0] -= xi
        np.negative(xi, out=rhs[..., 1])
        G = np.matmul(J.transpose(0, 2, 1), rhs)  # (K×n×2)
        rho2 = self.rho**2 if self.constant_rho else self.damping_batch(J)[:, None] ** 2
        return G[..., 0] + rho2 * qdot, G[..., 1]

    def objective(self, J: np.ndarray, xi: np.ndarray, qdot: np.ndarray) -> float:
        r = xi - J @ qdot
        Wx = self.task_weight(J.shape[0])
        W = self.joint_weight(J.shape[1])
        return float(0.5 * r @ Wx @ r + 0.5 * self.damping(J) ** 2 * qdot @ W @ qdot)

    def strictly_convex(self, J: np.ndarray) -> bool:
        if self.damping(J) > 0.0:
            return True
        return cast(bool, J.shape[0] >= J.shape[1] and singular_values(J)[-1] > 0.0)

    def strictly_convex_batch(self, J: np.ndarray) -> np.ndarray:
        """:meth:`strictly_convex` over a stack J (K×m×n, body or spatial) → (K,): True where
        ρ_k > 0 (P ⪰ ρ_k²W is positive definite), the one-problem test elsewhere."""
        if overrides(self, "strictly_convex", DampedWeighted):
            return super().strictly_convex_batch(J)
        if self.rho > 0.0 and self.constant_rho:
            return np.ones(len(J), dtype=bool)
        out = self.damping_batch(J) > 0.0
        for k in np.flatnonzero(~out):
            out[k] = self.strictly_convex(J[k])
        return out

    def condition_bound(self, J: np.ndarray) -> float:
        """cond(P) ≤ (‖J‖_F² λ_max(W_x) + ρ² λ_max(W)) / (ρ² λ_min(W)) for P = JᵀW_xJ + ρ²W
        (ρ = 0: cond(JᵀW_xJ), infinite when J has not full column rank)."""
        rho2 = self.damping(J) ** 2
        if rho2 == 0.0:
            return super().condition_bound(J)
        lw = (1.0, 1.0) if self.W is None else extreme_eigenvalues(self.W)
        lx = 1.0 if self.Wx is None else extreme_eigenvalues(self.Wx)[1]
        return float((np.einsum("ij,ij->", J, J) * lx + rho2 * lw[1]) / (rho2 * lw[0]))

    def condition_bound_batch(self, J: np.ndarray) -> np.ndarray:
        """cond(P_k) ≤ (‖J_k‖_F² λ_max(W_x) + ρ_k² λ_max(W)) / (ρ_k² λ_min(W)) over a stack
        J (K×m×n, body or spatial) → (K,), vectorised (the bound of :meth:`condition_bound`);
        one :meth:`condition_bound` per problem when some ρ_k = 0."""
        if overrides(self, "condition_bound", DampedWeighted):
            return super().condition_bound_batch(J)
        rho2: float | np.ndarray = self.rho**2
        if not self.constant_rho:
            rho2 = self.damping_batch(J) ** 2
            if not rho2.all():  # (some ρ_k = 0)
                return super().condition_bound_batch(J)
        elif rho2 == 0.0:
            return super().condition_bound_batch(J)
        frob2 = np.add.reduce(np.square(J).reshape(len(J), J.shape[1] * J.shape[2]),
                              axis=1)  # ‖J_k‖_F²
        if self.W is None and self.Wx is None:  # (the λ's are 1)
            return cast(np.ndarray, (frob2 + rho2) / rho2)
        lw = (1.0, 1.0) if self.W is None else extreme_eigenvalues(self.W)
        lx = 1.0 if self.Wx is None else extreme_eigenvalues(self.Wx)[1]
        return cast(np.ndarray, (frob2 * lx + rho2 * lw[1]) / (rho2 * lw[0]))

    def rate_bound(self, xi_norm: float) -> float:
        """‖ξ‖/(2ρ): bound on ‖W^{½}θ̇‖ for W_x = I, from σ/(σ² + ρ²) ≤ 1/(2ρ)."""
        return np.inf if self.rho == 0.0 else xi_norm / (2.0 * self.rho)


@dataclass(frozen=True, repr=False)
class Damped(DampedWeighted):
    r"""Damped least squares (Levenberg–Marquardt): the damped-weighted inverse with W = I.

    min ½‖ξ − Jθ̇‖² + ½ρ²‖θ̇‖² ↔ θ̇ = Jᵀ(JJᵀ + ρ²I)⁻¹ξ. Its singular values σ/(σ² + ρ²) never
    exceed 1/(2ρ), so ‖θ̇‖ ≤ ‖ξ‖/(2ρ) at any configuration, singular or not.

    Args:
        rho: Damping ρ ≥ 0.
        Wx: Optional SPD task-space weight, as in KDL's weighted damped least squares.
    """

    W: None = field(default=None, init=False, compare=False, repr=False)
    rho: float = 0.05
    Wx: np.ndarray | None = field(default=None, compare=False)

    name: ClassVar[str] = "damped"


__all__ = ["Damped", "DampedWeighted", "check_rho"]
