r"""One level of a strict task hierarchy as a variant of the step kernel, and its closed forms.

Level k of the hierarchy minimises the variant's objective for its task (J_k, ξ_k) subject to
the box and to every higher level keeping its optimum, J_jθ̇ = J_jθ̇*_j for j < k. Those rows
are kept as an orthonormal basis A of the range of [J_1; …; J_{k−1}]ᵀ with b = Aθ̇*_{k−1}: the
same feasible set, but without the redundant rows that some backends refuse (a row of J_j that
a higher level already fixes, or two levels sharing a direction). A direction counts as fixed
when its singular value in J_jN (N the null space of the rows above) exceeds
rcond·σ_max(J_j): that is the rank tolerance of "keeping the optimum".

:class:`Level` is that QP as a :class:`~qprr.variants.Variant` (its rows added through
:meth:`qprr.variants.QP.with_rows`), so the kernel's backend call, bound check, cross-check and
failure policy apply to it unchanged. It has two forms:

* ``"ls"`` (least squares): min ½‖J_kθ̇ − ξ_k‖²_{W_x} + ½ρ²θ̇ᵀWθ̇ s.t. Aθ̇ = b — the damped
  variants' level (ρ > 0: strictly convex), and the undamped variants' level when the box
  keeps the task from being met (ρ = 0: the minimiser is unique in J_kθ̇ only, which is what
  the next levels keep; a final least-norm pass then picks θ̇);
* ``"eq"`` (least norm): min ½θ̇ᵀWθ̇ s.t. Aθ̇ = b, U_rᵀJ_kθ̇ = U_rᵀξ_k — the undamped variants'
  level (Moore–Penrose, Weighted), with U_r the task directions the level can still reach
  (range(J_kN)); along the others J_kθ̇ cannot change, so meeting U_rᵀJ_kθ̇ = U_rᵀξ_k is the
  level's least-squares optimum, and the W-least-norm point of it is the recursive closed form.

Closed form of a level without bounds (y = Lᵀθ̇, W = LLᵀ; J̃ = L_xᵀJL⁻ᵀ, Ã = AL⁻ᵀ):
y = y_p + N(J̃N)^†(ξ̃ − J̃y_p), y_p = Ã⁺b, N an orthonormal basis of null(Ã), (·)^† the damped
inverse Mᵀ(MMᵀ + ρ²I)⁻¹ (ρ > 0) or the pseudo-inverse with the rank tolerance (ρ = 0). With
y_p = θ̇*_{k−1} (no bound active above) it is the level's step of the recursive closed form
(:func:`recursive_closed_form`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar, cast

import numpy as np

from qprr.variants import QP, DampedWeighted, Variant

#: Default rank tolerance of the hierarchy for variants without an ``rcond`` of their own.
PRIORITY_RCOND = 1e-9


def rank_cut(s: np.ndarray, J: np.ndarray, rcond: float) -> int:
    """How many singular values s (largest first) of J_kN exceed rcond·σ_max(J_k)."""
    s_max = float(np.linalg.norm(J, 2)) if J.size else 0.0
    return int(np.count_nonzero(s > rcond * s_max)) if s_max > 0.0 else 0


def truncated_pinv(M: np.ndarray, J: np.ndarray, rcond: float) -> np.ndarray:
    """M⁺ with the singular values of M at or below rcond·σ_max(J) treated as zero."""
    U, s, Vt = np.linalg.svd(M, full_matrices=False)
    r = rank_cut(s, J, rcond)
    return cast(np.ndarray, (Vt[:r].T / s[:r]) @ U[:, :r].T)


def damped_inverse(M: np.ndarray, rho: float, J: np.ndarray, rcond: float) -> np.ndarray:
    """(M)^†_ρ = Mᵀ(MMᵀ + ρ²I)⁻¹ for ρ > 0 (Wampler 1986), M⁺ with the rank tolerance for ρ = 0."""
    if rho == 0.0:
        return truncated_pinv(M, J, rcond)
    A = M @ M.T
    A.ravel()[:: A.shape[0] + 1] += rho * rho
    return cast(np.ndarray, np.linalg.solve(A, M).T)


def _factors(variant: Variant, n: int) -> np.ndarray | None:
    """The Cholesky factor L of the variant's joint weight W = LLᵀ (None for W = I)."""
    if not variant.has_joint_weight():
        return None
    return np.linalg.cholesky(variant.joint_weight(n))


def _task_factor(variant: Variant, m: int) -> np.ndarray | None:
    """L_x of the task weight W_x = L_xL_xᵀ of a damped variant (None for W_x = I)."""
    if isinstance(variant, DampedWeighted) and variant.Wx is not None:
        return np.linalg.cholesky(variant.task_weight(m))
    return None


def damping_of(variant: Variant, J: np.ndarray) -> float:
    """ρ of the variant at the level's J_k (0 for Moore–Penrose and Weighted)."""
    return variant.damping(J) if isinstance(variant, DampedWeighted) else 0.0


