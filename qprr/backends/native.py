"""Native backends that keep the solver's model between the calls of one trajectory.

qpsolvers builds a new solver on every call. Along a trajectory the QP keeps its structure
from one step to the next (same n, same number of equality rows, a box or not) and only its data
moves, so a :class:`FastBackend` sets a native model up once and afterwards only updates its
data (what each backend keeps is in its module: :mod:`qprr.backends.daqp`, ``proxqp``,
``osqp``, ``piqp``, ``clarabel``). The model is rebuilt whenever the structure changes, after
any failure, and on :meth:`FastBackend.reset`; a failed call on a kept model is retried once on
a fresh one (the kept state is a speed-up and must not decide the answer).

A backend instance holds one model: use one instance per trajectory (or per thread).
"""

from __future__ import annotations

import importlib
import time
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike

from qprr.backends.base import Backend, BackendResult, checked_result
from qprr.backends.settings import settings_for
from qprr.errors import InputError, SolverError

#: Bounds at or beyond ±BIG count as infinite (qprr passes ±inf; callers may pass ±1e20).
BIG = 1e20


def _import(module: str, name: str) -> Any:
    try:
        return importlib.import_module(module)
    except ImportError as err:
        raise SolverError(name, f"native module {module!r} is not installed ({err}); "
                                f"pip install {module}, or use qprr.backends.backend({name!r}), "
                                "which falls back to qpsolvers") from err


def _checked(
    P: Any, q: Any, A: Any, b: Any, lb: Any, ub: Any
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray | None,
           np.ndarray | None, np.ndarray | None]:
    """The problem as float64 arrays of consistent shapes (A, b None without equality rows;
    lb, ub None without a box, both set otherwise), or InputError."""
    P = np.asarray(P, dtype=np.float64)
    q = np.asarray(q, dtype=np.float64)
    n = q.shape[0] if q.ndim == 1 else -1
    if n < 1 or P.shape != (n, n):
        raise InputError("P/q", f"expected P of shape (n, n) and q of shape (n,), got {P.shape} "
                                f"and {q.shape}.")
    if (A is None) != (b is None):
        raise InputError("A/b", "give both A and b, or neither.")
    if A is not None:
        A = np.asarray(A, dtype=np.float64)
        b = np.asarray(b, dtype=np.float64)
        if A.ndim != 2 or A.shape[1] != n or b.shape != (A.shape[0],):
            raise InputError("A/b", f"expected A of shape (m, {n}) and b of shape (m,), got "
                                    f"{A.shape} and {b.shape}.")
        if A.shape[0] == 0:
            A = b = None
    if lb is None and ub is None:
        return P, q, A, b, None, None
    lb = np.full(n, -np.inf) if lb is None else np.asarray(lb, dtype=np.float64)
    ub = np.full(n, np.inf) if ub is None else np.asarray(ub, dtype=np.float64)
    if lb.shape != (n,) or ub.shape != (n,):
        raise InputError("lb/ub", f"expected two vectors of shape ({n},), got {lb.shape} and "
                                  f"{ub.shape}.")
    return P, q, A, b, lb, ub


def _as_inf(v: np.ndarray) -> np.ndarray:
    """Bounds with |v| ≥ BIG as ±inf (for backends that skip infinite bounds)."""
    return np.where(np.abs(v) >= BIG, np.copysign(np.inf, v), v)


