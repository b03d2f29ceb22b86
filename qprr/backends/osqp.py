"""OSQP set up once with dense-pattern CSC matrices, then updated; and its residual check."""

from __future__ import annotations

from typing import Any

import numpy as np

from qprr.backends.native import FastBackend, _as_inf, _triu_pattern
from qprr.backends.settings import osqp_tolerances
from qprr.errors import SolverError


def osqp_residual_check(info: Any, settings: dict[str, Any], P: np.ndarray, q: np.ndarray,
                        A: np.ndarray | None, b: np.ndarray | None, x: np.ndarray,
                        y: np.ndarray | None, z_box: np.ndarray | None) -> None:
    """Raise SolverError unless the polished point OSQP returns meets OSQP's own stopping test.

    OSQP reports "solved" when the ADMM point met eps_abs/eps_rel, then may replace it by the
    polished point. It keeps the polished point when its *primal* residual is lower and the
    ADMM dual residual was below 1e-10, even when the polished *dual* residual is larger (with
    the default ``sigma`` on a damped problem with active bounds: dual residual 5e-9, 7e-4 off
    in x). The residuals OSQP reports are those of the point it returns: test them as OSQP
    tests the ADMM point, ‖Ax − z‖ ≤ eps_abs + eps_rel·max(‖Ax‖, ‖z‖) and
    ‖Px + q + Aᵀy‖ ≤ eps_abs + eps_rel·max(‖Px‖, ‖Aᵀy‖, ‖q‖) (A here stacks Jacobian rows
    and the identity of the box).
    """
    if info is None or getattr(info, "status_polish", 1) != 1:
        return  # not polished: the ADMM point, which passed OSQP's own test
    eps_abs = float(settings.get("eps_abs", 1e-3))
    eps_rel = float(settings.get("eps_rel", 1e-3))
    Ax = float(np.max(np.abs(x)))
    Aty = np.zeros_like(x)
    if A is not None:
        Ax = max(Ax, float(np.max(np.abs(A @ x))))
        if y is not None and np.size(y):
            Aty += A.T @ np.asarray(y, dtype=np.float64)
    if z_box is not None and np.size(z_box):
        Aty += np.asarray(z_box, dtype=np.float64)
    prim_tol = eps_abs + eps_rel * Ax
    dual_tol = eps_abs + eps_rel * max(float(np.max(np.abs(P @ x))),
                                       float(np.max(np.abs(Aty))), float(np.max(np.abs(q))))
    prim, dual = float(info.prim_res), float(info.dual_res)
    # 1.01: OSQP computes the same norms in its own order of operations.
    if not (prim <= 1.01 * prim_tol and dual <= 1.01 * dual_tol):
        raise SolverError(
            "osqp",
            f"returned a point whose residuals (primal {prim:.2e}, dual {dual:.2e}) exceed "
            f"its tolerance ({prim_tol:.1e}, {dual_tol:.1e}); polish status "
            f"{getattr(info, 'status_polish', '?')}",
        )