@dataclass(frozen=True, repr=False)
class Level(Variant):
    """Level k's QP: the objective of ``base`` on (J_k, ξ_k) with the rows Aθ̇ = b kept (module
    docstring). J_k is the level's Jacobian, body or spatial (the hierarchy's one frame), with
    ξ_k in that frame; a posture level's J_k is I.

    Args:
        base: The objective: a damped variant (form ``"ls"``) or Moore–Penrose/Weighted (form
            ``"eq"``; ``"ls"`` with ρ = 0 through :class:`~qprr.DampedWeighted`).
        A: Orthonormal rows (r×n) of the higher levels (r may be 0).
        b: Their values Aθ̇*_{k−1} (r,).
        rows: Form ``"eq"``: the reachable task directions U_rᵀ (r_k×m_k); None for ``"ls"``.
        rcond: The rank tolerance (relative to σ_max(J_k)).
    """

    base: Variant
    A: np.ndarray = field(compare=False)
    b: np.ndarray = field(compare=False)
    rows: np.ndarray | None = field(default=None, compare=False)
    rcond: float = PRIORITY_RCOND

    name: ClassVar[str] = "priority_level"

    @property
    def form(self) -> str:
        """``"eq"`` (least norm, the reachable task rows met) or ``"ls"`` (least squares)."""
        return "ls" if self.rows is None else "eq"

    def qp(self, J: np.ndarray, xi: np.ndarray) -> QP:
        """The base objective on (U_rᵀJ_k, U_rᵀξ_k) (``"eq"``) or (J_k, ξ_k) (``"ls"``), with
        the rows Aθ̇ = b added (:meth:`QP.with_rows`)."""
        if self.rows is not None:
            return self.base.qp(self.rows @ J, self.rows @ xi).with_rows(self.A, self.b)
        return self.base.qp(J, xi).with_rows(self.A, self.b)

    def validate(self, J: np.ndarray) -> None:
        if self.rows is None:
            self.base.validate(J)

    def joint_weight(self, n: int) -> np.ndarray:
        return self.base.joint_weight(n)

    def has_joint_weight(self) -> bool:
        return self.base.has_joint_weight()

    def strictly_convex(self, J: np.ndarray) -> bool:
        """Form ``"eq"`` and the damped levels: yes; ``"ls"`` with ρ = 0: unique in J_kθ̇ only."""
        return self.rows is not None or damping_of(self.base, J) > 0.0

    def closed_form(self, J: np.ndarray, xi: np.ndarray) -> np.ndarray:
        """y_p + N(J̃N)^†(ξ̃ − J̃y_p), θ̇ = L⁻ᵀy (the module docstring's closed form; the level's
        step of Siciliano & Slotine's recursion)."""
        n = J.shape[1]
        L = _factors(self.base, n)
        Jw = J if L is None else np.linalg.solve(L, J.T).T  # J L⁻ᵀ
        Aw = self.A if L is None or not len(self.A) else np.linalg.solve(L, self.A.T).T
        x = xi
        if self.rows is not None:
            Jw, x = self.rows @ Jw, self.rows @ xi
        else:
            Lx = _task_factor(self.base, J.shape[0])
            if Lx is not None:
                Jw, x = Lx.T @ Jw, Lx.T @ xi
        if len(Aw):
            U, s, Vt = np.linalg.svd(Aw)
            r = len(s)
            y = Vt[:r].T @ ((U.T @ self.b) / s)
            N = Vt[r:].T
        else:
            y, N = np.zeros(n), np.eye(n)
        if N.shape[1] and Jw.shape[0]:
            M = Jw @ N
            y = y + N @ (damped_inverse(M, damping_of(self.base, J), Jw, self.rcond)
                         @ (x - Jw @ y))
        return y if L is None else cast(np.ndarray, np.linalg.solve(L.T, y))


def recursive_closed_form(tasks: list[tuple[np.ndarray, np.ndarray]], variant: Variant,
                          rcond: float) -> np.ndarray:
    r"""The hierarchy's closed form without bounds (Siciliano & Slotine 1991):
    θ̇_1 = J_1^†ξ_1, P_1 = I − J_1^+J_1, θ̇_k = θ̇_{k−1} + (J_kP_{k−1})^†(ξ_k − J_kθ̇_{k−1}),
    P_k = P_{k−1} − (J_kP_{k−1})^+(J_kP_{k−1}).

    (·)^† is the variant's inverse — the damped Mᵀ(MMᵀ + ρ²I)⁻¹ for the damped variants, the
    pseudo-inverse with the rank tolerance for Moore–Penrose and Weighted — while the
    projectors P_k stay exact (pseudo-inverses with the rank tolerance): they are the
    hierarchy's equality rows, and a damped projector would let a lower level disturb a higher
    one. With a joint weight W = LLᵀ (task weight W_x = L_xL_xᵀ) the recursion runs in
    y = Lᵀθ̇ on J̃_k = L_xᵀJ_kL⁻ᵀ and θ̇ = L⁻ᵀy.

    Args:
        tasks: (J_k, ξ_k), highest priority first, each J_k (m_k×n) body or spatial with ξ_k
            in the same frame (every level in one frame).
        variant: MoorePenrose, Weighted, Damped or DampedWeighted (or a subclass).
        rcond: Rank tolerance, relative to σ_max(J_k).
    """
    n = tasks[0][0].shape[1]
    L = _factors(variant, n)
    y = np.zeros(n)
    P = np.eye(n)
    for J, xi in tasks:
        Jw = J if L is None else np.linalg.solve(L, J.T).T
        x = xi
        Lx = _task_factor(variant, J.shape[0])
        if Lx is not None:
            Jw, x = Lx.T @ Jw, Lx.T @ xi
        M = Jw @ P
        y = y + damped_inverse(M, damping_of(variant, J), Jw, rcond) @ (x - Jw @ y)
        P = P - truncated_pinv(M, Jw, rcond) @ M
    return y if L is None else cast(np.ndarray, np.linalg.solve(L.T, y))


__all__ = ["PRIORITY_RCOND", "Level", "damped_inverse", "recursive_closed_form",
           "truncated_pinv"]