def _triu_pattern(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rows, columns (column-major order) and indptr of a full upper triangle in CSC."""
    rows = np.concatenate([np.arange(j + 1) for j in range(n)])
    cols = np.repeat(np.arange(n), np.arange(1, n + 1))
    indptr = np.concatenate([[0], np.cumsum(np.arange(1, n + 1))])
    return rows, cols, indptr


class FastBackend(Backend):
    """Base class of the native backends; ``FastBackend("daqp")`` gives a :class:`DaqpBackend`.

    Args:
        name: With ``FastBackend(name)``, one of :data:`FAST_BACKENDS`; a subclass accepts its
            own name or None.
        settings: Solver settings (the solver's own names); default
            :data:`~qprr.backends.ACCURATE_SETTINGS` for the backend. Settings you pass are
            used as is.

    Attributes:
        builds: Solved calls that set a new native model up (the first call, and those after a
            structure change, a failure or :meth:`reset`).
        updates: Solved calls served by updating the kept model. Failed calls count in neither.
        per_problem_tolerances: True with qprr's own settings (``settings`` not given): OSQP's
            ``eps_abs`` and ``eps_rel`` are then set for each problem, at setup and on every
            update (:func:`~qprr.backends.osqp_tolerances`), as on the qpsolvers path.
    """

    checks_results = True  # (_attempt ends in checked_result)
    #: Import name of the native package.
    module: ClassVar[str] = ""
    _registry: ClassVar[dict[str, type[FastBackend]]] = {}

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if cls.__dict__.get("name"):
            FastBackend._registry[cls.name] = cls

    def __new__(cls, name: str | None = None,
                settings: dict[str, Any] | None = None) -> FastBackend:
        if cls is FastBackend:
            sub = FastBackend._registry.get(str(name))
            if sub is None:
                raise SolverError(str(name), f"has no native path here (those with one: "
                                             f"{sorted(FastBackend._registry)}); use "
                                             f"qprr.backends.backend({name!r}), which falls "
                                             "back to qpsolvers")
            cls = sub
        return super().__new__(cls)

    def __init__(self, name: str | None = None, settings: dict[str, Any] | None = None) -> None:
        if name is not None and name != self.name:
            raise SolverError(str(name), f"{type(self).__name__} is the {self.name!r} backend")
        self._native = _import(self.module, self.name)
        if settings is None:
            self.settings = settings_for(self.name)
        else:
            self.settings = dict(settings)
        self.per_problem_tolerances = settings is None
        self.builds = 0
        self.updates = 0
        self._key: tuple[Any, ...] | None = None
        self._model: Any = None

    def __repr__(self) -> str:
        return f"{type(self).__name__}(settings={self.settings!r})"

    # Native models cannot be pickled or copied: a copy starts without one.
    def __getstate__(self) -> dict[str, Any]:
        return {"settings": self.settings, "per_problem_tolerances": self.per_problem_tolerances}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(settings=state["settings"])  # type: ignore[misc]
        self.per_problem_tolerances = state.get("per_problem_tolerances", False)

    def reset(self) -> None:
        """Drop the native model: the next call sets a new one up."""
        self._key = None
        self._drop()

    def solve(self, P: ArrayLike, q: ArrayLike, A: ArrayLike | None, b: ArrayLike | None,
              lb: ArrayLike | None, ub: ArrayLike | None,
              initvals: np.ndarray | None = None) -> BackendResult:
        """Solve min ½xᵀPx + qᵀx s.t. Ax = b, lb ≤ x ≤ ub, updating the kept model if it fits.

        ``initvals`` replaces the previous solution as primal warm start for osqp and proxqp;
        daqp, piqp and clarabel ignore it (as through qpsolvers).

        A call served by the kept model that fails is retried once on a fresh model (counted as
        a build, ``extras["retried"]``): the kept state is only a speed-up and must not decide
        the answer. (Seen on unrelated problems of one structure in a row: ProxQP warm-started
        from the previous result reported PROXQP_PRIMAL_INFEASIBLE on feasible equality
        problems with a box, and Clarabel AlmostSolved after an update, where a fresh model
        solves both.)

        Raises:
            InputError: Inconsistent shapes.
            SolverError: An empty box (lb > ub), or the backend raised or reported anything but
                solved on a fresh model (the model is then dropped, so the next call starts
                afresh).
        """
        P, q, A, b, lb, ub = _checked(P, q, A, b, lb, ub)
        if lb is not None and (lb > ub).any():
            # ProxQP reports "solved" (x = 0, no iteration) on an empty box: refuse it up front.
            raise SolverError(self.name, "infeasible: empty box, lb > ub at indices "
                                         f"{np.flatnonzero(lb > ub).tolist()}")
        return self.solve_trusted(P, q, A, b, lb, ub, initvals)

    def solve_trusted(self, P: np.ndarray, q: np.ndarray, A: np.ndarray | None,
                      b: np.ndarray | None, lb: np.ndarray | None, ub: np.ndarray | None,
                      initvals: np.ndarray | None = None) -> BackendResult:
        """:meth:`solve` without its input checks, for inputs qprr has checked (see
        :meth:`qprr.backends.Backend.solve_trusted`): A has at least one row, lb ≤ ub."""
        key = self._structure(q.shape[0], A, lb, ub)
        start = time.perf_counter()
        warm = key == self._key
        retried = False
        try:
            x, extras = self._attempt(key, warm, P, q, A, b, lb, ub, initvals)
        except SolverError:
            if not warm:
                raise
            warm, retried = False, True
            x, extras = self._attempt(key, False, P, q, A, b, lb, ub, initvals)
        elapsed = time.perf_counter() - start
        if warm:
            self.updates += 1
        else:
            self.builds += 1
        extras["warm"] = warm
        extras["retried"] = retried
        return BackendResult(x=x, status="solved", solve_time=elapsed, extras=extras)

    def _attempt(self, key: tuple[Any, ...], warm: bool, P: np.ndarray, q: np.ndarray,
                 A: np.ndarray | None, b: np.ndarray | None, lb: np.ndarray | None,
                 ub: np.ndarray | None,
                 initvals: np.ndarray | None) -> tuple[np.ndarray, dict[str, Any]]:
        """Update the kept model (warm) or set a new one up, and solve; on any failure drop the
        model and raise SolverError."""
        try:
            if warm:
                self._update(P, q, A, b, lb, ub)
            else:
                self.reset()
                self._setup(P, q, A, b, lb, ub)
                self._key = key
            x, extras = self._solve(initvals)
        except SolverError:
            self.reset()
            raise
        except Exception as err:  # native errors: RuntimeError, ValueError, OSQPException, ...
            self.reset()
            raise SolverError(self.name, f"raised {type(err).__name__}: {err}") from err
        try:
            x = checked_result(self.name, x, q.shape[0])
        except SolverError:
            self.reset()
            raise
        return x, extras

    # --- what subclasses implement ---------------------------------------------------------

    def _structure(self, n: int, A: np.ndarray | None, lb: np.ndarray | None,
                   ub: np.ndarray | None) -> tuple[Any, ...]:
        """What must stay equal for the kept model to be updated rather than rebuilt."""
        return (n, 0 if A is None else A.shape[0], lb is not None)

    def _setup(self, P: np.ndarray, q: np.ndarray, A: np.ndarray | None, b: np.ndarray | None,
               lb: np.ndarray | None, ub: np.ndarray | None) -> None:
        raise NotImplementedError

    def _update(self, P: np.ndarray, q: np.ndarray, A: np.ndarray | None, b: np.ndarray | None,
                lb: np.ndarray | None, ub: np.ndarray | None) -> None:
        raise NotImplementedError

    def _solve(self, initvals: np.ndarray | None) -> tuple[np.ndarray, dict[str, Any]]:
        raise NotImplementedError

    def _drop(self) -> None:
        self._model = None



__all__ = ["BIG", "FastBackend"]
