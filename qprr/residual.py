"""The damped objective with the task residual as variables: the QP of a long chain.

Posed over θ̇ alone, the damped objective ½‖ξ − Jθ̇‖²_{W_x} + ½ρ²θ̇ᵀWθ̇ has the n×n Hessian
JᵀW_xJ + ρ²W, new at every step, which a dense backend factors again each time (O(n³)). With
the residual r = ξ − Jθ̇ as m more variables, x = (θ̇, r),

    min ½ρ²θ̇ᵀWθ̇ + ½rᵀW_x r   s.t.   Jθ̇ + r = ξ,   lb ≤ θ̇ ≤ ub   (r free),

has the same minimizer θ̇, a constant block-diagonal Hessian diag(ρ²W, W_x) (a backend that
keeps its model keeps its factorization) and J only in its m equality rows. Its box
multipliers are those of the θ̇ form: stationarity in r gives y = −W_x r, and then
ρ²Wθ̇ + Jᵀy + z = (JᵀW_xJ + ρ²W)θ̇ − JᵀW_xξ + z, the θ̇ form's gradient plus z (Nocedal &
Wright §16.1, the KKT conditions of an equality-constrained QP).

The kernel poses a :class:`~qprr.variants.DampedWeighted` (``Damped`` too) in this form from
:data:`RESIDUAL_MIN_JOINTS` joints on (:meth:`ResidualForm.of`); below it the n×n form is the
cheaper (docs/examples/bench_joints.py measured both). The answer returned is θ̇ and the θ̇
form's box multipliers, so that nothing after the backend sees the form.
"""

from __future__ import annotations

import numpy as np

from qprr.backends import BackendResult
from qprr.variants import QP, DampedWeighted, Variant
from qprr.variants.base import overrides

#: From this many joints the kernel solves the damped objective in residual form: measured
#: with DAQP (bench_joints.py, model kept; docs/guide/benchmarks.md), the n×n form is the
#: cheaper at 7 and 14 joints, the two cost the same at 21, the residual form is the cheaper
#: from 28 on (at 56 joints, about a fifth of the n×n form's time).
RESIDUAL_MIN_JOINTS = 24


class ResidualForm:
    """The residual-form QP of one damped variant on n joints, its buffers kept (per m).

    Args:
        variant: A :class:`~qprr.variants.DampedWeighted` with a constant ρ > 0.
        n: Number of joints.
    """

    def __init__(self, variant: DampedWeighted, n: int) -> None:
        self.variant, self.n = variant, n
        self._buffers: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = {}

    @staticmethod
    def of(variant: Variant, n: int) -> ResidualForm | None:
        """The form for ``variant`` on n joints, or None where the kernel keeps the θ̇ form:
        fewer than :data:`RESIDUAL_MIN_JOINTS` joints, a variant that is not damped, ρ = 0 or
        a ρ that depends on J, or a subclass with a QP of its own (``qp`` or ``qp_into``
        overridden)."""
        if n < RESIDUAL_MIN_JOINTS or not isinstance(variant, DampedWeighted) \
                or not variant.constant_rho or variant.rho == 0.0 \
                or overrides(variant, "qp_into", DampedWeighted) \
                or overrides(variant, "qp", DampedWeighted):
            return None
        return ResidualForm(variant, n)

    def _made(self, m: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(P, q, A, box) for m task rows: P = diag(ρ²W, W_x), q = 0, A = [· | I_m] and the
        box rows (lb, ub) with r's entries ±inf, made once."""
        made = self._buffers.get(m)
        if made is None:
            v, n = self.variant, self.n
            P = np.zeros((n + m, n + m))
            P[:n, :n] = v.rho * v.rho * v.joint_weight(n)
            P[n:, n:] = v.task_weight(m)
            A = np.zeros((m, n + m))
            A[:, n:] = np.eye(m)
            box = np.empty((2, n + m))
            box[0, n:], box[1, n:] = -np.inf, np.inf
            made = self._buffers[m] = (P, np.zeros(n + m), A, box)
        return made

    def qp(self, J: np.ndarray, xi: np.ndarray) -> QP:
        """P = diag(ρ²W, W_x), q = 0, A = [J | I], b = ξ (the module docstring's QP); J is
        m×n (body or spatial, the frame of ξ)."""
        P, q, A, _ = self._made(J.shape[0])
        A[:, :self.n] = J
        return QP(P, q, A, xi)

    def box(self, lb: np.ndarray | None, ub: np.ndarray | None, m: int
            ) -> tuple[np.ndarray | None, np.ndarray | None]:
        """lb ≤ θ̇ ≤ ub as the box of x = (θ̇, r), r unbounded (None: no box)."""
        if lb is None or ub is None:
            return None, None
        box = self._made(m)[3]
        box[0, :self.n], box[1, :self.n] = lb, ub
        return box[0], box[1]

    def answer(self, result: BackendResult) -> BackendResult:
        """The backend's result for x = (θ̇, r) as that of the θ̇ form: x = θ̇, the box
        multipliers of θ̇ (the same as the θ̇ form's, module docstring) and no equality
        multipliers (the θ̇ form has no equality rows)."""
        n = self.n
        result.x = result.x[:n]
        extras = result.extras
        z = extras.get("z_box")
        if z is not None and len(z) > n:
            extras["z_box"] = z[:n]
        if "y" in extras:
            extras["y"] = None
        return result


__all__ = ["RESIDUAL_MIN_JOINTS", "ResidualForm"]
