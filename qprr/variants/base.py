"""The objective contract: what a pseudo-inverse variant gives the step kernel.

A variant is the least-squares objective that defines θ̇ = J^† ξ. To add one, subclass
:class:`Variant` (a frozen dataclass) and define two methods, each mirroring one equation:

* :meth:`Variant.qp` — the QP ½θ̇ᵀPθ̇ + qᵀθ̇ (s.t. Aθ̇ = b) whose minimizer it is;
* :meth:`Variant.closed_form` — its textbook closed form J^† ξ, the cross-check's reference.

Everything else has a default that is right for any variant: the closed form with some joints
fixed at their bounds (:meth:`Variant.closed_form_restricted`, from the reduced KKT system of
the QP), the gradient, the objective value, the condition bound cond(P) that scales the
check's tolerance; and each of those over a stack of K problems (``*_batch``, the
cross-check's block of a run), which loops over the one-problem method. The shipped variants
override them with cheaper or better-conditioned forms of the same equations, vectorised over
K where that gives the same answer to round-off (:func:`overrides` keeps a subclass that
redefines a one-problem method on its own method). Register a new variant with
:func:`qprr.variants.register` to make it known by name (``qprr compare``, the CLI). The guide
page "Extending qprr" works one through.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, fields
from typing import ClassVar, NamedTuple, cast

import numpy as np

from qprr.variants.linalg import extreme_eigenvalues


class QP(NamedTuple):
    """A quadratic program min ½xᵀPx + qᵀx s.t. Ax = b (A and b None when unconstrained)."""

    P: np.ndarray
    q: np.ndarray
    A: np.ndarray | None = None
    b: np.ndarray | None = None

    def with_rows(self, A: np.ndarray, b: np.ndarray) -> QP:
        """The same objective with the equality rows Aθ̇ = b added below its own (the one place
        where rows are added to a QP: the task hierarchy's J_jθ̇ = J_jθ̇*_j of
        :mod:`qprr.priority`). No rows (A of shape (0, n)) give the QP itself."""
        if not len(A):
            return self
        if self.A is None or self.b is None:
            return QP(self.P, self.q, A, b)
        return QP(self.P, self.q, np.vstack([A, self.A]), np.concatenate([b, self.b]))

    def equilibrated(self) -> QP:
        """The same QP scaled: ½xᵀ(P/α)x + (q/α)ᵀx, α = max|P|, and (A_i/β_i)x = b_i/β_i,
        β_i = max_j |A_ij| (neither changes the minimizer or the feasible set)."""
        alpha = float(np.abs(self.P).max())
        P, q = (self.P / alpha, self.q / alpha) if alpha > 0.0 else (self.P.copy(), self.q.copy())
        if self.A is None or self.b is None:
            return QP(P, q)
        beta = np.abs(self.A).max(axis=1)
        beta[beta == 0.0] = 1.0
        return QP(P, q, self.A / beta[:, None], self.b / beta)


@dataclass(frozen=True, repr=False)
class Variant:
    """Base class of the pseudo-inverse variants (immutable; see the module docstring).

    J is any m×n Jacobian, body (g⁻¹ġ = J^b θ̇) or spatial (ġg⁻¹ = J^s θ̇), with ξ in the same
    frame, ordered (v, ω).
    """

    #: True when the QP has the equality constraint Jθ̇ = ξ (on a fat J).
    equality_constrained: ClassVar[bool] = False
    #: The variant's name in reports and in the registry.
    name: ClassVar[str] = "variant"
    #: The class's :meth:`qp` is more derived than its :meth:`qp_into` (a subclass posed its
    #: own QP and kept an inherited qp_into): a shipped qp_into then writes that QP instead of
    #: its own. Set per class.
    own_qp: ClassVar[bool] = False

    def __init_subclass__(cls, **kwargs: object) -> None:
        super().__init_subclass__(**kwargs)
        mro = [c.__dict__ for c in cls.__mro__]
        cls.own_qp = next(i for i, d in enumerate(mro) if "qp" in d) < \
            next(i for i, d in enumerate(mro) if "qp_into" in d)

    def __repr__(self) -> str:
        """One line: the parameters, arrays summarised by their shape."""
        parts = []
        for f in fields(self):
            if not f.init:
                continue
            v = getattr(self, f.name)
            shown = (f"<{'×'.join(map(str, v.shape))} array>" if isinstance(v, np.ndarray)
                     else repr(v))
            parts.append(f"{f.name}={shown}")
        return f"{type(self).__name__}({', '.join(parts)})"

    # --- what a variant must define --------------------------------------------------------

    def qp(self, J: np.ndarray, xi: np.ndarray) -> QP:
        """The QP whose minimizer is this variant's θ̇ = J^† ξ."""
        raise NotImplementedError(f"{type(self).__name__} must define qp(J, xi)")

    def closed_form(self, J: np.ndarray, xi: np.ndarray) -> np.ndarray:
        """The textbook closed form J^† ξ (may raise numpy's LinAlgError on a singular system:
        the kernel turns that into :class:`~qprr.errors.SingularJacobianError`)."""
        raise NotImplementedError(f"{type(self).__name__} must define closed_form(J, xi)")

    # --- defaults that hold for any variant ------------------------------------------------

    def qp_into(self, J: np.ndarray, xi: np.ndarray, P: np.ndarray, q: np.ndarray) -> QP:
        """:meth:`qp` with P and q written into the given buffers (n×n and n, owned by the
        step kernel, which keeps them from step to step); A and b as :meth:`qp` gives them."""
        qp = self.qp(J, xi)
        P[...] = qp.P
        q[...] = qp.q
        return QP(P, q, qp.A, qp.b)

    def validate(self, J: np.ndarray) -> None:
        """Check that the variant applies to J (rank, weight sizes); raise a QprrError if not."""

    def damping(self, J: np.ndarray) -> float:
        """The damping ρ of the objective at J (:attr:`qprr.Solution.rho`): 0 for the
        undamped variants; the damped ones override it."""
        return 0.0

    def damping_batch(self, J: np.ndarray) -> np.ndarray:
        """:meth:`damping` over a stack J (K×m×n) → (K,)."""
        return np.array([self.damping(Jk) for Jk in J], dtype=np.float64).reshape(len(J))

    def task_equality(self, J: np.ndarray) -> bool:
        """True when the QP at J has the equality Jθ̇ = ξ (its rows then carry multipliers in
        the cross-check's KKT test): :attr:`equality_constrained` on a fat J by default."""
        return self.equality_constrained and J.shape[0] < J.shape[1]

    def joint_weight(self, n: int) -> np.ndarray:
        """Joint-space weight W (n×n) of the objective; identity for unweighted variants."""
        return np.eye(n)

    def has_joint_weight(self) -> bool:
        """True when the objective weighs the joints with a W other than I."""
        return False

    def closed_form_batch(self, J: np.ndarray, xi: np.ndarray) -> np.ndarray:
        """:meth:`closed_form` over a stack: J (K×m×n), ξ (K×m) → θ̇ (K×n)."""
        out = np.empty((J.shape[0], J.shape[2]))
        for k in range(J.shape[0]):
            out[k] = self.closed_form(J[k], xi[k])
        return out

    def closed_form_restricted(self, J: np.ndarray, xi: np.ndarray, free: np.ndarray,
                               x_fixed: np.ndarray) -> np.ndarray:
        """The minimizer of the same objective with the joints not in ``free`` fixed at
        ``x_fixed``: the reduced KKT system of the QP, ``[P_FF A_Fᵀ; A_F 0] [x_F; λ] =
        [−q_F − P_FB x_B; b − A_B x_B]`` (one direct solve).

        Args:
            J: Jacobian (m×n).
            xi: Twist (m,).
            free: Boolean mask (n,) of the free joints.
            x_fixed: Values of the fixed joints (length n − free.sum()).

        Returns:
            The full θ̇ (n,) with the fixed joints at ``x_fixed``.
        """
        qp = self.qp(J, xi)
        fixed = ~free
        out = np.empty(J.shape[1])
        out[fixed] = x_fixed
        P_ff = qp.P[np.ix_(free, free)]
        rhs = -qp.q[free] - qp.P[np.ix_(free, fixed)] @ x_fixed
        nf = int(free.sum())
        if qp.A is None:
            out[free] = np.linalg.solve(P_ff, rhs)
            return out
        A_f = qp.A[:, free]
        m = A_f.shape[0]
        K = np.block([[P_ff, A_f.T], [A_f, np.zeros((m, m))]])
        sol = np.linalg.lstsq(K, np.concatenate([rhs, qp.b - qp.A[:, fixed] @ x_fixed]),
                              rcond=None)[0]
        out[free] = sol[:nf]
        return out

    def closed_form_restricted_batch(self, J: np.ndarray, xi: np.ndarray, free: np.ndarray,
                                     x_fixed: np.ndarray) -> np.ndarray:
        """:meth:`closed_form_restricted` over K problems sharing one free mask: J (K×m×n, body
        or spatial), ξ (K×m, the same frame), free (n,) bool, x_fixed (K × (n − free.sum()))
        → θ̇ (K×n); one :meth:`closed_form_restricted` per problem here (the shipped damped
        variants batch it).

        Raises:
            np.linalg.LinAlgError: as :meth:`closed_form_restricted` does for one of the rows
                (the cross-check then takes the rows one at a time).
        """
        out = np.empty((J.shape[0], J.shape[2]))
        for k in range(J.shape[0]):
            out[k] = self.closed_form_restricted(J[k], xi[k], free, x_fixed[k])
        return out

    def gradient(self, J: np.ndarray, xi: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        """Gradient Pθ̇ + q of the QP's objective at θ̇."""
        qp = self.qp(J, xi)
        return cast(np.ndarray, qp.P @ qdot + qp.q)

    def gradient_batch(self, J: np.ndarray, xi: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        """:meth:`gradient` over a stack: J (K×m×n), ξ (K×m), θ̇ (K×n) → (K×n)."""
        return np.array([self.gradient(J[k], xi[k], qdot[k]) for k in range(len(qdot))])

    def gradient_pair_batch(self, J: np.ndarray, xi: np.ndarray, qdot: np.ndarray
                            ) -> tuple[np.ndarray, np.ndarray]:
        """(∇f(θ̇), ∇f(0)) = (Pθ̇ + q, q) over a stack J (K×m×n, body or spatial), ξ (K×m, the
        same frame), θ̇ (K×n): the gradient at θ̇ and its value at 0 (the scale of the
        cross-check's KKT sign test), here two :meth:`gradient_batch` calls."""
        return self.gradient_batch(J, xi, qdot), self.gradient_batch(J, xi, np.zeros_like(qdot))

    def objective(self, J: np.ndarray, xi: np.ndarray, qdot: np.ndarray) -> float:
        """Value of the QP's objective ½θ̇ᵀPθ̇ + qᵀθ̇ at θ̇ (the shipped variants add the
        constant terms of their least-squares objective)."""
        qp = self.qp(J, xi)
        return float(0.5 * qdot @ qp.P @ qdot + qp.q @ qdot)

    def strictly_convex(self, J: np.ndarray) -> bool:
        """True when the minimizer is unique, so QP and closed form must agree in θ̇ itself."""
        return True

    def condition_bound(self, J: np.ndarray) -> float:
        """An upper bound on the condition number of the QP (here cond(P) itself); it scales
        the cross-check's tolerance."""
        P = self.qp(J, np.zeros(J.shape[0])).P
        lo, hi = extreme_eigenvalues(P)
        return float(hi / lo) if lo > 0.0 else float("inf")

    def strictly_convex_batch(self, J: np.ndarray) -> np.ndarray:
        """:meth:`strictly_convex` over a stack J (K×m×n, body or spatial) → (K,) bool: all
        True without a loop when :meth:`strictly_convex` is this class's (True everywhere)."""
        if not overrides(self, "strictly_convex", Variant):
            return np.ones(len(J), dtype=bool)
        return np.array([self.strictly_convex(Jk) for Jk in J], dtype=bool).reshape(len(J))

    def condition_bound_batch(self, J: np.ndarray) -> np.ndarray:
        """:meth:`condition_bound` over a stack J (K×m×n, body or spatial) → (K,)."""
        return np.array([self.condition_bound(Jk) for Jk in J],
                        dtype=np.float64).reshape(len(J))

    def task_equality_batch(self, J: np.ndarray) -> np.ndarray:
        """:meth:`task_equality` over a stack J (K×m×n, body or spatial) → (K,) bool, without a
        loop when :meth:`task_equality` is this class's (which depends on J's shape only)."""
        if not overrides(self, "task_equality", Variant):
            if self.equality_constrained and J.shape[1] < J.shape[2]:
                return np.ones(len(J), dtype=bool)
            return np.zeros(len(J), dtype=bool)
        return np.array([self.task_equality(Jk) for Jk in J], dtype=bool).reshape(len(J))


def overrides(variant: Variant, method: str, owner: type) -> bool:
    """True when ``variant``'s class defines ``method`` otherwise than ``owner`` does (a batched
    form written for ``owner``'s per-problem method then gives way to the per-problem loop)."""
    return getattr(type(variant), method) is not getattr(owner, method)


def restricted_by_substitution(
    J: np.ndarray, xi: np.ndarray, free: np.ndarray, x_fixed: np.ndarray,
    W: np.ndarray | None, solve_free: Callable[[np.ndarray, np.ndarray, np.ndarray | None],
                                            np.ndarray],
) -> np.ndarray:
    r"""The restricted closed form of a weighted least-squares variant by substitution.

    With x_B fixed and W split in blocks, y = x_F + W_FF⁻¹W_FB x_B turns the problem on the free
    joints into the same variant for (J_F, ξ'', W_FF), ξ'' = ξ − J_B x_B + J_F W_FF⁻¹W_FB x_B, so
    x_F = J_F^† ξ'' − W_FF⁻¹W_FB x_B (W = None: W = I, no coupling).

    Args:
        J: Jacobian (m×n).
        xi: Twist (m,).
        free: Boolean mask (n,) of the free joints.
        x_fixed: Values of the fixed joints.
        W: The joint weight (n×n), or None for I.
        solve_free: ``(J_F, ξ'', W_FF or None) ↦ x_F``, the variant's closed form on J_F.
    """
    fixed = ~free
    out = np.empty(J.shape[1])
    out[fixed] = x_fixed
    xi_r = xi - J[:, fixed] @ x_fixed
    J_f = J[:, free]
    if W is None:
        out[free] = solve_free(J_f, xi_r, None)
        return out
    c = W[np.ix_(free, fixed)] @ x_fixed
    W_ff = W[np.ix_(free, free)]
    shift = np.linalg.solve(W_ff, c) if c.size and np.any(c) else np.zeros(int(free.sum()))
    out[free] = solve_free(J_f, xi_r + J_f @ shift, W_ff) - shift
    return out


__all__ = ["QP", "Variant", "overrides", "restricted_by_substitution"]
