"""Clarabel built once with presolve off, then updated with new data vectors."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from qprr.backends.base import BackendResult
from qprr.backends.native import BIG, FastBackend, _triu_pattern
from qprr.errors import SolverError


class ClarabelBackend(FastBackend):
    """Clarabel built once with presolve off, then ``update(P=, q=, A=, b=)`` with data vectors.

    Constraints: [A; I_u; −I_l] x + s = [b; ub_u; −lb_l] with s in the zero cone (A rows) and
    the nonnegative cone (the finite bounds only: Clarabel without presolve fails on 1e20
    bounds). The model is rebuilt when the set of finite bounds changes, and on every call if
    Clarabel refuses data updates (``is_data_update_allowed()`` False, e.g. presolve on).
    Unconstrained problems are solved with zero constraint rows (not LSQR as in qpsolvers).
    """

    name = "clarabel"
    module = "clarabel"
    checks_results = True  # (its solve is FastBackend.solve's, checked_result and all)

    def __init__(self, name: str | None = None, settings: dict[str, Any] | None = None) -> None:
        super().__init__(name, settings)
        self._updatable = True

    def _structure(self, n: int, A: np.ndarray | None, lb: np.ndarray | None,
                   ub: np.ndarray | None) -> tuple[Any, ...]:
        meq = 0 if A is None else A.shape[0]
        if lb is None:
            return (n, meq, None, None)
        assert ub is not None  # lb and ub: both set or both None
        return (n, meq, (np.abs(ub) < BIG).tobytes(), (np.abs(lb) < BIG).tobytes())

    def _setup(self, P: np.ndarray, q: np.ndarray, A: np.ndarray | None, b: np.ndarray | None,
               lb: np.ndarray | None, ub: np.ndarray | None) -> None:
        import scipy.sparse as spa

        clarabel = self._native
        n = q.shape[0]
        self._meq = meq = 0 if A is None else A.shape[0]
        if lb is not None:
            assert ub is not None  # lb and ub: both set or both None
            self._fu = np.flatnonzero(np.abs(ub) < BIG)
            self._fl = np.flatnonzero(np.abs(lb) < BIG)
        else:
            self._fu = np.zeros(0, int)
            self._fl = np.zeros(0, int)
        nu, nl = self._fu.size, self._fl.size
        self._n = n
        self._rows, self._cols, indptr = _triu_pattern(n)
        P_csc = spa.csc_matrix((P[self._rows, self._cols], self._rows, indptr), shape=(n, n))
        # Constraint matrix in CSC, column by column: A[:, j], then +1 (row meq + k) if ub_j is
        # finite, then −1 (row meq + nu + k') if lb_j is finite.
        data: list[float] = []
        indices: list[int] = []
        indptr_a, a_pos = [0], []
        # keys: the np.intp entries of _fu and _fl, looked up with the ints of range(n)
        row_u: dict[int | np.integer[Any], int] = {j: meq + k for k, j in enumerate(self._fu)}
        row_l: dict[int | np.integer[Any], int] = {j: meq + nu + k for k, j in enumerate(self._fl)}
        for j in range(n):
            for i in range(meq):
                a_pos.append(len(data))
                data.append(A[i, j])  # type: ignore[index]  # meq > 0 only when A is set
                indices.append(i)
            if j in row_u:
                data.append(1.0)
                indices.append(row_u[j])
            if j in row_l:
                data.append(-1.0)
                indices.append(row_l[j])
            indptr_a.append(len(data))
        self._Adata = np.array(data, dtype=np.float64)
        self._a_pos = np.array(a_pos, dtype=np.int64)  # A entries in column-major order
        A_csc = spa.csc_matrix((self._Adata.copy(), np.array(indices, dtype=np.int64),
                                np.array(indptr_a, dtype=np.int64)), shape=(meq + nu + nl, n))
        cones = []
        if meq:
            cones.append(clarabel.ZeroConeT(meq))
        if nu + nl:
            cones.append(clarabel.NonnegativeConeT(nu + nl))
        settings = clarabel.DefaultSettings()
        settings.presolve_enable = False
        for key, value in self.settings.items():
            setattr(settings, key, value)
        settings.verbose = False
        self._SOLVED = clarabel.SolverStatus.Solved
        solver = clarabel.DefaultSolver(P_csc, q, A_csc, self._rhs(b, lb, ub), cones, settings)
        self._model = solver
        self._updatable = bool(solver.is_data_update_allowed())

    def _rhs(self, b: np.ndarray | None, lb: np.ndarray | None,
             ub: np.ndarray | None) -> np.ndarray:
        parts = [] if b is None else [b]
        if lb is not None:
            assert ub is not None  # lb and ub: both set or both None
            parts += [ub[self._fu], -lb[self._fl]]
        return np.concatenate(parts) if parts else np.zeros(0)

    def _update(self, P: np.ndarray, q: np.ndarray, A: np.ndarray | None, b: np.ndarray | None,
                lb: np.ndarray | None, ub: np.ndarray | None) -> None:
        kwargs: dict[str, Any] = {"P": P[self._rows, self._cols], "q": q}
        if A is not None:
            self._Adata[self._a_pos] = A.T.ravel()
            kwargs["A"] = self._Adata
        if A is not None or lb is not None:
            kwargs["b"] = self._rhs(b, lb, ub)
        self._model.update(**kwargs)

    def _solve(self, initvals: np.ndarray | None) -> tuple[np.ndarray, dict[str, Any]]:
        res = self._model.solve()
        if res.status != self._SOLVED:
            raise SolverError(self.name, f"not solved (status: {res.status})")
        z = np.array(res.z, dtype=np.float64)
        meq, nu = self._meq, self._fu.size
        z_box = np.zeros(self._n)
        z_box[self._fu] += z[meq:meq + nu]
        z_box[self._fl] -= z[meq + nu:]
        return np.array(res.x, dtype=np.float64), {"y": z[:meq], "z_box": z_box,
                                                   "iterations": res.iterations}

    def solve(self, P: ArrayLike, q: ArrayLike, A: ArrayLike | None, b: ArrayLike | None,
              lb: ArrayLike | None, ub: ArrayLike | None,
              initvals: np.ndarray | None = None) -> BackendResult:
        result = super().solve(P, q, A, b, lb, ub, initvals)
        if not self._updatable:
            self._key = None  # Clarabel refuses data updates: rebuild on the next call
        return result


__all__ = ["ClarabelBackend"]
