"""ProxQP through ``proxqp.dense.QP``: init once, then update and solve warm-started."""

from __future__ import annotations

from typing import Any

import numpy as np

from qprr.backends.native import FastBackend
from qprr.backends.settings import QPSOLVERS_NAMES
from qprr.errors import SolverError

#: qpsolvers' spellings of ProxQP settings, back to ProxQP's own (``rho`` → ``default_rho``).
_PROXQP_NAMES = {v: k for k, v in QPSOLVERS_NAMES.get("proxqp", {}).items()}


class ProxqpBackend(FastBackend):
    """ProxQP through ``proxqp.dense.QP(n, n_eq, 0, box_constraints)``: init once, then update
    and solve warm-started from the previous result (``WARM_START_WITH_PREVIOUS_RESULT``).

    Settings are ProxQP's own ``Settings`` attributes (``default_rho``, ``eps_dual_inf``, ...;
    qpsolvers' ``rho``, ``mu_eq``, ``mu_in`` are accepted too). ``default_rho`` is also passed
    to ``init`` as ``rho``, the proximal step the solver then starts from and keeps through
    updates (``results.info.rho``).
    """

    name = "proxqp"
    module = "proxsuite"

    def _setup(self, P: np.ndarray, q: np.ndarray, A: np.ndarray | None, b: np.ndarray | None,
               lb: np.ndarray | None, ub: np.ndarray | None) -> None:
        proxqp = self._native.proxqp
        n = q.shape[0]
        meq = 0 if A is None else A.shape[0]
        self._box = lb is not None
        qp = proxqp.dense.QP(n, meq, 0, self._box)
        for key, value in self.settings.items():
            setattr(qp.settings, _PROXQP_NAMES.get(key, key), value)
        qp.settings.verbose = False
        qp.settings.initial_guess = proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        self._solved = proxqp.QPSolverOutput.PROXQP_SOLVED
        # ProxQP takes ±1e20 (its own infinity) and ±inf alike.
        qp.init(H=P, g=q, A=A, b=b, C=None, l=None, u=None, l_box=lb, u_box=ub,
                rho=qp.settings.default_rho)
        self._model = qp

    def _update(self, P: np.ndarray, q: np.ndarray, A: np.ndarray | None, b: np.ndarray | None,
                lb: np.ndarray | None, ub: np.ndarray | None) -> None:
        self._model.update(H=P, g=q, A=A, b=b, l_box=lb, u_box=ub)

    def _solve(self, initvals: np.ndarray | None) -> tuple[np.ndarray, dict[str, Any]]:
        qp = self._model
        if initvals is None:
            qp.solve()
        else:
            qp.solve(np.asarray(initvals, dtype=np.float64), None, None)
        res = qp.results
        if res.info.status != self._solved:
            raise SolverError(self.name, f"not solved (status: {res.info.status})")
        n = res.x.shape[0]
        z_box = np.array(res.z[-n:]) if self._box else np.empty(0)
        return np.array(res.x), {"z_box": z_box, "y": np.array(res.y),
                                 "iterations": res.info.iter}


__all__ = ["ProxqpBackend"]
