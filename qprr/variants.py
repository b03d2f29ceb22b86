r"""Each pseudo-inverse as the least-squares problem it solves: objective, QP and closed form.

A variant knows three things about the joint rates θ̇ = J^† ξ it defines:

1. its least-squares objective (:meth:`Variant.objective`),
2. the QP that poses it, ½θ̇ᵀPθ̇ + qᵀθ̇ (s.t. Aθ̇ = b for the equality-constrained ones)
   (:meth:`Variant.qp`),
3. its closed form (:meth:`Variant.closed_form`).

J may be any 6×n (or m×n) Jacobian, body or spatial, as long as ξ is expressed in the same frame.

========================  ===========================================  ==========================
variant                   objective                                    closed form
========================  ===========================================  ==========================
MoorePenrose, fat J       min ½‖θ̇‖² s.t. Jθ̇ = ξ                        Jᵀ(JJᵀ)⁻¹ξ
MoorePenrose, tall J      min ½‖Jθ̇ − ξ‖²                              (JᵀJ)⁻¹Jᵀξ
MoorePenrose, square J    Jθ̇ = ξ                                      J⁻¹ξ
Damped(ρ)                 min ½‖ξ − Jθ̇‖² + ½ρ²‖θ̇‖²                    Jᵀ(JJᵀ + ρ²I)⁻¹ξ
Weighted(W)               min ½θ̇ᵀWθ̇ s.t. Jθ̇ = ξ                        W⁻¹Jᵀ(JW⁻¹Jᵀ)⁻¹ξ
DampedWeighted(W, ρ)      min ½‖ξ − Jθ̇‖² + ½ρ²θ̇ᵀWθ̇                   W⁻¹Jᵀ(JW⁻¹Jᵀ + ρ²I)⁻¹ξ
========================  ===========================================  ==========================

The damped variants accept a task-space weight W_x (KDL's weighted damped least squares): the
residual becomes ‖ξ − Jθ̇‖²_{W_x} and the closed form W⁻¹Jᵀ(JW⁻¹Jᵀ + ρ²W_x⁻¹)⁻¹ξ.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from scipy.linalg import lapack

from qprr.errors import InputError, SingularJacobianError

#: Default relative singular-value threshold of :class:`MoorePenrose` and :class:`Weighted`.
DEFAULT_RCOND = 1e-6


@dataclass(frozen=True)
class QP:
    """A quadratic program min ½xᵀPx + qᵀx s.t. Ax = b (A and b None when unconstrained)."""

    P: np.ndarray
    q: np.ndarray
    A: np.ndarray | None = None
    b: np.ndarray | None = None


def check_spd(W: np.ndarray | None, n: int, name: str) -> np.ndarray | None:
    """Return W as a symmetric positive definite float64 (n×n) matrix, or raise InputError.

    A vector of length n is read as the diagonal of W.
    """
    if W is None:
        return None
    W = np.asarray(W, dtype=np.float64)
    if W.ndim == 1:
        W = np.diag(W)
    if W.shape != (n, n):
        raise InputError(name,
                         f"expected shape ({n}, {n}) (or ({n},) for a diagonal), got {W.shape}.")
    if not np.all(np.isfinite(W)):
        raise InputError(name, "contains NaN or inf.")
    if not np.allclose(W, W.T, rtol=1e-10, atol=1e-12):
        raise InputError(name, "is not symmetric; pass (W + Wᵀ)/2 if that is what you mean.")
    try:
        np.linalg.cholesky(W)
    except np.linalg.LinAlgError:
        eig = float(np.linalg.eigvalsh(W).min())
        raise InputError(
            name, f"is not positive definite (smallest eigenvalue {eig:.3e}); weights must be SPD."
        ) from None
    return W


def _check_rho(rho: float) -> float:
    rho = float(rho)
    if not np.isfinite(rho) or rho < 0.0:
        raise InputError("rho", f"damping must be finite and ≥ 0, got {rho}.")
    return rho


def _weight(W: np.ndarray | None, n: int) -> np.ndarray:
    return np.eye(n) if W is None else W


def _add_to_diagonal(A: np.ndarray, value: float) -> None:
    """A += value·I in place (A square and C-contiguous, as the products here are)."""
    A.ravel()[:: A.shape[0] + 1] += value


def _spd_solve(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """A⁻¹b for a symmetric A, by Cholesky (LAPACK dposv) when A is positive definite, else by
    LU (np.linalg.solve, which raises LinAlgError when A is singular)."""
    _, x, info = lapack.dposv(A, b)
    return x if info == 0 else np.linalg.solve(A, b)


def _min_norm_solve(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Householder QR/LQ least squares (LAPACK dgels) of a full-rank A (m×n): the minimum-norm
    solution of Ax = b when m < n, the least-squares solution of min ‖Ax − b‖ when m ≥ n.
    Round-off grows with cond(A), not cond(A)² as through the normal equations.

    Raises:
        np.linalg.LinAlgError: A is rank deficient (an exactly zero diagonal of R).
    """
    m, n = A.shape
    rhs = np.zeros(max(m, n))
    rhs[:m] = b
    _, x, info = lapack.dgels(A, rhs)
    if info != 0:
        raise np.linalg.LinAlgError(f"rank-deficient matrix in least squares (dgels info {info})")
    return x[:n]


