"""DAQP through ``daqp.Model``: set up once, then updated; it starts from the last active set."""

from __future__ import annotations

import time
from ctypes import c_int
from typing import Any

import numpy as np

from qprr.backends.base import BackendResult
from qprr.backends.native import FastBackend
from qprr.errors import SolverError
from qprr.validation import surely_finite

#: DAQP exit flags (daqp/include/constants.h).
_DAQP_EXITFLAGS = {
    1: "optimal",
    2: "soft optimal",
    -1: "infeasible",
    -2: "cycling",
    -3: "unbounded",
    -4: "iteration limit",
    -5: "nonconvex",
    -6: "overdetermined initial active set",
}


class DaqpBackend(FastBackend):
    """DAQP through ``daqp.Model``: set up once, then updated; starts from the last active set.

    Constraints are DAQP's simple bounds (the box, first) followed by the rows of A with sense
    5 (equality), kept in buffers owned by the backend (DAQP's workspace points into them).
    """

    name = "daqp"
    module = "daqp"
    #: (The kept model's x is DAQP's own float64 n-vector, tested finite in solve_trusted; any
    #: other call goes through FastBackend.solve_trusted and checked_result.)
    checks_results = True
    #: Solved calls of :meth:`solve_same_matrices` that kept DAQP's factorization of H.
    factorizations_kept = 0

    def _setup(self, P: np.ndarray, q: np.ndarray, A: np.ndarray | None, b: np.ndarray | None,
               lb: np.ndarray | None, ub: np.ndarray | None) -> None:
        n = q.shape[0]
        self._ms = ms = n if lb is not None else 0
        meq = 0 if A is None else A.shape[0]
        self._H = np.array(P, order="C")
        self._f = q.copy()
        self._A = np.array(A, order="C") if A is not None else np.zeros((0, n))
        self._bounds = np.empty((2, ms + meq))  # rows (lower, upper)
        self._bl, self._bu = self._bounds[0], self._bounds[1]
        self._box_lb, self._box_ub = self._bl[:ms], self._bu[:ms]  # (the box's part, kept)
        if ms:  # DAQP takes ±1e20 and ±inf alike (its own infinity is 1e30)
            self._bu[:ms], self._bl[:ms] = ub, lb
        if b is not None:
            self._bu[ms:], self._bl[ms:] = b, b
        sense = np.zeros(ms + meq, dtype=c_int)
        sense[ms:] = 5
        model = self._native.Model()
        if self.settings:
            model.settings = dict(self.settings)
        exitflag, _ = model.setup(self._H, self._f, self._A, self._bu, self._bl, sense)
        if exitflag < 0:
            raise SolverError(self.name, f"setup failed (exitflag {exitflag}: "
                                         f"{_DAQP_EXITFLAGS.get(exitflag, 'unknown')})")
        self._model = model

    def _update(self, P: np.ndarray, q: np.ndarray, A: np.ndarray | None, b: np.ndarray | None,
                lb: np.ndarray | None, ub: np.ndarray | None, same: bool = False) -> None:
        """Copy a problem of the kept structure into the buffers the model reads and update
        the model from them; SolverError on failure. DAQP refactors H only when it is passed:
        DAQP's own H written in place (:meth:`buffers`, the kernel's way) always is, a P from
        elsewhere only when it differs from the last; ``same`` (P and A those of the last solved
        call, :meth:`solve_same_matrices`) passes neither H nor A, and DAQP keeps its
        factorization. (Written out in one method: this runs once per step, and method calls
        cost as much here as DAQP's own update.)"""
        H: np.ndarray | None = self._H
        if same:  # (the last solved call's P and A: DAQP keeps its factorization)
            H = None
        elif P is self._H:  # written in place (buffers()): always refactored
            pass
        elif self._H[0, 0] != P[0, 0] or not np.array_equal(self._H, P):  # (one float first)
            self._H[...] = P
        else:
            H = None
        if q is not self._f:
            self._f[...] = q
        ms = self._ms
        if ms:  # DAQP takes ±1e20 and ±inf alike (its own infinity is 1e30)
            self._box_ub[...] = ub
            self._box_lb[...] = lb
        if A is not None:
            if not same:
                self._A[...] = A
            self._bu[ms:] = b
            self._bl[ms:] = b
            exitflag = self._model.update(H=H, f=self._f, A=None if same else self._A,
                                          bupper=self._bu, blower=self._bl)
        elif ms:
            exitflag = self._model.update(H=H, f=self._f, bupper=self._bu, blower=self._bl)
        else:  # no constraint: daqp's update indexes bupper[0] when given empty bounds
            exitflag = self._model.update(H=H, f=self._f)
        if exitflag is not None and exitflag < 0:
            raise SolverError(self.name, f"update failed (exitflag {exitflag}: "
                                         f"{_DAQP_EXITFLAGS.get(exitflag, 'unknown')})")

    def buffers(self, n: int) -> tuple[np.ndarray, np.ndarray] | None:
        """DAQP's own H and f while a model of n variables is kept (see
        :meth:`qprr.backends.Backend.buffers`)."""
        if self._model is None or self._H.shape != (n, n):
            return None
        return self._H, self._f

    def solve_trusted(self, P: np.ndarray, q: np.ndarray, A: np.ndarray | None,
                      b: np.ndarray | None, lb: np.ndarray | None, ub: np.ndarray | None,
                      initvals: np.ndarray | None = None) -> BackendResult:
        """The per-step path: a problem that fits the kept model is copied into its buffers
        and solved in place; anything else (and any failure, retried on a fresh model) goes
        through :meth:`FastBackend.solve_trusted`, so answers and errors are the same."""
        return self._kept(P, q, A, b, lb, ub, initvals, False)

    def solve_same_matrices(self, P: np.ndarray, q: np.ndarray, A: np.ndarray | None,
                            b: np.ndarray | None, lb: np.ndarray | None,
                            ub: np.ndarray | None) -> BackendResult:
        """:meth:`solve_trusted` for P and A those of the last solved call: the kept model is
        updated without H and A, and DAQP keeps its factorization of H (counted in
        :attr:`factorizations_kept`). Without a kept model (none yet, or dropped after a
        failure) it is :meth:`solve_trusted`."""
        return self._kept(P, q, A, b, lb, ub, None, True)

    def _kept(self, P: np.ndarray, q: np.ndarray, A: np.ndarray | None, b: np.ndarray | None,
              lb: np.ndarray | None, ub: np.ndarray | None, initvals: np.ndarray | None,
              same: bool) -> BackendResult:
        """Solve on the kept model (``same``: without refactoring H, see :meth:`_update`)."""
        model = self._model
        if model is None or self._key != (q.shape[0], 0 if A is None else A.shape[0],
                                          lb is not None):
            return super().solve_trusted(P, q, A, b, lb, ub, initvals)
        start = time.perf_counter()
        try:
            self._update(P, q, A, b, lb, ub, same)
            x, _, exitflag, info = model.solve()
        except Exception:
            exitflag = None
        if exitflag != 1 or not surely_finite(x):
            self.reset()  # the kept state must not decide the answer: once more, fresh
            result = super().solve_trusted(P, q, A, b, lb, ub, initvals)
            result.extras["retried"] = True
            return result
        self.updates += 1
        if same:
            self.factorizations_kept += 1
        return BackendResult(x, "solved", time.perf_counter() - start, self._extras(info))

    def _solve(self, initvals: np.ndarray | None) -> tuple[np.ndarray, dict[str, Any]]:
        x, _, exitflag, info = self._model.solve()
        if exitflag != 1:
            raise SolverError(self.name, f"not solved (exitflag {exitflag}: "
                                         f"{_DAQP_EXITFLAGS.get(exitflag, 'unknown')})")
        return x, self._extras(info)

    def _extras(self, info: dict[str, Any]) -> dict[str, Any]:
        lam = info["lam"]  # DAQP returns new arrays on every solve: views are safe to keep
        ms = self._ms
        # (warm and retried as for a kept model's call; FastBackend.solve_trusted sets its own)
        return {"z_box": lam[:ms], "y": lam[ms:], "iterations": info.get("iterations"),
                "warm": True, "retried": False}


__all__ = ["DaqpBackend"]
