"""PIQP through ``piqp.DenseSolver``: set up once, then updated."""

from __future__ import annotations

from typing import Any

import numpy as np

from qprr.backends.native import FastBackend, _as_inf
from qprr.errors import SolverError


class PiqpBackend(FastBackend):
    """PIQP through ``piqp.DenseSolver``: set up once, then updated (Fortran-ordered arrays).

    Infinite bounds (|v| ≥ 1e20) are passed as ±inf: PIQP treats 1e20 as a finite bound and
    then stalls (PIQP_MAX_ITER_REACHED), while it skips ±inf.
    """

    name = "piqp"
    module = "piqp"

    def _setup(self, P: np.ndarray, q: np.ndarray, A: np.ndarray | None, b: np.ndarray | None,
               lb: np.ndarray | None, ub: np.ndarray | None) -> None:
        piqp = self._native
        solver = piqp.DenseSolver()
        for key, value in self.settings.items():
            setattr(solver.settings, key, value)
        solver.settings.verbose = False
        self._P = np.asfortranarray(P, dtype=np.float64).copy(order="F")
        self._A = None if A is None else np.array(A, order="F")
        self._box = lb is not None
        self._SOLVED = piqp.PIQP_SOLVED
        solver.setup(P=self._P, c=q, A=self._A, b=b, G=None, h_l=None, h_u=None,
                     x_l=None if lb is None else _as_inf(lb),
                     x_u=None if ub is None else _as_inf(ub))
        self._model = solver

    def _update(self, P: np.ndarray, q: np.ndarray, A: np.ndarray | None, b: np.ndarray | None,
                lb: np.ndarray | None, ub: np.ndarray | None) -> None:
        self._P[...] = P
        kwargs: dict[str, Any] = {"P": self._P, "c": q}
        if A is not None:
            self._A[...] = A  # type: ignore[index]  # self._A is set when A is
            kwargs["A"] = self._A
            kwargs["b"] = b
        if lb is not None:
            assert ub is not None  # lb and ub: both set or both None
            kwargs["x_l"] = _as_inf(lb)
            kwargs["x_u"] = _as_inf(ub)
        self._model.update(**kwargs)

    def _solve(self, initvals: np.ndarray | None) -> tuple[np.ndarray, dict[str, Any]]:
        status = self._model.solve()
        if status != self._SOLVED:
            raise SolverError(self.name, f"not solved (status: {status})")
        res = self._model.result
        z_box = np.array(res.z_bu) - np.array(res.z_bl) if self._box else np.empty(0)
        return np.array(res.x), {"y": np.array(res.y), "z_box": z_box,
                                 "iterations": res.info.iter}


__all__ = ["PiqpBackend"]