class OsqpBackend(FastBackend):
    """OSQP set up once with dense-pattern CSC matrices, then updated (q, l, u, Px, Ax).

    P is passed as its full upper triangle and the constraint matrix as [A; I] with every entry
    of A kept as a structural nonzero, so later Jacobians (with zeros in other places) fit the
    pattern fixed at setup. Infinite bounds (|v| ≥ 1e20) are passed as ±inf. OSQP warm-starts
    from the previous x, y by default. Polishing is skipped on problems without constraints
    (it has nothing to do there, and OSQP prints "Polishing not needed" from C).

    As on the qpsolvers path: with qprr's own settings (:attr:`per_problem_tolerances`),
    ``eps_abs`` and ``eps_rel`` are set for each problem by
    :func:`~qprr.backends.osqp_tolerances` (``eps_abs`` of the settings is the cap), at setup
    and on every update (``update_settings``), since an unpolished ADMM point (no active bound)
    is off in x by about its residual / λ_min(P). And a polished point is returned only if the
    residuals OSQP reports for it meet those tolerances (:func:`~qprr.backends._osqp_check`),
    else SolverError.
    """

    name = "osqp"
    module = "osqp"

    def _tolerances(self, P: np.ndarray, q: np.ndarray, b: np.ndarray | None) -> dict[str, float]:
        """eps_abs and eps_rel for this problem: per problem, or the settings' own."""
        if self.per_problem_tolerances:
            return osqp_tolerances(P, q, b, self.settings, self.tolerance)
        return {"eps_abs": float(self.settings.get("eps_abs", 1e-3)),
                "eps_rel": float(self.settings.get("eps_rel", 1e-3))}

    def _setup(self, P: np.ndarray, q: np.ndarray, A: np.ndarray | None, b: np.ndarray | None,
               lb: np.ndarray | None, ub: np.ndarray | None) -> None:
        import scipy.sparse as spa

        osqp = self._native
        n = q.shape[0]
        self._meq = meq = 0 if A is None else A.shape[0]
        box = lb is not None
        self._rows, self._cols, indptr = _triu_pattern(n)
        P_csc = spa.csc_matrix((P[self._rows, self._cols], self._rows, indptr), shape=(n, n))
        per_col = meq + int(box)
        settings = dict(self.settings)
        settings["verbose"] = False
        A_csc: Any
        lo: np.ndarray | None
        up: np.ndarray | None
        if per_col:
            # Column j of [A; I]: rows 0..meq-1 (A[:, j]) and row meq + j (the box).
            self._Ad = np.empty((n, per_col))
            idx = np.empty((n, per_col), dtype=np.int64)
            idx[:, :meq] = np.arange(meq)
            if box:
                self._Ad[:, meq] = 1.0
                idx[:, meq] = meq + np.arange(n)
            if A is not None:
                self._Ad[:, :meq] = A.T
            A_csc = spa.csc_matrix((self._Ad.ravel(), idx.ravel(),
                                    np.arange(0, n * per_col + 1, per_col)),
                                   shape=(meq + (n if box else 0), n))
            lo, up = self._bounds(b, lb, ub)
        else:
            A_csc = lo = up = None
            settings["polishing"] = False
            settings.pop("polish", None)
        self._eps = self._tolerances(P, q, b)
        settings.update(self._eps)
        self._SOLVED = osqp.SolverStatus.OSQP_SOLVED
        solver = osqp.OSQP()
        solver.setup(P=P_csc, q=q, A=A_csc, l=lo, u=up, **settings)
        self._model = solver
        self._m = 0 if A_csc is None else A_csc.shape[0]
        self._problem = (P, q, A, b)

    def _bounds(self, b: np.ndarray | None, lb: np.ndarray | None,
                ub: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        parts_l: list[np.ndarray] = []
        parts_u: list[np.ndarray] = []
        if b is not None:
            parts_l.append(b)
            parts_u.append(b)
        if lb is not None:
            assert ub is not None  # lb and ub: both set or both None
            parts_l.append(_as_inf(lb))
            parts_u.append(_as_inf(ub))
        return np.concatenate(parts_l), np.concatenate(parts_u)

    def _update(self, P: np.ndarray, q: np.ndarray, A: np.ndarray | None, b: np.ndarray | None,
                lb: np.ndarray | None, ub: np.ndarray | None) -> None:
        kwargs: dict[str, Any] = {"q": q, "Px": P[self._rows, self._cols]}
        if self._m:
            kwargs["l"], kwargs["u"] = self._bounds(b, lb, ub)
        if A is not None:
            self._Ad[:, :self._meq] = A.T
            kwargs["Ax"] = self._Ad.ravel()
        self._model.update(**kwargs)
        if self.per_problem_tolerances:
            self._eps = self._tolerances(P, q, b)
            self._model.update_settings(**self._eps)
        self._problem = (P, q, A, b)

    def _solve(self, initvals: np.ndarray | None) -> tuple[np.ndarray, dict[str, Any]]:
        if initvals is not None:
            self._model.warm_start(x=np.asarray(initvals, dtype=np.float64))
        res = self._model.solve(raise_error=False)
        if res.info.status_val != self._SOLVED:
            raise SolverError(self.name, f"not solved (status: {res.info.status})")
        x = np.array(res.x)
        y = np.array(res.y) if res.y is not None else np.empty(0)
        y_eq, z_box = y[:self._meq], y[self._meq:]
        if self._m:  # polishing is on only with constraints; the check skips unpolished points
            P, q, A, b = self._problem
            osqp_residual_check(res.info, self._eps, P, q, A, b, x, y_eq, z_box)
        return x, {"y": y_eq, "z_box": z_box, "iterations": res.info.iter,
                   "eps_abs": self._eps["eps_abs"], "eps_rel": self._eps["eps_rel"]}


__all__ = ["OsqpBackend", "osqp_residual_check"]
