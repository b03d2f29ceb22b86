"""The certificate of one level of a task hierarchy: :func:`level_check`."""

from __future__ import annotations

import numpy as np

from qprr.cross_check import ATOL, active_mask
from qprr.priority.level import Level


def level_check(level: Level, J: np.ndarray, xi: np.ndarray, x: np.ndarray,
                lb: np.ndarray | None, ub: np.ndarray | None, tol: float, kkt: bool = False
                ) -> tuple[np.ndarray | None, float, float, str]:
    """The certificate of one level's answer x: ``(reference, deviation, tolerance, problem)``
    (J the level's Jacobian, body or spatial, with ξ in its frame).

    * No bound active (and ``kkt`` False): x against the level's closed form
      (:meth:`Level.closed_form`, the null-space step of the recursion), max |x − ref|
      (max |J(x − ref)| for a least-squares level with ρ = 0, unique only there), within
      tol·‖ref‖∞ + ATOL·‖ξ‖∞/‖J‖max.
    * Otherwise its KKT conditions, which suffice for a convex QP and need no unique
      multipliers (the hierarchy's rows and the active bounds are often degenerate together):
      ∇f(x) = Px + q = Aᵀλ + μ with λ free, μ_i ≥ 0 at a lower bound, ≤ 0 at an upper one and
      0 elsewhere, found by bounded least squares (scipy ``lsq_linear``, BVLS); the deviation is
      the stationarity residual max |∇f − Aᵀλ − μ|, within 10·tol·max(|∇f(x)|∞, |q|∞), and
      the equality rows must hold to 10·tol·max(1, |b|∞). The reference is then None.
    """
    qp = level.qp(J, xi)
    active = active_mask(x, lb, ub, tol)
    if not active.any() and not kkt:
        ref = level.closed_form(J, xi)
        if level.strictly_convex(J):
            dev, scale = float(np.abs(x - ref).max()), float(np.abs(ref).max(initial=0.0))
        else:
            dev, scale = float(np.abs(J @ (x - ref)).max()), float(np.abs(J @ ref).max())
        rate = float(np.abs(xi).max(initial=0.0)) / max(float(np.abs(J).max()), 1e-300)
        return ref, dev, tol * scale + ATOL * rate, ""
    g = qp.P @ x + qp.q
    lo_side = np.zeros(x.size, dtype=bool) if lb is None or ub is None else (x - lb <= ub - x)
    idx = np.flatnonzero(active)
    cols = ([] if qp.A is None else [qp.A.T]) + [np.eye(x.size)[:, idx]]
    K = np.hstack(cols)
    n_eq = 0 if qp.A is None else len(qp.A)
    lo = np.concatenate([np.full(n_eq, -np.inf), np.where(lo_side[idx], 0.0, -np.inf)])
    hi = np.concatenate([np.full(n_eq, np.inf), np.where(lo_side[idx], np.inf, 0.0)])
    if K.shape[1]:
        from scipy.optimize import lsq_linear  # (on first use: not with import qprr)

        mult = lsq_linear(K, g, bounds=(lo, hi), method="bvls", tol=1e-14).x
        dev = float(np.abs(g - K @ mult).max())
    else:
        dev = float(np.abs(g).max())
    tolerance = 10.0 * tol * max(float(np.abs(g).max()), float(np.abs(qp.q).max(initial=0.0)),
                                 1e-300)
    problem = ""
    if qp.A is not None and qp.b is not None:
        gap = float(np.abs(qp.A @ x - qp.b).max())
        if gap > 10.0 * tol * max(1.0, float(np.abs(qp.b).max())):
            problem = f"the hierarchy's rows are not kept ({gap:.1e})"
    return None, dev, tolerance, problem


__all__ = ["level_check"]