def _triangular_solve(L: np.ndarray, b: np.ndarray, trans: int = 0) -> np.ndarray:
    """L⁻¹b (trans=0) or L⁻ᵀb (trans=1) for a lower-triangular L (LAPACK dtrtrs)."""
    x, info = lapack.dtrtrs(L, b, lower=1, trans=trans)
    if info != 0:
        raise np.linalg.LinAlgError(f"singular triangular factor (dtrtrs info {info})")
    return x


@dataclass(frozen=True)
class Variant:
    """Base class of the pseudo-inverse variants (immutable).

    Subclasses define :meth:`qp` and :meth:`closed_form`; :meth:`closed_form_restricted` and
    :meth:`gradient` serve the cross-check in :func:`qprr.solve`.
    """

    #: True when the QP has the equality constraint Jθ̇ = ξ.
    equality_constrained: ClassVar[bool] = False
    name: ClassVar[str] = "variant"

    def joint_weight(self, n: int) -> np.ndarray:
        """Joint-space weight W (n×n) of the objective; identity for unweighted variants."""
        return np.eye(n)

    def validate(self, J: np.ndarray) -> None:
        """Check that the variant applies to J (rank, weight sizes); raise a QprrError if not."""

    def qp(self, J: np.ndarray, xi: np.ndarray) -> QP:
        """The QP whose minimizer is this variant's θ̇ = J^† ξ."""
        raise NotImplementedError

    def closed_form(self, J: np.ndarray, xi: np.ndarray) -> np.ndarray:
        """The textbook closed form J^† ξ."""
        raise NotImplementedError

    def closed_form_batch(self, J: np.ndarray, xi: np.ndarray) -> np.ndarray:
        """:meth:`closed_form` for a stack of problems: J (K×m×n), ξ (K×m) → θ̇ (K×n).

        The base class loops; the damped variants without weights vectorize it.
        """
        out = np.empty((J.shape[0], J.shape[2]))
        for k in range(J.shape[0]):
            out[k] = self.closed_form(J[k], xi[k])
        return out

    def objective(self, J: np.ndarray, xi: np.ndarray, qdot: np.ndarray) -> float:
        """Value of the least-squares objective at θ̇ (constant terms included)."""
        raise NotImplementedError

    def gradient(self, J: np.ndarray, xi: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        """Gradient Pθ̇ + q of the QP's objective at θ̇."""
        qp = self.qp(J, xi)
        return qp.P @ qdot + qp.q

    def gradient_batch(self, J: np.ndarray, xi: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        """:meth:`gradient` over a stack: J (K×m×n), ξ (K×m), θ̇ (K×n) → (K×n)."""
        return np.array([self.gradient(J[k], xi[k], qdot[k]) for k in range(len(qdot))])

    def closed_form_restricted(
        self, J: np.ndarray, xi: np.ndarray, free: np.ndarray, x_fixed: np.ndarray
    ) -> np.ndarray:
        r"""Closed form of the same objective with the joints not in ``free`` fixed.

        With x_B fixed and W split in blocks, substituting y = x_F + W_FF⁻¹W_FB x_B turns the
        problem on the free joints into the same variant for (J_F, ξ'', W_FF) with
        ξ'' = ξ − J_B x_B + J_F W_FF⁻¹ W_FB x_B, so x_F = J_F^† ξ'' − W_FF⁻¹ W_FB x_B.

        Args:
            J: Jacobian (m×n).
            xi: Twist (m,).
            free: Boolean mask (n,) of the free joints.
            x_fixed: Values of the fixed joints (length n − free.sum()).

        Returns:
            The full θ̇ (n,) with fixed joints at ``x_fixed``.
        """
        n = J.shape[1]
        fixed = ~free
        out = np.empty(n)
        out[fixed] = x_fixed
        xi_r = xi - J[:, fixed] @ x_fixed
        if getattr(self, "W", None) is None:
            # W = I: no coupling between free and fixed joints, W_FF = I, the same variant.
            out[free] = self.closed_form(J[:, free], xi_r)
            return out
        W = self.joint_weight(n)
        c = W[np.ix_(free, fixed)] @ x_fixed
        W_ff = W[np.ix_(free, free)]
        shift = np.linalg.solve(W_ff, c) if c.size and np.any(c) else np.zeros(int(free.sum()))
        J_f = J[:, free]
        out[free] = self._restricted(W_ff).closed_form(J_f, xi_r + J_f @ shift) - shift
        return out

    def _restricted(self, W_ff: np.ndarray) -> Variant:
        """The same variant with joint weight W_FF (for the free-joint subproblem)."""
        raise NotImplementedError

    def strictly_convex(self, J: np.ndarray) -> bool:
        """True when the minimizer is unique, so QP and closed form must agree in θ̇ itself."""
        return True

    def condition_bound(self, J: np.ndarray) -> float:
        """An upper bound on cond(P) of the QP (1 when unknown); scales the cross-check."""
        return 1.0


def _extreme_eigenvalues(W: np.ndarray) -> tuple[float, float]:
    """(λ_min, λ_max) of a symmetric matrix."""
    e = np.linalg.eigvalsh(W)
    return float(e[0]), float(e[-1])


def _sigma(J: np.ndarray) -> np.ndarray:
    return np.linalg.svd(J, compute_uv=False)


def _rank_check(J: np.ndarray, rcond: float) -> None:
    """Raise SingularJacobianError when σ_min/σ_max < rcond (σ_min over min(m, n) values)."""
    s = _sigma(J)
    s_max = s[0] if s.size else 0.0
    s_min = s[-1] if s.size else 0.0
    if s_max == 0.0 or s_min < rcond * s_max:
        cond = np.inf if s_min == 0.0 else s_max / s_min
        raise SingularJacobianError(s_min, cond, rcond)


@dataclass(frozen=True)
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
            W = np.asarray(self.W, dtype=np.float64)
            n = W.shape[0] if W.ndim >= 1 else 0
            object.__setattr__(self, "W", check_spd(W, n, "W"))
            object.__setattr__(self, "_W_chol", np.linalg.cholesky(self.W))
        if not (np.isfinite(self.rcond) and self.rcond >= 0.0):
            raise InputError("rcond", f"must be finite and ≥ 0, got {self.rcond}.")

    def joint_weight(self, n: int) -> np.ndarray:
        if self.W is not None and self.W.shape != (n, n):
            raise InputError("W", f"expected shape ({n}, {n}) for a {n}-joint Jacobian, "
                                  f"got {self.W.shape}.")
        return _weight(self.W, n)

    def _is_fat(self, J: np.ndarray) -> bool:
        return J.shape[0] < J.shape[1]

    def validate(self, J: np.ndarray) -> None:
        if self.W is not None:
            self.joint_weight(J.shape[1])
        _rank_check(J, self.rcond)

    def qp(self, J: np.ndarray, xi: np.ndarray) -> QP:
        """Fat J: P = W, q = 0, A = J, b = ξ. Square/tall J: P = JᵀJ, q = −Jᵀξ."""
        if self._is_fat(J):
            return QP(P=self.joint_weight(J.shape[1]), q=np.zeros(J.shape[1]), A=J, b=xi)
        return QP(P=J.T @ J, q=-J.T @ xi)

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
            L = self._W_chol
            Jt = _triangular_solve(L, J.T)  # J̃ᵀ = L⁻¹Jᵀ
            return _triangular_solve(L, _min_norm_solve(Jt.T, xi), trans=1)
        if m == n:
            return np.linalg.solve(J, xi)
        return _min_norm_solve(J, xi)  # fat: Jᵀ(JJᵀ)⁻¹ξ; tall: (JᵀJ)⁻¹Jᵀξ

    def objective(self, J: np.ndarray, xi: np.ndarray, qdot: np.ndarray) -> float:
        if self._is_fat(J):
            return float(0.5 * qdot @ self.joint_weight(J.shape[1]) @ qdot)
        r = J @ qdot - xi
        return float(0.5 * r @ r)

    def gradient(self, J: np.ndarray, xi: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        if self._is_fat(J):
            return self.joint_weight(J.shape[1]) @ qdot
        return J.T @ (J @ qdot - xi)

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
        return super().closed_form_restricted(J, xi, free, x_fixed)

    def _restricted(self, W_ff: np.ndarray) -> Variant:
        return Weighted(W=W_ff, rcond=0.0)

    def condition_bound(self, J: np.ndarray) -> float:
        """cond(J)² for a square/tall J (P = JᵀJ); cond(J)·cond(W) for the fat KKT system."""
        s = _sigma(J)
        if s[-1] == 0.0:
            return np.inf
        c = float(s[0] / s[-1])
        if J.shape[0] >= J.shape[1]:
            return c * c
        if self.W is None:
            return c
        lo, hi = _extreme_eigenvalues(self.W)
        return c * hi / lo

    @staticmethod
    def inverse_kind(J: np.ndarray) -> str:
        """``"right"`` for fat J (n_task < n), ``"inverse"`` for square, ``"left"`` for tall."""
        m, n = J.shape
        return "right" if m < n else ("inverse" if m == n else "left")


@dataclass(frozen=True)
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

    def _restricted(self, W_ff: np.ndarray) -> Variant:
        return MoorePenrose(rcond=0.0)


@dataclass(frozen=True)
class DampedWeighted(Variant):
    r"""Damped weighted least squares.

    min ½‖ξ − Jθ̇‖²_{W_x} + ½ρ²θ̇ᵀWθ̇ ↔ θ̇ = W⁻¹Jᵀ(JW⁻¹Jᵀ + ρ²W_x⁻¹)⁻¹ξ.

    QP: P = JᵀW_xJ + ρ²W, q = −JᵀW_xξ, no equality constraint, so it is feasible under any
    joint limits. In the W-norm the rates are bounded: ‖W^{½}θ̇‖ ≤ ‖ξ‖/(2ρ) when W_x = I.

    Args:
        W: Symmetric positive definite joint weight (n×n, or its diagonal).
        rho: Damping ρ ≥ 0 (the weight of ‖θ̇‖², squared; mink's ``damping`` is ρ²).
        Wx: Optional SPD task-space weight (m×m, or its diagonal).
    """

    W: np.ndarray | None = field(default=None, compare=False)
    rho: float = 0.05
    Wx: np.ndarray | None = field(default=None, compare=False)

    name: ClassVar[str] = "damped_weighted"

    def __post_init__(self) -> None:
        object.__setattr__(self, "rho", _check_rho(self.rho))
        for attr in ("W", "Wx"):
            val = getattr(self, attr)
            if val is not None:
                a = np.asarray(val, dtype=np.float64)
                object.__setattr__(self, attr, check_spd(a, a.shape[0] if a.ndim else 0, attr))
        if self.W is not None:
            object.__setattr__(self, "_W_chol", np.linalg.cholesky(self.W))

    def joint_weight(self, n: int) -> np.ndarray:
        if self.W is not None and self.W.shape != (n, n):
            raise InputError("W", f"expected shape ({n}, {n}) for a {n}-joint Jacobian, "
                                  f"got {self.W.shape}.")
        return _weight(self.W, n)

    def task_weight(self, m: int) -> np.ndarray:
        """Task-space weight W_x (m×m); identity when not given."""
        if self.Wx is not None and self.Wx.shape != (m, m):
            raise InputError("Wx", f"expected shape ({m}, {m}) for a {m}-row Jacobian, "
                                   f"got {self.Wx.shape}.")
        return _weight(self.Wx, m)

    def validate(self, J: np.ndarray) -> None:
        if self.W is not None:
            self.joint_weight(J.shape[1])
        if self.Wx is not None:
            self.task_weight(J.shape[0])

    def qp(self, J: np.ndarray, xi: np.ndarray) -> QP:
        """P = JᵀW_xJ + ρ²W, q = −JᵀW_xξ (normal equations of the damped objective)."""
        n = J.shape[1]
        P, q = np.empty((n, n)), np.empty(n)
        self.qp_into(J, xi, P, q)
        return QP(P=P, q=q)

    def qp_into(self, J: np.ndarray, xi: np.ndarray, P: np.ndarray, q: np.ndarray) -> None:
        """:meth:`qp` written into given buffers P (n×n, C-ordered) and q (n,): for loops that
        keep them (this QP has no equality rows)."""
        JtWx = J.T if self.Wx is None else J.T.dot(self.task_weight(J.shape[0]))
        np.dot(JtWx, J, out=P)
        np.add(P, self._damping(J.shape[1]), out=P)
        np.dot(JtWx, xi, out=q)
        np.negative(q, out=q)

    def _damping(self, n: int) -> np.ndarray:
        """ρ²W (n×n), computed once per n (the variant is immutable)."""
        cache = self.__dict__.setdefault("_damping_cache", {})
        D = cache.get(n)
        if D is None:
            D = cache[n] = self.rho**2 * self.joint_weight(n)
        return D

    def closed_form(self, J: np.ndarray, xi: np.ndarray) -> np.ndarray:
        """W⁻¹Jᵀ(JW⁻¹Jᵀ + ρ²W_x⁻¹)⁻¹ξ (damped least squares, Lynch & Park §6.3; Wampler 1986)."""
        m, n = J.shape
        if n == 0:  # every joint fixed (a free-joint subproblem of the cross-check)
            return np.zeros(0)
        if self.rho == 0.0 and m > n:
            # ρ = 0 on a tall J: the (W_x-weighted) least squares (JᵀW_xJ)⁻¹JᵀW_xξ, where
            # JW⁻¹Jᵀ (m×m, rank ≤ n < m) is singular; with W_x = LLᵀ, min ‖Lᵀ(Jθ̇ − ξ)‖.
            if self.Wx is None:
                return _min_norm_solve(J, xi)
            L = np.linalg.cholesky(self.task_weight(m))
            return _min_norm_solve(L.T @ J, L.T @ xi)
        if self.W is None:
            WinvJt = J.T
        else:
            self.joint_weight(n)  # W must be n×n (raises InputError)
            WinvJt = lapack.dpotrs(self._W_chol, J.T, lower=1)[0]
        A = J.dot(WinvJt)
        if self.Wx is None:
            _add_to_diagonal(A, self.rho**2)
        else:
            A += self.rho**2 * np.linalg.inv(self.task_weight(m))
        return WinvJt.dot(_spd_solve(A, xi))

    def closed_form_batch(self, J: np.ndarray, xi: np.ndarray) -> np.ndarray:
        """Jᵀ(JJᵀ + ρ²I)⁻¹ξ over a stack J (K×m×n), ξ (K×m) in one batched solve (W = I,
        W_x = I, ρ > 0; otherwise one :meth:`closed_form` per problem)."""
        if self.W is not None or self.Wx is not None or self.rho == 0.0 or not len(J):
            return super().closed_form_batch(J, xi)
        Jt = J.transpose(0, 2, 1)
        A = J @ Jt
        A += self.rho**2 * np.eye(J.shape[1])
        return (Jt @ np.linalg.solve(A, xi[..., None]))[..., 0]

    def gradient_batch(self, J: np.ndarray, xi: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        """∇ = Jᵀ(Jθ̇ − ξ) + ρ²θ̇ over a stack (W = I, W_x = I; otherwise per problem)."""
        if self.W is not None or self.Wx is not None:
            return super().gradient_batch(J, xi, qdot)
        r = np.einsum("kij,kj->ki", J, qdot) - xi
        return np.einsum("kij,ki->kj", J, r) + self.rho**2 * qdot

    def gradient(self, J: np.ndarray, xi: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        """∇ = −JᵀW_x(ξ − Jθ̇) + ρ²Wθ̇ (the QP's Pθ̇ + q)."""
        r = J @ qdot - xi
        if self.Wx is not None:
            r = self.task_weight(J.shape[0]) @ r
        reg = qdot if self.W is None else self.joint_weight(J.shape[1]) @ qdot
        return J.T @ r + self.rho**2 * reg

    def objective(self, J: np.ndarray, xi: np.ndarray, qdot: np.ndarray) -> float:
        r = xi - J @ qdot
        Wx = self.task_weight(J.shape[0])
        W = self.joint_weight(J.shape[1])
        return float(0.5 * r @ Wx @ r + 0.5 * self.rho**2 * qdot @ W @ qdot)

    def _restricted(self, W_ff: np.ndarray) -> Variant:
        return DampedWeighted(W=W_ff, rho=self.rho, Wx=self.Wx)

    def strictly_convex(self, J: np.ndarray) -> bool:
        if self.rho > 0.0:
            return True
        return J.shape[0] >= J.shape[1] and _sigma(J)[-1] > 0.0

    def condition_bound(self, J: np.ndarray) -> float:
        """cond(P) ≤ (‖J‖_F² λ_max(W_x) + ρ² λ_max(W)) / (ρ² λ_min(W)) for P = JᵀW_xJ + ρ²W."""
        if self.rho == 0.0:
            return 1.0
        lw = (1.0, 1.0) if self.W is None else _extreme_eigenvalues(self.W)
        lx = 1.0 if self.Wx is None else _extreme_eigenvalues(self.Wx)[1]
        rho2 = self.rho**2
        return float((np.einsum("ij,ij->", J, J) * lx + rho2 * lw[1]) / (rho2 * lw[0]))

    def rate_bound(self, xi_norm: float) -> float:
        """‖ξ‖/(2ρ): bound on ‖W^{½}θ̇‖ for W_x = I, from σ/(σ² + ρ²) ≤ 1/(2ρ)."""
        return np.inf if self.rho == 0.0 else xi_norm / (2.0 * self.rho)


@dataclass(frozen=True)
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

    def _restricted(self, W_ff: np.ndarray) -> Variant:
        return Damped(rho=self.rho, Wx=self.Wx)


__all__ = [
    "DEFAULT_RCOND",
    "QP",
    "Damped",
    "DampedWeighted",
    "MoorePenrose",
    "Variant",
    "Weighted",
    "check_spd",
]
