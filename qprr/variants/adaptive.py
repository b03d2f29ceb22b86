r"""Adaptive damping: ρ from the smallest singular value, exact Moore–Penrose away from it.

:class:`AdaptiveDamped` is :class:`~qprr.variants.damped.DampedWeighted` whose ρ depends on J
through the one hook :meth:`~qprr.variants.damped.DampedWeighted.damping` (Maciejewski & Klein
1988; Nakamura & Hanafusa 1986; Chiaverini 1997):

    ρ(J)² = ρ_max² (1 − (σ_min/ε)²)  when σ_min < ε,   ρ(J)² = 0  otherwise,

with ε the threshold and σ_min the smallest singular value of J W^{-½} (of J when W = I). The
QP, the closed form (also with joints fixed at their bounds), the gradient, the cross-check's
condition bound and :attr:`qprr.Solution.rho` all see that one ρ.

Where ρ = 0 the variant is the undamped limit of the same objective: on a fat J (m < n) the
least-norm problem min ½θ̇ᵀWθ̇ s.t. Jθ̇ = ξ (the QP of :class:`~qprr.variants.Weighted`, solved
as such, so the answer is exactly Moore–Penrose's); on a square or tall J the least squares
min ½‖Jθ̇ − ξ‖², strictly convex there because σ_min ≥ ε > 0.

Gain bound (the guide page "Adaptive damping" derives it): for W = I,

    ‖θ̇‖/‖ξ‖ ≤ max(1/ε, 1/(2ρ_max√(1 − ρ_max²/ε²)))  (ρ_max < ε),

and ‖θ̇‖/‖ξ‖ ≤ 1/ε when ρ_max ≥ ε (:meth:`AdaptiveDamped.gain_bound`); with W the bound holds
for ‖W^{½}θ̇‖.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar, cast

import numpy as np

from qprr.validation import MAX_MAGNITUDE, check_scalar
from qprr.variants.base import QP, overrides
from qprr.variants.damped import DampedWeighted
from qprr.variants.linalg import singular_values, triangular_solve
from qprr.variants.weighted import Weighted


def adaptive_rho(sigma_min: np.ndarray | float, rho_max: float,
                 threshold: float) -> np.ndarray:
    """ρ = ρ_max √(1 − (σ_min/ε)²) for σ_min < ε, else 0 (the module's equation), elementwise."""
    s = np.asarray(sigma_min, dtype=np.float64)
    ratio = np.minimum(s / threshold, 1.0)
    return cast(np.ndarray, rho_max * np.sqrt(np.maximum(1.0 - ratio * ratio, 0.0)))


@dataclass(frozen=True, repr=False)
class AdaptiveDamped(DampedWeighted):
    r"""Damped least squares whose ρ grows only near a singularity (module docstring).

    min ½‖ξ − Jθ̇‖² + ½ρ(J)²θ̇ᵀWθ̇ ↔ θ̇ = W⁻¹Jᵀ(JW⁻¹Jᵀ + ρ(J)²I)⁻¹ξ, with
    ρ(J)² = ρ_max²(1 − (σ_min/ε)²) for σ_min(JW^{-½}) < ε and 0 otherwise; J is body
    (g⁻¹ġ = J^b θ̇) or spatial (ġg⁻¹ = J^s θ̇), ξ in the same frame.

    Args:
        rho_max: The damping at a singularity (σ_min = 0), > 0.
        threshold: ε > 0: the σ_min below which the damping is switched on (as ρ_max, in the
            units of J's singular values: m/rad for the linear rows of a Jacobian).
        W: Optional SPD joint weight (n×n, or its diagonal), as for
            :class:`~qprr.variants.DampedWeighted`; σ_min is then that of JW^{-½}.

    Attributes:
        rho: ρ_max (the largest ρ the variant uses; the ρ of a given J is :meth:`damping`).
    """

    rho_max: float
    threshold: float
    W: np.ndarray | None = field(default=None, compare=False, kw_only=True)
    rho: float = field(default=0.0, init=False)
    Wx: None = field(default=None, init=False, compare=False)

    name: ClassVar[str] = "adaptive_damped"

    def __post_init__(self) -> None:
        super().__post_init__()
        rho_max = check_scalar(self.rho_max, "rho_max", low=0.0, low_open=True,
                               high=MAX_MAGNITUDE)
        threshold = check_scalar(self.threshold, "threshold", low=0.0, low_open=True,
                                 high=MAX_MAGNITUDE)
        object.__setattr__(self, "rho_max", rho_max)
        object.__setattr__(self, "threshold", threshold)
        object.__setattr__(self, "rho", rho_max)
        object.__setattr__(self, "_last", (np.empty((0, 0)), 0.0))  # (J, ρ) of the last J

    def __repr__(self) -> str:
        w = "None" if self.W is None else f"<{'×'.join(map(str, self.W.shape))} array>"
        return f"AdaptiveDamped(rho_max={self.rho_max!r}, threshold={self.threshold!r}, W={w})"

    # --- the one hook: ρ at J --------------------------------------------------------------

    def sigma_min(self, J: np.ndarray) -> float:
        """σ_min of J W^{-½} (of J when W = I): min(m, n)-th singular value (W = LLᵀ, the
        singular values of J L⁻ᵀ are those of J W^{-½})."""
        if self.W is not None:
            J = triangular_solve(self._W_chol, J.T).T  # type: ignore[attr-defined]
        return float(singular_values(J)[-1])

    def damping(self, J: np.ndarray) -> float:
        """ρ(J) = ρ_max √(1 − (σ_min/ε)²) for σ_min < ε, else 0 (the module's equation); the
        last J's ρ is kept (the QP, closed form and check ask for it several times)."""
        last_J, last_rho = self._last  # type: ignore[attr-defined]
        if last_J.shape == J.shape and np.array_equal(last_J, J):
            return cast(float, last_rho)
        rho = float(adaptive_rho(self.sigma_min(J), self.rho_max, self.threshold))
        object.__setattr__(self, "_last", (J.copy(), rho))
        return rho

    def damping_batch(self, J: np.ndarray) -> np.ndarray:
        """ρ(J_k) over a stack J (K×m×n) → (K,), one batched SVD."""
        if not len(J):
            return np.zeros(0)
        if self.W is not None:
            L = self._W_chol  # type: ignore[attr-defined]
            J = np.linalg.solve(np.broadcast_to(L, (len(J), *L.shape)),
                                J.transpose(0, 2, 1)).transpose(0, 2, 1)
        s = np.linalg.svd(J, compute_uv=False)[:, -1]
        return adaptive_rho(s, self.rho_max, self.threshold)

    # --- ρ = 0 on a fat J: the least-norm problem (Weighted's QP) --------------------------

    def _least_norm(self, J: np.ndarray) -> bool:
        return J.shape[0] < J.shape[1] and self.damping(J) == 0.0

    def task_equality(self, J: np.ndarray) -> bool:
        """True where ρ(J) = 0 on a fat J: the QP then has the equality Jθ̇ = ξ."""
        return self._least_norm(J)

    def qp_into(self, J: np.ndarray, xi: np.ndarray, P: np.ndarray, q: np.ndarray) -> QP:
        """ρ(J) > 0 or m ≥ n: P = JᵀJ + ρ²W, q = −Jᵀξ. ρ(J) = 0 on a fat J: P = W, q = 0,
        Jθ̇ = ξ (min ½θ̇ᵀWθ̇ s.t. Jθ̇ = ξ, Lynch & Park eq. 6.7's QP)."""
        if not self._least_norm(J):
            return super().qp_into(J, xi, P, q)
        P[...] = self.joint_weight(J.shape[1])
        q[...] = 0.0
        return QP(P=P, q=q, A=J, b=xi)

    def gradient(self, J: np.ndarray, xi: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        """The QP's Pθ̇ + q: Wθ̇ where ρ(J) = 0 on a fat J, else the damped gradient."""
        if self._least_norm(J):
            return cast(np.ndarray, self.joint_weight(J.shape[1]) @ qdot)
        return super().gradient(J, xi, qdot)

    def gradient_batch(self, J: np.ndarray, xi: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        """:meth:`gradient` per problem of a stack (K×m×n, K×m, K×n)."""
        return np.array([self.gradient(J[k], xi[k], qdot[k]) for k in range(len(qdot))])

    def objective(self, J: np.ndarray, xi: np.ndarray, qdot: np.ndarray) -> float:
        """½θ̇ᵀWθ̇ where ρ(J) = 0 on a fat J (the least-norm QP), else the damped objective."""
        if self._least_norm(J):
            return float(0.5 * qdot @ self.joint_weight(J.shape[1]) @ qdot)
        return super().objective(J, xi, qdot)

    def strictly_convex(self, J: np.ndarray) -> bool:
        """Always: ρ(J) > 0, or σ_min ≥ ε > 0 (full rank; the least-norm QP on a fat J)."""
        return True

    def strictly_convex_batch(self, J: np.ndarray) -> np.ndarray:
        """:meth:`strictly_convex` over a stack J (K×m×n, body or spatial): all True, no loop."""
        if overrides(self, "strictly_convex", AdaptiveDamped):
            return super().strictly_convex_batch(J)
        return np.ones(len(J), dtype=bool)

    def condition_bound(self, J: np.ndarray) -> float:
        """The damped bound for ρ(J) > 0; ρ(J) = 0: Weighted's (cond(J)·cond(W) on a fat J,
        cond(J)² otherwise)."""
        if self.damping(J) > 0.0:
            return super().condition_bound(J)
        return Weighted(W=self.W, rcond=0.0).condition_bound(J)

    # --- the gain bound --------------------------------------------------------------------

    def gain_bound(self) -> float:
        """sup ‖W^{½}θ̇‖/‖ξ‖ over all J: max(1/ε, 1/(2ρ_max√(1 − ρ_max²/ε²))) for ρ_max < ε,
        1/ε otherwise (guide "Adaptive damping", eq. (4)). The second term is the larger one
        exactly when ρ_max < ε/√2."""
        e, r = self.threshold, self.rho_max
        if r < e / math.sqrt(2.0):
            return 1.0 / (2.0 * r * math.sqrt(1.0 - (r / e) ** 2))
        return 1.0 / e

    def rate_bound(self, xi_norm: float) -> float:
        """‖ξ‖ · :meth:`gain_bound`: the bound on ‖W^{½}θ̇‖ at any configuration."""
        return xi_norm * self.gain_bound()


__all__ = ["AdaptiveDamped", "adaptive_rho"]
